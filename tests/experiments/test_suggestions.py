"""Every ``--set`` the requirements suggest runs as printed: one ``--set key=value`` per key, each key an option."""

from __future__ import annotations

import re

import pytest

import sensorimotor.experiments  # noqa: F401 - fills EXPERIMENTS
from sensorimotor.cli import _parse_set, build_parser, experiment_options
from sensorimotor.experiments import EXPERIMENTS, get_experiment


def _fixes(obj: object, seen: set[int]) -> list[str]:
    """Every ``fix`` text inside a requirement (requirements nest: Any/All of others)."""
    if id(obj) in seen:
        return []
    seen.add(id(obj))
    out = [obj.fix] if isinstance(getattr(obj, "fix", None), str) else []  # type: ignore[attr-defined]
    for value in vars(obj).values() if hasattr(obj, "__dict__") else ():
        for item in value if isinstance(value, list | tuple) else (value,):
            if hasattr(item, "__dict__") and type(item).__module__.startswith("sensorimotor.experiments"):
                out += _fixes(item, seen)
    return out


@pytest.mark.parametrize("name", sorted(EXPERIMENTS))
def test_each_suggested_set_parses_as_printed(name: str) -> None:
    experiment = get_experiment(name)
    options = {row["name"] for row in experiment_options(type(experiment))}
    fixes = [f for r in experiment.requirements() for f in _fixes(r, set())]
    for fix in fixes:
        # `--set a=1 b=2` sets a to "1 b=2" (or fails): every key=value must follow its own --set.
        words = [w for w in re.split(r"[\s,()]+", fix) if w]
        for i, word in enumerate(words):
            if re.fullmatch(r"'?[a-z_]+=\S*", word) and (i == 0 or words[i - 1] != "--set"):
                pytest.fail(f"{name}: {fix!r}: {word!r} has no --set of its own")
        for arg in re.findall(r"--set ('[^']*'|[^\s,()]+)", fix):
            text = arg.strip("'")
            key = text.split("=", 1)[0]
            assert key in options, f"{name}: {fix!r}: --set {key}: not an option of {name}"
            if "=" in text and not re.search(r"=(N|B|M|\.\.\.)$|\[\.\.\.\]", text):
                _parse_set([text])  # a concrete value parses as the CLI parses it
        for cmd in re.findall(r"`(sensorimotor [^`]+)`", fix):
            argv = cmd.split()[1:]
            if not any(w.isupper() for w in argv):  # no placeholder: the parser takes it as printed
                build_parser().parse_args(argv)
