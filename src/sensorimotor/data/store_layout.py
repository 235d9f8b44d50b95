"""The on-disk layout of a stored dataset: its file names and path templates.

One place for every name a dataset directory holds, so that the schema, the reader, the writer
and the file-system helpers (and ``validate``) agree on them; see :mod:`sensorimotor.data.store`
for what each file holds.
"""

from __future__ import annotations

FORMAT_NAME = "sensorimotor-dataset"
SCHEMA_FILE = "schema.json"
#: Format 1 (read, and converted by ``data migrate``): a Zarr group per interaction.
SIGNALS_DIR = "signals.zarr"
FEATURES_DIR = "features"
LOCK_FILE = ".lock"
OBJECTS_TEMPLATE = "objects-{generation:06d}.parquet"
#: Format 1: a whole interactions manifest per generation, and a feature part per commit.
INTERACTIONS_TEMPLATE = "interactions-{generation:06d}.parquet"
FEATURE_PART_TEMPLATE = FEATURES_DIR + "/{behavior}/{modality}/part-{token}.parquet"
#: Format 2: one interactions manifest, an Arrow IPC stream that each commit appends a batch to.
INTERACTIONS_LOG = "interactions.arrows"
#: Format 2: arrays packed many to a file, per kind (``signals``, ``features``) and context.
PACKS_DIR = "packs"
PACK_TEMPLATE = PACKS_DIR + "/{kind}/{behavior}+{modality}+{token}.bin"
