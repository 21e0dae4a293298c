"""Helpers of the native-FMU tests: host builds of test programs, the core probe, slaves.

Builds go through the product toolchain (zig from the ``ziglang`` package) and are cached per
source digest in pytest's cache directory (tests/conftest.py), so a session compiles each
thing once and a later session with the same sources not at all.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import numpy as np
from fmpy import read_model_description
from fmpy.fmi3 import FMU3Slave

from fmu_carbody import VehicleParameters
from fmu_carbody.fmu.interface import PARAMETERS
from fmu_carbody.fmu.native import CARBODY, package, toolchain

from . import platforms
from .fmu_driver import Slave

DATA = Path(__file__).parent / "data"
#: The common C sources, and every folder of native C sources (common/ and one per model).
SRC = package.COMMON_DIR
SRC_DIRS = package.SOURCE_DIRS
ROOT = Path(__file__).resolve().parent.parent
HOST_TARGET = "x86_64-linux-gnu"


def _digest(paths, extra: str) -> str:
    h = hashlib.sha256(extra.encode())
    for p in paths:
        h.update(Path(p).name.encode() + b"\0" + Path(p).read_bytes())
    return h.hexdigest()[:16]


def generated_headers(cache: Path) -> Path:
    """A folder holding the headers the native builds generate besides fmu_variables.h (the
    carbody's cv_parameters.h), for programs that compile the model cores directly."""
    texts = package.generated_headers(CARBODY)
    key = _digest([], repr(sorted(texts.items())))
    out = Path(cache) / f"generated-{key}"
    if not out.is_dir():
        tmp = out.with_name(out.name + f".tmp{os.getpid()}")
        tmp.mkdir(parents=True, exist_ok=True)
        for name, text in texts.items():
            (tmp / name).write_text(text, encoding="utf-8")
        try:
            tmp.rename(out)
        except OSError:
            shutil.rmtree(tmp, ignore_errors=True)  # another process was first
    return out


def build_cached(cache: Path, name: str, sources, target: str, *, shared: bool, flags=()) -> Path:
    """Compile ``sources`` (with the native sources, the generated headers and the FMI headers
    on the include path) for a zig ``target``; cached under ``cache`` by a digest of the
    sources, headers, target and flags."""
    sources = [Path(s) for s in sources]
    include = [*SRC_DIRS, generated_headers(cache)]
    headers = sorted(h for d in include for h in d.glob("*.h"))
    key = _digest(
        [*sources, *headers], f"{name} {target} {shared} {flags} {toolchain.zig_version()}"
    )
    out = Path(cache) / f"{name}-{key}" / name
    if out.is_file():
        return out
    base = [f for f in toolchain.COMPILE_FLAGS if f not in ("-s",)]
    if shared:
        toolchain.compile_shared(sources, target, out, include_dirs=include, flags=[*base, *flags])
        return out
    tmp = out.with_name(out.name + ".tmp")
    cmd = [
        *toolchain.zig_command(),
        "cc",
        "-target",
        target,
        *base,
        *flags,
        "-isystem",
        str(toolchain.fmi_headers()),
        *(f"-I{d}" for d in include),
        "-o",
        str(tmp),
        *map(str, sources),
    ]
    if "linux" in target:
        cmd += ["-ldl", "-lm"]

    tmp.parent.mkdir(parents=True, exist_ok=True)
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=tmp.parent, timeout=900)
    if proc.returncode != 0:
        raise toolchain.CompileError(f"{' '.join(cmd)}\n{proc.stdout}{proc.stderr}")
    if proc.stdout.strip() or proc.stderr.strip():
        raise toolchain.CompileError(f"warnings building {name}:\n{proc.stdout}{proc.stderr}")
    tmp.replace(out)
    return out


#: AddressSanitizer + UBSan, every report fatal (the robustness and conformance harnesses).
SANITIZER_FLAGS = (
    *("-std=c99", "-O1", "-g", "-Wall", "-Wextra", "-Werror"),
    *("-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer"),
)
#: Environment of a sanitized run: leaks and any report end it with exit code 99 or 98.
SANITIZER_ENV = {
    "ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0:exitcode=99",
    "UBSAN_OPTIONS": "print_stacktrace=1:halt_on_error=1:exitcode=98",
}


def build_sanitized(cache: Path, name: str, sources, include_dir: Path, *, flags=()) -> Path:
    """Compile ``sources`` with :data:`SANITIZER_FLAGS` (the FMI headers and ``include_dir``
    on the include path; ``-shared -fPIC`` in ``flags`` for a library), cached under ``cache``
    by a digest of the sources, the headers of ``include_dir`` and the flags. Skips the test
    when no compiler with a sanitizer runtime is there (a failure where the platform is
    required, tests/platforms.py)."""
    cc = platforms.sanitizer_compiler()
    sources = [Path(s) for s in sources]
    headers = sorted(Path(include_dir).glob("*.h"))
    key = _digest([*sources, *headers], f"{name} {cc} {SANITIZER_FLAGS} {tuple(flags)}")
    out = Path(cache) / f"sanitized-{name}-{key}" / name
    if out.is_file():
        return out
    out.parent.mkdir(parents=True, exist_ok=True)
    cmd = [cc, *SANITIZER_FLAGS, *flags, "-isystem", str(toolchain.fmi_headers())]
    cmd += [f"-I{include_dir}", "-o", str(out.with_suffix(".tmp")), *map(str, sources)]
    build = subprocess.run([*cmd, "-lm", "-ldl"], capture_output=True, text=True, timeout=900)
    if build.returncode != 0:
        platforms.sanitizer_runtime_missing(cc, build.stderr)
    assert build.returncode == 0, build.stderr
    out.with_suffix(".tmp").replace(out)
    return out


def run_sanitized(args, timeout: float = 600) -> subprocess.CompletedProcess:
    """Run a sanitized program; fails the test on any sanitizer report."""
    run = subprocess.run(
        [str(a) for a in args],
        capture_output=True,
        text=True,
        env=dict(os.environ, **SANITIZER_ENV),
        timeout=timeout,
    )
    report = "Sanitizer" in run.stderr or "runtime error" in run.stderr
    assert not report, run.stdout[-2000:] + run.stderr[-4000:]
    return run


def probe_library(cache: Path) -> ctypes.CDLL:
    """The model core plus tests/data/native_probe.c as a host shared library."""
    path = build_cached(
        cache,
        "libnative_probe.so",
        [
            package.COMMON_DIR.parent / "carbody" / "carbody_model.c",
            SRC / "linalg.c",
            DATA / "native_probe.c",
        ],
        HOST_TARGET,
        shared=True,
    )
    lib = ctypes.CDLL(str(path))
    dp = ctypes.POINTER(ctypes.c_double)
    ip = ctypes.POINTER(ctypes.c_int)
    lib.probe_check.argtypes = [dp, ctypes.c_int, ip, ip, dp, ctypes.c_char_p, ctypes.c_int]
    lib.probe_state_space.argtypes = [dp, ctypes.c_int, dp, dp, dp, dp, ip]
    lib.probe_step_maps.argtypes = [dp, ctypes.c_int, ctypes.c_double, dp]
    lib.probe_equilibrium.argtypes = [dp, ctypes.c_int, dp, dp]
    lib.probe_expm.argtypes = [ctypes.c_int, dp, dp]
    lib.probe_roots.argtypes = [ctypes.c_int, dp]
    lib.probe_mode_shapes.argtypes = [ctypes.c_double, ctypes.c_double, ctypes.c_int, dp]
    lib.probe_exp.argtypes = [ctypes.c_double]
    lib.probe_exp.restype = ctypes.c_double
    lib.probe_sincos.argtypes = [ctypes.c_double, dp, dp]
    cp, sz = ctypes.c_char_p, ctypes.c_size_t
    lib.probe_carbody_state_space.argtypes = [dp, cp, sz, dp, dp, dp, dp, ip, cp, ctypes.c_int]
    lib.probe_carbody_shapes.argtypes = [cp, sz, ctypes.c_double, dp, cp, ctypes.c_int]
    return lib


def ptr(a: np.ndarray):
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


def param_vector(params: VehicleParameters, sensors, n_modes: int | None = None) -> np.ndarray:
    """The probe's 22 Real parameters: the 19 of the vehicle in value-reference order (unused
    modes: defaults), then the sensor fractions x / L of positions ``sensors`` [m]."""
    out = []
    for p in PARAMETERS:
        if p.index is None:
            out.append(float(getattr(params, p.field)))
        else:
            values = getattr(params, p.field)
            out.append(float(values[p.index]) if p.index < len(values) else p.default)
    out += [float(x) / params.carbody_length for x in sensors]
    return np.array(out, dtype=float)


class Slave3(Slave):
    """One FMU instance driven through fmpy's FMU3Slave, with the API of fmu_driver.Slave."""

    def __init__(self, fmu_path, name="car", start=None, init=True):
        self.md = read_model_description(str(fmu_path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.messages: list[tuple[int, str]] = []

        def log(_env, status, _category, message):
            self.messages.append((status, message.decode("utf-8", "replace")))

        self.fmu = FMU3Slave(
            guid=self.md.guid,
            unzipDirectory=unpacked(fmu_path),
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.fmu.instantiate(loggingOn=True, logMessage=log)
        if init:
            self.initialize(start or {})

    def set(self, values: dict) -> None:
        reals = {k: v for k, v in values.items() if self.types[k] == "Float64"}
        ints = {k: v for k, v in values.items() if self.types[k] == "Int32"}
        bools = {k: v for k, v in values.items() if self.types[k] == "Boolean"}
        if reals:
            self.fmu.setFloat64([self.vr[k] for k in reals], [float(v) for v in reals.values()])
        if ints:
            self.fmu.setInt32([self.vr[k] for k in ints], [int(v) for v in ints.values()])
        if bools:
            self.fmu.setBoolean([self.vr[k] for k in bools], [bool(v) for v in bools.values()])

    def get(self, names):
        return self.fmu.getFloat64([self.vr[n] for n in names])

    def initialize(self, start: dict, t0: float = 0.0) -> None:
        self.set(start)
        self.fmu.enterInitializationMode(startTime=t0)
        self.fmu.exitInitializationMode()


def slave(fmu_path, fmi_version: int, **kwargs):
    """An FMU2Slave- or FMU3Slave-driven instance with one API (set/get/step/errors/close)."""
    return (Slave if fmi_version == 2 else Slave3)(fmu_path, **kwargs)


_unpacked: dict[str, str] = {}


def unpacked(fmu_path) -> str:
    """One extraction directory per FMU file."""
    from fmpy import extract

    key = str(fmu_path)
    if key not in _unpacked:
        _unpacked[key] = extract(key)
    return _unpacked[key]


def extract_to(fmu_path, dest: Path) -> Path:
    if dest.exists():
        shutil.rmtree(dest)
    with zipfile.ZipFile(fmu_path) as zf:
        zf.extractall(dest)
    return dest


def check_exports(fmu_path, fmi_version: int, tmp: Path) -> None:
    """Every binary of a native FMU (one per platform) exports exactly the FMI functions
    (tests/test_native_platforms.py reads the ELF, PE and Mach-O export tables)."""
    from .test_native_platforms import (
        MACHO_LINKER_SYMBOLS,
        _binaries,
        _elf_exports,
        _fmi_functions,
        _macho_exports,
        _pe_exports,
    )

    expected = _fmi_functions(fmi_version)
    binaries = _binaries(fmu_path)
    platforms = {p.name for p in toolchain.platforms(fmi_version)}
    assert {n.split("/")[1] for n in binaries} == platforms
    for name, data in binaries.items():
        if name.endswith(".so"):
            assert _elf_exports(data)[0] == expected, name
        elif name.endswith(".dll"):
            assert _pe_exports(data) == expected, name
        else:
            for arch, exports in _macho_exports(data, tmp).items():
                assert exports - MACHO_LINKER_SYMBOLS == {"_" + f for f in expected}, arch


__all__ = [
    "DATA",
    "HOST_TARGET",
    "ROOT",
    "SANITIZER_ENV",
    "SANITIZER_FLAGS",
    "SRC",
    "SRC_DIRS",
    "Slave3",
    "build_cached",
    "build_sanitized",
    "check_exports",
    "extract_to",
    "param_vector",
    "probe_library",
    "ptr",
    "run_sanitized",
    "slave",
    "unpacked",
]


def fmi_functions(fmi_version: int) -> set[str]:
    """Every function the FMI header declares (FMIx_Export fmixNameTYPE fmixName;)."""
    text = (toolchain.fmi_headers() / f"fmi{fmi_version}Functions.h").read_text()
    names = set(re.findall(rf"FMI{fmi_version}_Export\s+fmi{fmi_version}\w+TYPE\s+(\w+);", text))
    assert len(names) > 40
    return names


def get_state(s, fmi_version):
    return s.fmu.getFMUstate() if fmi_version == 2 else s.fmu.getFMUState()


def set_state(s, fmi_version, state):
    return (s.fmu.setFMUstate if fmi_version == 2 else s.fmu.setFMUState)(state)


def serialise_state(s, fmi_version, state) -> bytes:
    f = s.fmu
    return bytes(f.serializeFMUstate(state) if fmi_version == 2 else f.serializeFMUState(state))


def deserialise_state(s, fmi_version, blob: bytes):
    f = s.fmu
    return f.deSerializeFMUstate(blob) if fmi_version == 2 else f.deserializeFMUState(blob)


#: This machine's platform directory per FMI version (tests build carbody FMUs for it only).
HOST_PLATFORMS = {2: ["linux64"], 3: ["x86_64-linux"]}


def carbody_fmu(cache: Path, carbody, fmi_version: int) -> Path:
    """A native carbody build (docs/design.md §7.1) of ``carbody`` for this machine's platform,
    cached under ``cache`` by its digest."""
    from fmu_carbody.fmu.native import package
    from fmu_carbody.fmu.native.carbody import carbody_spec

    spec = carbody_spec(carbody)
    return package.ensure(spec, fmi_version, Path(cache), HOST_PLATFORMS[fmi_version])


def fe_with_equipment(n_modes: int = 12, items: int = 2):
    """A non-uniform FE carbody (softer ends, asymmetric suspension) with suspended items."""
    from fmu_carbody.model.equipment import Equipment, tuned_equipment
    from fmu_carbody.model.fe_beam import beam_carbody

    cb = beam_carbody(
        24.5,
        bending_stiffness=(1.3e9, 2.2e9, 1.6e9),
        mass_per_length=(1300.0, 1450.0, 1380.0),
        breaks=(4.0, 19.0),
        n_modes=n_modes,
        suspension_positions=(3.2, 20.6),
        n_elements=30,
        name="FE test carbody",
    )
    eq = [tuned_equipment(cb, 1, 3000.0, 12.0, "converter")]
    eq += [Equipment(1500.0, 2.0e6, 8.0e3, 17.5, "tank")][: items - 1]
    return cb.with_equipment(eq[:items])


def python_state_space(params: VehicleParameters, sensors):
    """(A, B, C, D) of the Python model with the FMU's output rows (the C core's reference)."""
    from fmu_carbody import VerticalVehicle
    from fmu_carbody.fmu.interface import output_maps

    vehicle = VerticalVehicle(params)
    maps = output_maps(vehicle, sensors)
    return (
        vehicle.A,
        vehicle.B,
        np.vstack([o.C for o in maps]),
        np.vstack([o.D for o in maps]),
    )


def assert_rows_close(got, ref, rtol, what):
    """|got - ref| <= rtol * max|ref| row by row: each row is one equation (or output) in one
    unit, its entries sums of the same terms."""
    scale = np.abs(ref).max(axis=1, keepdims=True)
    err = np.abs(got - ref) / np.where(scale > 0, scale, 1.0)
    assert np.all(np.where(scale > 0, err, np.abs(got)) <= rtol), (what, err.max())


def resource_dir(spec, dest) -> str:
    """The spec's resources/ written to ``dest``: the location a C harness passes
    (FMU_TEST_RESOURCES, a directory ending in '/')."""
    dest.mkdir(parents=True, exist_ok=True)
    for name, data in spec.resources.items():
        (dest / name).write_bytes(bytes(data))
    return str(dest) + "/"
