"""Records, datasets, the on-disk store, importers, splits and downloads."""

from sensorimotor.data.build import build_dataset
from sensorimotor.data.dataset import ContextData, Dataset, InteractionRecord
from sensorimotor.data.records import (
    DatasetInfo,
    Interaction,
    ModalitySpec,
    ObjectInfo,
    PropertySpec,
    Quantity,
    Signal,
)
from sensorimotor.data.store import (
    DatasetWriter,
    create_dataset,
    open_dataset,
    save_dataset,
    write_dataset,
)

__all__ = [
    "ContextData",
    "Dataset",
    "DatasetInfo",
    "DatasetWriter",
    "Interaction",
    "InteractionRecord",
    "ModalitySpec",
    "ObjectInfo",
    "PropertySpec",
    "Quantity",
    "Signal",
    "build_dataset",
    "create_dataset",
    "open_dataset",
    "save_dataset",
    "write_dataset",
]
