"""``fmu-carbody weightings``: every comfort weighting's definition and source."""

from __future__ import annotations

import argparse

from ..atomic import check_writable

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``weightings`` command to ``subparsers``."""
    p = subparsers.add_parser(
        "weightings", help="print every comfort weighting's definition and source"
    )
    p.add_argument("--plot", metavar="FILE", help="also plot their gains 0.1-100 Hz to this PNG")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Print each weighting's definition, and plot their gains with ``--plot``; exit status 0."""
    from ..analysis.weightings import plot_weightings, weighting, weighting_names

    if args.plot:
        check_writable(args.plot)  # before printing, naming the plot's path
    for name in weighting_names():
        print(weighting(name).definition())
        print()
    if args.plot:
        out = plot_weightings(args.plot)
        print(f"Gains plotted in {out.resolve()}")
    return 0
