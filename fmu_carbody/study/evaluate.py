"""What a worker runs: one chunk of analytic points, or one co-simulation (docs/design.md §8.3).

The functions here are pure: a :class:`PointEvaluator` (the study's settings, small and
picklable) and design points in, rows out. Each point's result is a list of rows
``{"position_m": x, "index": name, "value": v}``; a point that cannot be evaluated gives a
:class:`PointFailure` with its error instead, and the other points of its chunk go on.
"""

from __future__ import annotations

import atexit
import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..analysis import batch, ride
from ..analysis.comfort import sperling_from_rms
from ..model.parameters import VehicleParameters

__all__ = ["CARBODY_FACTORS", "PointEvaluator", "PointFailure", "resolve_point"]

#: Vehicle factors, applied in this order (bending modes after every plain field).
_SPECIAL = ("bending_frequency", "bending_damping")
#: Carbody factors (docs/design.md §8.2): the first equipment item's mass [kg], stiffness [N/m],
#: damping [N s/m] and position [m], and a scale on the carbody's EI [-].
CARBODY_FACTORS = (
    "equipment_mass",
    "equipment_stiffness",
    "equipment_damping",
    "equipment_position",
    "carbody_ei_scale",
)
_NOT_VEHICLE = ("speed_kmh", "track", "seed", "profile", *CARBODY_FACTORS)


def _carbody_changes(base: VehicleParameters, values: Mapping[str, Any]) -> VehicleParameters:
    """``base`` with the carbody factors of ``values`` applied (the first equipment item; EI
    scale: every flexible frequency × √scale, docs/design.md §2.7)."""
    used = [k for k in CARBODY_FACTORS if k in values]
    if not used:
        return base
    cb = base.carbody
    if cb is None:
        raise ValueError(f"{used[0]}: needs a carbody description ([base] carbody = FILE)")
    equip = {k[len("equipment_") :]: float(values[k]) for k in used if k.startswith("equipment")}
    if equip:
        if not cb.equipment:
            raise ValueError(f"{used[0]}: the carbody {cb.name!r} has no suspended equipment")
        first = dataclasses.replace(cb.equipment[0], **equip)
        cb = cb.with_equipment((first, *cb.equipment[1:]))
    if "carbody_ei_scale" in values:
        cb = cb.with_stiffness_scale(float(values["carbody_ei_scale"]))
    return base.with_carbody(cb)


@dataclass(frozen=True)
class PointFailure:
    """A point that could not be evaluated: the error, as ``"Type: message"``."""

    error: str

    @classmethod
    def of(cls, exc: BaseException) -> PointFailure:
        return cls(f"{type(exc).__name__}: {exc}")


def resolve_point(
    base: VehicleParameters, fixed: Mapping[str, Any], point: Mapping[str, Any]
) -> dict[str, Any]:
    """The inputs of one design point: ``params``, ``speed_kmh``, ``track``, ``seed``,
    ``profile`` (fixed values of the study, overridden by the point's factors)."""
    values = {**fixed, **point}
    changes = {k: float(v) for k, v in values.items() if k not in (*_SPECIAL, *_NOT_VEHICLE)}
    # bending_frequency / bending_damping: the first mode's f_1 and ξ_1 (ride.with_field).
    modal = {}
    for name, attr in zip(_SPECIAL, ("bending_frequencies", "bending_damping_ratios"), strict=True):
        if name in values:
            current = getattr(base, attr)
            if not current:
                raise ValueError(
                    f"{name}: the vehicle is rigid (no bending modes) so it has no f_1"
                )
            modal[attr] = (float(values[name]), *current[1:])
    p = base.replace(**changes) if changes else base
    if modal and p.carbody is not None:  # the description's first mode
        keys = {"bending_frequencies": "frequencies_hz", "bending_damping_ratios": "damping_ratios"}
        p = p.with_carbody(dataclasses.replace(p.carbody, **{keys[k]: v for k, v in modal.items()}))
    elif modal:
        p = p.replace(**modal)
    p = _carbody_changes(p, values)
    return {
        "params": p,
        "speed_kmh": float(values.get("speed_kmh", 200.0)),
        "track": values.get("track", "german_high"),
        "seed": int(values.get("seed", 0)),
        "profile": values.get("profile"),
    }


@dataclass(frozen=True)
class PointEvaluator:
    """The settings a worker needs to evaluate design points (no design: it stays small).

    Attributes
    ----------
    kind : {"analytic", "cosim"}
    method : {"frequency", "covariance"}
        Analytic method.
    positions : tuple of float
        Carbody positions [m].
    indices : tuple of str
        Comfort indices to compute.
    base : VehicleParameters
    fixed : dict
        Values of the non-vehicle settings that are not factors (speed_kmh, track, seed, ...).
    cosim : dict
        ``duration_s``, ``step_s``, ``controller`` (and skyhook ``gain``, ``force_limit``),
        optionally ``loop`` (``"native"``, the default, or ``"python"``).
    """

    kind: str
    method: str
    positions: tuple[float, ...]
    indices: tuple[str, ...]
    base: VehicleParameters
    fixed: dict[str, Any] = field(default_factory=dict)
    cosim: dict[str, Any] = field(default_factory=dict)

    def resolve(self, point: Mapping[str, Any]) -> dict[str, Any]:
        """See :func:`resolve_point`."""
        return resolve_point(self.base, self.fixed, point)

    def _rows(self, values: np.ndarray) -> list[dict[str, Any]]:
        """values[index, position] → tidy rows."""
        return [
            {"position_m": x, "index": name, "value": float(values[i, k])}
            for i, name in enumerate(self.indices)
            for k, x in enumerate(self.positions)
        ]

    # ------------------------------------------------------------------ analytic
    def analytic(self, points: Sequence[Mapping[str, Any]]) -> list[list[dict] | PointFailure]:
        """Rows of a chunk of analytic points: one batched evaluation (frequency method), or
        one covariance solve per point. A chunk that fails is retried point by point, so
        only the failing points are lost."""
        inputs: list[dict | PointFailure] = []
        for point in points:
            try:
                inputs.append(self.resolve(point))
            except ValueError as exc:
                inputs.append(PointFailure.of(exc))
        good = [i for i, inp in enumerate(inputs) if not isinstance(inp, PointFailure)]
        out: list[Any] = list(inputs)
        if self.method == "frequency" and good:
            try:
                values = self._frequency([inputs[i] for i in good])
                for j, i in enumerate(good):
                    out[i] = self._rows(values[j])
                return out
            except Exception:  # isolate the failing point below
                pass
        for i in good:
            try:
                if self.method == "frequency":
                    out[i] = self._rows(self._frequency([inputs[i]])[0])
                else:
                    out[i] = self._rows(self._covariance(inputs[i]))
            except Exception as exc:  # recorded with the point
                out[i] = PointFailure.of(exc)
        return out

    def _frequency(self, inputs: list[dict]) -> np.ndarray:
        """W_z (points, indices, positions) by the batched frequency method."""
        var = batch.weighted_variances(
            [inp["params"] for inp in inputs],
            [inp["speed_kmh"] for inp in inputs],
            self.positions,
            [inp["track"] for inp in inputs],
            [_ANALYTIC[name][0] for name in self.indices],
        )
        out = np.empty_like(var)
        for i, name in enumerate(self.indices):
            out[:, i] = _ANALYTIC[name][1](np.sqrt(var[:, i]))
        return out

    def _covariance(self, inp: dict) -> np.ndarray:
        wz = ride.sperling(
            inp["params"], inp["speed_kmh"], self.positions, inp["track"], method="covariance"
        )
        return np.array([wz for _ in self.indices])  # "sperling" is the only index here

    # ------------------------------------------------------------------ cosim
    def cosimulate(self, point: Mapping[str, Any]) -> list[dict] | PointFailure:
        """Rows of one co-simulation point (an FMU run through
        :func:`fmu_carbody.cosim.host.simulate` with its default FMU, in the native loop;
        docs/design.md §7.7)."""
        try:
            return self._rows(self._cosim_values(self.resolve(point)))
        except Exception as exc:  # recorded with the point
            return PointFailure.of(exc)

    def _cosim_values(self, inp: dict) -> np.ndarray:
        from ..cosim.control import ControllerFmu, Skyhook
        from ..cosim.host import simulate
        from ..track import read_profile

        _skip_native_teardown_at_exit()
        c = self.cosim
        controller = None
        loop = c.get("loop", "native")
        if c.get("controller") == "skyhook":
            # The SkyhookController FMU stepped first (Gauss-Seidel): the undelayed law of
            # Skyhook, bit for bit, in the native loop (docs/design.md §7.7, §9.4).
            controller = Skyhook(c.get("gain", 40e3), c.get("force_limit", 10e3))
            if loop == "native":
                controller = ControllerFmu.skyhook(controller)
        track = read_profile(inp["profile"]) if inp["profile"] else inp["track"]
        x = list(self.positions)
        sensors = (x + [x[-1]] * 3)[:3]
        outputs = [f"sensor.acc[{k + 1}]" for k in range(len(x))]
        result = simulate(
            params=inp["params"],
            speed_kmh=inp["speed_kmh"],
            duration_s=c["duration_s"],
            step_s=c["step_s"],
            track=track,
            seed=inp["seed"],
            controller=controller,
            outputs=outputs,
            sensors=sensors,
            progress=False,
            controller_delay_steps=None if controller is None else 0,
            loop=loop,
        )
        methods = {"sperling": "filter", "sperling_band": "band"}
        values = np.empty((len(self.indices), len(x)))
        for i, name in enumerate(self.indices):
            for k, out in enumerate(outputs):
                wz = result.sperling(out, methods[name])
                values[i, k] = math.nan if wz is None else wz
        return values


#: Analytic indices: the weighting and the map from weighted RMS a_w [m/s²] to the index.
#: Further standards (ISO 2631 W_b/W_k, EN 12299) plug in here as (weighting, map) pairs.
_ANALYTIC = {"sperling": (batch.SPERLING, sperling_from_rms)}

_EXIT_GUARD: list[bool] = []


def _skip_native_teardown_at_exit() -> None:
    """Once per process: end it without the native library teardown that can abort after
    a pythonfmu FMU was loaded (docs/design.md §6) — a worker process then exits cleanly."""
    if not _EXIT_GUARD:
        from ..fmu import exit_skipping_native_teardown

        atexit.register(exit_skipping_native_teardown, 0)
        _EXIT_GUARD.append(True)
