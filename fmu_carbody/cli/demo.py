"""``fmu-carbody demo``: the main job — the default vehicle at 200 km/h for 120 s over a
synthesised German high-speed track, co-simulated as an FMI 2.0 FMU, with its comfort table."""

from __future__ import annotations

import argparse
from pathlib import Path

from .options import add_fmu_options
from .runs import run_and_save

__all__ = ["DEMO", "add_parser", "run"]

#: Settings of ``fmu-carbody demo``.
DEMO = {
    "speed": 200.0,
    "duration": 120.0,
    "step": 1e-3,
    "params": None,
    "profile": None,
    "track": "german_high",
    "seed": 0,
    "controller": "none",
    "gain": None,
    "force_limit": None,
    "transient": None,
    "standard": "all",
    "band_segment": None,
    "profile_units": None,
}


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``demo`` command to ``subparsers``."""
    p = subparsers.add_parser(
        "demo", help="the main job: default vehicle, 200 km/h, 120 s, W_z table"
    )
    add_fmu_options(p)
    p.add_argument(
        "--out",
        metavar="DIR",
        default="results/demo",
        help="output folder (default: results/demo)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the :data:`DEMO` case and save it in ``--out``; exit status 0."""
    for name, value in DEMO.items():
        setattr(args, name, value)
    print(
        "fmu-carbody demo: the default vehicle (reconstructed parameters, docs/design.md §2.5) at "
        f"{args.speed:g} km/h for {args.duration:g} s over a synthesised German high-speed "
        f"track (high disturbance), co-simulated as an FMI 2.0 FMU ({_fmu_label(args)})."
    )
    return run_and_save(args, args.out)


def _fmu_label(args: argparse.Namespace) -> str:
    if args.fmu is not None:
        return Path(args.fmu).name
    return "native C" if args.backend == "native" else "pythonfmu"
