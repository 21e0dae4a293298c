"""The options several commands share, and the checks and loaders of their values.

One place for ``--params``, ``--carbody``, ``--speed`` and the rest of a run's case, the
controller, the FMU, the comfort standard and the progress bar: a command adds them with the
``add_*`` functions here and reads them with the loaders here.
"""

from __future__ import annotations

import argparse
import sys

from ..model.parameters import VehicleParameters

__all__ = [
    "CARBODY_HELP",
    "PARAMS_HELP",
    "SKYHOOK",
    "add_backend_option",
    "add_band_segment_option",
    "add_carbody_option",
    "add_case_options",
    "add_controller_options",
    "add_fmu_options",
    "add_params_option",
    "add_progress_options",
    "add_spectrum_option",
    "add_speed_option",
    "add_standard_option",
    "check_band_segment",
    "check_controller_options",
    "load_params",
    "positions",
    "progress",
    "skyhook_controller",
    "with_carbody",
]

PARAMS_HELP = (
    "vehicle: a named set ("
    + ", ".join(VehicleParameters.names())
    + ") or a parameter TOML file (default: the reconstructed defaults)"
)
CARBODY_HELP = "carbody description: a carbody TOML file or a UFF file (default: the uniform beam)"
#: Defaults of ``--gain`` and ``--force-limit`` with ``--controller skyhook``.
SKYHOOK = {"gain": 40e3, "force_limit": 10e3}


def load_params(spec: str | None) -> VehicleParameters:
    """``--params NAME_OR_FILE``: a named vehicle or a TOML file (VehicleParameters.load).

    Parameters
    ----------
    spec : str or None
        A vehicle name or a TOML file; None for the reconstructed defaults.

    Returns
    -------
    VehicleParameters
        The vehicle. Values outside the range of railway vehicles (a unit slip) are reported
        on stderr, not refused.
    """
    params = VehicleParameters() if spec is None else VehicleParameters.load(spec)
    for message in params.implausible():
        print(f"fmu-carbody: warning: {spec}: {message}", file=sys.stderr)
    return params


def with_carbody(params: VehicleParameters, path: str | None) -> VehicleParameters:
    """``--carbody FILE``: the vehicle with the carbody of a TOML or UFF file
    (docs/design.md §2.11); without it, the uniform beam."""
    if path is None:
        return params
    from ..carbody import load_carbody

    return params.with_carbody(load_carbody(path, params))


def positions(text: str) -> list[float]:
    """argparse type of a comma-separated list of carbody positions [m]."""
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"positions = {text!r}: need comma-separated numbers in metres, e.g. 0,12.25"
        ) from None


def add_speed_option(
    p: argparse.ArgumentParser,
    default: float | None = 200.0,
    help: str = "running speed [km/h] (default: 200)",
) -> None:
    """``--speed`` [km/h]; required when ``default`` is None. Its value is checked where it is
    used (``speed_kmh``), with the error naming it."""
    if default is None:
        p.add_argument("--speed", type=float, required=True, help=help)
    else:
        p.add_argument("--speed", type=float, default=default, help=help)


def add_params_option(p: argparse.ArgumentParser, extra: str = "") -> None:
    """``--params NAME_OR_FILE``; read it with :func:`load_params`."""
    p.add_argument("--params", metavar="NAME_OR_FILE", help=PARAMS_HELP + extra)


def add_carbody_option(p: argparse.ArgumentParser, extra: str = "") -> None:
    """``--carbody FILE``; read it with :func:`with_carbody`."""
    p.add_argument("--carbody", metavar="FILE", help=CARBODY_HELP + extra)


def add_spectrum_option(p, help: str | None = None) -> None:
    """``--track SPECTRUM``: a standard track spectrum, german_high by default."""
    from ..track import spectrum_names

    p.add_argument("--track", choices=spectrum_names(), default="german_high", help=help)


def add_progress_options(p: argparse.ArgumentParser) -> None:
    """``--progress`` / ``--no-progress``; read them with :func:`progress`."""
    group = p.add_mutually_exclusive_group()
    group.add_argument(
        "--progress",
        action="store_const",
        const=True,
        help="show a progress bar on stderr even when it is not a terminal",
    )
    group.add_argument(
        "--no-progress",
        dest="progress",
        action="store_const",
        const=False,
        help="do not show a progress bar (default: shown on a terminal only)",
    )


def progress(args: argparse.Namespace) -> bool:
    """--progress / --no-progress, else a bar only on a terminal (no ``\\r`` frames in logs)."""
    return sys.stderr.isatty() if args.progress is None else args.progress


def add_backend_option(p, what: str) -> None:
    """``--backend native|python``: which FMU to ``what`` (build or run)."""
    p.add_argument(
        "--backend",
        choices=("native", "python"),
        default="native",
        help=f"FMU to {what}: native (compiled C, no Python needed, every platform, fastest; the "
        "default) or python (the pythonfmu reference FMU, needs Python with numpy and scipy "
        "where it runs)",
    )


def add_fmu_options(p: argparse.ArgumentParser) -> None:
    """The FMU a run co-simulates and how: ``--fmu`` or ``--backend``, the progress bar,
    ``--loop`` (``simulate`` and ``demo``)."""
    fmu = p.add_mutually_exclusive_group()
    fmu.add_argument(
        "--fmu",
        metavar="FILE",
        help="FMI 2.0 CarbodyVertical FMU to run, native or pythonfmu (default: build or reuse "
        "this package's, see --backend)",
    )
    add_backend_option(fmu, "run")
    add_progress_options(p)
    p.add_argument(
        "--loop",
        choices=("native", "python"),
        default=None,
        help="co-simulation loop: native (in C, no Python per step: a native FMU, passive) or "
        "python (fmpy; any FMU and controller); default: native where it can run",
    )


def add_standard_option(p: argparse.ArgumentParser, default: str) -> None:
    """``--standard``: the comfort standard(s) a command reports."""
    p.add_argument(
        "--standard",
        choices=("sperling", "iso2631", "en12299", "all"),
        default=default,
        help="comfort standard(s) to report: Sperling W_z, ISO 2631-1 a_w/VDV/MTVV (Wb), "
        f"EN 12299 N_MV/Cc (vertical) or all (default: {default})",
    )


def add_band_segment_option(p: argparse.ArgumentParser) -> None:
    """``--band-segment``; check it with :func:`check_band_segment`."""
    p.add_argument(
        "--band-segment",
        type=float,
        metavar="SECONDS",
        help="segment length of the GB 5599 band method [s] (default: 5; at least 2)",
    )


def check_band_segment(segment_s: float) -> None:
    """Refuse a band-method segment [s] shorter than the comfort module's minimum."""
    from ..analysis.comfort import MIN_DURATION

    if not (segment_s >= MIN_DURATION and segment_s < float("inf")):
        raise ValueError(
            f"--band-segment {segment_s:g}: band-method segments must be finite and at least "
            f"{MIN_DURATION:g} s long (line spacing ≤ 0.5 Hz)"
        )


def add_case_options(
    p: argparse.ArgumentParser,
    *,
    duration_s: float,
    duration_help: str,
    profile_help: str,
    transient_help: str,
) -> None:
    """The run's vehicle, speed, duration, step and track (``simulate`` and ``system``)."""
    add_speed_option(p)
    p.add_argument(
        "--duration",
        type=float,
        default=duration_s,
        help=f"{duration_help} [s] (default: {duration_s:g})",
    )
    p.add_argument(
        "--step", type=float, default=1e-3, help="communication step [s] (default: 0.001)"
    )
    add_params_option(p)
    src = p.add_mutually_exclusive_group()
    add_spectrum_option(src, "track spectrum (default: german_high)")
    src.add_argument("--profile", metavar="FILE", help=profile_help)
    p.add_argument(
        "--profile-units",
        choices=("m", "mm"),
        help="unit of the profile's irregularity column (default: from its header, else m)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the synthesised track (default: 0)")
    p.add_argument("--transient", type=float, metavar="SECONDS", help=transient_help)


def add_controller_options(
    p: argparse.ArgumentParser,
    default: str,
    help_text: str,
    with_skyhook: str,
    *,
    python: bool = False,
) -> None:
    """``--controller`` and the skyhook's ``--gain`` and ``--force-limit``."""
    p.add_argument(
        "--controller",
        choices=None if python else ("none", "skyhook"),
        default=default,
        metavar="{none,skyhook,MODULE:ATTRIBUTE}" if python else None,
        help=help_text,
    )
    p.add_argument(
        "--gain",
        type=float,
        help=f"skyhook gain c_sky [N s/m] ({with_skyhook}default {SKYHOOK['gain']:g})",
    )
    p.add_argument(
        "--force-limit",
        type=float,
        help=f"skyhook actuator force limit [N] ({with_skyhook}default {SKYHOOK['force_limit']:g})",
    )


def check_controller_options(args: argparse.Namespace) -> None:
    """Refuse ``--gain`` and ``--force-limit`` without ``--controller skyhook``."""
    if args.controller == "skyhook":
        return
    for option, value in (("--gain", args.gain), ("--force-limit", args.force_limit)):
        if value is not None:
            raise ValueError(
                f"{option} {value:g}: sets the skyhook controller; give it with "
                f"--controller skyhook (the controller is {args.controller!r})"
            )


def skyhook_controller(args: argparse.Namespace):
    """The :class:`~fmu_carbody.cosim.control.Skyhook` of ``--gain`` and ``--force-limit``
    (their defaults in :data:`SKYHOOK`)."""
    from ..cosim.control import Skyhook

    return Skyhook(
        SKYHOOK["gain"] if args.gain is None else args.gain,
        SKYHOOK["force_limit"] if args.force_limit is None else args.force_limit,
    )
