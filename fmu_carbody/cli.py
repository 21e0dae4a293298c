"""Command-line interface: ``fmu-carbody <command>``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from .model import VerticalVehicle
from .parameters import VehicleParameters

__all__ = ["main"]


def _load_params(path: str | None) -> VehicleParameters:
    return VehicleParameters() if path is None else VehicleParameters.from_toml(path)


def _cmd_modes(args: argparse.Namespace) -> int:
    vehicle = VerticalVehicle(_load_params(args.params))
    source = args.params or "built-in reconstructed defaults (DESIGN.md §2.5)"
    print(f"Vehicle parameters: {source}")
    print(vehicle.summary())
    return 0


def _positions(text: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"positions = {text!r}: need comma-separated numbers in metres, e.g. 0,12.25"
        ) from None


def _cmd_ride(args: argparse.Namespace) -> int:
    from .ride import sperling_table

    print(
        sperling_table(
            _load_params(args.params), args.speed, args.positions, args.track, args.method
        )
    )
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .reproduce import reproduce

    report = reproduce(
        args.out, _load_params(args.params), quick=args.quick, progress=not args.no_progress
    )
    print(f"wrote figures, CSV data and {report}")
    return 0


def _cmd_build(args: argparse.Namespace) -> int:
    from .fmu import build_fmu

    path = build_fmu(args.out)
    print(f"wrote {path}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="fmu-carbody",
        description="Flexible-carbody vertical railway vehicle: modes, ride comfort, FMU.",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("modes", help="print the modal table and model summary of a vehicle")
    p.add_argument("--params", metavar="FILE", help="vehicle parameter TOML file")
    p.set_defaults(func=_cmd_modes)

    from .ride import METHODS
    from .track import spectrum_names

    p = sub.add_parser("ride", help="Sperling index W_z per carbody position, with ratings")
    p.add_argument("--speed", type=float, required=True, help="running speed (km/h)")
    p.add_argument("--params", metavar="FILE", help="vehicle parameter TOML file")
    p.add_argument("--track", default="german_high", choices=spectrum_names())
    p.add_argument("--method", default="frequency", choices=METHODS)
    p.add_argument(
        "--positions",
        type=_positions,
        default=[0.0, 3.5, 12.25, 21.0, 24.5],
        help="comma-separated positions from the leading end (m), default 0,3.5,12.25,21,24.5",
    )
    p.set_defaults(func=_cmd_ride)

    p = sub.add_parser("reproduce", help="regenerate the paper's figures and REPORT.md")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--params", metavar="FILE", help="vehicle parameter TOML file")
    p.add_argument("--quick", action="store_true", help="coarse grids (pipeline check only)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=_cmd_reproduce)

    p = sub.add_parser("build", help="build the CarbodyVertical.fmu co-simulation FMU")
    p.add_argument("--out", metavar="DIR", default="dist", help="output directory (default: dist)")
    p.set_defaults(func=_cmd_build)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except (ValueError, OSError) as exc:
        print(f"fmu-carbody {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
