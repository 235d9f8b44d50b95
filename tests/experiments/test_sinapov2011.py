import importlib.util
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from sensorimotor.data.store import open_dataset, save_dataset
from sensorimotor.data.synthetic import make_synthetic_recordings
from sensorimotor.errors import SensorimotorError
from sensorimotor.experiments import get_experiment
from sensorimotor.experiments.base import Unit
from sensorimotor.experiments.runner import CHECKPOINT_DIR, run_experiment
from sensorimotor.optional import MissingExtraError
from sensorimotor.report import write_report

SMALL = {"som_rows": 3, "som_cols": 3, "som_epochs": 2, "object_counts": [2, 4], "n_subsets": 2, "max_objects": None}


@pytest.fixture(scope="module")
def dataset_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = make_synthetic_recordings(n_objects=4, behaviors=("lift", "drop", "push"), n_trials=4, seed=3)
    return save_dataset(d, tmp_path_factory.mktemp("rec") / "ds")


def test_runs_every_protocol_and_reports(
    dataset_dir: Path,
    tmp_path: Path,
    headline_check: Callable[..., list[Any]],
    report_pieces_check: Callable[..., None],
) -> None:
    res = run_experiment("sinapov2011", dataset_dir, tmp_path / "out", scheduler="serial", overrides=SMALL)
    m = res.metrics
    (head,) = headline_check(tmp_path / "out")
    report_pieces_check(tmp_path / "out", absent=["peers_summary_table", "peers_table"])  # no peers
    assert [r[0] for r in head.rows][-3:] == [f"{n} behaviour{'s' if n > 1 else ''}, combined (Fig. 11)"
                                              for n in (1, 2, 3)]  # fmt: skip
    t1 = m["table1"]
    assert set(t1) == {"lift", "drop", "push", "average"}
    assert set(t1["lift"]) == {"audio", "proprioception", "combined"}
    for b in ("lift", "drop", "push"):
        for v in t1[b].values():
            assert 0.0 <= v["mean"] <= 1.0 and len(v["values"]) == 4  # one per trial fold
    assert list(m["accuracy_by_n_behaviors"]) == ["1", "2", "3"]
    assert len(m["accuracy_by_n_behaviors"]["2"]["values"]) == 3  # every pair
    assert set(m["accuracy_by_n_objects_mean"]["combined"]) == {"2", "4"}
    ri = m["ri_same_vs_different"]
    assert len(ri["same"]["values"]) == 3 and len(ri["different"]["values"]) == 3
    assert len(m["disagreement_points"]) == 9 and -1 <= m["disagreement_fit_r"] <= 1
    online = m["active_vs_random_by_k"]
    assert online["k"] == [1, 2, 3] and len(online["active"]) == 3
    assert all(0 <= a <= 1 for a in online["active"] + online["random"] + online["best_fixed"])
    # On these easy data the recogniser with everything fused is near perfect.
    assert m["accuracy_by_n_behaviors"]["3"]["mean"] >= 0.9
    page = write_report(tmp_path / "out")
    html = page.read_text()
    for needle in ("Table I", "Fig. 11", "Fig. 12", "Fig. 13", "online"):
        assert needle in html


@pytest.mark.skipif(importlib.util.find_spec("tslearn") is None, reason="the peers extra (tslearn) is not installed")
def test_same_seed_same_results_and_peers(dataset_dir: Path, tmp_path: Path) -> None:
    cfg = dict(SMALL, peers=["dtw-knn", "svm-summary"], behaviors=["drop"], object_counts=[4])
    a = run_experiment("sinapov2011", dataset_dir, tmp_path / "a", scheduler="serial", overrides=cfg, seed=5)
    b = run_experiment("sinapov2011", dataset_dir, tmp_path / "b", scheduler="serial", overrides=cfg, seed=5)
    assert a.metrics["table1"] == b.metrics["table1"]
    peers = a.metrics["peers"]
    assert set(peers) == {"ours", "dtw-knn", "svm-summary"}
    for p in peers.values():
        assert 0 <= p["drop"]["combined"]["mean"] <= 1
    assert "Peers on the same folds" in write_report(tmp_path / "a").read_text()


@pytest.mark.skipif(
    importlib.util.find_spec("sktime") is None or importlib.util.find_spec("torch") is None,
    reason="the peers (sktime) and torch extras",
)
def test_time_series_peers_run_on_the_same_folds_with_their_wall_times(dataset_dir: Path, tmp_path: Path) -> None:
    cfg = dict(
        SMALL,
        peers=["minirocket", "cnn1d"],
        behaviors=["drop"],
        object_counts=[4],
        peer_length=24,
        minirocket_kernels=168,
        cnn_epochs=3,
    )
    a = run_experiment("sinapov2011", dataset_dir, tmp_path / "a", scheduler="serial", overrides=cfg, seed=5)
    b = run_experiment("sinapov2011", dataset_dir, tmp_path / "b", scheduler="serial", overrides=cfg, seed=5)
    assert a.metrics["peers"] == b.metrics["peers"]  # a seed fixes the transform and the networks
    assert set(a.metrics["peers"]) == {"ours", "minirocket", "cnn1d"}
    for p in ("minirocket", "cnn1d"):
        row = a.metrics["peers"][p]["drop"]
        assert set(row) == {"audio", "proprioception", "combined"}
        assert len(row["combined"]["values"]) == 4  # the same trial folds as ours
    assert set(a.metrics["peer_seconds"]) == {"ours", "minirocket", "cnn1d"}
    assert all(s > 0 for s in a.metrics["peer_seconds"].values())
    devs = " ".join(a.deviations)
    assert "resampled to 24 samples" in devs and "2 inner trial folds" in devs
    html = write_report(tmp_path / "a").read_text()
    assert "MiniRocket + ridge (sktime)" in html and "wall time (s)" in html


def test_no_peers_leave_no_peer_timings(dataset_dir: Path, tmp_path: Path) -> None:
    cfg = dict(SMALL, behaviors=["drop"], object_counts=[4])
    res = run_experiment("sinapov2011", dataset_dir, tmp_path / "a", scheduler="serial", overrides=cfg)
    assert res.metrics["peers"] == {} and "peer_seconds" not in res.metrics
    assert not any("peer" in d for d in res.deviations)


def test_bad_configuration_is_refused(dataset_dir: Path, tmp_path: Path) -> None:
    with pytest.raises(SensorimotorError, match="peers"):
        run_experiment(
            "sinapov2011", dataset_dir, tmp_path / "x", scheduler="serial", overrides=dict(SMALL, peers=["lstm"])
        )
    with pytest.raises(SensorimotorError, match="object_counts"):
        run_experiment(
            "sinapov2011", dataset_dir, tmp_path / "y", scheduler="serial", overrides=dict(SMALL, object_counts=[50])
        )


def test_a_missing_sktime_is_refused_before_any_work(
    dataset_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import importlib

    real = importlib.import_module

    def without_sktime(name: str, *args: object) -> object:
        if name.startswith("sktime"):
            raise ModuleNotFoundError(f"No module named {name!r}", name="sktime")
        return real(name, *args)

    monkeypatch.setattr(importlib, "import_module", without_sktime)
    with pytest.raises(MissingExtraError, match="peers"):
        run_experiment(
            "sinapov2011", dataset_dir, tmp_path / "x", scheduler="serial", overrides=dict(SMALL, peers=["minirocket"])
        )
    assert not (tmp_path / "x").exists()


def test_peers_are_a_registry_that_refuses_an_unknown_name() -> None:
    from sensorimotor.errors import InvalidOptionError
    from sensorimotor.tasks.peers import PEERS, PeerSpec

    assert list(PEERS) == ["dtw-knn", "svm-summary", "minirocket", "cnn1d"]
    assert all(isinstance(spec, PeerSpec) and spec.name == name for name, spec in PEERS.items())
    with pytest.raises(InvalidOptionError, match="peer='dtw' is not one of: 'cnn1d', 'dtw-knn'"):
        PEERS.lookup("dtw")
    with pytest.raises(InvalidOptionError, match="peers"):
        get_experiment("sinapov2011").make_config({"peers": ["dtw"]})


@pytest.mark.realdata
def test_real_icub_grasps(shared_data: Path, tmp_path: Path) -> None:
    from sensorimotor.data.importers.icub import load_icub_grasp

    data = save_dataset(load_icub_grasp(shared_data / "icub-grasp-soh"), tmp_path / "icub")
    cfg = {
        "modalities": ["encoders", "tactile"],
        "folds": 5,
        "spike_width": 1,
        "smooth_width": 1,
        "object_counts": [10],
        "n_subsets": 1,
    }
    res = run_experiment("sinapov2011", data, tmp_path / "out", scheduler="serial", overrides=cfg)
    grasp = res.metrics["table1"]["grasp"]
    assert set(grasp) == {"encoders", "tactile", "combined"}
    # 10 objects, 20 grasps each: every condition is far above the 10% chance.
    assert all(v["mean"] > 0.8 for v in grasp.values())
    assert res.metrics["n_objects"] == 10


# -- units: the fusion stage needs the modality units; backends and resumes agree ------------
def _units(dataset_dir: Path, overrides: dict) -> list[Unit]:
    exp = get_experiment("sinapov2011")
    return exp.units(open_dataset(dataset_dir), exp.make_config(overrides))


def test_fusion_units_need_the_modality_units(dataset_dir: Path) -> None:
    units = _units(dataset_dir, dict(SMALL, peers=["svm-summary"]))
    keys = [u.key for u in units]
    first = [u for u in units if u.params["kind"] == "modality"]
    assert {u.key for u in first} == {"modality-torque", "modality-audio"} and all(not u.needs for u in first)
    assert keys[:2] == [u.key for u in first]
    mods = [u.params["modality"] for u in first]
    conds = (*mods, "+".join(mods))
    expected = {
        *(f"table1-{b}" for b in ("lift", "drop", "push")),
        *(f"behaviors-{n}" for n in (1, 2, 3)),
        *(f"objects-{b}-{c}" for b in ("lift", "drop", "push") for c in conds),
        *(f"disagreement-{c}" for c in conds),
        *(f"pairs-{c}" for c in conds),
        *(f"online-fold{f}" for f in range(4)),  # one per trial
        "disagreement-fit",
        "peers-svm-summary",
        "predictions",
    }
    assert set(keys) - {u.key for u in first} == expected and len(keys) == len(set(keys))
    for u in units:
        if u.key == "disagreement-fit":
            assert u.needs == tuple(f"disagreement-{c}" for c in conds)
        elif u not in first:
            assert u.needs == tuple(keys[:2])
        assert all(keys.index(n) < keys.index(u.key) for n in u.needs)  # listed after what they need


def test_serial_and_two_workers_agree(dataset_dir: Path, tmp_path: Path) -> None:
    cfg = dict(SMALL, behaviors=["lift", "drop"])
    a = run_experiment("sinapov2011", dataset_dir, tmp_path / "a", scheduler="serial", overrides=cfg, seed=1)
    b = run_experiment("sinapov2011", dataset_dir, tmp_path / "b", workers=2, overrides=cfg, seed=1)
    assert a.timing.backend != b.timing.backend and b.timing.workers == 2
    assert _metrics(tmp_path / "a", timings=False) == _metrics(tmp_path / "b", timings=False)
    assert (tmp_path / "a" / "predictions.parquet").read_bytes() == (
        tmp_path / "b" / "predictions.parquet"
    ).read_bytes()


def test_a_dask_cluster_runs_the_units_that_need_units(dataset_dir: Path, tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    cfg = dict(SMALL, behaviors=["lift", "drop"])
    a = run_experiment("sinapov2011", dataset_dir, tmp_path / "a", scheduler="serial", overrides=cfg, seed=1)
    b = run_experiment("sinapov2011", dataset_dir, tmp_path / "b", scheduler="local:2", overrides=cfg, seed=1)
    assert b.timing.backend.startswith("dask") and a.timing.units == b.timing.units
    assert _metrics(tmp_path / "a", timings=False) == _metrics(tmp_path / "b", timings=False)


def test_resume_with_fusion_checkpoints_deleted(dataset_dir: Path, tmp_path: Path) -> None:
    cfg = dict(SMALL, behaviors=["lift", "push"])
    out = tmp_path / "run"
    full = run_experiment("sinapov2011", dataset_dir, out, scheduler="serial", overrides=cfg)
    before = _metrics(out)
    ckpt = sorted((out / CHECKPOINT_DIR).glob("*.npz"))
    fusion = [p for p in ckpt if not p.name.startswith("modality-")]
    assert len(fusion) == full.timing.units - 2
    gone = fusion[::2]  # every other fusion unit: some of the line fit's needs, not the fit itself
    assert any(p.name.startswith("disagreement-") for p in gone)
    assert "disagreement-fit.npz" not in {p.name for p in gone}
    for p in gone:
        p.unlink()
    again = run_experiment("sinapov2011", dataset_dir, out, scheduler="serial", overrides=cfg)
    assert again.timing.units_resumed == full.timing.units - len(gone)
    # Bit-identical, timings included: the modality units are resumed, not rerun.
    assert _metrics(out) == before


def _metrics(out: Path, *, timings: bool = True) -> str:
    """The metrics of ``out/results.json`` as canonical JSON text (NaN compares equal there).

    ``timings=False`` drops the modality units' wall-clock measures (seconds, GCUPS), which vary by run.
    """
    metrics = json.loads((out / "results.json").read_text())["metrics"]
    if not timings:
        metrics["modality_units"] = {
            m: {k: v for k, v in vals.items() if not k.startswith("seconds") and k != "gcups"}
            for m, vals in metrics["modality_units"].items()
        }
    return json.dumps(metrics, sort_keys=True)
