"""FMI conformance of the FMUs' parameters (docs/design.md §6.1, §9.1, §9.2), for the native
CarbodyVertical, TrackIrregularity and SkyhookController FMUs (FMI 2.0 and 3.0) and the
pythonfmu CarbodyVertical FMU:

* a parameter's value is its start value unless the master sets it, whatever the other
  parameters are: "set every parameter to its declared start" (as Dymola and Simulink do)
  runs bit for bit like "set nothing", for the defaults and for changed parameters;
* the declared ``min``/``max`` are exactly the ranges the FMU enforces: a value outside them
  is refused with Error naming the parameter, a value inside (its bounds included) is not
  refused by a rule of that parameter alone.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
from fmpy import read_model_description

from fmu_carbody.fmu.interface import PARAMETERS

from .fmu_driver import status
from .native_support import slave

#: (fixture, FMI version) of every FMU under test.
FMUS = [
    ("native_fmu", 2),
    ("native_fmu", 3),
    ("pythonfmu_fmu", 2),
    ("track_fmu", 2),
    ("track_fmu", 3),
    ("skyhook_fmu", 2),
    ("skyhook_fmu", 3),
    # A carbody build (issue 17 §4): 12 modes, 2 suspended items (tests.native_support).
    pytest.param("carbody_data_fmu", 2, marks=pytest.mark.slow),
    pytest.param("carbody_data_fmu", 3, marks=pytest.mark.slow),
]
FMU_IDS = [f"{kind}-fmi{v}" for kind, v in (getattr(f, "values", f) for f in FMUS)]
#: Parameter changes a user makes, per FMU (the first: none).
CHANGES = {
    "native_fmu": [{}, {"carbody.length": 22.0}, {"carbody.length": 30.0, "flex.n_modes": 3}],
    "track_fmu": [
        {},
        {"vehicle.speed": 160.0},
        {"track.step": 2e-3},
        {"bogie.half_spacing": 8.0, "bogie.half_wheelbase": 1.0},
    ],
    "skyhook_fmu": [{}, {"skyhook.gain": 2e4}, {"skyhook.force_limit": 3e3}],
}
CHANGES["pythonfmu_fmu"] = CHANGES["native_fmu"]
#: A carbody build's own parameters are calculated; the suspensions and sensors are tunable.
CHANGES["carbody_data_fmu"] = [
    {},
    {"secondary.damping": 2.5e4},
    {"bogie.half_wheelbase": 1.1, "sensor.fraction[2]": 0.3},
]
ERROR = 3  # fmi2Error, fmi3Error
DBL_MAX = 1.7976931348623157e308


def fmu_path(request, kind: str, fmi_version: int):
    return request.getfixturevalue(kind if kind == "pythonfmu_fmu" else f"{kind}{fmi_version}")


def parameters(md) -> list:
    """The variables of causality parameter (the FMI 3 independent time excluded)."""
    return [v for v in md.modelVariables if v.causality == "parameter"]


def typed(v, text: str):
    if v.type == "Boolean":
        return text in ("true", "1")
    return int(text) if v.type.startswith("Int") else float(text)


def initialise(s, fmi_version: int, values: dict) -> int:
    """Set ``values``, enter and exit initialisation mode: the status (0 OK, 3 Error)."""
    if fmi_version == 2:
        return s.initialize(values)
    s.set(values)
    code = status(lambda: s.fmu.enterInitializationMode(startTime=0.0))
    return code or status(s.fmu.exitInitializationMode)


def close(s) -> None:
    s.fmu.freeInstance()


# ------------------------------------------------------------------ start values
def _inputs(names: list[str], t: float) -> dict[str, float]:
    """Deterministic, smooth inputs of every Real input at time t."""
    out = {}
    for j, name in enumerate(names):
        w = 2 * math.pi * (1.3 + 0.7 * j)
        scale = 1e3 if "force" in name else 1e-3 if name.startswith("track") else 0.2
        value = math.sin(w * t + j) if ".dz[" not in name else w * math.cos(w * t + j)
        out[name] = scale * value
    return out


def _run(path, fmi_version: int, values: dict, h: float, n: int = 150):
    """Exit status and every Real variable after initialisation and after each of n steps."""
    s = slave(path, fmi_version, init=False)
    code = initialise(s, fmi_version, values)
    if code:
        errors = s.errors()
        close(s)
        return code, errors
    reals = [v.name for v in s.md.modelVariables if v.type in ("Real", "Float64")]
    reals = [r for r in reals if r != "time"]
    inputs = [v.name for v in s.md.modelVariables if v.causality == "input"]
    rows = [s.get(reals)]
    for k in range(n):
        if inputs:
            s.set(_inputs(inputs, k * h))
        assert status(s.fmu.doStep, k * h, h) == 0
        rows.append(s.get(reals))
    close(s)
    return code, np.array(rows)


@pytest.mark.parametrize(("kind", "fmi_version"), FMUS, ids=FMU_IDS)
def test_setting_every_start_value_changes_nothing(request, kind, fmi_version):
    """A master that writes every parameter's declared start value (Dymola, Simulink) runs the
    FMU exactly as one that writes none, for the defaults and for changed parameters: no
    parameter follows another one unless set (before: sensor.x[3] = 24.5 refused
    carbody.length = 22)."""
    path = fmu_path(request, kind, fmi_version)
    md = read_model_description(str(path))
    starts = {v.name: typed(v, v.start) for v in parameters(md) if v.start is not None}
    assert len(starts) == len(parameters(md))  # every parameter declares its start
    for change in CHANGES[kind]:
        h = float(change.get("track.step", 1e-3))
        nothing = _run(path, fmi_version, change, h)
        everything = _run(path, fmi_version, {**starts, **change}, h)
        assert nothing[0] == everything[0] == 0, (change, nothing[1], everything[1])
        np.testing.assert_array_equal(everything[1], nothing[1], err_msg=str(change))


# ------------------------------------------------------------------ declared ranges
REAL_PROBES = (
    -math.inf,
    -1e300,
    -1.0,
    -0.0,
    0.0,
    0.5,
    1.0,
    2.0,
    1e300,
    math.inf,
    math.nan,
)
_REFUSAL = re.compile(
    r"invalid parameter:? (?:parameter )?(?P<name>[\w.\[\]]+)(?: =|:)(?P<rule>.*)"
)
#: Field names of the Python model (which the pythonfmu FMU's messages name) by FMU name.
_FIELDS = {p.name: p.field for p in PARAMETERS if p.field is not None}


def declared_range(v) -> tuple[float, float]:
    """[min, max] of a variable; an absent bound is the type's extreme (the FMI default)."""
    if v.type.startswith("Int"):
        lo, hi = -(2**31), 2**31 - 1
    else:
        lo, hi = -DBL_MAX, DBL_MAX
    return (
        typed(v, v.min) if v.min is not None else lo,
        typed(v, v.max) if v.max is not None else hi,
    )


def probes(v) -> list:
    """Values to try: fixed probes (Real parameters), each declared bound and its outer
    neighbour."""
    lo, hi = declared_range(v)
    if v.type.startswith("Int"):
        return sorted({lo, lo - 1, hi, hi + 1, 0, 1, -1} - {-(2**31) - 1, 2**31})
    out = list(REAL_PROBES)
    if v.min is not None:
        out += [lo, math.nextafter(lo, -math.inf)]
    if v.max is not None:
        out += [hi, math.nextafter(hi, math.inf)]
    return out


def own_rule_refusal(errors: list[str], name: str, others: set[str]) -> str | None:
    """The message if the FMU refused ``name`` by a rule of that parameter alone (one that
    names no other parameter), else None."""
    for message in errors:
        m = _REFUSAL.search(message)
        if m and m.group("name") == name and not any(o in m.group("rule") for o in others):
            return message
    return None


@pytest.mark.slow
@pytest.mark.parametrize(("kind", "fmi_version"), FMUS, ids=FMU_IDS)
def test_declared_ranges_are_the_enforced_ones(request, kind, fmi_version):
    """For every Integer and Real parameter and every probe (the others at their defaults):
    the FMU refuses the value with Error by a rule of that parameter exactly when the value
    lies outside the declared [min, max]. Exclusive bounds (mass > 0, ξ < 1) are declared as
    the nearest double inside (5e-324, 1 − 2⁻⁵³), so a value at a declared bound is accepted
    and its outer neighbour refused."""
    path = fmu_path(request, kind, fmi_version)
    md = read_model_description(str(path))
    params = [v for v in parameters(md) if v.type != "Boolean"]
    names = {v.name for v in params}
    wrong = []
    for v in params:
        lo, hi = declared_range(v)
        for value in probes(v):
            s = slave(path, fmi_version, init=False)
            code = initialise(s, fmi_version, {v.name: value})
            others = (names | set(_FIELDS.values())) - {v.name, _FIELDS.get(v.name)}
            refusal = own_rule_refusal(s.errors(), v.name, others)
            close(s)
            outside = not (lo <= value <= hi)
            if outside != (refusal is not None) or (outside and code != ERROR):
                wrong.append((v.name, value, (v.min, v.max), code, refusal))
    assert not wrong, "\n".join(map(str, wrong))
