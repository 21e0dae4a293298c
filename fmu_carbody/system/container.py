"""The whole system as one FMI 2.0 FMU: fmpy's container FMU of the SSP package
(docs/design.md §9.5).

:func:`build_container_fmu` bundles the package's three FMUs (track, carbody, controller), its
12 connections and its parameter values into ``ActiveRide.fmu`` with
``fmpy.container_fmu`` (fmpy's native container binary, ``container_fmu.so``/``.dll``/``.dylib``,
loads the components from its ``resources/`` and steps them). Any FMI 2.0 co-simulation
master runs it as a single component, with a fixed step (``fixedInternalStepSize`` = the
package's step; a communication step must be a multiple of it).

The container's variables:

* parameters: every parameter the package sets, under the component's variable name
  (``vehicle.speed``, ``track.seed``, ``carbody.mass``, ``skyhook.gain``, ...); the geometry
  ``bogie.half_spacing`` and ``bogie.half_wheelbase`` is one parameter set on both the track
  and the carbody, so the two cannot disagree; start values are the package's;
* outputs: the carbody's outputs (accelerations, displacements, velocities, ...), the track
  inputs ``track.z[1..4]``, ``track.dz[1..4]`` and, with a controller, ``actuator.force[1..2]``.

Its master is Jacobi like libcosim's (all components step from t_k = t_start + k h, then the
connections are transferred; once in initialisation mode before the first step), so its
outputs equal the libcosim run of the package (§9.4).
"""

from __future__ import annotations

import copy
import os
import tempfile
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from .. import __version__
from ..atomic import atomic_write
from ..fmu.archive import TOKEN_PLACEHOLDER, stamp_token, write_zip
from .ssp import connections, read_ssp, ssv_values

__all__ = ["CONTAINER_PLATFORMS", "build_container_fmu"]

#: Platforms of the container binary fmpy ships (its FMI 2.0 directories; fmpy 0.3.x copies
#: both macOS slices into darwin64, the x86_64 one last).
CONTAINER_PLATFORMS = ("linux64", "win64", "darwin64")
#: The zip fmpy's create_container_fmu writes inside the folder it archives.
_FMPY_ARCHIVE = "Container.zip"


@dataclass
class _Parts:
    """The package's components as the container takes them (:func:`_read_components`):
    component → fmpy Component, its variables by name and its SSV values; the units."""

    components: dict = field(default_factory=dict)
    variables: dict = field(default_factory=dict)
    values: dict = field(default_factory=dict)
    units: dict = field(default_factory=dict)


@dataclass
class _Variables:
    """The container's variables in order ("time" first), each mapped to the component
    variables it stands for, and which of them are outputs."""

    variables: list = field(default_factory=list)
    mappings: dict = field(default_factory=dict)
    outputs: list = field(default_factory=list)

    def add(self, source, component, **changes):
        """A container variable like ``source`` (with ``changes``), mapped to it."""
        from fmpy.model_description import ModelVariable

        v = ModelVariable(
            name=source.name,
            type=source.type,
            causality=changes.get("causality", source.causality),
            variability=changes.get("variability", source.variability),
            initial=changes.get("initial", source.initial),
            description=source.description,
        )
        v.unit = source.unit
        if "start" in changes:
            v.start = changes["start"]
        self.variables.append(v)
        self.mappings[v] = [(component, source)]
        return v


def _read_components(ssp_path: Path, info, root: Path) -> _Parts:
    """Extract the package's FMUs into ``root``/fmus and read their model descriptions and
    SSV values."""
    from fmpy import read_model_description
    from fmpy.container_fmu.config import Component

    parts = _Parts()
    with zipfile.ZipFile(ssp_path) as zf:
        for component, entry in info.fmus.items():
            path = root / "fmus" / Path(entry).name
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(zf.read(entry))
            md = read_model_description(str(path))
            parts.components[component] = Component(
                name=component, filename=path, modelDescription=md
            )
            parts.variables[component] = {v.name: v for v in md.modelVariables}
            for u in md.unitDefinitions:
                parts.units.setdefault(u.name, u)
            ssv = info.bindings[component]
            parts.values[component] = ssv_values(zf.read(ssv), ssv)
    return parts


def _container_variables(parts: _Parts) -> _Variables:
    """ "time", the parameters (each once, started at the package's value; a name several
    components share maps to all of them), then the outputs: the carbody's, the track's z
    and dz, the forces."""
    from fmpy.model_description import ModelVariable

    out = _Variables()
    out.variables.append(
        ModelVariable(name="time", type="Real", causality="independent", variability="continuous")
    )
    seen: dict = {}
    for component, vs in parts.variables.items():
        for var in vs.values():
            if var.causality != "parameter":
                continue
            if var.name in seen:
                out.mappings[seen[var.name]].append((parts.components[component], var))
                continue
            value = parts.values[component].get(var.name)
            start = var.start if value is None else _literal(value)
            seen[var.name] = out.add(
                var,
                parts.components[component],
                causality="parameter",
                variability="fixed",
                initial="exact",
                start=start,
            )
    variables = parts.variables
    exposed = [("carbody", v) for v in variables["carbody"].values() if v.causality == "output"]
    exposed += [("track", variables["track"][n]) for n in _track_outputs()]
    if "controller" in parts.components:
        exposed += [("controller", variables["controller"][f"actuator.force[{j}]"]) for j in (1, 2)]
    for component, var in exposed:
        cv = out.add(
            var,
            parts.components[component],
            causality="output",
            variability="continuous",
            initial="calculated",
        )
        out.outputs.append(cv)
    return out


def _links(parts: _Parts, controller_inputs) -> list:
    """The package's connections as the container's."""
    from fmpy.container_fmu.config import Connection

    links = []
    for a, ca, b, cb in connections(controller_inputs):
        # The container's JSON takes the connection's type from the start variable; its
        # binary knows the FMI 3 names only (Float64 for an FMI 2.0 Real).
        src, dst = copy.copy(parts.variables[a][ca]), copy.copy(parts.variables[b][cb])
        src.type = dst.type = "Float64"
        links.append(Connection(parts.components[a], [src], parts.components[b], [dst]))
    return links


def _model_description(name: str, info, parts: _Parts, cvs: _Variables):
    """The container's modelDescription: a fixed step h (the package's), its variables."""
    from fmpy.model_description import (
        BaseUnit,
        CoSimulation,
        DefaultExperiment,
        ModelDescription,
        Unit,
        Unknown,
    )

    h = info.step_s
    md = ModelDescription(
        fmiVersion="2.0",
        modelName=name,
        instantiationToken=TOKEN_PLACEHOLDER,  # the content hash, stamped when written
        description=(
            f"fmu_carbody {__version__}: track + CarbodyVertical"
            + (
                f" + {Path(info.fmus['controller']).stem}"
                if "controller" in parts.components
                else ""
            )
            + " as one FMU (fmpy container)"
        ),
        generationTool=f"fmu_carbody {__version__} with fmpy.container_fmu",
        variableNamingConvention="structured",
        defaultExperiment=DefaultExperiment(
            startTime="0.0", stopTime=repr(info.duration_s), stepSize=repr(h)
        ),
        coSimulation=CoSimulation(modelIdentifier=name, fixedInternalStepSize=h),
        unitDefinitions=[
            u if u.baseUnit is not None else Unit(name=u.name, baseUnit=BaseUnit())
            for u in parts.units.values()
        ],
        modelVariables=cvs.variables,
    )
    md.outputs = [Unknown(variable=v, dependencies=[]) for v in cvs.outputs]
    md.initialUnknowns = [Unknown(variable=v) for v in cvs.outputs]
    return md


def build_container_fmu(ssp_path: str | os.PathLike, out: str | os.PathLike | None = None) -> Path:
    """Build the container FMU of an SSP package written by :func:`~.ssp.write_ssp`.

    Parameters
    ----------
    ssp_path : path
        The ``.ssp`` archive.
    out : path, optional
        The FMU file (default: the package's path with ``.fmu``); written atomically.

    Raises
    ------
    ValueError
        If the package cannot be read (see :func:`~.ssp.read_ssp`).
    """
    from fmpy.container_fmu.cli import create_container_fmu
    from fmpy.container_fmu.config import Configuration

    ssp_path = Path(ssp_path)
    info = read_ssp(ssp_path)
    target = Path(out) if out is not None else ssp_path.with_suffix(".fmu")
    name = target.stem or "ActiveRide"
    with tempfile.TemporaryDirectory(prefix="fmu_carbody_container_") as tmp:
        root = Path(tmp)
        parts = _read_components(ssp_path, info, root)
        cvs = _container_variables(parts)
        # Container variables in the JSON follow the model variables after "time".
        ordered = {v: cvs.mappings[v] for v in cvs.variables[1:]}
        config = Configuration(
            parallelDoStep=False,
            modelDescription=_model_description(name, info, parts, cvs),
            components=list(parts.components.values()),
            connections=_links(parts, info.controller_inputs),
            variableMappings=ordered,
        )
        work = root / "container"
        work.mkdir()
        built = root / f"{name}.fmu"
        create_container_fmu(config, work, built)
        files, _ = stamp_token(_files(built), TOKEN_PLACEHOLDER)
        target.parent.mkdir(parents=True, exist_ok=True)
        with atomic_write(target, "wb") as dst:
            write_zip(dst, files)
    return target


def _files(archive: Path) -> dict[str, bytes]:
    """The files of the zip fmpy wrote, to be rewritten reproducibly (docs/design.md §9.5):
    without its directory entries, times and modes, and without ``Container.zip``, the
    first bytes of the archive itself that fmpy 0.3.32 zips from the folder it writes to."""
    with zipfile.ZipFile(archive) as zf:
        return {
            i.filename: zf.read(i)
            for i in zf.infolist()
            if not i.is_dir() and i.filename != _FMPY_ARCHIVE
        }


def _track_outputs() -> list[str]:
    return [f"track.z[{j}]" for j in range(1, 5)] + [f"track.dz[{j}]" for j in range(1, 5)]


def _literal(value: float | int) -> str:
    if isinstance(value, int) and not isinstance(value, bool):
        return str(value)
    return repr(float(value))  # "inf" for +inf: Rust's f64 parser reads it
