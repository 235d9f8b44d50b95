"""Hostile saved models fail in one clean line (issue 27, item 7).

A saved model directory (``model.json`` + ``arrays.npz``) that is damaged or made to hurt -
an array header claiming petabytes, a zip bomb, JSON nested 200,000 deep, a field of the
wrong type, simulator settings that would run for hours - is refused by
:class:`~sensorimotor.tasks.active_model.ActiveModel` and
:class:`~sensorimotor.tasks.live_recognizer.InteractiveRecognizer` with one
:class:`~sensorimotor.errors.DataFormatError` naming the file and the key, and the CLI prints it
as one line (not its internal-error line). Every hostile file here is crafted by hand and small:
no test allocates or decompresses more than a few MiB.
"""

from __future__ import annotations

import io
import json
import shutil
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sensorimotor.cli import main
from sensorimotor.data import Dataset
from sensorimotor.data.synthetic import make_synthetic_recordings
from sensorimotor.errors import DataFormatError, SensorimotorError
from sensorimotor.models import saved
from sensorimotor.models.saved import ARRAYS_FILE, MODEL_FILE
from sensorimotor.tasks.active_model import ActiveModel, live_simulator
from sensorimotor.tasks.live_recognizer import InteractiveRecognizer

Meta = dict[str, Any]


@pytest.fixture(scope="module")
def dataset() -> Dataset:
    return make_synthetic_recordings(n_objects=3, behaviors=("lift", "drop"), n_trials=2, seed=3)


@pytest.fixture(scope="module")
def active_dir(dataset: Dataset, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A saved ActiveModel, fitted in about a second (fixed C, two trials)."""
    return ActiveModel.fit(dataset, query="object", C=1.0, seed=0).save(tmp_path_factory.mktemp("active") / "m")


@pytest.fixture(scope="module")
def recognizer_dir(dataset: Dataset, tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A saved InteractiveRecognizer (a 2 x 2 SOM, one epoch)."""
    model = InteractiveRecognizer.fit(dataset, k=1, som_shape=(2, 2), som_epochs=1, seed=0)
    return model.save(tmp_path_factory.mktemp("recognizer") / "m")


def _copy(template: Path, tmp_path: Path) -> Path:
    return Path(shutil.copytree(template, tmp_path / "model"))


def _edit(d: Path, edit: Callable[[Meta], None]) -> Path:
    meta = json.loads((d / MODEL_FILE).read_text())
    edit(meta)
    (d / MODEL_FILE).write_text(json.dumps(meta))
    return d


def _npy(shape: tuple[int, ...], descr: str, body: bytes) -> bytes:
    """A .npy file whose (valid) header declares ``shape`` and ``descr``, followed by ``body``."""
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, {"descr": descr, "fortran_order": False, "shape": shape})
    return buf.getvalue() + body


def _rewrite_npz(d: Path, members: dict[str, bytes]) -> Path:
    """``arrays.npz`` of ``d`` with the members ``members`` (name -> raw bytes) replacing or joining its own."""
    npz = d / ARRAYS_FILE
    with zipfile.ZipFile(npz) as zf:
        kept = {i.filename: zf.read(i) for i in zf.infolist() if i.filename not in members}
    with zipfile.ZipFile(npz, "w", zipfile.ZIP_DEFLATED) as zf:
        for name, data in {**kept, **members}.items():
            zf.writestr(name, data)
    return npz


def _refused(load: Callable[[Path], Any], d: Path, match: str) -> DataFormatError:
    with pytest.raises(DataFormatError, match=match) as info:
        load(d)
    assert "\n" not in str(info.value)
    return info.value


# -- 1. arrays.npz: sizes bounded before anything is read ------------------------------------
def test_an_array_header_claiming_a_huge_shape_is_refused_before_allocating(active_dir: Path, tmp_path: Path) -> None:
    # 2**50 int64 (8 PiB) declared, 8 bytes held: np.load allocated the declared array (MemoryError).
    d = _copy(active_dir, tmp_path)
    _rewrite_npz(d, {"train_codes.npy": _npy((2**50,), "<i8", bytes(8))})
    err = _refused(ActiveModel.load, d, r"arrays\.npz: train_codes: 9007199254740992 bytes of data as its header")
    assert "found 8" in str(err)


def test_a_zip_bomb_is_refused_from_the_zip_directory(
    active_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    # 8 MiB of zeros deflate to a few KiB; with the bound at 1 MiB it is refused before any of it
    # is decompressed (the real bound, 2 GiB, refuses a 4 GB bomb the same way).
    monkeypatch.setattr(saved, "MAX_ARRAY_BYTES", 2**20, raising=False)
    d = _copy(active_dir, tmp_path)
    npz = _rewrite_npz(d, {})
    with zipfile.ZipFile(npz, "a", zipfile.ZIP_DEFLATED) as zf, zf.open("bomb.npy", "w") as member:
        member.write(_npy((8 * 2**20,), "|u1", b""))
        for _ in range(8):
            member.write(bytes(2**20))
    assert npz.stat().st_size < 100_000
    _refused(ActiveModel.load, d, r"arrays\.npz: at most 1048576 bytes of arrays \(uncompressed, all together\)")


@pytest.mark.parametrize(
    ("members", "match"),
    [
        # An object array would need a pickle; it is refused from its header.
        (
            {"train_codes.npy": _npy((2,), "|O", bytes(16))},
            r"train_codes: an array of plain values .*\(no objects\), found dtype object",
        ),
        # A member that is no array: np.load read it whole (and returned bytes, not an array).
        ({"notes.txt": b"hello"}, r"arrays\.npz: notes\.txt: a \.npy member"),
        # A header declaring other bytes than its member holds.
        ({"train_codes.npy": _npy((100,), "<i8", bytes(8))}, r"train_codes: 800 bytes of data as its header declares"),
    ],
)
def test_other_hostile_members_are_refused(active_dir: Path, tmp_path: Path, members: dict, match: str) -> None:  # type: ignore[type-arg]
    d = _copy(active_dir, tmp_path)
    _rewrite_npz(d, members)
    _refused(ActiveModel.load, d, match)


def test_a_bare_npy_file_is_not_an_npz_archive(active_dir: Path, tmp_path: Path) -> None:
    # np.load returned an ndarray, and the `with` around it failed (an internal error).
    d = _copy(active_dir, tmp_path)
    (d / ARRAYS_FILE).write_bytes(_npy((1,), "<f8", bytes(8)))
    _refused(ActiveModel.load, d, r"arrays\.npz: a NumPy \.npz archive of plain arrays")


# -- 2. model.json: bounded size, no RecursionError, no int-conversion ValueError ----------------
LOADERS = {"active": ActiveModel.load, "recognizer": InteractiveRecognizer.load}


@pytest.mark.parametrize("kind", list(LOADERS))
@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[" * 200_000 + "]" * 200_000, "JSON nested less deeply"),
        ('{"kind": ' + "7" * 5000 + "}", "JSON with integers of at most 4300 digits"),
    ],
    ids=["deep", "long-int"],
)
def test_hostile_json_is_refused(
    kind: str, text: str, match: str, active_dir: Path, recognizer_dir: Path, tmp_path: Path
) -> None:
    d = _copy(active_dir if kind == "active" else recognizer_dir, tmp_path)
    (d / MODEL_FILE).write_text(text)
    _refused(LOADERS[kind], d, rf"model\.json: {match}")


def test_model_json_is_bounded_before_it_is_read(
    recognizer_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(saved, "MAX_JSON_BYTES", 1000, raising=False)
    d = _copy(recognizer_dir, tmp_path)
    size = (d / MODEL_FILE).stat().st_size
    _refused(InteractiveRecognizer.load, d, rf"model\.json: at most 1000 bytes of JSON .*, found {size}")


# -- 3. every field the loaders use is type- and range-checked --------------------------------
def _set(path: str, value: Any) -> Callable[[Meta], None]:
    """An edit setting ``meta[a][b]...`` (``path`` "a.b", list indices as numbers) to ``value``."""

    def edit(meta: Meta) -> None:
        *parents, last = [int(p) if p.isdigit() else p for p in path.split(".")]
        obj: Any = meta
        for p in parents:
            obj = obj[p]
        obj[last] = value

    return edit


GENERATION = {"preset": "demo", "seed": 0, "n_objects": 3, "config_overrides": {}}


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (_set("costs.lift", "cheap"), r"costs\.lift: a finite number > 0, found 'cheap'"),  # was a raw ValueError
        (_set("costs.lift", -1.0), r"costs\.lift: a finite number > 0"),
        (_set("costs.lift", 10**400), r"costs\.lift: a finite number > 0"),
        (_set("training.generation", ["demo", 0]), r"training\.generation: a value of type dict"),  # AttributeError
        (_set("training.generation", dict(GENERATION, seed="zero")), r"training\.generation\.seed"),
        (_set("training.generation", {"preset": "demo"}), r"training\.generation\.seed: this field"),
        (_set("training.trials", ["one"]), r"training\.trials: a list of int values"),
        (_set("classes", [1, 2, 3]), r"classes: a list of str values"),
        (_set("classes", ["o0", "o0", "o1"]), "classes: at least two distinct names"),
        (_set("answers", {"o0": 7}), "answers: an object of str values"),
        (_set("fixed_order", ["lift", "nope"]), r"fixed_order: each of \['drop', 'lift'\] once"),
        (_set("n_bins", 10**9), r"n_bins: an integer in \[1, 10000\], found 1000000000"),
        (_set("buckets", 0), "buckets: an integer >= 1, found 0"),
        (_set("contexts.0.rate", 1e12), r"contexts \(lift/torque\): rate: null or a number in \(0, 1e\+06\]"),
        (_set("temperatures", [1.0, 10**400, 1.0]), "temperatures"),  # was an OverflowError
    ],
)
def test_active_model_fields_are_checked(
    active_dir: Path, tmp_path: Path, edit: Callable[[Meta], None], match: str
) -> None:
    d = _edit(_copy(active_dir, tmp_path), edit)
    _refused(ActiveModel.load, d, rf"model\.json: {match}")


def _set_som_meta(meta: Meta) -> None:
    meta["modalities"]["torque"]["som"]["n_train_vectors"] = float("inf")  # JSON Infinity: an OverflowError


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (_set("modalities.torque.rate", "fast"), r"modalities\.torque\.rate: a finite number in \(0, 1e\+06\]"),
        (_set("modalities.torque.rate", 1e12), r"modalities\.torque\.rate"),
        (_set("modalities.torque.gap", float("nan")), r"modalities\.torque\.gap: a finite number >= 0"),
        (_set("modalities.torque", ["som"]), r"modalities\.torque: a value of type dict"),
        (_set("classes", [["o0"], "o1", "o2"]), "classes: a list of str values"),
        (_set("k", 10**12), r"k: an integer in \[1, 100000\]"),
        (_set("contexts.0.k", 10**12), r"contexts\[0\]\.k: null or an integer in \[1, 100000\]"),
        (_set("options.spike_width", "wide"), r"options\.spike_width: an integer in \[0, 200\] .*found 'wide'"),
        (_set("options.smooth_width", 2.5), r"options\.smooth_width: an integer in \[0, 100000\]"),
        (_set("options.hop_s", 1e-9), r"options\.hop_s: a number in \[0\.001, 0\.1\] \(seconds between"),
        (_set("options.n_bins", 10**9), r"options\.n_bins: an integer in \[1, 4096\]"),
        (_set("oof_behaviors", [1]), "oof_behaviors: a list of str values"),
    ],
)
def test_recognizer_fields_are_checked(
    recognizer_dir: Path, tmp_path: Path, edit: Callable[[Meta], None], match: str
) -> None:
    d = _edit(_copy(recognizer_dir, tmp_path), edit)
    _refused(InteractiveRecognizer.load, d, rf"model\.json: {match}")


def test_recognizer_som_and_codes_are_checked(recognizer_dir: Path, tmp_path: Path) -> None:
    d = _edit(_copy(recognizer_dir, tmp_path), _set_som_meta)
    _refused(InteractiveRecognizer.load, d, r"arrays\.npz: som/torque: a SOM matching model\.json")
    d = _copy(recognizer_dir, tmp_path / "codes")
    _rewrite_npz(d, {"oof/lift/codes.npy": _npy((6,), "<i8", np.full(6, 99, dtype="<i8").tobytes())})
    _refused(InteractiveRecognizer.load, d, r"arrays\.npz: oof/lift/codes: object codes in \[0, 3\)")


# -- 4. what a model asks of the live simulator is bounded when it is loaded --------------------
@pytest.mark.parametrize(
    ("change", "match"),
    [
        # 1e4 s of settling made explore run for minutes; 1e6 asked for 26 GiB.
        (
            {"config_overrides": {"settle_time": 1e4}},
            r"config_overrides\.settle_time: a number in \[0, 10\] "
            r"\(seconds simulated before every interaction\), found 10000\.0",
        ),
        ({"config_overrides": {"settle_time": 1e6}}, r"config_overrides\.settle_time: .*found 1000000\.0"),
        ({"config_overrides": {"audio_rate": 1e9}}, r"config_overrides\.audio_rate: a number in \[1000, 192000\]"),
        ({"config_overrides": {"move_time": [2.0, 1e5]}}, r"config_overrides\.move_time: a number \(each\) in"),
        ({"config_overrides": {"max_behaviors": 2.5}}, r"config_overrides\.max_behaviors: an integer in \[1, 50\]"),
        ({"config_overrides": {"pause": "long"}}, r"config_overrides\.pause: a number in \[0, 5\]"),
        ({"config_overrides": {"modalities": [{"a": [1]}]}}, r"config_overrides\.modalities: a number, string"),
        ({"config_overrides": []}, r"config_overrides: a value of type dict"),
        ({"n_objects": 10**9}, r"n_objects: an integer in \[1, 10000\] \(objects"),
    ],
)
def test_simulator_settings_of_a_model_are_bounded(active_dir: Path, tmp_path: Path, change: Meta, match: str) -> None:
    d = _edit(_copy(active_dir, tmp_path), _set("training.generation", dict(GENERATION, **change)))
    _refused(ActiveModel.load, d, rf"model\.json: training\.generation\.{match}")


def test_a_simulated_model_within_the_limits_loads_as_it_was_saved(active_dir: Path, tmp_path: Path) -> None:
    generation = dict(GENERATION, config_overrides={"settle_time": 0.3, "speed_std": 0.05, "lift_to": 0.35})
    d = _edit(_copy(active_dir, tmp_path), _set("training.generation", generation))
    model = ActiveModel.load(d)
    assert model.training["generation"] == generation
    with pytest.raises(SensorimotorError, match="trained on data simulated by preset 'demo'"):
        live_simulator(model, "sinapov2011", seed=0)
    # And a model saved by fit (no generation) still loads unchanged.
    assert ActiveModel.load(active_dir).training["generation"] is None


# -- the command line: one line naming the file, not the internal-error line ------------------
@pytest.mark.parametrize("command", ["explore", "recognize"])
def test_the_cli_prints_one_line_naming_the_file(
    command: str, active_dir: Path, recognizer_dir: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    if command == "explore":  # a MemoryError before
        d = _copy(active_dir, tmp_path)
        _rewrite_npz(d, {"train_codes.npy": _npy((2**50,), "<i8", bytes(8))})
        argv, bad = ["explore", "--model", str(d), "--scene", "demo", "--out", str(tmp_path / "out")], d / ARRAYS_FILE
    else:  # a RecursionError before
        d = _copy(recognizer_dir, tmp_path)
        (d / MODEL_FILE).write_text("[" * 200_000 + "]" * 200_000)
        argv, bad = (
            ["model", "recognize", str(d), "--data", str(tmp_path), "--object", "o0", "--trial", "1"],
            d / MODEL_FILE,
        )
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {bad}: ") and err.count("\n") == 1
    assert "--debug" not in err and "Error:" not in err
