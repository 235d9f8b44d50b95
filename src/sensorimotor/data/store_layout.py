"""The on-disk layout of a stored dataset: its file names and path templates.

One place for every name a dataset directory holds, so that the schema, the reader, the writer
and the file-system helpers (and ``validate``) agree on them; see :mod:`sensorimotor.data.store`
for what each file holds.
"""

from __future__ import annotations

FORMAT_NAME = "sensorimotor-dataset"
SCHEMA_FILE = "schema.json"
SIGNALS_DIR = "signals.zarr"
FEATURES_DIR = "features"
TMP_DIR = ".tmp"
LOCK_FILE = ".lock"
OBJECTS_TEMPLATE = "objects-{generation:06d}.parquet"
INTERACTIONS_TEMPLATE = "interactions-{generation:06d}.parquet"
FEATURE_PART_TEMPLATE = FEATURES_DIR + "/{behavior}/{modality}/part-{token}.parquet"

#: Signals are chunked along time in blocks of this many samples: one interaction reads
#: without touching another, and a long stream can be read in part.
SIGNAL_CHUNK = 1 << 16
