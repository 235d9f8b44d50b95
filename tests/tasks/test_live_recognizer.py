import json
from pathlib import Path

import numpy as np
import pytest

from sensorimotor.data.synthetic import make_synthetic_recordings
from sensorimotor.errors import DataFormatError, SensorimotorError
from sensorimotor.models.saved import ARRAYS_FILE, MODEL_FILE
from sensorimotor.tasks.live_recognizer import InteractiveRecognizer


@pytest.fixture(scope="module")
def data():  # type: ignore[no-untyped-def]
    return make_synthetic_recordings(n_objects=4, behaviors=("lift", "drop"), n_trials=4, seed=2)


@pytest.fixture(scope="module")
def model(data):  # type: ignore[no-untyped-def]
    return InteractiveRecognizer.fit(data.select(trial=[1, 2, 3]), seed=0, som_shape=(3, 3), som_epochs=2)


def _streams(data, obj: str, behavior: str, trial: int) -> dict[str, np.ndarray]:  # type: ignore[no-untyped-def]
    it = data.interaction(f"{obj}/{behavior}/{trial}")
    return {m: s.samples for m, s in it.signals.items()}


def test_online_session_recognises_held_out_trials(data, model) -> None:  # type: ignore[no-untyped-def]
    assert model.behaviors == ["lift", "drop"] and set(model.modalities) == {"torque", "audio"}
    right = 0
    for obj in data.object_names:
        s = model.session()
        first, expected = s.suggest()
        assert first in ("lift", "drop") and set(expected) == {"lift", "drop"}
        s.observe(first, _streams(data, obj, first, 4))
        second, _ = s.suggest()
        assert second != first
        p = s.observe(second, _streams(data, obj, second, 4))
        assert p.shape == (4,) and np.isclose(p.sum(), 1.0)
        right += s.top(1)[0][0] == obj
        with pytest.raises(SensorimotorError, match="untried"):
            s.suggest()
    assert right >= 3


def test_unknown_context_is_refused(data, model) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(SensorimotorError, match="no trained context"):
        model.session().observe("shake", _streams(data, "o0", "lift", 4))


def test_save_load_round_trip_and_schema_checks(data, model, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    out = model.save(tmp_path / "m")
    again = InteractiveRecognizer.load(out)
    streams = _streams(data, "o1", "drop", 4)
    assert np.array_equal(model.contribution("drop", streams), again.contribution("drop", streams))
    meta = json.loads((out / MODEL_FILE).read_text())
    assert meta["kind"] == "sensorimotor.interactive-recognizer"
    with np.load(out / ARRAYS_FILE, allow_pickle=False) as z:
        assert all(z[k].dtype != object for k in z.files)

    bad = dict(meta, schema_version=99)
    (out / MODEL_FILE).write_text(json.dumps(bad))
    with pytest.raises(DataFormatError, match="schema_version"):
        InteractiveRecognizer.load(out)
    missing = dict(meta)
    del missing["classes"]
    (out / MODEL_FILE).write_text(json.dumps(missing))
    with pytest.raises(DataFormatError, match="classes"):
        InteractiveRecognizer.load(out)
    (out / MODEL_FILE).write_text("{not json")
    with pytest.raises(DataFormatError, match="JSON"):
        InteractiveRecognizer.load(out)
    # Numbers that would answer wrongly instead of failing: k = 0, a NaN or negative weight.
    (out / MODEL_FILE).write_text(json.dumps(dict(meta, k=0)))
    with pytest.raises(DataFormatError, match=r"k: an integer >= 1, found 0"):
        InteractiveRecognizer.load(out)
    for weight in ("NaN", "-1.0", '"heavy"'):
        text = json.dumps(meta).replace('"weight": ', '"weight": ' + weight + ', "was": ', 1)
        (out / MODEL_FILE).write_text(text)
        with pytest.raises(DataFormatError, match=r"contexts\[0\]\.weight: a finite number >= 0"):
            InteractiveRecognizer.load(out)
    (out / MODEL_FILE).write_text(json.dumps(meta))
    with np.load(out / ARRAYS_FILE, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    arrays.pop("ctx/lift/torque/codes")
    np.savez(out / ARRAYS_FILE, **arrays)
    with pytest.raises(DataFormatError, match="ctx/lift/torque/codes"):
        InteractiveRecognizer.load(out)
    with pytest.raises(DataFormatError, match="saved interactive recogniser"):
        InteractiveRecognizer.load(tmp_path / "nothing")


def test_unknown_behaviours_and_modalities_are_refused(data) -> None:  # type: ignore[no-untyped-def]
    from sensorimotor.errors import InvalidOptionError

    # A typo would otherwise be silently ignored (behaviours) or a KeyError (modalities).
    with pytest.raises(InvalidOptionError, match=r"behaviors='nope' is not one of: 'drop', 'lift'"):
        InteractiveRecognizer.fit(data, behaviors=["lift", "nope"])
    with pytest.raises(InvalidOptionError, match=r"modalities='nope' is not one of: 'audio', 'torque'"):
        InteractiveRecognizer.fit(data, modalities=["nope"])
    with pytest.raises(SensorimotorError, match="k=0: expected an integer >= 1"):
        InteractiveRecognizer.fit(data, k=0)


def _saved_parts(out: Path) -> tuple[dict, dict[str, np.ndarray]]:  # type: ignore[type-arg]
    meta = json.loads((out / MODEL_FILE).read_text())
    with np.load(out / ARRAYS_FILE, allow_pickle=False) as z:
        return meta, {k: z[k] for k in z.files}


def test_load_names_each_mismatch_of_model_and_arrays(model, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    out = model.save(tmp_path / "m")
    meta, arrays = _saved_parts(out)
    n_classes = len(meta["classes"])

    def refused(new_meta: dict, new_arrays: dict[str, np.ndarray], match: str) -> None:  # type: ignore[type-arg]
        (out / MODEL_FILE).write_text(json.dumps(new_meta))
        np.savez(out / ARRAYS_FILE, **new_arrays)
        with pytest.raises(DataFormatError, match=match):
            InteractiveRecognizer.load(out)

    refused(dict(meta, options={"no_such_option": 1}), arrays, "SequenceOptions")
    wrong_gap = json.loads(json.dumps(meta))
    wrong_gap["modalities"]["torque"]["gap"] = "wide"
    refused(wrong_gap, arrays, "gap")
    refused(meta, dict(arrays, **{"som/torque/weights": arrays["som/torque/weights"][:2]}), "som/torque")
    unknown_modality = json.loads(json.dumps(meta))
    unknown_modality["contexts"][0]["modality"] = "smell"
    refused(unknown_modality, arrays, r"contexts\[0\]\.modality")
    b, m = meta["contexts"][0]["behavior"], meta["contexts"][0]["modality"]
    refused(meta, dict(arrays, **{f"ctx/{b}/{m}/lengths": arrays[f"ctx/{b}/{m}/lengths"][None]}), "1-D array")
    refused(meta, dict(arrays, **{f"ctx/{b}/{m}/lengths": arrays[f"ctx/{b}/{m}/lengths"] + 1}), "matching sizes")
    refused(meta, dict(arrays, **{f"ctx/{b}/{m}/tokens": arrays[f"ctx/{b}/{m}/tokens"] * 0 + 99}), "tokens in")
    refused(meta, dict(arrays, **{f"ctx/{b}/{m}/codes": arrays[f"ctx/{b}/{m}/codes"] * 0 + n_classes}), "codes in")
    ob = meta["oof_behaviors"][0]
    refused(meta, dict(arrays, **{f"oof/{ob}/codes": arrays[f"oof/{ob}/codes"][:1]}), f"oof/{ob}")
    (out / MODEL_FILE).write_text(json.dumps(meta))
    (out / ARRAYS_FILE).write_bytes(b"not an npz archive")
    with pytest.raises(DataFormatError, match="npz archive"):
        InteractiveRecognizer.load(out)


def test_k_is_chosen_per_context_by_the_training_folds(data, model, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    from sensorimotor.models.classifiers import SELECTION_GRIDS

    assert all(ctx["k"] in SELECTION_GRIDS["knn"]["k"] for ctx in model.contexts.values())
    fixed = InteractiveRecognizer.fit(data.select(trial=[1, 2, 3]), k=3, seed=0, som_shape=(3, 3), som_epochs=2)
    assert all(ctx["k"] == 3 for ctx in fixed.contexts.values())
    # The chosen k is the leave-one-trial-out accuracy's best: no fixed k of the grid has a higher weight.
    for kk in SELECTION_GRIDS["knn"]["k"]:
        other = InteractiveRecognizer.fit(data.select(trial=[1, 2, 3]), k=kk, seed=0, som_shape=(3, 3), som_epochs=2)
        for key, ctx in model.contexts.items():
            assert ctx["weight"] >= other.contexts[key]["weight"]
    again = InteractiveRecognizer.load(model.save(tmp_path / "m"))
    assert {key: c["k"] for key, c in again.contexts.items()} == {key: c["k"] for key, c in model.contexts.items()}
    meta = json.loads((tmp_path / "m" / MODEL_FILE).read_text())
    meta["contexts"][0]["k"] = 0
    (tmp_path / "m" / MODEL_FILE).write_text(json.dumps(meta))
    with pytest.raises(DataFormatError, match=r"contexts\[0\]\.k"):
        InteractiveRecognizer.load(tmp_path / "m")
