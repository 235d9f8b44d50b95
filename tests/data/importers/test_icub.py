"""The iCub grasp importer: synthetic grasp files, every error path, and the real dataset."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from sensorimotor.data.importers import load_source
from sensorimotor.data.importers.icub import (
    ENCODER_CHANNELS,
    NOMINAL_RATE,
    TACTILE_CHANNELS,
    load_icub_grasp,
    read_grasp_file,
)
from sensorimotor.data.store import open_dataset, save_dataset
from sensorimotor.errors import DataFormatError


def _slices(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    enc = np.round(rng.uniform(-2, 89, (n, 9)), 4)
    tac = np.round(rng.uniform(142, 255, (n, 60)))
    mx = (255 - tac.reshape(n, 5, 12)).max(axis=2)
    return enc, mx, tac


def _grasp_text(enc: np.ndarray, mx: np.ndarray, tac: np.ndarray, newline: str = "\r\n") -> str:
    lines = ["-10000"]
    for t in range(enc.shape[0]):
        lines.append(" ".join(f"{v:g}" for v in enc[t]) + " ")  # the source has a trailing space
        lines.append(" ".join(f"{v:.1f}" for v in mx[t]))
        lines.extend(" ".join(f"{v:.1f}" for v in tac[t, 12 * k : 12 * (k + 1)]) for k in range(5))
    return newline.join(lines) + newline


def _write(folder: Path, name: str, n: int = 3, seed: int = 0) -> tuple[np.ndarray, ...]:
    folder.mkdir(parents=True, exist_ok=True)
    arrays = _slices(n, seed)
    (folder / name).write_text(_grasp_text(*arrays), encoding="ascii", newline="")
    return arrays


@pytest.fixture
def grasp_root(tmp_path: Path) -> Path:
    root = tmp_path / "icub-grasp-soh"
    inner = root / "iCubGraspDataset"
    _write(inner, "blue_bear_1.txt", 3, 1)
    _write(inner, "blue_bear_2.txt", 5, 2)
    _write(inner, "med_coke_1.txt", 4, 3)
    _write(inner, "none_21.txt", 2, 4)
    _write(inner, "full_coke_1.txt", 3, 5)
    return root


def test_loads_streams_objects_and_properties(grasp_root: Path) -> None:
    ds = load_icub_grasp(grasp_root)
    assert ds.behaviors == ("grasp",)
    assert set(ds.object_names) == {"blue_bear", "med_coke", "none"}
    assert sorted(r.id for r in ds.records) == ["blue_bear_1", "blue_bear_2", "med_coke_1", "none_21"]
    it = ds.interaction("blue_bear_2")
    assert it.trial == 2 and it.metadata["file"] == "blue_bear_2.txt" and it.metadata["n_slices"] == 5
    enc, mx, tac = _slices(5, 2)
    np.testing.assert_allclose(it.signals["encoders"].samples, enc)
    np.testing.assert_array_equal(it.signals["tactile"].samples, tac)
    np.testing.assert_array_equal(it.signals["tactile_max"].samples, mx)
    assert it.signals["encoders"].channels == ENCODER_CHANNELS == tuple(f"joint{j}" for j in range(7, 16))
    assert it.signals["tactile"].channels[:2] == ("thumb.1", "thumb.2")
    assert it.signals["tactile"].channels[-1] == "little.12" == TACTILE_CHANNELS[-1]
    assert set(it.signals["encoders"].units) == {"deg"}
    assert set(it.signals["tactile"].units) == {"raw"}
    assert all(s.rate == NOMINAL_RATE for s in it.signals.values())
    assert ds.interaction("none_21").trial == 21
    specs = ds.modality_specs
    assert "nominal" in specs["encoders"].description
    assert "lower means more pressure" in specs["tactile"].description.lower()
    assert ds.objects["med_coke"].category == "med_coke"
    assert ds.property_values("contents") == {"med_coke": "half"}
    assert ds.property_values("container") == {"med_coke": "can"}
    assert ds.objects["blue_bear"].properties["description"] == "teddy bear"


def test_include_unreliable_adds_full_coke(grasp_root: Path) -> None:
    ds = load_icub_grasp(grasp_root, include_unreliable=True)
    assert "full_coke" in ds.object_names and len(ds) == 5
    assert ds.objects["full_coke"].properties["contents"] == "full"


def test_inner_folder_lf_lines_and_registry(tmp_path: Path) -> None:
    inner = tmp_path / "iCubGraspDataset"
    inner.mkdir()
    (inner / "book_3.txt").write_text(_grasp_text(*_slices(2, 9), newline="\n"), encoding="ascii")
    ds = load_icub_grasp(inner)
    assert ds.interaction("book_3").signals["tactile"].samples.shape == (2, 60)
    assert len(load_source("icub-grasp", inner)) == 1


def test_round_trips_through_the_store(grasp_root: Path, tmp_path: Path) -> None:
    ds = load_icub_grasp(grasp_root)
    back = open_dataset(save_dataset(ds, tmp_path / "out"))
    assert back.modality_specs == ds.modality_specs
    a, b = ds.interaction("med_coke_1"), back.interaction("med_coke_1")
    np.testing.assert_array_equal(a.signals["tactile"].samples, b.signals["tactile"].samples)


def _bad_file(tmp_path: Path, text: str, name: str = "book_1.txt") -> Path:
    inner = tmp_path / "iCubGraspDataset"
    inner.mkdir(exist_ok=True)
    (inner / name).write_text(text, encoding="ascii")
    return inner / name


def _good_lines(n: int = 2) -> list[str]:
    return _grasp_text(*_slices(n, 0), newline="\n").splitlines()


def test_bad_header(tmp_path: Path) -> None:
    lines = _good_lines()
    lines[0] = "-9999"
    _bad_file(tmp_path, "\n".join(lines))
    with pytest.raises(DataFormatError, match=r"book_1\.txt: line 1: expected the header '-10000'"):
        load_icub_grasp(tmp_path)


def test_line_count_not_a_multiple_of_seven(tmp_path: Path) -> None:
    _bad_file(tmp_path, "\n".join(_good_lines()[:-1]))
    with pytest.raises(DataFormatError, match=r"book_1\.txt: .*multiple of 7.*found 13"):
        load_icub_grasp(tmp_path)


def test_wrong_value_count_names_the_line(tmp_path: Path) -> None:
    lines = _good_lines()
    lines[10] += " 250.0"  # a taxel line of the second slice
    _bad_file(tmp_path, "\n".join(lines))
    with pytest.raises(DataFormatError, match=r"book_1\.txt: line 11: expected 12 values .*found 13"):
        load_icub_grasp(tmp_path)


def test_encoder_line_count(tmp_path: Path) -> None:
    lines = _good_lines()
    lines[1] = "1 2 3"
    _bad_file(tmp_path, "\n".join(lines))
    with pytest.raises(DataFormatError, match=r"line 2: expected 9 values \(encoders"):
        load_icub_grasp(tmp_path)


def test_non_numeric_cell(tmp_path: Path) -> None:
    lines = _good_lines()
    lines[2] = "14.0 15.0 x 14.0 11.0"
    _bad_file(tmp_path, "\n".join(lines))
    with pytest.raises(DataFormatError, match=r"line 3, column 3: expected a number, got 'x'"):
        load_icub_grasp(tmp_path)


def test_empty_file(tmp_path: Path) -> None:
    _bad_file(tmp_path, "\n\n")
    with pytest.raises(DataFormatError, match=r"book_1\.txt.*empty file"):
        load_icub_grasp(tmp_path)


@pytest.mark.parametrize("name", ["notes.txt", "book.txt", "book_x.txt", "book_1.csv"])
def test_unknown_file_name(tmp_path: Path, name: str) -> None:
    _bad_file(tmp_path, "\n".join(_good_lines()), name)
    with pytest.raises(DataFormatError, match=rf"{name}.*<object>_<trial>\.txt") as info:
        load_icub_grasp(tmp_path)
    assert info.value.path is not None and info.value.path.endswith(name)


def test_unknown_object(tmp_path: Path) -> None:
    _bad_file(tmp_path, "\n".join(_good_lines()), "teacup_1.txt")
    with pytest.raises(DataFormatError, match=r"teacup_1\.txt: expected an object among .*'teacup'"):
        load_icub_grasp(tmp_path)


def test_duplicate_trial(tmp_path: Path) -> None:
    _bad_file(tmp_path, "\n".join(_good_lines()), "book_1.txt")
    _bad_file(tmp_path, "\n".join(_good_lines()), "book_01.txt")
    with pytest.raises(DataFormatError, match=r"duplicate trial 1 of 'book'"):
        load_icub_grasp(tmp_path)


def test_empty_directory(tmp_path: Path) -> None:
    (tmp_path / "iCubGraspDataset").mkdir()
    with pytest.raises(DataFormatError, match=r"iCubGraspDataset: expected grasp files"):
        load_icub_grasp(tmp_path)


def test_only_unreliable_files(tmp_path: Path) -> None:
    _bad_file(tmp_path, "\n".join(_good_lines()), "full_coke_1.txt")
    with pytest.raises(DataFormatError, match=r"expected grasp files of the objects"):
        load_icub_grasp(tmp_path)
    assert len(load_icub_grasp(tmp_path, include_unreliable=True)) == 1


def test_not_a_directory(tmp_path: Path) -> None:
    path = _bad_file(tmp_path, "\n".join(_good_lines()))
    with pytest.raises(DataFormatError, match="expected the icub-grasp-soh folder"):
        load_icub_grasp(path)


def test_read_grasp_file_shapes(tmp_path: Path) -> None:
    *_, tac = _write(tmp_path, "lotion_1.txt", 4, 7)
    got = read_grasp_file(tmp_path / "lotion_1.txt")
    assert [g.shape for g in got] == [(4, 9), (4, 5), (4, 60)]
    np.testing.assert_array_equal(got[2], tac)


@pytest.mark.realdata
def test_real_dataset(shared_data: Path) -> None:
    src = shared_data / "icub-grasp-soh"
    if not src.is_dir():
        pytest.skip(f"{src} not found")
    ds = load_icub_grasp(src)
    assert len(ds.object_names) == 10 and "full_coke" not in ds.object_names
    assert len(ds) == 203
    counts = Counter(r.object for r in ds.records)
    assert counts["empty_coke"] == 21 and counts["none"] == 22 and counts["book"] == 20
    lengths = []
    for it in ds:
        T = it.signals["encoders"].n_timepoints
        assert it.signals["encoders"].samples.shape == (T, 9)
        assert it.signals["tactile"].samples.shape == (T, 60)
        assert it.signals["tactile_max"].samples.shape == (T, 5)
        lengths.append(T)
    assert min(lengths) == 4 and max(lengths) == 22  # full_coke has the longest, 24
    tac = np.concatenate([ds.interaction(i).signals["tactile"].samples for i in ("book_1", "lotion_5")])
    assert tac.min() >= 0 and tac.max() <= 255
    everything = load_icub_grasp(src, include_unreliable=True)
    assert len(everything) == 230 and len(everything.object_names) == 11
    assert sum(r.object == "full_coke" for r in everything.records) == 27


# -- bad inputs of the fault campaign (issue 16) ---------------------------------------
def test_symlink_loop_where_a_grasp_file_is_expected(grasp_root: Path) -> None:
    # It used to end in OSError: Too many levels of symbolic links.
    path = grasp_root / "iCubGraspDataset" / "blue_bear_1.txt"
    path.unlink()
    path.symlink_to(path.name)
    with pytest.raises(DataFormatError, match="expected a file, found a symbolic link loop") as info:
        load_icub_grasp(grasp_root)
    assert info.value.path == str(path)


def test_directory_named_like_a_grasp_file(grasp_root: Path) -> None:
    # It used to be skipped: a grasp vanished with exit status 0.
    path = grasp_root / "iCubGraspDataset" / "blue_bear_1.txt"
    path.unlink()
    path.mkdir()
    with pytest.raises(DataFormatError, match="expected a file, found a directory") as info:
        load_icub_grasp(grasp_root)
    assert info.value.path == str(path)


def test_other_subfolders_are_still_skipped(grasp_root: Path) -> None:
    (grasp_root / "iCubGraspDataset" / "notes").mkdir()
    assert len(load_icub_grasp(grasp_root)) == 4


def test_inner_folder_that_is_a_symlink_loop(grasp_root: Path) -> None:
    inner = grasp_root / "iCubGraspDataset"
    for p in inner.iterdir():
        p.unlink()
    inner.rmdir()
    inner.symlink_to(inner.name)
    with pytest.raises(DataFormatError, match="symbolic link loop") as info:
        load_icub_grasp(grasp_root)
    assert info.value.path == str(inner)


def test_trial_number_out_of_range(grasp_root: Path) -> None:
    # 1e20 as a trial used to pass and crash the Parquet write with OverflowError.
    inner = grasp_root / "iCubGraspDataset"
    (inner / "blue_bear_2.txt").rename(inner / "blue_bear_99999999999999999999.txt")
    with pytest.raises(DataFormatError, match="expected a trial number") as info:
        load_icub_grasp(grasp_root)
    assert Path(str(info.value.path)).name == "blue_bear_99999999999999999999.txt"
