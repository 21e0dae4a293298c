"""``fmu-carbody carbody FILE``: a carbody file's modal table and its shape plot."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..atomic import check_writable
from .options import add_params_option, load_params, positions

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``carbody`` command to ``subparsers``."""
    p = subparsers.add_parser(
        "carbody", help="print a carbody file's modal table and plot its shapes (TOML or UFF)"
    )
    p.add_argument("file", metavar="FILE", help="carbody TOML file or UFF file")
    add_params_option(p, "; its l_b places the suspension of a bare UFF file")
    p.add_argument("--sensors", type=positions, help="positions for the table (m), default 0,L/2,L")
    p.add_argument("--plot", metavar="FILE", help="shape plot PNG (default: FILE.shapes.png)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Check the plot's path, load the carbody, print its modal table at the sensors and
    write the plot; exit status 0."""
    from ..carbody import load_carbody, modal_table, plot_shapes

    params = load_params(args.params)
    out = Path(args.plot) if args.plot else Path(f"{args.file}.shapes.png")
    check_writable(out)  # before the work, naming the plot's path
    cb = load_carbody(args.file, params)  # a bad file fails here: nothing is written
    L = cb.length
    sensors = args.sensors if args.sensors is not None else [0.0, L / 2, L]
    for x in sensors:
        if not 0.0 <= x <= L:
            raise ValueError(f"--sensors: x = {x:g} m lies outside the carbody, 0 ≤ x ≤ {L:g} m")
    print(modal_table(cb, sensors))
    print(f"plot: {plot_shapes(cb, out)}")
    return 0
