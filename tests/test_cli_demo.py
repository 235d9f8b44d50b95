"""`sensorimotor demo` and `sensorimotor model` end to end on a tiny simulated set."""

import json
from pathlib import Path

import pytest

from sensorimotor.cli import main


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, str]:
    root = tmp_path_factory.mktemp("demo")
    argv = ["demo", "--out", str(root / "out"), "--cache", str(root / "cache"), "--objects", "3", "--trials", "4"]
    argv += ["--workers", "1", "--quiet"]
    assert main(argv) == 0
    (cache,) = (root / "cache").iterdir()
    return root, cache, " ".join(argv)


def test_demo_writes_results_and_report_and_reuses_its_data(demo, capsys) -> None:  # type: ignore[no-untyped-def]
    root, cache, _ = demo
    res = json.loads((root / "out" / "results.json").read_text())
    assert res["experiment"] == "sinapov2011"
    assert set(res["metrics"]["table1"]) == {"lift", "shake", "drop", "crush", "push", "average"}
    assert (root / "out" / "report.html").is_file()
    before = {p: p.stat().st_mtime_ns for p in cache.rglob("*.parquet")}
    argv = ["demo", "--out", str(root / "again"), "--cache", str(root / "cache"), "--objects", "3", "--trials", "4"]
    assert main([*argv, "--workers", "1"]) == 0
    captured = capsys.readouterr()
    assert "(0 simulated now)" in captured.err
    assert "Table I" in captured.out and "Online recogniser" in captured.out
    assert {p: p.stat().st_mtime_ns for p in cache.rglob("*.parquet")} == before


def test_model_fit_and_recognize(demo, tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    _, cache, _ = demo
    model = tmp_path / "model"
    assert main(["model", "fit", "--data", str(cache), "--out", str(model), "--hold-out-trial", "4"]) == 0
    assert (model / "model.json").is_file() and (model / "arrays.npz").is_file()
    capsys.readouterr()
    obj = json.loads((model / "model.json").read_text())["classes"][0]
    assert main(["model", "recognize", str(model), "--data", str(cache), "--object", obj, "--trial", "4"]) == 0
    out = capsys.readouterr().out
    assert out.count("posterior:") == 5 and "recognised:" in out
    assert (
        main(["model", "recognize", str(tmp_path / "none"), "--data", str(cache), "--object", obj, "--trial", "4"]) == 2
    )


def test_the_demo_cache_is_keyed_by_the_engine_version(tmp_path: Path) -> None:
    import argparse

    from sensorimotor.cli import _demo_cache
    from sensorimotor.sim.generate import engine_version

    args = argparse.Namespace(cache=str(tmp_path), objects=None, trials=None, seed=0)
    assert f"-mujoco{engine_version()}-" in _demo_cache(args).name
