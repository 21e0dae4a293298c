"""The FMUs of the FMI system and the parameter values that make them reproduce the host
(docs/design.md §9).

* :func:`build_track_fmu` / :func:`ensure_track_fmu`: ``TrackIrregularity.fmu``, optionally a
  *profile build* carrying a measured profile (a CSV file or a
  :class:`~fmu_carbody.track.TrackProfile`) in ``resources/``;
* :func:`build_skyhook_fmu` / :func:`ensure_skyhook_fmu`: ``SkyhookController.fmu``;
* :func:`build_linear_fmu` / :func:`ensure_linear_fmu`: ``LinearController.fmu`` of a
  controller designed on the model (a ctrl.json file or a LinearController, §10.5);
* :func:`track_parameters`, :func:`skyhook_parameters`, :func:`carbody_parameters`: the FMU
  parameter values of a run of :func:`fmu_carbody.cosim.host.simulate`, so that the FMUs compute
  the host's track (the same realisation to 1e-12), its controller law and its vehicle.
"""

from __future__ import annotations

import dataclasses
import io
import json
import os
from collections.abc import Sequence
from pathlib import Path

from ..control.controller import LinearController, load_realisation
from ..cosim.control import Skyhook
from ..cosim.host import fmu_parameter_values, profile_period
from ..fmu.interface import sensor_fraction_values
from ..fmu.native import controller as _controller
from ..fmu.native import linear as _linear
from ..fmu.native import package
from ..fmu.native import track as _track
from ..model.parameters import VehicleParameters, check_speed_kmh
from ..track import TrackProfile, get_spectrum, read_profile
from ..track.synthesis import DEFAULT_MAX_FREQUENCY_HZ

__all__ = [
    "PROFILE_CSV",
    "build_linear_fmu",
    "build_skyhook_fmu",
    "build_track_fmu",
    "carbody_parameters",
    "ensure_linear_fmu",
    "ensure_skyhook_fmu",
    "ensure_track_fmu",
    "linear_spec",
    "profile_resources",
    "read_profile_resource",
    "skyhook_parameters",
    "track_parameters",
]

#: The profile's points (metres, 17 digits) in a profile build's ``resources/``: the file the
#: host reads back (``fmu-carbody simulate --system``); the FMU plays ``profile.bin``.
PROFILE_CSV = "profile.csv"

build_skyhook_fmu = _controller.build_skyhook_fmu
ensure_skyhook_fmu = _controller.ensure_skyhook_fmu


def linear_spec(
    design: str | os.PathLike | LinearController, step_s: float | None = None
) -> package.NativeFmuSpec:
    """The LinearController FMU's spec of a ctrl.json file (its ``discrete`` entry as written,
    the file in ``resources/``) or of a LinearController discretised at ``step_s`` [s]
    (default 1 ms; its ctrl.json written into ``resources/``).

    Raises
    ------
    ValueError
        For a file that is not a controller (naming it and the entry), or ``step_s`` given
        with a file (the file's realisation has its own step).
    """
    if isinstance(design, LinearController):
        step = 1e-3 if step_s is None else step_s
        doc = json.dumps(design.to_dict(step), indent=1, allow_nan=False) + "\n"
        return _linear.linear_spec(design.discrete(step), doc.encode(), design.name)
    if step_s is not None:
        raise ValueError(
            f"step_s = {step_s!r}: a ctrl.json file carries its realisation at its own step "
            "(design it again with fmu-carbody control design --step)"
        )
    path = Path(design)
    ctrl, real = load_realisation(path)
    return _linear.linear_spec(real, path.read_bytes(), ctrl.name)


def build_linear_fmu(
    design: str | os.PathLike | LinearController,
    out_dir: str | os.PathLike = "dist",
    fmi_version: int = 2,
    *,
    step_s: float | None = None,
    platforms: Sequence[str] | None = None,
) -> Path:
    """Build ``out_dir/LinearController.fmu`` (FMI 2.0; ``_fmi3`` for 3.0) of a ctrl.json file
    or a LinearController (:func:`linear_spec`), written atomically (docs/design.md §9.2)."""
    spec = linear_spec(design, step_s)
    return package.build(spec, out_dir, fmi_version, platform_names=platforms)


def ensure_linear_fmu(
    design: str | os.PathLike | LinearController,
    fmi_version: int = 2,
    cache_root: str | os.PathLike | None = None,
    *,
    step_s: float | None = None,
) -> Path:
    """A cached LinearController FMU (keyed by a digest that covers its resources)."""
    spec = linear_spec(design, step_s)
    return package.ensure(spec, fmi_version, None if cache_root is None else Path(cache_root))


def _measured(profile: str | os.PathLike | TrackProfile, units: str | None) -> TrackProfile:
    if isinstance(profile, TrackProfile):
        if units is not None:
            raise ValueError(
                f"profile_units = {units!r}: applies to a profile file, not to a TrackProfile"
            )
        if profile.slope is not None:
            raise ValueError(
                f"{profile.source}: a synthesised profile (it carries its slope); a profile "
                "build plays a measured one — give the spectrum and seed instead"
            )
        return profile
    return read_profile(profile, units=units)


def profile_resources(
    profile: str | os.PathLike | TrackProfile, units: str | None = None
) -> tuple[bytes, bytes, str]:
    """``(profile.bin, profile.csv, label)`` of a measured profile for a profile build.

    ``profile.bin`` holds the breakpoints and coefficients of the profile's not-a-knot spline
    (:attr:`TrackProfile.ppoly`), which the FMU evaluates as scipy does; ``profile.csv`` its
    points in metres (shortest round-trip decimals: reading it back gives the same bits).

    Raises
    ------
    ValueError
        For a file :func:`~fmu_carbody.track.read_profile` rejects (naming the file, the line
        and the rule) or a synthesised TrackProfile.
    """
    p = _measured(profile, units)
    spline = p.ppoly
    binary = _track.profile_resource(spline.x, spline.c)
    buf = io.StringIO()
    buf.write("distance_m,irregularity_m\n")
    for s, z in zip(p.distance, p.elevation, strict=True):
        buf.write(f"{float(s)!r},{float(z)!r}\n")
    return binary, buf.getvalue().encode(), p.source


def _spec_args(profile, units) -> dict:
    if profile is None:
        if units is not None:
            raise ValueError(f"profile_units = {units!r}: given without a profile")
        return {}
    binary, csv, label = profile_resources(profile, units)
    return {"profile": binary, "label": label, "extra": {PROFILE_CSV: csv}}


def build_track_fmu(
    out_dir: str | os.PathLike = "dist",
    fmi_version: int = 2,
    *,
    profile: str | os.PathLike | TrackProfile | None = None,
    profile_units: str | None = None,
    platforms: Sequence[str] | None = None,
) -> Path:
    """Build ``out_dir/TrackIrregularity.fmu`` (FMI 2.0; ``_fmi3`` for 3.0), written atomically.

    Parameters
    ----------
    profile : path or TrackProfile, optional
        A measured profile (CSV of distance [m] and irregularity [m or mm], see
        :func:`~fmu_carbody.track.read_profile`) to put into ``resources/``: the FMU then plays
        it with ``track.spectrum = 0`` (its default), and still synthesises with 1..9.
    profile_units : {"m", "mm"}, optional
        Unit of the file's irregularity column (default: from its header, else m).
    platforms : sequence of str, optional
        Only these platform directories.

    Raises
    ------
    ValueError
        For a bad profile (naming the file, the line and the rule), FMI version or platform.
    """
    spec = _track_spec(profile, profile_units)
    return package.build(spec, out_dir, fmi_version, platform_names=platforms)


def _track_spec(profile, units):
    args = _spec_args(profile, units)
    if not args:
        return _track.TRACK
    spec = _track.track_spec(args["profile"], args["label"])
    return dataclasses.replace(spec, resources={**spec.resources, **args["extra"]})


def ensure_track_fmu(
    fmi_version: int = 2,
    cache_root: str | os.PathLike | None = None,
    *,
    profile: str | os.PathLike | TrackProfile | None = None,
    profile_units: str | None = None,
) -> Path:
    """A cached TrackIrregularity FMU (keyed by a digest that includes the profile)."""
    spec = _track_spec(profile, profile_units)
    return package.ensure(spec, fmi_version, None if cache_root is None else Path(cache_root))


def track_parameters(
    params: VehicleParameters | None = None,
    speed_kmh: float = 200.0,
    duration_s: float = 60.0,
    step_s: float = 1e-3,
    track: str | TrackProfile = "german_high",
    seed: int = 0,
    *,
    max_frequency_hz: float = DEFAULT_MAX_FREQUENCY_HZ,
    transient_s: float | None = None,
) -> dict[str, float | int]:
    """TrackIrregularity parameter values for the track of
    :func:`~fmu_carbody.cosim.host.simulate` with these arguments.

    A spectrum name gives the periodic random realisation of
    :func:`~fmu_carbody.cosim.host.run_profile` (period L_p = V (T − t_d)); a
    :class:`~fmu_carbody.track.TrackProfile` (or ``"measured"``) gives ``track.spectrum = 0``,
    the measured profile of a profile build.

    Raises
    ------
    ValueError
        Naming a bad speed, duration, step, spectrum or seed, or a run whose comfort window is
        empty (no period).
    """
    params = VehicleParameters() if params is None else params
    check_speed_kmh(speed_kmh)
    values: dict[str, float | int] = {
        "vehicle.speed": float(speed_kmh),
        "bogie.half_spacing": float(params.bogie_half_spacing),
        "bogie.half_wheelbase": float(params.half_wheelbase),
        "track.step": float(step_s),
        "track.max_frequency": float(max_frequency_hz),
    }
    if isinstance(track, TrackProfile) or track == "measured":
        values["track.spectrum"] = _track.MEASURED_CODE
        return values
    name = get_spectrum(track).name
    if name not in _track.SPECTRUM_CODES:
        raise ValueError(
            f"track = {track!r}: the track FMU synthesises the registered spectra "
            f"{', '.join(_track.SPECTRUM_CODES)}"
        )
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed <= 2**31 - 1:
        raise ValueError(f"seed = {seed!r}: the FMU's track.seed is an integer in 0..2^31 - 1")
    period = profile_period(params, speed_kmh, duration_s, step_s, transient_s=transient_s)
    if period is None:
        raise ValueError(
            f"duration_s = {duration_s!r}: no comfort window after the transient, so no period "
            "for the periodic track"
        )
    values.update(
        {"track.spectrum": _track.SPECTRUM_CODES[name], "track.seed": seed, "track.period": period}
    )
    return values


def skyhook_parameters(controller: Skyhook) -> dict[str, float]:
    """SkyhookController parameter values of a :class:`~fmu_carbody.cosim.control.Skyhook`."""
    if not isinstance(controller, Skyhook):
        raise ValueError(f"controller = {controller!r}: the native controller FMU is a Skyhook")
    return {"skyhook.gain": float(controller.gain), "skyhook.force_limit": controller.force_limit}


def carbody_parameters(
    params: VehicleParameters | None = None, sensors: Sequence[float] | None = None
) -> dict[str, float | int]:
    """CarbodyVertical parameter values of a vehicle and of sensor positions in metres
    (default 0, L/2, L), given to the FMU as ``sensor.fraction[i]`` = x_i / L. For a vehicle
    with a carbody description, the values of its carbody build: the description's own
    parameters (:data:`~fmu_carbody.fmu.native.carbody.CARBODY_FIXED`) are calculated there,
    not set (docs/design.md §7.1).

    Raises
    ------
    ValueError
        For a carbody beyond the native FMU's limits, or sensors outside the carbody.
    """
    params = VehicleParameters() if params is None else params
    real, integer = fmu_parameter_values(params)
    fractions, _ = sensor_fraction_values(sensors, params.carbody_length)
    return {**real, **integer, **fractions}


def read_profile_resource(csv_bytes: bytes, source: str) -> TrackProfile:
    """The TrackProfile of a profile build's ``resources/profile.csv``."""
    import tempfile

    with tempfile.TemporaryDirectory(prefix="fmu_carbody_profile_") as tmp:
        path = Path(tmp) / PROFILE_CSV
        path.write_bytes(csv_bytes)
        p = read_profile(path, units="m")
    return TrackProfile(p.distance, p.elevation, source=source, last_line=p.last_line)
