"""Arbitrary Unicode names through build_dataset -> export (each format) -> import (issue 27).

Every name (object, category, behaviour, modality) either comes back exactly, or is refused
in one line (by ``build_dataset`` or by the export); never silently changed, and an export
never writes what its own importer refuses.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from sensorimotor.data import build_dataset, open_dataset
from sensorimotor.data.export import export_dataset
from sensorimotor.data.importers import import_dataset
from sensorimotor.errors import SensorimotorError

#: Each export format and the import format that reads it back.
FORMATS = {"features-csv": "features-csv", "csv-wav": "csv-wav", "rosbag2": "rosbag2"}

#: Names that broke something once: separators, quotes, line ends of every kind, controls,
#: markup, terminal escapes, bidirectional marks, combining marks, long and path-like names.
HOSTILE = [
    "a\nb", "a\rb", "a\r\nb", "x\u2028y", "x\u0085y", "f\x0cg", "r\x1es", '"quoted"', "comma,name", " padded ",
    "tab\tname", "\x1b]0;title\x07", "<b>&amp;</b>", "\u202eevil", "e\u0301", "$5_or_$10", "..", "a/b", "c\\d",
    "NUL\x00", "😀", "x" * 120, "Ω", "lift\n", "-dash", ".hidden",
]  # fmt: skip

names = st.one_of(st.text(min_size=1, max_size=12), st.sampled_from(HOSTILE))
#: Behaviour and modality keys name files, so most drawn ones are refused: draw valid ones too.
keys = st.one_of(names, st.from_regex(r"[A-Za-z0-9][A-Za-z0-9_.\-]{0,15}", fullmatch=True))

SETTINGS = settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


def _one_line(exc: BaseException) -> str:
    text = str(exc)
    assert "\n" not in text and "\r" not in text, repr(text)
    return text


def _names(ds: object) -> dict[str, list[str]]:
    d = open_dataset(ds) if isinstance(ds, Path) else ds
    return {
        "objects": sorted(d.object_names),
        "categories": sorted(d.categories),
        "behaviors": sorted(d.behaviors),
    }


def _check_round_trip(tmp: Path, objects: list[str], category: str, behavior: str, modality: str) -> set[str]:
    """Build, export in each format and import again; the formats whose round trip kept every name."""
    kept: set[str] = set()
    rng = np.random.default_rng(0)
    interactions = [
        {
            "object": obj,
            "behavior": behavior,
            "streams": {modality: rng.normal(size=(6, 2))},
            "features": {f"{modality}.f": rng.normal(size=3)} if modality.isascii() else {"f": rng.normal(size=3)},
        }
        for obj in objects
        for _ in range(2)
    ]
    try:
        build_dataset(
            {obj: {"category": category} for obj in objects},
            interactions,
            streams={modality: {"rate": 100.0}},
            out=tmp / "ds",
        )
    except SensorimotorError as exc:
        _one_line(exc)
        assert not (tmp / "ds").exists()
        return kept
    before = _names(tmp / "ds")
    stored = open_dataset(tmp / "ds")
    modalities = sorted(stored.modalities)
    for fmt, importer in FORMATS.items():
        if fmt == "rosbag2":
            pytest.importorskip("rosbags", reason="the rosbag2 export needs the ros extra (rosbags)")
        out = tmp / f"export-{fmt}"
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # "streams not exported" and the like
            try:
                report = export_dataset(tmp / "ds", out, fmt)
            except SensorimotorError as exc:
                _one_line(exc)
                assert not out.exists()
                continue
            back = tmp / f"back-{fmt}"
            if fmt == "rosbag2":
                options = {"manifest": out / "manifest.csv", "objects": out / "objects.csv"}
                import_dataset(importer, out / "bag", back, **options)  # an export must import
            else:
                import_dataset(importer, out, back)  # an export must import: no refusal here
        assert _names(back) == before, fmt
        got = sorted(open_dataset(back).modalities)
        if fmt == "features-csv":
            assert set(got) <= set(modalities), (fmt, got, modalities)
        else:  # a bag names a stream by its message field (docs/formats.md); the report says how
            assert report.modalities.get(modality, modality) in got, (fmt, got, report.modalities)
        kept.add(fmt)
    return kept


@SETTINGS
@given(
    st.lists(names, min_size=2, max_size=2, unique=True),
    names,
    keys,
    keys,
)
@example(["0", "0\r0"], "0", "0", "0")  # a lone CR went out unquoted with LF line ends (found here)
@example(["0", "00"], "0", "0", "0.")  # its topic /0/ came back as 0.position, not 0..position (found here)
@example(["a\nb", "plain"], "c\r\nd", "lift", "torque")
@example(["\x1b[2J", '"q",x'], "\u2028", "shake", "audio")
@example(["Bär", "😀"], "Ω", "lift\n", "torque")
def test_unicode_names_round_trip_or_are_refused_in_one_line(
    tmp_path_factory: pytest.TempPathFactory, objects: list[str], category: str, behavior: str, modality: str
) -> None:
    _check_round_trip(tmp_path_factory.mktemp("names"), objects, category, behavior, modality)


@pytest.mark.parametrize(
    "name", ["a\nb", "a\rb", "c\r\nd", "x\u2028y", "x\u0085y", "f\x0cg", "r\x1es", '"quoted"', "comma,name",
             "Bär", "😀", "\x1b]0;title\x07", "<b>&amp;</b>", "\u202eevil", "e\u0301", "$5_or_$10", "a/b",
             "c\\d", "..", "x" * 120],
)  # fmt: skip
def test_hostile_object_and_category_names_come_back_exactly_in_every_format(tmp_path: Path, name: str) -> None:
    pytest.importorskip("rosbags", reason="the rosbag2 export needs the ros extra (rosbags)")
    assert _check_round_trip(tmp_path, [name, "plain"], name, "lift", "torque") == set(FORMATS)
