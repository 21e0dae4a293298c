"""``fmu-carbody ride``: the Sperling index W_z per carbody position, with ratings (analytic,
no FMU)."""

from __future__ import annotations

import argparse

from .options import (
    add_carbody_option,
    add_params_option,
    add_spectrum_option,
    add_speed_option,
    add_standard_option,
    load_params,
    positions,
    with_carbody,
)

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``ride`` command to ``subparsers``."""
    from ..analysis.ride import METHODS

    p = subparsers.add_parser("ride", help="Sperling index W_z per carbody position, with ratings")
    add_speed_option(p, None, "running speed (km/h)")
    add_params_option(p)
    add_carbody_option(p)
    add_spectrum_option(p)
    p.add_argument("--method", default="frequency", choices=METHODS)
    p.add_argument(
        "--positions",
        type=positions,
        default=[0.0, 3.5, 12.25, 21.0, 24.5],
        help="comma-separated positions from the leading end (m), default 0,3.5,12.25,21,24.5",
    )
    add_standard_option(p, "sperling")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print :func:`fmu_carbody.analysis.ride.comfort_table`; exit status 0."""
    from ..analysis.ride import comfort_table

    print(
        comfort_table(
            with_carbody(load_params(args.params), args.carbody),
            args.speed,
            args.positions,
            args.track,
            args.method,
            args.standard,
        )
    )
    return 0
