"""What each experiment needs of a dataset: declared requirements, checked before any work."""

from __future__ import annotations

import dataclasses
import json
import pickle
from collections.abc import Iterable, Mapping
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from sensorimotor.data import DatasetInfo, Interaction, ObjectInfo, Signal
from sensorimotor.data.dataset import Dataset
from sensorimotor.data.records import Quantity
from sensorimotor.data.store import save_dataset
from sensorimotor.data.synthetic import make_synthetic_dataset, make_synthetic_recordings
from sensorimotor.errors import DataRequirementError
from sensorimotor.experiments import EXPERIMENTS, get_experiment
from sensorimotor.experiments.requirements import (
    Condition,
    ContextsHold,
    DistinctValues,
    EnoughCategories,
    EnoughObjects,
    InteractionMetadata,
    KnownNames,
    ModalitiesHold,
    NumericProperties,
    ObjectsPerCategory,
    Requirement,
    SelectedContexts,
    SessionsPerObject,
    check_requirements,
    experiment_readiness,
    render_readiness,
)
from sensorimotor.experiments.runner import CHECKPOINT_DIR, run_experiment
from sensorimotor.tasks.fit_detection import make_synthetic_trials


# -- tiny datasets ----------------------------------------------------------------------------
def _rebuilt(
    ds: Dataset,
    *,
    keep: Iterable[str] | None = None,
    metadata: Mapping[str, Any] | None = None,
    objects: Iterable[ObjectInfo] | None = None,
) -> Dataset:
    """``ds`` with only the objects ``keep``, ``metadata`` on every interaction, or other objects."""
    wanted = set(keep) if keep is not None else None
    items = [
        dataclasses.replace(it, metadata=dict(metadata or {})) for it in ds if wanted is None or it.object in wanted
    ]
    infos = (
        list(objects) if objects is not None else [o for o in ds.objects.values() if wanted is None or o.name in wanted]
    )
    return Dataset.from_interactions(items, infos, info=ds.info)


def _shape_sorter(*, entries: bool = True) -> Dataset:
    """18 short explore trials of 9 block-in-hole objects, 6 with an entry (koonce's data)."""
    trials = make_synthetic_trials(2, rate=50.0, duration=40.0, seed=0)
    joints = tuple(f"joint{i}" for i in range(1, 8))
    interactions = [
        Interaction(
            id=t.id,
            object=t.object,
            behavior="explore",
            trial=int(t.id.rsplit("/", 1)[1]),
            signals={"torque": Signal(t.stream, t.rate, joints, ("N*m",) * 7)},
            metadata={"entry_time": t.entry_time} if entries else {},
        )
        for t in trials
    ]
    objects = [
        ObjectInfo(o, o.split("-in-")[0], {"block": o.split("-in-")[0], "hole": o.split("-in-")[1]})
        for o in dict.fromkeys(t.object for t in trials)
    ]
    return Dataset.from_interactions(interactions, objects, info=DatasetInfo(name="tiny-shape-sorter"))


def _problems(name: str, ds: Dataset, **overrides: Any) -> list[str]:
    exp = get_experiment(name)
    return [p.message for p in exp.data_problems(ds, exp.make_config(overrides))]


def _titles(name: str, ds: Dataset, **overrides: Any) -> list[str]:
    exp = get_experiment(name)
    return [p.requirement for p in exp.data_problems(ds, exp.make_config(overrides))]


@pytest.fixture(scope="module")
def plain() -> Dataset:
    """2 categories of 2 objects, lift and shake, 3 trials, torque streams and audio features."""
    return make_synthetic_dataset(seed=0)


# -- the generic requirements -------------------------------------------------------------------
def test_known_names(plain: Dataset) -> None:
    req = KnownNames("behaviors", "behavior")
    assert req.check(plain, SimpleNamespace(behaviors=None)) is None
    assert req.check(plain, SimpleNamespace(behaviors=["shake", "lift"])) is None
    p = req.check(plain, SimpleNamespace(behaviors=["lift", "press", "poke"]))
    assert p is not None and p.requirement == "KnownNames"
    assert p.message == (
        "behaviors=['lift', 'press', 'poke']: 'press', 'poke' are not behaviours of the dataset; "
        "expected some of: lift, shake (--set behaviors=...)"
    )
    one = KnownNames("procedure", "behavior").check(plain, SimpleNamespace(procedure="grasp"))
    assert one is not None and "'grasp' is not a behaviour" in one.message and "expected one of" in one.message


def test_contexts_and_modalities(plain: Dataset) -> None:
    features = make_synthetic_dataset(streams=False, seed=0)
    streams = SelectedContexts(lambda ds, c: ds.contexts(), holding="streams", fix="import the recordings")
    assert streams.check(plain, None) is None
    p = streams.check(features, None)
    assert p is not None and p.message == (
        "no (behaviour, modality) context with streams is left after the behaviors/modalities selection "
        "(the dataset's: none); import the recordings"
    )
    hold = ContextsHold(lambda ds, c: [("lift", "audio"), ("poke", "audio"), ("shake", "torque")], holding="features")
    p = hold.check(plain, None)
    assert p is not None and p.message.startswith(
        "context poke/audio is not in the dataset, and context shake/torque has no feature vectors"
    )
    two = ContextsHold(lambda ds, c: [("poke", "audio"), ("tap", "audio")]).check(plain, None)
    assert two is not None and two.message.startswith("contexts poke/audio, tap/audio are not in the dataset")
    mods = ModalitiesHold("modalities", "streams", fix="--set modalities")
    assert mods.check(plain, SimpleNamespace(modalities=["torque"])) is None
    p = mods.check(plain, SimpleNamespace(modalities=["torque", "audio"]))
    assert p is not None and "modality 'audio' holds no streams (modalities with streams: torque)" in p.message


def test_counts(plain: Dataset) -> None:
    single = make_synthetic_dataset(n_categories=3, objects_per_category=1, seed=0)
    assert EnoughObjects(4).check(plain, None) is None
    p = EnoughObjects(5, because="five").check(plain, None)
    assert p is not None and p.message == "4 objects with interactions: at least 5 needed (five)"
    assert EnoughCategories(lambda c: c.n).check(plain, SimpleNamespace(n=2)) is None
    p = EnoughCategories(lambda c: c.n, because=lambda c: f"n={c.n}").check(plain, SimpleNamespace(n=3))
    assert p is not None and p.message == "2 categories of objects: at least 3 needed (n=3)"
    assert ObjectsPerCategory(2).check(plain, None) is None
    p = ObjectsPerCategory(2, because="the folds").check(single, None)
    assert p is not None and p.message == (
        "3 of 3 categories have fewer than 2 objects (c0: 1, c1: 1, c2: 1); the folds need 2 per category"
    )
    # only the categories asked for, in the contexts asked for
    assert ObjectsPerCategory(2, categories=lambda ds, c: []).check(single, None) is None
    p = ObjectsPerCategory(2, contexts=lambda ds, c: [("shake", "audio")], categories=lambda ds, c: ["c1"]).check(
        single, None
    )
    assert p is not None and p.message == "1 of 1 category have fewer than 2 objects in context shake/audio (c1: 1)"


def test_sessions_properties_and_metadata(plain: Dataset) -> None:
    sessions = SessionsPerObject(
        3, sessions=lambda ds, c: [(r.object, r.trial) for r in ds.records if r.behavior == "lift"]
    )
    assert sessions.check(plain, None) is None
    p = SessionsPerObject(4, sessions=lambda ds, c: {(r.object, r.trial) for r in ds.records}).check(plain, None)
    assert p is not None and p.message == "object 'c0_o0' has 3 sessions in every selected context: at least 4 needed"
    numeric = NumericProperties(lambda ds, c: c.concepts, option="concepts")
    assert numeric.check(plain, SimpleNamespace(concepts=["weight"])) is None
    p = numeric.check(plain, SimpleNamespace(concepts=["material"]))
    assert p is not None and "'material' is not a numeric object property" in p.message and "weight" in p.message
    p = numeric.check(plain, SimpleNamespace(concepts=[]))
    assert p is not None and p.message.startswith("concepts: no property to use")
    distinct = DistinctValues(lambda ds, c: ["weight", "material"], 4)
    assert distinct.check(plain, None) is None
    p = DistinctValues(lambda ds, c: ["weight"], 5).check(plain, None)
    assert p is not None and p.message == "property 'weight' has 4 distinct values among the objects: at least 5 needed"
    meta = InteractionMetadata("entry_time", lambda ds, c: ds.records, because="when it entered")
    assert meta.check(_rebuilt(plain, metadata={"entry_time": None}), None) is None
    p = meta.check(plain, None)
    assert p is not None and p.message == (
        "interaction 'c0_o0/lift/1' (and 23 more) has no 'entry_time' metadata: when it entered"
    )


def test_a_check_that_raises_our_error_is_a_problem_and_unknown_names_make_selections_moot(plain: Dataset) -> None:
    from sensorimotor.errors import SensorimotorError

    def boom(ds: Dataset, config: Any) -> str | None:
        raise SensorimotorError("n_splits=1: need at least 2 objects in some category\nsecond line")

    problems = check_requirements(
        [
            KnownNames("behaviors", "behavior"),
            SelectedContexts(lambda ds, c: []),  # moot: the unknown name says why nothing is selected
            Condition("boom", "never", boom),
        ],
        plain,
        SimpleNamespace(behaviors=["poke"]),
    )
    assert [p.requirement for p in problems] == ["KnownNames", "boom"]
    assert problems[1].message == "n_splits=1: need at least 2 objects in some category"


def test_every_experiment_declares_frozen_described_requirements() -> None:
    for name in EXPERIMENTS:
        reqs = get_experiment(name).requirements()
        assert reqs, name
        for r in reqs:
            assert isinstance(r, Requirement) and dataclasses.is_dataclass(r)
            text = r.describe()
            assert text and "\n" not in text
            with pytest.raises(dataclasses.FrozenInstanceError):
                r.fix = "x"  # type: ignore[misc]


# -- each experiment's requirements failing -------------------------------------------------
def test_recognition_requirements(plain: Dataset) -> None:
    assert _problems("recognition", plain) == []
    assert _titles("recognition", plain, behaviors=["poke"]) == ["KnownNames"]
    assert _titles("recognition", plain, modalities=["audio"], max_behaviors=1) == []
    # one object per category: no object fold
    single = make_synthetic_dataset(n_categories=2, objects_per_category=1, seed=0)
    (p,) = _problems("recognition", single)
    assert p.startswith("target='category': the object folds need a category with at least 2 objects")
    assert "--set target=object" in p and _problems("recognition", single, target="object") == []
    # a category with one object: a training fold of logistic regression has one class
    uneven = _rebuilt(make_synthetic_dataset(objects_per_category=3, seed=0), keep=["c0_o0", "c0_o1", "c0_o2", "c1_o0"])
    (p,) = _problems("recognition", uneven)
    assert "a training fold holds a single category; classifier='logreg' needs two" in p
    # one trial: no trial fold
    (p,) = _problems("recognition", make_synthetic_dataset(n_trials=1, seed=0), target="object")
    assert p.startswith("target='object': the trial folds need at least 2 distinct trials")
    # k of knn, and the svm's calibration rows
    (p,) = _problems("recognition", plain, classifier="knn", k=7)
    assert p.startswith("k=7: expected at most 6, the fewest training rows of a fold") and "--set k=6" in p
    (p,) = _problems("recognition", plain, classifier="svm")
    assert p.startswith("classifier='svm': its probability calibration (5-fold) needs 5 training rows")


def test_sinapov2011_requirements(plain: Dataset) -> None:
    recordings = make_synthetic_recordings(n_objects=4, n_trials=3, seed=0)
    assert _problems("sinapov2011", recordings) == []
    (p,) = _problems("sinapov2011", make_synthetic_dataset(streams=False, seed=0))
    assert p.startswith("no (behaviour, modality) context with streams is left") and "csv-wav" in p
    assert _titles("sinapov2011", plain, modalities=["audio"]) == ["ModalitiesHold", "SelectedContexts"]
    (p,) = _problems("sinapov2011", recordings, object_counts=[5, 10])
    assert p.startswith("object_counts [5, 10]: expected sizes from 2 to the 4 objects")
    (p,) = _problems("sinapov2011", make_synthetic_recordings(n_objects=4, n_trials=1, seed=0))
    assert p.startswith("context lift/torque has 1 distinct trial(s): the trial folds need 2")
    (p,) = _problems("sinapov2011", recordings, folds=4)
    assert "the trial folds need 4 (folds); --set folds=3" in p


def test_tatiya2019_requirements() -> None:
    ds = make_synthetic_dataset(n_categories=6, objects_per_category=3, streams=False, seed=4)
    tiny = {"modalities": ["audio"], "n_held_out": 2, "shared_counts": [1, 4]}
    assert _problems("tatiya2019", ds, **tiny) == []
    # the default asks for 5 + 15 categories
    (p,) = _problems("tatiya2019", ds, modalities=["audio"])
    assert p.startswith("6 categories of objects: at least 20 needed (n_held_out=5 source-only ones")
    assert "shared_counts" in p
    # streams only: the projected contexts hold no feature vectors
    streams = make_synthetic_dataset(n_categories=6, objects_per_category=3, features=False, seed=4)
    assert _titles("tatiya2019", streams, **dict(tiny, modalities=["torque"])) == ["ContextsHold"]
    assert "no projections selected" in _problems("tatiya2019", ds, **dict(tiny, modalities=["haptic"]))[0]
    # one object per category: the object folds inside the source-only categories train on nothing
    single = make_synthetic_dataset(n_categories=6, objects_per_category=1, streams=False, seed=4)
    (p,) = _problems("tatiya2019", single, **tiny)
    assert p.startswith("repetition 0, lift-audio->shake-audio: object fold 0 of the source-only categories trains")
    assert "the svm needs two" in p
    assert "trains on 0 target and 0 source rows" in _problems("tatiya2019", single, **tiny, classifiers=["knn"])[0]
    # a category with one object: one fold, trained on the other categories: with one other, the svm
    # fails in the draw that holds c0 out (repetition 6; with no check, its unit raises a ValueError)
    fewer = _rebuilt(ds, keep=[o for o in ds.object_names if o not in ("c0_o1", "c0_o2")])
    (p,) = _problems("tatiya2019", fewer, **tiny)
    assert p.startswith(
        "repetition 6, lift-audio->shake-audio: object fold 0 of the source-only categories trains on 1"
    )
    assert _problems("tatiya2019", fewer, **dict(tiny, n_held_out=3, shared_counts=[1, 3])) == []
    # a projection within one behaviour leaves its target no other behaviour to concatenate
    one = make_synthetic_dataset(n_categories=6, objects_per_category=3, behaviors=("lift",), seed=4)
    (p,) = _problems("tatiya2019", one, **dict(tiny, modalities=["audio"], projections=["lift-audio->lift-audio"]))
    assert p.startswith("concatenated_sources: target lift-audio has no selected context of another behaviour")


def test_higy2016_requirements(plain: Dataset) -> None:
    ds = make_synthetic_dataset(behaviors=("grasp", "lift"), n_trials=4, seed=0)
    assert _problems("higy2016", ds, n_test_sessions=2) == []
    (p,) = _problems("higy2016", ds)
    assert p.startswith("object 'c0_o0' has 4 sessions in every selected context: n_test_sessions=9 needs at least 11")
    assert "--set n_test_sessions=N" in p
    assert _titles("higy2016", plain, n_test_sessions=1) == ["KnownNames"]  # procedure grasp
    assert _titles("higy2016", ds, n_test_sessions=2, modalities=["torqe"]) == ["KnownNames", "procedure contexts"]
    one = _rebuilt(ds, keep=["c0_o0"])
    assert _titles("higy2016", one, n_test_sessions=2) == ["EnoughObjects"]


def test_sinapov2016_requirements() -> None:
    def objects(values: list[float], unit: str = "g") -> list[ObjectInfo]:
        return [
            ObjectInfo(f"c{k}_o{j}", f"c{k}", {"weight": Quantity(values[2 * k + j], unit), "material": "wood"})
            for k in range(3)
            for j in range(2)
        ]

    base = make_synthetic_dataset(n_categories=3, objects_per_category=2, seed=0)
    spread = _rebuilt(base, objects=objects([10.0, 70.0, 130.0, 190.0, 250.0, 310.0]))
    tiny = {"series_length": 3, "n_positive": 5, "n_negative": 5}
    assert _problems("sinapov2016", spread, **tiny) == []
    # seven objects per series from six weights: too few
    (p,) = _problems("sinapov2016", spread, **dict(tiny, series_length=7))
    assert p.startswith("property 'weight' has 6 distinct values among the objects: at least 7 needed")
    # 10 to 310 g: no two steps of more than 200 g
    (p,) = _problems("sinapov2016", spread, **dict(tiny, thresholds={"weight": 200.0}))
    assert p.startswith("thresholds: no series of 3 objects increases in weight by more than 200 g") and "lower" in p
    assert _titles("sinapov2016", spread, **dict(tiny, concepts=["material"])) == ["NumericProperties"]
    assert _titles("sinapov2016", spread, **dict(tiny, thresholds={"height": 1.0})) == ["thresholds"]
    # a unit the paper's 50 g cannot be converted to
    odd = _rebuilt(base, objects=objects([10.0, 70.0, 130.0, 190.0, 250.0, 310.0], unit="N"))
    (p,) = _problems("sinapov2016", odd, **tiny)
    assert "concept 'weight' (unit 'N') has no paper threshold to convert" in p
    assert _problems("sinapov2016", odd, **dict(tiny, thresholds={"weight": 30.0})) == []
    assert _titles(
        "sinapov2016", spread, **dict(tiny, behaviors=["lift"], modalities=["torque"], only_in={"torque": ["shake"]})
    ) == ["SelectedContexts"]


def test_koonce_requirements(plain: Dataset) -> None:
    sorter = _shape_sorter()
    assert _problems("koonce", sorter) == []
    (p,) = _problems("koonce", plain)
    assert p.startswith(
        "context explore/torque is not in the dataset (contexts with streams: lift/torque, shake/torque)"
    )
    # no entry times: one problem, not one per count that depends on them
    (p,) = _problems("koonce", _shape_sorter(entries=False))
    assert p.startswith("interaction ") and "has no 'entry_time' metadata" in p
    (p,) = _problems("koonce", sorter, n_folds=7)
    assert p.startswith("6 trial(s) with an entry: n_folds=7 needs at least that many")
    # entries on one block shape only: that shape's held-out detector has no fit to learn
    one_shape = Dataset.from_interactions(
        [
            dataclasses.replace(
                it, metadata={"entry_time": it.metadata["entry_time"] if it.object.startswith("circle") else None}
            )
            for it in sorter
        ],
        sorter.objects.values(),
    )
    assert _titles("koonce", one_shape, n_folds=2) == ["held-out shape"]


def test_requirements_read_no_array() -> None:
    class NoArrays:
        def load_signal(self, interaction_id: str, modality: str) -> Signal:
            raise AssertionError("a requirement read a stream")

        def load_features(self, behavior: str, modality: str) -> Mapping[str, np.ndarray]:
            raise AssertionError("a requirement read feature vectors")

        def array_stats(self, interaction_id: str, modality: str, kind: str) -> tuple[str, int]:
            raise AssertionError("a requirement read an array's stats")

    for ds in (make_synthetic_dataset(seed=0), _shape_sorter()):
        index = Dataset(
            info=ds.info,
            objects=ds.objects,
            records=ds.records,
            modalities=ds.modality_specs,
            properties=ds.property_specs,
            source=NoArrays(),
        )
        assert [r.experiment for r in experiment_readiness(index)] == sorted(EXPERIMENTS)


# -- the runner and `data info` -------------------------------------------------------------
def test_the_runner_fails_before_any_work_listing_every_problem(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    from sensorimotor.experiments.recognition import RecognitionExperiment

    def no_work(*args: object, **kwargs: object) -> None:
        raise AssertionError("a unit was made")

    monkeypatch.setattr(RecognitionExperiment, "units", no_work)
    monkeypatch.setattr(RecognitionExperiment, "run_unit", no_work)
    data = save_dataset(make_synthetic_dataset(n_categories=2, objects_per_category=1, seed=0), tmp_path / "ds")
    out = tmp_path / "runs" / "out"
    with pytest.raises(DataRequirementError) as info:
        run_experiment(
            "recognition", data, out, scheduler="serial", overrides={"behaviors": ["poke"], "classifier": "svm"}
        )
    err = info.value
    assert len(err.problems) == 1 and "'poke' is not a behaviour" in err.problems[0]
    with pytest.raises(DataRequirementError) as info:
        run_experiment("recognition", data, out, scheduler="serial", overrides={"modalities": ["audio"]})
    text = str(info.value)
    assert "\n" not in text and text.startswith(f"{data}: cannot run recognition: target='category'")
    assert not out.exists() and not (out / CHECKPOINT_DIR).exists() and not out.parent.exists()
    # two unmet requirements: both named, in one line
    with pytest.raises(DataRequirementError) as info:
        run_experiment(
            "sinapov2011", data, out, scheduler="serial", overrides={"modalities": ["audio"], "object_counts": [3]}
        )
    assert len(info.value.problems) == 3 and str(info.value).count("; ") >= 2
    assert not out.parent.exists()
    # it comes back from a worker process as itself
    again = pickle.loads(pickle.dumps(info.value))
    assert (
        type(again) is DataRequirementError and again.problems == info.value.problems and str(again) == str(info.value)
    )


def test_a_runnable_run_is_unchanged_by_the_checks(tmp_path: Path) -> None:
    data = save_dataset(make_synthetic_dataset(n_categories=2, objects_per_category=3, seed=1), tmp_path / "ds")
    res = run_experiment("recognition", data, tmp_path / "out", scheduler="serial", overrides={"max_behaviors": 1})
    # 2 contexts x 3 object folds, each fold's calibration unit, and the context of streams' featurising unit.
    assert res.timing.units == 2 * 3 + 3 + 1 and 0.0 <= res.metrics["accuracy_all_behaviors"]["mean"] <= 1.0


def test_data_info_lists_the_runnable_experiments(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from sensorimotor.cli import main

    data = save_dataset(make_synthetic_dataset(seed=0), tmp_path / "ds")
    assert main(["data", "info", str(data), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["objects"] == 4 and set(info["experiments"]) == set(EXPERIMENTS)
    assert info["experiments"]["recognition"] == {"runnable": True, "problems": []}
    koonce = info["experiments"]["koonce"]
    assert koonce["runnable"] is False and koonce["problems"][0].startswith("context explore/torque is not in")
    assert main(["data", "info", str(data)]) == 0
    text = capsys.readouterr().out
    assert "4 in 2 categories" in text and "experiments (default configuration" in text
    assert "    recognition  runnable\n" in text
    assert "    koonce       not runnable:\n      - context explore/torque is not in the dataset" in text


def test_render_readiness_lines() -> None:
    ready = experiment_readiness(_shape_sorter(), ["koonce", "higy2016"])
    assert [r.runnable for r in ready] == [True, False]
    lines = render_readiness(ready).splitlines()
    assert lines[1:3] == ["    koonce    runnable", "    higy2016  not runnable:"]
    assert lines[3].startswith("      - procedure='grasp': 'grasp' is not a behaviour")
    assert lines[4].startswith("      - object ") and len(lines) == 5
