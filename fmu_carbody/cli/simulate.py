"""``fmu-carbody simulate``: co-simulate the FMU over a track and rate the ride, or run an
SSP package of ``fmu-carbody system`` in this host (``--system``)."""

from __future__ import annotations

import argparse
import contextlib
from pathlib import Path

from .demo import DEMO
from .options import (
    add_band_segment_option,
    add_carbody_option,
    add_case_options,
    add_controller_options,
    add_fmu_options,
    add_standard_option,
    check_band_segment,
    progress,
)
from .runs import LOOP_LABELS, report_and_save, run_and_save, saved_in

__all__ = ["SYSTEM_SETS", "add_parser", "run"]

#: simulate options that an SSP package sets itself (``--system``), with their defaults.
SYSTEM_SETS = {
    **{k: v for k, v in DEMO.items() if k not in ("standard", "band_segment")},
    "fmu": None,
    "carbody": None,  # the package's carbody FMU carries its carbody (docs/design.md §9.3)
}


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``simulate`` command to ``subparsers``."""
    p = subparsers.add_parser("simulate", help="co-simulate the FMU over a track and rate the ride")
    add_fmu_options(p)
    add_case_options(
        p,
        duration_s=120.0,
        duration_help="simulated time",
        profile_help="measured profile CSV (distance, irregularity; units from the header or "
        "--profile-units)",
        transient_help="start-up transient discarded before the comfort window [s] (default: "
        "five time constants of the slowest mode the track excites, at most 30 s)",
    )
    add_controller_options(
        p, "none", "active suspension controller (default: none, passive)", "with --controller "
    )
    add_standard_option(p, "sperling")
    add_band_segment_option(p)
    p.add_argument("--out", metavar="DIR", required=True, help="output folder")
    p.add_argument(
        "--system",
        metavar="PACKAGE.ssp",
        help="run an SSP package of fmu-carbody system in this host (its vehicle, track, run "
        "and controller; the controller acts with the one-step delay of a fixed-step master)",
    )
    p.add_argument(
        "--trust-controller",
        action="store_true",
        help="with --system: run a package's Python controller (it travels pickled; unpickling "
        "runs its code with your rights, so only for packages you trust)",
    )
    add_carbody_option(
        p,
        "; runs the native FMU built with it (built once, then cached; "
        "with --fmu, that FMU must carry it: fmu-carbody build --carbody FILE)",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """The run of the options, or of ``--system PACKAGE.ssp``; exit status 0."""
    if args.system is not None:
        return _simulate_system(args)
    if args.trust_controller:
        raise ValueError(
            "--trust-controller: applies to running a package (simulate --system PACKAGE.ssp)"
        )
    return run_and_save(args, args.out)


def _simulate_system(args: argparse.Namespace) -> int:
    """``fmu-carbody simulate --system PACKAGE.ssp``: the package's run in the project's host."""
    from ..analysis.comfort import BAND_SEGMENT_S
    from ..cosim.results import prepare_output_dir
    from ..system.run import simulate_system
    from ..system.ssp import read_ssp

    given = [f"--{k.replace('_', '-')}" for k, v in SYSTEM_SETS.items() if getattr(args, k) != v]
    if given:
        raise ValueError(
            f"{', '.join(given)}: the package {args.system} sets the vehicle, track, run and "
            "controller itself (edit its SSV files, or write another with fmu-carbody system)"
        )
    segment = BAND_SEGMENT_S if args.band_segment is None else args.band_segment
    check_band_segment(segment)
    # The package's structure, files and run values fail here, naming the entry, before the
    # output folder or the run; so does a pickled controller without --trust-controller
    # (docs/design.md §9.3).
    info = read_ssp(args.system)
    info.check_trusted(args.trust_controller)
    existed = Path(args.out).exists()
    folder = prepare_output_dir(args.out)
    law = "passive" if info.controller is None else f"{info.controller!r}, one-step delay"
    print(f"System: {args.system} ({law})", flush=True)
    try:
        result = simulate_system(
            args.system,
            progress=progress(args),
            trust_python_controller=args.trust_controller,
            loop=args.loop,
        )
        print(f"Loop: {result.loop} ({LOOP_LABELS[result.loop]})", flush=True)
        paths = report_and_save(result, args, segment, folder)
    except BaseException:
        if not existed:
            with contextlib.suppress(OSError):
                folder.rmdir()
        raise
    print(saved_in(folder, paths))
    return 0
