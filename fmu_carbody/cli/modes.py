"""``fmu-carbody modes``: the modal table and model summary of a vehicle."""

from __future__ import annotations

import argparse

from ..model.vehicle import VerticalVehicle
from .options import add_carbody_option, add_params_option, load_params, with_carbody

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``modes`` command to ``subparsers``."""
    p = subparsers.add_parser("modes", help="print the modal table and model summary of a vehicle")
    add_params_option(p)
    add_carbody_option(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print the vehicle's source and its :meth:`VerticalVehicle.summary`; exit status 0."""
    vehicle = VerticalVehicle(with_carbody(load_params(args.params), args.carbody))
    source = args.params or "built-in reconstructed defaults (docs/design.md §2.5)"
    print(f"Vehicle parameters: {source}" + (f", carbody {args.carbody}" if args.carbody else ""))
    print(vehicle.summary())
    return 0
