"""Any Python controller as a co-simulation FMU (pythonfmu), for FMI tools (docs/design.md §9.2).

:func:`export_controller` turns a controller of the host's protocol, ``controller(t, outputs)
-> (F_1, F_2)`` (:mod:`fmu_carbody.cosim.control`), into an FMI 2.0 co-simulation FMU whose
inputs are the CarbodyVertical outputs it reads and whose outputs are ``actuator.force[1]`` and
``actuator.force[2]`` [N]. The FMU has the timing of the native SkyhookController: a sampled
controller whose outputs at t_{k+1} are ``controller(t_k, inputs at t_k)`` (computed in
``fmi2DoStep``, held over the step; no direct feedthrough), and after exit-initialisation
``controller(t_start, inputs set then)``. In a fixed-step Jacobi master it therefore acts with
the one-step delay that :func:`~fmu_carbody.cosim.host.simulate` reproduces with
``controller_delay_steps=1``.

**Python requirement.** The controller travels pickled (standard :mod:`pickle`) in the FMU's
``resources/controller.pickle``; the FMU runs pythonfmu's embedded-interpreter binary (Linux
and Windows x86_64, as pythonfmu ships them). The target therefore needs Python with
pythonfmu's runtime requirements and **every module the pickle refers to importable under the
same name**: the controller's class (or function) must be defined at module level in an
importable module (not in ``__main__`` or a notebook cell, not a lambda or closure), with the
packages it uses installed — for :class:`~fmu_carbody.cosim.control.Skyhook`, ``fmu_carbody``
itself. The native ``SkyhookController.fmu`` (:mod:`fmu_carbody.fmu.native.controller`) needs
no Python at all. Whoever runs the FMU runs the pickled code; fmu_carbody reads a package that
holds one without unpickling it, and runs it only when trusted (docs/design.md §9.3).

**Errors.** pythonfmu can only answer OK, Discard or Fatal (docs/design.md §6.5). A controller
that cannot be unpickled, raises, or returns anything but two finite forces is logged as an
error naming the cause, and every step from then on returns Discard; no exception leaves a
callback.
"""

from __future__ import annotations

import contextlib
import keyword
import math
import os
import pickle
import re
import sys
import tempfile
import zipfile
from collections.abc import Sequence
from pathlib import Path

from .. import __version__
from ..atomic import atomic_write
from ..fmu.archive import reproducible_pythonfmu, write_zip
from ..fmu.interface import output_maps
from ..fmu.pythonfmu_workarounds import script_module_patch
from ..model.vehicle import VerticalVehicle

__all__ = ["CONTROLLER_OUTPUTS", "carbody_output_names", "export_controller"]

#: The exported FMU's outputs, the CarbodyVertical inputs of the same names.
CONTROLLER_OUTPUTS = ("actuator.force[1]", "actuator.force[2]")
_PICKLE = "controller.pickle"


def carbody_output_names() -> tuple[str, ...]:
    """Names (and units) a controller FMU may read: the CarbodyVertical outputs."""
    return tuple(o.name for o in _outputs())


def _outputs():
    # Names and units do not depend on the vehicle (docs/design.md §6.1).
    return output_maps(VerticalVehicle(), (0.0, 12.25, 24.5))


_SCRIPT = '''"""pythonfmu slave of a controller exported by fmu_carbody {version}
(fmu_carbody.cosim.export.export_controller; docs/design.md §9.2)."""
import math as _math
import pickle as _pickle
import sys as _sys
import types as _types
from pathlib import Path as _Path

from pythonfmu import DefaultExperiment, Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.enums import Fmi2Initial, Fmi2Status

INPUTS = {inputs!r}
UNITS = {units!r}
OUTPUTS = {outputs!r}


def _escape(msg):
    return str(msg).replace("%", "%%")


class _UnitReal(Real):
    def __init__(self, name, unit, **kwargs):
        super().__init__(name, **kwargs)
        self.unit = unit

    def to_xml(self):
        node = super().to_xml()
        node.find("Real").set("unit", self.unit)
        return node


class {name}(Fmi2Slave):
    """A Python controller (t, outputs) -> (F1, F2), sampled at the communication points."""

    author = "fmu_carbody"
    description = {description!r}
    license = "MIT"
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=60.0, step_size=1e-3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self._u = dict.fromkeys(INPUTS, 0.0)
        self._f = [0.0, 0.0]
        self._t0 = 0.0
        self._failed = None
        self._controller = None
        for name in INPUTS:
            self.register_variable(
                _UnitReal(
                    name,
                    UNITS[name],
                    causality=Fmi2Causality.input,
                    variability=Fmi2Variability.continuous,
                    start=0.0,
                    description="CarbodyVertical output " + name,
                    getter=lambda n=name: self._u[n],
                    setter=lambda v, n=name: self._u.__setitem__(n, float(v)),
                ),
                nested=False,
            )
        for j, name in enumerate(OUTPUTS):
            self.register_variable(
                _UnitReal(
                    name,
                    "N",
                    causality=Fmi2Causality.output,
                    variability=Fmi2Variability.continuous,
                    initial=Fmi2Initial.calculated,
                    description="actuator force: the controller at the previous communication "
                    "point",
                    getter=lambda j=j: self._f[j],
                ),
                nested=False,
            )
        try:
            with open(_Path(self.resources) / {pickle!r}, "rb") as fh:
                self._controller = _pickle.load(fh)
        except Exception as exc:
            self._failed = (
                "the controller in resources/{pickle} cannot be unpickled: "
                + type(exc).__name__ + ": " + str(exc)
                + " (the target needs Python with the controller's modules importable)"
            )

    def to_xml(self, model_options=None):
        # Units, and the true structure: outputs depend on no input in step mode (sampled);
        # at initialisation on the inputs (no dependencies attribute: all knowns).
        from xml.etree.ElementTree import Element, SubElement

        root = super().to_xml(model_options or {{}})
        units = Element("UnitDefinitions")
        for unit, exps in (("m", {{"m": 1}}), ("m/s", {{"m": 1, "s": -1}}),
                           ("m/s2", {{"m": 1, "s": -2}}), ("rad", {{"rad": 1}}),
                           ("N", {{"kg": 1, "m": 1, "s": -2}})):
            if unit in set(UNITS.values()) | {{"N"}}:
                u = SubElement(units, "Unit", {{"name": unit}})
                SubElement(u, "BaseUnit", {{k: str(v) for k, v in exps.items()}})
        cs = root.find("CoSimulation")
        root.insert(list(root).index(cs) + 1, units)
        structure = root.find("ModelStructure")
        for child in list(structure):
            structure.remove(child)
        index = {{vr: i + 1 for i, vr in enumerate(self.vars)}}
        outputs = SubElement(structure, "Outputs")
        initial = SubElement(structure, "InitialUnknowns")
        for vr, var in self.vars.items():
            if var.name in OUTPUTS:
                SubElement(outputs, "Unknown", {{"index": str(index[vr]), "dependencies": ""}})
                SubElement(initial, "Unknown", {{"index": str(index[vr])}})
        return root

    def _error(self, msg):
        try:
            self.log(_escape(msg), Fmi2Status.error)
        except Exception:
            pass

    def _law(self, t):
        """The controller's forces at t with the inputs as set; None (logged) on failure."""
        if self._failed is not None:
            return None
        try:
            forces = self._controller(float(t), dict(self._u))
            f1, f2 = (float(f) for f in forces)
        except Exception as exc:
            self._failed = (
                "the controller failed at t = " + repr(float(t)) + " s: "
                + type(exc).__name__ + ": " + str(exc)
                + " (it must return two forces (F1, F2) in N)"
            )
            return None
        if not (_math.isfinite(f1) and _math.isfinite(f2)):
            self._failed = (
                "the controller returned non-finite forces " + repr((f1, f2))
                + " at t = " + repr(float(t)) + " s"
            )
            return None
        return [f1, f2]

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._t0 = float(start_time)

    def exit_initialization_mode(self):
        forces = self._law(self._t0)
        if forces is None:
            self._error("ExitInitializationMode: " + self._failed + "; every step is refused")
        else:
            self._f = forces

    def do_step(self, current_time, step_size):
        for name, value in self._u.items():
            if not _math.isfinite(value):
                self._error(
                    "DoStep at t = " + repr(current_time) + " s refused: non-finite input "
                    + name + " = " + repr(value)
                )
                return False
        forces = self._law(current_time)
        if forces is None:
            self._error("DoStep at t = " + repr(current_time) + " s refused: " + self._failed)
            return False
        self._f = forces
        return True
'''


def _check_name(name: str) -> str:
    if not (isinstance(name, str) and name.isidentifier() and not keyword.iskeyword(name)):
        raise ValueError(
            f"name = {name!r}: the FMU's model identifier must be a Python identifier "
            "(letters, digits, underscores; not starting with a digit)"
        )
    if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", name):
        raise ValueError(f"name = {name!r}: use ASCII letters, digits and underscores")
    return name


def export_controller(
    controller,
    out_dir: str | os.PathLike = "dist",
    inputs: Sequence[str] | None = None,
    *,
    name: str = "PythonController",
) -> Path:
    """Export ``controller(t, outputs) -> (F_1, F_2)`` as ``out_dir/<name>.fmu`` (pythonfmu).

    Parameters
    ----------
    controller : callable
        A controller of the host's protocol (:mod:`fmu_carbody.cosim.control`); picklable, its
        class or function importable by module path where the FMU runs (module notes).
    out_dir : path
        Destination folder, created if needed; the FMU is written atomically.
    inputs : sequence of str, optional
        The CarbodyVertical outputs the controller reads (:func:`carbody_output_names`), which
        become the FMU's inputs of the same names; by default the controller's
        ``required_outputs``.
    name : str
        Model identifier and file name (a Python identifier).

    Returns
    -------
    Path
        ``out_dir/<name>.fmu``.

    Raises
    ------
    ValueError
        Naming the problem: not callable, not picklable, no inputs, an input that is not a
        CarbodyVertical output, a bad name, or a controller that does not return two finite
        forces for zero inputs at t = 0.
    """
    if not callable(controller):
        raise ValueError(f"controller = {controller!r}: must be callable (t, outputs) -> (F1, F2)")
    name = _check_name(name)
    inputs, units = _checked_inputs(controller, inputs)
    blob = _pickled(controller)
    _check_forces_at_rest(controller, inputs)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise OSError(f"out_dir = {str(out)!r}: exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    script_text = (
        _SCRIPT.format(
            version=__version__,
            inputs=inputs,
            units={i: units[i] for i in inputs},
            outputs=CONTROLLER_OUTPUTS,
            name=name,
            description=f"Python controller {controller!r} exported by fmu_carbody {__version__}",
            pickle=_PICKLE,
        )
        + script_module_patch()
    )
    files = _built_files(name, script_text, blob)
    target = out / f"{name}.fmu"
    with atomic_write(target, "wb") as dst:
        write_zip(dst, files)  # the same controller, the same bytes (docs/design.md §9.2)
    return target


def _checked_inputs(controller, inputs) -> tuple[tuple[str, ...], dict[str, str]]:
    """The FMU's inputs (``inputs``, or the controller's ``required_outputs``), each a
    CarbodyVertical output, and the units of every such output."""
    if inputs is None:
        inputs = tuple(getattr(controller, "required_outputs", ()))
    if isinstance(inputs, str):
        inputs = (inputs,)
    inputs = tuple(dict.fromkeys(inputs))
    units = {o.name: o.unit for o in _outputs()}
    if not inputs:
        raise ValueError(
            "inputs: name the CarbodyVertical outputs the controller reads (it has no "
            "required_outputs attribute)"
        )
    for item in inputs:
        if item not in units:
            raise ValueError(
                f"inputs: {item!r} is not a CarbodyVertical output; choose from {', '.join(units)}"
            )
    return inputs, units


def _pickled(controller) -> bytes:
    """The controller pickled, and unpickled once here to prove it travels."""
    try:
        blob = pickle.dumps(controller)
        pickle.loads(blob)
    except Exception as exc:
        raise ValueError(
            f"controller = {controller!r}: cannot be pickled ({type(exc).__name__}: {exc}); "
            "define it at module level in an importable module"
        ) from None
    return blob


def _check_forces_at_rest(controller, inputs: tuple[str, ...]) -> None:
    """The controller returns two finite forces [N] for zero inputs at t = 0."""
    try:
        forces = controller(0.0, dict.fromkeys(inputs, 0.0))
        f1, f2 = (float(f) for f in forces)
        ok = math.isfinite(f1) and math.isfinite(f2)
    except Exception as exc:
        raise ValueError(
            f"controller = {controller!r}: calling it at t = 0 with zero inputs "
            f"{list(inputs)} failed ({type(exc).__name__}: {exc}); it must return (F1, F2) in N"
        ) from None
    if not ok:
        raise ValueError(f"controller = {controller!r}: returned non-finite forces at t = 0")


def _built_files(name: str, script_text: str, blob: bytes) -> dict[str, bytes]:
    """pythonfmu's build of the script and the pickle in a temporary folder, its archive's
    members made reproducible (docs/design.md §9.2); ``sys.path`` and the modules the build
    imported are restored."""
    from pythonfmu.builder import FmuBuilder

    with tempfile.TemporaryDirectory(prefix="fmu_carbody_controller_") as tmp:
        root = Path(tmp)
        script = root / f"{name}.py"
        script.write_text(script_text, encoding="utf-8")
        (root / _PICKLE).write_bytes(blob)
        path, modules = list(sys.path), set(sys.modules)
        try:
            built = FmuBuilder.build_FMU(
                script,
                dest=root / "out",
                project_files=[root / _PICKLE],
                canHandleVariableCommunicationStepSize=True,
            )
        finally:
            sys.path[:] = path
            for module in set(sys.modules) - modules:
                if module == name or module.startswith("pythonfmu_"):
                    with contextlib.suppress(KeyError):
                        del sys.modules[module]
        with zipfile.ZipFile(built) as zf:
            return reproducible_pythonfmu({i.filename: zf.read(i) for i in zf.infolist()})
