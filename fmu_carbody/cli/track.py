"""``fmu-carbody track FILE``: the PSD of a measured profile over the standard spectra, and
the nearest class."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..atomic import check_writable

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``track`` command to ``subparsers``."""
    p = subparsers.add_parser(
        "track", help="PSD of a measured profile over the standard spectra, nearest class"
    )
    p.add_argument("file", metavar="FILE", help="profile CSV (distance, irregularity)")
    p.add_argument(
        "--units", choices=("m", "mm"), help="irregularity unit (default: from the header, else m)"
    )
    p.add_argument(
        "--detrend",
        choices=("none", "mean", "linear"),
        default="linear",
        help="remove the mean or a straight line first (default: linear)",
    )
    p.add_argument(
        "--band",
        metavar="BAND",
        help="wavelength band: D1 (3-25 m), D2 (25-70 m), D3 (70-150 m) of EN 13848-1, or "
        "MIN,MAX in m (default: the whole profile)",
    )
    p.add_argument(
        "--plot", metavar="FILE", help="write the PSD plot to this PNG (default: FILE.psd.png)"
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Check the plot's path, assess the profile, print the assessment and plot it; exit
    status 0."""
    from ..track.assessment import assess_profile, format_assessment, plot_assessment
    from ..track.profile import read_profile, wavelength_band

    out = Path(args.plot) if args.plot else Path(f"{args.file}.psd.png")
    check_writable(out)  # before the work, naming the plot's path
    profile = read_profile(args.file, units=args.units)
    band = None if args.band is None else wavelength_band(args.band)
    result = assess_profile(profile, detrend=args.detrend, band=band)
    print(format_assessment(result))
    plot_assessment(result, out)
    print(f"\nPSD plot saved in {out.resolve()}")
    return 0
