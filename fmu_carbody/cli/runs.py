"""The co-simulation run that ``demo`` and ``simulate`` share: check every input, run the
host, print the comfort table(s) and save the results."""

from __future__ import annotations

import argparse
import contextlib
from pathlib import Path

from .options import (
    check_band_segment,
    check_controller_options,
    load_params,
    progress,
    skyhook_controller,
    with_carbody,
)

__all__ = ["LOOP_LABELS", "report_and_save", "run_and_save", "saved_in"]

#: What ``Loop:`` says about each loop of the host (docs/design.md §7.7).
LOOP_LABELS = {"native": "in C, the FMU's binary called directly", "python": "through fmpy"}


def _checked_case(args: argparse.Namespace):
    """The run's vehicle, track, controller and band segment, every input checked before
    the FMU is prepared."""
    from ..analysis.comfort import BAND_SEGMENT_S
    from ..cosim.host import check_fmu, check_run, min_comfort_duration
    from ..track import read_profile
    from ..track.synthesis import check_seed

    params = with_carbody(load_params(args.params), getattr(args, "carbody", None))
    check_run(params, args.speed, args.duration, args.step)
    if getattr(args, "seed", None) is not None:
        check_seed(args.seed)
    shortest = min_comfort_duration(params, getattr(args, "transient", None))
    if not args.duration >= shortest:
        raise ValueError(
            f"--duration {args.duration:g}: must be at least {shortest:.1f} s (the discarded "
            "start-up transient plus 2 s of record to rate)"
        )
    segment = BAND_SEGMENT_S if args.band_segment is None else args.band_segment
    check_band_segment(segment)
    track = args.track
    if args.profile:
        track = read_profile(args.profile, units=args.profile_units)
        check_run(params, args.speed, args.duration, args.step, track)  # long enough?
    check_controller_options(args)
    controller = skyhook_controller(args) if args.controller == "skyhook" else None
    if args.fmu is not None:
        check_fmu(args.fmu)
    return params, track, controller, segment


def run_and_save(args: argparse.Namespace, out: str) -> int:
    """Check every input and the output folder, then run the host
    (:func:`fmu_carbody.cosim.host.simulate`), print the comfort table and save the results.

    Parameters
    ----------
    args : argparse.Namespace
        The options of ``simulate`` (or ``demo``'s settings).
    out : str
        The output folder; removed again if this call created it and the run fails.

    Returns
    -------
    int
        The exit status, 0.
    """
    from ..cosim.host import simulate
    from ..cosim.results import prepare_output_dir

    # Everything that can be wrong with the input fails here, before the FMU is prepared.
    params, track, controller, segment = _checked_case(args)
    existed = Path(out).exists()
    folder = prepare_output_dir(out)
    try:
        if args.fmu is None:
            from ..fmu import ensure_fmu

            print(
                f"Preparing the vehicle FMU ({args.backend}; prebuilt in the wheel, "
                "or built once, then cached) ...",
                flush=True,
            )
            args.fmu = ensure_fmu(backend=args.backend, carbody=params.carbody)
        print(f"FMU: {args.fmu}", flush=True)
        result = simulate(
            fmu_path=args.fmu,
            params=params,
            speed_kmh=args.speed,
            duration_s=args.duration,
            step_s=args.step,
            track=track,
            seed=args.seed,
            controller=controller,
            progress=progress(args),
            transient_s=getattr(args, "transient", None),
            loop=args.loop,
        )
        print(f"Loop: {result.loop} ({LOOP_LABELS[result.loop]})", flush=True)
        paths = report_and_save(result, args, segment, folder)
    except BaseException:
        if not existed:  # leave no empty folder behind a failed or interrupted run
            with contextlib.suppress(OSError):
                folder.rmdir()
        raise
    print(saved_in(folder, paths))
    return 0


def report_and_save(result, args: argparse.Namespace, segment_s: float, folder: Path) -> dict:
    """Print the comfort table(s) of ``--standard`` and save the results in ``folder``.

    Returns
    -------
    dict
        What :meth:`~fmu_carbody.cosim.results.SimulationResult.save` wrote, by kind.
    """
    from ..cosim.results import format_comfort_table, format_standards_table

    if args.standard in ("sperling", "all"):
        print(format_comfort_table(result, segment_s))
    if args.standard != "sperling":
        print()
        print(format_standards_table(result, args.standard))
    return result.save(folder)


def saved_in(folder: Path, paths: dict) -> str:
    """The closing line of a run: the folder and the files saved in it."""
    return f"\nResults saved in {folder.resolve()}: {', '.join(p.name for p in paths.values())}"
