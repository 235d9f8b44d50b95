"""A Griffe extension that renders the docstrings' Sphinx roles as links in the API reference.

The docstrings are numpydoc with Sphinx roles (:func:`name`, :class:`~pkg.mod.Name`, ...), read by
IDEs, ``help()`` and Sphinx alike. mkdocstrings would print those roles as they are, so this
extension turns each into an optional cross-reference before rendering: a link where the target is
on an API page, the name in code where it is not (an optional reference never fails the strict
build). ``~`` keeps only the last part of the name as the link text, as in Sphinx.
"""

from __future__ import annotations

import re
from typing import Any

import griffe

ROLE = re.compile(r":(?:py:)?(?P<role>func|class|meth|attr|data|mod|obj|exc|const):`(?P<target>[^`]+)`")


def _identifier(target: str, obj: griffe.Object) -> str:
    """The full dotted path a role's target most likely names, seen from ``obj``."""
    name = target.lstrip(".")
    if name.startswith("sensorimotor.") or name.split(".")[0] in {"numpy", "scipy", "sklearn", "pandas"}:
        return name
    scope = obj if obj.is_class or obj.is_module else obj.parent
    if scope is None:
        return name
    first = name.split(".")[0]
    while scope is not None:
        if first in scope.members:
            return f"{scope.path}.{name}"
        scope = scope.parent
    return f"{obj.module.path}.{name}"


def convert(text: str, obj: griffe.Object) -> str:
    """``text`` with every Sphinx role replaced by an optional autorefs cross-reference."""

    def replace(match: re.Match[str]) -> str:
        target = match["target"].strip()
        explicit = re.fullmatch(r"(?P<title>.+?)\s*<(?P<path>[^>]+)>", target)
        if explicit:
            title, path = explicit["title"], explicit["path"]
        else:
            path = target.lstrip("~")
            title = path.rsplit(".", 1)[-1] if target.startswith("~") else path.lstrip(".")
        if match["role"] in {"func", "meth"} and not title.endswith(")"):
            title += "()"
        full = _identifier(path, obj)
        # The API pages document objects where the package exports them (sensorimotor.data.X),
        # so that public path is tried too (autorefs tries the slug after the identifier).
        parts = full.split(".")
        public = ".".join(parts[:2] + parts[-1:]) if len(parts) > 3 else full
        return f'<autoref identifier="{full}" slug="{public}" optional><code>{title}</code></autoref>'

    return ROLE.sub(replace, text)


class SphinxRoles(griffe.Extension):
    """Rewrite Sphinx roles in every docstring Griffe loads."""

    def on_instance(self, *, obj: griffe.Object, **kwargs: Any) -> None:
        if obj.docstring is not None:
            obj.docstring.value = convert(obj.docstring.value, obj)
