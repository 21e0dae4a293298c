"""A run of an SSP package as a :class:`~fmu_carbody.cosim.results.SimulationResult`
(docs/design.md §9.3): one constructor for libcosim's, fmpy's and the native loop's runs, so
the comfort indices of every run come from one code path."""

from __future__ import annotations

import numpy as np

from ..cosim.results import SimulationResult
from ..track import WheelsetInputs, get_spectrum

__all__ = ["system_result"]


def system_result(
    info, time_s, outputs, z, dz, forces, source, wall, loop: str
) -> SimulationResult:
    """A package run as a :class:`SimulationResult`: the track outputs ``z``, ``dz`` as the
    wheelset inputs, ``source`` as its FMU path, ``loop`` the loop or master that ran it
    (``"native"``, ``"libcosim"``, ``"fmpy"``)."""
    rate = np.vstack([dz[:-1], dz[-1:]]) if dz.shape[0] else dz
    inputs = WheelsetInputs(
        time=time_s,
        z=z,
        velocity=rate,
        chord_slope=rate,
        speed_kmh=info.speed_kmh,
        offsets=tuple(
            x - info.params.wheelset_positions[0] for x in info.params.wheelset_positions
        ),
        start=float(info.params.wheelset_positions[3] - info.params.wheelset_positions[0]),
        source=source,
    )
    return SimulationResult(
        time=time_s,
        outputs=outputs,
        inputs=inputs,
        forces=forces,
        params=info.params,
        speed_kmh=info.speed_kmh,
        duration_s=info.duration_s,
        step_s=info.step_s,
        track=info.spectrum or "measured profile",
        spectrum=None if info.spectrum is None else get_spectrum(info.spectrum),
        seed=info.seed if info.spectrum else None,
        controller=None if info.controller is None else repr(info.controller),
        sensors=info.sensors,
        fmu_path=source,
        wall_time_s=wall,
        transient_override_s=info.transient_s,
        loop=loop,
    )
