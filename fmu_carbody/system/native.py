"""The SSP package in the native master loop (docs/design.md §7.7, §9.3, §9.4).

:func:`run_native_system` runs the whole package — track, carbody and (optional) controller
FMU, each through its own FMI functions — in the C loop of :mod:`fmu_carbody.cosim.native_loop`
as a fixed-step Jacobi master with libcosim's coupling: the track's outputs at t_k are the
carbody's track inputs of the step from t_k (no delay), the carbody's outputs at t_k the
controller's inputs and the controller's outputs at t_k the forces held over [t_k, t_{k+1}]
(the one-step delay of a sampled controller). Initialisation transfers the connections once,
in order (track, carbody, controller), as libcosim's iteration converges to for this system.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import os
import tempfile
import time
import zipfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..cosim.host import DEFAULT_OUTPUTS
from ..cosim.native_loop import NativeLoopError
from ..cosim.results import SimulationResult
from .result import system_result
from .ssp import FORCES, TRACK_OUTPUTS, SystemRun, read_ssp, ssv_values

__all__ = ["package_is_native", "run_native_system"]

#: Steps per call of the loop: Ctrl-C is honoured between blocks (as the host's, §7.7).
_BLOCK = 20000


def package_is_native(ssp_path: str | os.PathLike, info: SystemRun | None = None) -> bool:
    """True if every FMU of the package is a native FMU (none is a pythonfmu FMU): the package
    can run in the native loop."""
    from ..fmu import fmu_backend

    info = read_ssp(ssp_path) if info is None else info
    with zipfile.ZipFile(ssp_path) as zf:
        return all(fmu_backend(io.BytesIO(zf.read(e))) == "native" for e in info.fmus.values())


class _Component:
    """One component's FMU: its model description, value references by name, and the files
    the native loop needs (this platform's binary, the resources) extracted under ``tmp``."""

    def __init__(self, zf: zipfile.ZipFile, info: SystemRun, name: str, tmp: Path) -> None:
        import fmpy

        data = zf.read(info.fmus[name])
        self.md = fmpy.read_model_description(io.BytesIO(data))
        # Only the binary (flat, next to the others) and the resources: few files and folders
        # to write and remove, a measurable part of a package's run (docs/design.md §7.7).
        platform = fmpy.platform_tuple if self.md.fmiVersion == "3.0" else fmpy.platform
        library = self.md.coSimulation.modelIdentifier + fmpy.sharedLibraryExtension
        self.binary = tmp / f"{name}-{library}"
        self.resources = tmp / name
        self.resources.mkdir()
        self.label = f"{info.fmus[name]} ({name})"
        with zipfile.ZipFile(io.BytesIO(data)) as fmu:
            entry = f"binaries/{platform}/{library}"
            if entry not in fmu.namelist():
                raise NativeLoopError(f"{self.label}: no {entry}: no binary for this platform")
            self.binary.write_bytes(fmu.read(entry))
            for entry in fmu.namelist():
                if entry.startswith("resources/") and not entry.endswith("/"):
                    target = self._inside_resources(entry)
                    target.parent.mkdir(parents=True, exist_ok=True)
                    target.write_bytes(fmu.read(entry))
        self.name = name
        self.vrs = {v.name: v.valueReference for v in self.md.modelVariables}
        entry = info.bindings.get(name)
        self.values = ssv_values(zf.read(entry), entry) if entry else {}

    def _inside_resources(self, entry: str) -> Path:
        """Where resource ``entry`` is extracted; an entry naming a place outside the
        resources folder (``..``, an absolute path) is refused: a package is user input."""
        root = self.resources.resolve()
        target = (root / entry[len("resources/") :]).resolve()
        if not target.is_relative_to(root) or target == root:
            raise ValueError(
                f"{self.label}: entry {entry!r} names a file outside the FMU's resources/ "
                "folder; refused (nothing extracted there)"
            )
        return target

    def open(self, stack: contextlib.ExitStack, stop: float):
        """Instantiate it in the native loop and set its SSV parameter values."""
        from ..cosim.host import open_native

        fmu = open_native("", self.md, self.label, self.name, self.binary, self.resources)
        stack.callback(fmu.close)
        fmu.setup_experiment(0.0, stop)
        reals = {n: v for n, v in self.values.items() if isinstance(v, float)}
        ints = {n: v for n, v in self.values.items() if n not in reals}
        if reals:
            fmu.set_real([self.vrs[n] for n in reals], [float(v) for v in reals.values()])
        if ints:
            fmu.set_integer([self.vrs[n] for n in ints], [int(v) for v in ints.values()])
        return fmu


def run_native_system(
    ssp_path: str | os.PathLike,
    outputs: Sequence[str] = DEFAULT_OUTPUTS,
    *,
    progress: bool | None = None,
    info: SystemRun | None = None,
) -> SimulationResult:
    """Run the package, every FMU native, in the native loop (docs/design.md §7.7).

    Records the carbody ``outputs`` (and the controller's inputs), the track outputs as the
    wheelset inputs and the controller's outputs at every t_k as the forces (zero without a
    controller). The result's ``loop`` is ``"native"``. ``info``: the package's
    :func:`~fmu_carbody.system.ssp.read_ssp`, if already read.

    Raises
    ------
    ValueError
        If an FMU of the package is a pythonfmu FMU (run it with ``loop="python"``), or a
        requested output is not an output of the carbody FMU.
    NativeLoopError
        If an FMU cannot be loaded or returns a status worse than Warning (naming the FMU
        entry, its component, the call and the step).
    """
    info = read_ssp(ssp_path) if info is None else info
    if not package_is_native(ssp_path, info):
        raise ValueError(
            f"{ssp_path}: a component's FMU is a pythonfmu FMU; the native loop runs native "
            "FMUs only (use loop='python')"
        )
    names = list(dict.fromkeys([*outputs, *info.controller_inputs]))
    n = round(info.duration_s / info.step_s)
    t = np.arange(n + 1) * info.step_s
    U = np.zeros((n + 1, 10))
    Y = np.zeros((n + 1, len(names)))
    with contextlib.ExitStack() as stack, zipfile.ZipFile(ssp_path) as zf:
        tmp = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="fmu_carbody_ssp_")))
        parts = {c: _Component(zf, info, c, tmp) for c in info.fmus}
        _check_outputs(parts["carbody"], names)
        started = time.perf_counter()
        _run(stack, parts, names, U, Y, t, info.step_s, progress)
        wall = time.perf_counter() - started
    recorded = {name: Y[:, i].copy() for i, name in enumerate(names)}
    z, dz = U[:, :4].copy(), U[:, 4:8].copy()
    source = f"native loop: {ssp_path}"
    result = system_result(info, t, recorded, z, dz, U[:, 8:10].copy(), source, wall, "native")
    if info.controller is None:
        return result
    # The one-step delay of the Jacobi coupling (docs/design.md §9.4), as the host says it.
    label = f"{info.controller!r}, delayed 1 step(s) (Jacobi coupling of its FMU)"
    return dataclasses.replace(result, controller=label)


def _check_outputs(carbody: _Component, names: Sequence[str]) -> None:
    outs = [v.name for v in carbody.md.modelVariables if v.causality == "output"]
    for name in names:
        if name not in outs:
            raise ValueError(
                f"output {name!r}: not an output of {carbody.label}; choose from {', '.join(outs)}"
            )


def _run(stack, parts: dict[str, _Component], names, U, Y, t, h: float, progress) -> None:
    """Initialise the components in connection order, run the loop, read the last row."""
    from ..cosim.host import run_native_blocks
    from ..cosim.native_loop import Source

    stop = float(t[-1])
    track, car = parts["track"], parts["carbody"]
    src = track.open(stack, stop)
    src.enter_initialization()
    src.exit_initialization()
    track_vrs = [track.vrs[n] for n in TRACK_OUTPUTS]
    src.get_real(track_vrs, U[0, :8])  # the track at t_0: the carbody's equilibrium
    vehicle = car.open(stack, stop)
    vr_in = [car.vrs[n] for n in (*TRACK_OUTPUTS, *FORCES)]
    vr_out = [car.vrs[n] for n in names]
    vehicle.enter_initialization()
    vehicle.set_real(vr_in[:8], U[0, :8])
    vehicle.exit_initialization()
    vehicle.get_real(vr_out, Y[0])
    coupling = None
    if "controller" in parts:
        coupling = _controller(stack, parts["controller"], names, Y[0], stop)
    else:
        vehicle.set_real(vr_in, U[0])  # forces: zero throughout
    source = Source(src, track_vrs)
    run_native_blocks(vehicle, coupling, U, Y, t, h, vr_in, vr_out, progress, source)
    src.get_real(track_vrs, U[-1, :8])  # the track at t_n
    if coupling is not None:
        coupling.fmu.get_real(coupling.vr_out, U[-1, 8:10])  # the forces from t_n
    for fmu in (vehicle, src, None if coupling is None else coupling.fmu):
        if fmu is not None:
            fmu.terminate()


def _controller(stack, part: _Component, names, y0, stop: float) -> Any:
    """The controller initialised on the carbody's outputs at t_0; its Jacobi coupling."""
    from ..cosim.native_loop import Coupling

    inputs = [v.name for v in part.md.modelVariables if v.causality == "input"]
    fmu = part.open(stack, stop)
    cols = [names.index(n) for n in inputs]
    vr_in = [part.vrs[n] for n in inputs]
    fmu.enter_initialization()
    fmu.set_real(vr_in, [float(y0[c]) for c in cols])
    fmu.exit_initialization()
    return Coupling(fmu, vr_in, cols, [part.vrs[n] for n in FORCES])
