"""``fmu-carbody build`` (and ``build_fmu.py``): build an FMU — the CarbodyVertical FMU
(native FMI 2.0 or 3.0, or pythonfmu), or the FMI system's track, skyhook and linear
controller FMUs."""

from __future__ import annotations

import argparse

from .options import (
    PARAMS_HELP,
    add_backend_option,
    add_carbody_option,
    load_params,
    with_carbody,
)

__all__ = ["HELP", "add_options", "add_parser", "run"]

HELP = (
    "build the CarbodyVertical co-simulation FMU: DIR/CarbodyVertical.fmu (native, FMI 2.0, the "
    "default), DIR/CarbodyVertical_fmi3.fmu (--fmi 3) or DIR/CarbodyVertical_pythonfmu.fmu "
    "(--backend python); with --model track or skyhook the system's TrackIrregularity.fmu or "
    "SkyhookController.fmu, with --model controller --design ctrl.json the LinearController.fmu "
    "of a designed controller"
)
#: The parser's description: :data:`HELP` as a sentence.
DESCRIPTION = f"{HELP[0].upper()}{HELP[1:]}."


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``build`` command to ``subparsers``."""
    add_options(subparsers.add_parser("build", help=HELP, description=DESCRIPTION))


def add_options(p: argparse.ArgumentParser) -> None:
    """The options of ``build`` on ``p``: the command's parser, or ``build_fmu.py``'s."""
    p.add_argument("--out", metavar="DIR", default="dist", help="output directory (default: dist)")
    add_backend_option(p, "build")
    p.add_argument(
        "--fmi",
        type=int,
        choices=(2, 3),
        default=2,
        help="FMI version: 2 (default) or 3 (native only, file CarbodyVertical_fmi3.fmu)",
    )
    p.add_argument(
        "--model",
        choices=("carbody", "track", "skyhook", "controller"),
        default="carbody",
        help="which FMU: carbody (CarbodyVertical, the default), track (TrackIrregularity), "
        "skyhook (SkyhookController) or controller (LinearController of --design)",
    )
    p.add_argument(
        "--design",
        metavar="ctrl.json",
        help="with --model controller: the controller file (fmu-carbody control design) whose "
        "discrete realisation the LinearController FMU runs",
    )
    add_carbody_option(
        p, "; with the native backend, the FMU carries it in resources/ (docs/design.md §7.1)"
    )
    p.add_argument(
        "--params",
        metavar="NAME_OR_FILE",
        help="with --carbody FILE.uff: the vehicle whose l_b places a bare UFF file's "
        "suspension (" + PARAMS_HELP + ")",
    )
    p.add_argument(
        "--profile",
        metavar="FILE",
        help="with --model track: a measured profile CSV (distance, irregularity) to put into "
        "the FMU's resources/; it plays it with track.spectrum = 0",
    )
    p.add_argument(
        "--profile-units",
        choices=("m", "mm"),
        help="unit of the profile's irregularity column (default: from its header, else m)",
    )
    p.set_defaults(func=run, command="build")


def run(args: argparse.Namespace) -> int:
    """Check the options and build the FMU of ``--model``; exit status 0."""
    from ..fmu import build_fmu

    model = getattr(args, "model", "carbody")
    if args.carbody is not None and model != "carbody":
        raise ValueError(f"--carbody {args.carbody}: belongs to --model carbody, not {model}")
    if args.design is not None and model != "controller":
        raise ValueError(
            f"--design {args.design}: the controller file of --model controller (the model is "
            f"{model!r})"
        )
    if model != "carbody" or args.profile is not None:
        return _build_system_fmu(args, model)
    if args.backend == "python" and args.fmi != 2:
        raise ValueError(
            f"--fmi {args.fmi}: the python backend (pythonfmu) builds FMI 2.0 only; FMI 3.0 is "
            "the native backend's (--backend native, the default)"
        )
    carbody = None
    if args.carbody is not None:
        carbody = with_carbody(load_params(args.params), args.carbody).carbody
    path = build_fmu(args.out, backend=args.backend, fmi_version=args.fmi, carbody=carbody)
    print(f"wrote {path}" + (f" (carbody {carbody.name!r})" if carbody else ""))
    return 0


def _build_system_fmu(args: argparse.Namespace, model: str) -> int:
    """``fmu-carbody build --model track|skyhook|controller``: the FMUs of the FMI system
    (native)."""
    from ..system import build_linear_fmu, build_skyhook_fmu, build_track_fmu

    if args.backend != "native":
        raise ValueError(
            f"--backend {args.backend}: the {model} FMU is native only (the python backend "
            "builds the CarbodyVertical reference FMU)"
        )
    if model != "track" and (args.profile is not None or args.profile_units is not None):
        raise ValueError(
            f"--profile: puts a measured profile into the track FMU; give it with --model "
            f"track (the model is {model!r})"
        )
    if model == "track":
        path = build_track_fmu(
            args.out, args.fmi, profile=args.profile, profile_units=args.profile_units
        )
    elif model == "controller":
        if args.design is None:
            raise ValueError(
                "--model controller: needs --design ctrl.json (fmu-carbody control design)"
            )
        path = build_linear_fmu(args.design, args.out, args.fmi)
    else:
        path = build_skyhook_fmu(args.out, args.fmi)
    print(f"wrote {path}")
    return 0
