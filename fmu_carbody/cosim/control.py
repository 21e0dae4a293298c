"""Suspension controllers for closed-loop co-simulation (:func:`fmu_carbody.cosim.host.simulate`).

A controller is any callable ``controller(t, outputs) -> (F_1, F_2)`` called once per
communication step: ``t`` is the time t_k [s], ``outputs`` a read-only mapping from FMU output
names to their values at t_k, and (F_1, F_2) the actuator forces [N] held over the step from
t_k (docs/design.md §2.4: +F_j on the carbody above bogie j, −F_j on bogie j). A controller may
list the outputs it reads in a ``required_outputs`` attribute; the runner records them too.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["ControllerFmu", "PassiveController", "Skyhook"]


@dataclass(frozen=True)
class Skyhook:
    """Skyhook damping of the carbody above each bogie: F_j = sat(−c_sky v_j, F_max).

    v_j is the absolute vertical velocity of the carbody above bogie j (FMU outputs
    ``carbody.vel_bogie1`` and ``carbody.vel_bogie2``). The actuator then acts like a damper
    between the carbody and an inertial "sky", which damps the carbody bounce and pitch without
    transmitting the track velocity as a passive damper does.

    Parameters
    ----------
    gain : float
        c_sky [N s/m], ≥ 0 (typically 30–60 kN s/m per bogie for a 36 t carbody).
    force_limit : float
        F_max [N] > 0, the actuator saturation; ``math.inf`` for none.
    """

    gain: float
    force_limit: float = 10e3

    required_outputs = ("carbody.vel_bogie1", "carbody.vel_bogie2")

    def __post_init__(self) -> None:
        if not (math.isfinite(self.gain) and self.gain >= 0.0):
            raise ValueError(f"gain = {self.gain!r}: skyhook gain must be finite and ≥ 0 N s/m")
        if not (self.force_limit > 0.0) or math.isnan(self.force_limit):
            raise ValueError(f"force_limit = {self.force_limit!r}: must be > 0 N")

    def __call__(self, t: float, outputs: Mapping[str, float]) -> tuple[float, float]:
        lim = self.force_limit
        f1 = -self.gain * outputs["carbody.vel_bogie1"]
        f2 = -self.gain * outputs["carbody.vel_bogie2"]
        return (min(max(f1, -lim), lim), min(max(f2, -lim), lim))


@dataclass(frozen=True)
class PassiveController:
    """A controller that always returns zero force: the passive vehicle, through the loop."""

    required_outputs = ()

    def __call__(self, t: float, outputs: Mapping[str, float]) -> tuple[float, float]:
        return (0.0, 0.0)


@dataclass(frozen=True)
class ControllerFmu:
    """A native controller FMU (FMI 2.0 or 3.0) coupled to the vehicle FMU in the host's native
    loop.

    A fixed-step Jacobi master (docs/design.md §7.7, §9.4): per step the controller's outputs
    at t_k are the actuator forces held over [t_k, t_{k+1}], its inputs are set to the vehicle
    outputs of the same names at t_k, and both FMUs step from t_k. For a sampled controller
    (the SkyhookController) that is the one-step delay of ``controller_delay_steps=1``.

    Parameters
    ----------
    fmu_path : str or Path
        The controller FMU (native, FMI 2.0 or 3.0 co-simulation).
    parameters : mapping of str to float
        Real parameter values set before initialisation, by name.
    inputs : tuple of str
        Controller inputs (1 to 32), set from the vehicle outputs of the same names.
    outputs : tuple of 2 str
        Controller outputs that give the forces F_1, F_2 [N].
    """

    fmu_path: str | os.PathLike
    parameters: Mapping[str, float] = field(default_factory=dict)
    inputs: tuple[str, ...] = ("carbody.vel_bogie1", "carbody.vel_bogie2")
    outputs: tuple[str, str] = ("actuator.force[1]", "actuator.force[2]")

    @property
    def required_outputs(self) -> tuple[str, ...]:
        """The vehicle outputs the controller reads (recorded too)."""
        return self.inputs

    @classmethod
    def skyhook(
        cls, law: Skyhook, cache_root: str | os.PathLike | None = None, fmi_version: int = 2
    ) -> ControllerFmu:
        """The native SkyhookController FMU of ``fmi_version`` (2 or 3; built once and cached)
        with the parameters of ``law``: the same bits as ``law`` delayed one step
        (docs/design.md §9.2)."""
        from ..fmu.native.controller import ensure_skyhook_fmu

        return cls(
            Path(ensure_skyhook_fmu(fmi_version, cache_root)),
            {"skyhook.gain": float(law.gain), "skyhook.force_limit": float(law.force_limit)},
        )
