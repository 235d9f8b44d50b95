"""One shape for the package's registries: named things of one kind that fail loudly.

Experiments, report builders, scenes and import formats are each kept in a
:class:`Registry`: adding a name that is taken is an error (two modules claiming one name
would otherwise make one of them unreachable), and looking up a name that is not there is
a one-line :class:`~sensorimotor.errors.InvalidOptionError` listing the names that are.

Examples
--------
>>> formats = Registry("import format", "format")
>>> formats.add("csv", "the csv loader")
'the csv loader'
>>> formats.lookup("tsv")
Traceback (most recent call last):
...
sensorimotor.errors.InvalidOptionError: format='tsv' is not one of: 'csv'
"""

from __future__ import annotations

from typing import TypeVar

from sensorimotor.errors import InvalidOptionError, SensorimotorError

T = TypeVar("T")


class Registry(dict[str, T]):
    """A ``dict`` of named things of one kind, added once each and looked up loudly.

    Parameters
    ----------
    kind : str
        What the things are, for the error on a name added twice (``"scene"``).
    option : str
        The option a user names them by, for the error on an unknown name (``"format"``).
    """

    def __init__(self, kind: str, option: str) -> None:
        super().__init__()
        self.kind = kind
        self.option = option

    def add(self, name: str, item: T, *, again_ok: bool = False) -> T:
        """Register ``item`` as ``name`` and return it.

        ``again_ok`` lets the same object be added again under its name (a module imported
        twice); another object under a taken name is always an error.
        """
        if name in self and not (again_ok and self[name] is item):
            raise SensorimotorError(f"{self.kind} {name!r} is registered twice")
        self[name] = item
        return item

    def lookup(self, name: str) -> T:
        """The thing registered as ``name``; the error lists the registered names."""
        try:
            return self[name]
        except (KeyError, TypeError):  # TypeError: an unhashable name
            raise InvalidOptionError(self.option, name, sorted(self)) from None


__all__ = ["Registry"]
