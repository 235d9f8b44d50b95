"""The on-disk dataset store.

A dataset is a directory (format 2)::

    DATASET/
      schema.json                          format version, info, behaviours, modalities,
                                           properties, the current manifests and their sums
      objects-<generation>.parquet         one row per object: name, category, properties
      interactions.arrows                  one row per interaction, with every array's dtype,
                                           shape, pack, offset, length and SHA-256: an Arrow IPC
                                           stream, one record batch per commit
      packs/signals/<behavior>+<modality>+<token>.bin
      packs/features/<behavior>+<modality>+<token>.bin
                                           the arrays of one context, raw, back to back
                                           (a new pack every 256 MiB)

``schema.json`` is the commit point. A writer appends the new interactions' arrays to packs
and their rows to the interactions log, then replaces ``schema.json`` atomically; it names
how many bytes of the log are committed, and their SHA-256. A reader reads that many and
no more, so it sees either the old dataset or the new one, never a half-written one; nothing
already stored is rewritten, and a commit costs the same at any size. A directory without
``schema.json`` (an interrupted first write) is not a dataset. The objects manifest is
written again only when objects are added; the one of the generation before stays on disk
for readers that read the previous ``schema.json``, and a reader that finds its generation
gone all the same starts again on the newest (:func:`read_one_generation`), so a reader of a
dataset that ``simulate`` is growing sees one committed generation, whole. What an
interrupted append wrote lies past every committed offset or in a pack no manifest names:
readers ignore it, ``validate`` reports such packs and the next writer cuts it off.

Format 1 (a Zarr group per interaction under ``signals.zarr/``, a Parquet interactions
manifest rewritten by each commit, a feature part per commit under ``features/``) is still
read as it is; ``sensorimotor data migrate`` converts it (:mod:`~sensorimotor.data.migrate`).

Every byte a reader sees is covered by a SHA-256: ``schema.json`` carries the checksum of
its own canonical JSON, the sums of the two manifests, and the manifests the sum of every
array; readers verify each array the first time they read it.

A whole-dataset write (:func:`write_dataset`, :func:`create_dataset`) builds the dataset in
a hidden sibling directory and renames it into place, holding a lock file beside DEST
(``.<name>.lock``) from before the build until after the rename, so that two writers of one
DEST cannot both succeed. Temporary names carry their writer's PID
(``.<name>.new-<pid>-<token>``): what a killed writer leaves is recognised and removed by
the next writer of that DEST. ``--overwrite`` replaces only a dataset of ours (or an empty
directory), never a user's files.

The store is split by job, and this module re-exports every name of its parts (import from
here; the parts are an implementation detail):

- :mod:`~sensorimotor.data.store_layout`: the file names and path templates above;
- :mod:`~sensorimotor.data.fs`: file-system primitives (atomic writes, lock files, temporary
  siblings, reserved destinations), which every layer of the package uses for its own files;
- :mod:`~sensorimotor.data.store_schema`: ``schema.json``, its checksum, the specs and the
  manifests' tables (the interactions log);
- :mod:`~sensorimotor.data.store_packs`: pack files, read and appended;
- :mod:`~sensorimotor.data.store_reader`: :func:`open_dataset`, :class:`StoreSource`,
  :func:`read_one_generation`, fingerprints;
- :mod:`~sensorimotor.data.store_writer`: :class:`DatasetWriter`, :func:`create_dataset`,
  :func:`write_dataset`, :func:`save_dataset`, commits and orphans.
"""

from __future__ import annotations

from sensorimotor.data.checksums import array_sha256, file_sha256
from sensorimotor.data.fs import (
    DATASET_REFUSAL,
    atomic_open,
    atomic_write_bytes,
    check_not_source,
    empty_or_marked,
    legacy_temp_paths,
    lock_holder,
    reserve_destination,
    stale_temp_paths,
)
from sensorimotor.data.store_layout import (
    FEATURE_PART_TEMPLATE,
    FEATURES_DIR,
    FORMAT_NAME,
    INTERACTIONS_LOG,
    INTERACTIONS_TEMPLATE,
    LOCK_FILE,
    OBJECTS_TEMPLATE,
    PACK_TEMPLATE,
    PACKS_DIR,
    SCHEMA_FILE,
    SIGNALS_DIR,
)
from sensorimotor.data.store_packs import PACK_BYTES, PackMaps
from sensorimotor.data.store_reader import (
    GENERATION_RETRIES,
    StoreSource,
    committed_checksum,
    dataset_fingerprint,
    earlier_dataset_fingerprints,
    open_dataset,
    read_feature_part,
    read_one_generation,
)
from sensorimotor.data.store_schema import (
    INTERACTIONS_SCHEMA,
    read_manifest,
    read_schema,
    schema_checksum,
    specs_from_schema,
    verify_schema_checksum,
)
from sensorimotor.data.store_writer import (
    DatasetWriter,
    create_dataset,
    orphaned_paths,
    save_dataset,
    write_dataset,
)

__all__ = [
    "DATASET_REFUSAL",
    "FEATURES_DIR",
    "FEATURE_PART_TEMPLATE",
    "FORMAT_NAME",
    "GENERATION_RETRIES",
    "INTERACTIONS_LOG",
    "INTERACTIONS_SCHEMA",
    "INTERACTIONS_TEMPLATE",
    "LOCK_FILE",
    "OBJECTS_TEMPLATE",
    "PACKS_DIR",
    "PACK_BYTES",
    "PACK_TEMPLATE",
    "SCHEMA_FILE",
    "SIGNALS_DIR",
    "DatasetWriter",
    "PackMaps",
    "StoreSource",
    "array_sha256",
    "atomic_open",
    "atomic_write_bytes",
    "check_not_source",
    "committed_checksum",
    "create_dataset",
    "dataset_fingerprint",
    "earlier_dataset_fingerprints",
    "empty_or_marked",
    "file_sha256",
    "legacy_temp_paths",
    "lock_holder",
    "open_dataset",
    "orphaned_paths",
    "read_feature_part",
    "read_manifest",
    "read_one_generation",
    "read_schema",
    "reserve_destination",
    "save_dataset",
    "schema_checksum",
    "specs_from_schema",
    "stale_temp_paths",
    "verify_schema_checksum",
    "write_dataset",
]
