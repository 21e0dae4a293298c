"""The benchmark scripts keep running (short settings; their figures are not judged here).

Speed is measured by running the scripts themselves (README, Benchmarks); these smoke runs
only catch a script broken by a change elsewhere, as happened once when the band method
started needing 5 s segments.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


#: Each benchmark's smoke settings; all but the cheapest are in the slow tier only.
_RUNS = [
    ["bench_ride.py", "--skip-reproduce", "--repeat", "3"],
    ["bench_fmu.py", "--steps", "2000", "--host-steps", "20000"],
    ["bench_host.py", "--duration", "21", "--repeat", "1"],
    [
        "bench_native_loop.py",
        *("--duration", "21", "--steps", "20000", "--repeat", "1"),
        *("--study-duration", "16", "--points", "2", "--ssp-duration", "15"),
    ],
    ["bench_claims.py", "--quick", "--repeat", "1", "--vehicle", "zhou2009_calibrated"],
    ["bench_study.py", "--quick"],
    ["bench_carbody.py", "--problems", "20", "--repeat", "1"],
    ["bench_carbody_fmu.py", "--steps", "2000"],
]


@pytest.mark.parametrize(
    "args",
    [
        pytest.param(a, id=a[0], marks=() if a[0] == "bench_carbody.py" else pytest.mark.slow)
        for a in _RUNS
    ],
)
def test_benchmark_runs(args, tmp_path, fmu_env, native_fmu2, native_fmu3, pythonfmu_fmu):
    # The session's FMU cache (FMU_CARBODY_CACHE): the benchmarks build nothing again.
    proc = subprocess.run(
        [sys.executable, str(BENCH / args[0]), *args[1:]],
        env={**os.environ, **fmu_env},
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=600,
        check=False,
    )
    # Exit 1 is a missed target (short runs miss them), not a broken script; a broken one
    # dies with a traceback before its verdict lines.
    assert "Traceback" not in proc.stderr, proc.stderr[-3000:]
    assert "target" in proc.stdout, proc.stderr[-3000:]
    if args[0] == "bench_native_loop.py":  # all four ratios of issue 20 in one run
        for part in ("pipeline ≤", "loop ≥", "study ≥", "SSP ≥"):
            assert f"target {part}" in proc.stdout, proc.stdout
