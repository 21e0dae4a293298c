"""The native LinearController FMU: any discrete linear controller (docs/design.md §9.2, §10.5).

x_{k+1} = A_d x_k + B_d u_k, F_k = sat(C_d x_k + D_d u_k) of a :class:`LinearTable` (the
fields of ``fmu_carbody.control.DiscreteRealisation``: the zero-order hold of a
``LinearController`` at its design step, actuators included; this layer does not import the
control layer, ``fmu_carbody.system`` builds from ctrl.json), with the timing of the
SkyhookController: the forces output at t_{k+1} are the law of the state and the inputs at
t_k, so the outputs have no direct feedthrough whatever D_d (``linear_fmu.c`` of this folder).

Its inputs are the CarbodyVertical outputs the controller reads, named as they are; its
outputs ``actuator.force[1..2]``. The matrices, the design step and the force limit travel in
``resources/controller.bin`` (a flat table of little-endian doubles, :func:`controller_resource`,
read by the C side without a JSON parser), next to the ``ctrl.json`` it was made from; both
are hashed into the instantiation token. The state dimension and the number of inputs are
compiled into the binary (``fmu_variables.h``), so each design is its own build.
"""

from __future__ import annotations

import html
import math
import struct
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ...interface import UNITS, output_maps
from .. import package
from ..package import NativeFmuSpec, NativeVariable

__all__ = [
    "CTRL_JSON",
    "MODEL_IDENTIFIER",
    "RESOURCE",
    "LinearTable",
    "controller_resource",
    "linear_spec",
    "read_controller_resource",
]

MODEL_IDENTIFIER = "LinearController"
#: The table the C side reads, and the controller file it was written from, in resources/.
RESOURCE = "controller.bin"
CTRL_JSON = "ctrl.json"
_MAGIC = b"LINCTRL1"
_HEAD = struct.Struct("<8sQQQQdd")  # magic, version, n, m, p, step [s], force limit [N]


@dataclass(frozen=True, eq=False)
class LinearTable:
    """What the FMU runs: x_{k+1} = A x_k + B u_k, F_k = sat(C x_k + D u_k) at ``step_s`` [s],
    ``inputs`` CarbodyVertical output names in B's column order, |F_j| ≤ ``force_limit`` [N]
    (inf: none). The fields of :class:`fmu_carbody.control.DiscreteRealisation`, which
    passes as one."""

    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]
    D: NDArray[np.float64]
    step_s: float
    inputs: tuple[str, ...]
    force_limit: float = math.inf

    def __repr__(self) -> str:
        limit = "none" if math.isinf(self.force_limit) else f"{self.force_limit:g} N"
        return (
            f"{type(self).__name__}({np.shape(self.A)[0]} states, inputs "
            f"{', '.join(self.inputs)}, step {self.step_s:g} s, limit {limit})"
        )


def controller_resource(real: LinearTable) -> bytes:
    """``resources/controller.bin`` of a realisation (a :class:`LinearTable` or a
    DiscreteRealisation).

    Little-endian: ``LINCTRL1``, u64 version 1, u64 n (states), u64 m (inputs), u64 p = 2
    (outputs), f64 step [s], f64 force limit [N] (+inf: none), then A (n × n), B (n × m),
    C (p × n), D (p × m) row by row as f64, and u64 FNV-1a 64 of all before.
    """
    n, m = np.shape(real.A)[0], len(real.inputs)
    body = _HEAD.pack(_MAGIC, 1, n, m, 2, float(real.step_s), float(real.force_limit))
    for a, shape in ((real.A, (n, n)), (real.B, (n, m)), (real.C, (2, n)), (real.D, (2, m))):
        a = np.asarray(a, dtype="<f8")
        if a.shape != shape or not np.all(np.isfinite(a)):
            raise ValueError(f"controller matrix of shape {a.shape}: must be finite, {shape}")
        body += np.ascontiguousarray(a).tobytes()
    return body + struct.pack("<Q", package.fnv1a64(body))


def read_controller_resource(data: bytes, inputs: Sequence[str], source: str) -> LinearTable:
    """The realisation a ``controller.bin`` holds (:func:`controller_resource`), its inputs
    named ``inputs`` (the FMU's, in value-reference order).

    Raises
    ------
    ValueError
        Naming ``source`` and the problem: header, dimensions, length, checksum, values.
    """
    if len(data) < _HEAD.size + 8:
        raise ValueError(f"{source}: {len(data)} bytes: too short for a controller table")
    magic, version, n, m, p, step, limit = _HEAD.unpack_from(data)
    if magic != _MAGIC or version != 1 or p != 2 or m != len(inputs):
        raise ValueError(
            f"{source}: not a linear-controller table of this FMU (header {magic!r}, version "
            f"{version}, {m} inputs for the FMU's {len(inputs)}, {p} outputs)"
        )
    count = n * n + n * m + 2 * n + 2 * m
    if len(data) != _HEAD.size + 8 * count + 8:
        raise ValueError(f"{source}: {len(data)} bytes: truncated or too long")
    if struct.unpack_from("<Q", data, len(data) - 8)[0] != package.fnv1a64(data[:-8]):
        raise ValueError(f"{source}: checksum mismatch (damaged)")
    values = np.frombuffer(data, dtype="<f8", count=count, offset=_HEAD.size).astype(float)
    if not (np.all(np.isfinite(values)) and step > 0 and math.isfinite(step) and limit > 0):
        raise ValueError(f"{source}: non-finite matrices, or a step or limit not > 0")
    parts, at = [], 0
    for rows, cols in ((n, n), (n, m), (2, n), (2, m)):
        parts.append(values[at : at + rows * cols].reshape(rows, cols))
        at += rows * cols
    return LinearTable(*parts, step, tuple(inputs), limit)


def _inputs(names: Sequence[str]) -> list[NativeVariable]:
    maps = {v.name: v for v in _carbody_outputs()}
    for name in names:
        if name not in maps:
            raise ValueError(
                f"controller input {name!r}: not a CarbodyVertical output; a controller reads "
                f"some of {', '.join(maps)}"
            )
    return [
        NativeVariable(
            name,
            "Real",
            "input",
            f"{maps[name].description} (CarbodyVertical output of the same name)",
            maps[name].unit,
            0.0,
        )
        for name in names
    ]


def _carbody_outputs():
    """The CarbodyVertical outputs (names, units, descriptions do not depend on the vehicle)."""
    from ....model.vehicle import VerticalVehicle

    return output_maps(VerticalVehicle(), (0.0, 12.25, 24.5))


def _variables(real: LinearTable) -> list[NativeVariable]:
    out = [
        NativeVariable(
            f"actuator.force[{j}]",
            "Real",
            "output",
            f"actuator force above bogie {j} (CarbodyVertical input): sat(C x + D u) of the "
            "state and the inputs at the previous communication point",
            "N",
        )
        for j in (1, 2)
    ]
    return [*_inputs(real.inputs), *out]


def _documentation(real: LinearTable, name: str, fmi_version: int) -> str:
    from ..system_documentation import render_system_index_html

    n = real.A.shape[0]
    limit = "none" if math.isinf(real.force_limit) else f"{real.force_limit:g} N"
    d_note = " (although D ≠ 0: D acts on the inputs of the step's start)" if np.any(real.D) else ""
    body = f"""<p>The linear controller <code>{html.escape(name)}</code> of fmu_carbody, as
designed (<code>resources/{CTRL_JSON}</code>): {n} states, the {len(real.inputs)} inputs
below, the two actuator forces as outputs, saturation |F_j| ≤ F_max = {limit}. Its discrete
realisation at the design step h_d = {real.step_s:g} s (the zero-order hold of the
continuous law with its actuator dynamics, which live inside this FMU) is
x<sub>k+1</sub> = A x<sub>k</sub> + B u<sub>k</sub>,
F<sub>k</sub> = sat(C x<sub>k</sub> + D u<sub>k</sub>), read from
<code>resources/{RESOURCE}</code>. Connect each input from the CarbodyVertical output of the
same name and the outputs to the CarbodyVertical inputs <code>actuator.force[1]</code>,
<code>actuator.force[2]</code>.</p>
<p><b>Timing.</b> A sampled controller, as the SkyhookController: <code>doStep</code> from
t_k computes F_k from the state x_k and the inputs u_k set before it, then advances the
state; the outputs read at t_{{k+1}} are F_k, held until the next step. The outputs have no
direct feedthrough{d_note},
so in a fixed-step Jacobi master (libcosim, fmpy's container) the force over
[t_k, t_{{k+1}}] is the law at t_{{k−1}}: a one-step coupling delay, the same in every master.
In initialisation mode and after exit-initialisation (x_0 = 0) the outputs are
sat(D u) of the inputs set then.</p>
<p><b>Step.</b> A doStep whose communication step differs from h_d by more than 10⁻⁶ h_d
is refused with Discard, nothing changed: the realisation is exact only at h_d (design the
controller at the master's step: <code>fmu-carbody control design --step</code>). Non-finite
inputs at a step → Discard; at exit-initialisation → Error; a missing or damaged
<code>resources/{RESOURCE}</code> → Error at exit-initialisation naming the file.</p>"""
    return render_system_index_html(MODEL_IDENTIFIER, _variables(real), fmi_version, body)


_HERE = Path(__file__).resolve().parent


def linear_spec(
    real: LinearTable, ctrl_json: bytes | None = None, name: str = "linear"
) -> NativeFmuSpec:
    """The spec of the LinearController FMU of ``real`` (a :class:`LinearTable` or a
    DiscreteRealisation; ``ctrl_json``: the controller file it came from, shipped in
    ``resources/`` for the reader; ``name`` the controller's)."""
    variables = _variables(real)  # checks the input names
    resources = {RESOURCE: controller_resource(real)}
    if ctrl_json is not None:
        resources[CTRL_JSON] = bytes(ctrl_json)
    units = {v.unit: UNITS[v.unit] for v in variables}
    return NativeFmuSpec(
        model_identifier=MODEL_IDENTIFIER,
        model_sources=("linear_fmu.c",),
        model_headers=(),
        variables=lambda: list(variables),
        description=(
            f"Linear controller {name!r} of the active secondary suspension: "
            f"{real.A.shape[0]} states, {len(real.inputs)} inputs, sampled at "
            f"{real.step_s:g} s; native C"
        ),
        documentation=lambda v: _documentation(real, name, v),
        units=units,
        default_experiment=(0.0, 60.0, float(real.step_s)),
        shaping=(_HERE / "spec.py", _HERE.parent / "system_documentation.py"),
        model_dir=_HERE,
        hooks=package.SAMPLED_CONTROLLER_HOOKS,
        resources=resources,
        can_interpolate_inputs=False,
        defines={"LC_N_STATES": real.A.shape[0], "LC_N_INPUTS": len(real.inputs)},
    )
