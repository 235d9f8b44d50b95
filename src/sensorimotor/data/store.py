"""The on-disk dataset store.

A dataset is a directory::

    DATASET/
      schema.json                          format version, info, behaviours, modalities,
                                           properties, the current manifests and their sums
      objects-<generation>.parquet         one row per object: name, category, properties
      interactions-<generation>.parquet    one row per interaction, with every array's
                                           dtype, shape, location and SHA-256
      signals.zarr/<key>/<modality>        one chunked Zarr array (n_timepoints, n_channels)
                                           per interaction and modality
      features/<behavior>/<modality>/part-<token>.parquet
                                           feature vectors (id, values) of one context

``schema.json`` is the commit point. Every write goes to new files (temporary name,
then rename) and the last step replaces ``schema.json`` atomically, so a reader sees
either the old dataset or the new one, never a half-written one. A directory without
``schema.json`` (an interrupted first write) is not a dataset. Appending writes the new
interactions' arrays and a new generation of manifests; nothing already stored is
rewritten. The generation before stays on disk for readers that read the previous
``schema.json`` (the one before that is removed), and a reader that finds its generation
gone all the same starts again on the newest (:func:`read_one_generation`), so a reader of a
dataset that ``simulate`` is growing sees one committed generation, whole. Arrays left by
an interrupted append are not in any manifest: readers ignore them, ``validate`` reports
them and the next writer removes them.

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
  manifests' tables;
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
    INTERACTIONS_TEMPLATE,
    LOCK_FILE,
    OBJECTS_TEMPLATE,
    SCHEMA_FILE,
    SIGNAL_CHUNK,
    SIGNALS_DIR,
    TMP_DIR,
)
from sensorimotor.data.store_reader import (
    GENERATION_RETRIES,
    StoreSource,
    committed_checksum,
    dataset_fingerprint,
    legacy_dataset_fingerprint,
    open_dataset,
    read_feature_part,
    read_one_generation,
)
from sensorimotor.data.store_schema import (
    INTERACTIONS_SCHEMA,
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
    "INTERACTIONS_SCHEMA",
    "INTERACTIONS_TEMPLATE",
    "LOCK_FILE",
    "OBJECTS_TEMPLATE",
    "SCHEMA_FILE",
    "SIGNALS_DIR",
    "SIGNAL_CHUNK",
    "TMP_DIR",
    "DatasetWriter",
    "StoreSource",
    "array_sha256",
    "atomic_open",
    "atomic_write_bytes",
    "check_not_source",
    "committed_checksum",
    "create_dataset",
    "dataset_fingerprint",
    "empty_or_marked",
    "file_sha256",
    "legacy_dataset_fingerprint",
    "legacy_temp_paths",
    "lock_holder",
    "open_dataset",
    "orphaned_paths",
    "read_feature_part",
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
