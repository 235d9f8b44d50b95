"""The benchmarks at smoke size: they run, their peers agree with us, and they say so.

The full-size figures (GCUPS and ratios, SOM speed-ups) are measured by running the scripts
by hand; see the README.
"""

import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


@pytest.mark.parametrize(
    "script", ["bench_alignment.py", "bench_som.py", "bench_sim.py", "bench_encoder_decoder.py", "bench_rls.py"]
)
def test_benchmark_smoke_run(script: str) -> None:
    if script == "bench_alignment.py":
        pytest.importorskip("parasail", reason="parasail (the bench extra) is not installed")
        pytest.importorskip("Bio", reason="biopython (the bench extra) is not installed")
    if script == "bench_encoder_decoder.py":
        pytest.importorskip("torch", reason="the torch extra is not installed")
    if script == "bench_som.py":
        pytest.importorskip("minisom", reason="minisom (the bench extra) is not installed")
    run = subprocess.run(
        [sys.executable, str(BENCH / script), "--smoke"], capture_output=True, text=True, timeout=600, check=False
    )
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    assert "|" in run.stdout or "----" in run.stdout  # a table was printed
