"""The native TrackIrregularity FMU: track input of the four wheelsets as an FMU
(docs/design.md §9.1).

The C side (``track_model.c``, ``track_fmu.c`` of this folder) computes the realisation of
:func:`fmu_carbody.track.synthesise_profile` for a spectrum, seed and period, the same bits the
Python host uses, and samples it at the wheelsets as :func:`fmu_carbody.track.wheelset_inputs`
does. A *profile build* (:func:`build_track_fmu` with ``profile=``) also carries a measured
profile in ``resources/profile.bin`` and plays it when ``track.spectrum = 0`` (its default).

This module is part of the ``fmu`` layer, which must not import ``track``; the spectrum codes
(:data:`SPECTRUM_CODES`) are therefore a table here, tested to list exactly
:func:`fmu_carbody.track.spectrum_names`, and a measured profile arrives as the breakpoints and
coefficients of its spline (:mod:`fmu_carbody.system.fmus` converts a
:class:`~fmu_carbody.track.TrackProfile`).
"""

from __future__ import annotations

import functools
import hashlib
import html
import os
import struct
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ....model.parameters import VehicleParameters
from ...interface import POSITIVE_MIN
from .. import package
from ..package import NativeFmuSpec, NativeVariable

__all__ = [
    "DEFAULT_PERIOD_M",
    "MEASURED_CODE",
    "MODEL_IDENTIFIER",
    "PROFILE_RESOURCE",
    "SPECTRUM_CODES",
    "TRACK",
    "build_track_fmu",
    "ensure_track_fmu",
    "profile_resource",
    "track_spec",
    "track_variables",
]

MODEL_IDENTIFIER = "TrackIrregularity"
#: ``track.spectrum`` values: spectrum name → Integer code (0: the measured profile of a
#: profile build).
SPECTRUM_CODES: dict[str, int] = {
    "german_high": 1,
    "german_low": 2,
    **{f"fra_class{c}": 2 + c for c in range(1, 7)},
    "chinese_ballastless": 9,
}
MEASURED_CODE = 0
#: The period L_p [m] of the host's default run: V (T − t_d) for 200 km/h, T = 60 s, h = 1 ms
#: and the default vehicle's t_d = 10.36 s (cosim.host.run_profile; tied by a test).
DEFAULT_PERIOD_M = 2757.777777777778
#: Name of the measured profile in the FMU's ``resources/``.
PROFILE_RESOURCE = "profile.bin"

_UNITS = {
    "m": {"m": 1},
    "m/s": {"m": 1, "s": -1},
    "s": {"s": 1},
    "Hz": {"s": -1},
    "km/h": {"m": 1, "s": -1, "factor": 1 / 3.6},
}


def _codes_text() -> str:
    return ", ".join(f"{c} {n}" for n, c in SPECTRUM_CODES.items())


def _variables(profile: bool) -> tuple[NativeVariable, ...]:
    return (*_parameters(profile), *_outputs())


def _parameters(profile: bool) -> list[NativeVariable]:
    # Declared ranges: those the FMU enforces, an exclusive "> 0" as min = 5e-324 (§9.1).
    d, pos = VehicleParameters(), POSITIVE_MIN
    return [
        NativeVariable(
            "vehicle.speed", "Real", "parameter", "running speed V", "km/h", 200.0, minimum=pos
        ),
        NativeVariable(
            "track.spectrum",
            "Integer",
            "parameter",
            f"track spectrum: {_codes_text()}; 0 the measured profile in resources/ "
            "(profile builds only)",
            start=MEASURED_CODE if profile else 1,
            minimum=MEASURED_CODE if profile else 1,
            maximum=max(SPECTRUM_CODES.values()),
        ),
        NativeVariable(
            "track.seed",
            "Integer",
            "parameter",
            "seed of the realisation: numpy.random.default_rng(seed), as the Python host",
            start=0,
            minimum=0,
        ),
        NativeVariable(
            "bogie.half_spacing",
            "Real",
            "parameter",
            "half bogie-centre distance l_b (wheelset delays)",
            "m",
            float(d.bogie_half_spacing),
            minimum=pos,
        ),
        NativeVariable(
            "bogie.half_wheelbase",
            "Real",
            "parameter",
            "half bogie wheelbase l_w (wheelset delays)",
            "m",
            float(d.half_wheelbase),
            minimum=pos,
        ),
        NativeVariable(
            "track.period",
            "Real",
            "parameter",
            "period L_p of the periodic random synthesis: the comfort-window length V (T - t_d) "
            "(default: the host's 60 s run at 200 km/h)",
            "m",
            DEFAULT_PERIOD_M,
            minimum=pos,
        ),
        NativeVariable(
            "track.step",
            "Real",
            "parameter",
            "communication step h of the chord slope track.dz (and the band cap 1/(4h)); set "
            "it to the master's step",
            "s",
            1e-3,
            minimum=pos,
        ),
        NativeVariable(
            "track.max_frequency",
            "Real",
            "parameter",
            "highest track frequency f_max synthesised at V (capped at 1/(4 track.step))",
            "Hz",
            150.0,
            minimum=pos,
        ),
    ]


def _outputs() -> list[NativeVariable]:
    """track.z[1..4], track.dz[1..4], track.velocity[1..4], in that order."""
    rows = (
        ("track.z[{j}]", "vertical irregularity under wheelset {j} (1 leading), exact delay", "m"),
        (
            "track.dz[{j}]",
            "chord slope (z_{j}(t + h) - z_{j}(t))/h over the coming step h = track.step",
            "m/s",
        ),
        ("track.velocity[{j}]", "instantaneous rate V dz/ds under wheelset {j}", "m/s"),
    )
    return [
        NativeVariable(name.format(j=j), "Real", "output", text.format(j=j), unit)
        for name, text, unit in rows
        for j in range(1, 5)
    ]


def track_variables(profile: bool = False) -> list[NativeVariable]:
    """The FMU's variables in value-reference order (``profile``: of a profile build)."""
    return list(_variables(profile))


def _documentation(fmi_version: int, profile_label: str | None) -> str:
    from ..system_documentation import render_system_index_html

    mode = (
        f"<p><b>This is a profile build:</b> it carries the measured profile "
        f"<code>{html.escape(profile_label)}</code> in <code>resources/{PROFILE_RESOURCE}</code> "
        "(the not-a-knot cubic spline through its points, as "
        "<code>fmu_carbody.track.read_profile</code> holds it) and plays it with "
        "<code>track.spectrum = 0</code>, the default; the spectrum codes still synthesise.</p>"
        if profile_label
        else ""
    )
    body = f"""<p>The vertical track irregularity under the four wheelsets of a vehicle running
at <code>vehicle.speed</code>: the input of the CarbodyVertical FMU. Connect
<code>track.z[j]</code> → <code>track.z[j]</code> and <code>track.dz[j]</code> →
<code>track.dz[j]</code> of CarbodyVertical, and set <code>track.step</code> to the
master's communication step. <b>Connecting <code>track.dz</code> is the exact path</b>: the
chord slope over the coming step, with which CarbodyVertical integrates the piecewise-linear
track through the samples exactly.</p>
{mode}
<p><b>Realisation.</b> A periodic random harmonic sum z(s) = Σ a_k cos(Ω_k s + φ_k) on the
harmonics of the period <code>track.period</code> (Ω_k = 2πk/L_p, a_k = √(2 S_v(Ω_k) ΔΩ), the
phases those of <code>numpy.random.default_rng(track.seed).uniform(0, 2π)</code>) for wavelengths
from V/f_max to L_p (2 km at most for the FRA classes), evaluated on a grid of ≥ 16 points per
shortest wavelength with its exact slope and interpolated by a cubic Hermite spline: the
realisation <code>fmu_carbody.track.synthesise_profile</code> computes, to 1e-12 of its RMS.
Spectrum codes: {_codes_text()}.</p>
<p><b>Wheelsets.</b> Wheelset j is at s_j(t) = d_4 + V (t − t_start) − d_j with
d = (0, 2 l_w, 2 l_b, 2 l_b + 2 l_w): exact delays d_j / V, the trailing wheelset on the
profile's start at the start time. <code>track.dz[j]</code> is the chord slope over the coming
step of <code>track.step</code>, so the carbody integrates the piecewise-linear track through
the samples exactly. Communication points within 10⁻⁶ h of the grid t_start + k·h are taken
as that grid point (masters that round or sum their times then sample where the Python host
samples).</p>
<p><b>Output derivatives</b> (<code>maxOutputDerivativeOrder = 1</code>): the derivatives at
the communication point t, as the standard defines them: of <code>track.z[j]</code> V dz/ds,
the exact derivative of the realisation's spline (equal to <code>track.velocity[j]</code>); of
the chord <code>track.dz[j]</code> (V z'(s_j(t + h)) − V z'(s_j(t)))/h; of
<code>track.velocity[j]</code> V² d²z/ds². A master that passes the derivative of
<code>track.z[j]</code> to CarbodyVertical as its input derivative, instead of connecting
<code>track.dz</code>, gives it the instantaneous slope: first order in the step.</p>
<p><b>Ranges.</b> Each parameter declares the range it is checked against: speed, geometry,
period, step and f<sub>max</sub> &gt; 0 (<code>min = 5e-324</code>, the smallest positive
double), <code>track.seed</code> &ge; 0, <code>track.spectrum</code> the codes this build
plays; a value outside is refused at exitInitializationMode with Error naming it.</p>"""
    return render_system_index_html(
        "TrackIrregularity", track_variables(profile_label is not None), fmi_version, body
    )


_HERE = Path(__file__).resolve().parent


def _spec(profile: bytes | None, label: str | None) -> NativeFmuSpec:
    has = profile is not None
    return NativeFmuSpec(
        model_identifier=MODEL_IDENTIFIER,
        model_sources=("track_fmu.c", "track_model.c", "linalg.c"),
        model_headers=("track_model.h", "linalg.h"),
        variables=functools.partial(track_variables, has),
        description=(
            "Vertical track irregularity under four wheelsets (German, FRA, Chinese spectra or "
            "a measured profile), exact delays and chord slopes; the realisation of "
            "fmu_carbody's Python host; native C"
        ),
        documentation=functools.partial(_documentation, profile_label=label),
        units=_UNITS,
        default_experiment=(0.0, 60.0, 1e-3),
        shaping=(_HERE / "spec.py", _HERE.parent / "system_documentation.py"),
        model_dir=_HERE,
        hooks=(
            "model_data_size",
            "model_init",
            "model_free",
            "model_exit_initialization",
            "model_get",
            "model_values_changed",
            "model_get_output_derivative",
            "model_state",
        ),
        resources={PROFILE_RESOURCE: profile} if has else {},
        can_interpolate_inputs=False,
        max_output_derivative_order=1,
    )


#: The spectrum-only build.
TRACK = _spec(None, None)


def profile_resource(breakpoints: ArrayLike, coefficients: ArrayLike) -> bytes:
    """``resources/profile.bin`` of a piecewise cubic in scipy's PPoly form.

    Little-endian: ``TRKPROF1``, u32 version 1, u32 0, u64 m, the m breakpoints (f64), the
    4 (m − 1) coefficients interval by interval (c0 u³ + c1 u² + c2 u + c3, u the distance
    from the interval's start; PPoly's ``c[:, i]``), u64 FNV-1a 64 of all before.

    Raises
    ------
    ValueError
        If the breakpoints are not finite and strictly increasing (at least 2), or the
        coefficients are not a finite (4, m − 1) array.
    """
    x = np.ascontiguousarray(breakpoints, dtype="<f8")
    c = np.asarray(coefficients, dtype=float)
    if x.ndim != 1 or x.size < 2 or not np.all(np.isfinite(x)) or np.any(np.diff(x) <= 0):
        raise ValueError("profile breakpoints: need ≥ 2 finite, strictly increasing distances")
    if c.shape != (4, x.size - 1) or not np.all(np.isfinite(c)):
        raise ValueError(
            f"profile coefficients: need a finite array of shape (4, {x.size - 1}), got {c.shape}"
        )
    body = (
        b"TRKPROF1"
        + struct.pack("<IIQ", 1, 0, x.size)
        + x.tobytes()
        + np.ascontiguousarray(c.T, dtype="<f8").tobytes()
    )
    return body + struct.pack("<Q", package.fnv1a64(body))


def track_spec(profile: bytes | None = None, label: str | None = None) -> NativeFmuSpec:
    """The spec of the spectrum-only FMU, or of a profile build carrying ``profile`` (bytes of
    :func:`profile_resource`; ``label`` names its source in the documentation)."""
    if profile is None:
        return TRACK
    if label is None:
        label = "profile " + hashlib.sha256(profile).hexdigest()[:12]
    return _spec(bytes(profile), label)


def build_track_fmu(
    out_dir: str | os.PathLike = "dist",
    fmi_version: int = 2,
    *,
    platforms: Sequence[str] | None = None,
    profile: bytes | None = None,
    label: str | None = None,
) -> Path:
    """Build ``out_dir/TrackIrregularity.fmu`` (FMI 2.0) or ``TrackIrregularity_fmi3.fmu``.

    ``profile``: the bytes of :func:`profile_resource` for a profile build (use
    :func:`fmu_carbody.system.build_track_fmu` with a CSV file or a TrackProfile).
    """
    return package.build(track_spec(profile, label), out_dir, fmi_version, platform_names=platforms)


def ensure_track_fmu(
    fmi_version: int = 2,
    cache_root: str | os.PathLike | None = None,
    *,
    profile: bytes | None = None,
    label: str | None = None,
) -> Path:
    """A cached build (``<cache>/native-<version>-<digest>/``), built once per digest."""
    spec = track_spec(profile, label)
    return package.ensure(spec, fmi_version, None if cache_root is None else Path(cache_root))
