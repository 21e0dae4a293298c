"""``fmu-carbody system``: the SSP package of track + vehicle + controller FMUs of a run, and
the container FMU of all three (docs/design.md §9)."""

from __future__ import annotations

import argparse
from pathlib import Path

from .options import (
    add_carbody_option,
    add_case_options,
    add_controller_options,
    check_controller_options,
    load_params,
    skyhook_controller,
    with_carbody,
)

__all__ = ["DESIGNED", "add_parser", "load_controller", "run"]

#: ``--controller`` names of a controller designed on the model (``--design ctrl.json``).
DESIGNED = ("lqg", "modal", "linear")


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``system`` command to ``subparsers``."""
    p = subparsers.add_parser(
        "system",
        help="write the SSP package of track + vehicle + controller FMUs, and the container FMU",
        description="Write the active-suspension system for FMI tools: PACKAGE.ssp (SSP 1.0: "
        "TrackIrregularity, CarbodyVertical and SkyhookController FMUs, their connections and "
        "parameter values) and PACKAGE.fmu (one FMI 2.0 container FMU of all three).",
    )
    p.add_argument(
        "--out",
        metavar="PACKAGE.ssp",
        default="dist/ActiveRide.ssp",
        help="the SSP package to write (default: dist/ActiveRide.ssp); the container FMU goes "
        "next to it (PACKAGE.fmu)",
    )
    add_controller_options(
        p,
        "skyhook",
        "controller component: skyhook (the native SkyhookController, the default), none "
        "(a passive system of two components), lqg|modal|linear with --design ctrl.json (the "
        "native LinearController of a controller designed with fmu-carbody control design), "
        "or MODULE:ATTRIBUTE, a Python controller "
        "(t, outputs) -> (F1, F2) or a class or factory making one with no arguments, exported "
        "with fmu_carbody.cosim.export_controller as PythonController.fmu (it needs Python "
        "where it runs, docs/design.md §9.2)",
        "",
        python=True,
    )
    p.add_argument(
        "--design",
        metavar="ctrl.json",
        help="with --controller lqg|modal|linear: the controller file (fmu-carbody control "
        "design), packaged as the native LinearController.fmu",
    )
    add_case_options(
        p,
        duration_s=60.0,
        duration_help="stop time of the experiment",
        profile_help="a measured profile CSV for the track FMU to play (a profile build)",
        transient_help="start-up transient before the comfort window [s], which sets the "
        "track's period (default: five time constants of the slowest excited mode)",
    )
    p.add_argument(
        "--no-container",
        dest="container",
        action="store_false",
        help="do not build the container FMU",
    )
    p.add_argument(
        "--fmus",
        action="store_true",
        help="also write the three FMUs next to the package (to wire them by hand)",
    )
    add_carbody_option(p, "; the package carries its carbody build of the native FMU")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Check the options, write the package (and the FMUs, the container FMU), print its
    connections; exit status 0."""
    from ..cosim.host import check_run
    from ..system.container import build_container_fmu
    from ..system.ssp import connections, read_ssp, write_ssp

    params = with_carbody(load_params(args.params), args.carbody)
    check_run(params, args.speed, args.duration, args.step)
    check_controller_options(args)
    out = Path(args.out)
    if out.suffix != ".ssp":
        raise ValueError(f"--out {args.out}: the package is an .ssp file, e.g. dist/ActiveRide.ssp")
    if args.profile is None and args.profile_units is not None:
        raise ValueError("--profile-units: given without --profile")
    controller = _controller(args)
    print("Preparing the FMUs (built once, then cached) ...", flush=True)
    path = write_ssp(
        out,
        params=params,
        speed_kmh=args.speed,
        duration_s=args.duration,
        step_s=args.step,
        track=Path(args.profile) if args.profile else args.track,
        seed=args.seed,
        controller=controller,
        transient_s=args.transient,
        profile_units=args.profile_units,
    )
    info = read_ssp(path)
    print(f"wrote {path} (SSP 1.0: {', '.join(info.fmus)})")
    if args.fmus:
        _extract_fmus(path, out.parent)
    if args.container:
        print(f"wrote {build_container_fmu(path)} (container FMU, FMI 2.0: the whole system)")
    print("\nConnections (component: variable → component: variable):")
    for a, ca, b, cb in connections(info.controller_inputs):
        print(f"  {a + ': ' + ca:<32} → {b}: {cb}")
    return 0


def _controller(args: argparse.Namespace):
    """The controller component of ``--controller`` (and ``--design``); None: passive."""
    if args.design is not None or args.controller in DESIGNED:
        return _designed_controller(args)
    if args.controller == "skyhook":
        return skyhook_controller(args)
    if args.controller != "none":
        return load_controller(args.controller)
    return None


def _extract_fmus(package: Path, folder: Path) -> None:
    """``--fmus``: write the package's FMUs into ``folder``."""
    import zipfile

    from ..atomic import atomic_write

    with zipfile.ZipFile(package) as zf:
        for name in zf.namelist():
            if name.startswith("resources/") and name.endswith(".fmu"):
                target = folder / Path(name).name
                with atomic_write(target, "wb") as fh:
                    fh.write(zf.read(name))
                print(f"wrote {target}")


def _designed_controller(args: argparse.Namespace) -> Path:
    """``--controller lqg|modal|linear --design ctrl.json``: the file, checked to be a
    controller of that kind (``linear``: any) designed at the run's step."""
    from ..control.controller import load_realisation

    if args.design is None:
        method = "lqg" if args.controller == "linear" else args.controller
        raise ValueError(
            f"--controller {args.controller}: needs --design ctrl.json (write one with "
            f"fmu-carbody control design --method {method} --out ctrl.json)"
        )
    if args.controller not in DESIGNED:
        raise ValueError(
            f"--design {args.design}: give it with --controller {'|'.join(DESIGNED)} (the "
            f"controller is {args.controller!r})"
        )
    ctrl, real = load_realisation(args.design)
    if args.controller != "linear" and ctrl.name != args.controller:
        raise ValueError(
            f"--controller {args.controller}: {args.design} holds the {ctrl.name!r} controller "
            "(give --controller linear for any)"
        )
    if real.step_s != args.step:
        raise ValueError(
            f"--design {args.design}: its discrete realisation is at {real.step_s:g} s, the "
            f"run's --step is {args.step:g} s; design it with --step {args.step:g}"
        )
    return Path(args.design)


def load_controller(spec: str):
    """``--controller MODULE:ATTRIBUTE``: the attribute of an importable module.

    Parameters
    ----------
    spec : str
        ``MODULE:ATTRIBUTE``, the attribute possibly dotted.

    Returns
    -------
    callable
        A controller ``(t, outputs) -> (F1, F2)``: the attribute itself, or what it makes when
        called with no arguments if it is a class or such a factory.

    Raises
    ------
    ValueError
        Naming ``spec``, if the module does not import, lacks the attribute, or the attribute
        is no controller and makes none.
    """
    import importlib
    import inspect

    module_name, _, attribute = spec.partition(":")
    if not module_name or not attribute:
        raise ValueError(
            f"--controller {spec}: give skyhook, none or MODULE:ATTRIBUTE of a Python "
            "controller (e.g. mypkg.ctrl:MySkyhook)"
        )
    try:
        obj = importlib.import_module(module_name)
    except ImportError as exc:
        raise ValueError(f"--controller {spec}: cannot import {module_name} ({exc})") from None
    for part in attribute.split("."):
        if not hasattr(obj, part):
            raise ValueError(f"--controller {spec}: {module_name} has no attribute {attribute}")
        obj = getattr(obj, part)
    try:
        factory = inspect.isclass(obj) or inspect.signature(obj).bind() is not None
    except (TypeError, ValueError):  # needs arguments (a controller), or no signature
        factory = False
    if factory:
        try:
            obj = obj()
        except Exception as exc:
            raise ValueError(
                f"--controller {spec}: {attribute}() with no arguments failed "
                f"({type(exc).__name__}: {exc}); give an instance, or a class or factory "
                "whose arguments all have defaults"
            ) from None
    if not callable(obj):
        raise ValueError(
            f"--controller {spec}: {obj!r} is not a controller (t, outputs) -> (F1, F2)"
        )
    return obj
