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
