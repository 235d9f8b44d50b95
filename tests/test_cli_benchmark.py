"""``sensorimotor benchmark`` end to end on tiny data, its listing and its one-line errors."""

from __future__ import annotations

import csv
import json
from collections.abc import Callable
from pathlib import Path

import pytest

from sensorimotor.cli import main
from sensorimotor.data import save_dataset
from sensorimotor.data.synthetic import make_synthetic_dataset


@pytest.fixture(scope="module")
def stores(tmp_path_factory: pytest.TempPathFactory) -> list[Path]:
    root = tmp_path_factory.mktemp("stores")
    return [
        save_dataset(make_synthetic_dataset(n_trials=3, streams=False, noise=1.0, seed=s), root / f"ds{s}")
        for s in (0, 1)
    ]


def _error_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err, err
    return err


def test_benchmark_end_to_end(
    stores: list[Path], tmp_path: Path, capsys: pytest.CaptureFixture[str], report_pieces_check: Callable[..., None]
) -> None:
    out = tmp_path / "bench"
    argv = ["benchmark", "--data", *map(str, stores), "--methods", "logreg,knn,default,cnn1d", "--out", str(out),
            "--quick", "--scheduler", "serial", "--quiet", "--set", "cnn_epochs=1"]  # fmt: skip
    assert main(argv) == 0
    stdout = capsys.readouterr().out
    lines = stdout.splitlines()
    # the headline: the leaderboard in %, with its CI, then the Friedman line
    assert lines[0].startswith("Leaderboard: accuracy (%)") and "synthetic" in lines[1] and "synthetic-2" in lines[1]
    rows = {line.split()[0]: line for line in lines[3:7]}
    assert set(rows) == {"logreg", "knn", "default", "cnn1d"} and " ± " in rows["logreg"] and "n/a" in rows["cnn1d"]
    assert any("Friedman test over 2 datasets, 3 methods" in line for line in lines)
    assert "cnn1d on synthetic" in stdout  # listed as unable to run, with the reason in the report
    results = json.loads((out / "results.json").read_text())
    cnn = next(c for c in results["cells"] if c["method"] == "cnn1d")
    assert cnn["status"] == "inapplicable" and "raw streams" in cnn["reason"]
    table = list(csv.DictReader((out / "leaderboard.csv").open()))
    assert len(table) == 4 * 2 and {r["dataset"] for r in table} == {"synthetic", "synthetic-2"}
    page = (out / "report.html").read_text()
    assert "width=device-width" in page and "overflow-x:auto" in page and "max-width:100%" in page
    assert "href='synthetic/report.html'" in page and (out / "synthetic" / "report.html").is_file()
    report_pieces_check(out / "synthetic", absent=[])  # one dataset's report: every table shows
    # a second run resumes from the checkpoints and prints the same table
    assert main(argv) == 0
    assert capsys.readouterr().out.splitlines()[:7] == lines[:7]


def test_list_methods(capsys: pytest.CaptureFixture[str]) -> None:
    from sensorimotor.tasks.benchmark import METHODS

    assert main(["benchmark", "--list-methods"]) == 0
    out = capsys.readouterr().out
    assert [line.split()[0] for line in out.splitlines() if not line.startswith(" ")] == list(METHODS)


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--methods", "logreg,nope"], "error: method='nope' is not one of"),
        (["--set", "folds=1"], "error: folds=1: expected null or an integer >= 2"),
        (["--set", "kk=1"], "error: option='kk' is not one of"),
    ],
)
def test_errors_are_one_line_before_any_work(
    stores: list[Path], tmp_path: Path, capsys: pytest.CaptureFixture[str], extra: list[str], message: str
) -> None:
    out = tmp_path / "o"
    assert main(["benchmark", "--data", str(stores[0]), "--out", str(out), "--quiet", *extra]) == 2
    assert _error_line(capsys).startswith(message)
    assert not (out / "synthetic").exists()


def test_out_is_required(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["benchmark", "--quiet"]) == 2
    assert "--out: required" in _error_line(capsys)
