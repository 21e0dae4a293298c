"""The native FMU with a carbody description (docs/design.md §7.1–7.2, issue 17 §4).

The C core reads the description from the bytes the build writes into ``resources/``
(``carbody_resource``) and assembles the same model as VerticalVehicle: tabulated shapes by
the natural cubic spline of docs/design.md §2.8, suspended equipment as extra coordinates, up
to 12 modes. Pinned here to the Python model through the ctypes probe of the core.
"""

from __future__ import annotations

import ctypes
import dataclasses
import struct
from pathlib import Path

import numpy as np
import pytest

from fmu_carbody import VehicleParameters, VerticalVehicle
from fmu_carbody.carbody import load_carbody
from fmu_carbody.fmu.interface import output_maps
from fmu_carbody.fmu.native.carbody import carbody_resource
from fmu_carbody.model.carbody import ModalCarbody
from fmu_carbody.model.equipment import Equipment

from .native_support import (
    assert_rows_close,
    fe_with_equipment,
    param_vector,
    ptr,
    python_state_space,
)

ROOT = Path(__file__).resolve().parent.parent
EXAMPLE = ROOT / "examples" / "data"
MAX_STATES, N_INPUTS, N_OUTPUTS = 2 * (6 + 12 + 6), 10, 24


def c_carbody_state_space(lib, params: VehicleParameters, sensors, data: bytes | None = None):
    """(A, B, C, D) of the C core for a vehicle with a carbody description."""
    data = carbody_resource(params.carbody) if data is None else data
    A, B = np.zeros(MAX_STATES**2), np.zeros(MAX_STATES * N_INPUTS)
    C, D = np.zeros(N_OUTPUTS * MAX_STATES), np.zeros(N_OUTPUTS * N_INPUTS)
    got, why = ctypes.c_int(0), ctypes.create_string_buffer(400)
    rc = lib.probe_carbody_state_space(
        ptr(param_vector(params, sensors)),
        data,
        len(data),
        *map(ptr, (A, B, C, D)),
        ctypes.byref(got),
        why,
        400,
    )
    assert rc == 0, why.value
    ns = got.value
    return (
        A[: ns * ns].reshape(ns, ns),
        B[: ns * N_INPUTS].reshape(ns, N_INPUTS),
        C[: N_OUTPUTS * ns].reshape(N_OUTPUTS, ns),
        D.reshape(N_OUTPUTS, N_INPUTS),
    )


def carbodies():
    yield "fe_carbody.toml", load_carbody(EXAMPLE / "fe_carbody.toml")
    yield "fe_carbody.uff", load_carbody(EXAMPLE / "fe_carbody.uff")
    yield "FE, 12 modes, 2 items", fe_with_equipment()
    beam = ModalCarbody.uniform_beam(VehicleParameters())
    yield "uniform beam, exact shapes", beam.with_equipment([Equipment(2e3, 5e6, 1e4, 8.0)])
    yield "tabulated beam, 5 stations", beam.tabulated(np.linspace(0.0, 24.5, 5))


@pytest.mark.slow
@pytest.mark.parametrize("name", [n for n, _ in carbodies()])
def test_carbody_state_space_equals_python(native_probe, name):
    cb = dict(carbodies())[name]
    params = VehicleParameters().with_carbody(cb)
    for sensors in ((0.0, cb.length / 2.0, cb.length), (1.3, 7.77, 23.9)):
        got = c_carbody_state_space(native_probe, params, sensors)
        ref = python_state_space(params, sensors)
        for g, r, what in zip(got, ref, "ABCD", strict=True):
            assert_rows_close(g, r, 1e-12, f"{name} {what}")


def c_shapes(lib, data: bytes, x: float, n: int) -> np.ndarray:
    y, why = np.zeros(12), ctypes.create_string_buffer(400)
    assert lib.probe_carbody_shapes(data, len(data), x, ptr(y), why, 400) == 0, why.value
    return y[:n]


def test_spline_in_c_equals_scipy_natural_spline(native_probe):
    """The C interpolation against scipy's natural CubicSpline (independent of spline.py),
    at stations, between them and at the ends, non-uniform stations."""
    from scipy.interpolate import CubicSpline

    cb = load_carbody(EXAMPLE / "fe_carbody.uff")
    data = carbody_resource(cb)
    x, y = np.array(cb.shapes.stations), np.array(cb.shapes.values)
    ref = CubicSpline(x, y, axis=1, bc_type="natural")
    for xq in (0.0, x[1], 0.5 * (x[3] + x[4]), 7.77, 12.25, x[-2], 24.5 - 1e-9, 24.5):
        got = c_shapes(native_probe, data, xq, cb.n_modes)
        assert np.abs(got - ref(xq)).max() <= 1e-13 * np.abs(y).max(), xq


def resigned(body: bytes) -> bytes:
    """``body`` (without checksum) with a valid FNV-1a 64: a well-formed file of bad data."""
    h = 14695981039346656037
    for byte in body:
        h = ((h ^ byte) * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return body + struct.pack("<Q", h)


def test_bad_carbody_bytes_are_refused_with_the_rule(native_probe):
    cb = fe_with_equipment(n_modes=3, items=2)
    good = carbody_resource(cb)
    body = bytearray(good[:-8])
    f64 = struct.Struct("<d")
    off_modes = 40 + 8 * 6
    cases = {
        "bad header": b"CVCARBDX" + good[8:],
        "truncated": good[:-16],
        "checksum": good[:-1] + bytes([good[-1] ^ 1]),
    }
    freq = bytearray(body)
    f64.pack_into(freq, off_modes, -1.0)
    cases["mode frequency"] = resigned(bytes(freq))
    ratio = bytearray(body)
    f64.pack_into(ratio, off_modes + 8, 1.0)
    cases["damping ratio"] = resigned(bytes(ratio))
    xc = bytearray(body)
    f64.pack_into(xc, 40 + 24, 30.0)
    cases["centre of mass"] = resigned(bytes(xc))
    many = bytearray(body)
    many[16:24] = struct.pack("<Q", 13)
    cases["modes"] = resigned(bytes(many))
    params = VehicleParameters().with_carbody(cb)
    pv = param_vector(params, (0.0, 1.0, 2.0))
    for rule, data in cases.items():
        why = ctypes.create_string_buffer(400)
        A = np.zeros(MAX_STATES**2)
        rc = native_probe.probe_carbody_state_space(
            ptr(pv),
            data,
            len(data),
            ptr(A),
            ptr(A),
            ptr(A),
            ptr(A),
            ctypes.byref(ctypes.c_int()),
            why,
            400,
        )
        assert rc == 1 and rule in why.value.decode(), (rule, why.value)


def test_resource_refuses_carbodies_beyond_the_c_limits():
    cb = fe_with_equipment(n_modes=3, items=1)
    seven = [Equipment(100.0, 1e5, 0.0, 5.0 + k, f"e{k}") for k in range(7)]
    with pytest.raises(ValueError, match="7 equipment items; the native FMU takes at most 6"):
        carbody_resource(cb.with_equipment(seven))


# ---------------------------------------------------------------------------- the FMU
OUT = [
    "carbody.acc_centre",
    "carbody.acc_bogie1",
    "carbody.acc_bogie2",
    "sensor.acc[1]",
    "sensor.acc[2]",
    "sensor.acc[3]",
    "carbody.z",
    "carbody.pitch",
    "flex.q[1]",
    "flex.q[4]",
    "bogie2.acc",
    "carbody.vel_bogie1",
    "secondary.deflection[2]",
]
#: Tunable parameters of a carbody build set through the FMU (the sensors away from the ends).
START = {
    "secondary.damping": 31e3,
    "primary.stiffness": 2.1e6,
    "bogie.half_wheelbase": 1.3,
    "sensor.fraction[1]": 0.13,
    "sensor.fraction[3]": 0.81,
}


@pytest.fixture(scope="module")
def two_items():
    return fe_with_equipment(n_modes=12, items=2)


def _reference(cb: ModalCarbody, start, t, z, slope, F, names):
    """An lsim/FOH solution (scipy.signal, tests/reference.py) of the Python state space."""
    from .reference import lsim_states

    params = dataclasses.replace(
        VehicleParameters(),
        secondary_damping=start["secondary.damping"],
        primary_stiffness=start["primary.stiffness"],
        half_wheelbase=start["bogie.half_wheelbase"],
    ).with_carbody(cb)
    L = cb.length
    sensors = (start["sensor.fraction[1]"] * L, 0.5 * L, start["sensor.fraction[3]"] * L)
    vehicle = VerticalVehicle(params)
    maps = {o.name: o for o in output_maps(vehicle, sensors)}
    C = np.vstack([maps[n].C for n in names])
    D = np.vstack([maps[n].D for n in names])
    # refine 4: lsim's own rounding with 12 lightly damped modes to 450 Hz is ~5e-11 of the
    # largest acceleration (refine 1, 2, 4 differ by that much), below the 1e-10 asked for.
    x = lsim_states(vehicle, t, z, F, np.zeros(vehicle.A.shape[0]), refine=4)
    return x[1:] @ C.T + np.hstack([z[1:], slope, F]) @ D.T


@pytest.mark.slow
@pytest.mark.parametrize("fmi_version", [2, 3])
@pytest.mark.parametrize("source", ["fe_carbody.toml", "two suspended items"])
def test_carbody_fmu_equals_lsim_of_the_python_state_space(
    fmu_cache, two_items, fmi_version, source
):
    """Issue 17 §5: the FMU built with a modal carbody equals an independent lsim of the
    Python state space to 1e-10 (random piecewise-linear track, random held forces, variable
    steps, tunable parameters set through the FMU), FMI 2 and 3."""
    from .fmu_driver import INPUT_NAMES
    from .native_support import carbody_fmu, slave

    cb = load_carbody(EXAMPLE / "fe_carbody.toml") if source.endswith("toml") else two_items
    path = carbody_fmu(fmu_cache, cb, fmi_version)
    rng = np.random.default_rng(17)
    steps = 5e-4 * rng.choice([1, 2, 3, 6], size=300)
    t = np.concatenate([[0.0], np.cumsum(steps)])
    z = 2e-3 * rng.standard_normal((t.size, 4))
    F = 3e3 * rng.standard_normal((steps.size, 2))
    slope = np.diff(z, axis=0) / steps[:, None]
    s = slave(path, fmi_version, start=START)
    try:
        rows = []
        for k in range(steps.size):
            s.set(dict(zip(INPUT_NAMES, [*z[k], *slope[k], *F[k]], strict=True)))
            assert s.step(t[k], steps[k]) == 0
            rows.append(s.get(OUT))
        assert s.errors() == []
        fixed = s.get(["carbody.mass", "carbody.length", "flex.frequency[1]", "sensor.x[3]"])
    finally:
        s.close()
    got = np.array(rows)
    ref = _reference(cb, START, t, z, slope, F, OUT)
    err = np.abs(got - ref).max(axis=0) / np.abs(ref).max(axis=0)
    assert err.max() < 1e-10, dict(zip(OUT, err, strict=True))
    want = [cb.mass, cb.length, cb.frequencies_hz[0], START["sensor.fraction[3]"] * cb.length]
    assert fixed == want


# ---------------------------------------------------------------------------- host and CLI
@pytest.mark.slow
def test_cli_build_and_host_run_a_carbody_and_refuse_a_mismatch(
    tmp_path, fmu_cache, native_fmu2, host_only_native_builds, monkeypatch
):
    """``fmu-carbody build --carbody FILE`` writes a carbody build; the host runs a vehicle
    with that carbody in it and in its own cached build with the same bits; an FMU that does
    not carry the vehicle's carbody is refused before anything runs."""
    from fmu_carbody.cli import main
    from fmu_carbody.cosim.host import simulate

    monkeypatch.setenv("FMU_CARBODY_CACHE", str(fmu_cache))
    toml = EXAMPLE / "fe_carbody.toml"
    assert main(["build", "--carbody", str(toml), "--out", str(tmp_path)]) == 0
    built = tmp_path / "CarbodyVertical.fmu"
    cb = load_carbody(toml)
    import zipfile

    with zipfile.ZipFile(built) as zf:
        assert zf.read("resources/carbody.bin") == carbody_resource(cb)
    params = VehicleParameters().with_carbody(cb)
    run = {"params": params, "speed_kmh": 200.0, "duration_s": 0.5, "step_s": 1e-3}
    kw = {"transient_s": 0.1, "outputs": ("carbody.acc_centre", "sensor.acc[2]")}
    a = simulate(fmu_path=built, **run, **kw)
    b = simulate(**run, **kw)  # the host's own carbody build, cached
    for name in kw["outputs"]:
        assert np.array_equal(a.outputs[name], b.outputs[name])
        assert np.abs(a.outputs[name]).max() > 0
    with pytest.raises(ValueError, match="was not built with carbody"):
        # The session's beam FMU (every platform): an ensure_fmu here, with native builds for
        # this machine only, could cache a one-platform beam FMU for the whole session.
        simulate(fmu_path=native_fmu2, **run, **kw)
    with pytest.raises(ValueError, match="but the vehicle is the uniform beam"):
        simulate(fmu_path=built, **{**run, "params": VehicleParameters()}, **kw)
    with pytest.raises(ValueError, match="native FMU only"):
        simulate(**run, **kw, backend="python")


# ---------------------------------------------------------------------------- conformance
@pytest.mark.slow
@pytest.mark.parametrize("fmi_version", [2, 3])
def test_carbody_fmu_refuses_a_bad_resource_at_instantiation(fmu_cache, tmp_path, fmi_version):
    """A replaced, damaged or missing resources/carbody.bin: Error at instantiation naming
    it, no instance, no crash (FMI 2 and 3)."""
    from fmpy import read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    from .native_support import carbody_fmu, extract_to

    cb = fe_with_equipment(n_modes=4, items=2)
    path = carbody_fmu(fmu_cache, cb, fmi_version)
    md = read_model_description(str(path))
    other = carbody_resource(fe_with_equipment(n_modes=3, items=1))
    cases = {
        "another carbody": (other, "not the carbody description this FMU was built with"),
        "truncated": (carbody_resource(cb)[:-9], "checksum differs"),
        "missing": (None, "cannot open the carbody description"),
    }
    for case, (data, message) in cases.items():
        root = extract_to(path, tmp_path / f"{case}-{fmi_version}")
        res = root / "resources" / "carbody.bin"
        res.unlink()
        if data is not None:
            res.write_bytes(data)
        messages = []
        cls = FMU2Slave if fmi_version == 2 else FMU3Slave
        s = cls(
            guid=md.guid,
            unzipDirectory=str(root),
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName="bad",
        )
        if fmi_version == 2:
            from fmpy.fmi2 import fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

            logger = fmi2CallbackLoggerTYPE(lambda *a, m=messages: m.append(a[4].decode()))
            cbs = fmi2CallbackFunctions()
            cbs.logger = logger
            with pytest.raises(Exception, match="Failed to instantiate"):
                s.instantiate(callbacks=cbs)
        else:
            with pytest.raises(Exception, match="Failed to instantiate"):
                s.instantiate(logMessage=lambda *a, m=messages: m.append(a[3].decode()))
        s.freeLibrary()
        assert any(message in m for m in messages), (case, messages)


@pytest.mark.slow
@pytest.mark.parametrize("fmi_version", [2, 3])
def test_carbody_fmu_start_values_and_fixed_parameters(fmu_cache, two_items, fmi_version):
    """Every parameter reads its declared start value with nothing set; the parameters taken
    from the description are calculated: they read the description, and a write is Error."""
    from fmpy import read_model_description

    from .native_support import carbody_fmu, slave

    path = carbody_fmu(fmu_cache, two_items, fmi_version)
    md = read_model_description(str(path))
    s = slave(path, fmi_version, init=False)
    try:
        s.fmu.enterInitializationMode(**({} if fmi_version == 2 else {"startTime": 0.0}))
        reals = {"Real", "Float64"}
        for v in md.modelVariables:
            if v.causality == "parameter" and v.type in reals:
                assert s.get([v.name]) == [float(v.start)], v.name
        cb = two_items
        fixed = {
            "carbody.mass": cb.mass,
            "carbody.pitch_inertia": cb.pitch_inertia,
            "carbody.length": cb.length,
            "bogie.half_spacing": (cb.suspension_positions[1] - cb.suspension_positions[0]) / 2,
            "flex.frequency[4]": cb.frequencies_hz[3],
            "flex.damping_ratio[1]": cb.damping_ratios[0],
        }
        causality = {v.name: v.causality for v in md.modelVariables}
        for name, value in fixed.items():
            assert causality[name] == "calculatedParameter"
            assert s.get([name]) == [value], name
        from .fmu_driver import status

        setter = s.fmu.setReal if fmi_version == 2 else s.fmu.setFloat64
        assert status(setter, [s.vr["carbody.mass"]], [1.0]) == 3
        assert s.get(["carbody.mass"]) == [cb.mass]
    finally:
        s.fmu.freeInstance()
