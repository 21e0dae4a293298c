"""Study specifications: a TOML file → a validated :class:`StudySpec` and its design points
(docs/design.md §8.2).

Every check runs before anything is evaluated: an unknown key, a value of the wrong type, an
empty range, a bad distribution, and every design point's vehicle, speed, track and positions
(an impossible vehicle anywhere in the design is refused with the point and the reason). Errors
are :class:`StudySpecError` (a ``ValueError``) naming the key and the rule it breaks.

A minimal specification::

    [study]
    kind = "analytic"              # or "cosim"
    design = "grid"                # grid | lhs | montecarlo | sobol
    positions = [0.0, 12.25, 24.5] # carbody positions [m]
    indices = ["sperling"]

    [factors.bending_frequency]
    range = [4.0, 16.0]
    count = 25

    [factors.speed_kmh]
    values = [160.0, 200.0, 250.0]

The full format is in the README ("Studies") and docs/design.md §8.2.
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from ..model.parameters import VehicleParameters, check_speed_kmh
from ..track import spectrum_names
from . import designs
from .designs import Factor
from .evaluate import CARBODY_FACTORS, PointEvaluator, resolve_point

__all__ = [
    "ANALYTIC_INDICES",
    "COSIM_INDICES",
    "DESIGNS",
    "KINDS",
    "METHODS",
    "SPECIAL_FACTORS",
    "Factor",
    "StudySpec",
    "StudySpecError",
    "load_spec",
    "parse_spec",
]

KINDS = ("analytic", "cosim")
DESIGNS = ("grid", "lhs", "montecarlo", "sobol")
METHODS = ("frequency", "covariance")
#: Comfort indices by kind. ``sperling``: W_z = 4.42 a_w^0.3 from the RMS of the B(f)-weighted
#: acceleration (analytic: frequency or covariance method; cosim: the filter method on the
#: time series, the same quantity). ``sperling_band``: the GB 5599 band method (cosim only).
ANALYTIC_INDICES = ("sperling",)
COSIM_INDICES = ("sperling", "sperling_band")
#: Factors that are not VehicleParameters fields.
SPECIAL_FACTORS = (
    "bending_frequency",
    "bending_damping",
    "speed_kmh",
    "track",
    "seed",
    "profile",
    *CARBODY_FACTORS,
)
_VEHICLE_FIELDS = tuple(
    f.name
    for f in fields(VehicleParameters)
    if f.name not in ("bending_frequencies", "bending_damping_ratios", "carbody")
)
_STUDY_KEYS = {
    "name",
    "kind",
    "method",
    "design",
    "samples",
    "seed",
    "positions",
    "indices",
    "chunk_size",
}
_COSIM_KEYS = {"duration_s", "step_s", "controller", "gain", "force_limit", "loop"}
_FACTOR_KEYS = {"values", "range", "count", "scale", "distribution", "mean", "std", "sigma"}
_DISTRIBUTIONS = ("uniform", "loguniform", "normal", "lognormal")
#: Default analytic points per task: ≈ 60 ms of batched work, ≫ Dask's ~1 ms task overhead.
DEFAULT_CHUNK = 200


class StudySpecError(ValueError):
    """A study specification that breaks a rule; the message names the key and the rule."""


@dataclass(frozen=True)
class StudySpec:
    """A validated study: kind, design, factors, outputs and run settings.

    Build it with :func:`load_spec` (a TOML file) or :func:`parse_spec` (a mapping).
    :attr:`points` is the design: one dict of factor values per point, in design order; the
    point's number is its index there.
    """

    name: str
    kind: str
    method: str
    design: str
    factors: tuple[Factor, ...]
    positions: tuple[float, ...]
    indices: tuple[str, ...]
    base: VehicleParameters
    fixed: dict[str, Any]
    samples: int | None = None
    seed: int = 0
    chunk_size: int = DEFAULT_CHUNK
    cosim: dict[str, Any] = field(default_factory=dict)
    source: str = "spec"
    points: tuple[dict[str, Any], ...] = ()
    blocks: tuple[str, ...] = ()

    @property
    def factor_names(self) -> tuple[str, ...]:
        """Names of the factors, in specification order."""
        return tuple(f.name for f in self.factors)

    def fingerprint(self) -> str:
        """SHA-256 of everything that decides the results (not the run settings): two runs
        with equal fingerprints compute the same table."""
        doc = {
            "kind": self.kind,
            "method": self.method,
            "design": self.design,
            "factors": [f.describe() for f in self.factors],
            "positions": list(self.positions),
            "indices": list(self.indices),
            "base": self.base.to_dict(),
            "fixed": self.fixed,
            "samples": self.samples,
            "seed": self.seed,
            "cosim": self.cosim,
            "profiles": {path: _file_digest(path) for path in self._profiles()},
        }
        text = json.dumps(doc, sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()

    def _profiles(self) -> list[str]:
        """Measured profile files of the study (their contents are part of its identity)."""
        files = [self.fixed["profile"]] if "profile" in self.fixed else []
        for f in self.factors:
            if f.name == "profile" and f.values:
                files += list(f.values)
        return sorted(set(files))

    def resolve(self, point: Mapping[str, Any]) -> dict[str, Any]:
        """The inputs of one point: ``params``, ``speed_kmh``, ``track``, ``seed``, ``profile``."""
        return resolve_point(self.base, self.fixed, point)

    def evaluator(self) -> PointEvaluator:
        """The settings a worker needs (:class:`~fmu_carbody.study.evaluate.PointEvaluator`)."""
        return PointEvaluator(
            kind=self.kind,
            method=self.method,
            positions=self.positions,
            indices=self.indices,
            base=self.base,
            fixed=dict(self.fixed),
            cosim=dict(self.cosim),
        )


def _file_digest(path: str) -> str:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return "unreadable"


# ---------------------------------------------------------------------------- parsing
def load_spec(path: str | Path, carbody: str | Path | None = None) -> StudySpec:
    """Read and validate a study specification file (TOML); see the module notes.

    ``carbody`` (a carbody file, ``--carbody`` of the CLI) replaces ``[base] carbody``.

    Raises
    ------
    StudySpecError
        Naming the file, the key and the rule: also for a file that is not valid TOML.
    OSError
        If the file cannot be read.
    """
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover - Python 3.10
        import tomli as tomllib

    path = Path(path)
    with path.open("rb") as fh:
        try:
            data = tomllib.load(fh)
        except tomllib.TOMLDecodeError as exc:
            raise StudySpecError(f"{path}: not valid TOML: {exc}") from None
    if carbody is not None:
        base = dict(data.get("base", {}))
        base["carbody"] = str(Path(carbody).resolve())
        data = {**data, "base": base}
    return parse_spec(data, source=str(path), root=path.parent)


def _fail(source: str, key: str, reason: str) -> StudySpecError:
    return StudySpecError(f"{source}: {key}: {reason}")


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _number(source: str, key: str, v: Any) -> float:
    if not _is_number(v):
        raise _fail(source, key, f"{v!r} must be a finite number")
    return float(v)


def _integer(source: str, key: str, v: Any, low: int) -> int:
    if isinstance(v, bool) or not isinstance(v, int):
        raise _fail(source, key, f"{v!r} must be an integer")
    if v < low:
        raise _fail(source, key, f"{v!r} must be ≥ {low}")
    return v


def _unknown(source: str, table: str, data: Mapping, allowed: set[str]) -> None:
    for key in data:
        if key not in allowed:
            raise _fail(
                source,
                f"{table}.{key}" if table else key,
                f"unknown key; valid keys are {', '.join(sorted(allowed))}",
            )


def parse_spec(
    data: Mapping[str, Any], source: str = "spec", root: str | Path | None = None
) -> StudySpec:
    """Validate a study given as a mapping (the parsed TOML) and build its design.

    Parameters
    ----------
    data : mapping
        Tables ``study``, ``base`` (optional), ``factors``, ``cosim`` (kind = cosim).
    source : str
        Name used in error messages (the file).
    root : path, optional
        Folder that relative profile paths are resolved against.
    """
    _unknown(source, "", data, {"study", "base", "factors", "cosim"})
    study = data.get("study", {})
    if not isinstance(study, Mapping):
        raise _fail(source, "study", "must be a table [study]")
    _unknown(source, "study", study, _STUDY_KEYS)
    settings = _study_settings(source, study)
    kind, design = settings["kind"], settings["design"]
    indices, pos = _indices_and_positions(source, study, kind)
    cosim: dict[str, Any] = {}
    if kind == "cosim":
        cosim = _parse_cosim(source, data.get("cosim", {}))
    elif "cosim" in data:
        raise _fail(source, "cosim", "the [cosim] table belongs to kind = 'cosim' studies")
    base_table = data.get("base", {})
    if not isinstance(base_table, Mapping):
        raise _fail(source, "base", "must be a table [base]")
    base, fixed = _parse_base(source, base_table, kind, root)
    factors = _parse_factors(source, data.get("factors", {}), base_table, fixed, design, kind, root)
    points, blocks = designs.build(design, factors, settings["samples"], settings["seed"])
    spec = StudySpec(
        **settings,
        factors=factors,
        positions=pos,
        indices=indices,
        base=base,
        fixed=fixed,
        cosim=cosim,
        source=source,
        points=tuple(points),
        blocks=tuple(blocks),
    )
    _check_points(spec)
    return spec


def _study_settings(source: str, study: Mapping[str, Any]) -> dict[str, Any]:
    """The ``[study]`` table's kind, method, design, samples, seed, chunk size and name,
    checked, as :class:`StudySpec` fields."""
    kind = study.get("kind", "analytic")
    if kind not in KINDS:
        raise _fail(source, "study.kind", f"{kind!r}: choose one of {', '.join(KINDS)}")
    method = study.get("method", "frequency")
    if method not in METHODS:
        raise _fail(source, "study.method", f"{method!r}: choose one of {', '.join(METHODS)}")
    if kind == "cosim" and "method" in study:
        raise _fail(source, "study.method", "sets the analytic method; a cosim study has none")
    design = study.get("design", "grid")
    if design not in DESIGNS:
        raise _fail(source, "study.design", f"{design!r}: choose one of {', '.join(DESIGNS)}")
    samples = _design_samples(source, design, study.get("samples"))
    seed = _integer(source, "study.seed", study.get("seed", 0), 0)
    chunk = _integer(source, "study.chunk_size", study.get("chunk_size", DEFAULT_CHUNK), 1)
    name = study.get("name", Path(source).stem)
    if not isinstance(name, str):
        raise _fail(source, "study.name", f"{name!r} must be a string")
    return dict(
        name=name,
        kind=kind,
        method=method,
        design=design,
        samples=samples,
        seed=seed,
        chunk_size=chunk,
    )


def _design_samples(source: str, design: str, samples: Any) -> int | None:
    """``study.samples``: none for a grid (its size is the product), else the number of
    samples (Sobol: a power of 2 of base samples)."""
    if design == "grid":
        if samples is not None:
            raise _fail(source, "study.samples", "a grid has no samples: its size is the product")
        return None
    if samples is None:
        raise _fail(source, "study.samples", f"design {design!r} needs the number of samples")
    samples = _integer(source, "study.samples", samples, 2 if design == "sobol" else 1)
    if design == "sobol" and samples & (samples - 1):
        raise _fail(
            source,
            "study.samples",
            f"{samples}: Sobol (Saltelli) sampling needs a power of 2 base samples",
        )
    return samples


def _indices_and_positions(
    source: str, study: Mapping[str, Any], kind: str
) -> tuple[tuple[str, ...], tuple[float, ...]]:
    """``study.indices`` (of the study's kind) and ``study.positions`` [m] (a cosim study:
    at most the FMU's 3 sensors)."""
    allowed = ANALYTIC_INDICES if kind == "analytic" else COSIM_INDICES
    indices = study.get("indices", ["sperling"])
    if not isinstance(indices, list) or not indices:
        raise _fail(source, "study.indices", f"{indices!r} must be a non-empty list of names")
    for ix in indices:
        if ix not in allowed:
            raise _fail(
                source,
                "study.indices",
                f"{ix!r}: not an index of a {kind} study; choose from {', '.join(allowed)}",
            )
    positions = study.get("positions")
    if not isinstance(positions, list) or not positions:
        raise _fail(source, "study.positions", "needs a non-empty list of positions [m]")
    pos = tuple(_number(source, "study.positions", x) for x in positions)
    if kind == "cosim" and len(pos) > 3:
        raise _fail(
            source,
            "study.positions",
            f"{len(pos)} positions: a cosim study records at most 3 (the FMU's sensors)",
        )
    return tuple(indices), pos


def _parse_factors(source, factor_table, base_table, fixed, design, kind, root) -> tuple:
    """The ``[factors.NAME]`` tables: each checked (:func:`_parse_factor`), none also set in
    ``[base]``, all numeric for a Sobol design."""
    if not isinstance(factor_table, Mapping) or not factor_table:
        raise _fail(source, "factors", "needs at least one factor table [factors.NAME]")
    factors = tuple(
        _parse_factor(source, k, v, design, kind, root) for k, v in factor_table.items()
    )
    for f in factors:
        if f.name in fixed or f.name in base_table:
            raise _fail(source, f"factors.{f.name}", "is also set in [base]; give it once")
    if design == "sobol":
        for f in factors:
            if not f.numeric:
                raise _fail(
                    source,
                    f"factors.{f.name}",
                    "Sobol indices need numeric factors (a choice of names has no variance)",
                )
    return factors


def _parse_cosim(source: str, table: Any) -> dict[str, Any]:
    if not isinstance(table, Mapping):
        raise _fail(source, "cosim", "must be a table [cosim]")
    _unknown(source, "cosim", table, _COSIM_KEYS)
    out = {
        "duration_s": _number(source, "cosim.duration_s", table.get("duration_s", 60.0)),
        "step_s": _number(source, "cosim.step_s", table.get("step_s", 1e-3)),
        "controller": table.get("controller", "none"),
    }
    if out["controller"] not in ("none", "skyhook"):
        raise _fail(source, "cosim.controller", f"{out['controller']!r}: choose none or skyhook")
    if "loop" in table:  # the same bits either way (docs/design.md §7.7): native by default
        if table["loop"] not in ("native", "python"):
            raise _fail(source, "cosim.loop", f"{table['loop']!r}: choose native or python")
        out["loop"] = table["loop"]
    for key in ("gain", "force_limit"):
        if key in table:
            if out["controller"] != "skyhook":
                raise _fail(source, f"cosim.{key}", "sets the skyhook controller")
            out[key] = _number(source, f"cosim.{key}", table[key])
    if out["controller"] == "skyhook":
        from ..cosim.control import Skyhook

        try:
            Skyhook(out.get("gain", 40e3), out.get("force_limit", 10e3))
        except ValueError as exc:
            raise _fail(source, "cosim", str(exc)) from None
    return out


def _parse_base(source, table, kind, root) -> tuple[VehicleParameters, dict[str, Any]]:
    fixed: dict[str, Any] = {}
    vehicle: dict[str, Any] = {}
    allowed = set(_VEHICLE_FIELDS) | {"bending_frequencies", "bending_damping_ratios"}
    allowed |= set(SPECIAL_FACTORS) | {"carbody"}
    _unknown(source, "base", table, allowed)
    carbody = None
    for key, value in table.items():
        if key == "carbody":
            carbody = value
        elif key in SPECIAL_FACTORS:
            fixed[key] = _check_value(source, f"base.{key}", key, value, kind, root)
        else:
            vehicle[key] = value
    try:
        base = VehicleParameters.from_dict(vehicle, source=f"{source}: [base]")
    except ValueError as exc:
        raise StudySpecError(str(exc)) from None
    if carbody is not None:
        base = _load_carbody(source, carbody, base, root)
    return base, fixed


def _load_carbody(source, value, base: VehicleParameters, root) -> VehicleParameters:
    """``[base] carbody = FILE``: the vehicle with that carbody (docs/design.md §8.2)."""
    from ..carbody import load_carbody

    if not isinstance(value, str):
        raise _fail(source, "base.carbody", f"{value!r} must be a file name (string)")
    path = Path(value) if root is None else Path(root) / value
    try:
        return base.with_carbody(load_carbody(path, base))
    except ValueError as exc:
        raise _fail(source, "base.carbody", str(exc)) from None


def _check_value(source: str, key: str, name: str, value: Any, kind: str, root) -> Any:
    """One value of a factor (or a fixed one), type-checked for the factor."""
    if name == "track":
        if value not in spectrum_names():
            raise _fail(
                source,
                key,
                f"{value!r}: unknown track spectrum; choose from {', '.join(spectrum_names())}",
            )
        return value
    if name == "profile":
        if kind != "cosim":
            raise _fail(source, key, "a measured profile drives a cosim study only")
        if not isinstance(value, str):
            raise _fail(source, key, f"{value!r} must be a file name (string)")
        path = Path(value) if root is None else Path(root) / value
        if not path.is_file():
            raise _fail(source, key, f"{value!r}: no such profile file ({path})")
        return str(path.resolve())
    if name == "seed":
        if kind != "cosim":
            raise _fail(
                source,
                key,
                "the track seed belongs to cosim studies (analytic ones "
                "use the spectrum, not a realisation)",
            )
        return _integer(source, key, value, 0)
    return _number(source, key, value)


def _parse_factor(source, name, table, design, kind, root) -> Factor:
    """One ``[factors.NAME]`` table: a list of values, a grid range, or a distribution."""
    key = f"factors.{name}"
    if name not in _VEHICLE_FIELDS and name not in SPECIAL_FACTORS:
        valid = ", ".join((*SPECIAL_FACTORS, *_VEHICLE_FIELDS))
        hint = (
            "; vary bending modes with bending_frequency/bending_damping (the first mode)"
            if name in ("bending_frequencies", "bending_damping_ratios")
            else ""
        )
        raise _fail(source, key, f"unknown factor; valid factors are {valid}{hint}")
    if not isinstance(table, Mapping):
        raise _fail(source, key, "must be a table, e.g. values = [...] or range = [low, high]")
    _unknown(source, key, table, _FACTOR_KEYS)
    given = [k for k in ("values", "range", "distribution") if k in table]
    if "range" in given and "distribution" in given:
        given.remove("range")  # a range bounds a (log)uniform distribution
    if len(given) != 1:
        raise _fail(source, key, "give exactly one of values, range or distribution")
    if "values" in table:
        return _listed_factor(source, key, name, table, kind, root)
    if name in ("track", "profile", "seed"):
        raise _fail(source, key, f"the {name} factor takes a list: values = [...]")
    scale = table.get("scale", "linear")
    if scale not in ("linear", "log"):
        raise _fail(source, f"{key}.scale", f"{scale!r}: choose linear or log")
    low, high = _factor_range(source, key, table, scale)
    if "distribution" in table:
        return _distributed_factor(source, key, name, table, design, low, high)
    # A range: grid points, or a (log)uniform distribution in the sampling designs.
    count = table.get("count")
    if design == "grid":
        if count is None:
            raise _fail(source, key, "a grid range needs count = number of points")
        count = _integer(source, f"{key}.count", count, 1)
        if count == 1:
            raise _fail(source, f"{key}.count", "1 point: give values = [x] for a single value")
        return Factor(name=name, low=low, high=high, count=count, scale=scale)
    if count is not None:
        raise _fail(source, f"{key}.count", "sets grid points; sampled factors have none")
    dist = "loguniform" if scale == "log" else "uniform"
    return Factor(name=name, low=low, high=high, distribution=dist, scale=scale)


def _listed_factor(source, key, name, table, kind, root) -> Factor:
    """``values = [...]``: distinct values, each checked for the factor."""
    values = table["values"]
    if not isinstance(values, list) or not values:
        raise _fail(source, f"{key}.values", "must be a non-empty list")
    checked = tuple(_check_value(source, f"{key}.values", name, v, kind, root) for v in values)
    if len(set(checked)) != len(checked):
        raise _fail(source, f"{key}.values", f"{values!r} repeats a value")
    for extra in ("count", "scale", "mean", "std", "sigma"):
        if extra in table:
            raise _fail(source, f"{key}.{extra}", "does not apply to a list of values")
    return Factor(name=name, values=checked)


def _factor_range(source, key, table, scale) -> tuple[float | None, float | None]:
    """``range = [low, high]`` (low < high; > 0 on a log scale), or (None, None)."""
    if "range" not in table:
        return None, None
    rng = table["range"]
    if not (isinstance(rng, list) and len(rng) == 2):
        raise _fail(source, f"{key}.range", f"{rng!r} must be [low, high]")
    low, high = (_number(source, f"{key}.range", v) for v in rng)
    if not low < high:
        raise _fail(source, f"{key}.range", f"[{low:g}, {high:g}] is empty: need low < high")
    if scale == "log" and low <= 0:
        raise _fail(source, f"{key}.range", "a log scale needs low > 0")
    return low, high


def _distributed_factor(source, key, name, table, design, low, high) -> Factor:
    """``distribution = ...`` of a sampling design, with the parameters it needs."""
    if design == "grid":
        raise _fail(source, key, "a grid needs values or a range with a count, not a distribution")
    dist = table["distribution"]
    if dist not in _DISTRIBUTIONS:
        raise _fail(
            source,
            f"{key}.distribution",
            f"{dist!r}: choose one of {', '.join(_DISTRIBUTIONS)}",
        )
    needs = {
        "uniform": ("range",),
        "loguniform": ("range",),
        "normal": ("mean", "std"),
        "lognormal": ("mean", "sigma"),
    }[dist]
    for k in needs:
        if k not in table:
            raise _fail(source, key, f"distribution {dist!r} needs {k}")
    for k in ("mean", "std", "sigma"):
        if k in table and k not in needs:
            raise _fail(source, f"{key}.{k}", f"does not apply to distribution {dist!r}")
    params = tuple((k, _number(source, f"{key}.{k}", table[k])) for k in needs if k != "range")
    for k, v in params:
        if k in ("std", "sigma") and not v > 0:
            raise _fail(source, f"{key}.{k}", f"{v!r} must be positive")
        if dist == "lognormal" and k == "mean" and not v > 0:
            raise _fail(source, f"{key}.mean", f"{v!r}: a lognormal median must be > 0")
    if dist == "loguniform" and low <= 0:
        raise _fail(source, f"{key}.range", "a loguniform distribution needs low > 0")
    if "count" in table:
        raise _fail(source, f"{key}.count", "sets grid points; sampled factors have none")
    return Factor(name=name, low=low, high=high, distribution=dist, params=params)


# ---------------------------------------------------------------------------- points
def _check_points(spec: StudySpec) -> None:
    """Every design point's vehicle, speed and positions, before anything runs."""
    from ..analysis.comfort import BAND_SEGMENT_S
    from ..cosim.host import check_run, min_comfort_duration
    from ..cosim.results import default_transient

    seen: dict[VehicleParameters, None] = {}
    for i, point in enumerate(spec.points):
        where = f"design point {i} ({_describe(point)})"
        try:
            inputs = spec.resolve(point)
        except ValueError as exc:
            raise StudySpecError(f"{spec.source}: {where}: impossible vehicle: {exc}") from None
        p = inputs["params"]
        try:
            check_speed_kmh(inputs["speed_kmh"])
        except ValueError as exc:
            raise StudySpecError(f"{spec.source}: {where}: {exc}") from None
        if p not in seen:
            seen[p] = None
            L = p.carbody_length
            for x in spec.positions:
                if not 0.0 <= x <= L:
                    raise StudySpecError(
                        f"{spec.source}: study.positions: x = {x:g} m lies outside the carbody "
                        f"of {where} (0 ≤ x ≤ L = {L:g} m)"
                    )
        if spec.kind == "cosim":
            c = spec.cosim
            try:
                check_run(p, inputs["speed_kmh"], c["duration_s"], c["step_s"])
            except ValueError as exc:
                raise StudySpecError(f"{spec.source}: cosim: {exc}") from None
            shortest, why = min_comfort_duration(p), "plus 2 s of record"
            if "sperling_band" in spec.indices:
                shortest = default_transient(p) + BAND_SEGMENT_S
                why = f"plus one {BAND_SEGMENT_S:g} s segment for the band method"
            if not c["duration_s"] >= shortest:
                raise StudySpecError(
                    f"{spec.source}: cosim.duration_s: {c['duration_s']:g} s is too short for "
                    f"{where}: need at least {shortest:.1f} s (the discarded start-up "
                    f"transient {why})"
                )
            if inputs["profile"] is not None:
                _check_profile(spec, where, inputs)


def _check_profile(spec: StudySpec, where: str, inputs: dict[str, Any]) -> None:
    from ..cosim.host import check_run
    from ..track import read_profile

    try:
        profile = read_profile(inputs["profile"])
        check_run(
            inputs["params"],
            inputs["speed_kmh"],
            spec.cosim["duration_s"],
            spec.cosim["step_s"],
            profile,
        )
    except ValueError as exc:
        raise StudySpecError(f"{spec.source}: {where}: {exc}") from None


def _describe(point: Mapping[str, Any]) -> str:
    return ", ".join(f"{k}={v:g}" if isinstance(v, float) else f"{k}={v}" for k, v in point.items())
