"""The host's native master loop (issue 20; docs/design.md §7.7), ratios in one run.

1. **Host pipeline**: ``simulate`` of 200 s at 1 ms with the native loop plus the time-domain
   comfort (filter and band W_z at three positions), against the same pipeline around a bare
   numpy loop of the exact discrete step (``bench_host.bare_run``) and the host's Python loop.
   Target: ≤ 0.1× the bare pipeline. The track synthesis and the comfort evaluation are the
   same code in both pipelines, so they bound the ratio from below: they are timed on their
   own and printed as "what remains".
2. **The loop alone**: the native loop's steps/s (8 inputs set, doStep, 3 outputs read per
   step, from arrays; nothing else timed) against the C host of ``examples/c_host`` on the
   same FMU (``--bench``, the same three calls per step from a table). Target: ≥ 0.7×.
3. **Co-simulation study**: 8 points of 60 s at 1 ms (passive, 8 seeds) by ``run_study`` on
   a 2-worker LocalCluster, ``cosim.loop = "native"`` against ``"python"`` (today's engine
   with the Python loop), on the same cluster, both warmed. Target: ≥ 5× faster.
4. **SSP package**: the skyhook package of ``fmu-carbody system`` for 60 s run by
   ``simulate_system`` (the whole package in the native loop) against libcosim's run of it
   (``run_libcosim``), each call timed whole (reading the package, loading the FMUs, the
   run). Target: ≥ 20× faster.

The FMU is the package's native FMU (FMI 2.0), built or taken from the cache before timing;
the C host is compiled by the pinned zig. Runs alternate; medians are compared.

Run: ``python benchmarks/bench_native_loop.py [--duration 200] [--steps 500000] [--repeat 3]
[--study-duration 60] [--points 8] [--ssp-duration 60]``.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"):  # docs/design.md §6.6: exit aborts
    os.environ.setdefault(_var, "1")

import fmpy  # noqa: E402
import numpy as np  # noqa: E402
from bench_host import SPEED_KMH, H, bare_run  # noqa: E402

from fmu_carbody import VehicleParameters  # noqa: E402
from fmu_carbody.analysis import comfort  # noqa: E402
from fmu_carbody.cosim.host import DEFAULT_OUTPUTS, run_profile, simulate  # noqa: E402
from fmu_carbody.cosim.native_loop import NativeFmu, run_blocks  # noqa: E402
from fmu_carbody.cosim.window import comfort_window, default_transient  # noqa: E402
from fmu_carbody.fmu import ensure_fmu  # noqa: E402
from fmu_carbody.fmu.native.toolchain import fmi_headers, zig_command  # noqa: E402
from fmu_carbody.track import wheelset_inputs  # noqa: E402

TARGET_PIPELINE = 0.1
TARGET_LOOP = 0.7
TARGET_STUDY = 5.0
TARGET_SSP = 20.0
C_HOST = Path(__file__).resolve().parents[1] / "examples" / "c_host" / "c_host.c"


def host_run(fmu: Path, duration: float, loop: str) -> tuple[float, float]:
    """Wall time of simulate + comfort, and of the co-simulation loop alone [s]."""
    t0 = time.perf_counter()
    result = simulate(
        fmu, speed_kmh=SPEED_KMH, duration_s=duration, step_s=H, progress=False, loop=loop
    )
    for name in DEFAULT_OUTPUTS:
        result.sperling(name, "filter")
        result.sperling(name, "band")
    assert result.loop == loop
    return time.perf_counter() - t0, result.wall_time_s


def shared_run(duration: float) -> float:
    """Wall time of what both pipelines share: track synthesis, wheelset sampling, comfort."""
    t0 = time.perf_counter()
    params = VehicleParameters()
    n = round(duration / H)
    t = np.arange(n + 1) * H
    wheelset_inputs(params, SPEED_KMH, run_profile(params, SPEED_KMH, duration, H), t)
    y = np.random.default_rng(0).standard_normal(n + 1)
    window = comfort_window(n + 1, H, default_transient(params))
    for _ in DEFAULT_OUTPUTS:
        comfort.sperling_index(y, 1.0 / H, "filter", span=window)
        comfort.sperling_index(y, 1.0 / H, "band", span=window)
    return time.perf_counter() - t0


def loop_alone(fmu: Path, steps: int, unzipdir: Path) -> float:
    """Steps/s of the native loop: 8 inputs, doStep, 3 outputs per step, from arrays."""
    md = fmpy.read_model_description(str(fmu))
    vrs = {v.name: v.valueReference for v in md.modelVariables}
    binary = unzipdir / "binaries" / fmpy.platform / f"CarbodyVertical{fmpy.sharedLibraryExtension}"
    car = NativeFmu(binary, fmu.name, "bench", md.guid, (unzipdir / "resources").as_uri())
    names = [f"track.z[{j}]" for j in range(1, 5)] + [f"track.dz[{j}]" for j in range(1, 5)]
    names += ["actuator.force[1]", "actuator.force[2]"]
    k = np.arange(steps + 1)
    phase = 2 * np.pi * (k % 1000)[:, None] / 1000 - 0.4 * np.arange(4)
    U = np.zeros((steps + 1, 10))
    U[:, :4] = 1e-3 * np.sin(phase)
    U[:, 4:8] = 1e-3 * (2 * np.pi / (1000 * H)) * np.cos(phase)  # the C host's table
    Y = np.zeros((steps + 1, 3))
    car.setup_experiment(0.0, steps * H)
    car.enter_initialization()
    car.exit_initialization()
    car.set_real([vrs[n] for n in names], U[0])
    t = k * H
    t0 = time.perf_counter()
    run_blocks(
        car,
        None,
        U,
        Y,
        t,
        H,
        [vrs[n] for n in names],
        [vrs[n] for n in DEFAULT_OUTPUTS],
        8,
        lambda done: None,
        20000,
    )
    elapsed = time.perf_counter() - t0
    car.close()
    return steps / elapsed


def build_c_host(tmp: Path) -> Path:
    exe = tmp / "c_host"
    cmd = [*zig_command(), "cc", "-target", "x86_64-linux-gnu.2.17", "-O2", "-std=c99"]
    cmd += ["-isystem", str(fmi_headers()), str(C_HOST), "-o", str(exe), "-ldl", "-lm"]
    subprocess.run(cmd, check=True, capture_output=True, cwd=tmp, timeout=600)
    return exe


def c_host_rate(exe: Path, unzipdir: Path, steps: int) -> float:
    out = subprocess.run(
        [str(exe), str(unzipdir), "--bench", str(steps)], capture_output=True, text=True, check=True
    ).stdout
    return float(re.search(r"([0-9.]+) steps/s", out).group(1))


def _verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def _pipelines(fmu: Path, duration: float, repeat: int) -> dict[str, list]:
    runs: dict[str, list] = {"native": [], "python": [], "bare": [], "shared": []}
    for _ in range(repeat):  # alternate, so that all see the same machine load
        runs["native"].append(host_run(fmu, duration, "native"))
        runs["python"].append(host_run(fmu, duration, "python"))
        runs["bare"].append(bare_run(duration)[:2])
        runs["shared"].append((shared_run(duration), 0.0))
    return {k: [statistics.median(r[i] for r in v) for i in range(2)] for k, v in runs.items()}


def _study_spec(duration: float, points: int, loop: str):
    from fmu_carbody.study import parse_spec

    return parse_spec(
        {
            "study": {"kind": "cosim", "positions": [0.0, 12.25, 24.5], "indices": ["sperling"]},
            "cosim": {"duration_s": duration, "step_s": H, "loop": loop},
            "factors": {"seed": {"values": list(range(points))}},
        }
    )


def study_ratio(duration: float, points: int, repeat: int) -> tuple[float, float]:
    """Median wall times [s] of the study on 2 workers: Python loop, native loop."""
    from fmu_carbody.study import local_cluster, run_study

    times: dict[str, list[float]] = {"python": [], "native": []}
    with local_cluster(2, dashboard_address=":0") as cluster, tempfile.TemporaryDirectory() as d:
        for loop in times:  # warm: the workers import, load the FMU and the loop library
            run_study(_study_spec(16.0, 2, loop), Path(d, f"warm-{loop}"), scheduler=cluster)
        for r in range(repeat):
            for loop in times:
                t0 = time.perf_counter()
                summary = run_study(
                    _study_spec(duration, points, loop), Path(d, f"{loop}-{r}"), scheduler=cluster
                )
                times[loop].append(time.perf_counter() - t0)
                assert summary.complete and summary.failed == 0, summary.text()
    return statistics.median(times["python"]), statistics.median(times["native"])


def ssp_ratio(duration: float, repeat: int) -> tuple[float, float]:
    """Median wall times [s] of the skyhook package's run: libcosim, the native loop."""
    from fmu_carbody.system.run import run_libcosim, simulate_system
    from fmu_carbody.system.ssp import write_ssp

    times: dict[str, list[float]] = {"libcosim": [], "native": []}
    with tempfile.TemporaryDirectory() as d:
        package = write_ssp(Path(d, "ActiveRide.ssp"), duration_s=duration)
        runs = {"libcosim": run_libcosim, "native": simulate_system}
        for _ in range(repeat + 1):  # the first pass warms both
            for label, run in runs.items():
                t0 = time.perf_counter()
                result = run(package)
                times[label].append(time.perf_counter() - t0)
                assert label != "native" or result.loop == "native"
    return statistics.median(times["libcosim"][1:]), statistics.median(times["native"][1:])


def _report_pipeline(args, med) -> bool:
    n = round(args.duration / H)
    native, python, bare, shared = med["native"], med["python"], med["bare"], med["shared"][0]
    print(
        f"1. host pipeline: {args.duration:g} s at {H * 1e3:g} ms = {n} steps, "
        f"{SPEED_KMH:g} km/h, median of {args.repeat}"
    )
    for label, (total, loop) in (
        ("native loop", native),
        ("python loop", python),
        ("bare numpy", bare),
    ):
        print(
            f"  {label + ':':<13} pipeline {total:6.3f} s   loop {loop:6.3f} s "
            f"({loop / n * 1e6:.2f} µs/step)"
        )
    print(f"  shared by every pipeline (synthesis, sampling, comfort): {shared:6.3f} s")
    ratio = native[0] / bare[0]
    print(
        f"target pipeline ≤ {TARGET_PIPELINE:g}x bare numpy: {ratio:.3f}x -> "
        f"{_verdict(ratio <= TARGET_PIPELINE)} (python loop {python[0] / bare[0]:.2f}x; what "
        f"remains: the shared {shared / bare[0]:.3f}x, FMU setup and loop "
        f"{(native[0] - shared) / bare[0]:.3f}x)"
    )
    return ratio <= TARGET_PIPELINE


def _report_loop(args, fmu: Path) -> bool:
    with tempfile.TemporaryDirectory(prefix="bench_native_loop_") as tmp:
        unzipdir = Path(tmp) / "fmu"
        with zipfile.ZipFile(fmu) as zf:
            zf.extractall(unzipdir)
        exe = build_c_host(Path(tmp))
        rates: dict[str, list] = {"loop": [], "c_host": []}
        for _ in range(args.repeat):
            rates["loop"].append(loop_alone(fmu, args.steps, unzipdir))
            rates["c_host"].append(c_host_rate(exe, unzipdir, args.steps))
    loop_rate, c_rate = (statistics.median(rates[k]) for k in ("loop", "c_host"))
    print(
        f"2. loop alone: native loop {loop_rate:,.0f} steps/s, examples/c_host {c_rate:,.0f} "
        f"steps/s ({args.steps} steps)"
    )
    ok = loop_rate / c_rate >= TARGET_LOOP
    print(f"target loop ≥ {TARGET_LOOP:g}x the C host: {loop_rate / c_rate:.2f}x -> {_verdict(ok)}")
    return ok


def point_times(duration: float, repeat: int) -> dict[str, float]:
    """Median wall times [s] of one study point in this process: each loop, and the stages
    both share (track synthesis, wheelset sampling, comfort)."""
    times: dict[str, list[float]] = {"native": [], "python": [], "shared": []}
    for _ in range(repeat):
        for loop in ("native", "python"):
            spec = _study_spec(duration, 1, loop)
            t0 = time.perf_counter()
            spec.evaluator().cosimulate(spec.points[0])
            times[loop].append(time.perf_counter() - t0)
        times["shared"].append(shared_run(duration))
    return {k: statistics.median(v) for k, v in times.items()}


def _report_study(args) -> bool:
    python, native = study_ratio(args.study_duration, args.points, args.repeat)
    print(
        f"3. study: {args.points} co-simulations of {args.study_duration:g} s on 2 workers: "
        f"python loop {python:.2f} s, native loop {native:.2f} s"
    )
    ok = python / native >= TARGET_STUDY
    point = point_times(args.study_duration, args.repeat)
    print(
        f"target study ≥ {TARGET_STUDY:g}x faster than the Python loop: {python / native:.2f}x "
        f"-> {_verdict(ok)} (what remains: one point in this process takes "
        f"{point['native']:.3f} s native, {point['python']:.3f} s python, of which the shared "
        f"synthesis, sampling and comfort {point['shared']:.3f} s)"
    )
    return ok


def _report_ssp(args) -> bool:
    libcosim, native = ssp_ratio(args.ssp_duration, args.repeat)
    print(
        f"4. SSP package (skyhook) of {args.ssp_duration:g} s: libcosim {libcosim:.3f} s, "
        f"native loop {native:.3f} s"
    )
    ok = libcosim / native >= TARGET_SSP
    print(
        f"target SSP ≥ {TARGET_SSP:g}x faster than libcosim: {libcosim / native:.1f}x -> "
        f"{_verdict(ok)}"
    )
    return ok


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=200.0, help="simulated time [s]")
    parser.add_argument("--steps", type=int, default=500_000, help="steps of the loop alone")
    parser.add_argument("--repeat", type=int, default=3, help="runs of each (median taken)")
    parser.add_argument("--study-duration", type=float, default=60.0, help="per point [s]")
    parser.add_argument("--points", type=int, default=8, help="co-simulations of the study")
    parser.add_argument("--ssp-duration", type=float, default=60.0, help="package run [s]")
    args = parser.parse_args()
    if not sys.platform.startswith("linux"):
        raise SystemExit("bench_native_loop: the C host comparison is built for Linux here")
    fmu = ensure_fmu(backend="native")
    host_run(fmu, 20.0, "native")  # warm: imports, the loop library, caches
    ok = [_report_pipeline(args, _pipelines(fmu, args.duration, args.repeat))]
    ok.append(_report_loop(args, fmu))
    ok.append(_report_study(args))
    ok.append(_report_ssp(args))
    return 0 if all(ok) else 1


if __name__ == "__main__":
    raise SystemExit(main())
