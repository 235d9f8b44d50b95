"""sensorimotor: interactive perception from what a robot feels and hears."""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("sensorimotor")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0"

__all__ = ["__version__"]
