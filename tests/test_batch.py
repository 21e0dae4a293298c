"""Batched frequency method (fmu_carbody.analysis.batch): equal to the per-call method."""

import numpy as np
import pytest

from fmu_carbody.analysis import batch, ride
from fmu_carbody.model import linear
from fmu_carbody.model.parameters import VehicleParameters
from fmu_carbody.model.vehicle import VehicleStack, VerticalVehicle
from fmu_carbody.track import get_spectrum

POSITIONS = [0.0, 3.5, 12.25, 21.0, 24.5]
P0 = VehicleParameters()
RIGID = P0.replace(bending_frequencies=(), bending_damping_ratios=())
CASES = [
    (P0, 200.0, "german_high"),
    (RIGID, 200.0, "german_high"),
    (
        P0.replace(bending_frequencies=(6.0, 27.57), bending_damping_ratios=(0.0, 0.02)),
        200.0,
        "german_high",
    ),
    (P0, 30.0, "german_low"),
    (P0, 400.0, "german_high"),
    (RIGID, 120.0, "german_low"),
    (
        P0.replace(
            carbody_length=26.0,
            bogie_half_spacing=9.5,
            bending_frequencies=(8.0, 21.0, 35.0, 50.0),
            bending_damping_ratios=(0.01, 0.02, 0.0, 0.03),
        ),
        250.0,
        "german_high",
    ),
    (P0.replace(primary_damping=0.0, secondary_damping=0.0), 160.0, "german_high"),
    (P0, 200.0, "german_high"),  # a repeated problem: its vehicle is assembled once
]


def _per_call(cases, positions=POSITIONS):
    return np.array([ride.sperling(p, v, positions, t) for p, v, t in cases])


def test_equals_per_call_sperling():
    params, speeds, tracks = zip(*CASES, strict=True)
    wz = batch.sperling(list(params), list(speeds), POSITIONS, list(tracks))
    np.testing.assert_allclose(wz, _per_call(CASES), rtol=1e-12, atol=0)


@pytest.mark.slow
def test_fig5_sweep_equals_per_call():
    # The paper's Fig. 5 family (f_1 × ξ_1 at 200 km/h), through ride.sweep.
    f1 = np.linspace(4.0, 16.0, 13)
    xi = [0.0, 0.015, 0.05]
    wz = ride.sweep(None, 200.0, POSITIONS, bending_damping=xi, bending_frequency=f1)
    for j, d in enumerate(xi):
        base = ride.with_field(P0, "bending_damping", d)
        for k, f in enumerate(f1):
            ref = ride.sperling(ride.with_field(base, "bending_frequency", f), 200.0, POSITIONS)
            np.testing.assert_allclose(wz[0, j, k], ref, rtol=1e-12, atol=0)


def test_near_defective_vehicles_use_the_per_call_solves(monkeypatch):
    # Lower the modal limit in both methods: every vehicle then counts as near-defective and
    # both switch to linear solves; they must still agree, and with the modal values.
    cases = CASES[:3]
    modal = batch.sperling([c[0] for c in cases], [c[1] for c in cases], POSITIONS)
    monkeypatch.setattr(linear, "MODAL_COND_LIMIT", 1.0)
    monkeypatch.setattr(batch, "MODAL_COND_LIMIT", 1.0)
    solved = batch.sperling([c[0] for c in cases], [c[1] for c in cases], POSITIONS)
    per_call = np.array([ride.sperling(p, v, POSITIONS) for p, v, _ in cases])
    np.testing.assert_allclose(solved, per_call, rtol=1e-12, atol=0)
    np.testing.assert_allclose(solved, modal, rtol=1e-10)


@pytest.mark.parametrize("track", ["german_high", "chinese_ballastless"])
def test_grids_are_the_per_call_grids(track):
    params = [P0, RIGID, CASES[2][0], CASES[6][0], P0]
    speeds = [200.0, 30.0, 120.0, 400.0, 80.0]
    poles = [np.linalg.eig(VerticalVehicle(p).A)[0] for p in params]
    spectrum = get_spectrum(track)
    for p, v, lam in zip(params, speeds, poles, strict=True):
        f_one, w_one = ride.quadrature_grid(VerticalVehicle(p), v, track=track)
        # Batch the vehicles of one state dimension together, padded to one length.
        same = [
            (q, u, m) for q, u, m in zip(params, speeds, poles, strict=True) if m.size == lam.size
        ]
        kinks = [spectrum.kink_frequencies_hz(u) for _, u, _ in same]
        F, W = batch.quadrature_grids(
            np.array([m for _, _, m in same]),
            np.array([max(q.wheelset_delays(u)) for q, u, _ in same]),
            np.array(kinks) if track != "german_high" else None,
        )
        row = [(q, u) for q, u, _ in same].index((p, v))
        keep = W[row] != 0
        assert keep.sum() == f_one.size
        np.testing.assert_array_equal(F[row, keep], f_one)
        np.testing.assert_array_equal(W[row, keep], w_one)
        assert np.all(F[row, ~keep] == 0)
        # The spectrum's kinks are panel edges: every panel lies on one side of a kink, so the
        # weights above it integrate the step (f > kink) exactly, up to f_hi (the mapped tail).
        f_hi = max(100.0, 3 * np.abs(lam.imag).max() / (2 * np.pi))
        body = f_one < f_hi
        for kink in spectrum.kink_frequencies_hz(v):
            above = w_one[body & (f_one > kink)].sum()
            assert above == pytest.approx(f_hi - kink, rel=1e-12, abs=1e-12)


def test_gauss_rules_resolve_the_delay_oscillation():
    # Each rule integrates e^{jκx} on [−1, 1], κ = π P (P periods of the oscillation on the
    # panel), to 1e-10 of ∫|e^{jκx}| = 2 for every P up to its stated reach
    # (docs/design.md §5.1): 1 − 2 sin κ/κ is the exact value's complement.
    for order, periods in batch._RULES:
        x, w = np.polynomial.legendre.leggauss(order)
        kappa = np.pi * np.linspace(0.0, periods, 2001)[1:]
        err = np.abs(np.exp(1j * kappa[:, None] * x) @ w - 2 * np.sin(kappa) / kappa)
        assert err.max() <= 2e-10, order
        # and the reach is not needlessly short: 5 % more periods break the bound
        k = np.pi * periods * 1.05
        assert abs(np.exp(1j * k * x) @ w - 2 * np.sin(k) / k) > 2e-10, order


def test_fra_spectrum_with_padded_grids():
    # FRA's S ∝ 1/Ω² is infinite at f = 0, where shorter grids are padded: the padding must
    # still add nothing (it gave NaN once).
    cases = [(P0, 200.0, "fra_class4"), (P0, 30.0, "fra_class4"), (RIGID, 80.0, "fra_class6")]
    wz = batch.sperling([c[0] for c in cases], [c[1] for c in cases], POSITIONS, "fra_class4")
    ref = _per_call([(p, v, "fra_class4") for p, v, _ in cases])
    np.testing.assert_allclose(wz, ref, rtol=1e-12, atol=0)


def test_vehicle_stack_is_the_vehicle():
    params = [P0, CASES[2][0], P0.replace(carbody_length=26.0, half_wheelbase=1.5)]
    stack = VehicleStack(params)
    C, D = stack.carbody_acceleration(POSITIONS)
    for i, p in enumerate(params):
        v = VerticalVehicle(p)
        for name in ("K", "C", "D_w", "D_dw", "D_F", "A", "B"):
            np.testing.assert_array_equal(getattr(stack, name)[i], getattr(v, name))
        np.testing.assert_array_equal(np.diag(stack.masses[i]), v.M)
        Cv, Dv = v.carbody_acceleration(POSITIONS)
        np.testing.assert_allclose(C[i], Cv, rtol=1e-15, atol=1e-12)
        np.testing.assert_allclose(D[i], Dv, rtol=1e-15, atol=1e-15)


class _Flat:
    """Unit weighting: a_w is then the plain acceleration RMS."""

    name = "flat"

    def gain(self, freq_hz):
        return np.ones_like(np.asarray(freq_hz, dtype=float))


@pytest.mark.slow
def test_weighting_is_a_parameter():
    # Sperling and a flat weighting in one pass; the flat variance against an independent
    # dense trapezoid of the acceleration PSD (0–200 Hz, 2 mHz spacing; the tail above
    # 200 Hz, where S_a ∝ f⁻², is added analytically as S_a(200) · 200).
    var = batch.weighted_variances([P0], 200.0, [12.25], weightings=(batch.SPERLING, _Flat()))
    wz = float(np.asarray(4.42 * np.sqrt(var[0, 0, 0]) ** 0.3))
    assert wz == pytest.approx(ride.sperling(P0, 200.0, [12.25])[0], rel=1e-12)
    f = np.linspace(0.0, 200.0, 100_001)
    S = ride.acceleration_psd(P0, 200.0, [12.25], f)[:, 0]
    dense = np.trapezoid(S, f) + S[-1] * 200.0
    assert var[0, 1, 0] == pytest.approx(dense, rel=1e-5)


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"speed_kmh": [200.0, -1.0]}, ValueError, r"speed_kmh\[1\]: speed_kmh = -1.0"),
        ({"speed_kmh": [200.0, 100.0, 50.0]}, ValueError, "3 speeds for 2 problems"),
        ({"positions": [30.0]}, ValueError, "outside the carbody of vehicle 0"),
        ({"positions": []}, ValueError, "non-empty"),
        ({"track": ["german_high"]}, ValueError, "1 spectra for 2 problems"),
        ({"track": "fra6"}, ValueError, "track = 'fra6'"),
        ({"params": []}, ValueError, "at least one problem"),
        ({"params": P0}, TypeError, "sequence of VehicleParameters"),
        ({"params": [P0, "x"]}, TypeError, r"params\[1\]"),
    ],
)
def test_rejects_bad_input(kwargs, error, match):
    args = {"params": [P0, RIGID], "speed_kmh": 200.0, "positions": POSITIONS, **kwargs}
    with pytest.raises(error, match=match):
        batch.sperling(**args)


def test_rejects_bad_weighting():
    with pytest.raises(TypeError, match="gain"):
        batch.weighted_variances([P0], 200.0, [0.0], weightings=[object()])


@pytest.mark.slow
@pytest.mark.parametrize("weighting", ["sperling_z", "Wb"])
def test_fe_modes_above_the_walk_stay_within_the_tail_budget(weighting):
    """Twelve FE modes to 450 Hz and a suspended transformer (examples/data/fe_carbody.toml):
    f_hi stops at 200 Hz and the higher modes lie in the mapped tail (docs/design.md §5.1).
    Against the dense Simpson reference run to 1500 Hz, 3 f_d of the highest mode, a_w is
    within the tail's budget of 2e-6 in a_w², i.e. 1e-6 in a_w."""
    from pathlib import Path

    from fmu_carbody.analysis.weightings import weighting as get_weighting
    from fmu_carbody.carbody import load_carbody

    data = Path(__file__).resolve().parents[1] / "examples" / "data" / "fe_carbody.toml"
    p = P0.with_carbody(load_carbody(data))
    x = [0.0, 12.25, 24.5]
    got = batch.weighted_variances([p], 200.0, x, weightings=[get_weighting(weighting)])
    dense = ride.weighted_rms_reference(
        p, 200.0, x, n_points=300_001, f_max=1500.0, weighting=weighting
    )
    np.testing.assert_allclose(np.sqrt(got[0, 0]), dense, rtol=1e-6, atol=0)
