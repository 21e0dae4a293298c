"""The native CarbodyVertical FMU: its variables (from the interface tables) and build API.

Same variable names, units, causalities, defaults, ranges and value references as the
pythonfmu FMU (:mod:`fmu_carbody.fmu.interface`, docs/design.md §6): the Real parameters of
:data:`~fmu_carbody.fmu.interface.PARAMETERS`, the calculated ``sensor.x[1..3]``, the Integer
``flex.n_modes``, the inputs, the outputs of :func:`~fmu_carbody.fmu.interface.output_maps`,
the Boolean local ``status.terminated``, the Boolean parameter ``track.estimate_slope`` and the
Real parameters ``sensor.fraction[1..3]``, in that order
(:func:`~fmu_carbody.fmu.interface.variable_names`); the pythonfmu FMU's own
``status.state_rejected`` (a detail of its wrapper) comes after them there and is absent
here. The C side is ``carbody_model.c`` (physics) and ``carbody_fmu.c`` (FMU hooks) of this folder;
see docs/design.md §7.
"""

from __future__ import annotations

import dataclasses
import functools
import os
import struct
from pathlib import Path

import numpy as np

from ....model.carbody import BeamShapes, ModalCarbody
from ....model.vehicle import VerticalVehicle
from ...interface import (
    ESTIMATE_SLOPE_VARIABLE,
    INPUTS,
    MAX_MODES,
    N_MODES_VARIABLE,
    PARAMETERS,
    SENSOR_FRACTIONS,
    SENSOR_POSITIONS,
    TERMINATED_VARIABLE,
    UNITS,
    ParameterSpec,
    default_parameter_values,
    output_dependency_union,
    output_maps,
    parameters_from_values,
    variable_names,
)
from .. import package
from ..package import NativeFmuSpec, NativeVariable
from .parameters import PARAMETERS_HEADER, parameters_header

__all__ = [
    "CARBODY",
    "CARBODY_FIXED",
    "CARBODY_RESOURCE",
    "MAX_CARBODY_EQUIPMENT",
    "MAX_CARBODY_MODES",
    "MAX_CARBODY_STATIONS",
    "MODEL_IDENTIFIER",
    "build_native_fmu",
    "carbody_resource",
    "carbody_spec",
    "carbody_variables",
    "ensure_native_fmu",
    "read_carbody_resource",
]

MODEL_IDENTIFIER = "CarbodyVertical"
#: Name of a carbody build's description in the FMU's ``resources/`` (docs/design.md §7.1).
CARBODY_RESOURCE = "carbody.bin"
#: Limits of the C core (carbody_model.h: CV_MAX_MODES, CV_MAX_EQUIPMENT, CV_MAX_STATIONS).
MAX_CARBODY_MODES = 12
MAX_CARBODY_EQUIPMENT = 6
MAX_CARBODY_STATIONS = 1024
#: Parameters a carbody build takes from its description: calculated parameters there, read
#: from resources/carbody.bin, not settable (docs/design.md §7.1).
CARBODY_FIXED = (
    "carbody.mass",
    "carbody.pitch_inertia",
    "carbody.length",
    "bogie.half_spacing",
    "flex.n_modes",
    *(f"flex.frequency[{i}]" for i in range(1, MAX_MODES + 1)),
    *(f"flex.damping_ratio[{i}]" for i in range(1, MAX_MODES + 1)),
)


@functools.lru_cache(maxsize=1)
def _variables() -> tuple[NativeVariable, ...]:
    defaults = default_parameter_values()
    out: list[NativeVariable] = [_real_parameter(p) for p in PARAMETERS]
    out += [
        NativeVariable(v.name, "Real", "calculatedParameter", v.description, v.unit)
        for v in SENSOR_POSITIONS
    ]
    out.append(
        NativeVariable(
            N_MODES_VARIABLE.name,
            "Integer",
            "parameter",
            N_MODES_VARIABLE.description,
            start=int(defaults[N_MODES_VARIABLE.name]),
            minimum=0,
            maximum=MAX_MODES,
        )
    )
    first_input = len(out)
    out += [NativeVariable(v.name, "Real", "input", v.description, v.unit, 0.0) for v in INPUTS]
    # Output names and order do not depend on the parameters (the default vehicle's here).
    _, sensors = parameters_from_values({})
    deps = output_dependency_union()
    for o, d in zip(output_maps(VerticalVehicle(), sensors), deps, strict=True):
        out.append(
            NativeVariable(
                o.name,
                "Real",
                "output",
                o.description,
                o.unit,
                dependencies=tuple(first_input + j for j in d),
            )
        )
    out.append(
        NativeVariable(
            TERMINATED_VARIABLE.name,
            "Boolean",
            "local",
            "true once exit-initialisation rejected the parameters: doStep returns Error "
            "until Reset",
            start=False,
        )
    )
    out.append(
        NativeVariable(
            ESTIMATE_SLOPE_VARIABLE.name,
            "Boolean",
            "parameter",
            ESTIMATE_SLOPE_VARIABLE.description,
            start=False,
        )
    )
    out += [_real_parameter(p) for p in SENSOR_FRACTIONS]
    names = tuple(v.name for v in out)
    if names != variable_names():  # the public interface of every CarbodyVertical FMU
        raise RuntimeError(f"native variables {names} differ from the interface's")
    return tuple(out)


def _real_parameter(p: ParameterSpec) -> NativeVariable:
    return NativeVariable(
        p.name,
        "Real",
        "parameter",
        p.description,
        p.unit,
        float(p.default),
        minimum=p.minimum,
        maximum=p.maximum,
    )


def carbody_variables(carbody: ModalCarbody | None = None) -> list[NativeVariable]:
    """The FMU's variables in value-reference order; for a carbody build (``carbody``) the
    same names and value references, with :data:`CARBODY_FIXED` calculated parameters that
    read the description (flex.frequency/damping_ratio[i] of its first four modes, 0 beyond
    its N; docs/design.md §7.1)."""
    out = list(_variables())
    if carbody is None:
        return out
    for vr, v in enumerate(out):
        if v.name in CARBODY_FIXED:
            out[vr] = dataclasses.replace(
                v,
                causality="calculatedParameter",
                description=f"{v.description}; from the carbody description in "
                f"resources/{CARBODY_RESOURCE} (calculated, not settable)",
                start=None,
                minimum=None,
                maximum=None,
            )
        elif v.name == "bogie.half_wheelbase":
            out[vr] = dataclasses.replace(v, maximum=half_wheelbase_max(carbody))
    return out


def half_wheelbase_max(carbody: ModalCarbody) -> float:
    """The largest l_w [m] a carbody build accepts, declared as ``bogie.half_wheelbase``'s max
    (the declared ranges are the enforced ones, docs/design.md §6.1): the C rules with the
    description's fixed l_b = (x_s2 − x_s1)/2, x_s1, x_s2 and L, evaluated as C does
    (l_w < l_b, x_s1 − l_w > 0, x_s2 + l_w < L)."""
    x1, x2 = carbody.suspension_positions
    lb, L = (x2 - x1) / 2.0, carbody.length

    def accepted(lw: float) -> bool:
        return lw < lb and x1 - lw > 0.0 and x2 + lw < L

    lw = min(lb, x1, L - x2)
    while not accepted(lw):
        lw = float(np.nextafter(lw, 0.0))
    while accepted(float(np.nextafter(lw, np.inf))):
        lw = float(np.nextafter(lw, np.inf))
    return lw


def _fnv1a64(data: bytes) -> int:
    h = 14695981039346656037
    for byte in data:
        h = ((h ^ byte) * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return h


def carbody_resource(carbody: ModalCarbody) -> bytes:
    """``resources/carbody.bin`` of a carbody build (docs/design.md §7.1), read by the C core
    (carbody_model.c, cv_parse_carbody) at instantiation; nothing in it is executed.

    Little-endian: ``CVCARBD1``, u64 version 1, u64 N modes, u64 S stations (0: exact
    uniform-beam shapes), u64 E equipment items; f64 m_b, I_b, L, x_c, x_s1, x_s2; per mode
    f_i [Hz], ξ_i, m_i [kg]; the S stations [m]; the shapes mode by mode (N × S); per item
    m_e [kg], k_e [N/m], c_e [N s/m], x_e [m]; u64 FNV-1a 64 of all before.

    Raises
    ------
    ValueError
        If the description exceeds the C core's limits (12 modes, 6 items, 1024 stations).
    """
    if not isinstance(carbody, ModalCarbody):
        raise ValueError(f"carbody: need a ModalCarbody, got {type(carbody).__name__}")
    cb = carbody
    beam = isinstance(cb.shapes, BeamShapes)
    stations = () if beam else cb.shapes.stations  # type: ignore[union-attr]
    limits = (
        ("flexible modes", cb.n_modes, MAX_CARBODY_MODES),
        ("equipment items", cb.n_equipment, MAX_CARBODY_EQUIPMENT),
        ("stations", len(stations), MAX_CARBODY_STATIONS),
    )
    for what, n, most in limits:
        if n > most:
            raise ValueError(
                f"carbody {cb.name!r}: {n} {what}; the native FMU takes at most {most}"
            )
    values = () if beam else cb.shapes.values  # type: ignore[union-attr]
    rigid = (cb.mass, cb.pitch_inertia, cb.length, cb.centre_of_mass, *cb.suspension_positions)
    modes = zip(cb.frequencies_hz, cb.damping_ratios, cb.modal_masses, strict=True)
    items = [(e.mass, e.stiffness, e.damping, e.position) for e in cb.equipment]
    doubles = np.array(
        [
            *rigid,
            *(v for mode in modes for v in mode),
            *stations,
            *(v for row in values for v in row),
            *(v for item in items for v in item),
        ],
        dtype="<f8",
    )
    head = b"CVCARBD1" + struct.pack("<QQQQ", 1, cb.n_modes, len(stations), cb.n_equipment)
    body = head + doubles.tobytes()
    return body + struct.pack("<Q", _fnv1a64(body))


def read_carbody_resource(data: bytes, where: str = CARBODY_RESOURCE) -> ModalCarbody:
    """The carbody description of a carbody build's ``resources/carbody.bin`` (the layout of
    :func:`carbody_resource`), for a host that runs what the FMU carries (docs/design.md §9.3).

    The file holds the physics only: the result re-encodes to the same bytes, but its name is
    ``where``, its equipment items are named ``equipment 1..E`` and it has no station masses.

    Raises
    ------
    ValueError
        Naming ``where`` and the rule: not a carbody.bin (magic, version), a size that does not
        match its counts, a checksum that does not match, or a description that fails the
        checks of :class:`~fmu_carbody.model.carbody.ModalCarbody`.
    """
    from ....model.carbody import TabulatedShapes
    from ....model.equipment import Equipment

    head = 8 + 4 * 8
    if len(data) < head + 8 or data[:8] != b"CVCARBD1":
        raise ValueError(f"{where}: not a carbody description (no CVCARBD1 header)")
    version, n, s, e = struct.unpack("<QQQQ", data[8:head])
    if version != 1:
        raise ValueError(f"{where}: version {version}: this package reads version 1")
    count = 6 + 3 * n + s + n * s + 4 * e
    if n > MAX_CARBODY_MODES or s > MAX_CARBODY_STATIONS or e > MAX_CARBODY_EQUIPMENT:
        raise ValueError(f"{where}: {n} modes, {s} stations, {e} items: beyond the C limits")
    if len(data) != head + 8 * count + 8:
        raise ValueError(f"{where}: {len(data)} bytes; its counts need {head + 8 * count + 8}")
    if struct.unpack("<Q", data[-8:])[0] != _fnv1a64(data[:-8]):
        raise ValueError(f"{where}: the checksum (FNV-1a 64) does not match: a damaged file")
    v = np.frombuffer(data, dtype="<f8", count=count, offset=head).tolist()
    rigid, modes = v[:6], v[6 : 6 + 3 * n]
    at = 6 + 3 * n
    stations, values = v[at : at + s], v[at + s : at + s + n * s]
    items = v[at + s + n * s :]
    length = rigid[2]
    shapes = (
        BeamShapes(length, n)
        if s == 0
        else TabulatedShapes(
            tuple(stations), tuple(tuple(values[i * s : (i + 1) * s]) for i in range(n))
        )
    )
    try:
        return ModalCarbody(
            mass=rigid[0],
            pitch_inertia=rigid[1],
            length=length,
            centre_of_mass=rigid[3],
            suspension_positions=(rigid[4], rigid[5]),
            frequencies_hz=tuple(modes[0::3]),
            damping_ratios=tuple(modes[1::3]),
            modal_masses=tuple(modes[2::3]),
            shapes=shapes,
            equipment=tuple(
                Equipment(*items[4 * j : 4 * j + 4], name=f"equipment {j + 1}") for j in range(e)
            ),
            name=where,
        )
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None


def carbody_spec(carbody: ModalCarbody | None = None) -> NativeFmuSpec:
    """The spec of the beam FMU (None) or of a carbody build carrying ``carbody`` in
    ``resources/carbody.bin`` (its bytes enter the instantiation token; the C side checks its
    FNV-1a 64, compiled in, at instantiation)."""
    if carbody is None:
        return CARBODY
    data = carbody_resource(carbody)
    return dataclasses.replace(
        CARBODY,
        variables=functools.partial(carbody_variables, carbody),
        resources={CARBODY_RESOURCE: data},
        defines={
            "CV_CARBODY_RESOURCE": f'"{CARBODY_RESOURCE}"',
            "CV_CARBODY_CHECKSUM": f"0x{struct.unpack('<Q', data[-8:])[0]:016x}ull",
        },
        documentation=functools.partial(_carbody_documentation, label=carbody.name),
    )


def _documentation(fmi_version: int) -> str:
    from ..documentation import render_native_index_html

    return render_native_index_html(fmi_version)


def _carbody_documentation(fmi_version: int, label: str) -> str:
    import html

    from ..documentation import render_native_index_html

    note = (
        f"<p><b>Carbody build.</b> This FMU carries the carbody description "
        f"<code>{html.escape(label)}</code> in <code>resources/{CARBODY_RESOURCE}</code>: its "
        "rigid body, flexible modes, floor shapes (natural cubic spline between stations) and "
        "suspended equipment (one state pair each). "
        + ", ".join(f"<code>{n}</code>" for n in CARBODY_FIXED)
        + " are calculated parameters that read the description (not settable); "
        "<code>flex.q[1..4]</code> are its first four modal coordinates. The bogies, "
        "suspensions, sensor fractions and <code>track.estimate_slope</code> stay tunable.</p>"
    )
    page = render_native_index_html(fmi_version)
    return page.replace("</h1>", "</h1>\n" + note, 1)


_HERE = Path(__file__).resolve().parent
CARBODY = NativeFmuSpec(
    model_identifier=MODEL_IDENTIFIER,
    model_sources=("carbody_fmu.c", "carbody_model.c", "linalg.c"),
    model_headers=("carbody_model.h", "linalg.h"),
    variables=carbody_variables,
    description=(
        "Flexible-carbody vertical railway vehicle (Zhou, Goodall, Ren, Zhang 2009) with active "
        "secondary suspension; exact step discretisation for piecewise-linear track; native C"
    ),
    documentation=_documentation,
    units=dict(UNITS),
    # 60 s: the host's default run, as the pythonfmu FMU (docs/design.md §6.9).
    default_experiment=(0.0, 60.0, 1e-3),
    shaping=(
        _HERE / "spec.py",
        _HERE / "parameters.py",
        _HERE.parent / "documentation.py",
        _HERE.parent.parent / "interface.py",
    ),
    model_dir=_HERE,
    generated={PARAMETERS_HEADER: parameters_header},
    hooks=(
        "model_data_size",
        "model_instantiate",
        "model_init",
        "model_exit_initialization",
        "model_get",
        "model_values_changed",
        "model_set_input_derivative",
        "model_state",
    ),
)


def build_native_fmu(
    out_dir: str | os.PathLike = "dist",
    fmi_version: int = 2,
    *,
    platforms: list[str] | None = None,
    carbody: ModalCarbody | None = None,
) -> Path:
    """Build the native CarbodyVertical FMU and return its path.

    ``out_dir/CarbodyVertical.fmu`` for FMI 2.0, ``out_dir/CarbodyVertical_fmi3.fmu`` for
    FMI 3.0 (both fit one folder). The binaries of every platform are cross-compiled by zig
    (docs/design.md §7.6); the FMU also carries its C sources. Written atomically.

    Parameters
    ----------
    out_dir : path, optional
        Destination directory, created if needed (default ``dist``).
    fmi_version : {2, 3}
        FMI version of the FMU.
    platforms : list of str, optional
        Only these platform directories (e.g. ``["linux64"]``); default all.
    carbody : ModalCarbody, optional
        A carbody build: the description goes into ``resources/carbody.bin``
        (:func:`carbody_spec`, docs/design.md §7.1); default the uniform beam.

    Raises
    ------
    ValueError
        On an unknown FMI version or platform, or a carbody beyond the C limits.
    fmu_carbody.fmu.native.toolchain.CompileError
        If a binary does not compile (warning-free).
    """
    spec = carbody_spec(carbody)
    return package.build(spec, out_dir, fmi_version, platform_names=platforms)


def ensure_native_fmu(
    fmi_version: int = 2,
    cache_root: str | os.PathLike | None = None,
    *,
    carbody: ModalCarbody | None = None,
) -> Path:
    """Path of a cached native FMU for the installed sources (and ``carbody``, a carbody
    build), built once if needed (``<cache_root>/native-<version>-<digest>/``, by default
    under :func:`fmu_carbody.fmu.build.cache_dir`)."""
    spec = carbody_spec(carbody)
    return package.ensure(spec, fmi_version, None if cache_root is None else Path(cache_root))
