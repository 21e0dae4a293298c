"""The Python co-simulation host: track input → FMU (fmpy) → comfort (docs/design.md §3.3, §4, §6).

:func:`simulate` synthesises (or reads) the track, drives the vehicle FMU (the native one by
default, docs/design.md §7; the pythonfmu one with ``backend="python"``) through the raw fmi2
functions of ``fmpy.fmi2.FMU2Slave`` with one instance and preallocated arrays, optionally
closes the loop with a suspension controller (:mod:`fmu_carbody.cosim.control`), and returns a
:class:`SimulationResult` that computes time-domain Sperling indices and saves itself.

The host passes ``track.dz`` as the chord slope (z_{k+1} − z_k)/h of each wheelset's sampled
profile, so the FMU's exact step integrates the piecewise-linear interpolant of the track
samples exactly (docs/design.md §6.2). Against the continuous profile that interpolant is a
triangle-kernel low-pass with gain sinc²(f h) ≈ 1 − (π f h)²/3: at h = 1 ms 0.03 % at 10 Hz,
0.5 % at 40 Hz, where the Sperling-weighted response is already negligible.

The FMU starts at rest in static equilibrium on the initial track: the host sets z_0 and dz_0
before ``fmi2ExitInitializationMode``, so the first output row is that equilibrium with the
inputs of row 0 (docs/design.md §6.8). Comfort is evaluated over the window [t_d, T) after the
start-up transient t_d (:mod:`fmu_carbody.cosim.window`). A synthesised track is *periodic
random* with exactly that window as its period (:func:`run_profile`), so the weighted mean
square over the window is the harmonic sum Σ B²|H|²S ΔΩ of the spectrum and the time-domain
W_z agrees with the covariance method to ~1e-4 for any seed. A measured (or otherwise
non-periodic) record instead carries the ordinary estimation scatter of an RMS: relative
standard error 0.15/√(B_e T) in W_z for a record of T seconds with statistical bandwidth
B_e = (∫G df)²/∫G² df of the weighted PSD G (B_e ≈ 0.75 Hz at the centre of the default
vehicle: ≈ 1 % for 290 s).
"""

from __future__ import annotations

import ctypes
import math
import shutil
import signal
import threading
import time as _time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..analysis import comfort
from ..fmu.interface import (
    INPUTS,
    MAX_MODES,
    N_MODES_VARIABLE,
    PARAMETERS,
    sensor_fraction_values,
)
from ..model.parameters import VehicleParameters, check_speed_kmh
from ..track import (
    TrackProfile,
    TrackSpectrum,
    WheelsetInputs,
    WheelsetRun,
    get_spectrum,
    synthesise_profile,
)
from ..track.synthesis import DEFAULT_MAX_FREQUENCY_HZ
from .control import ControllerFmu
from .results import SimulationResult
from .window import analysis_start, check_transient, default_transient

__all__ = [
    "DEFAULT_OUTPUTS",
    "LOOPS",
    "Controller",
    "check_fmu",
    "check_run",
    "choose_loop",
    "fmu_parameter_values",
    "min_comfort_duration",
    "open_native",
    "profile_period",
    "run_native_blocks",
    "run_profile",
    "simulate",
]

#: Outputs recorded by default: carbody accelerations at the centre and above both bogies.
DEFAULT_OUTPUTS = ("carbody.acc_centre", "carbody.acc_bogie1", "carbody.acc_bogie2")
Controller = Callable[[float, Mapping[str, float]], Sequence[float]]

# fmi2Status: OK, Warning, Discard, Error, Fatal, Pending.
_FMI2_STATUS = ("OK", "Warning", "Discard", "Error", "Fatal", "Pending")
# The progress bar is updated once per chunk so that it costs nothing per step.
_CHUNK = 2000


def fmu_parameter_values(params: VehicleParameters) -> tuple[dict[str, float], dict[str, int]]:
    """FMU parameter values of a vehicle: (Real parameters, Integer parameters) by name.

    The names and the fields they set come from the FMU's interface
    (:data:`fmu_carbody.fmu.interface.PARAMETERS`); sensor positions are not vehicle fields
    (:func:`fmu_carbody.fmu.interface.sensor_fraction_values`). For a vehicle with a carbody
    description the values for its carbody build (docs/design.md §7.1): the parameters the
    build reads from the description (``CARBODY_FIXED``, calculated there) are left out.

    Raises
    ------
    ValueError
        If the uniform beam has more bending modes than the FMU supports, or a carbody
        description exceeds the native FMU's limits (12 modes, 6 equipment items).
    """
    if params.carbody is not None:
        from ..fmu.native.carbody import CARBODY_FIXED, carbody_resource

        carbody_resource(params.carbody)  # the C limits, named
        real = {
            spec.name: float(getattr(params, spec.field))  # type: ignore[arg-type]
            for spec in PARAMETERS
            if spec.index is None and spec.name not in CARBODY_FIXED
        }
        return real, {}
    if params.n_modes > MAX_MODES:
        raise ValueError(
            f"n_modes = {params.n_modes}: the FMU supports at most {MAX_MODES} bending modes"
        )
    real = {}
    for spec in PARAMETERS:
        value = getattr(params, spec.field)  # type: ignore[arg-type]
        if spec.index is None:
            real[spec.name] = float(value)
        elif spec.index < params.n_modes:
            real[spec.name] = float(value[spec.index])
    return real, {N_MODES_VARIABLE.name: params.n_modes}


def _check_fmu_carbody(fmu_path: Path, params: VehicleParameters) -> None:
    """A given FMU must carry exactly the vehicle's carbody description (or none for the
    uniform beam): its ``resources/carbody.bin`` equals what a build of it writes."""
    import zipfile

    from ..fmu.native.carbody import CARBODY_RESOURCE, carbody_resource

    with zipfile.ZipFile(fmu_path) as zf:
        name = f"resources/{CARBODY_RESOURCE}"
        carried = zf.read(name) if name in zf.namelist() else None
    if params.carbody is None and carried is not None:
        raise ValueError(
            f"fmu_path = {str(fmu_path)!r} carries a carbody description (resources/"
            f"{CARBODY_RESOURCE}) but the vehicle is the uniform beam: pass its carbody "
            "(--carbody FILE) or run the beam FMU"
        )
    if params.carbody is not None and carried != carbody_resource(params.carbody):
        raise ValueError(
            f"fmu_path = {str(fmu_path)!r} was not built with carbody {params.carbody.name!r}: "
            "build it with fmu-carbody build --carbody FILE (or leave the FMU out: the host "
            "builds and caches it)"
        )


class _OutputView(Mapping):
    """Read-only view of the recorded outputs at the current step, for controllers."""

    __slots__ = ("_index", "_row", "_values")

    def __init__(self, values: NDArray[np.float64], index: dict[str, int]) -> None:
        self._values = values
        self._index = index
        self._row = 0

    def __getitem__(self, name: str) -> float:
        return float(self._values[self._row, self._index[name]])

    def __iter__(self) -> Iterator[str]:
        return iter(self._index)

    def __len__(self) -> int:
        return len(self._index)


# ---------------------------------------------------------------------------- the runner
#: Largest communication step of a host run [s]. The comfort weightings reach 20–80 Hz; at
#: 10 ms the track is synthesised to 25 Hz and the indices of the default run are within
#: 0.15 % (W_z) and 0.8 % (ISO a_w, Wb) of the 1 ms values; at 20 ms a_w is 3 % low, at
#: 40 ms W_z 2 % (docs/design.md §6.8). The FMU itself takes any step exactly.
MAX_STEP_S = 0.01


def _check_duration(duration_s: float, step_s: float) -> int:
    for name, value in (("duration_s", duration_s), ("step_s", step_s)):
        if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
            raise ValueError(f"{name} = {value!r}: must be a positive finite time in s")
    if step_s > MAX_STEP_S:
        raise ValueError(
            f"step_s = {step_s!r}: must be ≤ {MAX_STEP_S:g} s: a coarser step loses the "
            "frequencies the comfort weightings rate (at 0.02 s ISO a_w is 3 % low, at 0.5 s "
            "W_z is meaningless)"
        )
    n = round(duration_s / step_s)
    if n < 1 or abs(n * step_s - duration_s) > 1e-9 * duration_s:
        raise ValueError(
            f"duration_s = {duration_s!r}: must be a whole number of steps step_s = {step_s!r}"
        )
    return n


def check_run(
    params: VehicleParameters,
    speed_kmh: float,
    duration_s: float,
    step_s: float,
    track: object = None,
) -> int:
    """Check the arguments of a run before anything expensive (no synthesis, no FMU).

    Parameters
    ----------
    params : VehicleParameters
    speed_kmh, duration_s, step_s : float
        V [km/h] > 0, T [s] > 0 a whole number of steps h [s] > 0, all finite.
    track : optional
        If a :class:`~fmu_carbody.track.TrackProfile`, it must cover the run.

    Returns
    -------
    int
        The number of steps T / h.

    Raises
    ------
    ValueError
        Naming the bad value and the rule.
    """
    return _checked_run(params, speed_kmh, duration_s, step_s, track)[0]


def _checked_run(
    params: VehicleParameters, speed_kmh: float, duration_s: float, step_s: float, track: object
) -> tuple[int, WheelsetRun]:
    """:func:`check_run`, returning the steps n and the wheelsets at the checked speed too:
    :class:`~fmu_carbody.track.profile.WheelsetRun` checks the speed, the one check of it on
    :func:`simulate`'s path (docs/design.md §1.3)."""
    fmu_parameter_values(params)  # a vehicle the FMU can take
    run = WheelsetRun(params, speed_kmh)
    n = _check_duration(duration_s, step_s)
    if isinstance(track, TrackProfile):
        run.check_covers(track, n * step_s)
    return n, run


def profile_period(
    params: VehicleParameters | None,
    speed_kmh: float,
    duration_s: float,
    step_s: float,
    *,
    transient_s: float | None = None,
) -> float | None:
    """Period L_p = V (T − t_d) [m] of the periodic random track of a run: the length of the
    comfort window [t_d, T) at V (samples k₀ … n − 1 of t_k = k h, :func:`run_profile`); None
    when the window is empty (the profile is then not periodic)."""
    params = VehicleParameters() if params is None else params
    V = check_speed_kmh(speed_kmh)
    n = _check_duration(duration_s, step_s)
    t_d = default_transient(params) if transient_s is None else check_transient(transient_s)
    return _window_period(V, n, step_s, t_d)


def _window_period(
    speed_m_s: float, n_steps: int, step_s: float, transient_s: float
) -> float | None:
    """:func:`profile_period` of checked values: V [m/s], n steps of h [s], t_d [s]."""
    k0 = analysis_start(transient_s, step_s)
    return speed_m_s * (n_steps - k0) * step_s if k0 < n_steps else None


def run_profile(
    params: VehicleParameters | None = None,
    speed_kmh: float = 200.0,
    duration_s: float = 60.0,
    step_s: float = 1e-3,
    track: str | TrackSpectrum = "german_high",
    seed: int = 0,
    max_frequency_hz: float = DEFAULT_MAX_FREQUENCY_HZ,
    *,
    transient_s: float | None = None,
) -> TrackProfile:
    """The profile :func:`simulate` synthesises for these arguments (same seed, same bits).

    Periodic random excitation: the profile repeats with the length V (T − t_d) of the
    comfort window [t_d, T), so the steady response over the window spans exactly one period
    and its mean square is the harmonic sum of the spectrum, free of realisation scatter. The
    start-up transient runs on the end of the same period. Content above min(f_max, 1/(4h))
    at V is left out (it would alias in the piecewise-linear input). ``transient_s`` is the
    start-up transient t_d [s] (:func:`~fmu_carbody.cosim.window.default_transient` if None).
    """
    params = VehicleParameters() if params is None else params
    run = WheelsetRun(params, speed_kmh)
    n = _check_duration(duration_s, step_s)
    t_d = default_transient(params) if transient_s is None else check_transient(transient_s)
    return _synthesised_profile(run, n, step_s, track, seed, max_frequency_hz, t_d)


def _synthesised_profile(
    run: WheelsetRun,
    n_steps: int,
    step_s: float,
    track: str | TrackSpectrum,
    seed: int,
    max_frequency_hz: float,
    transient_s: float,
) -> TrackProfile:
    """:func:`run_profile` of checked values (the speed checked in ``run``, n steps of h [s],
    t_d [s]): none is checked again."""
    V = run.metres_per_second
    f_max = min(float(max_frequency_hz), 0.25 / step_s)
    return synthesise_profile(
        track,
        run.required_length(n_steps * step_s),
        seed=seed,
        shortest_wavelength=V / f_max,
        period=_window_period(V, n_steps, step_s, transient_s),
    )


def _track_inputs(
    track: str | TrackSpectrum | TrackProfile,
    run: WheelsetRun,
    t: NDArray[np.float64],
    seed: int,
    step_s: float,
    max_frequency_hz: float,
    transient_s: float | None,
) -> tuple[WheelsetInputs, TrackSpectrum | None, str, int | None]:
    """The wheelset inputs of :func:`simulate`'s run, its arguments checked at its entry
    (:func:`_checked_run`): none is checked again."""
    if isinstance(track, TrackProfile):
        return run.inputs(track, t), None, track.source, None
    spectrum = get_spectrum(track)
    t_d = default_transient(run.params) if transient_s is None else transient_s
    profile = _synthesised_profile(run, t.size - 1, step_s, spectrum, seed, max_frequency_hz, t_d)
    name = spectrum.name or type(spectrum).__name__
    return run.inputs(profile, t), spectrum, name, seed


def check_fmu(fmu_path: str | Path) -> Any:
    """Check that ``fmu_path`` is a readable CarbodyVertical FMI 2.0 or 3.0 co-simulation FMU,
    native or pythonfmu.

    Cheap (reads the model description only): call it before a long preparation.

    Returns
    -------
    fmpy.model_description.ModelDescription
        The FMU's model description.

    Raises
    ------
    FileNotFoundError
        If there is no such file.
    ValueError
        Naming the file: not a zip archive, no ``modelDescription.xml``, an unreadable model
        description, not the co-simulation FMU of model identifier ``CarbodyVertical``, or
        neither FMI 2.0 nor 3.0.
    """
    import zipfile

    import fmpy

    from ..fmu import MODEL_IDENTIFIER

    path = Path(fmu_path)
    if not path.is_file():
        raise FileNotFoundError(f"fmu_path = {str(path)!r}: no such FMU file")
    what = f"fmu_path = {str(path)!r}: not a {MODEL_IDENTIFIER} FMU"
    try:
        with zipfile.ZipFile(path) as zf:
            if "modelDescription.xml" not in zf.namelist():
                raise ValueError(f"{what}: the archive has no modelDescription.xml")
    except zipfile.BadZipFile:
        raise ValueError(f"{what}: not a zip archive (an FMU is a zip file)") from None
    try:
        md = fmpy.read_model_description(str(path))
    except Exception as exc:  # lxml, fmpy validation and plain exceptions: all mean unreadable
        raise ValueError(f"{what}: unreadable modelDescription.xml ({exc})") from None
    found = md.coSimulation.modelIdentifier if md.coSimulation is not None else None
    if found != MODEL_IDENTIFIER:
        got = "no co-simulation interface" if found is None else f"model identifier {found!r}"
        raise ValueError(f"{what}: it has {got}")
    if md.fmiVersion not in ("2.0", "3.0"):
        raise ValueError(
            f"fmu_path = {str(path)!r}: an FMI {md.fmiVersion} FMU; the host runs FMI 2.0 and "
            "3.0 co-simulation FMUs"
        )
    return md


def _resolve_fmu(
    fmu_path: str | Path | None, backend: str | None, params: VehicleParameters
) -> tuple[Path, Any]:
    """The FMU to run: ``fmu_path`` (of ``backend``, if given; carrying the vehicle's carbody
    description, if any), else the package's FMU of ``backend`` (native if None; the carbody
    build of the vehicle's description), built once and cached."""
    from ..fmu import check_backend, ensure_fmu, fmu_backend

    if fmu_path is None:
        chosen = check_backend(backend or "native")[0]
        if params.carbody is not None and chosen != "native":
            raise ValueError(
                f"backend = {backend!r}: a carbody description runs in the native FMU only "
                "(the pythonfmu FMU models the uniform beam)"
            )
        fmu_path = ensure_fmu(backend=chosen, carbody=params.carbody)
        return Path(fmu_path), check_fmu(fmu_path)
    md = check_fmu(fmu_path)
    if backend is not None and fmu_backend(fmu_path) != check_backend(backend)[0]:
        raise ValueError(
            f"fmu_path = {str(fmu_path)!r} is a {fmu_backend(fmu_path)} FMU, not one of backend "
            f"= {backend!r}: give an FMU of that backend, or leave backend out"
        )
    _check_fmu_carbody(Path(fmu_path), params)
    return Path(fmu_path), md


def _value_references(model_description: Any) -> tuple[dict[str, int], dict[str, Any]]:
    vrs = {v.name: v.valueReference for v in model_description.modelVariables}
    variables = {v.name: v for v in model_description.modelVariables}
    return vrs, variables


def raw_fmi2_functions(dll: ctypes.CDLL) -> tuple[Callable, Callable, Callable]:
    """fmi2SetReal, fmi2DoStep, fmi2GetReal of a loaded FMU binary taking raw addresses.

    Parameters
    ----------
    dll : ctypes.CDLL
        The FMU's shared library, e.g. ``fmpy.fmi2.FMU2Slave(...).dll``.

    Returns
    -------
    set_real, do_step, get_real : ctypes function pointers
        ``set_real(component, vr_address, n, values_address)``,
        ``do_step(component, t, h, no_set_fmu_state_prior)``,
        ``get_real(component, vr_address, n, values_address)``. Addresses are plain integers
        (``ctypes.addressof`` of a ``c_uint`` array, ``ndarray.ctypes.data``), so a loop over
        preallocated arrays makes no per-call conversions; fmpy's wrapped calls cost about
        5 µs more per step.
    """
    vp, sz = ctypes.c_void_p, ctypes.c_size_t
    real_io = ctypes.CFUNCTYPE(ctypes.c_int, vp, vp, sz, vp)
    do_step = ctypes.CFUNCTYPE(ctypes.c_int, vp, ctypes.c_double, ctypes.c_double, ctypes.c_int)
    return (
        real_io(("fmi2SetReal", dll)),
        do_step(("fmi2DoStep", dll)),
        real_io(("fmi2GetReal", dll)),
    )


def raw_fmi3_functions(dll: ctypes.CDLL) -> tuple[Callable, Callable, Callable]:
    """fmi3SetFloat64, fmi3DoStep, fmi3GetFloat64 of a loaded FMI 3.0 binary with the
    signatures of :func:`raw_fmi2_functions` (raw addresses; no event mode, no early return).

    ``do_step`` returns fmi3Error (3) for a step that returned OK or Warning but asked to
    terminate the simulation (terminateSimulation = true).
    """
    vp, sz = ctypes.c_void_p, ctypes.c_size_t
    real_io = ctypes.CFUNCTYPE(ctypes.c_int, vp, vp, sz, vp, sz)
    step = ctypes.CFUNCTYPE(
        ctypes.c_int, vp, ctypes.c_double, ctypes.c_double, ctypes.c_bool, vp, vp, vp, vp
    )
    set64, get64 = real_io(("fmi3SetFloat64", dll)), real_io(("fmi3GetFloat64", dll))
    do3 = step(("fmi3DoStep", dll))
    flags, last = (ctypes.c_bool * 3)(), ctypes.c_double()
    event, end, early = (
        ctypes.addressof(flags) + i * ctypes.sizeof(ctypes.c_bool) for i in range(3)
    )
    p_last = ctypes.addressof(last)

    def do_step(comp: int, t: float, h: float, no_prior: int) -> int:
        status = do3(comp, t, h, bool(no_prior), event, end, early, p_last)
        return 3 if status <= 1 and flags[1] else status

    return (
        lambda comp, vr, n, v: set64(comp, vr, n, v, n),
        do_step,
        lambda comp, vr, n, v: get64(comp, vr, n, v, n),
    )


def simulate(
    fmu_path: str | Path | None = None,
    params: VehicleParameters | None = None,
    speed_kmh: float = 200.0,
    duration_s: float = 60.0,
    step_s: float = 1e-3,
    track: str | TrackSpectrum | TrackProfile = "german_high",
    seed: int = 0,
    controller: Controller | None = None,
    outputs: Sequence[str] = DEFAULT_OUTPUTS,
    *,
    sensors: Sequence[float] | None = None,
    progress: bool | None = None,
    max_frequency_hz: float = DEFAULT_MAX_FREQUENCY_HZ,
    transient_s: float | None = None,
    backend: str | None = None,
    controller_delay_steps: int | None = None,
    loop: str | None = None,
) -> SimulationResult:
    """Run the vehicle FMU over a track and record its outputs.

    Parameters
    ----------
    fmu_path : str or Path, optional
        The FMU, native or pythonfmu (FMI 2.0); by default the package's own of ``backend``,
        built once and cached (:func:`fmu_carbody.fmu.ensure_fmu`).
    params : VehicleParameters, optional
        Vehicle; the reconstructed defaults when omitted.
    speed_kmh : float
        Running speed V [km/h].
    duration_s : float
        Simulated time T [s], a whole number of steps.
    step_s : float
        Communication step h [s].
    track : str, TrackSpectrum or TrackProfile
        A spectrum (name or object) to synthesise a realisation from (seeded, content up to
        ``max_frequency_hz`` at V, capped at 1/(4h)), or a measured profile
        (:func:`fmu_carbody.track.read_profile`) sampled as it is.
    seed : int
        Seed of the synthesised realisation.
    controller : callable or ControllerFmu, optional
        ``controller(t, outputs) -> (F_1, F_2)`` [N], called every step with the outputs at
        t_k (see :mod:`fmu_carbody.cosim.control`); forces are held over the step. Or a
        :class:`~fmu_carbody.cosim.control.ControllerFmu`: a native controller FMU coupled in
        the native loop as a fixed-step Jacobi master (docs/design.md §7.7). Passive if None.
    outputs : sequence of str
        FMU outputs to record (the controller's ``required_outputs`` are added).
    sensors : sequence of 3 floats, optional
        ``sensor.x[1..3]`` [m from the leading end], within [0, L]; (0, L/2, L) if None. Passed
        to the FMU as sensor.fraction[i] = x_i / L; the FMU (and the result's ``sensors``)
        places them at fraction × L, within an ulp of x_i (docs/design.md §6.1).
    progress : bool or None
        Show a progress bar (tqdm, on stderr): True always, False never, None (default) only
        when stderr is a terminal, so that logs get no ``\\r`` frames.
    max_frequency_hz : float
        Highest track frequency synthesised at V [Hz].
    transient_s : float, optional
        Start-up transient t_d [s] discarded before the comfort window [t_d, T) (and, for a
        synthesised track, the profile's period is T − t_d). By default
        :func:`~fmu_carbody.cosim.window.default_transient`, which is bounded for vehicles
        with lightly damped modes (with a :class:`~fmu_carbody.cosim.window.TransientWarning`).
    backend : {"native", "python"}, optional
        Which of the package's FMUs to run when ``fmu_path`` is None: the native C FMU (None,
        the default: no Python in the FMU, the fastest) or the pythonfmu reference FMU
        (docs/design.md §6). With ``fmu_path``, the FMU there must be of this backend.
    controller_delay_steps : int, optional
        d ≥ 0: the forces held over the step from t_k are ``controller(t_{k−d}, outputs at
        t_{k−d})`` (those of t_0 for k < d). 0 (the default for a callable): the controller
        sees the outputs of the step's start. 1 reproduces a fixed-step Jacobi master coupling
        the vehicle FMU with a sampled controller FMU (libcosim, an SSP package, the container
        FMU: docs/design.md §9.4). A ControllerFmu: None or 1 couples it so (Jacobi); 0 steps
        it first (Gauss-Seidel, controller first: F_k = law(outputs at t_k), docs/design.md
        §7.7).
    loop : {"native", "python"}, optional
        The co-simulation loop (docs/design.md §7.7): ``"native"`` runs it in C (the FMU's
        binary called directly, no Python per step; native FMUs with no controller or a
        ControllerFmu), ``"python"`` in Python over fmpy (any FMU, callable controllers).
        None (default): native where it can run. The result's ``loop`` says which ran.

    Returns
    -------
    SimulationResult

    Raises
    ------
    KeyboardInterrupt
        On Ctrl-C (SIGINT) during the run, within one progress chunk (block) of steps; never
        the FMU's own error status that a Ctrl-C landing inside its Python code would cause.
    RuntimeError
        An FMU call returned a status worse than fmi2Warning (naming the call and the step;
        in the native loop a :class:`~fmu_carbody.cosim.native_loop.NativeLoopError` that
        also names the FMU).
    """
    params = VehicleParameters() if params is None else params
    if not isinstance(params, VehicleParameters):
        raise TypeError(f"params must be a VehicleParameters, got {type(params).__name__}")
    n_steps, run = _checked_run(params, speed_kmh, duration_s, step_s, track)
    if transient_s is not None:
        transient_s = check_transient(transient_s)
    if backend is not None:
        from ..fmu import check_backend

        check_backend(backend)
    controller_delay_steps = _check_controller(controller, controller_delay_steps)
    real_params, int_params = fmu_parameter_values(params)
    fractions, sensors = sensor_fraction_values(sensors, params.carbody_length)
    real_params.update(fractions)
    names = _output_names(outputs, controller)
    path, md = _resolve_fmu(fmu_path, backend, params)  # cheap checks of a given FMU first
    ran = choose_loop(loop, path, controller)
    t = np.arange(n_steps + 1) * step_s
    inputs, spectrum, track_name, used_seed = _track_inputs(
        track, run, t, seed, step_s, max_frequency_hz, transient_s
    )
    fields = _plan(md, path, names, inputs, t, step_s, (real_params, int_params))
    plan = _Run(**fields, controller=controller, progress=progress, delay=controller_delay_steps)
    wall = _run_session(ran, md, path, plan)
    return SimulationResult(
        time=t,
        outputs={name: plan.Y[:, i].copy() for i, name in enumerate(names)},
        inputs=inputs,
        forces=plan.U[:, 8:10].copy(),
        params=params,
        speed_kmh=float(speed_kmh),
        duration_s=float(duration_s),
        step_s=float(step_s),
        track=track_name,
        spectrum=spectrum,
        seed=used_seed,
        controller=_controller_label(controller, controller_delay_steps),
        sensors=sensors,
        fmu_path=str(path),
        wall_time_s=wall,
        transient_override_s=transient_s,
        loop=ran,
    )


@dataclass(frozen=True)
class _Run:
    """One run of the FMU, as the sessions and :func:`_loop` take it.

    ``U`` holds the inputs, row k = [z_k (4), dz_k (4), F_k (2)] (the model's input order
    u = [z_w1..4, ż_w1..4, F_1, F_2], :data:`INPUTS`); ``Y`` receives the outputs ``names``
    at t_k; ``vr_in`` and ``vr_out`` are their value references as C arrays. The loop writes
    into the arrays (the forces of a controller, the outputs); the plan itself is fixed.
    """

    real_params: Mapping[str, float]
    int_params: Mapping[str, int]
    U: NDArray[np.float64]
    Y: NDArray[np.float64]
    t: NDArray[np.float64]
    step_s: float
    vr_in: Any
    vr_out: Any
    names: list[str]
    controller: Controller | ControllerFmu | None
    progress: bool | None
    delay: int


def _output_names(outputs: Sequence[str] | str, controller: object) -> list[str]:
    """The outputs to record: ``outputs`` and the controller's ``required_outputs``."""
    if isinstance(outputs, str):
        outputs = (outputs,)
    names = list(dict.fromkeys([*outputs, *getattr(controller, "required_outputs", ())]))
    if not names:
        raise ValueError("outputs: request at least one output")
    return names


def _plan(md, path: Path, names, inputs, t, step_s, values) -> dict[str, Any]:
    """The run's parameter values, arrays and value references (:class:`_Run`'s fields but
    the controller's); every output name checked against the FMU."""
    vrs, variables = _value_references(md)
    available_outputs = [n for n, v in variables.items() if v.causality == "output"]
    for name in names:
        if name not in available_outputs:
            raise ValueError(
                f"output {name!r}: not an output of {path.name}; choose from "
                f"{', '.join(available_outputs)}"
            )
    n_steps = t.size - 1
    # Inputs in one contiguous array: row k = [z_k (4), dz_k (4), F_k (2)].
    U = np.zeros((n_steps + 1, 10))
    U[:, :4] = inputs.z
    U[:, 4:8] = inputs.chord_slope
    Y = np.zeros((n_steps + 1, len(names)))
    # INPUTS is in the model's input order u = [z_w1..4, ż_w1..4, F_1, F_2], as U's columns.
    vr_in = (ctypes.c_uint * 10)(*(vrs[v.name] for v in INPUTS))
    vr_out = (ctypes.c_uint * len(names))(*(vrs[n] for n in names))
    real_params, int_params = values
    return dict(
        real_params=real_params,
        int_params=int_params,
        U=U,
        Y=Y,
        t=t,
        step_s=step_s,
        vr_in=vr_in,
        vr_out=vr_out,
        names=names,
    )


def _run_session(ran: str, md, path: Path, run: _Run) -> float:
    """Extract the FMU, run it in the chosen loop, clean up; the wall time [s]."""
    import fmpy

    unzipdir = fmpy.extract(str(path))
    started = _time.perf_counter()
    session = _native_session if ran == "native" else _python_session
    try:
        session(md, unzipdir, path, run)
    finally:
        shutil.rmtree(unzipdir, ignore_errors=True)
    return _time.perf_counter() - started


LOOPS = ("native", "python")


def _check_controller(controller: object, delay: int | None) -> int:
    """The controller's coupling delay d [steps] (checked); a ControllerFmu's is 1 (Jacobi)
    or 0 (Gauss-Seidel, controller first)."""
    fmu_controller = isinstance(controller, ControllerFmu)
    if controller is not None and not fmu_controller and not callable(controller):
        raise ValueError(
            f"controller = {controller!r}: must be callable (t, outputs) -> (F1, F2) or a "
            "ControllerFmu"
        )
    if delay is None:
        return 1 if fmu_controller else 0
    if isinstance(delay, bool) or not isinstance(delay, int) or delay < 0:
        raise ValueError(f"controller_delay_steps = {delay!r}: must be a whole number of steps ≥ 0")
    if fmu_controller and delay not in (0, 1):
        raise ValueError(
            f"controller_delay_steps = {delay!r}: a ControllerFmu is coupled by a Jacobi "
            "master (1, the default: a one-step delay) or Gauss-Seidel, controller first (0)"
        )
    return delay


def choose_loop(loop: str | None, fmu_path: str | Path, controller: object) -> str:
    """The loop a run takes (docs/design.md §7.7): ``loop`` if it can run, else the error.

    None chooses ``"native"`` for a native FMU with no controller or a
    :class:`~fmu_carbody.cosim.control.ControllerFmu`, else ``"python"``.

    Raises
    ------
    ValueError
        An unknown loop; the native loop with a pythonfmu FMU or a Python controller; the
        Python loop with a ControllerFmu.
    """
    from ..fmu import fmu_backend

    if loop is not None and loop not in LOOPS:
        raise ValueError(f"loop = {loop!r}: must be one of {', '.join(LOOPS)} (or None)")
    native_fmu = fmu_backend(fmu_path) == "native"
    fmu_controller = isinstance(controller, ControllerFmu)
    python_controller = controller is not None and not fmu_controller
    if loop is None:
        loop = "native" if fmu_controller or (native_fmu and not python_controller) else "python"
    if loop == "native" and not native_fmu:
        raise ValueError(
            f"loop = 'native': {Path(fmu_path).name} is a pythonfmu FMU; the native loop runs "
            "native FMUs (backend='native'); use loop='python'"
        )
    if loop == "native" and python_controller:
        raise ValueError(
            f"loop = 'native': controller {controller!r} is Python code, called per step by "
            "the Python loop; use loop='python', or a native controller FMU (ControllerFmu)"
        )
    if loop == "python" and fmu_controller:
        raise ValueError(
            "loop = 'python': a ControllerFmu runs in the native loop only; use loop='native', "
            "or its law as a Python controller with controller_delay_steps=1"
        )
    return loop


def _controller_label(controller: object, delay: int) -> str | None:
    if controller is None:
        return None
    if isinstance(controller, ControllerFmu):
        if delay == 0:
            return f"{controller!r}, Gauss-Seidel coupling (controller first, no delay)"
        return f"{controller!r}, Jacobi coupling (one-step delay)"
    return repr(controller) + (f", delayed {delay} step(s)" if delay else "")


def _python_session(md, unzipdir, path, run: _Run) -> None:
    """Instantiate and initialise the FMU through fmpy (FMU2Slave, or FMU3Slave for FMI 3.0),
    run :func:`_loop`, terminate."""
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    real_params, int_params, U, t, vr_in = run.real_params, run.int_params, run.U, run.t, run.vr_in
    vrs, _ = _value_references(md)
    fmi3 = md.fmiVersion == "3.0"
    slave = (FMU3Slave if fmi3 else FMU2Slave)(
        guid=md.guid,
        unzipDirectory=unzipdir,
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="fmu_carbody_host",
    )
    set_real = slave.setFloat64 if fmi3 else slave.setReal
    slave.instantiate()
    try:
        if not fmi3:
            slave.setupExperiment(startTime=0.0, stopTime=float(t[-1]))
        set_real([vrs[n] for n in real_params], list(real_params.values()))
        (slave.setInt32 if fmi3 else slave.setInteger)(
            [vrs[n] for n in int_params], list(int_params.values())
        )
        if fmi3:
            slave.enterInitializationMode(startTime=0.0, stopTime=float(t[-1]))
        else:
            slave.enterInitializationMode()
        # The track under the wheelsets at t_0 (z_0, dz_0; forces 0): the FMU starts in
        # static equilibrium on it, and row 0 reads the outputs with these inputs.
        set_real(list(vr_in)[:8], U[0, :8].tolist())
        slave.exitInitializationMode()
        _loop(slave, run)
        slave.terminate()
    finally:
        slave.freeInstance()


#: Steps per call of the native loop: Ctrl-C is honoured between blocks (≈ 4 ms at 5 M
#: steps/s); the call's own cost is then below 1 ns per step (docs/design.md §7.7).
_NATIVE_BLOCK = 20000


def _binary(unzipdir: str | Path, md: Any) -> Path:
    import fmpy

    name = md.coSimulation.modelIdentifier + fmpy.sharedLibraryExtension
    platform = fmpy.platform_tuple if md.fmiVersion == "3.0" else fmpy.platform
    return Path(unzipdir, "binaries", platform, name)


def open_native(
    unzipdir: str | Path,
    md: Any,
    label: str,
    instance: str,
    binary: Path | None = None,
    resources: Path | None = None,
):
    """The extracted FMU of model description ``md`` as a
    :class:`~fmu_carbody.cosim.native_loop.NativeFmu` of its FMI version, instantiated with
    its resource location (FMI 2.0: the ``file:`` URI; FMI 3.0: the path, trailing separator).
    ``binary`` and ``resources``: where they were extracted, if not in ``unzipdir``'s tree."""
    import os

    from .native_loop import NativeFmu

    resources = Path(resources or Path(unzipdir, "resources")).resolve()
    version = 3 if md.fmiVersion == "3.0" else 2
    location = str(resources) + os.sep if version == 3 else resources.as_uri()
    binary = binary or _binary(unzipdir, md)
    return NativeFmu(binary, label, instance, md.guid, location, version)


def _native_session(md, unzipdir, path, run: _Run) -> None:
    """The host's run in the native loop (docs/design.md §7.7): the same calls in the same
    order as :func:`_python_session` and :func:`_loop`, from C."""
    import contextlib

    real_params, int_params, controller = run.real_params, run.int_params, run.controller
    U, Y, t, step_s, vr_in, vr_out = run.U, run.Y, run.t, run.step_s, run.vr_in, run.vr_out
    vrs, _ = _value_references(md)
    with contextlib.ExitStack() as stack:
        vehicle = open_native(unzipdir, md, path.name, "fmu_carbody_host")
        stack.callback(vehicle.close)
        vehicle.setup_experiment(0.0, float(t[-1]))
        vehicle.set_real([vrs[n] for n in real_params], list(real_params.values()))
        vehicle.set_integer([vrs[n] for n in int_params], list(int_params.values()))
        vehicle.enter_initialization()
        vehicle.set_real(list(vr_in)[:8], U[0, :8])
        vehicle.exit_initialization()
        vehicle.get_real(list(vr_out), Y[0])
        coupling = None
        if controller is None:
            vehicle.set_real(list(vr_in), U[0])  # forces: zero throughout
        else:
            coupling = _couple(stack, controller, run.names, Y[0], float(t[-1]), run.delay == 0)
        run_native_blocks(vehicle, coupling, U, Y, t, step_s, vr_in, vr_out, run.progress)
        vehicle.terminate()
        if coupling is not None:
            coupling.fmu.terminate()
    n = t.size - 1
    U[n, 8:10] = U[n - 1, 8:10] if controller is not None else 0.0


def run_native_blocks(
    vehicle, coupling, U, Y, t, step_s, vr_in, vr_out, progress, source=None
) -> None:
    """Steps 0 … n − 1 in the native loop (:func:`~fmu_carbody.cosim.native_loop.run_blocks`)
    under the host's progress bar and deferred Ctrl-C (docs/design.md §7.7): 8 inputs set per
    step (10 with a ``coupling``); a ``source`` FMU gives the track inputs."""
    from tqdm import tqdm

    from .native_loop import run_blocks

    interrupt = _DeferredInterrupt()
    n = t.size - 1
    disable = None if progress is None else not progress
    n_set = 8 if coupling is None else 10

    def between(done: int) -> None:
        bar.update(done)
        if interrupt.requested:
            raise KeyboardInterrupt

    with interrupt:  # from here a Ctrl-C stops the run at the end of a block
        bar = tqdm(total=n, disable=disable, unit="step", unit_scale=True, leave=False)
        with bar:
            run_blocks(
                vehicle,
                coupling,
                U,
                Y,
                t,
                step_s,
                list(vr_in),
                list(vr_out),
                n_set,
                between,
                _NATIVE_BLOCK,
                source,
            )


def _couple(stack, controller: ControllerFmu, names, y0, stop: float, gauss_seidel: bool):
    """Open, parameterise and initialise the controller FMU on the outputs ``y0`` at t_0;
    its Jacobi (or Gauss-Seidel) coupling to the vehicle (docs/design.md §9.4)."""
    import tempfile

    import fmpy

    from .native_loop import Coupling

    fmu_path = Path(controller.fmu_path)
    md = _controller_description(fmu_path, controller)
    vrs, _ = _value_references(md)
    unzipdir = stack.enter_context(tempfile.TemporaryDirectory(prefix="fmu_carbody_ctrl_"))
    fmpy.extract(str(fmu_path), unzipdir)
    fmu = open_native(unzipdir, md, fmu_path.name, "fmu_carbody_controller")
    stack.callback(fmu.close)
    cols = [names.index(n) for n in controller.inputs]
    vr_in = [vrs[n] for n in controller.inputs]
    fmu.setup_experiment(0.0, stop)
    fmu.set_real([vrs[n] for n in controller.parameters], list(controller.parameters.values()))
    fmu.enter_initialization()
    fmu.set_real(vr_in, [float(y0[c]) for c in cols])
    fmu.exit_initialization()
    return Coupling(fmu, vr_in, cols, [vrs[n] for n in controller.outputs], gauss_seidel)


def _controller_description(fmu_path: Path, controller: ControllerFmu) -> Any:
    """The controller FMU's model description, its variables checked against ``controller``."""
    import fmpy

    from ..fmu import fmu_backend

    if not fmu_path.is_file():
        raise FileNotFoundError(f"controller fmu_path = {str(fmu_path)!r}: no such FMU file")
    md = fmpy.read_model_description(str(fmu_path))
    version_ok = md.fmiVersion in ("2.0", "3.0")
    if not version_ok or md.coSimulation is None or fmu_backend(fmu_path) != "native":
        raise ValueError(
            f"controller fmu_path = {str(fmu_path)!r}: must be a native FMI 2.0 or 3.0 "
            "co-simulation FMU"
        )
    causality = {v.name: v.causality for v in md.modelVariables}
    wanted = [(n, "parameter") for n in controller.parameters]
    wanted += [(n, "input") for n in controller.inputs]
    wanted += [(n, "output") for n in controller.outputs]
    for name, role in wanted:
        if causality.get(name) != role:
            raise ValueError(
                f"controller {fmu_path.name}: {name!r} is not a {role} of the FMU "
                f"(its {role}s: {', '.join(n for n, c in causality.items() if c == role)})"
            )
    return md


def _apply(controller: Controller, t: float, view: _OutputView, u: NDArray[np.float64]) -> None:
    forces = controller(t, view)
    try:
        f1, f2 = forces
        u[8], u[9] = f1, f2
    except (TypeError, ValueError):
        raise ValueError(
            f"controller returned {forces!r} at t = {t:.6g} s: must be two forces (F_1, F_2) in N"
        ) from None


def min_comfort_duration(
    params: VehicleParameters | None = None, transient_s: float | None = None
) -> float:
    """Shortest run [s] whose comfort can be rated: the transient (``transient_s``, else the
    default) plus 2 s of record."""
    t_d = default_transient(params) if transient_s is None else check_transient(transient_s)
    return t_d + comfort.MIN_DURATION


class _DeferredInterrupt:
    """Ctrl-C (SIGINT) deferred to the host's own code while the FMU steps.

    With Python's default handler, KeyboardInterrupt is raised wherever the main thread runs
    next, most often inside the FMU's Python slave: pythonfmu then reports fmi2Fatal and the
    run would end with a misleading FMU error. Inside this context the first SIGINT only sets
    :attr:`requested`, which the loop checks once per chunk of steps; a second SIGINT raises
    at once. The previous handler is restored on exit. Nothing is installed outside the main
    thread or when the program has its own SIGINT handler.
    """

    def __init__(self) -> None:
        self.requested = False
        self._previous: Any = None

    def _handle(self, signum: int, frame: Any) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def __enter__(self) -> _DeferredInterrupt:
        if (
            threading.current_thread() is threading.main_thread()
            and signal.getsignal(signal.SIGINT) is signal.default_int_handler
        ):
            self._previous = signal.signal(signal.SIGINT, self._handle)
        return self

    def __exit__(self, *exc: object) -> None:
        if self._previous is not None:
            signal.signal(signal.SIGINT, self._previous)
            self._previous = None
        if self.requested and exc[0] is None:  # a Ctrl-C during the last chunk
            raise KeyboardInterrupt


def _loop(slave, run: _Run) -> None:
    """Step the FMU: set [z_k, dz_k, F_k], do the step from t_k, read the outputs at t_{k+1}.

    With a controller, F_k = controller(t_j, outputs at t_j), j = max(k − ``run.delay``, 0).

    Per step: three calls with raw addresses into U and Y (no conversions). Passive runs set
    the zero forces once and then only the 8 track inputs.
    """
    from tqdm import tqdm

    U, Y, t, h, vr_in, vr_out = run.U, run.Y, run.t, run.step_s, run.vr_in, run.vr_out
    names, controller, progress, delay = run.names, run.controller, run.progress, run.delay
    fmi3 = type(slave).__name__ == "FMU3Slave"
    set_real, do_step, get_real = (raw_fmi3_functions if fmi3 else raw_fmi2_functions)(slave.dll)
    prefix = "fmi3" if fmi3 else "fmi2"
    comp = slave.component
    n_out = len(names)
    u0, urow = U.ctypes.data, U.strides[0]
    y0, yrow = Y.ctypes.data, Y.strides[0]
    p_in, p_out = ctypes.addressof(vr_in), ctypes.addressof(vr_out)
    times = t.tolist()

    def check(status: int, what: str, k: int) -> None:
        if status > 1:
            if interrupt.requested:  # the FMU's Python code was hit by a (second) Ctrl-C
                raise KeyboardInterrupt
            label = _FMI2_STATUS[status] if status < len(_FMI2_STATUS) else str(status)
            raise RuntimeError(f"{what} returned {prefix}{label} at t = {t[k]:.6g} s (step {k})")

    interrupt = _DeferredInterrupt()  # active in the stepping loop only
    check(get_real(comp, p_out, n_out, y0), "fmi2GetReal", 0)
    if controller is None:
        check(set_real(comp, p_in, 10, u0), "fmi2SetReal", 0)  # forces: zero throughout
    n_set = 10 if controller is not None else 8
    view = _OutputView(Y, {name: i for i, name in enumerate(names)})
    n = t.size - 1
    disable = None if progress is None else not progress  # None: tqdm's "not a terminal"
    bar = tqdm(total=n, disable=disable, unit="step", unit_scale=True, leave=False)
    with interrupt, bar:
        for start in range(0, n, _CHUNK):
            if interrupt.requested:
                raise KeyboardInterrupt
            stop = min(start + _CHUNK, n)
            for k in range(start, stop):
                if controller is not None:
                    j = k - delay if k >= delay else 0
                    view._row = j
                    _apply(controller, times[j], view, U[k])
                s1 = set_real(comp, p_in, n_set, u0 + k * urow)
                s2 = do_step(comp, times[k], h, 1)
                s3 = get_real(comp, p_out, n_out, y0 + (k + 1) * yrow)
                if (s1 | s2 | s3) > 1:  # any status worse than Warning
                    check(s1, "fmi3SetFloat64" if fmi3 else "fmi2SetReal", k)
                    check(s2, f"{prefix}DoStep", k)
                    check(s3, "fmi3GetFloat64" if fmi3 else "fmi2GetReal", k + 1)
            bar.update(stop - start)
    U[n, 8:10] = U[n - 1, 8:10] if controller is not None else 0.0
