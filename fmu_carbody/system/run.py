"""Runs of the SSP package: libcosim, fmpy's SSP master and the project's host
(docs/design.md §9.3, §9.4).

* :func:`run_libcosim`: ``libcosimpy.CosimExecution.from_ssp_file`` (the Open Simulation
  Platform's fixed-step Jacobi master), every step's outputs from a time-series observer;
* :func:`run_fmpy_ssp`: ``fmpy.ssp.simulation.simulate_ssp`` with the package's parameter
  values passed in (fmpy's master does not apply SSP parameter bindings itself);
* :func:`simulate_system`: the project's host (:func:`fmu_carbody.cosim.host.simulate`) on the
  package's CarbodyVertical FMU with the Python track and controller the package's FMUs
  reproduce (§9.1, §9.2) and the coupling delay of a Jacobi master (``controller_delay_steps=1``,
  §9.4).

Each returns a :class:`~fmu_carbody.cosim.results.SimulationResult`, so the comfort indices of
every run come from one code path. A package whose controller is pickled Python code runs only
with ``trust_python_controller=True``: running it runs that code (docs/design.md §9.3).
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import tempfile
import time
import zipfile
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..cosim.host import DEFAULT_OUTPUTS, simulate
from ..cosim.results import SimulationResult
from ..track import get_spectrum
from .result import system_result
from .ssp import COMPONENTS, FORCES, TRACK_OUTPUTS, read_ssp

__all__ = ["run_fmpy_ssp", "run_libcosim", "simulate_system", "system_loop"]

#: What :func:`run_libcosim` records besides the requested carbody outputs.
_FORCE_NAMES = FORCES


def run_libcosim(
    ssp_path: str | os.PathLike,
    outputs: Sequence[str] = DEFAULT_OUTPUTS,
    *,
    trust_python_controller: bool = False,
) -> SimulationResult:
    """Run the package in libcosim (libcosimpy) and record the carbody ``outputs``, the track
    outputs and the actuator forces at every communication point.

    libcosim reads the step from the package's OSP annotation and runs a fixed-step Jacobi
    master: all components step from t_k with the values of t_k, then every connection is
    transferred (docs/design.md §9.4). Before the first step it iterates the connections in
    initialisation mode, so the carbody starts in equilibrium on the track at t_0.

    ``trust_python_controller``: run a package whose controller FMU carries a pickled Python
    controller (the FMU unpickles and runs it; see :func:`simulate_system`).

    Raises
    ------
    ImportError
        Without libcosimpy (the ``system`` or ``test`` extra; Python 3.11+).
    RuntimeError
        If libcosim refuses the package or a step fails.
    UntrustedControllerError
        For a pickled Python controller without ``trust_python_controller=True``.
    """
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver

    info = read_ssp(ssp_path)
    info.check_trusted(trust_python_controller)
    n = round(info.duration_s / info.step_s)
    log_output_level(CosimLogLevel.WARNING)
    started = time.perf_counter()
    try:
        execution = CosimExecution.from_ssp_file(str(ssp_path))
    except AssertionError as exc:  # libcosimpy's way of saying libcosim returned no execution
        raise RuntimeError(
            f"libcosim cannot load {ssp_path}: {_libcosim_error() or exc} (its log above says "
            "which component and why)"
        ) from None
    index = {c: execution.slave_index_from_instance_name(c) for c in info.fmus}
    # libcosimpy answers None (0.0.6) or -1 for a name that is not in the package.
    index = {c: i for c, i in index.items() if i is not None and i >= 0}
    refs = {
        c: {v.name.decode(): v.reference for v in execution.slave_variables(i)}
        for c, i in index.items()
    }
    wanted = [("carbody", name) for name in outputs]
    wanted += [("track", name) for name in TRACK_OUTPUTS]
    if "controller" in index:
        wanted += [("controller", name) for name in _FORCE_NAMES]
    observer = CosimObserver.create_time_series(buffer_size=n + 2)
    if not execution.add_observer(observer):
        raise RuntimeError("libcosim: cannot add a time-series observer")
    for c, name in wanted:
        if name not in refs[c]:
            raise ValueError(f"{c}: {name!r} is not a variable of its FMU {info.fmus[c]}")
        observer.start_time_series(index[c], refs[c][name], CosimVariableType.REAL)
    if not execution.simulate_until(round(info.duration_s * 1e9)):
        raise RuntimeError(f"libcosim could not run {ssp_path} to {info.duration_s:g} s")
    wall = time.perf_counter() - started
    series = {}
    for c, name in wanted:
        # libcosimpy 0.0.6 drops one sample of a range that starts at step 0 (it counts step
        # number 0 as unused): step 0 on its own, then steps 1..n.
        _, _, first = observer.time_series_real_samples(index[c], refs[c][name], 0, 2)
        _, steps, rest = observer.time_series_real_samples(index[c], refs[c][name], 1, n)
        if len(first) != 1 or len(rest) != n or list(steps) != list(range(1, n + 1)):
            raise RuntimeError(f"libcosim recorded {len(rest) + len(first)} samples of {name}")
        series[(c, name)] = np.array([*first, *rest])
    t = np.arange(n + 1) * info.step_s
    z = np.column_stack([series[("track", f"track.z[{j}]")] for j in range(1, 5)])
    dz = np.column_stack([series[("track", f"track.dz[{j}]")] for j in range(1, 5)])
    forces = (
        np.column_stack([series[("controller", f)] for f in _FORCE_NAMES])
        if "controller" in index
        else np.zeros((n + 1, 2))
    )
    recorded = {name: series[("carbody", name)] for name in outputs}
    source = f"libcosim: {ssp_path}"
    return system_result(info, t, recorded, z, dz, forces, source, wall, "libcosim")


def _libcosim_error() -> str:
    """libcosim's last error message ('' if libcosimpy cannot tell)."""
    try:
        from libcosimpy._internal import get_last_error_message

        return get_last_error_message()
    except Exception:  # a private helper of libcosimpy 0.0.6: best effort only
        return ""


def run_fmpy_ssp(
    ssp_path: str | os.PathLike,
    outputs: Sequence[str] = DEFAULT_OUTPUTS,
    *,
    trust_python_controller: bool = False,
) -> SimulationResult:
    """Run the package with fmpy's SSP master (``fmpy.ssp.simulation.simulate_ssp``).

    What fmpy 0.3.x's master does (docs/design.md §9.3): it validates the SSD, instantiates the
    components, sets the parameter values given to it (it does not apply the package's
    ParameterBindings, so they are passed in, prefixed with the component name), enters and
    exits initialisation mode **without transferring the connections** (the carbody starts at
    rest on a zero track: a start transient the host and libcosim do not have), then steps all
    components from t_k and transfers the connections (Jacobi), advancing time by summing the
    step. Only connectors are recorded. ``trust_python_controller``: as :func:`run_libcosim`.

    Raises
    ------
    ValueError
        If a requested output is not a connector of the carbody in the package.
    UntrustedControllerError
        For a pickled Python controller without ``trust_python_controller=True``.
    """
    from fmpy.ssp.simulation import simulate_ssp
    from fmpy.ssp.ssd import Parameter, ParameterSet

    from .ssp import RECORDED, ssv_values

    for name in outputs:
        if name not in RECORDED:
            raise ValueError(
                f"output {name!r}: fmpy records connectors only: {', '.join(RECORDED)}"
            )
    info = read_ssp(ssp_path)
    info.check_trusted(trust_python_controller)
    parameters = ParameterSet(name="package")
    with zipfile.ZipFile(ssp_path) as zf:
        for component, entry in info.bindings.items():
            for key, value in ssv_values(zf.read(entry), entry).items():
                parameters.parameters.append(
                    Parameter(name=f"{component}.{key}", type="Real", value=repr(value))
                )
    # fmpy's set_value sets Integer variables from int(value): pass integers as such.
    for p in parameters.parameters:
        if p.value.lstrip("-").isdigit():
            p.value = int(p.value)
    started = time.perf_counter()
    rows = simulate_ssp(
        str(ssp_path),
        start_time=0.0,
        stop_time=info.duration_s,
        step_size=info.step_s,
        parameter_set=parameters,
    )
    wall = time.perf_counter() - started
    n = round(info.duration_s / info.step_s)

    # fmpy records after each step the connector values at t_{k+1}, labelled t_k: prepend the
    # start (the connectors start at 0) so row k is the value at t_k.
    def column(path: str) -> np.ndarray:
        return np.concatenate([[0.0], rows[path][:n]])

    t = np.arange(n + 1) * info.step_s
    z = np.column_stack([column(f"track.track.z[{j}]") for j in range(1, 5)])
    dz = np.column_stack([column(f"track.track.dz[{j}]") for j in range(1, 5)])
    has_controller = any(name.startswith("controller.") for name in rows.dtype.names)
    forces = (
        np.column_stack([column(f"controller.{f}") for f in _FORCE_NAMES])
        if has_controller
        else np.zeros((n + 1, 2))
    )
    recorded = {name: column(f"carbody.{name}") for name in outputs}
    source = f"fmpy simulate_ssp: {ssp_path}"
    return system_result(info, t, recorded, z, dz, forces, source, wall, "fmpy")


def simulate_system(
    ssp_path: str | os.PathLike,
    outputs: Sequence[str] = DEFAULT_OUTPUTS,
    *,
    progress: bool | None = None,
    controller_delay_steps: int = 1,
    trust_python_controller: bool = False,
    loop: str | None = None,
) -> SimulationResult:
    """The project's host run of the package (``fmu-carbody simulate --system``).

    ``loop="native"`` (the default when every FMU of the package is native and
    ``controller_delay_steps`` is the Jacobi master's 1): the whole package — track, carbody
    and controller FMU — in the native loop
    (:func:`~fmu_carbody.system.native.run_native_system`, docs/design.md §7.7).

    ``loop="python"``: the package's CarbodyVertical FMU, driven by
    :func:`~fmu_carbody.cosim.host.simulate` with the track the package's TrackIrregularity
    reproduces (the same spectrum, seed and period, or its measured profile) and the package's
    controller in Python — the Skyhook law of a native SkyhookController as
    :class:`~fmu_carbody.cosim.control.Skyhook`, or the controller an exported Python
    controller FMU carries, unpickled only with ``trust_python_controller=True`` — delayed
    ``controller_delay_steps`` (1: as a fixed-step Jacobi master couples the sampled
    controller FMU; docs/design.md §9.4). The comfort window is the track's period. The
    result's ``loop`` says which ran.

    Raises
    ------
    ValueError
        An unknown ``loop``; ``loop="native"`` with a pythonfmu FMU in the package or a
        ``controller_delay_steps`` other than 1 for a package with a controller.
    UntrustedControllerError
        For a pickled Python controller without ``trust_python_controller=True`` (unpickling
        runs the package's Python code with the user's rights; docs/design.md §9.3).
    """
    info = read_ssp(ssp_path)
    info.check_trusted(trust_python_controller)
    if system_loop(loop, ssp_path, info, controller_delay_steps) == "native":
        from .native import run_native_system

        return run_native_system(ssp_path, outputs, progress=progress, info=info)
    controller = info.host_controller(trust_python_controller=trust_python_controller)
    with tempfile.TemporaryDirectory(prefix="fmu_carbody_system_") as tmp:
        fmu = Path(tmp) / COMPONENTS["carbody"]
        with zipfile.ZipFile(ssp_path) as zf, open(fmu, "wb") as fh:
            shutil.copyfileobj(zf.open(info.fmus["carbody"]), fh)
        names = list(outputs)
        names += [n for n in info.controller_inputs if n not in names]
        result = simulate(
            fmu_path=fmu,
            params=info.params,
            speed_kmh=info.speed_kmh,
            duration_s=info.duration_s,
            step_s=info.step_s,
            track=info.track(),
            controller=controller,
            outputs=names,
            sensors=info.sensors,
            progress=progress,
            max_frequency_hz=info.max_frequency_hz,
            transient_s=info.transient_s,
            controller_delay_steps=controller_delay_steps if controller is not None else 0,
            loop=loop,  # "python", or None: the host's choice for the carbody FMU
        )
    if info.spectrum is None:
        return result
    # The profile was synthesised here from the package's parameters: name its spectrum.
    return dataclasses.replace(
        result, track=info.spectrum, spectrum=get_spectrum(info.spectrum), seed=info.seed
    )


def system_loop(loop: str | None, ssp_path, info, controller_delay_steps: int = 1) -> str:
    """The loop :func:`simulate_system` takes (docs/design.md §7.7): ``loop`` if it can run the
    package, else the error; None: ``"native"`` if every FMU of the package is native and the
    coupling is the Jacobi master's (``controller_delay_steps=1``, or no controller)."""
    from ..cosim.host import LOOPS
    from .native import package_is_native

    if loop is not None and loop not in LOOPS:
        raise ValueError(f"loop = {loop!r}: must be one of {', '.join(LOOPS)} (or None)")
    jacobi = info.controller is None or controller_delay_steps == 1
    if loop == "python":
        return loop
    native = package_is_native(ssp_path, info)
    if loop is None:
        return "native" if native and jacobi else "python"
    if not native:
        raise ValueError(
            f"loop = 'native': a component of {ssp_path} is a pythonfmu FMU; the native loop "
            "runs native FMUs only; use loop='python'"
        )
    if not jacobi:
        raise ValueError(
            f"loop = 'native', controller_delay_steps = {controller_delay_steps!r}: the native "
            "loop couples the package's controller FMU as a Jacobi master (one-step delay); "
            "leave it out, or use loop='python'"
        )
    return loop
