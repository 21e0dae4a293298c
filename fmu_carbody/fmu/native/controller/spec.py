"""The native SkyhookController FMU (docs/design.md §9.2).

F_j = sat(−c_sky v_j, F_max) of :class:`fmu_carbody.cosim.control.Skyhook`, with the inputs
``carbody.vel_bogie1/2`` and the outputs ``actuator.force[1..2]`` named as the CarbodyVertical
variables they connect to. A sampled controller: the forces output at t_{k+1} are the law of
the velocities input at t_k (no direct feedthrough), so every fixed-step master, Jacobi or
Gauss-Seidel in any order, couples it with the same one-step delay (``controller_fmu.c`` of
this folder).
"""

from __future__ import annotations

import functools
import os
from collections.abc import Sequence
from pathlib import Path

from ...interface import POSITIVE_MIN
from .. import package
from ..package import NativeFmuSpec, NativeVariable

__all__ = [
    "DEFAULT_FORCE_LIMIT",
    "DEFAULT_GAIN",
    "MODEL_IDENTIFIER",
    "SKYHOOK",
    "build_skyhook_fmu",
    "ensure_skyhook_fmu",
    "skyhook_variables",
]

MODEL_IDENTIFIER = "SkyhookController"
#: Defaults: those of ``fmu-carbody simulate --controller skyhook`` (40 kN s/m, 10 kN).
DEFAULT_GAIN = 40e3
DEFAULT_FORCE_LIMIT = 10e3


@functools.lru_cache(maxsize=1)
def _variables() -> tuple[NativeVariable, ...]:
    return (
        NativeVariable(
            "skyhook.gain",
            "Real",
            "parameter",
            "skyhook gain c_sky, F_j = sat(-c_sky v_j, F_max); finite, >= 0",
            "N.s/m",
            DEFAULT_GAIN,
            minimum=0.0,
        ),
        NativeVariable(
            "skyhook.force_limit",
            "Real",
            "parameter",
            "actuator saturation F_max, > 0 (set +inf for none)",
            "N",
            DEFAULT_FORCE_LIMIT,
            minimum=POSITIVE_MIN,  # > 0: the smallest double above 0 (docs/design.md §9.2)
            maximum=float("inf"),
        ),
        NativeVariable(
            "carbody.vel_bogie1",
            "Real",
            "input",
            "absolute vertical velocity of the carbody above bogie 1 (CarbodyVertical output)",
            "m/s",
            0.0,
        ),
        NativeVariable(
            "carbody.vel_bogie2",
            "Real",
            "input",
            "absolute vertical velocity of the carbody above bogie 2 (CarbodyVertical output)",
            "m/s",
            0.0,
        ),
        NativeVariable(
            "actuator.force[1]",
            "Real",
            "output",
            "actuator force above bogie 1 (CarbodyVertical input): the law of the inputs at "
            "the previous communication point",
            "N",
        ),
        NativeVariable(
            "actuator.force[2]",
            "Real",
            "output",
            "actuator force above bogie 2 (CarbodyVertical input): the law of the inputs at "
            "the previous communication point",
            "N",
        ),
    )


def skyhook_variables() -> list[NativeVariable]:
    """The FMU's variables in value-reference order."""
    return list(_variables())


def _documentation(fmi_version: int) -> str:
    from ..system_documentation import render_system_index_html

    body = """<p>Skyhook damping of the carbody above each bogie,
F_j = sat(−c_sky v_j, F_max): the law of <code>fmu_carbody.cosim.control.Skyhook</code>,
the same bits. Connect <code>carbody.vel_bogie1/2</code> of CarbodyVertical to the inputs and
the outputs <code>actuator.force[1]</code>, <code>actuator.force[2]</code> to the
CarbodyVertical inputs of the same names.</p>
<p><b>Timing.</b> A sampled controller: <code>fmi2DoStep</code> from t_k computes the forces
from the velocities set before it, and the outputs read at t_{k+1} are those forces, held
until the next step. The outputs therefore have no direct feedthrough (ModelStructure: no
dependencies), and in a fixed-step Jacobi master (libcosim, fmpy's container FMU) the force
that acts on the carbody over [t_k, t_{k+1}] is the law of the velocities at t_{k−1}: a
one-step coupling delay. In initialisation mode and after exit-initialisation the outputs are
the law of the inputs set then (the first step therefore acts with the law of the initial
velocities, zero for a vehicle starting in equilibrium).</p>"""
    return render_system_index_html("SkyhookController", skyhook_variables(), fmi_version, body)


_HERE = Path(__file__).resolve().parent
SKYHOOK = NativeFmuSpec(
    model_identifier=MODEL_IDENTIFIER,
    model_sources=("controller_fmu.c",),
    model_headers=(),
    variables=skyhook_variables,
    description=(
        "Skyhook controller of the active secondary suspension: F_j = sat(-c_sky v_j, F_max), "
        "sampled at the communication points; native C"
    ),
    documentation=_documentation,
    units={"m/s": {"m": 1, "s": -1}, "N": {"kg": 1, "m": 1, "s": -2}, "N.s/m": {"kg": 1, "s": -1}},
    default_experiment=(0.0, 60.0, 1e-3),
    shaping=(_HERE / "spec.py", _HERE.parent / "system_documentation.py"),
    model_dir=_HERE,
    hooks=package.SAMPLED_CONTROLLER_HOOKS,
    can_interpolate_inputs=False,
)


def build_skyhook_fmu(
    out_dir: str | os.PathLike = "dist",
    fmi_version: int = 2,
    *,
    platforms: Sequence[str] | None = None,
) -> Path:
    """Build ``out_dir/SkyhookController.fmu`` (FMI 2.0) or ``SkyhookController_fmi3.fmu``."""
    return package.build(SKYHOOK, out_dir, fmi_version, platform_names=platforms)


def ensure_skyhook_fmu(fmi_version: int = 2, cache_root: str | os.PathLike | None = None) -> Path:
    """A cached build (``<cache>/native-<version>-<digest>/``), built once per digest."""
    return package.ensure(SKYHOOK, fmi_version, None if cache_root is None else Path(cache_root))
