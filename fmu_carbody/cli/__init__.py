"""Command-line interface: ``fmu-carbody <command>``.

One module per command (``modes``, ``carbody``, ``simulate``, ``system``, ``demo``,
``build``, ``control``, ``ride``, ``track``, ``weightings``, ``study``, ``reproduce``), each
with its ``add_parser(subparsers)`` and its ``run(args)``; the options several commands share
are in :mod:`fmu_carbody.cli.options`. Here: the parser, and the exit status of every command
(0 done, 2 a clear one-line error, 130 interrupted).
"""

from __future__ import annotations

import argparse
import sys
import zipfile
from collections.abc import Sequence

from .. import __version__
from ..model.parameters import PLAUSIBLE_MAX_SPEED_KMH
from . import (
    build,
    carbody,
    control,
    demo,
    modes,
    reproduce,
    ride,
    simulate,
    study,
    system,
    track,
    weightings,
)

__all__ = ["COMMANDS", "build_main", "build_parser", "main", "run"]

#: The command modules, in the order of ``fmu-carbody --help``.
COMMANDS = (
    modes,
    carbody,
    simulate,
    system,
    demo,
    build,
    control,
    ride,
    track,
    weightings,
    study,
    reproduce,
)


def build_parser() -> argparse.ArgumentParser:
    """The ``fmu-carbody`` parser: every command of :data:`COMMANDS`."""
    parser = argparse.ArgumentParser(
        prog="fmu-carbody",
        description="Flexible-carbody vertical railway vehicle: modes, ride comfort, FMU.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


def _is_negative_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return token.startswith("-")


def _attach_negative_values(argv: Sequence[str]) -> list[str]:
    """``--step -1e-3`` → ``--step=-1e-3``.

    argparse takes a token starting with ``-`` for an option unless it looks like a plain
    negative number (no exponent), so ``--step -1e-3`` would fail with "expected one
    argument". Attached, the value reaches the option's own check, which names it.
    """
    out: list[str] = []
    for token in argv:
        if out and out[-1].startswith("--") and "=" not in out[-1] and _is_negative_number(token):
            out[-1] = f"{out[-1]}={token}"
        else:
            out.append(token)
    return out


def _dispatch(parser: argparse.ArgumentParser, argv: Sequence[str] | None, name: str) -> int:
    """Parse ``argv``, run the command; its exit status, 2 for a clear error (one line on
    stderr, no traceback), 130 for an interrupt."""
    args = parser.parse_args(_attach_negative_values(sys.argv[1:] if argv is None else argv))
    prog = name.format(command=args.command)
    speed = getattr(args, "speed", None)
    if isinstance(speed, float) and PLAUSIBLE_MAX_SPEED_KMH < speed < float("inf"):
        print(
            f"{prog}: warning: --speed {speed:g} km/h is above any wheel–rail vehicle "
            f"(> {PLAUSIBLE_MAX_SPEED_KMH:g} km/h; the record is 574.8 km/h): check its unit",
            file=sys.stderr,
        )
    try:
        return int(args.func(args))
    except KeyboardInterrupt:
        # Results are written atomically, summary.json last: nothing is left half-written.
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except (ValueError, OSError, RuntimeError, zipfile.BadZipFile) as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2


def main(argv: Sequence[str] | None = None) -> int:
    """``fmu-carbody COMMAND ...``: the exit status (0 done, 2 error, 130 interrupted)."""
    return _dispatch(build_parser(), argv, "fmu-carbody {command}")


def build_main(argv: Sequence[str] | None = None) -> int:
    """``python build_fmu.py [--out DIR] [--backend B] [--fmi V]``: ``fmu-carbody build``
    under the script's name."""
    parser = argparse.ArgumentParser(prog="build_fmu.py", description=build.DESCRIPTION)
    build.add_options(parser)
    return _dispatch(parser, argv, "build_fmu.py")


def run() -> None:
    """Console entry point: :func:`main`, then exit without the native teardown that can abort
    after an FMU run (docs/design.md §6.6); results are on disk by then, the exit status is
    main's."""
    from ..fmu import exit_skipping_native_teardown

    status = main()
    exit_skipping_native_teardown(status)
    sys.exit(status)
