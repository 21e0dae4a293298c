"""``fmu-carbody control``: design a controller, compare controllers (docs/design.md §10).

* ``control design --method lqg|modal|skyhook [--weights ...] --out ctrl.json``
* ``control compare [CTRL.json ...] [--plot FILE]``
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ..atomic import check_writable
from ..model.parameters import VehicleParameters
from .options import add_params_option, add_spectrum_option, add_speed_option, load_params

__all__ = ["DESIGN_METHODS", "add_parser", "run"]

DESIGN_METHODS = ("lqg", "modal", "skyhook")


def _actuator(text: str | None):
    """``ideal``, ``first_order:F_A`` or ``second_order:F_A[:ZETA]`` → Actuator."""
    from ..control.plant import Actuator

    if text is None or text == "ideal":
        return Actuator()
    kind, _, rest = text.partition(":")
    try:
        values = [float(v) for v in rest.split(":")] if rest else []
    except ValueError:
        raise ValueError(f"--actuator {text!r}: numbers expected after the kind") from None
    if kind not in ("first_order", "second_order") or not 1 <= len(values) <= 2:
        raise ValueError(
            f"--actuator {text!r}: use ideal, first_order:F_A or second_order:F_A[:ZETA] "
            "(F_A the bandwidth in Hz)"
        )
    if len(values) == 2:
        return Actuator(kind, values[0], values[1])
    return Actuator(kind, values[0])


def _gains(text: str) -> tuple[float, float, float]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        raise ValueError(f"--gains {text!r}: three numbers g_bounce,g_pitch,g_bending") from None
    if len(values) != 3:
        raise ValueError(f"--gains {text!r}: three numbers g_bounce,g_pitch,g_bending")
    return values  # type: ignore[return-value]


def _design(args: argparse.Namespace, params: VehicleParameters):
    from ..control.design import MODAL_GAINS, LqgWeights, lqg, modal_skyhook, skyhook
    from ..control.plant import design_plant

    actuator = _actuator(args.actuator)
    if args.method == "skyhook":
        return skyhook(args.gain, args.force_limit, actuator=actuator)
    if args.method == "modal":
        gains = MODAL_GAINS if args.gains is None else _gains(args.gains)
        return modal_skyhook(params, gains, force_limit=args.force_limit, actuator=actuator)
    weights = LqgWeights() if args.weights is None else LqgWeights.parse(args.weights)
    plant = design_plant(params, args.speed, track=args.track, actuator=actuator)
    return lqg(plant, weights, force_limit=args.force_limit)


def _cmd_design(args: argparse.Namespace) -> int:
    from ..control.targets import rate, table

    for flag, value, methods in (
        ("--weights", args.weights, ("lqg",)),
        ("--gains", args.gains, ("modal",)),
    ):
        if value is not None and args.method not in methods:
            raise ValueError(f"{flag}: applies to --method {' or '.join(methods)}")
    check_writable(args.out)
    params = load_params(args.params)
    ctrl = _design(args, params)
    path = ctrl.save(args.out, step_s=args.step)
    figures = rate(params, args.speed, ctrl, track=args.track)
    print(f"{ctrl!r}")
    print(
        table([("passive", rate(params, args.speed, None, track=args.track)), (ctrl.name, figures)])
    )
    print(f"wrote {path} (discrete realisation at {args.step:g} s, zero-order hold)")
    return 0


def _cmd_compare(args: argparse.Namespace) -> int:
    from ..control import load_controller
    from ..control.design import lqg, modal_skyhook, skyhook
    from ..control.plant import design_plant
    from ..control.targets import plot_psd, rate, table

    if args.plot is not None:
        check_writable(args.plot)
    params = load_params(args.params)
    if args.controllers:
        ctrls = [load_controller(p) for p in args.controllers]
    else:
        ctrls = [modal_skyhook(params), lqg(design_plant(params, args.speed, track=args.track))]
    ctrls = [skyhook(40e3), *ctrls]
    rows = [("passive", rate(params, args.speed, None, track=args.track, method=args.method))]
    names = ["passive"]
    for i, c in enumerate(ctrls):
        name = c.name if c.name not in names else f"{c.name}#{i}"
        names.append(name)
        rows.append((name, rate(params, args.speed, c, track=args.track, method=args.method)))
    print(
        f"{args.speed:g} km/h, track {args.track}, {args.method} method; skyhook is "
        "c_sky = 40 kN s/m"
    )
    print(table(rows))
    if args.plot is not None:
        plot_psd(
            args.plot,
            params,
            args.speed,
            dict(zip(names, [None, *ctrls], strict=True)),
            track=args.track,
            title=f"{args.speed:g} km/h, {args.track}: passive and controlled",
        )
        print(f"plot: {Path(args.plot).resolve()}")
    return 0


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``control`` command and its ``design`` and ``compare`` subcommands."""
    p = subparsers.add_parser(
        "control",
        help="design an active-suspension controller (LQG, modal skyhook, skyhook) or compare",
        description="Design a controller on the model and write ctrl.json, or compare "
        "controllers analytically (covariance or frequency method).",
    )
    csub = p.add_subparsers(dest="control_command", required=True, metavar="SUBCOMMAND")
    _add_design_parser(csub)
    _add_compare_parser(csub)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """``control design`` or ``control compare``; exit status 0."""
    return {"design": _cmd_design, "compare": _cmd_compare}[args.control_command](args)


def _add_common(q: argparse.ArgumentParser) -> None:
    add_speed_option(q, 200.0, "km/h (default 200)")
    add_params_option(q)
    add_spectrum_option(q)


def _add_design_parser(csub: argparse._SubParsersAction) -> None:
    q = csub.add_parser("design", help="design one controller and write ctrl.json")
    q.add_argument("--method", required=True, choices=DESIGN_METHODS)
    q.add_argument(
        "--weights",
        help="LQG cost weights, e.g. centre=1,bogies=0.5,force=3e-9,deflection=0 "
        "(1/(m/s^2)^2, 1/N^2, 1/m^2)",
    )
    q.add_argument("--gains", help="modal skyhook gains g_bounce,g_pitch,g_bending [N s/m]")
    q.add_argument("--gain", type=float, default=40e3, help="skyhook gain [N s/m]")
    q.add_argument("--force-limit", type=float, default=10e3, help="saturation [N]")
    q.add_argument(
        "--actuator",
        help="ideal (default), first_order:F_A or second_order:F_A[:ZETA] (F_A in Hz)",
    )
    q.add_argument("--step", type=float, default=1e-3, help="step of the discrete realisation")
    q.add_argument("--out", required=True, metavar="ctrl.json")
    _add_common(q)


def _add_compare_parser(csub: argparse._SubParsersAction) -> None:
    q = csub.add_parser(
        "compare",
        help="passive against skyhook and controllers: indices, force, deflection, PSD",
    )
    q.add_argument(
        "controllers",
        nargs="*",
        metavar="CTRL.json",
        help="controllers to compare (default: modal skyhook and LQG with default settings)",
    )
    q.add_argument("--method", default="covariance", choices=("covariance", "frequency"))
    q.add_argument("--plot", metavar="FILE.png", help="PSD of the centre acceleration")
    _add_common(q)
