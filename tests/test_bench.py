"""The benchmarks still run (figures are printed by `make bench`, not asserted here)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "bench"


@pytest.mark.parametrize("script", sorted(p.name for p in BENCH.glob("*.py")))
def test_bench_help(script: str) -> None:
    proc = subprocess.run([sys.executable, str(BENCH / script), "--help"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0 and "usage:" in proc.stdout, proc.stderr


def test_train_step_bench_runs_the_real_steps() -> None:
    proc = subprocess.run([sys.executable, str(BENCH / "train_step.py"), "--presets", "ci", "--threads", "1",
                           "--steps", "2", "--warmup", "1", "--windows", "32", "--window", "40"],
                          capture_output=True, text=True, timeout=300)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    row = proc.stdout.strip().splitlines()[-1].split()
    assert row[:3] == ["ci", "cpu", "1"] and float(row[4]) > 0


def test_stream_bench_runs(tmp_path: Path) -> None:
    proc = subprocess.run([sys.executable, str(BENCH / "stream.py"), "--repeat", "1", "--crowd", "1", "4"],
                          capture_output=True, text=True, timeout=300)  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    # default model (no R): latency = facing filter radius 16 + 1 frame + low-pass radius 9
    assert "latency 26 frames" in proc.stdout and "max distance to offline" in proc.stdout
