"""Shared fixtures: where the real datasets are, and tiny seeded synthetic data."""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pytest

REPO_ROOT = Path(__file__).resolve().parents[1]


def shared_data_dir() -> Path | None:
    """The real datasets folder: $SENSORIMOTOR_SHARED_DATA, else ../shared/data beside the repo."""
    env = os.environ.get("SENSORIMOTOR_SHARED_DATA")
    path = Path(env) if env else REPO_ROOT.parent / "shared" / "data"
    return path if path.is_dir() else None


@pytest.fixture(scope="session")
def shared_data() -> Path:
    """Path of the real datasets folder; skips the test when it is absent."""
    path = shared_data_dir()
    if path is None:
        pytest.skip("real datasets not found: set SENSORIMOTOR_SHARED_DATA or place them at ../shared/data")
    return path


def _numbers(obj: object, out: list[float]) -> None:
    """Every number in a JSON-like value (a spread's mean, std and values included)."""
    if isinstance(obj, bool):
        return
    if isinstance(obj, int | float):
        out.append(float(obj))
    elif isinstance(obj, dict):
        for v in obj.values():
            _numbers(v, out)
    elif isinstance(obj, list | tuple):
        for v in obj:
            _numbers(v, out)


def check_headline(out_dir: Path, *, derived: Sequence[float] = ()) -> list[Any]:
    """The headline of the run in ``out_dir``, each of its numbers checked against ``results.json``.

    Every number printed in a headline cell must be, at the decimals it is printed with, a
    number of the run's metrics, reference or configuration (as it is, or times 100: a
    percentage), or one of ``derived`` (a mean the headline computes, given by the test). So
    a metric renamed or read from the wrong key fails here rather than showing a stale value.
    Returns the headline tables.
    """
    import re

    from sensorimotor.evaluation.results import ExperimentResult
    from sensorimotor.report.registry import headline_tables
    from sensorimotor.report.types import ReportInput

    result = ExperimentResult.load(out_dir / "results.json")
    tables = headline_tables(result.experiment, ReportInput.of(result))
    assert tables, f"{result.experiment} has no headline"
    known: list[float] = [*derived]
    _numbers([result.metrics, result.reference or {}, result.config], known)
    candidates = [v for x in known if math.isfinite(x) for v in (x, 100 * x)]
    for table in tables:
        for row in table.rows:
            for cell in row[1:]:
                for token in re.findall(r"-?\d+\.\d+|-?\d+", str(cell)):
                    digits = len(token.split(".")[1]) if "." in token else 0
                    value = float(token)
                    assert any(abs(round(c, digits) - value) <= 10**-digits / 2 + 1e-9 for c in candidates), (
                        f"{result.experiment} headline {table.caption!r}: {token} in row {row[0]!r} is no number of "
                        "results.json"
                    )
    return tables


def check_report_pieces(out_dir: Path, *, absent: Sequence[str] = ()) -> None:
    """Every table and figure of the run's report shows, but the pieces named in ``absent``.

    Calls each piece of the experiment's ``SECTIONS`` (its report module's section specs) on
    the run in ``out_dir``, with its predictions, and collects those that give nothing. These
    must be exactly ``absent`` (function names: the pieces this configuration does not make).
    So a metric renamed on one side, which makes a piece give ``None`` or fail, fails here on
    a real run; the metrics are checked against the experiment's contract too.
    """
    import importlib

    import pyarrow.parquet as pq

    from sensorimotor.evaluation.results import ExperimentResult
    from sensorimotor.experiments.base import get_experiment
    from sensorimotor.experiments.metrics import check_metrics
    from sensorimotor.report.registry import get_report_builder
    from sensorimotor.report.types import ReportInput

    result = ExperimentResult.load(out_dir / "results.json")
    check_metrics(get_experiment(result.experiment).Metrics, result.metrics)
    specs = importlib.import_module(get_report_builder(result.experiment).__module__).SECTIONS
    pred = out_dir / "predictions.parquet"
    run = ReportInput.of(result, pq.read_table(pred).to_pydict() if pred.is_file() else None)
    missing = []
    for spec in specs:
        for piece in (*spec.tables, *spec.figures):
            made = piece(run)
            if made is None or (isinstance(made, list | tuple) and not made):
                missing.append(piece.__name__)
    assert sorted(missing) == sorted(absent), f"{result.experiment}: pieces that show nothing: {sorted(missing)}"


@pytest.fixture
def report_pieces_check() -> Callable[..., None]:
    """:func:`check_report_pieces`, for the tests of each experiment."""
    return check_report_pieces


@pytest.fixture
def headline_check() -> Callable[..., list[Any]]:
    """:func:`check_headline`, for the tests of each experiment."""
    return check_headline


@pytest.fixture
def few_minirocket_kernels(monkeypatch: pytest.MonkeyPatch) -> None:
    """84 MiniRocket kernels (its fewest) keep the classifiers fast; the path is the same (serial runs only)."""
    from sensorimotor.tasks import context_models

    monkeypatch.setattr(context_models, "MINIROCKET_PARAMS", {"num_kernels": 84, "level_bins": 1})


@pytest.fixture(scope="session")
def sktime() -> Any:
    """The sktime module; the test skips where the peers extra is not installed."""
    return pytest.importorskip("sktime", reason="MiniRocket needs the peers extra (sktime)")
