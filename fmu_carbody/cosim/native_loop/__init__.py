"""The native master loop: the host's fixed-step FMI 2.0 / 3.0 loop in C (docs/design.md §7.7).

``loop.c`` comes prebuilt in the wheel for every platform (docs/design.md §7.8), or is
compiled once per source digest by the pinned zig for this machine's platform (cached like
the FMUs, :func:`fmu_carbody.fmu.build.cache_dir`); it is loaded with ctypes. It
loads a native FMU's binary itself (dlopen / LoadLibrary) and calls only its FMI functions.
:class:`NativeFmu` is one instance of one FMU (of either FMI version); :func:`run_blocks` runs
the stepping loop in blocks of steps so that Ctrl-C is honoured between blocks, with a
controller FMU (:class:`Coupling`) and a source FMU (:class:`Source`, the track of an SSP
package) coupled as a fixed-step Jacobi master.
"""

from __future__ import annotations

import ctypes
import functools
import hashlib
import logging
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "FMI2_STATUS",
    "NativeFmu",
    "NativeLoopError",
    "Source",
    "build_prebuilt",
    "loop_library",
    "run_blocks",
]

_SOURCE = Path(__file__).resolve().parent / "loop.c"
_LIBRARY = "fmu_carbody_loop"
#: fmi2Status names by value (fmi3Status has the same values, without Pending).
FMI2_STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
#: loop.c's failure code of an fmi3DoStep that asked to terminate the simulation.
_TERMINATE_REQUESTED = 16
#: Most inputs of a controller FMU that loop.c couples (``NL_MAX_COUPLED``).
MAX_CONTROLLER_INPUTS = 32
#: The host's logger: FMU log messages of native-loop runs go here.
LOGGER = logging.getLogger("fmu_carbody.cosim.host")
_LEVELS = (logging.INFO, logging.WARNING, logging.ERROR, logging.ERROR, logging.CRITICAL)


class NativeLoopError(RuntimeError):
    """An FMU of the native loop could not be loaded or returned a status worse than
    Warning; the message names the FMU, the call and (mid-run) the step."""


_LOG_FN = ctypes.CFUNCTYPE(
    None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p
)


class _Block(ctypes.Structure):
    """``nl_block`` of loop.c: one block of steps and, on failure, where it stopped."""

    _fields_ = [
        ("vehicle", ctypes.c_void_p),
        ("controller", ctypes.c_void_p),
        ("source", ctypes.c_void_p),
        ("k_start", ctypes.c_long),
        ("k_stop", ctypes.c_long),
        ("times", ctypes.c_void_p),
        ("h", ctypes.c_double),
        ("u", ctypes.c_void_p),
        ("u_stride", ctypes.c_long),
        ("n_set", ctypes.c_int),
        ("vr_in", ctypes.c_void_p),
        ("y", ctypes.c_void_p),
        ("n_out", ctypes.c_int),
        ("vr_out", ctypes.c_void_p),
        ("n_ctrl_in", ctypes.c_int),
        ("ctrl_vr_in", ctypes.c_void_p),
        ("ctrl_cols", ctypes.c_void_p),
        ("ctrl_vr_out", ctypes.c_void_p),
        ("ctrl_first", ctypes.c_int),
        ("n_src", ctypes.c_int),
        ("src_vr_out", ctypes.c_void_p),
        ("fail_step", ctypes.c_long),
        ("fail_status", ctypes.c_int),
        ("fail_fmu", ctypes.c_int),
        ("fail_call", ctypes.c_char_p),
    ]


def _host_platform():
    """This machine's platform (that of its FMI 3.0 platform tuple): its zig target and suffix."""
    import fmpy

    from ...fmu.native.toolchain import FMI3_PLATFORMS

    for platform in FMI3_PLATFORMS:
        if platform.name == fmpy.platform_tuple:
            return platform
    raise NativeLoopError(f"the native loop has no build for platform {fmpy.platform_tuple}")


def _key(target: str) -> str:
    """Digest of the library for a zig ``target``: source, target, flags and the pinned zig."""
    from ...fmu.native.toolchain import COMPILE_FLAGS, ZIG_VERSION

    text = f"{target} {COMPILE_FLAGS} {ZIG_VERSION}".encode()
    return hashlib.sha256(_SOURCE.read_bytes() + text).hexdigest()[:16]


def _folder(target: str) -> str:
    from ... import __version__

    return f"native-loop-{__version__}-{_key(target)}"


def _compile(target: str, suffix: str, dest: Path) -> Path:
    """Compile loop.c for ``target`` into ``dest`` (atomically) and return its path."""
    from ...atomic import atomic_write
    from ...fmu.native.toolchain import compile_shared

    path = dest / f"{_LIBRARY}{suffix}"
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(path, "wb") as fh, _scratch() as tmp:
        out = Path(tmp) / path.name
        compile_shared([_SOURCE], target, out, libraries=("dl",) if "linux" in target else ())
        fh.write(out.read_bytes())
    return path


def build_prebuilt(out_dir: str | Path) -> list[Path]:
    """loop.c for every FMI 3.0 platform into ``out_dir/native-loop-<version>-<key>/``, as the
    wheel carries it (docs/design.md §7.8); called by ``setup.py``."""
    from ...fmu.native.toolchain import FMI3_PLATFORMS

    return [
        _compile(p.targets[0], p.suffix, Path(out_dir) / _folder(p.targets[0]))
        for p in FMI3_PLATFORMS
    ]


@functools.lru_cache(maxsize=1)
def loop_library() -> ctypes.CDLL:
    """loop.c as a shared library for this machine: the wheel's prebuilt one for this source,
    else built once per source digest by the pinned zig and cached."""
    from ...fmu.build import cache_dir
    from ...fmu.native.package import PREBUILT_DIR

    platform = _host_platform()
    target = platform.targets[0]
    name = f"{_LIBRARY}{platform.suffix}"
    path = PREBUILT_DIR / _folder(target) / name
    if not path.is_file():
        path = cache_dir() / _folder(target) / name
        if not path.is_file():
            _compile(target, platform.suffix, path.parent)
    return _declare(ctypes.CDLL(str(path)))


def _scratch():
    import tempfile

    return tempfile.TemporaryDirectory(prefix="native_loop_")


def _declare(lib: ctypes.CDLL) -> ctypes.CDLL:
    vp, sz, i = ctypes.c_void_p, ctypes.c_size_t, ctypes.c_int
    lib.nl_open.restype = vp
    lib.nl_open.argtypes = [ctypes.c_char_p, i, _LOG_FN, vp, ctypes.c_char_p, sz]
    lib.nl_instantiate.argtypes = [vp, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, i]
    lib.nl_setup_experiment.argtypes = [vp, ctypes.c_double, ctypes.c_double]
    for name in ("nl_enter_initialization", "nl_exit_initialization", "nl_terminate"):
        getattr(lib, name).argtypes = [vp]
    for name in ("nl_set_real", "nl_get_real", "nl_set_integer"):
        getattr(lib, name).argtypes = [vp, vp, sz, vp]
    lib.nl_close.argtypes = [vp]
    lib.nl_close.restype = None
    lib.nl_run.argtypes = [ctypes.POINTER(_Block)]
    return lib


def _u32(values: Sequence[int]) -> ctypes.Array:
    return (ctypes.c_uint * max(len(values), 1))(*values)


class NativeFmu:
    """One instance of a native FMU's binary, loaded and called by the native loop.

    Parameters
    ----------
    binary : Path
        The FMU's shared library for this platform (``binaries/<platform>/<id><suffix>``).
    label : str
        Names the FMU in errors and log records (e.g. its file name).
    instance, guid, resources : str
        The instance name, the GUID (FMI 2.0) or instantiation token (FMI 3.0), and the
        resource location: the ``file:`` URI of ``resources`` (FMI 2.0) or its path with a
        trailing separator (FMI 3.0).
    version : {2, 3}
        The FMU's FMI version: which functions are called (``fmi2SetReal`` or
        ``fmi3SetFloat64``, ...).

    Raises
    ------
    NativeLoopError
        If the binary cannot be loaded, lacks an FMI function of its version, or the
        instantiation fails (with the FMU's last log message, e.g. a wrong GUID).
    """

    def __init__(
        self, binary: Path, label: str, instance: str, guid: str, resources: str, version: int = 2
    ) -> None:
        self.lib = loop_library()
        self.label = label
        self.version = version
        self.prefix = f"fmi{version}"
        self.last_message = ""
        self._log = _LOG_FN(self._on_log)  # kept alive as long as the instance
        err = ctypes.create_string_buffer(2048)
        self.handle = self.lib.nl_open(
            str(binary).encode(), version, self._log, None, err, len(err)
        )
        if not self.handle:
            raise NativeLoopError(f"{label}: {err.value.decode(errors='replace')}")
        if self.lib.nl_instantiate(
            self.handle, instance.encode(), guid.encode(), resources.encode(), 0
        ):
            self.close()
            call = "fmi2Instantiate" if version == 2 else "fmi3InstantiateCoSimulation"
            raise NativeLoopError(f"{label}: {call} failed{self._why()}")

    def _on_log(self, _env: Any, instance: bytes, status: int, category: bytes, text: bytes):
        message = text.decode("utf-8", "replace")
        if status > 1:
            self.last_message = message
        level = _LEVELS[status] if 0 <= status < len(_LEVELS) else logging.ERROR
        LOGGER.log(
            level, "%s (%s) [%s]: %s", self.label, instance.decode(), category.decode(), message
        )

    def _why(self) -> str:
        return f": {self.last_message}" if self.last_message else ""

    def check(self, status: int, call: str, where: str = "") -> None:
        """Raise :class:`NativeLoopError` naming this FMU and ``call`` if ``status`` is worse
        than Warning (or an fmi3DoStep asked to terminate the simulation)."""
        if status == _TERMINATE_REQUESTED:
            raise NativeLoopError(
                f"{self.label}: {call} asked to terminate the simulation{where}{self._why()}"
            )
        if status > 1:
            label = FMI2_STATUS[status] if status < len(FMI2_STATUS) else str(status)
            raise NativeLoopError(
                f"{self.label}: {call} returned {self.prefix}{label}{where}{self._why()}"
            )

    def _call(self, name2: str, name3: str) -> str:
        return name2 if self.version == 2 else name3

    def set_real(self, vrs: Sequence[int], values: Sequence[float]) -> None:
        v = np.ascontiguousarray(values, dtype=float)
        status = self.lib.nl_set_real(self.handle, _u32(vrs), len(vrs), v.ctypes.data)
        self.check(status, self._call("fmi2SetReal", "fmi3SetFloat64"))

    def set_integer(self, vrs: Sequence[int], values: Sequence[int]) -> None:
        v = (ctypes.c_int * max(len(values), 1))(*values)
        status = self.lib.nl_set_integer(self.handle, _u32(vrs), len(vrs), v)
        self.check(status, self._call("fmi2SetInteger", "fmi3SetInt32"))

    def get_real(self, vrs: Sequence[int], out: NDArray[np.float64]) -> None:
        """Read ``vrs`` into the contiguous float array ``out``."""
        status = self.lib.nl_get_real(self.handle, _u32(vrs), len(vrs), out.ctypes.data)
        self.check(status, self._call("fmi2GetReal", "fmi3GetFloat64"))

    def setup_experiment(self, start: float, stop: float) -> None:
        """fmi2SetupExperiment; for FMI 3.0 the times are kept for enter initialisation."""
        self.check(self.lib.nl_setup_experiment(self.handle, start, stop), "fmi2SetupExperiment")

    def enter_initialization(self) -> None:
        status = self.lib.nl_enter_initialization(self.handle)
        self.check(status, f"{self.prefix}EnterInitializationMode")

    def exit_initialization(self) -> None:
        status = self.lib.nl_exit_initialization(self.handle)
        self.check(status, f"{self.prefix}ExitInitializationMode")

    def terminate(self) -> None:
        self.check(self.lib.nl_terminate(self.handle), f"{self.prefix}Terminate")

    def close(self) -> None:
        """Free the instance and unload the binary (once)."""
        if self.handle:
            self.lib.nl_close(self.handle)
            self.handle = None


class Coupling:
    """A controller FMU coupled to the vehicle: its inputs ``vr_in`` are set from the columns
    ``cols`` of the recorded outputs at t_k, its outputs ``vr_out`` are the forces F_k.

    Jacobi (default): its outputs at t_k are read before it steps (a sampled controller's
    one-step delay). ``gauss_seidel``: it steps from t_k first and its outputs at t_{k+1} are
    the forces of the vehicle's step from t_k (no delay; docs/design.md §9.4)."""

    def __init__(
        self,
        fmu: NativeFmu,
        vr_in: Sequence[int],
        cols: Sequence[int],
        vr_out: Sequence[int],
        gauss_seidel: bool = False,
    ) -> None:
        if not 0 < len(vr_in) <= MAX_CONTROLLER_INPUTS or len(cols) != len(vr_in):
            raise ValueError(
                f"controller {fmu.label}: {len(vr_in)} inputs; the native loop couples 1 to "
                f"{MAX_CONTROLLER_INPUTS}, each from one recorded output"
            )
        self.fmu = fmu
        self.gauss_seidel = gauss_seidel
        self.n_in = len(vr_in)
        self.vr_in, self.vr_out = _u32(vr_in), _u32(vr_out)
        self.cols = (ctypes.c_int * len(cols))(*cols)


class Source:
    """A source FMU (the track of an SSP package) coupled Jacobi-style: its outputs ``vr_out``
    at t_k are the first ``len(vr_out)`` (≤ 8) inputs of the vehicle's step from t_k."""

    def __init__(self, fmu: NativeFmu, vr_out: Sequence[int]) -> None:
        if not 0 < len(vr_out) <= 8:
            raise ValueError(f"source {fmu.label}: {len(vr_out)} outputs; at most 8 are coupled")
        self.fmu = fmu
        self.n_out = len(vr_out)
        self.vr_out = _u32(vr_out)


def run_blocks(
    vehicle: NativeFmu,
    coupling: Coupling | None,
    U: NDArray[np.float64],
    Y: NDArray[np.float64],
    t: NDArray[np.float64],
    h: float,
    vr_in: Sequence[int],
    vr_out: Sequence[int],
    n_set: int,
    between: Callable[[int], None],
    block: int,
    source: Source | None = None,
) -> None:
    """Steps 0 … n − 1 of the host's loop in C (docs/design.md §7.7), ``block`` steps per call.

    ``U`` (n + 1, 10) and ``Y`` (n + 1, n_out) are C-contiguous; ``between(done)`` runs after
    each block (Ctrl-C check, progress). With a ``source``, rows 0 … n − 1 of ``U``'s first
    columns are its outputs at t_k, read by the loop. A status worse than Warning raises
    :class:`NativeLoopError` naming the FMU, the call, t_k and the step k.
    """
    vin, vout = _u32(vr_in), _u32(vr_out)
    times = np.ascontiguousarray(t, dtype=float)
    b = _Block(
        vehicle=vehicle.handle,
        times=times.ctypes.data,
        h=h,
        u=U.ctypes.data,
        u_stride=U.shape[1],
        n_set=n_set,
        vr_in=ctypes.addressof(vin),
        y=Y.ctypes.data,
        n_out=Y.shape[1],
        vr_out=ctypes.addressof(vout),
    )
    fmus = [vehicle, None, None]
    if coupling is not None:
        fmus[1] = coupling.fmu
        b.controller = coupling.fmu.handle
        b.n_ctrl_in = coupling.n_in
        b.ctrl_vr_in = ctypes.addressof(coupling.vr_in)
        b.ctrl_cols = ctypes.addressof(coupling.cols)
        b.ctrl_vr_out = ctypes.addressof(coupling.vr_out)
        b.ctrl_first = int(coupling.gauss_seidel)
    if source is not None:
        fmus[2] = source.fmu
        b.source = source.fmu.handle
        b.n_src = source.n_out
        b.src_vr_out = ctypes.addressof(source.vr_out)
    n = t.size - 1
    run = vehicle.lib.nl_run
    for start in range(0, n, block):
        b.k_start, b.k_stop = start, min(start + block, n)
        stopped = run(ctypes.byref(b))
        if stopped == 2:  # the Coupling and Source checks make this unreachable
            raise NativeLoopError(f"{vehicle.label}: the native loop cannot couple this block")
        if stopped:
            k = b.fail_step
            fmu = fmus[b.fail_fmu]
            fmu.check(b.fail_status, b.fail_call.decode(), f" at t = {t[k]:.6g} s (step {k})")
        between(b.k_stop - start)
