"""Command-line interface: ``fmu-carbody <command>``."""

from __future__ import annotations

import argparse
import contextlib
import json
import sys
import zipfile
from collections.abc import Sequence
from pathlib import Path

from . import __version__
from .atomic import check_writable
from .model.parameters import PLAUSIBLE_MAX_SPEED_KMH, VehicleParameters
from .model.vehicle import VerticalVehicle

__all__ = ["build_main", "main", "run"]


def _load_params(spec: str | None) -> VehicleParameters:
    """``--params NAME_OR_FILE``: a named vehicle or a TOML file (VehicleParameters.load);
    values outside the range of railway vehicles are reported on stderr (a unit slip)."""
    params = VehicleParameters() if spec is None else VehicleParameters.load(spec)
    for message in params.implausible():
        print(f"fmu-carbody: warning: {spec}: {message}", file=sys.stderr)
    return params


PARAMS_HELP = (
    "vehicle: a named set ("
    + ", ".join(VehicleParameters.names())
    + ") or a parameter TOML file (default: the reconstructed defaults)"
)


def _with_carbody(params: VehicleParameters, path: str | None) -> VehicleParameters:
    """``--carbody FILE``: the vehicle with the carbody of a TOML or UFF file
    (docs/design.md §2.11); without it, the uniform beam."""
    if path is None:
        return params
    from .carbody import load_carbody

    return params.with_carbody(load_carbody(path, params))


CARBODY_HELP = "carbody description: a carbody TOML file or a UFF file (default: the uniform beam)"


def _cmd_modes(args: argparse.Namespace) -> int:
    vehicle = VerticalVehicle(_with_carbody(_load_params(args.params), args.carbody))
    source = args.params or "built-in reconstructed defaults (docs/design.md §2.5)"
    print(f"Vehicle parameters: {source}" + (f", carbody {args.carbody}" if args.carbody else ""))
    print(vehicle.summary())
    return 0


def _check_controller_options(args: argparse.Namespace) -> None:
    if args.controller == "skyhook":
        return
    for option, value in (("--gain", args.gain), ("--force-limit", args.force_limit)):
        if value is not None:
            raise ValueError(
                f"{option} {value:g}: sets the skyhook controller; give it with "
                f"--controller skyhook (the controller is {args.controller!r})"
            )


def _load_controller(spec: str):
    """``--controller MODULE:ATTRIBUTE``: the attribute of an importable module — a controller
    ``(t, outputs) -> (F1, F2)``, or a class or factory that makes one when called with no
    arguments."""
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


def _progress(args: argparse.Namespace) -> bool:
    """--progress / --no-progress, else a bar only on a terminal (no ``\\r`` frames in logs)."""
    return sys.stderr.isatty() if args.progress is None else args.progress


#: What ``Loop:`` says about each loop of the host (docs/design.md §7.7).
_LOOP_LABELS = {"native": "in C, the FMU's binary called directly", "python": "through fmpy"}


def _run_and_save(args: argparse.Namespace, out: str) -> int:
    """Check every input and the output folder, then run the host
    (:func:`fmu_carbody.cosim.host.simulate`), print the comfort table and save the results."""
    from .analysis.comfort import BAND_SEGMENT_S
    from .cosim.control import Skyhook
    from .cosim.host import check_fmu, check_run, min_comfort_duration, simulate
    from .cosim.results import prepare_output_dir
    from .track import read_profile
    from .track.synthesis import check_seed

    # Everything that can be wrong with the input fails here, before the FMU is prepared.
    params = _with_carbody(_load_params(args.params), getattr(args, "carbody", None))
    check_run(params, args.speed, args.duration, args.step)
    if getattr(args, "seed", None) is not None:
        check_seed(args.seed)
    transient = getattr(args, "transient", None)
    shortest = min_comfort_duration(params, transient)
    if not args.duration >= shortest:
        raise ValueError(
            f"--duration {args.duration:g}: must be at least {shortest:.1f} s (the discarded "
            "start-up transient plus 2 s of record to rate)"
        )
    segment = BAND_SEGMENT_S if args.band_segment is None else args.band_segment
    _check_band_segment(segment)
    track = args.track
    if args.profile:
        track = read_profile(args.profile, units=args.profile_units)
        check_run(params, args.speed, args.duration, args.step, track)  # long enough?
    _check_controller_options(args)
    controller = None
    if args.controller == "skyhook":
        controller = Skyhook(
            SKYHOOK["gain"] if args.gain is None else args.gain,
            SKYHOOK["force_limit"] if args.force_limit is None else args.force_limit,
        )
    if args.fmu is not None:
        check_fmu(args.fmu)
    existed = Path(out).exists()
    folder = prepare_output_dir(out)
    try:
        if args.fmu is None:
            from .fmu import ensure_fmu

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
            progress=_progress(args),
            transient_s=transient,
            loop=args.loop,
        )
        print(f"Loop: {result.loop} ({_LOOP_LABELS[result.loop]})", flush=True)
        paths = _report_and_save(result, args, segment, folder)
    except BaseException:
        if not existed:  # leave no empty folder behind a failed or interrupted run
            with contextlib.suppress(OSError):
                folder.rmdir()
        raise
    print(f"\nResults saved in {folder.resolve()}: {', '.join(p.name for p in paths.values())}")
    return 0


def _report_and_save(result, args: argparse.Namespace, segment_s: float, folder: Path) -> dict:
    """Print the comfort table(s) of ``--standard`` and save the results in ``folder``."""
    from .cosim.results import format_comfort_table, format_standards_table

    if args.standard in ("sperling", "all"):
        print(format_comfort_table(result, segment_s))
    if args.standard != "sperling":
        print()
        print(format_standards_table(result, args.standard))
    return result.save(folder)


def _check_band_segment(segment_s: float) -> None:
    from .analysis.comfort import MIN_DURATION

    if not (segment_s >= MIN_DURATION and segment_s < float("inf")):
        raise ValueError(
            f"--band-segment {segment_s:g}: band-method segments must be finite and at least "
            f"{MIN_DURATION:g} s long (line spacing ≤ 0.5 Hz)"
        )


def _cmd_simulate(args: argparse.Namespace) -> int:
    if args.system is not None:
        return _simulate_system(args)
    if args.trust_controller:
        raise ValueError(
            "--trust-controller: applies to running a package (simulate --system PACKAGE.ssp)"
        )
    return _run_and_save(args, args.out)


def _simulate_system(args: argparse.Namespace) -> int:
    """``fmu-carbody simulate --system PACKAGE.ssp``: the package's run in the project's host."""
    from .analysis.comfort import BAND_SEGMENT_S
    from .cosim.results import prepare_output_dir
    from .system.run import simulate_system
    from .system.ssp import read_ssp

    given = [f"--{k.replace('_', '-')}" for k, v in _SYSTEM_SETS.items() if getattr(args, k) != v]
    if given:
        raise ValueError(
            f"{', '.join(given)}: the package {args.system} sets the vehicle, track, run and "
            "controller itself (edit its SSV files, or write another with fmu-carbody system)"
        )
    segment = BAND_SEGMENT_S if args.band_segment is None else args.band_segment
    _check_band_segment(segment)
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
            progress=_progress(args),
            trust_python_controller=args.trust_controller,
            loop=args.loop,
        )
        print(f"Loop: {result.loop} ({_LOOP_LABELS[result.loop]})", flush=True)
        paths = _report_and_save(result, args, segment, folder)
    except BaseException:
        if not existed:
            with contextlib.suppress(OSError):
                folder.rmdir()
        raise
    print(f"\nResults saved in {folder.resolve()}: {', '.join(p.name for p in paths.values())}")
    return 0


def _cmd_system(args: argparse.Namespace) -> int:
    """``fmu-carbody system``: the SSP package (and the container FMU) of a run."""
    from .atomic import atomic_write
    from .cosim.control import Skyhook
    from .cosim.host import check_run
    from .system.container import build_container_fmu
    from .system.ssp import connections, read_ssp, write_ssp

    params = _load_params(args.params)
    check_run(params, args.speed, args.duration, args.step)
    _check_controller_options(args)
    out = Path(args.out)
    if out.suffix != ".ssp":
        raise ValueError(f"--out {args.out}: the package is an .ssp file, e.g. dist/ActiveRide.ssp")
    if args.profile is None and args.profile_units is not None:
        raise ValueError("--profile-units: given without --profile")
    controller = None
    if args.design is not None or args.controller in DESIGNED:
        controller = _designed_controller(args)
    elif args.controller == "skyhook":
        controller = Skyhook(
            SKYHOOK["gain"] if args.gain is None else args.gain,
            SKYHOOK["force_limit"] if args.force_limit is None else args.force_limit,
        )
    elif args.controller != "none":
        controller = _load_controller(args.controller)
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
        import zipfile

        with zipfile.ZipFile(path) as zf:
            for name in zf.namelist():
                if name.startswith("resources/") and name.endswith(".fmu"):
                    target = out.parent / Path(name).name
                    with atomic_write(target, "wb") as fh:
                        fh.write(zf.read(name))
                    print(f"wrote {target}")
    if args.container:
        print(f"wrote {build_container_fmu(path)} (container FMU, FMI 2.0: the whole system)")
    print("\nConnections (component: variable → component: variable):")
    for a, ca, b, cb in connections(info.controller_inputs):
        print(f"  {a + ': ' + ca:<32} → {b}: {cb}")
    return 0


#: ``--controller`` names of a controller designed on the model (``--design ctrl.json``).
DESIGNED = ("lqg", "modal", "linear")


def _designed_controller(args: argparse.Namespace) -> Path:
    """``--controller lqg|modal|linear --design ctrl.json``: the file, checked to be a
    controller of that kind (``linear``: any) designed at the run's step."""
    from .control.controller import load_realisation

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


def _cmd_demo(args: argparse.Namespace) -> int:
    for name, value in DEMO.items():
        setattr(args, name, value)
    print(
        "fmu-carbody demo: the default vehicle (reconstructed parameters, docs/design.md §2.5) at "
        f"{args.speed:g} km/h for {args.duration:g} s over a synthesised German high-speed "
        f"track (high disturbance), co-simulated as an FMI 2.0 FMU ({_fmu_label(args)})."
    )
    return _run_and_save(args, args.out)


def _fmu_label(args: argparse.Namespace) -> str:
    if args.fmu is not None:
        return Path(args.fmu).name
    return "native C" if args.backend == "native" else "pythonfmu"


#: Settings of ``fmu-carbody demo``.
DEMO = {
    "speed": 200.0,
    "duration": 120.0,
    "step": 1e-3,
    "params": None,
    "profile": None,
    "track": "german_high",
    "seed": 0,
    "controller": "none",
    "gain": None,
    "force_limit": None,
    "transient": None,
    "standard": "all",
    "band_segment": None,
    "profile_units": None,
}
#: simulate options that an SSP package sets itself (``--system``), with their defaults.
_SYSTEM_SETS = {
    **{k: v for k, v in DEMO.items() if k not in ("standard", "band_segment")},
    "fmu": None,
}
#: Defaults of ``--gain`` and ``--force-limit`` with ``--controller skyhook``.
SKYHOOK = {"gain": 40e3, "force_limit": 10e3}


def _add_band_segment_option(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--band-segment",
        type=float,
        metavar="SECONDS",
        help="segment length of the GB 5599 band method [s] (default: 5; at least 2)",
    )


def _add_standard_option(p: argparse.ArgumentParser, default: str) -> None:
    p.add_argument(
        "--standard",
        choices=("sperling", "iso2631", "en12299", "all"),
        default=default,
        help="comfort standard(s) to report: Sperling W_z, ISO 2631-1 a_w/VDV/MTVV (Wb), "
        f"EN 12299 N_MV/Cc (vertical) or all (default: {default})",
    )


def _add_run_options(p: argparse.ArgumentParser, demo: bool) -> None:
    fmu = p.add_mutually_exclusive_group()
    fmu.add_argument(
        "--fmu",
        metavar="FILE",
        help="FMI 2.0 CarbodyVertical FMU to run, native or pythonfmu (default: build or reuse "
        "this package's, see --backend)",
    )
    _add_backend_option(fmu, "run")
    _add_progress_options(p)
    p.add_argument(
        "--loop",
        choices=("native", "python"),
        default=None,
        help="co-simulation loop: native (in C, no Python per step: a native FMU, passive) or "
        "python (fmpy; any FMU and controller); default: native where it can run",
    )
    if demo:
        p.add_argument(
            "--out",
            metavar="DIR",
            default="results/demo",
            help="output folder (default: results/demo)",
        )
        return
    _add_case_options(
        p,
        duration_s=120.0,
        duration_help="simulated time",
        profile_help="measured profile CSV (distance, irregularity; units from the header or "
        "--profile-units)",
        transient_help="start-up transient discarded before the comfort window [s] (default: "
        "five time constants of the slowest mode the track excites, at most 30 s)",
    )
    _add_controller_options(
        p, "none", "active suspension controller (default: none, passive)", "with --controller "
    )
    _add_standard_option(p, "sperling")
    _add_band_segment_option(p)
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


def _add_case_options(
    p: argparse.ArgumentParser,
    *,
    duration_s: float,
    duration_help: str,
    profile_help: str,
    transient_help: str,
) -> None:
    """The run's vehicle, speed, duration, step and track (``simulate`` and ``system``)."""
    from .track import spectrum_names

    p.add_argument("--speed", type=float, default=200.0, help="running speed [km/h] (default: 200)")
    p.add_argument(
        "--duration",
        type=float,
        default=duration_s,
        help=f"{duration_help} [s] (default: {duration_s:g})",
    )
    p.add_argument(
        "--step", type=float, default=1e-3, help="communication step [s] (default: 0.001)"
    )
    p.add_argument("--params", metavar="NAME_OR_FILE", help=PARAMS_HELP)
    src = p.add_mutually_exclusive_group()
    src.add_argument(
        "--track",
        choices=spectrum_names(),
        default="german_high",
        help="track spectrum (default: german_high)",
    )
    src.add_argument("--profile", metavar="FILE", help=profile_help)
    p.add_argument(
        "--profile-units",
        choices=("m", "mm"),
        help="unit of the profile's irregularity column (default: from its header, else m)",
    )
    p.add_argument("--seed", type=int, default=0, help="seed of the synthesised track (default: 0)")
    p.add_argument("--transient", type=float, metavar="SECONDS", help=transient_help)


def _add_controller_options(
    p: argparse.ArgumentParser,
    default: str,
    help_text: str,
    with_skyhook: str,
    *,
    python: bool = False,
) -> None:
    p.add_argument(
        "--controller",
        choices=None if python else ("none", "skyhook"),
        default=default,
        metavar="{none,skyhook,MODULE:ATTRIBUTE}" if python else None,
        help=help_text,
    )
    p.add_argument(
        "--gain",
        type=float,
        help=f"skyhook gain c_sky [N s/m] ({with_skyhook}default {SKYHOOK['gain']:g})",
    )
    p.add_argument(
        "--force-limit",
        type=float,
        help=f"skyhook actuator force limit [N] ({with_skyhook}default {SKYHOOK['force_limit']:g})",
    )


def _add_system_options(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--out",
        metavar="PACKAGE.ssp",
        default="dist/ActiveRide.ssp",
        help="the SSP package to write (default: dist/ActiveRide.ssp); the container FMU goes "
        "next to it (PACKAGE.fmu)",
    )
    _add_controller_options(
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
    _add_case_options(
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


def _add_progress_options(p: argparse.ArgumentParser) -> None:
    group = p.add_mutually_exclusive_group()
    group.add_argument(
        "--progress",
        action="store_const",
        const=True,
        help="show a progress bar on stderr even when it is not a terminal",
    )
    group.add_argument(
        "--no-progress",
        dest="progress",
        action="store_const",
        const=False,
        help="do not show a progress bar (default: shown on a terminal only)",
    )


def _cmd_build(args: argparse.Namespace) -> int:
    from .fmu import build_fmu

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
        carbody = _with_carbody(_load_params(args.params), args.carbody).carbody
    path = build_fmu(args.out, backend=args.backend, fmi_version=args.fmi, carbody=carbody)
    print(f"wrote {path}" + (f" (carbody {carbody.name!r})" if carbody else ""))
    return 0


def _build_system_fmu(args: argparse.Namespace, model: str) -> int:
    """``fmu-carbody build --model track|skyhook|controller``: the FMUs of the FMI system
    (native)."""
    from .system import build_linear_fmu, build_skyhook_fmu, build_track_fmu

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


def _add_backend_option(p, what: str) -> None:
    p.add_argument(
        "--backend",
        choices=("native", "python"),
        default="native",
        help=f"FMU to {what}: native (compiled C, no Python needed, every platform, fastest; the "
        "default) or python (the pythonfmu reference FMU, needs Python with numpy and scipy "
        "where it runs)",
    )


def _positions(text: str) -> list[float]:
    try:
        return [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"positions = {text!r}: need comma-separated numbers in metres, e.g. 0,12.25"
        ) from None


def _cmd_ride(args: argparse.Namespace) -> int:
    from .analysis.ride import comfort_table

    print(
        comfort_table(
            _with_carbody(_load_params(args.params), args.carbody),
            args.speed,
            args.positions,
            args.track,
            args.method,
            args.standard,
        )
    )
    return 0


def _cmd_track(args: argparse.Namespace) -> int:
    from .track.assessment import assess_profile, format_assessment, plot_assessment
    from .track.profile import read_profile, wavelength_band

    out = Path(args.plot) if args.plot else Path(f"{args.file}.psd.png")
    check_writable(out)  # before the work, naming the plot's path
    profile = read_profile(args.file, units=args.units)
    band = None if args.band is None else wavelength_band(args.band)
    result = assess_profile(profile, detrend=args.detrend, band=band)
    print(format_assessment(result))
    plot_assessment(result, out)
    print(f"\nPSD plot saved in {out.resolve()}")
    return 0


def _cmd_weightings(args: argparse.Namespace) -> int:
    from .analysis.weightings import plot_weightings, weighting, weighting_names

    if args.plot:
        check_writable(args.plot)  # before printing, naming the plot's path
    for name in weighting_names():
        print(weighting(name).definition())
        print()
    if args.plot:
        out = plot_weightings(args.plot)
        print(f"Gains plotted in {out.resolve()}")
    return 0


def _cmd_reproduce(args: argparse.Namespace) -> int:
    from .paper.reproduce import reproduce
    from .paper.robustness import DEFAULT_SPREAD, check_settings
    from .study import SERIAL, cluster_client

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
    options = dict(
        label=args.params,
        quick=args.quick,
        progress=_progress(args),
        robustness=args.robustness,
        spread=DEFAULT_SPREAD if args.spread is None else args.spread,
        seed=0 if args.seed is None else args.seed,
    )
    params = _load_params(args.params)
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


def _cmd_study(args: argparse.Namespace) -> int:
    from .study import load_spec, plot_study, run_study

    if args.spec == "plot":
        folder = args.folder or args.out
        if folder is None:
            raise ValueError("study plot: give the results folder, e.g. fmu-carbody study plot DIR")
        for option in ("scheduler", "workers", "retry_failed"):
            if getattr(args, option) not in (None, False):
                name = option.replace("_", "-")
                raise ValueError(f"--{name}: applies to running a study, not to plotting one")
        paths = plot_study(folder)
        print(
            f"wrote {len(paths)} plots in {Path(folder).resolve()}: "
            + ", ".join(p.name for p in paths)
        )
        return 0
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
            progress=_progress(args),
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


def _cmd_carbody(args: argparse.Namespace) -> int:
    from .carbody import load_carbody, modal_table, plot_shapes

    params = _load_params(args.params)
    out = Path(args.plot) if args.plot else Path(f"{args.file}.shapes.png")
    check_writable(out)  # before the work, naming the plot's path
    cb = load_carbody(args.file, params)  # a bad file fails here: nothing is written
    L = cb.length
    sensors = args.sensors if args.sensors is not None else [0.0, L / 2, L]
    for x in sensors:
        if not 0.0 <= x <= L:
            raise ValueError(f"--sensors: x = {x:g} m lies outside the carbody, 0 ≤ x ≤ {L:g} m")
    print(modal_table(cb, sensors))
    print(f"plot: {plot_shapes(cb, out)}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="fmu-carbody",
        description="Flexible-carbody vertical railway vehicle: modes, ride comfort, FMU.",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("modes", help="print the modal table and model summary of a vehicle")
    p.add_argument("--params", metavar="NAME_OR_FILE", help=PARAMS_HELP)
    p.add_argument("--carbody", metavar="FILE", help=CARBODY_HELP)
    p.set_defaults(func=_cmd_modes)

    p = sub.add_parser(
        "carbody", help="print a carbody file's modal table and plot its shapes (TOML or UFF)"
    )
    p.add_argument("file", metavar="FILE", help="carbody TOML file or UFF file")
    p.add_argument("--params", metavar="NAME_OR_FILE", help=PARAMS_HELP + "; its l_b places "
                   "the suspension of a bare UFF file")  # fmt: skip
    p.add_argument(
        "--sensors", type=_positions, help="positions for the table (m), default 0,L/2,L"
    )
    p.add_argument("--plot", metavar="FILE", help="shape plot PNG (default: FILE.shapes.png)")
    p.set_defaults(func=_cmd_carbody)

    p = sub.add_parser("simulate", help="co-simulate the FMU over a track and rate the ride")
    _add_run_options(p, demo=False)
    p.add_argument(
        "--carbody",
        metavar="FILE",
        help=CARBODY_HELP + "; runs the native FMU built with it (built once, then cached; "
        "with --fmu, that FMU must carry it: fmu-carbody build --carbody FILE)",
    )
    p.set_defaults(func=_cmd_simulate)
    p = sub.add_parser(
        "system",
        help="write the SSP package of track + vehicle + controller FMUs, and the container FMU",
        description="Write the active-suspension system for FMI tools: PACKAGE.ssp (SSP 1.0: "
        "TrackIrregularity, CarbodyVertical and SkyhookController FMUs, their connections and "
        "parameter values) and PACKAGE.fmu (one FMI 2.0 container FMU of all three).",
    )
    _add_system_options(p)
    p.set_defaults(func=_cmd_system)
    p = sub.add_parser("demo", help="the main job: default vehicle, 200 km/h, 120 s, W_z table")
    _add_run_options(p, demo=True)
    p.set_defaults(func=_cmd_demo)
    p = sub.add_parser(
        "build", help=BUILD_HELP, description=f"{BUILD_HELP[0].upper()}{BUILD_HELP[1:]}."
    )
    _add_build_options(p)

    from .cli_control import add_control_parser

    add_control_parser(sub, PARAMS_HELP)

    from .analysis.ride import METHODS
    from .track import spectrum_names

    p = sub.add_parser("ride", help="Sperling index W_z per carbody position, with ratings")
    p.add_argument("--speed", type=float, required=True, help="running speed (km/h)")
    p.add_argument("--params", metavar="NAME_OR_FILE", help=PARAMS_HELP)
    p.add_argument("--carbody", metavar="FILE", help=CARBODY_HELP)
    p.add_argument("--track", default="german_high", choices=spectrum_names())
    p.add_argument("--method", default="frequency", choices=METHODS)
    p.add_argument(
        "--positions",
        type=_positions,
        default=[0.0, 3.5, 12.25, 21.0, 24.5],
        help="comma-separated positions from the leading end (m), default 0,3.5,12.25,21,24.5",
    )
    _add_standard_option(p, "sperling")
    p.set_defaults(func=_cmd_ride)

    p = sub.add_parser(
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
    p.set_defaults(func=_cmd_track)

    p = sub.add_parser("weightings", help="print every comfort weighting's definition and source")
    p.add_argument("--plot", metavar="FILE", help="also plot their gains 0.1-100 Hz to this PNG")
    p.set_defaults(func=_cmd_weightings)

    p = sub.add_parser(
        "study",
        help="run a parameter study (TOML) on Dask, or plot one: study plot DIR",
        description="Run a study: fmu-carbody study SPEC.toml --out DIR [--scheduler ADDRESS] "
        "[--workers N]. Plot one: fmu-carbody study plot DIR.",
    )
    p.add_argument("spec", metavar="SPEC.toml|plot", help="study specification, or 'plot'")
    p.add_argument("folder", nargs="?", metavar="DIR", help="results folder (with 'plot')")
    p.add_argument("--out", metavar="DIR", help="results folder (rerun into it to resume)")
    p.add_argument(
        "--carbody", metavar="FILE", help=CARBODY_HELP + "; replaces the spec's [base] carbody"
    )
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
    _add_progress_options(p)
    p.set_defaults(func=_cmd_study)

    p = sub.add_parser("reproduce", help="regenerate the paper's figures and REPORT.md")
    p.add_argument("--out", required=True, metavar="DIR", help="output directory")
    p.add_argument("--params", metavar="NAME_OR_FILE", help=PARAMS_HELP)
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
    _add_progress_options(p)
    p.set_defaults(func=_cmd_reproduce)
    return parser


BUILD_HELP = (
    "build the CarbodyVertical co-simulation FMU: DIR/CarbodyVertical.fmu (native, FMI 2.0, the "
    "default), DIR/CarbodyVertical_fmi3.fmu (--fmi 3) or DIR/CarbodyVertical_pythonfmu.fmu "
    "(--backend python); with --model track or skyhook the system's TrackIrregularity.fmu or "
    "SkyhookController.fmu, with --model controller --design ctrl.json the LinearController.fmu "
    "of a designed controller"
)


def _add_build_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", metavar="DIR", default="dist", help="output directory (default: dist)")
    _add_backend_option(p, "build")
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
    p.add_argument(
        "--carbody",
        metavar="FILE",
        help=CARBODY_HELP + "; with the native backend, the FMU carries it in resources/ "
        "(docs/design.md §7.1)",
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
    p.set_defaults(func=_cmd_build, command="build")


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
    parser = argparse.ArgumentParser(
        prog="build_fmu.py", description=f"{BUILD_HELP[0].upper()}{BUILD_HELP[1:]}."
    )
    _add_build_options(parser)
    return _dispatch(parser, argv, "build_fmu.py")


def run() -> None:
    """Console entry point: :func:`main`, then exit without the native teardown that can abort
    after an FMU run (docs/design.md §6.6); results are on disk by then, the exit status is
    main's."""
    from .fmu import exit_skipping_native_teardown

    status = main()
    exit_skipping_native_teardown(status)
    sys.exit(status)


if __name__ == "__main__":  # pragma: no cover
    run()
