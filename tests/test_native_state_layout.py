"""The serialised FMU state of the native FMUs has the byte layout the table of
docs/design.md §7.5 documents: each field read at its documented offset from a real state
equals what the instance holds (values, time, phase, identity), the model blob has the
documented size and contents, and the checksum is FNV-1a 64 of all before."""

from __future__ import annotations

import struct

import numpy as np
import pytest
from fmpy import read_model_description

from fmu_carbody.fmu.native import package

from .fmu_driver import TRACK_Z, Slave
from .native_support import Slave3, get_state, serialise_state

HEADER = 688  # values start here (§7.5 table)
#: Model blob sizes of the §7.5 table; the LinearController's is 20 + 8 n_x.
BLOB = {"CarbodyVertical": 628, "TrackIrregularity": 4, "SkyhookController": 20}


def _u32(b: bytes, at: int) -> int:
    return struct.unpack_from("<I", b, at)[0]


def _f64s(b: bytes, at: int, n: int) -> np.ndarray:
    return np.frombuffer(b, "<f8", count=n, offset=at)


def _state_after_steps(path, fmi_version, start, inputs, steps=3, h=1e-3):
    s = (Slave if fmi_version == 2 else Slave3)(path, name="layout", start=start)
    for k in range(steps):
        s.set(inputs(k))
        s.fmu.doStep(k * h, h)
    return s, serialise_state(s, fmi_version, get_state(s, fmi_version))


def _check_header(blob: bytes, s, path, fmi_version, t: float, blob_size: int) -> list:
    md = read_model_description(str(path))
    n = len(md.modelVariables) - (fmi_version == 3)  # FMI 3: `time` is not in the table
    assert len(blob) == HEADER + 9 * n + blob_size + 8
    token = (md.guid if fmi_version == 2 else md.instantiationToken).encode()
    ident = md.coSimulation.modelIdentifier.encode()
    assert blob[0:8] == b"NFMUSTAT" and _u32(blob, 8) == 2 and _u32(blob, 12) == fmi_version
    assert blob[16:80] == ident.ljust(64, b"\0") and blob[80:144] == token.ljust(64, b"\0")
    assert (_u32(blob, 144), _u32(blob, 148), _u32(blob, 152), _u32(blob, 156)) == (
        n,
        blob_size,
        4,  # the step phase
        0,
    )
    assert _f64s(blob, 160, 2).tolist() == [t, 0.0] and blob[176:688] == bytes(512)
    # Stored values: the parameters and inputs (outputs and calculated parameters are computed).
    reals = [
        v
        for v in md.modelVariables
        if v.type in ("Real", "Float64") and v.causality in ("parameter", "input")
    ]
    got = s.fmu.getReal if fmi_version == 2 else s.fmu.getFloat64
    values = _f64s(blob, HEADER, n)
    for v, x in zip(reals, got([v.valueReference for v in reals]), strict=True):
        assert values[v.valueReference] == x, v.name
    assert struct.unpack_from("<Q", blob, len(blob) - 8)[0] == package.fnv1a64(blob[:-8])
    return md.modelVariables


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_carbody_state_layout(request, fmi_version):
    """The carbody blob: flags, then x (48), u_eff (10), last_z (4), hist_t (2), hist_z (2×4),
    slope (4) at the documented offsets; u_eff and last_z are the inputs of the last step
    (track held: dz = 0)."""
    path = request.getfixturevalue(f"native_fmu{fmi_version}")
    z = [[1e-3 * (k + j) for j in range(4)] for k in range(3)]
    s, blob = _state_after_steps(
        path, fmi_version, {}, lambda k: dict(zip(TRACK_Z, z[k], strict=True))
    )
    variables = _check_header(blob, s, path, fmi_version, 3e-3, BLOB["CarbodyVertical"])
    m = HEADER + 9 * (len(variables) - (fmi_version == 3))
    # built, have_last_z, slope_seen (no dz), warned_slope (z moved with dz = 0), n_history
    assert [_u32(blob, m + 4 * i) for i in range(5)] == [1, 1, 0, 1, 0]
    x = _f64s(blob, m + 20, 48)
    assert np.all(np.isfinite(x)) and np.any(x != 0.0) and not np.any(x[2 * (6 + 4) :])
    u_eff = _f64s(blob, m + 404, 10)
    assert u_eff.tolist() == [*z[2], 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
    assert _f64s(blob, m + 484, 4).tolist() == z[2]
    assert not np.any(_f64s(blob, m + 516, 2 + 8 + 4))  # no estimate mode: history unused


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_controller_and_track_state_layouts(request, fmi_version):
    """The SkyhookController blob holds the built flag and the held forces (those it outputs);
    the TrackIrregularity blob the built flag alone."""
    path = request.getfixturevalue(f"skyhook_fmu{fmi_version}")
    vel = ["carbody.vel_bogie1", "carbody.vel_bogie2"]
    s, blob = _state_after_steps(path, fmi_version, {}, lambda k: dict.fromkeys(vel, 0.01 * k))
    variables = _check_header(blob, s, path, fmi_version, 3e-3, BLOB["SkyhookController"])
    m = HEADER + 9 * (len(variables) - (fmi_version == 3))
    assert _u32(blob, m) == 1
    assert _f64s(blob, m + 4, 2).tolist() == s.get(["actuator.force[1]", "actuator.force[2]"])

    path = request.getfixturevalue(f"track_fmu{fmi_version}")
    s, blob = _state_after_steps(path, fmi_version, {}, lambda k: {})
    variables = _check_header(blob, s, path, fmi_version, 3e-3, BLOB["TrackIrregularity"])
    assert _u32(blob, HEADER + 9 * (len(variables) - (fmi_version == 3))) == 1
