"""The SSP 1.0 package of the active-suspension system (docs/design.md §9.3).

:func:`write_ssp` writes an archive (``.ssp``, a zip) that FMI tools import as one system::

    SystemStructure.ssd            three components, their connectors and connections, the
                                   parameter bindings, the default experiment
    resources/TrackIrregularity.fmu
    resources/CarbodyVertical.fmu
    resources/SkyhookController.fmu
    resources/track.ssv            parameter values of each component (SSV files bound to it)
    resources/carbody.ssv
    resources/controller.ssv

Connections (12): ``track.z[j]`` and ``track.dz[j]`` (j = 1..4) of the track to the carbody's
inputs of the same names; ``carbody.vel_bogie1/2`` of the carbody to the controller;
``actuator.force[1..2]`` of the controller to the carbody. A Python controller (any callable of
the host's protocol) is exported with :func:`~fmu_carbody.cosim.export_controller` as
``resources/PythonController.fmu`` (an empty ``controller.ssv``), wired from the carbody
outputs it reads (its ``required_outputs``). A controller designed on the model (a
:class:`~fmu_carbody.control.LinearController` or its ctrl.json) is the native
``resources/LinearController.fmu`` (an empty ``controller.ssv``), wired from its inputs.
The DefaultExperiment holds start and stop time, and the step in the Open Simulation
Platform's annotation (libcosim's ``osp:FixedStepAlgorithm baseStepSize``; SSP 1.0 itself has
no step size). The parameter values make the FMUs compute the run
:func:`fmu_carbody.cosim.host.simulate` computes for the same arguments (:func:`read_ssp`
reads them back into a :class:`SystemRun`).

Reading a package never unpickles or imports anything from it: a Python controller stays a
:class:`PickledController` until a run is asked to trust it (``trust_python_controller=True``;
docs/design.md §9.3).
"""

from __future__ import annotations

import io
import math
import os
import pickle
import pickletools
import tempfile
import zipfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree.ElementTree import (
    Element,
    ParseError,
    SubElement,
    fromstring,
    indent,
    register_namespace,
    tostring,
)

from .. import __version__
from ..atomic import atomic_write
from ..control.controller import DiscreteRealisation, LinearController, SampledController
from ..cosim.control import Skyhook
from ..cosim.host import Controller, check_run
from ..fmu import ensure_fmu
from ..fmu.archive import write_zip
from ..fmu.interface import (
    INPUTS,
    SENSOR_FRACTIONS,
    default_parameter_values,
    parameters_from_values,
)
from ..fmu.native import linear as _linear
from ..fmu.native import package
from ..fmu.native import track as _track
from ..fmu.native.carbody import CARBODY_FIXED, CARBODY_RESOURCE, read_carbody_resource
from ..model.parameters import VehicleParameters
from ..track import TrackProfile, synthesise_profile
from ..track.profile import required_length
from ..track.synthesis import DEFAULT_MAX_FREQUENCY_HZ
from .fmus import (
    PROFILE_CSV,
    carbody_parameters,
    ensure_skyhook_fmu,
    ensure_track_fmu,
    linear_spec,
    read_profile_resource,
    skyhook_parameters,
    track_parameters,
)

__all__ = [
    "COMPONENTS",
    "NS",
    "PickledController",
    "SystemRun",
    "UntrustedControllerError",
    "connections",
    "read_ssp",
    "ssv_values",
    "validate_ssd",
    "write_ssp",
]

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
#: Component name → FMU file in resources/.
COMPONENTS = {
    "track": "TrackIrregularity.fmu",
    "carbody": "CarbodyVertical.fmu",
    "controller": "SkyhookController.fmu",
}
TRACK_OUTPUTS = tuple(
    [f"track.z[{j}]" for j in range(1, 5)] + [f"track.dz[{j}]" for j in range(1, 5)]
)
FORCES = ("actuator.force[1]", "actuator.force[2]")
VELOCITIES = ("carbody.vel_bogie1", "carbody.vel_bogie2")


#: Start values of the track FMU's parameters (what it uses for one an SSV file omits).
_TRACK_DEFAULTS = {v.name: v.start for v in _track.track_variables(False)}


def _q(prefix: str, tag: str) -> str:
    return f"{{{NS[prefix]}}}{tag}"


def connections(
    controller: bool | Sequence[str] = True,
) -> list[tuple[str, str, str, str]]:
    """(start component, start connector, end component, end connector) of the package.

    ``controller``: True for the native Skyhook (inputs ``carbody.vel_bogie1/2``), the
    controller FMU's inputs (carbody outputs of the same names, e.g. of an exported Python
    controller), or False / None / () for a passive system.
    """
    out = [("track", name, "carbody", name) for name in TRACK_OUTPUTS]
    inputs = VELOCITIES if controller is True else tuple(controller or ())
    if inputs:
        out += [("carbody", name, "controller", name) for name in inputs]
        out += [("controller", name, "carbody", name) for name in FORCES]
    return out


@dataclass(frozen=True)
class SystemRun:
    """The run a package describes, as the project's host runs it (:func:`read_ssp`).

    Attributes
    ----------
    params : VehicleParameters
    sensors : tuple of float
        ``sensor.x[1..3]`` [m].
    speed_kmh, duration_s, step_s : float
        V [km/h], T [s], h [s] (the OSP annotation's base step, else track.step).
    spectrum : str or None
        Track spectrum name, or None for the measured profile of a profile build.
    seed : int
    period_m : float or None
        L_p [m] of the periodic synthesis.
    max_frequency_hz : float
    profile : TrackProfile or None
        The measured profile (a profile build's resources/profile.csv).
    controller : Skyhook, DiscreteRealisation, PickledController or None
        The law of the controller component (None: passive): the native SkyhookController's
        Skyhook, the realisation a LinearController FMU carries (its resources/controller.bin),
        or the Python controller an exported controller FMU carries, still pickled
        (:meth:`host_controller` loads it when trusted).
    transient_s : float
        t_d = T − L_p/V [s]: the comfort window is the period (docs/design.md §3.3, §6.8); the
        default transient for a measured profile.
    controller_inputs : tuple of str
        The carbody outputs the controller component reads (its FMU's inputs).
    fmus, bindings : dict of str
        Component → its FMU and its SSV file in the package (SystemStructure.ssd's ``source``
        of the component and of its ParameterBinding).
    """

    params: VehicleParameters
    sensors: tuple[float, float, float]
    speed_kmh: float
    duration_s: float
    step_s: float
    spectrum: str | None
    seed: int
    period_m: float | None
    max_frequency_hz: float
    profile: TrackProfile | None
    controller: Skyhook | DiscreteRealisation | PickledController | None
    transient_s: float | None
    controller_inputs: tuple[str, ...] = ()
    fmus: dict[str, str] = field(default_factory=dict, compare=False)
    bindings: dict[str, str] = field(default_factory=dict, compare=False)

    def check_trusted(self, trust_python_controller: bool = False) -> None:
        """Refuse to run a package whose controller is pickled Python code unless trusted.

        Raises
        ------
        UntrustedControllerError
            If the controller is a :class:`PickledController` and ``trust_python_controller``
            is false (docs/design.md §9.3).
        """
        if isinstance(self.controller, PickledController):
            self.controller.check_trusted(trust_python_controller)

    def host_controller(self, *, trust_python_controller: bool = False) -> Controller | None:
        """The controller for the host: None (passive), the Skyhook, a fresh SampledController
        of a LinearController FMU's realisation, or the unpickled Python controller (only with
        ``trust_python_controller=True``, see :meth:`check_trusted`)."""
        if isinstance(self.controller, PickledController):
            return self.controller.load(trust_python_controller=trust_python_controller)
        if isinstance(self.controller, DiscreteRealisation):
            return SampledController(self.controller)
        return self.controller

    def track(self) -> TrackProfile:
        """The profile the track FMU plays: the measured one, or the synthesis of
        :func:`~fmu_carbody.cosim.host.run_profile` for this spectrum, seed and period."""
        if self.profile is not None:
            return self.profile
        V = self.speed_kmh / 3.6
        f_max = min(float(self.max_frequency_hz), 0.25 / self.step_s)
        return synthesise_profile(
            self.spectrum,
            required_length(self.params, self.speed_kmh, self.duration_s),
            seed=self.seed,
            shortest_wavelength=V / f_max,
            period=self.period_m,
        )


# ------------------------------------------------------------------ writing
def _fmt(value: float | int) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    return repr(float(value))  # shortest round trip: every reader gets the same bits


def _xml(root: Element) -> bytes:
    indent(root)
    body = tostring(root, encoding="unicode")
    return ('<?xml version="1.0" encoding="UTF-8"?>\n' + body + "\n").encode()


def _ssv(name: str, values: Mapping[str, float | int]) -> bytes:
    for prefix, uri in NS.items():
        register_namespace(prefix, uri)
    root = Element(_q("ssv", "ParameterSet"), {"version": "1.0", "name": name})
    params = SubElement(root, _q("ssv", "Parameters"))
    for key, value in values.items():
        p = SubElement(params, _q("ssv", "Parameter"), {"name": key})
        kind = "Integer" if isinstance(value, int) and not isinstance(value, bool) else "Real"
        if not isinstance(value, int) and not math.isfinite(float(value)):
            # xs:double spells infinity INF; boost (libcosim) and Python read "inf" too.
            SubElement(p, _q("ssv", kind), {"value": "INF" if value > 0 else "-INF"})
        else:
            SubElement(p, _q("ssv", kind), {"value": _fmt(value)})
    return _xml(root)


def _connector(parent: Element, name: str, kind: str) -> None:
    c = SubElement(parent, _q("ssd", "Connector"), {"name": name, "kind": kind})
    SubElement(c, _q("ssc", "Real"))


def _ssd(
    name: str,
    run: dict,
    carbody_outputs: Sequence[str],
    controller_inputs: Sequence[str],
    controller_fmu: str,
) -> bytes:
    for prefix, uri in NS.items():
        register_namespace(prefix, uri)
    root = Element(
        _q("ssd", "SystemStructureDescription"),
        {
            "version": "1.0",
            "name": name,
            "generationTool": f"fmu_carbody {__version__}",
            "description": run["description"],
        },
    )
    system = SubElement(
        root, _q("ssd", "System"), {"name": name, "description": run["description"]}
    )
    elements = SubElement(system, _q("ssd", "Elements"))
    ports = {
        "track": [(n, "output") for n in TRACK_OUTPUTS],
        "carbody": [(n, "input") for n in (v.name for v in INPUTS)]
        + [(n, "output") for n in dict.fromkeys([*carbody_outputs, *controller_inputs])],
        "controller": [(n, "input") for n in controller_inputs] + [(n, "output") for n in FORCES],
    }
    for component, fmu in {**COMPONENTS, "controller": controller_fmu}.items():
        if component == "controller" and not controller_inputs:
            continue
        comp = SubElement(
            elements,
            _q("ssd", "Component"),
            {
                "name": component,
                "source": f"resources/{fmu}",
                "type": "application/x-fmu-sharedlibrary",
            },
        )
        conns = SubElement(comp, _q("ssd", "Connectors"))
        for port, kind in ports[component]:
            _connector(conns, port, kind)
        bindings = SubElement(comp, _q("ssd", "ParameterBindings"))
        SubElement(
            bindings, _q("ssd", "ParameterBinding"), {"source": f"resources/{component}.ssv"}
        )
    links = SubElement(system, _q("ssd", "Connections"))
    for a, ca, b, cb in connections(controller_inputs):
        SubElement(
            links,
            _q("ssd", "Connection"),
            {"startElement": a, "startConnector": ca, "endElement": b, "endConnector": cb},
        )
    exp = SubElement(
        root,
        _q("ssd", "DefaultExperiment"),
        {"startTime": "0.0", "stopTime": _fmt(run["duration_s"])},
    )
    notes = SubElement(exp, _q("ssd", "Annotations"))
    osp = SubElement(notes, _q("ssc", "Annotation"), {"type": "com.opensimulationplatform"})
    algorithm = SubElement(osp, _q("osp", "Algorithm"))
    SubElement(algorithm, _q("osp", "FixedStepAlgorithm"), {"baseStepSize": _fmt(run["step_s"])})
    return _xml(root)


#: Model identifier (and file name) of an exported Python controller in a package.
PYTHON_CONTROLLER = "PythonController"
#: Where an exported controller FMU carries its pickled controller (cosim/export.py).
CONTROLLER_PICKLE = "resources/controller.pickle"
#: How a run opts in to a package's pickled Python controller (API keyword, CLI flag).
TRUST_OPTIONS = (
    "trust_python_controller=True (CLI: fmu-carbody simulate --system PACKAGE --trust-controller)"
)


class UntrustedControllerError(PermissionError):
    """A run of a package with a pickled Python controller that was not trusted."""


def _pickle_globals(blob: bytes) -> tuple[str, ...]:
    """The callables a pickle names (``module.name``), read from its opcodes with
    :mod:`pickletools` — nothing is imported or run. Unpickling imports each module and may
    call what it names."""
    found: list[str] = []
    pushed: list[str | None] = []  # what each pushing opcode put on the stack (strings only)
    memo: dict[int, str | None] = {}
    try:
        for op, arg, _ in pickletools.genops(blob):
            if op.name in ("GLOBAL", "INST"):
                found.append(str(arg).replace(" ", "."))
            elif op.name == "STACK_GLOBAL":
                module, name = [None, None, *pushed][-2:]
                found.append(f"{module}.{name}" if module and name else "<a computed name>")
            if op.name in ("MEMOIZE", "PUT", "BINPUT", "LONG_BINPUT"):  # store the top
                memo[len(memo) if arg is None else int(arg)] = pushed[-1] if pushed else None
            elif op.name in ("GET", "BINGET", "LONG_BINGET"):
                pushed.append(memo.get(int(arg)))
            elif op.stack_after:
                pushed.append(arg if isinstance(arg, str) else None)
    except ValueError as exc:  # not a pickle (pickletools names the opcode)
        found.append(f"<unreadable from there on: {exc}>")
    return tuple(dict.fromkeys(found))


@dataclass(frozen=True)
class PickledController:
    """A Python controller as a package carries it: pickled in its controller FMU, not loaded.

    Unpickling imports the modules the pickle names and may call anything in them, with the
    user's rights: a package is data until a run is told to trust it (docs/design.md §9.3).

    Attributes
    ----------
    package : str
        The ``.ssp`` file.
    entry : str
        The controller FMU in it (its ``resources/controller.pickle``).
    names : tuple of str
        What the pickle names (``module.name``, from its opcodes: :func:`pickletools.genops`).
    data : bytes
        The pickle.
    """

    package: str
    entry: str
    names: tuple[str, ...]
    data: bytes = field(repr=False)

    def __repr__(self) -> str:
        return f"pickled Python controller {', '.join(self.names) or '(names nothing)'}"

    def check_trusted(self, trust_python_controller: bool) -> None:
        """Raise :class:`UntrustedControllerError` unless ``trust_python_controller``."""
        if trust_python_controller is not True:
            raise UntrustedControllerError(
                f"{self.package}: {self.entry} carries a pickled Python controller (it names "
                f"{', '.join(self.names) or 'nothing'}); running the package unpickles and "
                "runs that Python code with your rights, so it runs only if you trust the "
                f"package: pass {TRUST_OPTIONS}"
            )

    def load(self, *, trust_python_controller: bool = False) -> Controller:
        """The controller, unpickled (the same object the FMU unpickles).

        Raises
        ------
        UntrustedControllerError
            Without ``trust_python_controller=True``.
        ValueError
            If it cannot be unpickled here (e.g. a module it names is not importable).
        """
        self.check_trusted(trust_python_controller)
        try:
            return pickle.loads(self.data)
        except Exception as exc:
            raise ValueError(
                f"{self.package}: {self.entry}: {CONTROLLER_PICKLE}: cannot unpickle the "
                f"controller here ({type(exc).__name__}: {exc}); the modules it refers to must "
                "be importable under the names they had when it was exported "
                "(docs/design.md §9.2)"
            ) from None


def _fmu_inputs(fmu: bytes) -> tuple[str, ...]:
    """Names of an FMU's input variables (FMI 2.0 or 3.0), in the order it declares them."""
    with zipfile.ZipFile(io.BytesIO(fmu)) as zf:
        root = fromstring(zf.read("modelDescription.xml"))
    return tuple(
        e.get("name") for e in root.iter() if e.get("causality") == "input" and e.get("name")
    )


#: Carbody outputs the package declares as connectors (recorded by fmpy's SSP master).
RECORDED = (
    "carbody.acc_centre",
    "carbody.acc_bogie1",
    "carbody.acc_bogie2",
    "carbody.vel_bogie1",
    "carbody.vel_bogie2",
)


@dataclass(frozen=True)
class _ControllerChoice:
    """The controller component :func:`write_ssp` packages (:func:`_choose_controller`).

    Attributes
    ----------
    law : Skyhook, callable or None
        The Skyhook law, a Python controller, or None (passive, or a LinearController).
    linear : object or None
        The LinearController FMU's spec (:func:`~.fmus.linear_spec`), else None.
    """

    law: Controller | None
    linear: object | None

    @property
    def native(self) -> bool:
        """True unless the law is a Python controller (exported with pythonfmu)."""
        return self.law is None or isinstance(self.law, Skyhook)

    @property
    def present(self) -> bool:
        """True unless the system is passive (two components)."""
        return self.law is not None or self.linear is not None


def _track_argument(
    track: str | TrackProfile | os.PathLike, profile_units: str | None
) -> str | TrackProfile:
    """The spectrum name, or the measured profile (a file read with ``profile_units``)."""
    if isinstance(track, (str, os.PathLike)) and not isinstance(track, str):
        track = Path(track)
    if isinstance(track, Path):
        from ..track import read_profile

        track = read_profile(track, units=profile_units)
    elif profile_units is not None:
        raise ValueError(f"profile_units = {profile_units!r}: given without a profile file")
    return track


def _choose_controller(controller, step_s: float) -> _ControllerChoice:
    """The controller argument of :func:`write_ssp` as a component, refusing other values."""
    from ..fmu.native import controller as _controller

    linear = _linear_controller_spec(controller, step_s)
    if linear is not None:
        controller = None
    if controller == "skyhook":
        controller = Skyhook(_controller.DEFAULT_GAIN, _controller.DEFAULT_FORCE_LIMIT)
    if isinstance(controller, str) or (controller is not None and not callable(controller)):
        raise ValueError(
            f"controller = {controller!r}: give a Skyhook (the native SkyhookController), "
            "'skyhook', None, or a Python controller (t, outputs) -> (F1, F2), which is "
            "exported with fmu_carbody.cosim.export_controller"
        )
    return _ControllerChoice(controller, linear)


def _controller_fmu(
    choice: _ControllerChoice, cache_root: str | os.PathLike | None
) -> tuple[bytes, str, tuple[str, ...]] | None:
    """The controller component's FMU, its file name and its inputs; None when passive."""
    if choice.linear is not None:
        linear = choice.linear
        data = Path(package.ensure(linear, 2, cache_root)).read_bytes()
        inputs = tuple(v.name for v in linear.variables() if v.causality == "input")
        return data, f"{_linear.MODEL_IDENTIFIER}.fmu", inputs
    if choice.law is not None and choice.native:
        data = Path(ensure_skyhook_fmu(2, cache_root)).read_bytes()
        return data, COMPONENTS["controller"], VELOCITIES
    if choice.law is not None:
        from ..cosim.export import export_controller

        with tempfile.TemporaryDirectory(prefix="fmu_carbody_ssp_") as tmp:
            exported = export_controller(choice.law, tmp, name=PYTHON_CONTROLLER)
            data = Path(exported).read_bytes()
        return data, f"{PYTHON_CONTROLLER}.fmu", _fmu_inputs(data)
    return None


def _law_text(choice: _ControllerChoice) -> str:
    """The controller in the package's description."""
    if choice.linear is not None:
        return choice.linear.description.split(";")[0]
    if choice.law is None:
        return "passive"
    if choice.native:
        return f"skyhook c = {choice.law.gain:g} N s/m, F_max = {choice.law.force_limit:g} N"
    return f"Python controller {choice.law!r}"


def write_ssp(
    out: str | os.PathLike = "dist/ActiveRide.ssp",
    *,
    params: VehicleParameters | None = None,
    speed_kmh: float = 200.0,
    duration_s: float = 60.0,
    step_s: float = 1e-3,
    track: str | TrackProfile | os.PathLike = "german_high",
    seed: int = 0,
    controller: Controller | str | None = "skyhook",
    sensors: Sequence[float] | None = None,
    max_frequency_hz: float = DEFAULT_MAX_FREQUENCY_HZ,
    transient_s: float | None = None,
    profile_units: str | None = None,
    cache_root: str | os.PathLike | None = None,
) -> Path:
    """Write the SSP package of a run (atomically) and return its path.

    Parameters
    ----------
    out : path
        The ``.ssp`` file (its folder is created).
    params, speed_kmh, duration_s, step_s, seed, sensors, max_frequency_hz, transient_s
        As :func:`fmu_carbody.cosim.host.simulate`.
    track : str, TrackProfile or path
        A spectrum name, or a measured profile (a TrackProfile or a CSV file, read with
        ``profile_units``): the package's track FMU is then a profile build.
    controller : Skyhook, "skyhook", LinearController, path, callable or None
        The controller component: a Skyhook law, as the native SkyhookController
        (``"skyhook"``: 40 kN s/m, 10 kN, the CLI's defaults); a LinearController (discretised
        at ``step_s``) or a ctrl.json file (``pathlib.Path``; its realisation's step must be
        ``step_s``), as the native LinearController (docs/design.md §9.2); any other
        controller of the host's protocol, exported with
        :func:`~fmu_carbody.cosim.export_controller` as ``resources/PythonController.fmu``
        (its inputs: its ``required_outputs``; its Python requirement: docs/design.md §9.2);
        or None for a passive system of two components.
    cache_root : path, optional
        FMU cache (default: the user cache); the FMUs are built once per source digest.

    Raises
    ------
    ValueError
        Naming a bad argument (the checks of :func:`~fmu_carbody.cosim.host.check_run`, the
        track FMU's, the controller's, and export_controller's for a Python controller).
    """
    params = VehicleParameters() if params is None else params
    track = _track_argument(track, profile_units)
    check_run(params, speed_kmh, duration_s, step_s, track)
    choice = _choose_controller(controller, step_s)
    values = {
        "track": track_parameters(
            params,
            speed_kmh,
            duration_s,
            step_s,
            track,
            seed,
            max_frequency_hz=max_frequency_hz,
            transient_s=transient_s,
        ),
        "carbody": carbody_parameters(params, sensors),
    }
    if choice.present:
        law = choice.law
        values["controller"] = skyhook_parameters(law) if law and choice.native else {}
    profile = track if isinstance(track, TrackProfile) else None
    fmus = {
        "track": Path(ensure_track_fmu(2, cache_root, profile=profile)).read_bytes(),
        # A carbody description: its carbody build, cached by digest (docs/design.md §9.3).
        "carbody": Path(ensure_fmu(cache_root=cache_root, carbody=params.carbody)).read_bytes(),
    }
    sources = dict(COMPONENTS)
    controller_inputs: tuple[str, ...] = ()
    component = _controller_fmu(choice, cache_root)
    if component is not None:
        fmus["controller"], sources["controller"], controller_inputs = component
    what = "measured profile" if profile is not None else f"{track} track, seed {seed}"
    run = {
        "duration_s": float(duration_s),
        "step_s": float(step_s),
        "description": (
            f"fmu_carbody active suspension: {what} at {float(speed_kmh):g} km/h, "
            f"{_law_text(choice)}; {float(duration_s):g} s at {float(step_s):g} s"
        ),
    }
    target = Path(out)
    target.parent.mkdir(parents=True, exist_ok=True)
    name = target.stem or "ActiveRide"
    files = {
        "SystemStructure.ssd": _ssd(name, run, RECORDED, controller_inputs, sources["controller"]),
        **{f"resources/{c}.ssv": _ssv(name, v) for c, v in values.items()},
        **{f"resources/{sources[c]}": data for c, data in fmus.items()},
    }
    with atomic_write(target, "wb") as fh:
        write_zip(fh, files)  # equal runs, equal package bytes (docs/design.md §9.3)
    return target


def _linear_controller_spec(controller, step_s: float):
    """The LinearController FMU's spec of a LinearController or a ctrl.json path, else None."""
    if isinstance(controller, LinearController):
        return linear_spec(controller, step_s)
    if not isinstance(controller, os.PathLike):
        return None
    spec = linear_spec(controller)
    table = _linear.read_controller_resource(
        spec.resources[_linear.RESOURCE],
        [v.name for v in spec.variables() if v.causality == "input"],
        str(controller),
    )
    if not math.isclose(table.step_s, step_s, rel_tol=1e-12, abs_tol=0.0):
        raise ValueError(
            f"{controller}: the controller's discrete realisation is at {table.step_s!r} s, the "
            f"run's step is step_s = {step_s!r} s; design it at the run's step "
            "(fmu-carbody control design --step)"
        )
    return spec


# ------------------------------------------------------------------ reading
def validate_ssd(ssd: bytes) -> None:
    """Validate ``SystemStructure.ssd`` against the SSP 1.0 schema fmpy ships.

    Raises
    ------
    ValueError
        With the schema's messages (line, column, rule), or the parser's if it is not
        well-formed XML.
    """
    import fmpy.ssp
    from lxml import etree

    schema_dir = Path(fmpy.ssp.__file__).resolve().parent / "schema"
    schema = etree.XMLSchema(file=str(schema_dir / "SystemStructureDescription.xsd"))
    try:
        root = etree.fromstring(ssd)
    except etree.XMLSyntaxError as exc:
        raise ValueError(f"SystemStructure.ssd is not well-formed XML: {exc}") from None
    if not schema.validate(root):
        lines = "; ".join(f"line {e.line}: {e.message}" for e in schema.error_log)
        raise ValueError(f"SystemStructure.ssd does not validate against SSP 1.0: {lines}")


def ssv_values(ssv: bytes, where: str) -> dict[str, float | int]:
    """The parameter values of an SSV file (SSP 1.0 ``ParameterValues``).

    Parameters
    ----------
    ssv : bytes
        The file's content.
    where : str
        Its name in errors (e.g. the package and the entry).

    Returns
    -------
    dict
        Parameter name → value: a float for ``ssv:Real`` (``INF`` read as infinity), an int
        for ``ssv:Integer``.

    Raises
    ------
    ValueError
        Naming ``where`` and the parameter, for XML that is not well-formed or a value that
        is not a number of its type.
    """
    try:
        root = fromstring(ssv)
    except ParseError as exc:
        raise ValueError(f"{where}: not well-formed XML: {exc}") from None
    out: dict[str, float | int] = {}
    for p in root.iter(_q("ssv", "Parameter")):
        real, integer = p.find(_q("ssv", "Real")), p.find(_q("ssv", "Integer"))
        name = p.get("name")
        try:
            if real is not None:
                text = real.get("value", "")
                out[name] = float(text.replace("INF", "inf"))
            elif integer is not None:
                out[name] = int(integer.get("value", ""))
            else:
                raise ValueError("not a Real or Integer")
        except ValueError as exc:
            raise ValueError(f"{where}: parameter {name!r}: {exc}") from None
    return out


def _structure(root: Element, where: str) -> tuple[dict[str, str], dict[str, str], list]:
    """The SSD's components: name → FMU entry (its ``source``) and name → SSV entry (its one
    ParameterBinding's ``source``), and its connections (as :func:`connections` lists them)."""
    fmus: dict[str, str] = {}
    bindings: dict[str, str] = {}
    for comp in root.iter(_q("ssd", "Component")):
        name = comp.get("name")
        if name not in COMPONENTS:
            raise ValueError(
                f"{where}: component {name!r}: this system has the components "
                f"{', '.join(COMPONENTS)}"
            )
        if name in fmus:
            raise ValueError(f"{where}: component {name!r} is declared twice")
        fmus[name] = comp.get("source", "")
        sources = [b.get("source") for b in comp.iter(_q("ssd", "ParameterBinding"))]
        if len(sources) != 1 or not sources[0]:
            raise ValueError(
                f"{where}: component {name!r} has {len(sources)} parameter binding(s) "
                f"{sources}: the host reads its values from one SSV file (source=...)"
            )
        bindings[name] = sources[0]
    for name in ("track", "carbody"):
        if name not in fmus:
            raise ValueError(f"{where}: declares no {name!r} component")
    got = [
        (c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
        for c in root.iter(_q("ssd", "Connection"))
    ]
    return fmus, bindings, got


def _check_connections(got: list, controller_inputs: Sequence[str], fmus, where: str) -> None:
    """The SSD's connections must be those of :func:`connections` for its components (the
    controller's: from the carbody outputs its FMU takes as inputs)."""
    want = connections(controller_inputs)
    if sorted(got) != sorted(want):
        missing = [f"{a}: {ca} → {b}: {cb}" for a, ca, b, cb in want if (a, ca, b, cb) not in got]
        extra = [f"{a}: {ca} → {b}: {cb}" for a, ca, b, cb in got if (a, ca, b, cb) not in want]
        extra += [
            f"{a}: {ca} → {b}: {cb} (twice)"
            for a, ca, b, cb in want
            if got.count((a, ca, b, cb)) > 1
        ]
        raise ValueError(
            f"{where}: the connections differ from those of the components "
            f"{', '.join(fmus)} (docs/design.md §9.3): missing {missing or 'none'}, "
            f"unexpected {extra or 'none'}"
        )


def _check_track_values(t: Mapping[str, float | int], where: str) -> None:
    """The track SSV's run values, as the track FMU checks them (docs/design.md §9.1), named
    by their FMU parameter so the error points into the file."""
    for key, rule in (
        ("vehicle.speed", "must be a positive, finite speed in km/h"),
        ("track.step", "must be a positive, finite step in s"),
        ("track.period", "must be a positive, finite length in m"),
        ("track.max_frequency", "must be a positive, finite frequency in Hz"),
    ):
        value = t.get(key, 1.0)
        if not (math.isfinite(value) and value > 0):
            raise ValueError(f"{where}: {key} = {value!r}: {rule}")
    seed = t.get("track.seed", 0)
    if not isinstance(seed, int) or not 0 <= seed <= 2**31 - 1:
        raise ValueError(
            f"{where}: track.seed = {seed!r}: must be an Integer in 0..2^31 - 1 (the FMU's "
            "track.seed)"
        )


def _check_fmu(data: bytes, where: str, component: str) -> None:
    """An FMU entry is a zip with a modelDescription.xml (what every runner opens first)."""
    import zlib

    try:
        with zipfile.ZipFile(io.BytesIO(data)) as fmu:
            if "modelDescription.xml" not in fmu.namelist():
                raise ValueError(
                    f"{where}: the {component} component's FMU has no modelDescription.xml"
                )
            if fmu.testzip() is not None:
                raise ValueError(f"{where}: the {component} component's FMU is damaged")
    except (zipfile.BadZipFile, EOFError, zlib.error):
        raise ValueError(
            f"{where}: the {component} component's FMU is not an FMU (not a zip file)"
        ) from None


#: Where a LinearController FMU carries its realisation (fmu/native/linear/spec.py).
LINEAR_TABLE = f"resources/{_linear.RESOURCE}"


def _realisation(table: bytes, inputs: Sequence[str], where: str) -> DiscreteRealisation:
    """The realisation in a LinearController FMU's table, as the control layer's object."""
    t = _linear.read_controller_resource(table, inputs, f"{where}: {LINEAR_TABLE}")
    try:
        return DiscreteRealisation(
            t.A, t.B, t.C, t.D, t.step_s, t.inputs, force_limit=t.force_limit
        )
    except ValueError as exc:
        raise ValueError(f"{where}: {LINEAR_TABLE}: {exc}") from None


def _carried_carbody(fmu: bytes) -> bytes | None:
    """The carbody FMU's ``resources/carbody.bin`` (a carbody build), else None."""
    with zipfile.ZipFile(io.BytesIO(fmu)) as inner:
        name = f"resources/{CARBODY_RESOURCE}"
        return inner.read(name) if name in inner.namelist() else None


def _vehicle(
    values: Mapping[str, float | int], carried: bytes | None, where: str, fmu: str
) -> tuple[VehicleParameters, tuple[float, ...]]:
    """The vehicle and sensor positions [m] of the carbody SSV; for a carbody build, with the
    description its FMU carries (what every master runs, docs/design.md §9.3), whose own
    parameters the SSV must not set (they are calculated there)."""
    try:
        params, sensors = parameters_from_values(values)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    if carried is None:
        return params, sensors
    fixed = [k for k in values if k in CARBODY_FIXED]
    if fixed:
        raise ValueError(
            f"{where}: {fixed[0]} = {values[fixed[0]]!r}: the carbody FMU is a carbody build, "
            f"whose {fixed[0]} is calculated from its resources/{CARBODY_RESOURCE}, not set"
        )
    carbody = read_carbody_resource(carried, f"{fmu}: resources/{CARBODY_RESOURCE}")
    try:
        params = params.with_carbody(carbody)
    except ValueError as exc:
        raise ValueError(f"{where}: {exc}") from None
    start = default_parameter_values()
    fractions = [float(values.get(p.name, start[p.name])) for p in SENSOR_FRACTIONS]
    return params, tuple(f * carbody.length for f in fractions)


@dataclass(frozen=True)
class _Archive:
    """What :func:`read_ssp` takes from a package's archive (:func:`_read_archive`), checked.

    Attributes
    ----------
    root : Element
        SystemStructure.ssd, validated against SSP 1.0.
    fmus, bindings : dict of str
        Component → its FMU and its SSV file (as :func:`_structure` reads them).
    carried : bytes or None
        The carbody FMU's ``resources/carbody.bin`` (a carbody build).
    controller_inputs : tuple of str
        The controller FMU's inputs (empty without a controller component).
    pickle, table : bytes or None
        The controller FMU's pickled Python controller and its LinearController table.
    ssv : dict
        Component → its SSV values (:func:`ssv_values`).
    csv : bytes or None
        The measured profile: the package's or the track FMU's ``resources/profile.csv``.
    """

    root: Element
    fmus: dict[str, str]
    bindings: dict[str, str]
    carried: bytes | None
    controller_inputs: tuple[str, ...]
    pickle: bytes | None
    table: bytes | None
    ssv: dict[str, dict[str, float | int]]
    csv: bytes | None


@dataclass(frozen=True)
class _TrackRun:
    """The track run of a package (:func:`_track_run`): the spectrum's name (None for the
    measured profile), V [km/h], the profile, L_p [m] and t_d [s] of a synthesis."""

    spectrum: str | None
    speed_kmh: float
    profile: TrackProfile | None
    period_m: float | None
    transient_s: float | None


def _read_ssd(zf: zipfile.ZipFile, names: set[str], path: Path) -> Element:
    """SystemStructure.ssd of the archive, validated against SSP 1.0."""
    if "SystemStructure.ssd" not in names:
        raise ValueError(f"{path}: not an SSP archive (no SystemStructure.ssd)")
    ssd = zf.read("SystemStructure.ssd")
    try:
        validate_ssd(ssd)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None
    return fromstring(ssd)


def _controller_entries(
    zf: zipfile.ZipFile, fmus: Mapping[str, str], path: Path
) -> tuple[tuple[str, ...], bytes | None, bytes | None]:
    """The controller FMU's inputs, pickle and LinearController table (none without one)."""
    controller_inputs: tuple[str, ...] = ()
    blob = table = None
    if "controller" in fmus:
        controller_fmu = zf.read(fmus["controller"])
        controller_inputs = _fmu_inputs(controller_fmu)
        with zipfile.ZipFile(io.BytesIO(controller_fmu)) as inner:
            if CONTROLLER_PICKLE in inner.namelist():
                blob = inner.read(CONTROLLER_PICKLE)
            if LINEAR_TABLE in inner.namelist():
                table = inner.read(LINEAR_TABLE)
        if not controller_inputs:
            raise ValueError(
                f"{path}: {fmus['controller']}: the controller component's FMU has no "
                "inputs (a controller reads carbody outputs)"
            )
    return controller_inputs, blob, table


def _profile_csv(zf: zipfile.ZipFile, names: set[str], track_fmu: str) -> bytes | None:
    """The measured profile: the package's ``resources/profile.csv``, else the track FMU's."""
    entry = f"resources/{PROFILE_CSV}"
    if entry in names:
        return zf.read(entry)
    with zipfile.ZipFile(io.BytesIO(zf.read(track_fmu))) as inner:
        return inner.read(entry) if entry in inner.namelist() else None


def _read_archive(path: Path) -> _Archive:
    """Read and check the archive: its SSD, the components' FMUs and SSV files (declared,
    present, no stray ones), the connections, the controller's entries and the profile."""
    try:
        with zipfile.ZipFile(path) as zf:
            names = set(zf.namelist())
            root = _read_ssd(zf, names, path)
            fmus, bindings, got = _structure(root, f"{path}: SystemStructure.ssd")
            for c in fmus:
                for entry, what in ((fmus[c], "FMU"), (bindings[c], "SSV file")):
                    if entry not in names:
                        raise ValueError(
                            f"{path}: {entry}: the {c} component's {what} (SystemStructure.ssd) "
                            "is not in the package"
                        )
            for c, entry in fmus.items():
                _check_fmu(zf.read(entry), f"{path}: {entry}", c)
            carried = _carried_carbody(zf.read(fmus["carbody"]))
            controller_inputs, blob, table = _controller_entries(zf, fmus, path)
            _check_connections(got, controller_inputs, fmus, f"{path}: SystemStructure.ssd")
            used = set(fmus.values()) | set(bindings.values())
            for entry in sorted(names - used):
                if entry.lower().endswith((".fmu", ".ssv")):
                    raise ValueError(
                        f"{path}: {entry}: belongs to no component of SystemStructure.ssd "
                        f"(components: {', '.join(f'{c} = {fmus[c]}' for c in fmus)})"
                    )
            ssv = {c: ssv_values(zf.read(bindings[c]), f"{path}: {bindings[c]}") for c in fmus}
            csv = _profile_csv(zf, names, fmus["track"])
    except zipfile.BadZipFile:
        raise ValueError(f"{path}: not an SSP archive (not a zip file)") from None
    return _Archive(root, fmus, bindings, carried, controller_inputs, blob, table, ssv, csv)


def _duration(root: Element, path: Path) -> float:
    """T = stopTime − startTime [s] of the SSD's DefaultExperiment (finite, positive)."""
    exp = root.find(_q("ssd", "DefaultExperiment"))
    if exp is None or exp.get("stopTime") is None:
        raise ValueError(f"{path}: SystemStructure.ssd has no DefaultExperiment stopTime")
    times = {}
    for key, default in (("startTime", "0"), ("stopTime", None)):
        text = exp.get(key, default)
        try:
            times[key] = float(text)
        except ValueError:
            times[key] = math.nan
        if not math.isfinite(times[key]):
            raise ValueError(
                f"{path}: SystemStructure.ssd: DefaultExperiment {key} = {text!r}: must be a "
                "finite time in s"
            )
    duration = times["stopTime"] - times["startTime"]
    if not duration > 0:
        raise ValueError(
            f"{path}: SystemStructure.ssd: DefaultExperiment stopTime = {times['stopTime']!r}: "
            f"must be after startTime = {times['startTime']!r} s"
        )
    return duration


def _step(root: Element, t: Mapping[str, float | int], track_ssv: str, path: Path) -> float:
    """h [s]: the OSP annotation's baseStepSize, which must be track.step; else track.step."""
    step_el = root.find(f".//{_q('osp', 'FixedStepAlgorithm')}")
    track_step = float(t.get("track.step", _TRACK_DEFAULTS["track.step"]))
    step = track_step
    if step_el is not None:
        text = step_el.get("baseStepSize", "")
        try:
            step = float(text)
        except ValueError:
            raise ValueError(
                f"{path}: SystemStructure.ssd: baseStepSize = {text!r}: not a number (s)"
            ) from None
        # The track FMU's chord slope track.dz is over track.step: a master stepping with
        # another h feeds the carbody the slope of the wrong chord (docs/design.md §9.1).
        if not math.isclose(step, track_step, rel_tol=1e-12, abs_tol=0.0):
            raise ValueError(
                f"{path}: SystemStructure.ssd's step baseStepSize = {step!r} s differs from "
                f"track.step = {track_step!r} s in {track_ssv}: the track's chord slope "
                "track.dz is over track.step, so both must be the master's step"
            )
    return step


def _check_geometry(t: Mapping[str, float | int], params: VehicleParameters, path: Path) -> None:
    """The track's bogie geometry, where its SSV sets it, must be the carbody's."""
    for key, value in (
        ("bogie.half_spacing", params.bogie_half_spacing),
        ("bogie.half_wheelbase", params.half_wheelbase),
    ):
        if key in t and t[key] != value:
            raise ValueError(
                f"{path}: the track's {key} = {t[key]!r} differs from the carbody's {value!r}"
            )


def _track_run(
    archive: _Archive,
    params: VehicleParameters,
    duration: float,
    step: float,
    path: Path,
) -> _TrackRun:
    """The track run: the spectrum code, V, the run's check, and the measured profile or
    the period and transient of a synthesis (docs/design.md §3.3, §6.8)."""
    t = archive.ssv["track"]
    where = f"{path}: {archive.bindings['track']}"
    code = int(t.get("track.spectrum", 1))
    names_by_code = {v: k for k, v in _track.SPECTRUM_CODES.items()}
    if code != _track.MEASURED_CODE and code not in names_by_code:
        raise ValueError(f"{where}: track.spectrum = {code}: unknown code")
    speed = float(t.get("vehicle.speed", _TRACK_DEFAULTS["vehicle.speed"]))
    try:
        check_run(params, speed, duration, step)
    except ValueError as exc:
        raise ValueError(
            f"{path}: SystemStructure.ssd: DefaultExperiment stopTime - startTime = "
            f"{duration!r} s: must be a whole number of steps of {step!r} s"
        ) from exc
    profile = None
    period = None
    transient = None
    if code == _track.MEASURED_CODE:
        if archive.csv is None:
            raise ValueError(
                f"{path}: track.spectrum = 0 (measured profile), but the track FMU carries no "
                f"resources/{PROFILE_CSV}"
            )
        profile = read_profile_resource(archive.csv, f"{path}: measured profile")
        try:
            check_run(params, speed, duration, step, profile)
        except ValueError as exc:
            raise ValueError(f"{where}: vehicle.speed = {speed!r} km/h: {exc}") from None
    else:
        period = float(t.get("track.period", _track.DEFAULT_PERIOD_M))
        transient = duration - period / (speed / 3.6)
        if transient < 0:
            raise ValueError(
                f"{where}: track.period = {period!r} m: the comfort window, one period at "
                f"vehicle.speed = {speed!r} km/h ({period / (speed / 3.6):.6g} s), must fit in "
                f"the run's {duration!r} s (DefaultExperiment)"
            )
    return _TrackRun(names_by_code.get(code), speed, profile, period, transient)


def _controller_law(
    archive: _Archive, step: float, path: Path
) -> Skyhook | DiscreteRealisation | PickledController | None:
    """The controller component's law: a LinearController's realisation (at the package's
    step), a pickled Python controller (not loaded), a Skyhook, or None (passive)."""
    fmus, bindings = archive.fmus, archive.bindings
    controller: Skyhook | DiscreteRealisation | PickledController | None = None
    if archive.table is not None:
        controller = _realisation(
            archive.table, archive.controller_inputs, f"{path}: {fmus['controller']}"
        )
        if not math.isclose(controller.step_s, step, rel_tol=1e-12, abs_tol=0.0):
            raise ValueError(
                f"{path}: {fmus['controller']}: the controller's step {controller.step_s!r} s "
                f"is not the package's step {step!r} s"
            )
    elif archive.pickle is not None:
        # An exported Python controller (cosim/export.py): kept pickled, never loaded here —
        # unpickling runs the package's code (docs/design.md §9.3).
        controller = PickledController(
            str(path), fmus["controller"], _pickle_globals(archive.pickle), archive.pickle
        )
    elif "controller" in archive.ssv:
        c = archive.ssv["controller"]
        try:
            controller = Skyhook(
                float(c.get("skyhook.gain", 40e3)), float(c.get("skyhook.force_limit", 10e3))
            )
        except ValueError as exc:  # Skyhook names its field: gain or force_limit
            raise ValueError(f"{path}: {bindings['controller']}: skyhook.{exc}") from None
    return controller


def read_ssp(path: str | os.PathLike) -> SystemRun:
    """The run a package describes (its SSV values and default experiment), for the host.

    The components, their FMUs and their SSV files are those SystemStructure.ssd declares
    (docs/design.md §9.3): a track and a carbody, optionally a controller, each with one
    ParameterBinding; the connections those of :func:`connections`. Nothing in the package
    is unpickled, imported or run: a Python controller is returned as a
    :class:`PickledController` (docs/design.md §9.3).

    Raises
    ------
    ValueError
        Naming the file, the entry and the problem: not a zip, no or an invalid
        SystemStructure.ssd, an unknown component, connections other than the system's, a
        declared FMU or SSV file missing, an FMU or SSV file of no component, an unknown
        spectrum code, invalid vehicle parameters, or track geometry that differs from the
        carbody's.
    """
    path = Path(path)
    archive = _read_archive(path)
    duration = _duration(archive.root, path)
    t = archive.ssv["track"]
    _check_track_values(t, f"{path}: {archive.bindings['track']}")
    step = _step(archive.root, t, archive.bindings["track"], path)
    params, sensors = _vehicle(
        archive.ssv["carbody"],
        archive.carried,
        f"{path}: {archive.bindings['carbody']}",
        f"{path}: {archive.fmus['carbody']}",
    )
    _check_geometry(t, params, path)
    run = _track_run(archive, params, duration, step, path)
    controller = _controller_law(archive, step, path)
    return SystemRun(
        params=params,
        sensors=tuple(sensors),  # type: ignore[arg-type]
        speed_kmh=run.speed_kmh,
        duration_s=duration,
        step_s=step,
        spectrum=run.spectrum,
        seed=int(t.get("track.seed", 0)),
        period_m=run.period_m,
        max_frequency_hz=float(t.get("track.max_frequency", DEFAULT_MAX_FREQUENCY_HZ)),
        profile=run.profile,
        controller=controller,
        transient_s=run.transient_s,
        controller_inputs=archive.controller_inputs,
        fmus=archive.fmus,
        bindings=archive.bindings,
    )
