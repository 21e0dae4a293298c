"""The native TrackIrregularity FMU (docs/design.md §9.1): the realisation contract against the
Python synthesis (numpy's generator, the spectra, the grid, the Hermite spline, the wheelset
sampling), output derivatives, profile builds, statuses and messages, validation, platforms.

Reference everywhere: :func:`fmu_carbody.cosim.host.run_profile` and
:func:`fmu_carbody.track.wheelset_inputs`, the track the Python host feeds the vehicle FMU.
"""

from __future__ import annotations

import ctypes
import json
import math
import os
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu
from scipy import fft

from fmu_carbody.cosim.host import profile_period, raw_fmi2_functions, run_profile
from fmu_carbody.fmu.native import package
from fmu_carbody.fmu.native import track as native_track
from fmu_carbody.model.parameters import VehicleParameters
from fmu_carbody.system import build_track_fmu, track_parameters
from fmu_carbody.track import (
    get_spectrum,
    read_profile,
    spectrum_names,
    synthesise_profile,
    wheelset_inputs,
)

from . import platforms
from .fmu_driver import Slave, status, unpack
from .native_support import (
    DATA,
    HOST_TARGET,
    SRC,
    Slave3,
    build_cached,
    check_exports,
    extract_to,
    slave,
)

Z = [f"track.z[{j}]" for j in range(1, 5)]
DZ = [f"track.dz[{j}]" for j in range(1, 5)]
VEL = [f"track.velocity[{j}]" for j in range(1, 5)]
OUTPUTS = Z + DZ + VEL
PARAMS = VehicleParameters()


# ------------------------------------------------------------------ helpers
def run2(fmu, values, n, h, times=None, t0=0.0, steps=None):
    """Outputs (n + 1, 12) of an FMI 2 instance at t0 and after each of n steps of h (or of
    ``steps[k]``), stepped from ``times[k]`` (default t0 + k h; each the FMU's time within the
    tolerance of docs/design.md §7.4) through the raw fmi2 functions."""
    s = Slave(fmu, init=False)
    s.initialize(values, t0)
    assert s.init_status == 0, s.errors()
    _, do_step, get_real = raw_fmi2_functions(s.fmu.dll)
    vr = (ctypes.c_uint * 12)(*(s.vr[o] for o in OUTPUTS))
    Y = np.zeros((n + 1, 12))
    comp = s.fmu.component
    assert get_real(comp, ctypes.addressof(vr), 12, Y.ctypes.data) == 0
    t = t0 + np.arange(n + 1) * h if times is None else times
    for k in range(n):
        assert do_step(comp, float(t[k]), h if steps is None else float(steps[k]), 1) == 0
        assert get_real(comp, ctypes.addressof(vr), 12, Y.ctypes.data + (k + 1) * Y.strides[0]) == 0
    s.close()
    return Y


def reference(spectrum, speed, duration, h, seed, params=PARAMS):
    n = round(duration / h)
    t = np.arange(n + 1) * h
    profile = run_profile(params, speed, duration, h, spectrum, seed)
    return n, wheelset_inputs(params, speed, profile, t)


def assert_matches(Y, ref, z_tol=1e-12, dz_tol=1e-12, vel_tol=1e-11):
    """z to ``z_tol`` of the irregularity's RMS (the contract), the chord slope (all rows but
    the last, where the host holds the rate) to ``dz_tol`` of its RMS, the rate to ``vel_tol``.

    Why the slopes are looser: the FFT grids of numpy and the C code differ by rounding,
    ~1e-17 m (1e-15 of the RMS); a chord over h divides that by h, the Hermite slope by the
    grid spacing Δs ≈ 0.02 m, so both stay far from the RMS of z but not from their own.
    """
    z, dz, vel = Y[:, :4], Y[:, 4:8], Y[:, 8:]
    rms = lambda a: float(np.sqrt(np.mean(a**2)))  # noqa: E731
    ez = np.abs(z - ref.z).max() / rms(ref.z)
    edz = np.abs(dz[:-1] - ref.chord_slope[:-1]).max() / rms(ref.chord_slope)
    ev = np.abs(vel - ref.velocity).max() / rms(ref.velocity)
    assert ez <= z_tol and edz <= dz_tol and ev <= vel_tol, (ez, edz, ev)
    return ez, edz, ev


# ------------------------------------------------------------------ the tables
def test_spectrum_codes_cover_every_registered_spectrum_once():
    assert list(native_track.SPECTRUM_CODES) == list(spectrum_names())
    codes = list(native_track.SPECTRUM_CODES.values())
    assert codes == list(range(1, len(codes) + 1)) and native_track.MEASURED_CODE == 0


def test_default_period_is_the_hosts_default_run():
    """track.period's default: the period of simulate()'s default run (200 km/h, 60 s, 1 ms)."""
    assert profile_period(None, 200.0, 60.0, 1e-3) == native_track.DEFAULT_PERIOD_M
    assert track_parameters()["track.period"] == native_track.DEFAULT_PERIOD_M


# ------------------------------------------------------------------ the core, through a probe
@pytest.fixture(scope="module")
def probe(native_cache):
    path = build_cached(
        native_cache,
        "libtrack_probe.so",
        [native_track.TRACK.path("track_model.c"), SRC / "linalg.c", DATA / "track_probe.c"],
        HOST_TARGET,
        shared=True,
    )
    lib = ctypes.CDLL(str(path))
    vp, sz, d = ctypes.c_void_p, ctypes.c_size_t, ctypes.c_double
    lib.probe_uniform.argtypes = [ctypes.c_uint, sz, vp]
    lib.probe_next64.argtypes = [ctypes.c_uint, sz, vp]
    lib.probe_psd.argtypes = [ctypes.c_int, sz, vp, vp]
    lib.probe_fast_len.argtypes = [d]
    lib.probe_fast_len.restype = sz
    lib.probe_grid.argtypes = [ctypes.c_int, d, d, d, d, d, vp, sz, vp, ctypes.c_char_p, sz]
    return lib


@pytest.mark.parametrize("seed", [0, 1, 7, 12345, 2**31 - 1, 2**32 - 1])
def test_generator_is_numpys_default_rng_bit_for_bit(probe, seed):
    """SeedSequence(seed) + PCG64: raw 64-bit outputs and Generator.random() doubles."""
    n = 2000
    raw = np.zeros(n, dtype=np.uint64)
    probe.probe_next64(seed, n, raw.ctypes.data)
    bg = np.random.PCG64(seed)
    np.testing.assert_array_equal(raw, bg.random_raw(n))
    u = np.zeros(n)
    probe.probe_uniform(seed, n, u.ctypes.data)
    np.testing.assert_array_equal(u, np.random.default_rng(seed).random(n))
    phases = 0.0 + 2.0 * math.pi * u  # Generator.uniform(0, 2π): low + range·random()
    np.testing.assert_array_equal(phases, np.random.default_rng(seed).uniform(0, 2 * math.pi, n))


@pytest.mark.parametrize("name", spectrum_names())
def test_psd_is_the_python_spectrum(probe, name):
    """Rational spectra to rounding; the Chinese power laws within the deterministic pow's
    error (exp and log within 2 ulp: a few 1e-15 for exponents of |k ln n| < 20)."""
    w = np.geomspace(1e-3, 100.0, 4001)
    got = np.zeros_like(w)
    probe.probe_psd(native_track.SPECTRUM_CODES[name], w.size, w.ctypes.data, got.ctypes.data)
    ref = get_spectrum(name).psd(w)
    tol = 5e-15 if name == "chinese_ballastless" else 4.5e-16
    np.testing.assert_allclose(got, ref, rtol=tol, atol=0)


def test_grid_size_is_scipys_next_fast_len(probe):
    rng = np.random.default_rng(3)
    targets = [*range(1, 2000), *rng.integers(2000, 4_000_000, 2000).tolist()]
    for t in targets:
        assert probe.probe_fast_len(float(t)) == fft.next_fast_len(t, real=True), t
    assert probe.probe_fast_len(float(2**22 + 1)) == 0  # beyond the largest grid


@pytest.mark.parametrize("name", ["german_high", "fra_class3", "chinese_ballastless"])
def test_synthesis_grid_is_the_python_grid(probe, name):
    """z and dz/ds on the grid against synthesise_profile's irfft: the FFTs differ by rounding
    only (measured 2e-15 of the RMS)."""
    speed, h, period, seed = 160.0, 1e-3, 1234.5, 11
    V = speed / 3.6
    f_max = min(150.0, 0.25 / h)
    prof = synthesise_profile(name, period, seed=seed, shortest_wavelength=V / f_max, period=period)
    n_ref = prof.distance.size - 1
    out = np.zeros(2 * n_ref)
    n = ctypes.c_size_t()
    why = ctypes.create_string_buffer(300)
    code = native_track.SPECTRUM_CODES[name]
    assert not probe.probe_grid(
        code, seed, speed, period, h, 150.0, out.ctypes.data, n_ref, ctypes.byref(n), why, 300
    ), why.value
    assert n.value == n_ref
    z, dz = out[0::2], out[1::2]
    rz, rdz = prof.elevation[:n_ref], prof.slope[:n_ref]
    assert np.abs(z - rz).max() <= 1e-14 * np.sqrt(np.mean(rz**2))
    assert np.abs(dz - rdz).max() <= 1e-13 * np.sqrt(np.mean(rdz**2))


# ------------------------------------------------------------------ the time series
@pytest.mark.slow
def test_default_run_equals_the_python_host_track(track_fmu2):
    """The host's default run (German high, 200 km/h, 60 s at 1 ms, seed 0): z within 1e-12 of
    the RMS (measured 2.2e-15), chord slope within 1e-12 of its RMS (3.3e-13)."""
    n, ref = reference("german_high", 200.0, 60.0, 1e-3, 0)
    Y = run2(track_fmu2, track_parameters(), n, 1e-3)
    assert_matches(Y, ref)


@pytest.mark.slow
@pytest.mark.parametrize("name", [s for s in spectrum_names() if s != "german_high"])
def test_every_spectrum_equals_the_python_synthesis(track_fmu2, name):
    speed, duration, h, seed = 250.0, 15.0, 1e-3, 3
    n, ref = reference(name, speed, duration, h, seed)
    values = track_parameters(PARAMS, speed, duration, h, name, seed)
    assert_matches(run2(track_fmu2, values, n, h), ref)


def test_fmi3_equals_the_python_synthesis(track_fmu3):
    speed, duration, h, seed = 120.0, 14.0, 2e-3, 5
    n, ref = reference("german_low", speed, duration, h, seed)
    s = Slave3(track_fmu3, init=False)
    s.initialize(track_parameters(PARAMS, speed, duration, h, "german_low", seed))
    Y = [s.get(OUTPUTS)]
    for k in range(n):
        s.fmu.doStep(k * h, h)
        Y.append(s.get(OUTPUTS))
    s.fmu.terminate()
    s.fmu.freeInstance()
    assert_matches(np.array(Y), ref)


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 2**31 - 1])
def test_other_vehicle_step_and_seed(track_fmu2, seed):
    """A vehicle with other bogie geometry, a 0.5 ms step, the extreme seeds."""
    params = VehicleParameters(bogie_half_spacing=7.0, half_wheelbase=1.5)
    speed, duration, h = 300.0, 13.0, 5e-4
    n, ref = reference("german_high", speed, duration, h, seed, params)
    values = track_parameters(params, speed, duration, h, "german_high", seed)
    assert_matches(run2(track_fmu2, values, n, h), ref)


def test_master_times_rounded_or_offset_give_the_same_samples(track_fmu2):
    """Communication points a few ulp off the grid (libcosim passes nanoseconds / 1e9, fmpy's
    SSP master sums steps) give the same bits; a start time t0 shifts the run, not the track;
    off-grid times sample the track at those times."""
    h, n = 1e-3, 3000
    values = track_parameters(PARAMS, 200.0, 20.0, h)
    exact = run2(track_fmu2, values, n, h)
    ns = np.arange(n + 1) * 1_000_000
    libcosim = ns / 1e9  # what libcosim's time points convert to
    assert np.any(libcosim != np.arange(n + 1) * h)
    np.testing.assert_array_equal(run2(track_fmu2, values, n, h, times=libcosim), exact)
    summed = np.concatenate([[0.0], np.cumsum(np.full(n, h))])
    np.testing.assert_array_equal(run2(track_fmu2, values, n, h, times=summed), exact)
    np.testing.assert_array_equal(run2(track_fmu2, values, n, h, t0=12.5), exact)
    # Half a step off the grid (a first step of h/2, then steps of h: every step starts at the
    # FMU's time): the samples of the continuous track at those times.
    prof = run_profile(PARAMS, 200.0, 20.0, h)
    steps_from = np.concatenate([[0.0], (np.arange(n - 1) + 0.5) * h])
    sizes = np.concatenate([[h / 2], np.full(n - 1, h)])
    t = np.concatenate([[0.0], steps_from + sizes])
    ref = wheelset_inputs(PARAMS, 200.0, prof, t)
    off = run2(track_fmu2, values, n, h, times=steps_from, steps=sizes)
    assert np.abs(off[1:, :4] - ref.z[1:]).max() <= 1e-13 * np.abs(ref.z).max()


# ------------------------------------------------------------------ output derivatives
def _derivatives(s, fmi_version, n, h):
    """Outputs and their order-1 derivatives (n, 12) at t_k = k h, k < n."""
    vr = [s.vr[o] for o in OUTPUTS]
    get = s.fmu.getRealOutputDerivatives if fmi_version == 2 else s.fmu.getOutputDerivatives
    rows, derivs = [], []
    for k in range(n):
        rows.append(s.get(OUTPUTS))
        derivs.append(get(vr, [1] * 12))
        s.fmu.doStep(k * h, h)
    return np.array(rows), np.array(derivs)


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_output_derivatives_are_the_time_derivatives_at_t(request, fmi_version):
    """Order 1 at the communication point t, as the standard defines it: of track.z[j] the
    derivative V z'(s_j) of the realisation's spline (not the chord over the coming step), of
    the chord track.dz[j] (V z'(s_j(t + h)) − V z'(s_j(t)))/h, of track.velocity[j] V² z''(s_j);
    against the derivatives of the host's spline (scipy's PPoly). The tolerances are those of
    the realisation contract: the rate to 1e-11 of its RMS, and the chord's derivative, a
    difference of two rates over h, to 2e-11 RMS(rate)/h."""
    h, speed, n = 1e-3, 200.0, 400
    s = slave(request.getfixturevalue(f"track_fmu{fmi_version}"), fmi_version, init=False)
    s.initialize(track_parameters(PARAMS, speed, 20.0, h))
    rows, derivs = _derivatives(s, fmi_version, n, h)
    _, ref = reference("german_high", speed, 20.0, h, 0)
    profile = run_profile(PARAMS, speed, 20.0, h)
    V = speed / 3.6
    d = np.array(PARAMS.wheelset_positions) - PARAMS.wheelset_positions[0]
    pos = d[-1] + V * (np.arange(n) * h)[:, None] - d[None, :]
    rate = V * profile.ppoly.derivative(1)(pos)
    rms = float(np.sqrt(np.mean(rate**2)))
    np.testing.assert_array_equal(rate, ref.velocity[:n])  # the reference is the host's rate
    assert np.abs(derivs[:, :4] - rate).max() <= 1e-11 * rms
    np.testing.assert_array_equal(derivs[:, :4], rows[:, 8:])  # = track.velocity, bit for bit
    chord_rate = (V * profile.ppoly.derivative(1)(pos + V * h) - rate) / h
    assert np.abs(derivs[:, 4:8] - chord_rate).max() <= 2e-11 * rms / h
    acc = V**2 * profile.ppoly.derivative(2)(pos)
    assert np.abs(derivs[:, 8:] - acc).max() <= 1e-9 * np.sqrt(np.mean(acc**2))
    # The chord is a different quantity: its difference from the derivative is ~h/2 z̈.
    chord_gap = np.abs(rows[:, 4:8] - rate).max()
    assert chord_gap > 1e3 * np.abs(derivs[:, :4] - rate).max()
    get = s.fmu.getRealOutputDerivatives if fmi_version == 2 else s.fmu.getOutputDerivatives
    vr = [s.vr[o] for o in OUTPUTS]
    assert status(get, [vr[0]], [2]) == 3
    assert any("order 2" in m and "track.z[1]" in m for m in s.errors())
    assert status(get, [s.vr["vehicle.speed"]], [1]) == 3
    s.close()


# ------------------------------------------------------------------ statuses and messages
BAD = [
    ({"vehicle.speed": -10.0}, "vehicle.speed = -10"),
    ({"vehicle.speed": float("nan")}, "vehicle.speed = nan"),
    ({"track.spectrum": 42}, "track.spectrum = 42: unknown spectrum"),
    ({"track.spectrum": 0}, "track.spectrum = 0"),
    ({"track.seed": -1}, "track.seed = -1"),
    ({"track.period": 0.0}, "track.period = 0"),
    ({"track.period": 1e9}, "track.period = 1000000000: needs a synthesis grid"),
    ({"track.period": 0.2}, "track.period = 0.20000000000000001 and track.max_frequency = 150:"),
    (
        {"track.max_frequency": 1e-9},
        "track.period = 2757.7777777777778 and track.max_frequency = 1.0000000000000001e-09: "
        "the longest wavelength 2757.78 m (track.period) must exceed the shortest "
        "V/f_max = 5.55556e+10 m (vehicle.speed = 200 km/h, f_max = track.max_frequency",
    ),
    (
        {"track.spectrum": 3, "track.max_frequency": 1e-6},  # FRA class 1: 2 km at most
        "2000 m (the FRA spectra's cap) must exceed the shortest V/f_max = 5.55556e+07 m "
        "(vehicle.speed = 200 km/h, f_max = track.max_frequency = 1e-06 Hz); raise f_max above",
    ),
    ({"track.step": 1e3}, "and track.step = 1000: the longest wavelength"),
    ({"track.step": 0.0}, "track.step = 0"),
    ({"track.max_frequency": float("inf")}, "track.max_frequency = inf"),
    ({"bogie.half_wheelbase": 9.0}, "bogie.half_wheelbase = 9: must be smaller than"),
    ({"bogie.half_spacing": -1.0}, "bogie.half_spacing = -1"),
]


@pytest.mark.slow
@pytest.mark.parametrize(("values", "message"), BAD)
def test_bad_parameters_give_error_naming_them(track_fmu2, values, message):
    s = Slave(track_fmu2, init=False)
    assert s.initialize(values) == 3  # fmi2Error
    assert any(message in m and "invalid parameter" in m for m in s.errors()), s.errors()
    assert s.step(0.0, 1e-3) == 3  # the instance is failed until Reset
    assert s.fmu.getReal([s.vr["track.z[1]"]]) == [0.0]
    s.fmu.reset()
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    assert status(s.fmu.exitInitializationMode) == 0  # the defaults are valid
    s.close()


def test_bad_parameter_fmi3(track_fmu3):
    s = Slave3(track_fmu3, init=False)
    s.set({"track.spectrum": 10})
    s.fmu.enterInitializationMode()
    with pytest.raises(Exception):  # noqa: B017 (fmpy raises its FMICallException)
        s.fmu.exitInitializationMode()
    assert any("track.spectrum = 10" in m for _, m in s.messages)
    s.fmu.freeInstance()


_FAR = """
import json, sys
from tests.fmu_driver import Slave, status
out = []
for start, t0, t in json.loads(sys.argv[2]):
    s = Slave(sys.argv[1], init=False)
    code = s.initialize(start, t0=t0)
    step = status(s.fmu.doStep, t, 1e-3) if code == 0 else None
    z = s.get(["track.z[1]", "track.dz[1]", "track.velocity[4]"]) if code == 0 else None
    out.append([code, step, z, s.errors()])
    s.fmu.freeInstance()
print(json.dumps(out))
"""


@pytest.mark.slow
def test_positions_beyond_any_track_neither_hang_nor_crash(track_fmu2):
    """A bogie spacing within its declared range that puts the wheelsets 1e300 m down the
    track is taken in a bounded time, with finite outputs: the periodic track is reduced by
    whole periods first (before, the search for the grid interval ran ~1e302 iterations from
    an out-of-range size_t). A run that starts at t = 1e300 s, where t + h = t, samples the
    track from its start time and steps (OK, finite outputs); a step to 1e300 s from t = 0 is
    not the FMU's time (Error, docs/design.md §7.4);
    a position that overflows to inf (l_b = 1e308: d_4 = 2 l_b + 2 l_w) is an Error naming
    the wheelset. Run in a child with a timeout, so that a hang fails instead of blocking."""
    cases = [
        ({"bogie.half_spacing": 1e300}, 0.0, 0.0),
        ({}, 1e300, 1e300),
        ({}, 0.0, 1e300),
        ({"bogie.half_spacing": 1e308}, 0.0, 0.0),
    ]
    root = Path(__file__).resolve().parent.parent
    proc = subprocess.run(
        [sys.executable, "-c", _FAR, str(track_fmu2), json.dumps(cases)],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=root,
    )
    assert proc.returncode == 0, proc.stderr
    far, late, jump, overflow = json.loads(proc.stdout.splitlines()[-1])
    assert far[:2] == [0, 0] and all(math.isfinite(x) for x in far[2]), far
    assert late[:2] == [0, 0] and all(math.isfinite(x) for x in late[2]), late
    assert jump[:2] == [0, 3] and "currentCommunicationPoint" in jump[3][-1], jump
    assert overflow[0] == 3 and "wheelset 1 at s = inf m" in overflow[3][-1], overflow


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_a_step_other_than_track_step_warns_once(request, fmi_version):
    """track.dz is the chord over track.step (1 ms here): a master stepping 2 ms is warned once,
    through the FMI logger with the Warning status; steps within 1e-6 h of track.step, as a
    master's rounded times give them, are not warned about."""
    path = request.getfixturevalue(f"track_fmu{fmi_version}")
    s = slave(path, fmi_version, start={"track.step": 1e-3})
    try:
        for k in range(5):
            assert s.step(k * 2e-3, 2e-3) == 0
        warnings = [m for code, m in s.messages if code == 1]
    finally:
        s.close()
    assert len(warnings) == 1, warnings
    text = warnings[0]
    assert "communication step 0.002 s, but track.step = 0.001 s" in text
    assert "chord slope track.dz is over track.step, not over the master's step" in text
    assert "set the parameter track.step to the master's communication step" in text
    quiet = slave(path, fmi_version, name="quiet", start={"track.step": 1e-3})
    try:
        t = 0.0
        for h in (1e-3, 1e-3 * (1 + 5e-7), 1e-3 * (1 - 5e-7)):
            assert quiet.step(t, h) == 0
            t += h
        assert [m for code, m in quiet.messages if code == 1] == []
    finally:
        quiet.close()


def test_initialisation_mode_outputs_and_state_round_trip(track_fmu2):
    """Outputs in initialisation mode are those at the start; an FMU state restores the time,
    also serialised into another instance."""
    values = track_parameters(PARAMS, 200.0, 20.0, 1e-3)
    h = 1e-3
    s = Slave(track_fmu2, init=False)
    s.set(values)
    s.fmu.setupExperiment(startTime=0.0)
    s.fmu.enterInitializationMode()
    first = s.get(OUTPUTS)
    s.fmu.exitInitializationMode()
    assert s.get(OUTPUTS) == first and np.abs(first[:4]).max() > 0

    def steps(slave, k0, k1):
        rows = []
        for k in range(k0, k1):
            slave.fmu.doStep(k * h, h)
            rows.append(slave.get(OUTPUTS))
        return rows

    steps(s, 0, 10)
    state = s.fmu.getFMUstate()
    later = steps(s, 10, 20)
    s.fmu.setFMUstate(state)
    assert steps(s, 10, 20) == later
    blob = s.fmu.serializeFMUstate(state)
    other = Slave(track_fmu2, name="other", init=False)
    other.initialize(values)
    other.fmu.setFMUstate(other.fmu.deSerializeFMUstate(blob))
    assert steps(other, 10, 20) == later
    other.close()
    s.close()


# ------------------------------------------------------------------ profile builds
@pytest.fixture(scope="module")
def measured(tmp_path_factory):
    """A measured-like profile in mm, 0.25 m spacing, 3 km (random walk, detrended)."""
    rng = np.random.default_rng(8)
    s = np.arange(12001) * 0.25
    z = np.cumsum(rng.standard_normal(s.size)) * 0.05
    z -= np.polyval(np.polyfit(s, z, 1), s)
    path = tmp_path_factory.mktemp("profile") / "measured.csv"
    path.write_text(
        "# a test profile\ndistance_m,z [mm]\n"
        + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(s, z, strict=True))
    )
    return path


@pytest.fixture(scope="module")
def profile_fmu(measured, tmp_path_factory):
    return build_track_fmu(
        tmp_path_factory.mktemp("profile_fmu"), profile=measured, platforms=["linux64"]
    )


@pytest.mark.slow
def test_profile_build_plays_the_measured_profile(profile_fmu, measured):
    speed, h, duration = 160.0, 1e-3, 40.0
    n = round(duration / h)
    prof = read_profile(measured)
    ref = wheelset_inputs(PARAMS, speed, prof, np.arange(n + 1) * h)
    values = track_parameters(PARAMS, speed, duration, h, prof)
    assert values["track.spectrum"] == 0
    Y = run2(profile_fmu, values, n, h)
    # One spline, the same coefficients: only the positions' rounding differs (d_j).
    assert_matches(Y, ref, z_tol=1e-14, dz_tol=1e-12, vel_tol=1e-12)
    with zipfile.ZipFile(profile_fmu) as zf:
        assert {"resources/profile.bin", "resources/profile.csv"} <= set(zf.namelist())
    assert validate_fmu(str(profile_fmu)) == []


@pytest.mark.slow
def test_profile_build_derivatives_are_those_of_the_measured_spline(profile_fmu, measured):
    """The derivative of track.z in a profile build: V times the derivative of the measured
    profile's spline (the host's rate, wheelset_inputs), to 1e-12 of its RMS (one spline, the
    same coefficients); its declared spectrum range is 0..9, and the synthesis parameters it
    does not read still refuse values outside their declared ranges."""
    speed, h, n = 160.0, 1e-3, 2000
    prof = read_profile(measured)
    ref = wheelset_inputs(PARAMS, speed, prof, np.arange(n + 1) * h)
    s = Slave(profile_fmu, init=False)
    s.initialize(track_parameters(PARAMS, speed, 40.0, h, prof))
    _, derivs = _derivatives(s, 2, n, h)
    s.close()
    rms = float(np.sqrt(np.mean(ref.velocity**2)))
    assert np.abs(derivs[:, :4] - ref.velocity[:n]).max() <= 1e-12 * rms
    chord_rate = (ref.velocity[1:] - ref.velocity[:-1]) / h
    assert np.abs(derivs[:, 4:8] - chord_rate).max() <= 2e-12 * rms / h
    spectrum = next(
        v
        for v in read_model_description(str(profile_fmu)).modelVariables
        if v.name == "track.spectrum"
    )
    assert (spectrum.start, spectrum.min, spectrum.max) == ("0", "0", "9")
    for name, value in (("track.period", -1.0), ("track.max_frequency", 0.0), ("track.seed", -1)):
        bad = Slave(profile_fmu, init=False)
        assert bad.initialize({name: value}) == 3, name  # fmi2Error
        assert f"invalid parameter {name} = " in bad.errors()[-1], bad.errors()
        bad.fmu.freeInstance()


@pytest.mark.slow
def test_profile_build_still_synthesises(profile_fmu, track_fmu2):
    values = track_parameters(PARAMS, 200.0, 15.0, 1e-3, "fra_class4", 2)
    np.testing.assert_array_equal(
        run2(profile_fmu, values, 500, 1e-3), run2(track_fmu2, values, 500, 1e-3)
    )


def test_profile_too_short_for_the_stop_time_is_an_error(profile_fmu):
    """3 km at 300 km/h last 36 s: a stop time of 60 s is refused at exit-initialisation; a
    master without a stop time gets Discard at the step that leaves the profile."""
    s = Slave(profile_fmu, init=False)
    s.set({"vehicle.speed": 300.0})
    s.fmu.setupExperiment(startTime=0.0, stopTime=60.0)
    s.fmu.enterInitializationMode()
    assert status(s.fmu.exitInitializationMode) == 3
    assert any("ends at s = 3000 m" in m and "stop time 60" in m for m in s.errors()), s.errors()
    s.fmu.freeInstance()
    s = Slave(profile_fmu, start={"vehicle.speed": 300.0})
    h, k = 0.01, 0
    while s.step(k * h, h) == 0:
        k += 1
    assert 35.5 < k * h < 36.1 and any("measured profile ends" in m for m in s.errors())
    s.close()


def test_bad_profiles_are_refused_naming_file_and_line(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("0,0\n1,0.001\n1,0.002\n3,0\n")
    with pytest.raises(ValueError, match=r"bad\.csv, line 3: distance 1\.0 m does not increase"):
        build_track_fmu(tmp_path, profile=bad)
    short = tmp_path / "short.csv"
    short.write_text("0,0\n1,1\n")
    with pytest.raises(ValueError, match="at least 4 points"):
        build_track_fmu(tmp_path, profile=short)
    with pytest.raises(ValueError, match="synthesised profile"):
        build_track_fmu(tmp_path, profile=synthesise_profile("german_low", 100.0))
    assert not list(tmp_path.glob("*.fmu"))


def test_damaged_profile_resource_is_an_error_naming_the_file_percent_safe(profile_fmu, tmp_path):
    """A corrupted resources/profile.bin: Error at exit-initialisation naming the file. The
    directory name has printf directives: FMI 2 messages double every '%'."""
    root = extract_to(profile_fmu, tmp_path / "odd %s%d%n dir")
    data = bytearray((root / "resources" / "profile.bin").read_bytes())
    data[100] ^= 0xFF
    (root / "resources" / "profile.bin").write_bytes(bytes(data))
    from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

    md = read_model_description(str(root / "modelDescription.xml"))
    messages = []
    logger = fmi2CallbackLoggerTYPE(lambda *a: messages.append(a[4].decode()))
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = logger
    s = FMU2Slave(guid=md.guid, unzipDirectory=str(root), modelIdentifier="TrackIrregularity")
    s.instantiate(callbacks=callbacks)
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    assert status(s.exitInitializationMode) == 3
    text = " ".join(messages)
    assert "checksum mismatch" in text and "odd %%s%%d%%n dir" in text, text
    assert "%s" not in text.replace("%%", "")
    s.freeInstance()


def _instantiate_with(fmu_path, guid):
    """fmi2Instantiate of ``fmu_path``'s binary with ``guid``: (instance or None, messages)."""
    from fmpy.fmi2 import FMU2Slave, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE

    _, unzipdir = unpack(fmu_path)
    messages = []
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = fmi2CallbackLoggerTYPE(lambda *a: messages.append(a[4].decode()))
    s = FMU2Slave(guid=guid, unzipDirectory=unzipdir, modelIdentifier="TrackIrregularity")
    try:
        s.instantiate(callbacks=callbacks)
    except Exception as exc:  # fmpy's "Failed to instantiate model" for a NULL instance
        assert "instantiate" in str(exc), exc
        s.freeLibrary()
        return None, messages
    return s, messages


@pytest.mark.slow
def test_profile_builds_have_the_token_of_their_profile(measured, profile_fmu, tmp_path):
    """The GUID hashes resources/ (docs/design.md §7.6): another profile gives another GUID,
    compiled into its binary, so a tool that caches by GUID never reuses a stale profile; the
    same profile gives the same GUID. Each binary accepts its own GUID and refuses the other's,
    and the other build plays its own profile."""
    prof = read_profile(measured)
    other_csv = tmp_path / "other.csv"
    other_csv.write_text(
        "distance_m,z_m\n"
        + "".join(
            f"{float(s)!r},{float(-2 * z)!r}\n"
            for s, z in zip(prof.distance, prof.elevation, strict=True)
        )
    )
    other = build_track_fmu(tmp_path / "other", profile=other_csv, platforms=["linux64"])
    again = build_track_fmu(tmp_path / "again", profile=measured, platforms=["linux64"])
    guid = {p: read_model_description(str(p)).guid for p in (profile_fmu, other, again)}
    assert guid[profile_fmu] == guid[again]
    assert guid[other] != guid[profile_fmu]
    assert package.guid(native_track.TRACK) not in guid.values()  # the spectrum-only build
    for mine, theirs in ((profile_fmu, other), (other, profile_fmu)):
        refused, messages = _instantiate_with(mine, guid[theirs])
        assert refused is None and any("GUID does not match" in m for m in messages), messages
        accepted, messages = _instantiate_with(mine, guid[mine])
        assert accepted is not None, messages
        accepted.freeInstance()
        accepted.freeLibrary()
    speed, h, n = 160.0, 1e-3, 5000
    ref = wheelset_inputs(PARAMS, speed, read_profile(other_csv), np.arange(n + 1) * h)
    values = track_parameters(PARAMS, speed, n * h, h, prof)
    assert_matches(run2(other, values, n, h), ref, z_tol=1e-14, dz_tol=1e-12, vel_tol=1e-12)


# ------------------------------------------------------------------ validation and platforms
@pytest.mark.parametrize("fmi_version", [2, 3])
def test_fmus_validate(request, fmi_version):
    path = request.getfixturevalue(f"track_fmu{fmi_version}")
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    variables = {v.name: v for v in md.modelVariables}
    assert variables["vehicle.speed"].unit == "km/h"
    assert float(variables["track.period"].start) == native_track.DEFAULT_PERIOD_M
    assert md.coSimulation.maxOutputDerivativeOrder == 1
    units = {u.name: u for u in md.unitDefinitions}
    assert units["km/h"].baseUnit.factor == pytest.approx(1 / 3.6, rel=1e-15)


@pytest.mark.parametrize("fmi_version", [2, 3])
def test_every_binary_exports_the_fmi_functions(request, tmp_path, fmi_version):
    check_exports(request.getfixturevalue(f"track_fmu{fmi_version}"), fmi_version, tmp_path)


def _platform_run(cmd, env=None):
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=600, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return np.loadtxt(proc.stdout.splitlines())


@pytest.fixture(scope="module")
def platform_case(track_fmu2, track_fmu3, tmp_path_factory):
    """Chinese spectrum (the deterministic pow), 1500 steps, through fmpy on x86_64-linux."""
    values = track_parameters(PARAMS, 220.0, 25.0, 1e-3, "chinese_ballastless", 4)
    ref = run2(track_fmu2, values, 1500, 1e-3)
    md = read_model_description(str(track_fmu2))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    args = [f"{'i' if isinstance(v, int) else 'r'}:{vr[k]}={v!r}" for k, v in values.items()]
    root = tmp_path_factory.mktemp("platforms")
    dirs = {v: extract_to(p, root / f"fmi{v}") for v, p in ((2, track_fmu2), (3, track_fmu3))}
    return ref, md.guid, vr["track.z[1]"], args, dirs


def _host_args(exe, binary, fmi, guid, first, args):
    return [*exe, str(binary), str(fmi), guid, "1500", "0.001", str(first), "12", *args]


@pytest.mark.slow
def test_aarch64_linux_binary_under_qemu_computes_the_same_bits(native_cache, platform_case):
    qemu, root = platforms.qemu_aarch64()
    ref, guid, first, args, dirs = platform_case
    exe = build_cached(
        native_cache,
        "system_host_aarch64",
        [DATA / "system_host.c"],
        "aarch64-linux-gnu.2.17",
        shared=False,
    )
    binary = dirs[3] / "binaries" / "aarch64-linux" / "TrackIrregularity.so"
    out = _platform_run(_host_args([qemu, "-L", str(root), str(exe)], binary, 3, guid, first, args))
    np.testing.assert_array_equal(out[:, 1:], ref)


@pytest.mark.slow
def test_windows_dll_under_wine_computes_the_same_bits(native_cache, platform_case):
    wine = platforms.wine()
    ref, guid, first, args, dirs = platform_case
    exe = build_cached(
        native_cache,
        "system_host.exe",
        [DATA / "system_host.c"],
        "x86_64-windows-gnu",
        shared=False,
    )
    binary = "Z:" + str(dirs[2] / "binaries" / "win64" / "TrackIrregularity.dll").replace("/", "\\")
    env = dict(os.environ, WINEDEBUG="-all", WINEDLLOVERRIDES="mscoree,mshtml=")
    out = _platform_run(_host_args([wine, str(exe)], binary, 2, guid, first, args), env)
    np.testing.assert_array_equal(out[:, 1:], ref)
