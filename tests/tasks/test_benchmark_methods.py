"""The benchmark's methods: the registry, what each needs, the capped protocol, one fold of each kind."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from sensorimotor.data.synthetic import make_synthetic_dataset, make_synthetic_recordings
from sensorimotor.errors import InvalidOptionError, SensorimotorError
from sensorimotor.optional import MissingExtraError
from sensorimotor.tasks import benchmark as tb
from sensorimotor.tasks.benchmark import (
    METHODS,
    BenchmarkMethod,
    FoldInput,
    MethodOptions,
    MethodSetup,
    ProtocolSplitter,
    register_method,
    training_counts,
)


@pytest.fixture(autouse=True)
def one_blas_thread() -> Iterator[None]:
    """As the runner runs every unit (tiny fits are slow with threads that wait for each other)."""
    with threadpool_limits(1):
        yield


def _setup(dataset, target: str = "object", max_folds: int | None = None) -> MethodSetup:
    names = dataset.object_names if target == "object" else dataset.categories
    return MethodSetup(
        dataset, tuple(dataset.contexts()), target, ProtocolSplitter(target, max_folds),
        np.array(sorted(names), dtype=object), MethodOptions(),
    )  # fmt: skip


def test_registry_lists_every_method_once() -> None:
    assert list(METHODS) == [
        "logreg", "svm", "knn", "default", "minirocket-logreg", "minirocket", "cnn1d", "dtw-knn", "sinapov2011",
    ]  # fmt: skip
    for m in METHODS.values():
        assert m.summary and "\n" not in m.summary and m.reads in ("features", "streams")
    with pytest.raises(InvalidOptionError, match="method='nope' is not one of"):
        METHODS.lookup("nope")
    with pytest.raises(SensorimotorError, match="registered twice"):
        register_method(BenchmarkMethod("logreg", "another", "features", tb.default_fold))


def test_protocol_splitter_caps_the_folds() -> None:
    ds = make_synthetic_dataset(n_trials=6, streams=False, seed=0)
    data = ds.context("lift", "audio", kind="labels")
    assert ProtocolSplitter("object").n_folds(data) == 6
    capped = ProtocolSplitter("object", 4)
    folds = list(capped.split_context(data))
    assert len(folds) == 4
    # trial i goes to fold i % 4: fold 0 tests trials 1 and 5
    assert sorted(set(data.trials[folds[0][1]].tolist())) == [1, 5]
    # inside a training part of fewer trials than the cap: one fold per trial
    train = tb.select_rows(data, folds[0][0])
    assert capped.n_folds(train) == 4
    inner = tb.select_rows(data, np.flatnonzero(data.trials <= 3))
    assert capped.n_folds(inner) == 3
    one = make_synthetic_dataset(n_trials=1, streams=False, seed=0).context("lift", "audio", kind="labels")
    assert ProtocolSplitter("object").n_folds(one) == 0
    cats = ProtocolSplitter("category").n_folds(data)
    assert cats == 2  # two objects per category


def test_training_counts() -> None:
    ds = make_synthetic_dataset(n_trials=3, streams=False, seed=0)
    counts = training_counts(ds, ds.contexts(), "object", ProtocolSplitter("object"))
    # outer: 2 trials of 4 objects = 8 rows; inner: 1 trial = 4 rows, one of each object
    assert (counts.rows, counts.per_class, counts.classes) == (4, 1, 4)


def test_what_a_method_needs() -> None:
    features_only = _setup(make_synthetic_dataset(streams=False, seed=0))
    sinapov = METHODS["sinapov2011"]
    assert sinapov.contexts(features_only) == ()
    assert "raw streams" in sinapov.problem(features_only)
    assert METHODS["logreg"].problem(features_only) is None
    # the svm's calibration needs 2 training rows of a class in every part: 3 trials leave 1 inside
    thin = _setup(make_synthetic_dataset(n_trials=3, streams=False, seed=0))
    assert "calibration needs 2 training rows" in METHODS["svm"].problem(thin)
    assert METHODS["svm"].problem(_setup(make_synthetic_dataset(n_trials=4, streams=False, seed=0))) is None


def test_a_missing_extra_or_module_is_a_reason(monkeypatch: pytest.MonkeyPatch) -> None:
    def missing(name: str):
        raise MissingExtraError(f"{name} is not installed: pip install 'sensorimotor[{name}]'")

    monkeypatch.setattr(tb, "require", missing)
    assert "pip install 'sensorimotor[torch]'" in METHODS["cnn1d"].unavailable()
    ghost = BenchmarkMethod("ghost", "needs a module", "features", tb.default_fold,
                            needs_module=("sensorimotor.models.no_such_module", "Thing"))  # fmt: skip
    assert ghost.unavailable().startswith("not available: sensorimotor.models.no_such_module cannot be imported")
    half = BenchmarkMethod("half", "needs a class", "features", tb.default_fold,
                           needs_module=("sensorimotor.models.classifiers", "NoSuchClass"))  # fmt: skip
    assert half.unavailable() == "not available: sensorimotor.models.classifiers has no NoSuchClass"


def test_hyperparameters_are_chosen_where_run_context_fold_can() -> None:
    params = tb.classifier_params("logreg", MethodOptions(C=2.0))
    assert params == ({"C": "auto"} if tb.HYPERPARAMETER_SELECTION else {"C": 2.0})
    assert tb.classifier_params("knn", MethodOptions(k=5)) == (
        {"k": "auto"} if tb.HYPERPARAMETER_SELECTION else {"k": 5}
    )


@pytest.mark.parametrize("name", ["logreg", "knn", "default", "sinapov2011"])
def test_one_fold(name: str) -> None:
    ds = make_synthetic_recordings(n_objects=3, n_trials=3, seed=2)
    setup = _setup(ds)
    method = METHODS[name]
    contexts = method.contexts(setup)
    prepared = {}
    if method.prepare is not None:
        for m in sorted({m for _, m in contexts}):
            prepared[m] = method.prepare(setup, m, [b for b, mm in contexts if mm == m], 0)
    out = method.run_fold(FoldInput(setup, contexts, 1, 0, prepared))
    # fold 1 tests trial 2 of every object
    assert sorted(out.items) == [("o0", 2), ("o1", 2), ("o2", 2)]
    assert out.proba.shape == (3, 3) and np.allclose(out.proba.sum(axis=1), 1.0)
    assert out.truth.tolist() == [o for o, _ in out.items]
    if name == "default":
        # recognition's default: stacked, non-negative weights learnt on the out-of-fold outputs.
        assert out.calibrated is not None and out.details["fusion"] == "stacked"
        assert out.details["weights"] and all(w >= 0 for w in out.details["weights"].values())
        assert (out.calibrated.argmax(axis=1) == out.proba.argmax(axis=1)).all()


def test_dtw_refuses_hours_of_work() -> None:
    assert tb.dtw_cells([2, 3, 4]) == 2 * 3 + 2 * 4 + 3 * 4
    ds = make_synthetic_recordings(n_objects=3, n_trials=2, seed=0)
    setup = _setup(ds)
    tight = MethodSetup(setup.dataset, setup.contexts, "object", setup.splitter, setup.classes,
                        MethodOptions(dtw_max_cells=10.0))  # fmt: skip
    with pytest.raises(tb.MethodSkipped, match=r"all-pairs DTW of the torque sequences .* above dtw_max_cells=10"):
        tb.prepare_dtw(tight, "torque", ["lift"], 0)
