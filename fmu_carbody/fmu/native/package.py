"""Packaging of a native FMU: variable table, modelDescription.xml, C header, archive, cache.

Generic over the model: a :class:`NativeFmuSpec` names the model identifier, its C sources
(in its model folder, e.g. ``native/carbody/``, or the shared ``native/common/``) and a function
returning its variables; :func:`build` turns it into an FMI 2.0
or 3.0 co-simulation FMU (docs/design.md §7.6). The variable list has one source: the spec's
``variables()``, from which both ``modelDescription.xml`` and the C header
``fmu_variables.h`` (value references, types, causalities, start values) are generated at
build time. Value references are the positions in that list; FMI 3 adds the independent
variable ``time`` after them.

Adding another native FMU means a model folder with its model hooks in C (see
``common/fmu_base.h``) and a spec with its variables and documentation; toolchain, XML,
sources, archive and cache are shared (docs/develop.md).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import re
import tempfile
import uuid
import zipfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement, indent, tostring

from ... import __version__
from ...atomic import atomic_write
from .. import archive
from . import toolchain

__all__ = [
    "COMMON_DIR",
    "SOURCE_DIRS",
    "NativeFmuSpec",
    "NativeVariable",
    "build",
    "cache_path",
    "digest",
    "fnv1a64",
]

#: The C sources every native FMU shares (shipped in the package and in every native FMU's
#: ``sources/``, next to the model's own from its folder).
COMMON_DIR = Path(__file__).resolve().parent / "common"
#: Every folder of the package that holds C sources: the common one and one per model.
SOURCE_DIRS = (
    COMMON_DIR,
    *(COMMON_DIR.parent / m for m in ("carbody", "track", "controller", "linear")),
)
#: Sources of every native FMU besides the model's own (plus fmi2.c or fmi3.c).
COMMON_SOURCES = ("fmu_base.c", "model_defaults.c")
COMMON_HEADERS = ("fmu_base.h", "native_fp.h", "byte_codec.h")
GENERATED_HEADER = "fmu_variables.h"
#: The model hooks of ``common/fmu_base.h`` a model may leave out (``model_do_step`` it may
#: not): each has a default in ``common/model_defaults.c``; ``model_state`` stands for the
#: four FMU-state hooks, which go together (docs/design.md §7.1).
OPTIONAL_HOOKS = (
    "model_data_size",
    "model_instantiate",
    "model_init",
    "model_free",
    "model_exit_initialization",
    "model_get",
    "model_values_changed",
    "model_set_input_derivative",
    "model_get_output_derivative",
    "model_state",
)
#: The hooks of a sampled controller (SkyhookController, LinearController): its memory, the
#: parameter and resource checks, the held outputs and its state; no feedthrough and no
#: derivatives, the defaults (docs/design.md §9.2).
SAMPLED_CONTROLLER_HOOKS = (
    "model_data_size",
    "model_init",
    "model_exit_initialization",
    "model_get",
    "model_state",
)


@dataclass(frozen=True)
class NativeVariable:
    """One scalar FMU variable; its value reference is its position in the spec's list.

    ``type`` is "Real", "Integer" or "Boolean" (FMI 3: Float64, Int32, Boolean); causality one
    of parameter, calculatedParameter (fixed, computed from the parameters, not settable),
    input, output, local. ``dependencies`` (outputs only) lists the value references of the
    inputs the output depends on directly. ``minimum``/``maximum`` are the declared range: the
    values the FMU accepts (docs/design.md §6.1).
    """

    name: str
    type: str
    causality: str
    description: str = ""
    unit: str = ""
    start: float | int | bool | None = None
    minimum: float | int | None = None
    maximum: float | int | None = None
    dependencies: tuple[int, ...] = ()

    @property
    def variability(self) -> str:
        if self.causality in ("parameter", "calculatedParameter"):
            return "fixed"
        return "continuous" if self.type == "Real" else "discrete"

    @property
    def initial(self) -> str | None:
        if self.causality == "parameter":
            return "exact"
        if self.causality in ("calculatedParameter", "output", "local"):
            return "calculated"
        return None

    @property
    def c_name(self) -> str:
        """C macro of the value reference: ``sensor.x[1]`` → ``VR_SENSOR_X_1``."""
        return (
            "VR_" + re.sub(r"_+", "_", re.sub(r"[^A-Za-z0-9]", "_", self.name)).strip("_").upper()
        )


@dataclass(frozen=True)
class NativeFmuSpec:
    """What distinguishes one native FMU from another.

    Attributes
    ----------
    model_identifier : str
        Binary name and modelIdentifier.
    model_sources, model_headers : tuple of str
        The model's C files (besides those every FMU has), each in ``model_dir`` or else in
        :data:`COMMON_DIR` (e.g. ``linalg.c``).
    variables : callable
        Returns the list of :class:`NativeVariable` in value-reference order.
    description : str
        modelDescription ``description``.
    documentation : callable
        ``documentation(fmi_version) -> str``: the HTML of ``documentation/index.html``.
    units : dict
        UnitDefinitions: unit name → BaseUnit attributes (SI exponents, and ``factor`` for a
        scaled unit such as km/h).
    default_experiment : tuple
        (startTime, stopTime, stepSize).
    shaping : tuple of Path
        Python files whose content shapes the FMU (part of the digest).
    model_dir : Path
        The model's folder: its own C files (default :data:`COMMON_DIR`).
    resources : mapping
        Files of the FMU's ``resources/`` folder: relative name → bytes (part of the digest).
    defines : mapping
        Extra C macros written into the generated ``fmu_variables.h``, name → value (an int, or
        the C text of the value): e.g. a state dimension, the name and checksum of a resource
        the model reads. Part of the instantiation token.
    can_interpolate_inputs : bool
        FMI 2 ``canInterpolateInputs``: the model uses input derivatives.
    max_output_derivative_order : int
        ``maxOutputDerivativeOrder`` (0: fmi2GetRealOutputDerivatives / fmi3GetOutputDerivatives
        return Error); the model hook answers orders 1.. this.
    hooks : tuple of str
        The :data:`OPTIONAL_HOOKS` the model's C defines; the others take their defaults
        (``FMU_HAS_<HOOK>`` in the generated header selects them; part of the instantiation
        token). ``model_set_input_derivative`` is required with ``can_interpolate_inputs``,
        ``model_get_output_derivative`` with a ``max_output_derivative_order`` above 0.
    generated : mapping
        C headers generated at build time besides ``fmu_variables.h``: file name → a function
        returning its text (e.g. the carbody's parameter list from the interface table);
        staged with the sources and part of the instantiation token.

    Raises
    ------
    ValueError
        On an unknown hook, or a capability without its hook.
    """

    model_identifier: str
    model_sources: tuple[str, ...]
    model_headers: tuple[str, ...]
    variables: Callable[[], list[NativeVariable]]
    description: str
    documentation: Callable[[int], str]
    units: dict[str, dict[str, float]] = field(default_factory=dict)
    default_experiment: tuple[float, float, float] = (0.0, 10.0, 1e-3)
    shaping: tuple[Path, ...] = ()
    model_dir: Path = COMMON_DIR
    resources: Mapping[str, bytes] = field(default_factory=dict)
    can_interpolate_inputs: bool = True
    max_output_derivative_order: int = 0
    defines: Mapping[str, int | str] = field(default_factory=dict)
    hooks: tuple[str, ...] = ()
    generated: Mapping[str, Callable[[], str]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        unknown = sorted(set(self.hooks) - set(OPTIONAL_HOOKS))
        if unknown:
            raise ValueError(
                f"{self.model_identifier}: hooks {unknown}: not optional model hooks; the "
                f"optional ones are {', '.join(OPTIONAL_HOOKS)} (model_do_step is required)"
            )
        needs = (
            ("model_set_input_derivative", self.can_interpolate_inputs, "can_interpolate_inputs"),
            (
                "model_get_output_derivative",
                self.max_output_derivative_order > 0,
                f"max_output_derivative_order = {self.max_output_derivative_order}",
            ),
        )
        for hook, wanted, why in needs:
            if wanted and hook not in self.hooks:
                raise ValueError(
                    f"{self.model_identifier}: {why} needs the hook {hook}, whose default "
                    "answers Error; define it in C and list it in hooks"
                )

    def path(self, name: str) -> Path:
        """Where the C file ``name`` of this FMU lives: the model's folder, else the common one."""
        own = Path(self.model_dir) / name
        if name in (*self.model_sources, *self.model_headers) and own.is_file():
            return own
        return COMMON_DIR / name

    def filename(self, fmi_version: int) -> str:
        """FMU file name: ``<id>.fmu`` (FMI 2) or ``<id>_fmi3.fmu``, so both fit one folder."""
        return (
            f"{self.model_identifier}.fmu"
            if fmi_version == 2
            else f"{self.model_identifier}_fmi3.fmu"
        )

    def sources(self, fmi_version: int) -> tuple[str, ...]:
        return (*COMMON_SOURCES, f"fmi{fmi_version}.c", *self.model_sources)

    def headers(self) -> tuple[str, ...]:
        return (*COMMON_HEADERS, *self.model_headers)


# ------------------------------------------------------------------ identity
def fnv1a64(data: bytes) -> int:
    """FNV-1a 64 of ``data``: the checksum of the resource files (``common/byte_codec.h``)."""
    h = 14695981039346656037
    for byte in data:
        h = ((h ^ byte) * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return h


def _fmt(value: float | int | bool) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if math.isinf(value):
        return "INF" if value > 0 else "-INF"  # xs:double spelling
    return repr(float(value))


def _c_double(value: float | int | bool | None) -> str:
    if value is None:
        return "0.0"
    if isinstance(value, bool):
        return "1.0" if value else "0.0"
    return float(value).hex()  # exact: the C start value has the bits of the Python one


def _variables_text(spec: NativeFmuSpec) -> str:
    return "\n".join(repr(v) for v in spec.variables())


def guid(spec: NativeFmuSpec) -> str:
    """GUID / instantiation token: a hash of the version, the C sources, the variables and the
    ``resources/`` files, so a binary never pairs with the description of another build and
    two builds that carry different data (a measured profile) never share a token
    (docs/design.md §7.6)."""
    h = hashlib.sha256(f"{spec.model_identifier} {__version__}\n".encode())
    for name in sorted({*spec.sources(2), *spec.sources(3), *spec.headers()}):
        h.update(name.encode() + b"\0" + spec.path(name).read_bytes())
    h.update(_variables_text(spec).encode())
    for name in sorted(spec.defines):
        h.update(f"\0define {name} {spec.defines[name]}".encode())
    h.update(f"\0hooks {sorted(spec.hooks)}".encode())
    for name, text in generated_headers(spec).items():
        h.update(f"\0generated {len(name)}:{name}".encode() + text.encode())
    for name in sorted(spec.resources):
        data = bytes(spec.resources[name])
        h.update(f"\0resource {len(name)}:{name}{len(data)}:".encode() + data)
    return "{" + str(uuid.UUID(bytes=h.digest()[:16])) + "}"


def digest(
    spec: NativeFmuSpec, fmi_version: int, platform_names: Sequence[str] | None = None
) -> str:
    """Hex digest of everything that shapes the FMU: sources, variables, flags, the pinned zig
    version, platforms, documentation and the Python build modules."""
    h = hashlib.sha256()
    h.update(f"{guid(spec)} fmi{fmi_version} zig {toolchain.ZIG_VERSION}\n".encode())
    h.update(" ".join(toolchain.COMPILE_FLAGS).encode())
    for p in _chosen_platforms(fmi_version, platform_names):
        h.update(f"{p}".encode())
    for path in (Path(__file__), Path(toolchain.__file__), Path(archive.__file__), *spec.shaping):
        h.update(path.read_bytes())
    h.update(spec.documentation(fmi_version).encode())  # the resources are in guid()
    h.update(f"{spec.can_interpolate_inputs} {spec.max_output_derivative_order}".encode())
    return h.hexdigest()


# ------------------------------------------------------------------ generated files
def generated_headers(spec: NativeFmuSpec) -> dict[str, str]:
    """Every header a build of ``spec`` generates: ``fmu_variables.h`` is :func:`variables_header`
    and depends on the token, so it is not here; these are the spec's ``generated`` ones, by
    name."""
    return {name: spec.generated[name]() for name in sorted(spec.generated)}


def variables_header(spec: NativeFmuSpec) -> str:
    """``fmu_variables.h``: the variable table for the C side (generated, not edited)."""
    variables = spec.variables()
    types = {"Real": "FMU_REAL", "Integer": "FMU_INTEGER", "Boolean": "FMU_BOOLEAN"}
    causalities = {
        "parameter": "FMU_PARAMETER",
        "calculatedParameter": "FMU_CALCULATED_PARAMETER",
        "input": "FMU_INPUT",
        "output": "FMU_OUTPUT",
        "local": "FMU_LOCAL",
    }
    lines = [
        f"/* Generated by fmu_carbody {__version__} (fmu_carbody/fmu/native) from the Python",
        " * interface tables at build time: the variable list has one source. Do not edit. */",
        "#ifndef FMU_VARIABLES_H",
        "#define FMU_VARIABLES_H",
        "",
        f'#define FMU_MODEL_IDENTIFIER "{spec.model_identifier}"',
        f'#define FMU_INSTANTIATION_TOKEN "{guid(spec)}"',
        f"#define FMU_N_VARIABLES {len(variables)}",
        f"#define FMU_MAX_OUTPUT_DERIVATIVE_ORDER {int(spec.max_output_derivative_order)}",
        "",
    ]
    lines += [f"#define {v.c_name} {vr}u /* {v.name} */" for vr, v in enumerate(variables)]
    lines += [f"#define {name} {value}" for name, value in sorted(spec.defines.items())]
    lines += [f"#define FMU_HAS_{hook.upper()} 1" for hook in sorted(spec.hooks)]
    lines += ["", "#define FMU_VARIABLE_TABLE \\"]
    rows = [
        f'    {{"{v.name}", {types[v.type]}, {causalities[v.causality]}, {_c_double(v.start)}}}'
        for v in variables
    ]
    lines += [r + (", \\" if i < len(rows) - 1 else "") for i, r in enumerate(rows)]
    lines += ["", "#endif", ""]
    return "\n".join(lines)


def _common_root(spec: NativeFmuSpec, fmi_version: int) -> Element:
    attrs = {
        "fmiVersion": "2.0" if fmi_version == 2 else "3.0",
        "modelName": spec.model_identifier,
        ("guid" if fmi_version == 2 else "instantiationToken"): guid(spec),
        "description": spec.description,
        "author": "fmu_carbody",
        "version": __version__,
        "license": "MIT",
        "generationTool": f"fmu_carbody {__version__} (native C, zig {toolchain.ZIG_VERSION})",
        "variableNamingConvention": "structured",
    }
    if fmi_version == 2:
        attrs["numberOfEventIndicators"] = "0"
    return Element("fmiModelDescription", attrs)


def _units_and_logs(root: Element, spec: NativeFmuSpec) -> None:
    if spec.units:
        units = SubElement(root, "UnitDefinitions")
        for name, exps in spec.units.items():
            unit = SubElement(units, "Unit", {"name": name})
            SubElement(unit, "BaseUnit", {k: _fmt(v) for k, v in exps.items()})
    logs = SubElement(root, "LogCategories")
    for name, text in (
        ("logEvents", "initialisation and step information (with loggingOn)"),
        ("logStatusWarning", "warnings, e.g. a track that moves while its slope is zero"),
        ("logStatusDiscard", "refused steps: non-finite inputs, a step that cannot be taken"),
        ("logStatusError", "errors: invalid parameters, calls in the wrong state (always on)"),
    ):
        SubElement(logs, "Category", {"name": name, "description": text})
    t0, t1, h = spec.default_experiment
    SubElement(
        root,
        "DefaultExperiment",
        {"startTime": _fmt(t0), "stopTime": _fmt(t1), "stepSize": _fmt(h)},
    )


def _co_simulation(root: Element, spec: NativeFmuSpec, fmi_version: int) -> None:
    """The ``CoSimulation`` element: capabilities, and FMI 2's ``SourceFiles``."""
    order = str(int(spec.max_output_derivative_order))
    if fmi_version == 2:
        caps = {
            "modelIdentifier": spec.model_identifier,
            "needsExecutionTool": "false",
            "canHandleVariableCommunicationStepSize": "true",
            "canInterpolateInputs": _fmt(spec.can_interpolate_inputs),
            "maxOutputDerivativeOrder": order,
            "canRunAsynchronuously": "false",
            "canBeInstantiatedOnlyOncePerProcess": "false",
            "canNotUseMemoryManagementFunctions": "false",
            "canGetAndSetFMUstate": "true",
            "canSerializeFMUstate": "true",
            "providesDirectionalDerivative": "false",
        }
        files = SubElement(SubElement(root, "CoSimulation", caps), "SourceFiles")
        for name in spec.sources(2):
            SubElement(files, "File", {"name": name})
        return
    caps = {
        "modelIdentifier": spec.model_identifier,
        "needsExecutionTool": "false",
        "canBeInstantiatedOnlyOncePerProcess": "false",
        "canGetAndSetFMUState": "true",
        "canSerializeFMUState": "true",
        "providesDirectionalDerivatives": "false",
        "providesAdjointDerivatives": "false",
        "canHandleVariableCommunicationStepSize": "true",
        "maxOutputDerivativeOrder": order,
        "hasEventMode": "false",
        "providesIntermediateUpdate": "false",
        "canReturnEarlyAfterIntermediateUpdate": "false",
    }
    SubElement(root, "CoSimulation", caps)


def _model_variables(root: Element, variables: list[NativeVariable], fmi_version: int) -> None:
    """``ModelVariables`` in value-reference order (FMI 3: the independent ``time`` first,
    with the value reference after the others)."""
    mv = SubElement(root, "ModelVariables")
    if fmi_version == 3:
        SubElement(
            mv,
            "Float64",
            {
                "name": "time",
                "valueReference": str(len(variables)),
                "causality": "independent",
                "variability": "continuous",
                "description": "simulation time [s]",
            },
        )
    for vr, v in enumerate(variables):
        attrs = {"name": v.name, "valueReference": str(vr), "description": v.description}
        attrs["causality"] = v.causality
        attrs["variability"] = v.variability
        if v.initial and not (v.causality == "parameter" and fmi_version == 3):
            attrs["initial"] = v.initial
        typed: dict[str, str] = {}
        if v.unit:
            typed["unit"] = v.unit
        if v.minimum is not None:
            typed["min"] = _fmt(v.minimum)
        if v.maximum is not None:
            typed["max"] = _fmt(v.maximum)
        if v.start is not None and v.causality in ("parameter", "input"):
            typed["start"] = _fmt(v.start)
        if fmi_version == 2:
            SubElement(SubElement(mv, "ScalarVariable", attrs), v.type, typed)
        else:
            tag = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean"}[v.type]
            SubElement(mv, tag, {**attrs, **typed})


def _model_structure(root: Element, variables: list[NativeVariable], fmi_version: int) -> None:
    """``ModelStructure``: the outputs with their dependencies, then the InitialUnknowns (the
    outputs and the calculated parameters, in value-reference order)."""
    ms = SubElement(root, "ModelStructure")
    outputs = [vr for vr, v in enumerate(variables) if v.causality == "output"]
    unknowns = [
        vr for vr, v in enumerate(variables) if v.causality in ("output", "calculatedParameter")
    ]
    if fmi_version == 2:
        index = {vr: vr + 1 for vr in range(len(variables))}  # 1-based ModelVariables index
        out = SubElement(ms, "Outputs")
        for vr in outputs:
            dep = " ".join(str(index[d]) for d in variables[vr].dependencies)
            SubElement(out, "Unknown", {"index": str(index[vr]), "dependencies": dep})
        init = SubElement(ms, "InitialUnknowns")
        for vr in unknowns:
            SubElement(init, "Unknown", {"index": str(index[vr])})
        return
    for vr in outputs:
        dep = " ".join(str(d) for d in variables[vr].dependencies)
        SubElement(ms, "Output", {"valueReference": str(vr), "dependencies": dep})
    for vr in unknowns:
        SubElement(ms, "InitialUnknown", {"valueReference": str(vr)})


def model_description(spec: NativeFmuSpec, fmi_version: int) -> str:
    """``modelDescription.xml`` of the FMI 2.0 or 3.0 co-simulation FMU."""
    variables = spec.variables()
    root = _common_root(spec, fmi_version)
    _co_simulation(root, spec, fmi_version)
    _units_and_logs(root, spec)
    _model_variables(root, variables, fmi_version)
    _model_structure(root, variables, fmi_version)
    indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="unicode") + "\n"


def build_description(spec: NativeFmuSpec) -> str:
    """``sources/buildDescription.xml`` of the FMI 3.0 FMU."""
    root = Element("fmiBuildDescription", {"fmiVersion": "3.0"})
    config = SubElement(root, "BuildConfiguration", {"modelIdentifier": spec.model_identifier})
    files = SubElement(config, "SourceFileSet", {"language": "C99"})
    for name in spec.sources(3):
        SubElement(files, "SourceFile", {"name": name})
    indent(root)
    return '<?xml version="1.0" encoding="UTF-8"?>\n' + tostring(root, encoding="unicode") + "\n"


def stage_sources(spec: NativeFmuSpec, fmi_version: int, dest: Path) -> list[Path]:
    """Copy the FMU's C sources and the generated header into ``dest``; returns the .c files."""
    dest.mkdir(parents=True, exist_ok=True)
    for name in (*spec.sources(fmi_version), *spec.headers()):
        (dest / name).write_bytes(spec.path(name).read_bytes())
    (dest / GENERATED_HEADER).write_text(variables_header(spec), encoding="utf-8")
    for name, text in generated_headers(spec).items():
        (dest / name).write_text(text, encoding="utf-8")
    return [dest / name for name in spec.sources(fmi_version)]


# ------------------------------------------------------------------ build
def _chosen_platforms(
    fmi_version: int, platform_names: Sequence[str] | None
) -> tuple[toolchain.Platform, ...]:
    all_platforms = toolchain.platforms(fmi_version)
    if platform_names is None:
        return all_platforms
    names = {p.name for p in all_platforms}
    unknown = sorted(set(platform_names) - names)
    if unknown or not platform_names:
        raise ValueError(
            f"platforms {list(platform_names)!r}: each must be an FMI {fmi_version} platform "
            f"of this FMU, one of {', '.join(sorted(names))}"
        )
    return tuple(p for p in all_platforms if p.name in set(platform_names))


def build(
    spec: NativeFmuSpec,
    out_dir: str | os.PathLike,
    fmi_version: int = 2,
    *,
    platform_names: Sequence[str] | None = None,
) -> Path:
    """Build the native FMU of ``spec`` into ``out_dir`` (written atomically) and return it.

    Parameters
    ----------
    platform_names : sequence of str, optional
        Build only these platform directories (default: all of :func:`toolchain.platforms`).

    Raises
    ------
    ValueError
        On an unknown FMI version or platform.
    toolchain.CompileError
        If a binary does not compile warning-free.
    OSError
        If ``out_dir`` cannot be written.
    """
    chosen = _chosen_platforms(fmi_version, platform_names)
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise OSError(f"out_dir = {str(out)!r}: exists and is not a directory")
    out.mkdir(parents=True, exist_ok=True)
    prebuilt = find_prebuilt(spec, fmi_version, platform_names)
    if prebuilt is not None and not toolchain.zig_available():
        # No compiler here, and the wheel carries this very build (the same digest): its
        # bytes are what compiling would write (docs/design.md §7.6, §7.8).
        target = out / spec.filename(fmi_version)
        with atomic_write(target, "wb") as fh:
            fh.write(prebuilt.read_bytes())
        return target
    with tempfile.TemporaryDirectory(prefix=f"{spec.model_identifier.lower()}_native_") as tmp:
        root = Path(tmp)
        sources_dir = root / "sources"
        c_files = stage_sources(spec, fmi_version, sources_dir)
        toolchain.build_platform_binaries(
            c_files, [sources_dir], chosen, root / "binaries", spec.model_identifier
        )
        files: dict[str, bytes] = {
            "modelDescription.xml": model_description(spec, fmi_version).encode(),
            "documentation/index.html": spec.documentation(fmi_version).encode(),
        }
        if fmi_version == 3:
            files["sources/buildDescription.xml"] = build_description(spec).encode()
        for path in sorted(sources_dir.iterdir()):
            files[f"sources/{path.name}"] = path.read_bytes()
        for name, content in spec.resources.items():
            files[f"resources/{name}"] = bytes(content)
        for path in sorted((root / "binaries").rglob("*")):
            if path.is_file():
                files[path.relative_to(root).as_posix()] = path.read_bytes()
        target = out / spec.filename(fmi_version)
        with atomic_write(target, "wb") as fh:
            archive.write_zip(fh, files)  # equal files, equal archive (docs/design.md §7.6)
    return target


def cache_path(
    spec: NativeFmuSpec,
    fmi_version: int,
    root: Path | None = None,
    platform_names: Sequence[str] | None = None,
) -> Path:
    """Where :func:`ensure` keeps the FMU: ``<root>/native-<version>-<digest>/``, ``root``
    defaulting to :func:`fmu_carbody.fmu.build.cache_dir`."""
    from ..build import cache_dir

    key = digest(spec, fmi_version, platform_names)[:16]
    base = Path(root) if root is not None else cache_dir()
    return base / f"native-{__version__}-{key}" / spec.filename(fmi_version)


def ensure(
    spec: NativeFmuSpec,
    fmi_version: int = 2,
    root: Path | None = None,
    platform_names: Sequence[str] | None = None,
) -> Path:
    """Path of a built FMU of ``spec`` for the installed sources, building it once if needed.

    The cache key covers sources, variables, flags, platforms and the zig version, so an
    edited or upgraded package builds afresh; concurrent callers are safe (atomic writes).
    The FMU a wheel carries for that digest is used as it is, with no compiler
    (:mod:`.prebuilt`, docs/design.md §7.8).
    """
    found = find_prebuilt(spec, fmi_version, platform_names)
    if found is not None:
        return found
    target = cache_path(spec, fmi_version, root, platform_names)
    if target.is_file():
        try:
            with zipfile.ZipFile(target) as zf:
                if zf.testzip() is None and "modelDescription.xml" in zf.namelist():
                    return target
        except (OSError, zipfile.BadZipFile):
            pass  # damaged entry: rebuild over it
    return build(spec, target.parent, fmi_version, platform_names=platform_names)


# ------------------------------------------------------------------ prebuilt FMUs
#: Where the wheel carries the prebuilt FMUs and their manifest (docs/design.md §7.8;
#: written by :func:`fmu_carbody.fmu.native.prebuilt.build_all`).
PREBUILT_DIR = Path(__file__).resolve().parent / "prebuilt"
PREBUILT_MANIFEST = "manifest.json"
PREBUILT_FORMAT = "fmu_carbody-prebuilt-1"


def _prebuilt_manifest(directory: Path) -> dict | None:
    try:
        manifest = json.loads((directory / PREBUILT_MANIFEST).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    ok = (
        isinstance(manifest, dict)
        and manifest.get("format") == PREBUILT_FORMAT
        and manifest.get("zig") == toolchain.ZIG_VERSION
        and isinstance(manifest.get("fmus"), dict)
    )
    return manifest if ok else None


def find_prebuilt(
    spec: NativeFmuSpec,
    fmi_version: int,
    platform_names: Sequence[str] | None = None,
    directory: Path | None = None,
) -> Path | None:
    """The prebuilt FMU that a build of ``spec`` would produce, or None.

    Only builds for every platform are prebuilt; ``platform_names`` other than None gives None.
    ``directory`` defaults to :data:`PREBUILT_DIR`.
    """
    directory = Path(PREBUILT_DIR if directory is None else directory)
    manifest = _prebuilt_manifest(directory)
    if platform_names is not None or manifest is None:
        return None
    name = spec.filename(fmi_version)
    recorded = manifest["fmus"].get(name)
    path = directory / name
    if recorded is None or not path.is_file():
        return None
    if digest(spec, fmi_version) != recorded:
        return None
    return path
