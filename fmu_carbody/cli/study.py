"""``fmu-carbody study``: run a parameter study (TOML) on Dask, or plot one
(``study plot DIR``)."""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
from pathlib import Path

from .options import add_carbody_option, add_progress_options, progress

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``study`` command to ``subparsers``."""
    p = subparsers.add_parser(
        "study",
        help="run a parameter study (TOML) on Dask, or plot one: study plot DIR",
        description="Run a study: fmu-carbody study SPEC.toml --out DIR [--scheduler ADDRESS] "
        "[--workers N]. Plot one: fmu-carbody study plot DIR.",
    )
    p.add_argument("spec", metavar="SPEC.toml|plot", help="study specification, or 'plot'")
    p.add_argument("folder", nargs="?", metavar="DIR", help="results folder (with 'plot')")
    p.add_argument("--out", metavar="DIR", help="results folder (rerun into it to resume)")
    add_carbody_option(p, "; replaces the spec's [base] carbody")
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="a running Dask scheduler, e.g. tcp://10.0.0.5:8786, or 'serial' (this process); "
        "default: a new local cluster",
    )
    p.add_argument(
        "--workers", type=int, help="worker processes of the local cluster (default: one per core)"
    )
    p.add_argument(
        "--retry-failed",
        action="store_true",
        help="evaluate again the points that failed in an earlier run into --out (default: a "
        "rerun keeps their recorded errors)",
    )
    add_progress_options(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """``study plot DIR``, or the study of ``SPEC.toml`` into ``--out``; exit status 0."""
    if args.spec == "plot":
        return _plot(args)
    _check_run_options(args)
    return _run_study(args)


def _plot(args: argparse.Namespace) -> int:
    from ..study import plot_study

    folder = args.folder or args.out
    if folder is None:
        raise ValueError("study plot: give the results folder, e.g. fmu-carbody study plot DIR")
    for option in ("scheduler", "workers", "retry_failed"):
        if getattr(args, option) not in (None, False):
            name = option.replace("_", "-")
            raise ValueError(f"--{name}: applies to running a study, not to plotting one")
    paths = plot_study(folder)
    names = ", ".join(p.name for p in paths)
    print(f"wrote {len(paths)} plots in {Path(folder).resolve()}: {names}")
    return 0


def _check_run_options(args: argparse.Namespace) -> None:
    if args.folder is not None:
        raise ValueError(
            f"{args.folder!r}: unexpected; run a study with fmu-carbody study SPEC.toml --out DIR"
        )
    if args.out is None:
        raise ValueError("study: --out DIR is required (the results folder)")
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers {args.workers}: need at least 1 worker process")
    if Path(args.out).exists() and not Path(args.out).is_dir():
        raise ValueError(f"--out {args.out}: exists and is not a directory")


def _run_study(args: argparse.Namespace) -> int:
    from ..study import load_spec, plot_study, run_study

    spec = load_spec(args.spec, carbody=args.carbody)  # every point checked first
    print(
        f"Study {spec.name!r}: {spec.kind}, {spec.design} design, {len(spec.points)} points, "
        f"{len(spec.positions)} positions, indices {', '.join(spec.indices)}",
        flush=True,
    )
    try:
        summary = run_study(
            spec,
            args.out,
            scheduler=args.scheduler,
            workers=args.workers,
            progress=progress(args),
            retry_failed=args.retry_failed,
        )
    except KeyboardInterrupt:
        with contextlib.suppress(OSError, ValueError):
            done = json.loads((Path(args.out) / "summary.json").read_text(encoding="utf-8"))
            print(
                f"{done['skipped'] + done['computed']} of {done['total']} points are complete "
                f"in {args.out}; rerun the same command to resume",
                file=sys.stderr,
            )
        raise
    print(summary.text())
    if summary.complete:
        paths = plot_study(args.out)
        print(f"plots: {', '.join(p.name for p in paths)}")
    return 0
