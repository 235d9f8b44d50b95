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
    "script",
    [
        "bench_alignment.py",
        "bench_som.py",
        "bench_sim.py",
        "bench_encoder_decoder.py",
        "bench_rls.py",
        "bench_store.py",
        "bench_recognition_scale.py",
    ],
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


def test_audio_levels_measures_peaks_clipping_and_floor(tmp_path: Path) -> None:
    import numpy as np

    from sensorimotor.data import build_dataset

    sys.path.insert(0, str(BENCH))
    try:
        import audio_levels
    finally:
        sys.path.remove(str(BENCH))
    rng = np.random.default_rng(0)
    quiet = np.rint(rng.normal(0.0, 4.0, 4410)).astype(np.int16)  # a floor of ~4 LSB RMS
    loud = quiet.copy()
    loud[2000] = 32767  # one clipped sample: 0 dBFS
    soft = quiet.copy()
    soft[3000] = 3277  # -20 dBFS
    build_dataset(
        {"a": {"category": "c"}, "b": {"category": "c"}},
        [
            {"object": "a", "behavior": "drop", "streams": {"audio": loud}},
            {"object": "b", "behavior": "drop", "streams": {"audio": soft}},
            {"object": "b", "behavior": "drop", "streams": {"audio": soft}},
            {"object": "a", "behavior": "lift", "streams": {"audio": quiet}},
        ],
        streams={"audio": {"rate": 44100.0}},
        out=tmp_path / "ds",
    )
    rows = {row["behavior"]: row for row in audio_levels.levels(tmp_path / "ds", "audio")}
    assert rows["drop"]["recordings"] == 3 and rows["drop"]["clipped"] == 1
    assert rows["drop"]["peak_max_dbfs"] == 0.0
    assert rows["drop"]["peak_p50_dbfs"] == -20.0  # 3277 of 32768
    assert 3.0 < float(rows["lift"]["floor_rms_lsb"]) < 5.0
    assert rows["lift"]["clipped"] == 0 and float(rows["lift"]["peak_max_dbfs"]) < -60.0


def test_robustness_campaign_smoke() -> None:
    # One category of benchmarks/robustness.py (the whole campaign takes minutes): it classifies
    # each case, prints the table and fails on an internal error, a silent wrong result or lost data.
    run = subprocess.run(
        [sys.executable, str(BENCH / "robustness.py"), "--only", "1 outputs"],
        capture_output=True, text=True, timeout=600, check=False,
    )  # fmt: skip
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]
    assert "| 1 outputs | 5 | 5 | 0 | 0 | 0 | 0 |" in run.stdout, run.stdout
