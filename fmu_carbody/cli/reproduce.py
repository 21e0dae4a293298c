"""``fmu-carbody reproduce``: regenerate the paper's figures and REPORT.md, optionally with
the robustness samples on the study engine's Dask cluster."""

from __future__ import annotations

import argparse

from .options import add_params_option, add_progress_options, load_params, progress

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``reproduce`` command to ``subparsers``."""
    p = subparsers.add_parser("reproduce", help="regenerate the paper's figures and REPORT.md")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    add_params_option(p)
    p.add_argument("--quick", action="store_true", help="coarse grids (pipeline check only)")
    p.add_argument(
        "--robustness",
        type=int,
        default=0,
        metavar="N",
        help="also sample N vehicles around this one and report how often each finding holds "
        "(resumes an interrupted run in the same --out)",
    )
    p.add_argument(
        "--spread",
        type=float,
        help="relative half-width of the uniform scatter of m_b, I_b, m_t, k_s, c_s, k_p, c_p "
        "with --robustness (default: 0.05, i.e. ±5 %%)",
    )
    p.add_argument("--seed", type=int, help="seed of the --robustness samples (default: 0)")
    p.add_argument(
        "--scheduler",
        metavar="ADDRESS",
        help="where --robustness evaluates its samples: a running Dask scheduler, e.g. "
        "tcp://10.0.0.5:8786, or 'serial' (this process); default: a new local cluster",
    )
    p.add_argument(
        "--workers",
        type=int,
        help="worker processes of the local cluster for --robustness (default: one per core)",
    )
    add_progress_options(p)
    p.set_defaults(func=run)


def _check_robustness_options(args: argparse.Namespace) -> None:
    from ..study import SERIAL

    if not args.robustness:
        for option, value in (
            ("--spread", args.spread),
            ("--seed", args.seed),
            ("--scheduler", args.scheduler),
            ("--workers", args.workers),
        ):
            if value is not None:
                shown = value if isinstance(value, str) else f"{value:g}"
                raise ValueError(
                    f"{option} {shown}: sets the robustness samples; give it with "
                    "--robustness N (N ≥ 1 vehicles)"
                )
    if args.workers is not None and args.workers < 1:
        raise ValueError(f"--workers {args.workers}: must be an integer ≥ 1")
    if args.scheduler == SERIAL and args.workers is not None:
        raise ValueError(
            f"--workers {args.workers}: sets a local cluster; --scheduler serial has none"
        )


def run(args: argparse.Namespace) -> int:
    """Check the options, then :func:`fmu_carbody.paper.reproduce.reproduce`; exit status 0."""
    from ..paper.reproduce import reproduce
    from ..paper.robustness import DEFAULT_SPREAD, check_settings
    from ..study import SERIAL, cluster_client

    _check_robustness_options(args)
    options = dict(
        label=args.params,
        quick=args.quick,
        progress=progress(args),
        robustness=args.robustness,
        spread=DEFAULT_SPREAD if args.spread is None else args.spread,
        seed=0 if args.seed is None else args.seed,
    )
    params = load_params(args.params)
    if not args.robustness or args.scheduler == SERIAL:
        report = reproduce(args.out, params, **options)
    else:  # the samples on the study engine's Dask cluster (docs/design.md §5.8, §8.3)
        # bad settings are refused before a cluster starts
        check_settings(args.robustness, options["spread"], options["seed"], n_name="robustness")
        with cluster_client(args.scheduler, args.workers) as client:
            report = reproduce(args.out, params, executor=client.get_executor(), **options)
    extra = ", robustness.png and robustness.csv" if args.robustness else ""
    print(f"wrote figures, CSV data{extra} and {report}")
    return 0
