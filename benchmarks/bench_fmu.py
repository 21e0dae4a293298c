"""Steps per second of the CarbodyVertical FMUs through fmpy and a C host, against floors.

Per step, as a co-simulation master does: set the 8 track inputs, doStep, get the 3 carbody
accelerations. Measured in the same run, each next to its reference:

* the native FMU (compiled C, FMI 2.0 and 3.0) through fmpy's FMU2Slave / FMU3Slave, both
  with fmpy's wrapped calls and with the fmi functions at raw addresses (the call path of
  fmu_carbody.cosim.host), next to an *empty* native FMU built by the same toolchain on the
  same FMI layers (benchmarks/native_empty.c): fmpy's floor, not the FMU's work. Target
  (issue 9): native <= 1.3 x the empty native FMU on the same path;
* the native FMU in the C host of examples/c_host (target >= 2 000 000 steps/s), next to the
  pythonfmu FMU in the same host (libpython preloaded);
* the pythonfmu FMU through FMU2Slave and an empty pythonfmu FMU, against the same discrete
  system in a bare Python/numpy loop (issue 4: >= 60 000 steps/s and FMU / numpy <= 2).

    python benchmarks/bench_fmu.py [--steps 100000] [--host-steps 2000000] [--fmu PATH]
"""

from __future__ import annotations

import argparse
import ctypes
import os
import re
import subprocess
import sysconfig
import tempfile
import time
import zipfile
from pathlib import Path

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS"):  # docs/design.md §6.6: exit aborts
    os.environ.setdefault(_var, "1")

import numpy as np  # noqa: E402
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402

from fmu_carbody import VerticalVehicle  # noqa: E402
from fmu_carbody.cosim.host import raw_fmi2_functions  # noqa: E402
from fmu_carbody.fmu import ensure_fmu  # noqa: E402
from fmu_carbody.fmu.interface import output_maps  # noqa: E402
from fmu_carbody.fmu.native import ensure_native_fmu, package, toolchain  # noqa: E402
from fmu_carbody.model.discrete import DiscreteVehicle  # noqa: E402

TARGET_RATE = 60_000.0
TARGET_RATIO = 2.0
TARGET_NATIVE_OVER_EMPTY = 1.3
TARGET_C_HOST = 2_000_000.0
REPEAT = 3
H = 1e-3
ACC = ["carbody.acc_centre", "carbody.acc_bogie1", "carbody.acc_bogie2"]


def track_inputs(n: int) -> list[list[float]]:
    t = H * np.arange(n + 1)
    z = 1e-3 * np.sin(2 * np.pi * 3.0 * t[:, None] - 0.4 * np.arange(4))
    dz = np.diff(z, axis=0) / H
    return np.hstack([z[:-1], dz]).tolist()


def run_raw(s: FMU2Slave, vin: list[int], vout: list[int], inputs, t: float = 0.0):
    """(seconds, time reached) of the loop through FMU2Slave's fmi2 functions at raw addresses,
    the call path of :mod:`fmu_carbody.cosim.host` (no per-call ctypes conversions by fmpy),
    from the FMU's time ``t`` (a doStep must start there, docs/design.md §7.4)."""
    set_real, do_step, get_real = raw_fmi2_functions(s.dll)
    U = np.ascontiguousarray(inputs, dtype=float)
    Y = np.zeros((len(U), len(vout)))
    vr_in = (ctypes.c_uint * len(vin))(*vin)
    vr_out = (ctypes.c_uint * len(vout))(*vout)
    p_in, p_out, comp = ctypes.addressof(vr_in), ctypes.addressof(vr_out), s.component
    u0, urow, y0, yrow = U.ctypes.data, U.strides[0], Y.ctypes.data, Y.strides[0]
    n_in, n_out = len(vin), len(vout)
    t0 = time.perf_counter()
    for k in range(len(U)):
        set_real(comp, p_in, n_in, u0 + k * urow)
        do_step(comp, t, H, 1)
        get_real(comp, p_out, n_out, y0 + k * yrow)
        t += H
    return time.perf_counter() - t0, t


def open_slave(path) -> tuple[FMU2Slave, dict[str, int]]:
    """An initialised FMU2Slave of the FMU at ``path`` and its value references by name."""
    md = read_model_description(str(path))
    s = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(str(path)),
        modelIdentifier=md.coSimulation.modelIdentifier,
    )
    s.instantiate()
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.exitInitializationMode()
    return s, {v.name: v.valueReference for v in md.modelVariables}


def run_wrapped(s, vin: list[int], vout: list[int], inputs, t: float = 0.0):
    """(seconds, time reached) of the loop through FMU2Slave's wrapped setReal, doStep and
    getReal (FMU3Slave: setFloat64, doStep, getFloat64), from the FMU's time ``t``."""
    if hasattr(s, "setFloat64"):
        set_real, do_step, get_real = s.setFloat64, s.doStep, s.getFloat64
    else:
        set_real, do_step, get_real = s.setReal, s.doStep, s.getReal
    t0 = time.perf_counter()
    for u in inputs:
        set_real(vin, u)
        do_step(t, H)
        get_real(vout)
        t += H
    return time.perf_counter() - t0, t


def bench_fmu(path, inputs) -> tuple[float, dict[str, float]]:
    s, vr = open_slave(path)
    vin = [vr[f"track.z[{j}]"] for j in range(1, 5)] + [vr[f"track.dz[{j}]"] for j in range(1, 5)]
    vout = [vr[n] for n in ACC]
    elapsed, t = run_wrapped(s, vin, vout, inputs)
    set_real, do_step, get_real = s.setReal, s.doStep, s.getReal
    # Where the time goes: each call alone, 20 000 times.
    parts = {}
    m = 20_000
    t0 = time.perf_counter()
    for _ in range(m):
        set_real(vin, inputs[0])
    parts["setReal(8)"] = (time.perf_counter() - t0) / m
    t0 = time.perf_counter()
    for _ in range(m):
        do_step(t, H)
        t += H
    parts["doStep"] = (time.perf_counter() - t0) / m
    t0 = time.perf_counter()
    for _ in range(m):
        get_real(vout)
    parts["getReal(3)"] = (time.perf_counter() - t0) / m
    parts["raw loop"] = run_raw(s, vin, vout, inputs, t)[0]
    s.terminate()
    s.freeInstance()
    return elapsed, parts


_EMPTY_SLAVE = """
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability
from pythonfmu.variables import Real


class CarbodyBenchEmpty(Fmi2Slave):
    \"\"\"Same interface shape (8 inputs, 3 outputs), no work: pythonfmu + fmpy overhead.\"\"\"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._r = [0.0] * 11
        for i in range(11):
            causality = Fmi2Causality.input if i < 8 else Fmi2Causality.output
            self.register_variable(
                Real(f"v{i}", causality=causality, variability=Fmi2Variability.continuous,
                     start=0.0 if i < 8 else None, getter=lambda i=i: self._r[i])
            )

    def do_step(self, current_time, step_size):
        return True

    def get_real(self, vrs):
        r = self._r
        return [r[v] for v in vrs]

    def set_real(self, vrs, values):
        r = self._r
        for v, x in zip(vrs, values):
            r[v] = x
"""


def bench_empty_fmu(inputs) -> tuple[float, float]:
    """Seconds for the same loop through an FMU whose callbacks do nothing (fmpy's wrapped
    calls, then raw addresses)."""
    import tempfile
    from pathlib import Path

    from pythonfmu.builder import FmuBuilder

    with tempfile.TemporaryDirectory() as tmp:
        script = Path(tmp) / "carbody_bench_empty_slave.py"
        script.write_text(_EMPTY_SLAVE, encoding="utf-8")
        fmu = FmuBuilder.build_FMU(script, dest=tmp)
        s, _ = open_slave(fmu)
        vin, vout = list(range(8)), [8, 9, 10]
        elapsed, t = run_wrapped(s, vin, vout, inputs)
        raw = run_raw(s, vin, vout, inputs, t)[0]
        s.terminate()
        s.freeInstance()
    return elapsed, raw


def bench_numpy(inputs) -> float:
    vehicle = VerticalVehicle()
    maps = output_maps(vehicle, (0.0, 12.25, 24.5))
    dv = DiscreteVehicle(vehicle, {o.name: (o.C, o.D) for o in maps})
    G = dv.combined(H)
    n = dv.n_states
    xu = np.zeros(n + 10)
    xy = np.zeros(G.shape[0])
    rows = [n + dv.output_names.index(a) for a in ACC]
    t0 = time.perf_counter()
    for u in inputs:
        xu[n : n + 8] = u  # forces stay 0
        np.dot(G, xu, out=xy)
        xu[:n] = xy[:n]
        [xy[i] for i in rows]
    return time.perf_counter() - t0


# ------------------------------------------------------------------ native FMUs
HERE = Path(__file__).resolve().parent


def _empty_variables():
    inputs = [package.NativeVariable(f"u{i}", "Real", "input", start=0.0) for i in range(1, 9)]
    outputs = [package.NativeVariable(f"y{i}", "Real", "output") for i in range(1, 4)]
    return inputs + outputs


EMPTY_NATIVE = package.NativeFmuSpec(
    model_identifier="CarbodyBenchEmpty",
    model_sources=("native_empty.c",),
    model_headers=(),
    variables=_empty_variables,
    description="does nothing: the floor of a host's call path (benchmarks/bench_fmu.py)",
    documentation=lambda v: "<html><body>Benchmark floor: an FMU that does nothing.</body></html>",
    shaping=(HERE / "native_empty.c",),
    model_dir=HERE,
    can_interpolate_inputs=False,  # every hook but model_do_step is a default
)


def raw_fmi3_functions(dll: ctypes.CDLL):
    """fmi3SetFloat64, fmi3DoStep, fmi3GetFloat64 taking raw addresses (cf. raw_fmi2_functions)."""
    vp, sz, dbl = ctypes.c_void_p, ctypes.c_size_t, ctypes.c_double
    io = ctypes.CFUNCTYPE(ctypes.c_int, vp, vp, sz, vp, sz)
    step = ctypes.CFUNCTYPE(ctypes.c_int, vp, dbl, dbl, ctypes.c_bool, vp, vp, vp, vp)
    return io(("fmi3SetFloat64", dll)), step(("fmi3DoStep", dll)), io(("fmi3GetFloat64", dll))


def open_slave3(path):
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(path))
    s = FMU3Slave(
        guid=md.guid,
        unzipDirectory=extract(str(path)),
        modelIdentifier=md.coSimulation.modelIdentifier,
    )
    s.instantiate()
    s.enterInitializationMode(startTime=0.0)
    s.exitInitializationMode()
    return s, {v.name: v.valueReference for v in md.modelVariables}


def run_raw3(s, vin, vout, inputs, t: float = 0.0):
    """(seconds, time reached) of the loop through the fmi3 functions at raw addresses."""
    set_real, do_step, get_real = raw_fmi3_functions(s.dll)
    U = np.ascontiguousarray(inputs, dtype=float)
    Y = np.zeros((len(U), len(vout)))
    vr_in = (ctypes.c_uint32 * len(vin))(*vin)
    vr_out = (ctypes.c_uint32 * len(vout))(*vout)
    flags = [ctypes.c_bool() for _ in range(3)]
    last = ctypes.c_double()
    p_flags = [ctypes.addressof(f) for f in flags]
    p_last = ctypes.addressof(last)
    p_in, p_out, comp = ctypes.addressof(vr_in), ctypes.addressof(vr_out), s.component
    u0, urow, y0, yrow = U.ctypes.data, U.strides[0], Y.ctypes.data, Y.strides[0]
    n_in, n_out = len(vin), len(vout)
    t0 = time.perf_counter()
    for k in range(len(U)):
        set_real(comp, p_in, n_in, u0 + k * urow, n_in)
        do_step(comp, t, H, True, *p_flags, p_last)
        get_real(comp, p_out, n_out, y0 + k * yrow, n_out)
        t += H
    return time.perf_counter() - t0, t


def bench_native(path, fmi_version: int, inputs, names=None) -> tuple[float, float]:
    """(wrapped, raw) seconds of the loop through FMU2Slave / FMU3Slave."""
    if fmi_version == 2:
        s, vr = open_slave(path)
        wrapped, raw = run_wrapped, run_raw
    else:
        s, vr = open_slave3(path)
        wrapped, raw = run_wrapped, run_raw3
    if names is None:
        vin = [vr[f"track.z[{j}]"] for j in range(1, 5)] + [
            vr[f"track.dz[{j}]"] for j in range(1, 5)
        ]
        vout = [vr[n] for n in ACC]
    else:
        vin, vout = [vr[n] for n in names[0]], [vr[n] for n in names[1]]
    t_wrapped, t = wrapped(s, vin, vout, inputs)
    t_raw = raw(s, vin, vout, inputs, t)[0]
    s.terminate()
    s.freeInstance()
    return t_wrapped, t_raw


def host_platform(fmi_version: int) -> str:
    import fmpy

    return fmpy.platform if fmi_version == 2 else fmpy.platform_tuple


def c_host(tmp: Path) -> Path:
    """examples/c_host built for this machine by the native toolchain."""
    exe = tmp / "c_host"
    cmd = [
        *toolchain.zig_command(),
        "cc",
        "-O2",
        "-std=c99",
        "-isystem",
        str(toolchain.fmi_headers()),
        str(HERE.parent / "examples" / "c_host" / "c_host.c"),
        "-o",
        str(exe),
        "-ldl",
        "-lm",
    ]
    subprocess.run(cmd, check=True, capture_output=True, cwd=tmp)
    return exe


def run_c_host(exe: Path, fmu: Path, tmp: Path, steps: int, env=None) -> float:
    """Steps per second of ``c_host DIR --bench steps`` (set 8, doStep, get 3)."""
    unzipped = Path(tempfile.mkdtemp(dir=tmp, prefix=fmu.stem))
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(unzipped)
    proc = subprocess.run(
        [str(exe), str(unzipped), "--bench", str(steps)],
        capture_output=True,
        text=True,
        env=env,
        timeout=900,
    )
    match = re.search(r"([0-9.]+) steps/s", proc.stdout)
    if match is None:
        raise RuntimeError(f"c_host failed: {proc.stdout}{proc.stderr[-2000:]}")
    return float(match.group(1))


def pythonfmu_host_env() -> dict | None:
    """LD_PRELOAD of libpython and the site-packages with numpy/scipy for a C host."""
    libdir, name = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LDLIBRARY")
    if not (libdir and name and name.endswith(".so")) or not (Path(libdir) / name).exists():
        return None
    site = sysconfig.get_paths()["purelib"]
    return dict(os.environ, LD_PRELOAD=str(Path(libdir) / name), PYTHONPATH=site)


def verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--host-steps", type=int, default=2_000_000, help="C host steps")
    parser.add_argument("--fmu", help="pythonfmu FMU to benchmark (default: the cached build)")
    args = parser.parse_args()
    n = args.steps
    inputs = track_inputs(n)
    t_np = bench_numpy(inputs)
    rate_np = n / t_np
    print(f"bare numpy loop, same system: {rate_np:10.0f} steps/s ({1e6 / rate_np:.2f} us/step)")

    # ---- native FMUs through fmpy, next to the empty native FMU on the same path
    print("\nnative FMU through fmpy (set 8, doStep, get 3), next to an empty native FMU:")
    ok_native = True
    empty_names = ([f"u{i}" for i in range(1, 9)], ["y1", "y2", "y3"])
    for v in (2, 3):
        fmu = ensure_native_fmu(v)
        empty = package.ensure(EMPTY_NATIVE, v, platform_names=[host_platform(v)])
        # Interleaved, best of REPEAT: both see the same machine (it is shared).
        runs = [
            (bench_native(fmu, v, inputs), bench_native(empty, v, inputs, empty_names))
            for _ in range(REPEAT)
        ]
        t_w, t_r = (min(r[0][i] for r in runs) for i in (0, 1))
        e_w, e_r = (min(r[1][i] for r in runs) for i in (0, 1))
        for path, t_fmu, t_empty in (("wrapped", t_w, e_w), ("raw", t_r, e_r)):
            ratio = t_fmu / t_empty
            ok = ratio <= TARGET_NATIVE_OVER_EMPTY
            ok_native &= ok
            print(
                f"  FMI {v} {path:<7}: {n / t_fmu:9.0f} steps/s ({1e6 * t_fmu / n:5.2f} us), "
                f"empty {n / t_empty:9.0f} steps/s ({1e6 * t_empty / n:5.2f} us): "
                f"ratio {ratio:.2f}, target <= {TARGET_NATIVE_OVER_EMPTY}: {verdict(ok)}"
            )

    # ---- the C host
    print("\nC host (examples/c_host, set 8 inputs, doStep, get 3 outputs):")
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        exe = c_host(tmp)
        host_rates = {}
        for v in (2, 3):
            fmu = ensure_native_fmu(v)
            host_rates[v] = max(run_c_host(exe, fmu, tmp, args.host_steps) for _ in range(REPEAT))
            ok = host_rates[v] >= TARGET_C_HOST
            print(
                f"  native FMI {v}: {host_rates[v]:12.0f} steps/s "
                f"({1e6 / host_rates[v]:.3f} us/step), target >= {TARGET_C_HOST:.0f}: {verdict(ok)}"
            )
        env = pythonfmu_host_env()
        path = args.fmu or ensure_fmu(backend="python")
        if env is None:
            print("  pythonfmu FMU: skipped (this Python has no shared libpython to preload)")
        else:
            steps = max(1000, min(args.host_steps, 100_000))
            rate = run_c_host(exe, Path(path), tmp, steps, env=env)
            print(f"  pythonfmu FMU: {rate:12.0f} steps/s ({1e6 / rate:.2f} us/step), reference")

    # ---- the pythonfmu FMU (issue 4)
    print("\npythonfmu FMU through FMU2Slave:")
    t_fmu, parts = bench_fmu(path, inputs)
    t_empty, t_empty_raw = bench_empty_fmu(inputs)
    t_raw = parts.pop("raw loop")
    rate = n / t_fmu
    ratio = t_fmu / t_np
    print(f"  FMU {path}")
    print(f"  wrapped (set 8, doStep, get 3): {rate:10.0f} steps/s  ({1e6 / rate:.2f} us/step)")
    for name, sec in parts.items():
        print(f"      {name:<11} alone: {1e6 * sec:6.2f} us/call")
    print(f"  ratio FMU / numpy time: {ratio:.2f}")
    print(
        f"  empty pythonfmu FMU through FMU2Slave: {n / t_empty:10.0f} steps/s "
        f"({1e6 * t_empty / n:.2f} us/step): ratio floor empty / numpy = {t_empty / t_np:.2f}"
    )
    print(
        f"  raw fmi2 calls: {n / t_raw:10.0f} steps/s ({1e6 * t_raw / n:.2f} us/step), "
        f"empty FMU {1e6 * t_empty_raw / n:.2f} us/step"
    )
    print(f"  target >= {TARGET_RATE:.0f} steps/s (issue 4): {verdict(rate >= TARGET_RATE)}")
    print(f"  target ratio <= {TARGET_RATIO:g} (issue 4): {verdict(ratio <= TARGET_RATIO)}")
    ok_host = all(r >= TARGET_C_HOST for r in host_rates.values())
    print(f"\nnative targets (issue 9): fmpy paths {verdict(ok_native)}, C host {verdict(ok_host)}")


if __name__ == "__main__":
    main()
