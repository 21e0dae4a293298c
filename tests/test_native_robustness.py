"""Statuses, FMU state and instances of the native FMU through fmpy's FMU2Slave and FMU3Slave,
and a call-sequence fuzz under AddressSanitizer and UBSan (docs/design.md §7.4-7.5)."""

from __future__ import annotations

import ctypes
import re
import struct

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from fmu_carbody import VehicleParameters, VerticalVehicle
from fmu_carbody.fmu.interface import output_maps, parameters_from_values
from fmu_carbody.fmu.native import CARBODY, package

from .fmu_driver import TRACK_DZ, TRACK_Z
from .fmu_runs import ROBUSTNESS_OUTPUTS as OUT  # the same track and outputs
from .fmu_runs import run_steps as _steps
from .fmu_runs import sine_track as _track
from .native_support import DATA, build_sanitized, run_sanitized, slave
from .native_support import deserialise_state as _deserialise
from .native_support import get_state as _get_state
from .native_support import serialise_state as _serialise
from .native_support import set_state as _set_state

FMI = [2, 3]
N_MODES_VR = [v.name for v in CARBODY.variables()].index("flex.n_modes")
#: Start of the model blob in a serialised state and of its slope-estimate sample count (the
#: layout table of docs/design.md §7.5: header, 8-byte values and 1-byte flags of every variable).
MODEL_BLOB = 688 + 9 * len(CARBODY.variables())
N_HISTORY = MODEL_BLOB + 16


#: The beam FMU, and a carbody build (12 modes, 2 suspended items; issue 17 §4) in the slow
#: tier: the tests that take ``kind`` run on both.
KINDS = ["native_fmu", pytest.param("carbody_data_fmu", marks=pytest.mark.slow)]
#: Per kind: a parameter fixed after initialisation, and parameter changes a user makes (a
#: carbody build calculates carbody.mass and flex.n_modes from its description).
FIXED = {"native_fmu": "carbody.mass", "carbody_data_fmu": "secondary.damping"}
CHANGED = {
    "native_fmu": ({"carbody.mass": 40_000.0, "flex.n_modes": 1}, {"flex.n_modes": 3}),
    "carbody_data_fmu": ({"secondary.damping": 2.5e4, "bogie.half_wheelbase": 1.1}, {}),
}


def _fmu(request, fmi_version, kind="native_fmu"):
    return request.getfixturevalue(f"{kind}{fmi_version}")


def _status(call, *args):
    """fmpy raises for statuses above Warning: return the status instead."""
    try:
        call(*args)
    except FMICallException as exc:
        return exc.status
    return 0


BAD = [
    ({"carbody.mass": -1.0}, "carbody.mass", "must be positive"),
    ({"primary.damping": -5.0}, "primary.damping", "must not be negative"),
    ({"bogie.half_wheelbase": 9.0}, "bogie.half_wheelbase", "l_w < l_b"),
    ({"bogie.half_spacing": 11.5}, "bogie.half_spacing", "inside the carbody"),
    ({"flex.damping_ratio[2]": 1.5}, "flex.damping_ratio[2]", "[0, 1)"),
    ({"flex.frequency[1]": 0.0}, "flex.frequency[1]", "must be positive"),
    ({"carbody.length": float("nan")}, "carbody.length", "must be finite"),
    ({"sensor.fraction[3]": 1.25}, "sensor.fraction[3]", "must lie in [0, 1]"),
    ({"sensor.fraction[1]": -0.5}, "sensor.fraction[1]", "must lie in [0, 1]"),
    ({"flex.damping_ratio[4]": 1.0}, "flex.damping_ratio[4]", "also of unused modes"),
    ({"flex.n_modes": 5}, "flex.n_modes", "0..4"),
    ({"flex.n_modes": -1}, "flex.n_modes", "0..4"),
]


@pytest.mark.slow
@pytest.mark.parametrize("fmi_version", FMI)
@pytest.mark.parametrize(("start", "name", "rule"), BAD, ids=[b[1] + str(b[0]) for b in BAD])
def test_invalid_parameter_is_an_error_at_exit_initialisation(
    request, fmi_version, start, name, rule
):
    s = slave(_fmu(request, fmi_version), fmi_version, init=False)
    try:
        s.set(start)
        if fmi_version == 2:
            s.fmu.setupExperiment(startTime=0.0)
            s.fmu.enterInitializationMode()
        else:
            s.fmu.enterInitializationMode(startTime=0.0)
        assert _status(s.fmu.exitInitializationMode) == 3  # Error
        (message,) = s.errors()
        assert f"invalid parameter {name} =" in message and rule in message, message
        for k in range(3):  # terminated: every doStep is an Error naming the cause
            assert s.step(k * 1e-3, 1e-3) == 3
            assert name in s.errors()[-1] and "Reset" in s.errors()[-1]
        terminated = [s.vr["status.terminated"]]
        assert s.fmu.getBoolean(terminated) == [True]
        if fmi_version == 2:
            assert s.fmu.getBooleanStatus(3) is True  # fmi2Terminated
        s.fmu.reset()
        s.initialize({})
        before = len(s.errors())
        rows = _steps(s, 0, 5)
        assert len(s.errors()) == before and np.all(np.isfinite(rows))
        assert s.fmu.getBoolean(terminated) == [False]
    finally:
        s.fmu.freeInstance()


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("fmi_version", FMI)
def test_non_finite_initial_input_fails_initialisation_by_name(request, fmi_version, kind):
    s = slave(_fmu(request, fmi_version, kind), fmi_version, init=False)
    try:
        if fmi_version == 2:  # fmu_driver.Slave returns the status of exitInitializationMode
            assert s.initialize({"actuator.force[2]": float("nan")}) == 3
        else:
            with pytest.raises(FMICallException):
                s.initialize({"actuator.force[2]": float("nan")})
        assert "actuator.force[2] = nan" in s.errors()[0]
    finally:
        s.fmu.freeInstance()


@pytest.mark.parametrize("fmi_version", FMI)
@pytest.mark.parametrize("bad", [float("nan"), float("inf"), -float("inf")])
@pytest.mark.parametrize("kind", KINDS)
def test_non_finite_input_is_discarded_and_leaves_the_state(request, fmi_version, bad, kind):
    path = _fmu(request, fmi_version, kind)
    ref, s = slave(path, fmi_version, name="ref"), slave(path, fmi_version, name="bad")
    try:
        a = _steps(ref, 0, 20)
        _steps(s, 0, 10)
        s.set({"track.dz[3]": bad})
        before = s.get(OUT)
        assert s.step(0.010, 1e-3) == 2  # Discard
        assert "track.dz[3]" in s.errors()[-1] and "state unchanged" in s.errors()[-1]
        s.set(_track(9))  # the inputs of the last good step: outputs as before
        s.set({"track.dz[3]": _track(9)["track.dz[3]"]})
        assert s.get(OUT)[3] == before[3]  # carbody.z: no feedthrough, state untouched
        b = _steps(s, 10, 20)  # finite inputs again: the run continues as if never sent
        np.testing.assert_array_equal(a[10:], b)
    finally:
        ref.close()
        s.close()


@pytest.mark.slow
@pytest.mark.parametrize("fmi_version", FMI)
@pytest.mark.parametrize("h", [0.0, -1e-3, float("nan"), float("inf"), 1e300])
@pytest.mark.parametrize("kind", ["native_fmu", "carbody_data_fmu"])
def test_a_step_that_cannot_be_taken_is_discarded(request, fmi_version, h, kind):
    path = _fmu(request, fmi_version, kind)
    ref, s = slave(path, fmi_version, name="ref"), slave(path, fmi_version, name="bad")
    try:
        a = _steps(ref, 0, 6)
        _steps(s, 0, 3)
        x = s.get(OUT)
        assert s.step(0.003, h) == 2
        assert "refused, state unchanged" in s.errors()[-1]
        assert s.get(OUT) == x
        np.testing.assert_array_equal(_steps(s, 3, 6), a[3:])
        if fmi_version == 3:  # lastSuccessfulTime stays at the last good step
            s.set(_track(6))
            out = (ctypes.c_bool(), ctypes.c_bool(), ctypes.c_bool(), ctypes.c_double())
            args = (s.fmu.component, 0.006, h, True, *(ctypes.byref(o) for o in out))
            assert _status(s.fmu.fmi3DoStep, *args) == 2
            assert out[3].value == pytest.approx(0.006)
            assert not out[0].value and not out[1].value and not out[2].value
    finally:
        ref.close()
        s.close()


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("fmi_version", FMI)
def test_wrong_state_calls_unknown_references_and_null_pointers_are_errors(
    request, fmi_version, kind
):
    path = _fmu(request, fmi_version, kind)
    s = slave(path, fmi_version, init=False)
    f = s.fmu
    c = f.component
    acc = s.vr["carbody.acc_centre"]
    try:
        assert s.step(0.0, 1e-3) == 3  # before initialisation
        if fmi_version == 2:
            assert _status(f.getReal, [acc]) == 3  # not readable in Instantiated
            assert _status(f.exitInitializationMode) == 3
            f.setupExperiment(startTime=0.0)
            f.enterInitializationMode()
            assert _status(f.setupExperiment) == 3
        else:
            assert _status(f.getFloat64, [acc]) == 3
            assert _status(f.exitInitializationMode) == 3
            f.enterInitializationMode(startTime=0.0)
        assert _status(f.enterInitializationMode) == 3
        assert _status(f.terminate) == 3
        f.exitInitializationMode()
        set_real = f.setReal if fmi_version == 2 else f.setFloat64
        get_real = f.getReal if fmi_version == 2 else f.getFloat64
        assert _status(set_real, [s.vr[FIXED[kind]]], [1.0]) == 3  # fixed after init
        assert _status(set_real, [acc], [1.0]) == 3  # an output
        assert _status(set_real, [9999], [1.0]) == 3
        assert _status(get_real, [9999]) == 3
        assert _status(get_real, [s.vr["flex.n_modes"]]) == 3  # an Integer, not a Real
        # Several references: checked in full before anything is applied.
        z1 = s.vr["track.z[1]"]
        assert _status(set_real, [z1, 9999], [0.5, 1.0]) == 3
        assert get_real([z1]) == [0.0]
        # NULL arrays and instances.
        if fmi_version == 2:
            assert _status(f.fmi2GetReal, c, None, 3, None) == 3
            assert _status(f.fmi2DoStep, None, 0.0, 1e-3, 1) == 3
            assert _status(f.fmi2GetFMUstate, c, None) == 3
            assert _status(f.fmi2SetFMUstate, c, None) == 3
            f.fmi2FreeInstance(None)
        else:
            assert _status(f.fmi3GetFloat64, c, None, 3, None, 3) == 3
            flag, t = ctypes.c_bool(), ctypes.c_double()
            assert _status(f.fmi3DoStep, c, 0.0, 1e-3, True, None, None, None, None) == 3
            flags = [ctypes.byref(flag)] * 3
            assert _status(f.fmi3DoStep, None, 0.0, 1e-3, True, *flags, ctypes.byref(t)) == 3
            assert _status(f.fmi3GetFMUState, c, None) == 3
            vr = (ctypes.c_uint32 * 1)(z1)
            val = (ctypes.c_double * 2)(1.0, 2.0)
            assert _status(f.fmi3SetFloat64, c, vr, 1, val, 2) == 3  # nValues != scalars named
            f.fmi3FreeInstance(None)
        errors = s.errors()
        assert any("must not be called in state" in e for e in errors)
        assert any("9999" in e for e in errors)
        assert any(f"{FIXED[kind]} is a fixed parameter" in e for e in errors)
        assert any("carbody.acc_centre" in e and "not settable" in e for e in errors)
        assert s.step(0.0, 1e-3) == 0  # nothing of that harmed the instance
    finally:
        s.close()


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("fmi_version", FMI)
def test_percent_in_logged_text_is_safe(request, fmi_version, kind):
    """FMI 2 hosts format messages printf-style: every % arrives doubled. FMI 3 messages are
    plain text and arrive as they are."""
    s = slave(_fmu(request, fmi_version, kind), fmi_version)
    try:
        assert _status(s.fmu.setDebugLogging, True, ["100%s %d %n"]) == 3
        message = s.errors()[-1]
    finally:
        s.close()
    if fmi_version == 2:
        assert "100%%s %%d %%n" in message
        assert "%" not in message.replace("%%", "")
    else:
        assert "100%s %d %n" in message


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("fmi_version", FMI)
def test_reset_restores_a_clean_instance(request, fmi_version, kind):
    path = _fmu(request, fmi_version, kind)
    s = slave(path, fmi_version, start=CHANGED[kind][0])
    try:
        first = _steps(s, 0, 30)
        s.fmu.reset()
        s.initialize({})
        clean = _steps(s, 0, 30)
    finally:
        s.close()
    fresh = slave(path, fmi_version)
    try:
        np.testing.assert_array_equal(clean, _steps(fresh, 0, 30))
    finally:
        fresh.close()
    assert not np.allclose(first, clean)


@pytest.mark.parametrize("fmi_version", FMI)
@pytest.mark.parametrize("serialise", [False, True], ids=["get-set", "serialise"])
@pytest.mark.parametrize("kind", KINDS)
def test_restored_state_continues_bit_identically(request, fmi_version, serialise, kind):
    path = _fmu(request, fmi_version, kind)
    s = slave(path, fmi_version, start={**CHANGED[kind][1], "sensor.fraction[1]": 0.25})
    try:
        _steps(s, 0, 100)
        s.set({"actuator.force[1]": 2e3})  # a state taken after an input was set
        state = _get_state(s, fmi_version)
        outputs = s.get(OUT)
        blob = _serialise(s, fmi_version, state) if serialise else None
        straight = _steps(s, 100, 200)
        if serialise:  # into a *new* instance with other parameters
            other = slave(path, fmi_version, name="other", start=CHANGED[kind][0])
            _set_state(other, fmi_version, _deserialise(other, fmi_version, blob))
            assert other.get(OUT) == outputs
            resumed = _steps(other, 100, 200)
            other.close()
        else:
            _set_state(s, fmi_version, state)
            assert s.get(OUT) == outputs  # the same outputs, with the input as set
            resumed = _steps(s, 100, 200)
    finally:
        s.close()
    np.testing.assert_array_equal(resumed, straight)


def _fnv1a(data: bytes) -> int:
    h = 14695981039346656037
    for b in data:
        h = ((h ^ b) * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return h


def _reseal(data: bytearray) -> bytes:
    data[-8:] = struct.pack("<Q", _fnv1a(bytes(data[:-8])))
    return bytes(data)


def _corruptions(blob: bytes):
    flipped = bytearray(blob)
    flipped[700] ^= 0x10
    model = bytearray(blob)
    model[16:31] = b"OtherModel\0\0\0\0\0"
    version = bytearray(blob)
    version[8] = 9
    old = bytearray(blob)  # format version 1: before the slope-estimate history
    old[8] = 1
    # A well-sealed initialised state with flex.n_modes = 7 (layout: common/fmu_base.c, values
    # from byte 176 + 512, 8 bytes per value reference).
    n_modes = bytearray(blob)
    at = 688 + 8 * N_MODES_VR
    n_modes[at : at + 8] = struct.pack("<d", 7.0)
    history = bytearray(blob)  # three slope-estimate samples where two are kept
    history[N_HISTORY : N_HISTORY + 4] = struct.pack("<I", 3)
    return {
        "slope-estimate history of 3 samples": _reseal(history),
        "truncated": blob[:-1],
        "too long": blob + b"\0",
        "empty": b"",
        "flipped bit": bytes(flipped),
        "other model": _reseal(model),
        "other format version": _reseal(version),
        "format version 1": _reseal(old),
        "invalid parameter": _reseal(n_modes),
        "not a state": b"x" * len(blob),
    }


@pytest.mark.parametrize("fmi_version", FMI)
def test_malformed_states_are_errors_and_change_nothing(request, fmi_version, native_fmu2):
    path = _fmu(request, fmi_version)
    s = slave(path, fmi_version)
    ref = slave(path, fmi_version, name="ref")
    try:
        _steps(s, 0, 50)
        blob = _serialise(s, fmi_version, _get_state(s, fmi_version))
        expected = _steps(ref, 0, 80)[50:]
        cases = _corruptions(blob)
        if fmi_version == 3:  # an FMI 2 state of the same model is foreign too
            other = slave(native_fmu2, 2, name="fmi2")
            cases["FMI 2 state"] = _serialise(other, 2, _get_state(other, 2))
            other.close()
        for what, bad in cases.items():
            n_errors = len(s.errors())
            assert _status(_deserialise, s, fmi_version, bad) == 3, what
            assert len(s.errors()) == n_errors + 1, what
            if what == "format version 1":
                assert "state format version 1; this FMU reads version 2" in s.errors()[-1]
            if what.startswith("slope-estimate"):
                assert "slope-estimate history of 3 samples" in s.errors()[-1]
        assert not any("Fatal" in e for e in s.errors())
        np.testing.assert_array_equal(_steps(s, 50, 80), expected)
    finally:
        s.close()
        ref.close()


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("fmi_version", FMI)
def test_states_of_other_instances_are_refused(request, fmi_version, kind):
    path = _fmu(request, fmi_version, kind)
    a, b = slave(path, fmi_version, name="a"), slave(path, fmi_version, name="b")
    try:
        state = _get_state(a, fmi_version)
        assert _status(_set_state, b, fmi_version, state) == 3
        assert "not one of this instance's" in b.errors()[-1]
    finally:
        a.close()
        b.close()


@pytest.mark.slow
@pytest.mark.parametrize("fmi_version", FMI)
def test_instances_with_different_parameters_are_independent(request, fmi_version):
    path = _fmu(request, fmi_version)
    soft = {"flex.frequency[1]": 6.0, "secondary.damping": 35e3}
    stiff = {"flex.n_modes": 4, "primary.stiffness": 3e6}
    starts = [{}, soft, stiff]
    live = [slave(path, fmi_version, name=f"i{i}", start=st) for i, st in enumerate(starts)]
    rows: list[list] = [[], [], []]
    try:
        for k in range(150):  # interleaved in one process
            for s, r in zip(live, rows, strict=True):
                r.append(_steps(s, k, k + 1)[0])
    finally:
        for s in live:
            s.close()
    for start, r in zip(starts, rows, strict=True):
        alone = slave(path, fmi_version, name="alone", start=start)
        try:
            np.testing.assert_array_equal(np.array(r), _steps(alone, 0, 150))
        finally:
            alone.close()
    # And each equals the bare discrete model of its own parameters.
    from fmu_carbody.model.discrete import DiscreteVehicle

    params, sensors = parameters_from_values(soft)
    dv = DiscreteVehicle(
        params, {o.name: (o.C, o.D) for o in output_maps(VerticalVehicle(params), sensors)}
    )
    u = np.array([[*_track(k).values(), 0.0, 0.0] for k in range(150)])
    _, y = dv.simulate(1e-3, u[:, :4], u[:, 4:8], u[:, 8:])
    idx = [dv.output_names.index(n) for n in OUT]
    np.testing.assert_allclose(np.array(rows[1]), y[:, idx], rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize("fmi_version", FMI)
def test_sensor_fractions_follow_the_carbody_length(request, fmi_version):
    """sensor.fraction[1..3] (unless set 0, 0.5, 1) place the sensors on the carbody.length in
    force; the calculated sensor.x[1..3] read fraction × L: the same outputs as with every
    fraction set explicitly, and setting sensor.x is an Error that changes nothing."""
    path = _fmu(request, fmi_version)
    names = ["sensor.acc[1]", "sensor.acc[2]", "sensor.acc[3]", "carbody.acc_centre"]
    runs = []
    for start in (
        {"carbody.length": 30.0, "sensor.fraction[1]": 1 / 6},
        {
            "carbody.length": 30.0,
            "sensor.fraction[1]": 1 / 6,
            "sensor.fraction[2]": 0.5,
            "sensor.fraction[3]": 1.0,
        },
    ):
        s = slave(path, fmi_version, start=start)
        try:
            assert s.get(["sensor.x[1]", "sensor.x[2]", "sensor.x[3]"]) == [5.0, 15.0, 30.0]
            rows = []
            for k in range(60):
                s.set(_track(k))
                assert s.step(k * 1e-3, 1e-3) == 0
                rows.append(s.get(names))
            runs.append(np.array(rows))
        finally:
            s.close()
    np.testing.assert_array_equal(runs[0], runs[1])
    np.testing.assert_array_equal(runs[0][:, 1], runs[0][:, 3])  # sensor 2 at L/2
    s = slave(path, fmi_version, init=False)
    try:
        set_real = s.fmu.setReal if fmi_version == 2 else s.fmu.setFloat64
        assert _status(set_real, [s.vr["sensor.x[3]"]], [20.0]) == 3  # Error
        assert "sensor.x[3] (value reference 21) is computed by the FMU" in s.errors()[-1]
        s.initialize({})
        assert s.get(["sensor.x[3]"]) == [24.5]
    finally:
        s.close()


@pytest.mark.parametrize("fmi_version", FMI)
def test_zero_slope_with_a_moving_track_warns_once(request, fmi_version):
    path = _fmu(request, fmi_version)
    s = slave(path, fmi_version)
    try:
        for k in range(20):
            s.set({n: v for n, v in _track(k).items() if n in TRACK_Z})
            assert s.step(k * 1e-3, 1e-3) == 0
        warnings = [m for status, m in s.messages if status == 1]
    finally:
        s.close()
    assert len(warnings) == 1 and "track.dz stays 0" in warnings[0]
    quiet = slave(path, fmi_version, name="quiet")
    try:
        _steps(quiet, 0, 20)  # slopes given: no warning
        assert [m for status, m in quiet.messages if status == 1] == []
    finally:
        quiet.close()


def test_input_derivative_of_track_z_is_the_step_slope(native_fmu2):
    """fmi2SetRealInputDerivatives(track.z[j], order 1) sets the step's slope track.dz[j]."""
    a, b = slave(native_fmu2, 2, name="a"), slave(native_fmu2, 2, name="b")
    try:
        va = [a.vr[n] for n in TRACK_Z]
        rows_a, rows_b = [], []
        for k in range(50):
            track = _track(k)
            a.set(track)
            rows_a.append((a.step(k * 1e-3, 1e-3), a.get(OUT)))
            b.set({n: track[n] for n in TRACK_Z})
            b.fmu.setRealInputDerivatives(va, [1] * 4, [track[n] for n in TRACK_DZ])
            rows_b.append((b.step(k * 1e-3, 1e-3), b.get(OUT)))
        assert rows_a == rows_b
        assert _status(b.fmu.setRealInputDerivatives, va[:1], [0], [1.0]) == 3
        assert _status(b.fmu.setRealInputDerivatives, [b.vr["carbody.z"]], [1], [1.0]) == 3
    finally:
        a.close()
        b.close()


@pytest.mark.parametrize("fmi_version", FMI)
def test_outputs_in_initialisation_mode_are_those_of_the_start_state(request, fmi_version):
    s = slave(_fmu(request, fmi_version), fmi_version, init=False)
    try:
        if fmi_version == 2:
            s.fmu.setupExperiment(startTime=0.0)
            s.fmu.enterInitializationMode()
        else:
            s.fmu.enterInitializationMode(startTime=0.0)
        s.set(dict.fromkeys(TRACK_Z, 0.01))
        assert s.get(["carbody.z", "bogie2.z"]) == pytest.approx([0.01, 0.01], rel=1e-12)
        s.set({"actuator.force[1]": 4e3, "actuator.force[2]": 4e3})
        lift = s.get(["carbody.z"])[0] - 0.01
        s.fmu.exitInitializationMode()
        assert s.get(["carbody.z"])[0] - 0.01 == pytest.approx(lift, rel=1e-12)
        assert s.step(0.0, 1e-3) == 0
        assert s.get(["carbody.acc_centre"])[0] == pytest.approx(0.0, abs=1e-12)
    finally:
        s.close()
    assert lift == pytest.approx(4e3 / VehicleParameters().secondary_stiffness, rel=1e-9)


def test_fmi3_time_variable_reads_the_current_time(native_fmu3):
    s = slave(native_fmu3, 3)
    try:
        vr = s.vr["time"]
        _steps(s, 0, 7)
        assert s.fmu.getFloat64([vr]) == [pytest.approx(7e-3)]
        assert _status(s.fmu.setFloat64, [vr], [1.0]) == 3
    finally:
        s.close()


# ------------------------------------------------------------------ sanitizer fuzz
@pytest.mark.slow
@pytest.mark.parametrize("fmi_version", FMI)
@pytest.mark.parametrize("kind", ["native_fmu", "carbody_data_fmu"])
def test_call_sequence_fuzz_under_address_and_undefined_sanitizers(
    native_cache, tmp_path, monkeypatch, fmi_version, kind
):
    """100 000 random FMI calls (wrong states, NaNs, absurd steps, communication points that
    are not the FMU's time, NULL pointers, corrupted states) against an ASan + UBSan build:
    the oracle in tests/data/native_fuzz.c checks every status; any sanitizer report aborts
    the run. Also for a carbody build (12 modes, 2 suspended items, its resources/ given at
    instantiation), whose calculated parameters are an Error to set."""
    spec, flags = CARBODY, [f"-DFUZZ_FMI={fmi_version}"]
    if kind == "carbody_data_fmu":
        from fmu_carbody.fmu.native.carbody import carbody_spec

        from .native_support import fe_with_equipment, resource_dir

        spec = carbody_spec(fe_with_equipment(12, 2))
        flags.append("-DFUZZ_CARBODY_DATA=1")
        monkeypatch.setenv("FMU_TEST_RESOURCES", resource_dir(spec, tmp_path / "res"))
    src = tmp_path / "src"
    c_files = package.stage_sources(spec, fmi_version, src)
    exe = build_sanitized(
        native_cache,
        f"native_fuzz{fmi_version}" + ("_data" if spec is not CARBODY else ""),
        [DATA / "native_fuzz.c", *c_files],
        src,
        flags=flags,
    )
    run = run_sanitized([exe, 20 + fmi_version, 100000])
    assert run.returncode == 0, run.stderr[-3000:]
    assert run.stdout.startswith("fuzz: 100000 calls ok") or "calls ok" in run.stdout
    counts = [int(w) for w in run.stdout.replace("(", " ").split() if w.isdigit()]
    calls, ok, discard, error = counts[:4]
    assert calls >= 100_000 and min(ok, discard, error) > 1000, run.stdout


@pytest.mark.slow
@pytest.mark.parametrize("model", ["track", "skyhook", "linear"])
def test_track_and_controller_fmus_fuzz_under_address_and_undefined_sanitizers(
    native_cache, tmp_path, monkeypatch, model
):
    """The native FMUs of the FMI system (docs/design.md §9.1–9.2), FMI 2: 60 000 random calls
    (absurd and non-finite parameters and inputs, steps of any size, wrong-state calls,
    output derivatives of any order, corrupted states, resets, frees) against an ASan + UBSan
    build; the oracle of tests/data/system_fuzz.c checks what holds for any argument. The
    LinearController (tests.system_controllers, D ≠ 0) gets its resources/ in three instances
    of four, a missing location or none in the others; it steps only at its design step (3 of
    the fuzz's 10 step sizes), so it gets twice the calls for a comparable number of steps."""
    from fmu_carbody.fmu.native.controller import SKYHOOK
    from fmu_carbody.fmu.native.track import TRACK
    from fmu_carbody.system.fmus import linear_spec

    from .native_support import resource_dir
    from .system_controllers import linear_controller

    spec = {"track": TRACK, "skyhook": SKYHOOK}.get(model) or linear_spec(linear_controller())
    src = tmp_path / "src"
    c_files = package.stage_sources(spec, 2, src)
    exe = build_sanitized(
        native_cache, f"system_fuzz_{model}", [DATA / "system_fuzz.c", *c_files], src
    )
    n_calls, n_steps = 60_000, 5000
    if spec.resources:
        monkeypatch.setenv("FMU_TEST_RESOURCES", resource_dir(spec, tmp_path / "res"))
        n_calls, n_steps = 120_000, 2500
    run = run_sanitized([exe, 7, n_calls])
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-3000:]
    counts = [int(w) for w in re.sub(r"[(),]", " ", run.stdout).split() if w.isdigit()]
    calls, ok, discard, error, steps = counts[:5]
    assert calls >= n_calls and min(ok, discard, error) > 1000 and steps > n_steps, run.stdout
