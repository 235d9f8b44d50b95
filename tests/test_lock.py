"""The lock files behind the README's commands: hashed, consistent, inside pyproject's ranges."""

from __future__ import annotations

import re
import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from packaging.utils import canonicalize_name
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[1]
PIN = re.compile(r"^([A-Za-z0-9][A-Za-z0-9._-]*)(\[[^\]]*\])?==([^\s;\\]+)")


def _pins(name: str) -> dict[str, Version]:
    """``package -> version`` of a lock, checking that every pin carries hashes."""
    text = (ROOT / "requirements" / name).read_text()
    pins: dict[str, Version] = {}
    for block in re.split(r"\n(?=\S)", text):
        m = PIN.match(block)
        if m is None:
            assert block.startswith("#") or not block.strip(), f"{name}: unexpected line {block.splitlines()[0]!r}"
            continue
        assert "--hash=sha256:" in block, f"{name}: {m.group(1)} has no hash"
        pins[canonicalize_name(m.group(1))] = Version(m.group(3))
    return pins


def _pyproject() -> dict:
    return tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]


def test_the_demo_lock_has_no_optional_part_and_agrees_with_the_test_lock() -> None:
    demo, test = _pins("demo.txt"), _pins("test.txt")
    for heavy in ("torch", "tslearn", "rosbags", "distributed"):
        assert heavy not in demo and heavy in test
    assert {p: v for p, v in demo.items() if test.get(p) != v} == {}
    assert "setuptools" in demo  # the README builds without isolation, with the locked backend


def test_the_locks_satisfy_the_ranges_and_pin_no_exact_version_in_the_metadata() -> None:
    project = _pyproject()
    optional = project["optional-dependencies"]
    for lock, reqs in (
        ("demo.txt", project["dependencies"]),
        ("test.txt", [*project["dependencies"], *[r for group in optional.values() for r in group]]),
    ):
        pins = _pins(lock)
        for text in reqs:
            req = Requirement(text)
            if canonicalize_name(req.name) == "sensorimotor":
                continue
            assert "==" not in str(req.specifier), f"pyproject.toml pins {text}: ranges only, the lock pins"
            version = pins[canonicalize_name(req.name)]
            assert req.specifier.contains(version, prereleases=True), f"{lock}: {req.name} {version} outside {text}"
    # The CPU build of torch: what CI tests, a tenth of a CUDA build's size.
    assert _pins("test.txt")["torch"].local == "cpu"


def test_the_installed_package_ships_py_typed_for_type_checkers() -> None:
    # PEP 561: without the marker a user's mypy treats every name of sensorimotor as Any.
    from importlib.resources import files

    assert files("sensorimotor").joinpath("py.typed").is_file()
    assert "py.typed" in tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"][
        "sensorimotor"
    ]
