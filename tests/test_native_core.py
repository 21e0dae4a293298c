"""The native model core (C) against the Python model (docs/design.md §7.2-7.3).

The C assembly is the only second copy of the physics: every matrix is pinned here to
VerticalVehicle and the FMU interface's output maps, and the C matrix exponential to
scipy.linalg.expm, through a test build of the core loaded with ctypes.
"""

from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest
import scipy.linalg
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from fmu_carbody import VehicleParameters, VerticalVehicle
from fmu_carbody.fmu.interface import (
    N_MODES_VARIABLE,
    PARAMETERS,
    SENSOR_FRACTIONS,
    FmuParameterError,
    default_parameter_values,
    parameters_from_values,
)
from fmu_carbody.model.beam import free_free_roots, mode_shapes

from .native_support import assert_rows_close, param_vector, ptr, python_state_space

MAX_STATES, N_INPUTS, N_OUTPUTS = 20, 10, 24
# The C parameter ids (carbody_model.h, cv_param_id): the scalars of the interface table in
# value-reference order (cv_parameters.h, generated from it), then the arrays.
SCALARS = [p.name for p in PARAMETERS if p.index is None]


def c_state_space(lib, params: VehicleParameters, sensors):
    n = params.n_modes
    ns = 2 * (6 + n)
    A, B = np.zeros(MAX_STATES**2), np.zeros(MAX_STATES * N_INPUTS)
    C, D = np.zeros(N_OUTPUTS * MAX_STATES), np.zeros(N_OUTPUTS * N_INPUTS)
    got = ctypes.c_int(0)
    rc = lib.probe_state_space(
        ptr(param_vector(params, sensors)), n, ptr(A), ptr(B), ptr(C), ptr(D), ctypes.byref(got)
    )
    assert rc == 0 and got.value == ns
    return (
        A[: ns * ns].reshape(ns, ns),
        B[: ns * N_INPUTS].reshape(ns, N_INPUTS),
        C[: N_OUTPUTS * ns].reshape(N_OUTPUTS, ns),
        D.reshape(N_OUTPUTS, N_INPUTS),
    )


def assert_state_space_matches(lib, params, sensors):
    pairs = zip(
        c_state_space(lib, params, sensors), python_state_space(params, sensors), strict=True
    )
    for (got, ref), what in zip(pairs, "ABCD", strict=True):
        assert got.shape == ref.shape, what
        assert_rows_close(got, ref, 1e-12, what)


def test_default_vehicle_matrices_equal_vertical_vehicle(native_probe):
    params, sensors = parameters_from_values({})
    assert_state_space_matches(native_probe, params, sensors)


# Valid vehicles: geometry built so that l_w < l_b and l_b + l_w < L/2 hold by construction.
@st.composite
def vehicles(draw):
    L = draw(st.floats(12.0, 30.0))
    lw = draw(st.floats(0.5, 2.0))
    lb = draw(st.floats(lw + 0.5, L / 2 - lw - 0.2))
    n = draw(st.integers(0, 4))
    freqs = tuple(draw(st.floats(2.0, 45.0)) for _ in range(n))
    ratios = tuple(draw(st.floats(0.0, 0.3)) for _ in range(n))
    mb = draw(st.floats(1e4, 6e4))
    params = VehicleParameters(
        carbody_mass=mb,
        carbody_pitch_inertia=mb * L**2 / draw(st.floats(8.0, 16.0)),
        carbody_length=L,
        bogie_mass=draw(st.floats(1e3, 5e3)),
        bogie_pitch_inertia=draw(st.floats(5e2, 5e3)),
        bogie_half_spacing=lb,
        half_wheelbase=lw,
        secondary_stiffness=draw(st.floats(1e5, 2e6)),
        secondary_damping=draw(st.floats(0.0, 1e5)),
        primary_stiffness=draw(st.floats(5e5, 5e6)),
        primary_damping=draw(st.floats(0.0, 1e5)),
        bending_frequencies=freqs,
        bending_damping_ratios=ratios,
    )
    sensors = tuple(draw(st.floats(0.0, L)) for _ in range(3))
    h = draw(st.sampled_from([1e-4, 5e-4, 1e-3, 2e-3, 1e-2, 5e-2]))
    return params, sensors, h


def augmented(A, B, h):
    n, m = A.shape[0], B.shape[1]
    gen = np.zeros((n + m, n + m))
    gen[:n, :n] = A
    gen[:n, n:] = B
    gen[n : n + 4, n + 4 : n + 8] = np.eye(4)
    return gen * h


def c_expm(lib, M):
    M = np.ascontiguousarray(M, dtype=float)
    E = np.zeros_like(M)
    assert lib.probe_expm(M.shape[0], ptr(M), ptr(E)) == 0
    return E


def assert_expm_close(E, ref, rtol=1e-12):
    """Column by column against the column's largest entry: a column of the augmented
    exponential is the response to one state or input (one unit)."""
    scale = np.abs(ref).max(axis=0)
    err = np.abs(E - ref).max(axis=0) / scale
    assert err.max() <= rtol, err.max()


@pytest.mark.slow
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(vehicles())
def test_random_vehicles_match_and_their_exponentials_match_scipy(native_probe, case):
    params, sensors, h = case
    assert_state_space_matches(native_probe, params, sensors)
    vehicle = VerticalVehicle(params)
    M = augmented(vehicle.A, vehicle.B, h)
    assert_expm_close(c_expm(native_probe, M), scipy.linalg.expm(M))
    # The FMU's step maps are the top rows of that exponential of the C matrices.
    ns = vehicle.A.shape[0]
    G = np.zeros(ns * (ns + N_INPUTS))
    pv = param_vector(params, sensors)
    assert native_probe.probe_step_maps(ptr(pv), params.n_modes, h, ptr(G)) == 0
    G = G.reshape(ns + N_INPUTS, ns).T  # stored column by column
    assert_expm_close(G, scipy.linalg.expm(M)[:ns])


def oscillator_chain(n, f_hz, zeta):
    """Second-order chain of n lightly damped oscillators coupled to neighbours: stiff when the
    frequencies spread, with one rigid-body mode."""
    w = 2 * np.pi * np.asarray(f_hz)
    K = np.diag(w**2) + np.diag(-0.3 * w[1:] * w[:-1], 1) + np.diag(-0.3 * w[1:] * w[:-1], -1)
    C = 2 * np.asarray(zeta) * np.diag(w)
    return np.block([[np.zeros((n, n)), np.eye(n)], [-K, -C]])


STIFF = [
    (
        "chain 1..300 Hz, zeta 1e-3, h 10 ms",
        oscillator_chain(6, np.geomspace(1, 300, 6), 1e-3),
        1e-2,
    ),
    ("chain, zeta 1e-4, h 0.1 s", oscillator_chain(8, np.geomspace(0.5, 120, 8), 1e-4), 0.1),
    ("undamped 50 Hz, h 1 s", oscillator_chain(2, [50.0, 55.0], 0.0), 1.0),
]


@pytest.mark.parametrize(("A", "h"), [(a, h) for _, a, h in STIFF], ids=[s[0] for s in STIFF])
def test_stiff_lightly_damped_exponentials_match_scipy(native_probe, A, h):
    n = A.shape[0]
    B = np.zeros((n, N_INPUTS))
    B[n // 2 :, :] = np.random.default_rng(3).standard_normal((n - n // 2, N_INPUTS)) * 1e3
    M = augmented(A, B, h)
    assert_expm_close(c_expm(native_probe, M), scipy.linalg.expm(M))


STIFF_VEHICLE = VehicleParameters(
    bending_frequencies=(9.0, 24.0, 47.0, 80.0),
    bending_damping_ratios=(1e-3,) * 4,
    primary_stiffness=2e7,
)


@pytest.mark.parametrize("h", [1e-3, 0.05, 0.2])
def test_stiff_vehicle_exponential_matches_scipy(native_probe, h):
    """A stiff vehicle (4 modes up to 80 Hz, 0.1 % damping, k_p 2e7 N/m): ||M h||_1 up to 5e4."""
    vehicle = VerticalVehicle(STIFF_VEHICLE)
    M = augmented(vehicle.A, vehicle.B, h)
    assert_expm_close(c_expm(native_probe, M), scipy.linalg.expm(M))


@pytest.mark.slow
@pytest.mark.parametrize("h", [0.5, 1.0])
def test_long_stiff_steps_match_a_40_digit_exponential(native_probe, h):
    """||M h||_1 of 1.3e5 and 2.5e5 (17-18 squarings): against mpmath at 40 digits the C
    result is within 1.3e-12, where scipy.linalg.expm (1.17) is off by 9e-11 and 1.3e-4
    (docs/design.md §7.3), so scipy cannot be the reference here."""
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.dps = 40
    vehicle = VerticalVehicle(STIFF_VEHICLE)
    M = augmented(vehicle.A, vehicle.B, h)
    ref = np.array(mpmath.expm(mpmath.matrix(M.tolist())).tolist(), dtype=float)
    assert_expm_close(c_expm(native_probe, M), ref, rtol=2e-12)


def test_expm_of_zero_is_identity_and_non_finite_is_refused(native_probe):
    assert np.array_equal(c_expm(native_probe, np.zeros((5, 5))), np.eye(5))
    M = np.eye(3)
    M[1, 2] = np.nan
    E = np.zeros_like(M)
    assert native_probe.probe_expm(3, ptr(M), ptr(E)) != 0
    huge = np.full((3, 3), 1e300)
    assert native_probe.probe_expm(3, ptr(huge), ptr(E)) != 0


def test_exponential_of_a_rotation_is_exact(native_probe):
    """expm([[0, θ], [-θ, 0]]) = [[cos θ, sin θ], [-sin θ, cos θ]] (analytic)."""
    for theta in (1e-6, 0.3, 2.0, 40.0):
        E = c_expm(native_probe, np.array([[0.0, theta], [-theta, 0.0]]))
        c, s = math.cos(theta), math.sin(theta)
        np.testing.assert_allclose(E, [[c, s], [-s, c]], rtol=0, atol=4e-15 * max(1.0, theta))


def test_beam_roots_and_mode_shapes_equal_beam_module(native_probe):
    roots = np.zeros(4)
    native_probe.probe_roots(4, ptr(roots))
    np.testing.assert_allclose(roots, free_free_roots(4), rtol=4e-16)
    L = 24.5
    for x in np.linspace(0.0, L, 37):
        y = np.zeros(4)
        native_probe.probe_mode_shapes(x, L, 4, ptr(y))
        np.testing.assert_allclose(y, mode_shapes(x, L, 4), rtol=0, atol=1e-13)


def test_deterministic_elementary_functions_are_accurate(native_probe):
    """det_exp and det_sincos (no libm, the same bits everywhere) within 2 ulp of libm."""
    xs = np.concatenate([np.linspace(-40, 40, 4001), np.geomspace(1e-12, 700, 500)])
    for x in xs:
        e = native_probe.probe_exp(x)
        assert abs(e - math.exp(x)) <= 2 * math.ulp(math.exp(x)), x
    for x in np.linspace(0.0, 25.0, 5001):
        s, c = ctypes.c_double(), ctypes.c_double()
        native_probe.probe_sincos(x, ctypes.byref(s), ctypes.byref(c))
        assert abs(s.value - math.sin(x)) <= 2 * math.ulp(1.0) * max(abs(math.sin(x)), 0.5), x
        assert abs(c.value - math.cos(x)) <= 2 * math.ulp(1.0) * max(abs(math.cos(x)), 0.5), x


def test_static_equilibrium_solves_a_x_plus_b_u(native_probe):
    params, sensors = parameters_from_values({"flex.n_modes": 3})
    vehicle = VerticalVehicle(params)
    u = np.array([0.01, 0.012, -0.004, 0.003, 0.5, 0.5, 0.5, 0.5, 4e3, -2e3])
    x0 = np.zeros(vehicle.A.shape[0])
    pv = param_vector(params, sensors)
    assert native_probe.probe_equilibrium(ptr(pv), 3, ptr(u), ptr(x0)) == 0
    us = u.copy()
    us[4:8] = 0.0  # at rest: no track rate
    ref = -np.linalg.solve(vehicle.A, vehicle.B @ us)
    np.testing.assert_allclose(x0, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())


# ------------------------------------------------------------------ parameter rules
def c_check(lib, values: dict):
    """(parameter name, rule) of the first broken rule in C, or None."""
    all_values = {**default_parameter_values(), **values}
    pv = np.array([float(all_values[p.name]) for p in (*PARAMETERS, *SENSOR_FRACTIONS)])
    n = all_values[N_MODES_VARIABLE.name]
    pid, index, value = ctypes.c_int(), ctypes.c_int(), ctypes.c_double()
    rule = ctypes.create_string_buffer(256)
    bad = lib.probe_check(
        ptr(pv), int(n), ctypes.byref(pid), ctypes.byref(index), ctypes.byref(value), rule, 256
    )
    if not bad:
        return None
    names = [*SCALARS, "flex.n_modes", "flex.frequency", "flex.damping_ratio", "sensor.fraction"]
    name = names[pid.value]
    if pid.value >= len(SCALARS) + 1:  # the arrays after the scalars and flex.n_modes
        name += f"[{index.value + 1}]"
    return name, rule.value.decode()


PERTURB = st.sampled_from([-1.0, 0.0, 0.5, 1.0, 2.0, float("nan"), float("inf")])


@st.composite
def fmu_values(draw):
    """FMU parameter values near the defaults, each possibly scaled to break a rule."""
    base = default_parameter_values()
    out = {}
    for p in (*PARAMETERS, *SENSOR_FRACTIONS):
        if draw(st.integers(0, 9)) == 0:
            out[p.name] = base[p.name] * draw(PERTURB) + draw(st.sampled_from([0.0, 0.0, 3.0]))
    if draw(st.integers(0, 3)) == 0:
        out[N_MODES_VARIABLE.name] = draw(st.integers(-1, 5))
    return out


@pytest.mark.slow
@settings(max_examples=300, deadline=None)
@given(fmu_values())
def test_parameter_rules_are_those_of_vehicle_parameters(native_probe, values):
    """The C checks accept exactly what parameters_from_values accepts and name the same
    parameter first (the rules run in the same order)."""
    try:
        parameters_from_values(values)
        python, message = None, ""
    except FmuParameterError as exc:
        python, message = exc.parameter, str(exc)
    got = c_check(native_probe, values)
    assert (got is None) == (python is None), (values, got, python)
    if got is not None:
        assert got[0] == python, (values, got, message)
