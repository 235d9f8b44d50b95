"""The higy2016 experiment on a tiny synthetic dataset (a stream and a feature-vector modality)."""

from __future__ import annotations

import math
import shutil
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from sensorimotor.data.store import open_dataset, save_dataset
from sensorimotor.data.synthetic import make_synthetic_dataset
from sensorimotor.errors import DataRequirementError, InvalidOptionError, SensorimotorError
from sensorimotor.evaluation.results import ExperimentResult
from sensorimotor.experiments.base import get_experiment
from sensorimotor.experiments.higy2016 import Higy2016Config, session_draws, summed_session_accuracy
from sensorimotor.experiments.runner import CHECKPOINT_DIR, PREDICTIONS_FILE, check_dependencies, run_experiment
from sensorimotor.fusion.strategies import STRATEGIES

TINY = {
    "procedure": "lift",
    "n_test_sessions": 3,
    "repetitions": 2,
    "n_sigmas": 4,
    "n_lambdas": 5,
    "n_session_draws": 4,
}


@pytest.fixture(scope="module")
def dataset_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    # 4 objects, 7 sessions each of lift and shake; torque streams and audio feature vectors.
    d = make_synthetic_dataset(
        n_categories=2, objects_per_category=2, behaviors=("lift", "shake"), n_trials=7, noise=1.0, seed=3
    )
    return save_dataset(d, tmp_path_factory.mktemp("higy") / "ds")


def test_session_draws_and_summed_accuracy() -> None:
    rng = np.random.default_rng(0)
    assert session_draws(4, 2, 10, rng).tolist() == [[0, 1], [0, 2], [0, 3], [1, 2], [1, 3], [2, 3]]
    sets = session_draws(9, 4, 5, rng)
    assert sets.shape == (5, 4) and all(len(set(s)) == 4 for s in sets.tolist())
    assert session_draws(3, 3, 1, rng).tolist() == [[0, 1, 2]]
    # object 0: one confident right session outweighs a weak wrong one; object 1 always wrong
    scores = np.array([[2.0, 0.0], [0.0, 0.5], [1.0, 0.0], [1.0, 0.0]])
    truth = np.array([0, 0, 1, 1])
    pairs = {0: np.array([[0, 1]]), 1: np.array([[0, 1]])}
    assert summed_session_accuracy(scores, truth, pairs) == 0.5
    singles = {0: np.array([[0], [1]]), 1: np.array([[0], [1]])}
    assert summed_session_accuracy(scores, truth, singles) == 0.25


def test_runs_every_figure_and_writes_the_report(
    dataset_dir: Path,
    tmp_path: Path,
    headline_check: Callable[..., list[Any]],
    report_pieces_check: Callable[..., None],
) -> None:
    res = run_experiment("higy2016", dataset_dir, tmp_path / "a", scheduler="serial", overrides=TINY, seed=1)
    m = res.metrics
    (head,) = headline_check(tmp_path / "a")
    # Some context tells every object pair of this run apart 100%: no table of hard pairs (a paragraph says so).
    report_pieces_check(tmp_path / "a", absent=["hard_pairs_table"])
    assert [r[0] for r in head.rows] == list(m["accuracy_by_strategy"])
    assert m["n_objects"] == 4 and m["n_sessions"] == 28 and m["n_test"] == 12 and m["n_train"] == 16
    assert m["procedures"] == ["lift", "shake"]
    contexts = ["audio/features", "torque/snapshot", "torque/fourier"]
    assert m["contexts"]["lift"] == contexts
    # Fig. 3
    assert list(m["accuracy_by_modality"]) == contexts
    for s in m["accuracy_by_modality"].values():
        assert len(s["values"]) == 2 and all(0 <= v <= 1 for v in s["values"])
    # Figs. 4-5: 6 object pairs, the best context of each reaches the pair's maximum
    assert len(m["pair_table"]) == math.comb(4, 2)
    for row in m["pair_table"]:
        assert row["best_accuracy"] == max(row["accuracy_by_modality"].values())
        assert all(row["accuracy_by_modality"][c] == row["best_accuracy"] for c in row["best_modalities"])
    assert set(m["pair_best_share"]) == set(contexts) and max(m["pair_best_share"].values()) > 0
    # Fig. 6
    assert list(m["accuracy_by_strategy"]) == ["best-single", *STRATEGIES]
    best = m["accuracy_by_strategy"]["best-single"]["mean"]
    assert best == max(s["mean"] for s in m["accuracy_by_modality"].values())
    assert set(m["accuracy_by_strategy_by_procedure"]) == {"lift", "shake", "all"}
    assert "concatenation" not in m["accuracy_by_strategy_by_procedure"]["all"]
    # Fig. 7: each procedure, its features alone, all procedures
    assert set(m["accuracy_by_procedure"]) == {"lift", "shake", "all"}
    assert set(m["accuracy_by_procedure_feature"]["lift"]) == {"snapshot", "fourier", "both"}
    assert m["accuracy_by_procedure_feature"]["lift"]["both"] == m["accuracy_by_procedure"]["lift"]
    # Figs. 8-9: k = 1 is the single-session accuracy
    by_n = m["accuracy_by_n_sessions"]
    assert set(by_n["modality"]) == set(contexts) and set(by_n["procedure"]) == {"lift", "shake", "all"}
    assert list(by_n["procedure"]["all"]) == ["1", "2", "3"]
    assert by_n["modality"]["torque/fourier"]["1"] == m["accuracy_by_modality"]["torque/fourier"]
    assert by_n["procedure"]["all"]["1"] == m["accuracy_by_procedure"]["all"]
    facts = [c["fact"] for c in m["shape_checks"]]
    assert any("all procedures" in f for f in facts) and any("summed sessions" in f for f in facts)
    assert res.reference["accuracy_by_procedure"]["all"] == 81.0
    assert any("leave-one-out" in d for d in res.deviations)
    assert any("3 test sessions" in d for d in res.deviations)

    import pyarrow.parquet as pq

    pred = pq.read_table(tmp_path / "a" / "predictions.parquet").to_pydict()
    groups = set(pred["group"])
    assert {"lift/torque/fourier", "lift/strategy/binary-sign", "shake/fused", "all/fused"} <= groups
    assert len([g for g in pred["group"] if g == "all/fused"]) == 2 * 12

    from sensorimotor.report import write_report

    html = write_report(tmp_path / "a").read_text()
    for text in ("Fig. 3", "Fig. 4", "Fig. 5", "Fig. 6", "Fig. 7", "Fig. 8", "Fig. 9", "hierarchical-binary"):
        assert text in html
    assert (tmp_path / "a" / "figures" / "pair_best_accuracy.png").is_file()

    again = run_experiment("higy2016", dataset_dir, tmp_path / "b", scheduler="serial", overrides=TINY, seed=1)
    assert again.metrics["accuracy_by_strategy"] == m["accuracy_by_strategy"]
    other = run_experiment("higy2016", dataset_dir, tmp_path / "c", scheduler="serial", overrides=TINY, seed=2)
    assert other.metrics["accuracy_by_n_sessions"] != m["accuracy_by_n_sessions"]


def test_one_procedure_one_feature(dataset_dir: Path, tmp_path: Path) -> None:
    over = dict(
        TINY,
        procedures=["shake"],
        procedure="shake",
        modalities=["torque"],
        features="fourier",
        strategies=["averaging", "binary-sign"],
        procedure_strategy="hierarchical-binary",
        repetitions=1,
    )
    res = run_experiment("higy2016", dataset_dir, tmp_path / "s", scheduler="serial", overrides=over)
    m = res.metrics
    assert m["procedures"] == ["shake"] and list(m["accuracy_by_modality"]) == ["torque/fourier"]
    assert list(m["accuracy_by_strategy"]) == ["best-single", "averaging", "binary-sign"]
    assert set(m["accuracy_by_procedure"]) == {"shake"} and m["accuracy_by_procedure_feature"] == {}
    assert "all" not in m["accuracy_by_n_sessions"]["procedure"]
    from sensorimotor.report import write_report

    assert "Fig. 9" in write_report(tmp_path / "s").read_text()


def test_bad_configuration(dataset_dir: Path, tmp_path: Path) -> None:
    with pytest.raises(SensorimotorError, match="needs at least 8"):
        run_experiment(
            "higy2016", dataset_dir, tmp_path / "x", scheduler="serial", overrides=dict(TINY, n_test_sessions=6)
        )
    with pytest.raises(DataRequirementError, match=r"procedure='grasp': 'grasp' is not a behaviour .* lift"):
        run_experiment("higy2016", dataset_dir, tmp_path / "y", scheduler="serial", overrides={"procedure": "grasp"})
    with pytest.raises(InvalidOptionError, match="binary-sign"):
        run_experiment(
            "higy2016", dataset_dir, tmp_path / "z", scheduler="serial", overrides=dict(TINY, strategies=["voting"])
        )
    with pytest.raises(InvalidOptionError, match="averaging"):
        run_experiment(
            "higy2016",
            dataset_dir,
            tmp_path / "w",
            scheduler="serial",
            overrides=dict(TINY, procedure_strategy="concatenation"),
        )
    with pytest.raises(InvalidOptionError, match="both"):
        run_experiment(
            "higy2016", dataset_dir, tmp_path / "v", scheduler="serial", overrides=dict(TINY, features="wavelet")
        )


# -- the typed configuration and the two stages of units --------------------------------------


def test_config_keeps_the_options_and_their_defaults() -> None:
    exp = get_experiment("higy2016")
    assert exp.Config is Higy2016Config
    full, quick = exp.default_config(quick=False), exp.default_config(quick=True)
    assert list(full) == [
        "procedure", "procedures", "modalities", "features", "snapshot_procedures", "snapshot_window", "n_fourier",
        "n_test_sessions", "repetitions", "strategies", "procedure_strategy", "kernel", "second_kernel",
        "n_lambdas", "n_sigmas", "train_scores", "n_inner_folds", "coupling", "n_session_draws",
    ]  # fmt: skip
    assert full["strategies"] == list(STRATEGIES) and full["procedure_strategy"] == "binary-sign"
    assert (full["repetitions"], full["n_lambdas"], full["n_sigmas"], full["n_session_draws"]) == (10, 20, 26, 50)
    assert (quick["repetitions"], quick["n_lambdas"], quick["n_sigmas"], quick["n_session_draws"]) == (1, 10, 8, 10)
    assert {k: v for k, v in quick.items() if quick[k] != full[k]}.keys() == {
        "repetitions", "n_lambdas", "n_sigmas", "n_session_draws"
    }  # fmt: skip
    with pytest.raises(SensorimotorError, match="n_test_sessions=0"):
        exp.make_config({"n_test_sessions": 0})
    with pytest.raises(InvalidOptionError, match="n_session_draw"):
        exp.make_config({"n_session_draw": 3})


def test_second_stage_units_need_the_first_layers(dataset_dir: Path) -> None:
    exp = get_experiment("higy2016")
    dataset = open_dataset(dataset_dir)
    config = exp.make_config(TINY, seed=1)
    exp.check_config(dataset, config)
    units = exp.units(dataset, config)
    check_dependencies(units)  # every need is a unit listed before it
    by_key = {u.key: u for u in units}
    first = [f"rep{r}-{p}" for r in range(2) for p in ("lift", "shake")]
    assert [u.key for u in units[: len(first)]] == first and all(not by_key[k].needs for k in first)
    fusions = ["hierarchical-multiclass", "averaging", "hierarchical-binary", "binary-sign", "pairwise-coupling"]
    for r in range(2):
        for p in ("lift", "shake"):
            assert by_key[f"rep{r}-evaluate-{p}"].needs == (f"rep{r}-{p}",)
        # one fusion of every procedure per score strategy (concatenation needs the features)
        fuse = sorted(k for k in by_key if k.startswith(f"rep{r}-fuse-all-"))
        assert fuse == sorted(f"rep{r}-fuse-all-{s}" for s in fusions)
        assert all(by_key[k].needs == (f"rep{r}-lift", f"rep{r}-shake") for k in fuse)
    assert len(units) == len(first) + 2 * (2 + len(fusions))
    # one procedure: nothing to fuse across procedures
    alone = exp.make_config(dict(TINY, procedures=["lift"]), seed=1)
    assert not [u for u in exp.units(dataset, alone) if "fuse-all" in u.key]


def _comparable(result: ExperimentResult) -> dict[str, Any]:
    """Metrics without the units' timings."""
    return {k: v for k, v in result.metrics.items() if k != "unit_seconds"}


def _predictions(out: Path) -> dict[str, list[Any]]:
    import pyarrow.parquet as pq

    return pq.read_table(out / PREDICTIONS_FILE).to_pydict()


@pytest.fixture(scope="module")
def serial_run(dataset_dir: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[ExperimentResult, Path]:
    out = tmp_path_factory.mktemp("higy-serial") / "run"
    return run_experiment("higy2016", dataset_dir, out, scheduler="serial", overrides=TINY, seed=1), out


def test_workers_give_the_serial_metrics(
    serial_run: tuple[ExperimentResult, Path], dataset_dir: Path, tmp_path: Path
) -> None:
    serial, serial_out = serial_run
    two = run_experiment(
        "higy2016", dataset_dir, tmp_path / "w2", workers=2, overrides=TINY, seed=1, show_progress=False
    )
    assert two.timing.workers == 2
    assert _comparable(two) == _comparable(serial)
    assert _predictions(tmp_path / "w2") == _predictions(serial_out)


def test_resumes_second_stage_units_to_the_same_metrics(
    serial_run: tuple[ExperimentResult, Path], dataset_dir: Path, tmp_path: Path
) -> None:
    serial, serial_out = serial_run
    out = tmp_path / "resumed"
    shutil.copytree(serial_out, out)
    checkpoints = out / CHECKPOINT_DIR
    # Part of the second stage lost: a fusion, an evaluation of the studied procedure, one of another.
    lost = ["rep0-fuse-all-binary-sign", "rep1-fuse-all-averaging", "rep1-evaluate-lift", "rep0-evaluate-shake"]
    for key in lost:
        (checkpoints / f"{key}.npz").unlink()
    (out / "results.json").unlink()
    (out / PREDICTIONS_FILE).unlink()
    resumed = run_experiment("higy2016", dataset_dir, out, scheduler="serial", overrides=TINY, seed=1)
    assert resumed.timing.units_resumed == resumed.timing.units - len(lost)
    assert all((checkpoints / f"{key}.npz").is_file() for key in lost)
    assert _comparable(resumed) == _comparable(serial)
    assert _predictions(out) == _predictions(serial_out)
