"""The FMU's variable interface: parameters, inputs and outputs of ``CarbodyVertical``.

Pure tables and maps, without pythonfmu: the slave, the FMU documentation, the build (units,
ModelStructure) and any host that reads outputs by name use the same definitions. This module
travels inside the FMU. Names are FMI 2.0 *structured* names with 1-based array indices.

* Parameters map to :class:`VehicleParameters` fields (:data:`PARAMETERS`) plus the number of
  bending modes ``flex.n_modes`` (Integer 0..4) and three sensor positions as fractions of the
  carbody length, ``sensor.fraction[i]`` (:data:`SENSOR_FRACTIONS`); the positions in metres,
  ``sensor.x[i]``, are calculated parameters (:data:`SENSOR_POSITIONS`). Each parameter declares
  the range its rule enforces (``minimum``/``maximum``, docs/design.md §6.1).
* Inputs, in the model's input order u = [z_w1..4, ż_w1..4, F_1, F_2] (:data:`INPUTS`).
* Outputs are rows (C, D) of y = C x + D u built from the model's own output maps
  (:func:`output_maps`); nothing here re-derives physics.
"""

from __future__ import annotations

import functools
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields

import numpy as np
from numpy.typing import NDArray

from ..model.beam import free_free_roots
from ..model.parameters import VehicleParameters
from ..model.vehicle import VerticalVehicle

__all__ = [
    "ESTIMATE_SLOPE_VARIABLE",
    "INPUTS",
    "MAX_MODES",
    "N_SENSORS",
    "PARAMETERS",
    "POSITIVE_MIN",
    "PYTHONFMU_STATE_REJECTED_VARIABLE",
    "PYTHONFMU_STEP_REJECTED_VARIABLE",
    "PYTHONFMU_VARIABLES",
    "SENSOR_FRACTIONS",
    "SENSOR_POSITIONS",
    "TERMINATED_VARIABLE",
    "UNITS",
    "FmuParameterError",
    "OutputMap",
    "ParameterSpec",
    "Variable",
    "default_parameter_values",
    "output_dependencies",
    "output_dependency_union",
    "output_maps",
    "parameters_from_values",
    "sensor_fraction_values",
    "variable_names",
]

MAX_MODES = 4
N_SENSORS = 3
DEFAULT_N_MODES = 2
#: The declared ``min`` of a parameter that must be positive: the smallest double above 0, so
#: that [min, max] is exactly the set of values the rule "x > 0" accepts (docs/design.md §6.1).
POSITIVE_MIN = math.ulp(0.0)
#: The declared ``max`` of a damping ratio (ξ < 1): the largest double below 1.
BELOW_ONE = math.nextafter(1.0, 0.0)

#: SI units declared in the FMU's UnitDefinitions: name → BaseUnit exponents.
UNITS: dict[str, dict[str, int]] = {
    "1": {},
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "m/s2": {"m": 1, "s": -2},
    "rad": {"rad": 1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "kg": {"kg": 1},
    "kg.m2": {"kg": 1, "m": 2},
    "N/m": {"kg": 1, "s": -2},
    "N.s/m": {"kg": 1, "s": -1},
    "Hz": {"s": -1},
}


@dataclass(frozen=True)
class Variable:
    """Name, unit and description of one FMU variable."""

    name: str
    unit: str
    description: str


@dataclass(frozen=True)
class ParameterSpec(Variable):
    """A Real parameter and the :class:`VehicleParameters` field it sets.

    ``index`` is the 0-based position in a tuple field (bending modes), else None; ``field`` is
    None for the sensor fractions. ``minimum``/``maximum`` are the declared range, exactly the
    values the parameter's own rule accepts (None: unbounded but finite).
    """

    field: str | None = None
    index: int | None = None
    default: float = 0.0
    minimum: float | None = None
    maximum: float | None = None


def _scalar_parameters() -> list[ParameterSpec]:
    d = VehicleParameters()
    non_negative = {"secondary_damping", "primary_damping"}  # the others: > 0 (VehicleParameters)
    spec = [
        ("carbody.mass", "carbody_mass", "kg", "carbody mass m_b (also the modal mass)"),
        ("carbody.pitch_inertia", "carbody_pitch_inertia", "kg.m2", "carbody pitch inertia I_b"),
        ("carbody.length", "carbody_length", "m", "carbody length L"),
        ("bogie.mass", "bogie_mass", "kg", "bogie frame mass m_t"),
        ("bogie.pitch_inertia", "bogie_pitch_inertia", "kg.m2", "bogie pitch inertia I_t"),
        ("bogie.half_spacing", "bogie_half_spacing", "m", "half bogie-centre distance l_b"),
        ("bogie.half_wheelbase", "half_wheelbase", "m", "half bogie wheelbase l_w"),
        ("secondary.stiffness", "secondary_stiffness", "N/m", "secondary stiffness k_s per bogie"),
        ("secondary.damping", "secondary_damping", "N.s/m", "secondary damping c_s per bogie"),
        ("primary.stiffness", "primary_stiffness", "N/m", "primary stiffness k_p per axle"),
        ("primary.damping", "primary_damping", "N.s/m", "primary damping c_p per axle"),
    ]
    return [
        ParameterSpec(
            name,
            unit,
            desc,
            field=fld,
            default=getattr(d, fld),
            minimum=0.0 if fld in non_negative else POSITIVE_MIN,
        )
        for name, fld, unit, desc in spec
    ]


def _mode_parameters() -> list[ParameterSpec]:
    d = VehicleParameters()
    lam = free_free_roots(MAX_MODES)
    f1 = d.bending_frequencies[0] if d.bending_frequencies else 10.0
    out = []
    for i in range(MAX_MODES):
        # Defaults beyond the reconstructed set follow the uniform-beam ratio (docs/design.md §2.5).
        f = d.bending_frequencies[i] if i < d.n_modes else f1 * (lam[i] / lam[0]) ** 2
        out.append(
            ParameterSpec(
                f"flex.frequency[{i + 1}]",
                "Hz",
                f"undamped frequency f_{i + 1} of bending mode {i + 1} (used if n_modes ≥ {i + 1})",
                field="bending_frequencies",
                index=i,
                default=float(f),
                minimum=POSITIVE_MIN,
            )
        )
    for i in range(MAX_MODES):
        xi = d.bending_damping_ratios[i] if i < d.n_modes else 0.02
        out.append(
            ParameterSpec(
                f"flex.damping_ratio[{i + 1}]",
                "1",
                f"damping ratio ξ_{i + 1} of bending mode {i + 1} (used if n_modes ≥ {i + 1})",
                field="bending_damping_ratios",
                index=i,
                default=float(xi),
                minimum=0.0,
                maximum=BELOW_ONE,
            )
        )
    return out


#: Real parameters of the vehicle (the :class:`VehicleParameters` fields), in value-reference
#: order.
PARAMETERS: tuple[ParameterSpec, ...] = (*_scalar_parameters(), *_mode_parameters())
_SENSOR_AT = ("the leading end", "the centre", "the trailing end")
#: Sensor positions as fractions of carbody.length (0 the leading end, 1 the trailing end),
#: Real parameters after ``track.estimate_slope``; a fraction stays where it is when the
#: length changes, so no parameter follows another unless set (docs/design.md §6.1).
SENSOR_FRACTIONS: tuple[ParameterSpec, ...] = tuple(
    ParameterSpec(
        f"sensor.fraction[{i + 1}]",
        "1",
        f"position of acceleration sensor {i + 1} as a fraction of carbody.length from the "
        f"leading end, 0..1 (default {f:g}: {_SENSOR_AT[i]}); sensor.x[{i + 1}] = "
        f"sensor.fraction[{i + 1}] carbody.length",
        default=f,
        minimum=0.0,
        maximum=1.0,
    )
    for i, f in enumerate((0.0, 0.5, 1.0))
)
#: The sensor positions in metres: calculated parameters (fixed, not settable), right after
#: :data:`PARAMETERS`.
SENSOR_POSITIONS: tuple[Variable, ...] = tuple(
    Variable(
        f"sensor.x[{i}]",
        "m",
        f"position of acceleration sensor {i}, metres from the leading end: "
        f"sensor.fraction[{i}] carbody.length (calculated; set sensor.fraction[{i}])",
    )
    for i in range(1, N_SENSORS + 1)
)
N_MODES_VARIABLE = Variable("flex.n_modes", "", "number of carbody bending modes n (0..4)")
#: Boolean parameter: estimate the track slope over each step from the track.z samples
#: (docs/design.md §6.2), for masters that cannot set track.dz.
ESTIMATE_SLOPE_VARIABLE = Variable(
    "track.estimate_slope",
    "",
    "true: ignore track.dz and use the slope over the coming step of the parabola through the "
    "last three track.z samples (for masters that set only track.z)",
)
#: Boolean local variable: true once the instance is terminated by an error (a stand-in for
#: fmi2GetBooleanStatus(fmi2Terminated), which pythonfmu does not implement).
TERMINATED_VARIABLE = Variable(
    "status.terminated",
    "",
    "true once an error terminated the instance: every doStep returns fmi2Discard until fmi2Reset",
)


#: Boolean local variable of the pythonfmu FMU only, read by its native wrapper after
#: fmi2DeSerializeFMUstate and fmi2SetFMUstate: true (once) when the state could not be read
#: or applied (docs/design.md §6.4, §6.5). An implementation detail of that backend, not part of
#: the FMU's public interface (:func:`variable_names`): the native FMU answers fmi2Error itself.
PYTHONFMU_STATE_REJECTED_VARIABLE = Variable(
    "status.state_rejected",
    "",
    "true once after fmi2DeSerializeFMUstate/fmi2SetFMUstate refused a state (reading clears it)",
)
#: Boolean local variable of the pythonfmu FMU only, read by its native wrapper after an
#: fmi2DoStep that pythonfmu answered fmi2Discard: true (once) when the standard makes that
#: call an error (a communication point that is not the FMU's time, an uninitialised or failed
#: instance; docs/design.md §6.3, §7.4), so that the wrapper answers fmi2Error like the native
#: FMU. An implementation detail of that backend, like :data:`PYTHONFMU_STATE_REJECTED_VARIABLE`.
PYTHONFMU_STEP_REJECTED_VARIABLE = Variable(
    "status.step_rejected",
    "",
    "true once after fmi2DoStep refused a call that is an error (reading clears it)",
)
#: Variables only the pythonfmu FMU declares, after the public ones (value references follow
#: those of :func:`variable_names`).
PYTHONFMU_VARIABLES: tuple[Variable, ...] = (
    PYTHONFMU_STATE_REJECTED_VARIABLE,
    PYTHONFMU_STEP_REJECTED_VARIABLE,
)

#: Inputs in the model's input order u = [z_w1..4, ż_w1..4, F_1, F_2].
INPUTS: tuple[Variable, ...] = (
    *(
        Variable(f"track.z[{j}]", "m", f"track irregularity under wheelset {j} (1 = leading)")
        for j in range(1, 5)
    ),
    *(
        Variable(
            f"track.dz[{j}]",
            "m/s",
            f"slope of the irregularity under wheelset {j} over the coming step",
        )
        for j in range(1, 5)
    ),
    *(
        Variable(
            f"actuator.force[{j}]",
            "N",
            f"actuator force parallel to secondary suspension {j}, + lifts the carbody",
        )
        for j in (1, 2)
    ),
)


class FmuParameterError(ValueError):
    """Invalid FMU parameter values; the message starts with the FMU parameter name."""

    def __init__(self, name: str, message: str) -> None:
        super().__init__(f"parameter {name}: {message}")
        self.parameter = name


def default_parameter_values() -> dict[str, float]:
    """FMU parameter name → default value (the reconstructed set, docs/design.md §2.5)."""
    values: dict[str, float] = {p.name: p.default for p in (*PARAMETERS, *SENSOR_FRACTIONS)}
    values[N_MODES_VARIABLE.name] = DEFAULT_N_MODES
    return values


def sensor_fraction_values(
    sensors: Sequence[float] | None, length: float
) -> tuple[dict[str, float], tuple[float, ...]]:
    """FMU values ``sensor.fraction[1..3]`` of sensor positions in metres, and the positions
    the FMU then uses (fraction × L, within an ulp of ``sensors``).

    Parameters
    ----------
    sensors : sequence of 3 float, optional
        Positions [m from the leading end] within [0, L]; (0, L/2, L) if None.
    length : float
        Carbody length L [m].

    Raises
    ------
    ValueError
        Unless there are 3 finite positions within [0, L].
    """
    L = float(length)
    xs = (0.0, L / 2.0, L) if sensors is None else tuple(float(x) for x in sensors)
    if len(xs) != N_SENSORS or not all(0.0 <= x <= L for x in xs):
        raise ValueError(
            f"sensors = {xs!r}: give 3 positions sensor.x[1..3] in m within [0, L = {L:g}]"
        )
    fractions = tuple(x / L for x in xs)  # within [0, 1]: division rounds monotonically
    values = {p.name: f for p, f in zip(SENSOR_FRACTIONS, fractions, strict=True)}
    return values, tuple(f * L for f in fractions)


_FIELD_NAMES = {f.name for f in fields(VehicleParameters)}
_FIELD_RE = re.compile(r"^(\w+)(?:\[(\d+)\])?")


def _fmu_name_of(message: str, v: Mapping[str, float]) -> str:
    """FMU parameter named by a VehicleParameters error message (which starts with its field)
    for FMU values ``v``: a non-finite bending value, which the message names by its field
    only, is the first non-finite one of the modes in use (the order of the check)."""
    m = _FIELD_RE.match(message)
    if m is None or m.group(1) not in _FIELD_NAMES:
        return "(vehicle)"
    fld, idx = m.group(1), m.group(2)
    candidates = [
        p
        for p in PARAMETERS
        if p.field == fld and (p.index is None or idx is None or p.index == int(idx))
    ]
    if idx is None and len(candidates) > 1:
        n = int(v[N_MODES_VARIABLE.name])
        used = [p for p in candidates if p.index < n]  # type: ignore[operator]
        candidates = [p for p in used if not math.isfinite(float(v[p.name]))] or candidates
    return candidates[0].name if candidates else fld


def parameters_from_values(
    values: Mapping[str, float],
) -> tuple[VehicleParameters, tuple[float, ...]]:
    """Vehicle parameters and sensor positions from FMU parameter values.

    Parameters
    ----------
    values : mapping
        FMU parameter name → value; absent names take their defaults (a parameter means its
        start value unless set, docs/design.md §6.1).

    Returns
    -------
    params : VehicleParameters
    sensors : tuple of float
        Sensor positions sensor.fraction[i] × L [m from the leading end].

    Raises
    ------
    FmuParameterError
        Naming the FMU parameter, for the :class:`VehicleParameters` rules, ``flex.n_modes``
        outside 0..4, the ranges of unused bending modes and sensor fractions outside [0, 1],
        in that order; before them a value given for a calculated ``sensor.x[i]``.
    """
    v = default_parameter_values()
    v.update(values)
    for p in SENSOR_POSITIONS:
        if p.name in values:
            raise FmuParameterError(p.name, f"is calculated, not settable: {p.description}")
    n = v[N_MODES_VARIABLE.name]
    if not (isinstance(n, (int, np.integer)) or float(n).is_integer()) or not 0 <= n <= MAX_MODES:
        raise FmuParameterError(
            N_MODES_VARIABLE.name, f"= {n!r}: the number of bending modes must be 0..{MAX_MODES}"
        )
    params = _vehicle(v, int(n))
    _check_declared_ranges(v, [p for p in PARAMETERS if p.index is not None and p.index >= n])
    _check_declared_ranges(v, SENSOR_FRACTIONS)
    L = params.carbody_length
    return params, tuple(float(v[p.name]) * L for p in SENSOR_FRACTIONS)


def _vehicle(v: Mapping[str, float], n: int) -> VehicleParameters:
    """The VehicleParameters of FMU values ``v`` with ``n`` bending modes."""
    kwargs: dict[str, object] = {}
    freqs, ratios = [0.0] * n, [0.0] * n
    for p in PARAMETERS:
        value = float(v[p.name])
        if p.index is None:
            kwargs[p.field] = value  # type: ignore[index]
        elif p.index < n:
            (freqs if p.field == "bending_frequencies" else ratios)[p.index] = value
    kwargs["bending_frequencies"] = tuple(freqs)
    kwargs["bending_damping_ratios"] = tuple(ratios)
    try:
        return VehicleParameters(**kwargs)  # type: ignore[arg-type]
    except ValueError as exc:
        raise FmuParameterError(_fmu_name_of(str(exc), v), str(exc)) from None


def _check_declared_ranges(v: Mapping[str, float], specs: Sequence[ParameterSpec]) -> None:
    """The declared [minimum, maximum] of parameters no VehicleParameters rule sees (unused
    modes, sensor fractions): every value must lie in it, used or not (docs/design.md §6.1)."""
    for p in specs:
        x = float(v[p.name])
        lo = -math.inf if p.minimum is None else p.minimum
        hi = math.inf if p.maximum is None else p.maximum
        if not (math.isfinite(x) and lo <= x <= hi):
            raise FmuParameterError(p.name, f"= {x!r}: {_range_rule(p)}")


def _range_rule(p: ParameterSpec) -> str:
    """The rule of a declared range in words (the native FMU's text, carbody_model.c)."""
    if p.field is None:
        return "must lie in [0, 1]: a fraction of the carbody length, 0 the leading end"
    if p.field == "bending_frequencies":
        return "bending frequencies must be positive and finite (Hz), also of unused modes"
    return "damping ratio must lie in [0, 1), also of unused modes"


@dataclass(frozen=True)
class OutputMap(Variable):
    """One output row y = C x + D u."""

    C: NDArray[np.float64] | None = None
    D: NDArray[np.float64] | None = None


def _rows(name_units: Sequence[tuple[str, str, str]], CD) -> list[OutputMap]:
    C, D = CD
    C, D = np.atleast_2d(C), np.atleast_2d(D)
    return [
        OutputMap(name, unit, desc, C=C[i].copy(), D=D[i].copy())
        for i, (name, unit, desc) in enumerate(name_units)
    ]


def output_maps(vehicle: VerticalVehicle, sensors: Sequence[float]) -> list[OutputMap]:
    """The FMU's outputs, in value-reference order, as rows of the model's output maps.

    Parameters
    ----------
    vehicle : VerticalVehicle
    sensors : sequence of 3 float
        Sensor positions [m from the leading end].
    """
    return [*_carbody_outputs(vehicle, sensors), *_bogie_and_suspension_outputs(vehicle)]


def _carbody_outputs(vehicle: VerticalVehicle, sensors: Sequence[float]) -> list[OutputMap]:
    """The carbody's accelerations (fixed points and sensors), bounce, pitch, modal
    coordinates and the bogies' displacements: the first outputs of :func:`output_maps`."""
    p = vehicle.params
    n, N = vehicle.n_modes, vehicle.n_dof
    l1, l2 = p.bogie_positions
    i1 = 2 + n  # index of z_t1 (docs/design.md §2.3 coordinate order)
    coords = np.eye(N)
    q_rows = np.zeros((MAX_MODES, N))
    shown = np.arange(min(n, MAX_MODES))  # flex.q[1..4]: the first four modes of a carbody
    q_rows[shown, 2 + shown] = 1.0  # q_i beyond n_modes read as 0
    out: list[OutputMap] = []
    out += _rows(
        [
            ("carbody.acc_centre", "m/s2", "carbody floor acceleration at the centre x = L/2"),
            ("carbody.acc_bogie1", "m/s2", "carbody floor acceleration above bogie 1"),
            ("carbody.acc_bogie2", "m/s2", "carbody floor acceleration above bogie 2"),
        ],
        vehicle.carbody_acceleration([p.carbody_length / 2.0, l1, l2]),
    )
    out += _rows(
        [
            (f"sensor.acc[{i}]", "m/s2", f"carbody floor acceleration at sensor.x[{i}]")
            for i in range(1, N_SENSORS + 1)
        ],
        vehicle.carbody_acceleration(list(sensors)),
    )
    out += _rows(
        [
            ("carbody.z", "m", "carbody bounce z_b (centre of mass)"),
            ("carbody.pitch", "rad", "carbody pitch θ_b, + front up"),
        ],
        vehicle.displacement_rows(coords[[0, 1]]),
    )
    out += _rows(
        [
            (f"flex.q[{i}]", "m", f"modal coordinate q_{i} of bending mode {i} (0 if unused)")
            for i in range(1, MAX_MODES + 1)
        ],
        vehicle.displacement_rows(q_rows),
    )
    out += _rows(
        [
            ("bogie1.z", "m", "bogie 1 bounce z_t1"),
            ("bogie1.pitch", "rad", "bogie 1 pitch θ_t1, + front up"),
            ("bogie2.z", "m", "bogie 2 bounce z_t2"),
            ("bogie2.pitch", "rad", "bogie 2 pitch θ_t2, + front up"),
        ],
        vehicle.displacement_rows(coords[i1 : i1 + 4]),
    )
    return out


def _bogie_and_suspension_outputs(vehicle: VerticalVehicle) -> list[OutputMap]:
    """The bogies' accelerations, the carbody's velocities above them and the secondary
    suspension's deflections and rates: the last outputs of :func:`output_maps`."""
    l1, l2 = vehicle.params.bogie_positions
    out: list[OutputMap] = []
    out += _rows(
        [
            ("bogie1.acc", "m/s2", "vertical acceleration of the bogie 1 centre"),
            ("bogie2.acc", "m/s2", "vertical acceleration of the bogie 2 centre"),
        ],
        vehicle.bogie_acceleration(),
    )
    out += _rows(
        [
            (
                "carbody.vel_bogie1",
                "m/s",
                "absolute vertical velocity of the carbody above bogie 1",
            ),
            (
                "carbody.vel_bogie2",
                "m/s",
                "absolute vertical velocity of the carbody above bogie 2",
            ),
        ],
        vehicle.velocity_rows(vehicle.carbody_point([l1, l2])),
    )
    out += _rows(
        [
            (f"secondary.deflection[{j}]", "m", f"secondary suspension {j} extension")
            for j in (1, 2)
        ],
        vehicle.secondary_deflection(),
    )
    out += _rows(
        [
            (f"secondary.velocity[{j}]", "m/s", f"secondary suspension {j} extension rate")
            for j in (1, 2)
        ],
        vehicle.secondary_velocity(),
    )
    return out


def output_dependencies(outputs: Sequence[OutputMap], rtol: float = 1e-12) -> list[list[int]]:
    """0-based indices into :data:`INPUTS` of the inputs each output depends on directly.

    An output depends on input j when D[j] is non-zero, judged against the largest |D| of
    that input over all outputs (the input columns carry different units).
    """
    D = np.vstack([o.D for o in outputs])
    scale = np.abs(D).max(axis=0)
    dep = np.abs(D) > rtol * np.where(scale > 0, scale, np.inf)
    return [list(np.flatnonzero(row)) for row in dep]


def output_dependency_union() -> list[list[int]]:
    """Direct feedthrough of every output (0-based indices into :data:`INPUTS`), the union
    over 0..MAX_MODES bending modes: the FMU's ModelStructure must hold for any n_modes."""
    deps: list[set[int]] | None = None
    defaults = default_parameter_values()
    for n in range(MAX_MODES + 1):
        params, sensors = parameters_from_values({**defaults, N_MODES_VARIABLE.name: n})
        per_output = output_dependencies(output_maps(VerticalVehicle(params), sensors))
        if deps is None:
            deps = [set(d) for d in per_output]
        else:
            for s, d in zip(deps, per_output, strict=True):
                s.update(d)
    return [sorted(s) for s in deps or []]


@functools.lru_cache(maxsize=1)
def variable_names() -> tuple[str, ...]:
    """Names of the public variables of every CarbodyVertical FMU, native and pythonfmu, in
    value-reference order (docs/design.md §6.1, §7.1).

    :data:`PARAMETERS`, the calculated :data:`SENSOR_POSITIONS`, ``flex.n_modes``,
    :data:`INPUTS`, the outputs of :func:`output_maps` (names and order do not depend on the
    parameters), ``status.terminated``, ``track.estimate_slope`` and
    :data:`SENSOR_FRACTIONS` (last, so that the variables before them keep the value references
    of the builds where sensor.x[i] were parameters). A backend's own variables
    (:data:`PYTHONFMU_VARIABLES`) follow them, so the value references of these are the same in
    every FMU.
    """
    _, sensors = parameters_from_values({})
    return (
        *(p.name for p in PARAMETERS),
        *(p.name for p in SENSOR_POSITIONS),
        N_MODES_VARIABLE.name,
        *(v.name for v in INPUTS),
        *(o.name for o in output_maps(VerticalVehicle(), sensors)),
        TERMINATED_VARIABLE.name,
        ESTIMATE_SLOPE_VARIABLE.name,
        *(p.name for p in SENSOR_FRACTIONS),
    )
