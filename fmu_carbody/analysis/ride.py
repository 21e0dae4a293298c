"""Ride analysis: carbody acceleration spectra and comfort indices (docs/design.md §3–5).

Two methods give the weighted RMS a_w of the carbody vertical acceleration for any weighting W
of :mod:`fmu_carbody.analysis.weightings` (Sperling's B(f) by default), hence the Sperling index
W_z = 4.42 a_w^0.3 and ISO 2631's a_w (Wb, Wk):

``"frequency"`` (the accuracy reference)
    a_w² = ∫_0^∞ |W(f)|² |H(f)|² S_f(f) df, with H the carbody acceleration per metre of track
    at wheelset 1 and the **exact** wheelbase delays e^{−jωτ_j} (docs/design.md §5). H is evaluated
    by one modal decomposition of the vehicle's A matrix for all frequencies at once, and the
    integral by Gauss–Legendre panels placed from the problem's own scales (see
    :func:`quadrature_grid`).
``"covariance"`` (the paper's method)
    One augmented state space — track shaping filter, rational delay approximations, vehicle,
    one perception filter per output — and one Lyapunov solve A P + P Aᵀ + q B Bᵀ = 0 with
    q = π (docs/design.md §3.2). The delays are cascades of Padé sections sized from the bandwidth
    (see :mod:`fmu_carbody.analysis.delays`).

EN 12299's mean comfort N_MV,z = 6 a_ZP95 follows from the distribution of the 5 s block mean
square of the Gaussian weighted acceleration (:func:`block_rms_statistics`,
:func:`mean_comfort`; docs/design.md §4.8).

Speeds are km/h (``speed_kmh``), as everywhere in the public API (docs/design.md §1.3).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import scipy.optimize
from numpy.typing import ArrayLike, NDArray

from ..model.parameters import VehicleParameters
from ..model.vehicle import VerticalVehicle
from ..track import TrackSpectrum, get_spectrum
from .batch import quadrature_grids, track_response
from .batch import sperling as batch_sperling
from .comfort import (
    EN12299_BLOCK_S,
    EN12299_SECTION_S,
    en12299_label,
    iso2631_label,
    rating,
    sperling_from_rms,
)
from .weightings import Weighting
from .weightings import weighting as get_weighting

__all__ = [
    "METHODS",
    "BlockStatistics",
    "acceleration_psd",
    "block_rms_statistics",
    "block_statistics",
    "comfort_table",
    "frequency_response",
    "mean_comfort",
    "peak_bending_frequency",
    "quadrature_grid",
    "sperling",
    "sperling_reference",
    "sperling_table",
    "sweep",
    "weighted_acceleration_psd",
    "weighted_acceleration_rms",
    "weighted_rms_reference",
    "with_field",
]

METHODS = ("frequency", "covariance")
_FIELDS = frozenset(f.name for f in dataclasses.fields(VehicleParameters))


# ---------------------------------------------------------------------------- validation
def _check_params(params: VehicleParameters | None) -> VehicleParameters:
    if params is None:
        return VehicleParameters()
    if not isinstance(params, VehicleParameters):
        raise TypeError(f"params must be a VehicleParameters instance, got {type(params).__name__}")
    return params


def _check_freqs(freqs_hz: ArrayLike) -> NDArray[np.float64]:
    f = np.asarray(freqs_hz, dtype=float)
    if f.ndim != 1 or f.size == 0:
        raise ValueError(
            f"freqs_hz: need a non-empty 1-D array of frequencies (Hz), got shape {f.shape}"
        )
    bad = ~np.isfinite(f) | (f < 0.0)
    if bad.any():
        raise ValueError(
            f"freqs_hz contains {float(f[bad][0])!r}: frequencies must be finite and ≥ 0 (Hz)"
        )
    return f


def _check_positions(vehicle: VerticalVehicle, positions: ArrayLike) -> NDArray[np.float64]:
    x = np.atleast_1d(np.asarray(positions, dtype=float))
    if x.ndim != 1 or x.size == 0:
        raise ValueError(f"positions: need a non-empty 1-D sequence (m), got shape {x.shape}")
    vehicle.carbody_point(x)  # the model's own range check: 0 ≤ x ≤ L
    return x


def _check_method(method: str) -> str:
    if method not in METHODS:
        raise ValueError(f"method = {method!r}: unknown method; choose one of {', '.join(METHODS)}")
    return method


# ---------------------------------------------------------------------------- frequency domain
def frequency_response(
    params: VehicleParameters | None,
    speed_kmh: float,
    positions: ArrayLike,
    freqs_hz: ArrayLike,
) -> NDArray[np.complex128]:
    """Carbody acceleration per metre of track amplitude at wheelset 1, exact delays.

    Track input z_w1(t) = Re(e^{jωt}), z_wj(t) = z_w1(t − τ_j) with τ_j the wheelset delays
    at speed V (docs/design.md §2.1). The steady carbody acceleration at x is Re(H e^{jωt}).

    Parameters
    ----------
    params : VehicleParameters or None
        Vehicle (defaults when None).
    speed_kmh : float
        Running speed V [km/h], > 0.
    positions : array_like
        Carbody positions x [m from the leading end], 0 ≤ x ≤ L.
    freqs_hz : array_like
        Non-empty 1-D array of frequencies f ≥ 0 [Hz].

    Returns
    -------
    ndarray of complex, shape (n_freq, n_pos)
        H(j2πf) [m/s² per m].
    """
    params = _check_params(params)
    delays = np.asarray(params.wheelset_delays(speed_kmh))
    f = _check_freqs(freqs_hz)
    vehicle = VerticalVehicle(params)
    x = _check_positions(vehicle, positions)
    return track_response(vehicle.state_space(x), f, delays)


def acceleration_psd(
    params: VehicleParameters | None,
    speed_kmh: float,
    positions: ArrayLike,
    freqs_hz: ArrayLike,
    track: str | TrackSpectrum = "german_high",
) -> NDArray[np.float64]:
    """One-sided PSD of carbody vertical acceleration, S_a(f) = |H(j2πf)|² S_f(f).

    Parameters
    ----------
    params, speed_kmh, positions, freqs_hz
        As :func:`frequency_response`.
    track : str or TrackSpectrum
        Track spectrum (``"german_high"``, ``"german_low"``) or a spectrum object.

    Returns
    -------
    ndarray, shape (n_freq, n_pos)
        S_a [(m/s²)²/Hz]; ∫_0^∞ S_a df is the acceleration variance.
    """
    spectrum = get_spectrum(track)
    H = frequency_response(params, speed_kmh, positions, freqs_hz)
    f = np.asarray(freqs_hz, dtype=float)
    S = spectrum.psd_hz(speed_kmh, f)
    return np.abs(H) ** 2 * S[:, None]


# ---------------------------------------------------------------------------- quadrature
def quadrature_grid(
    vehicle: VerticalVehicle, speed_kmh: float, *, track: str | TrackSpectrum = "german_high"
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Frequencies [Hz] and weights of the a_w² quadrature over 0 ≤ f < ∞.

    The integrand g = |W|² |H|² S_f is analytic on the real axis except at the joints of a
    piecewise track spectrum, and its nearest singularities set every panel [a, b]
    (docs/design.md §5.1). An n-point Gauss–Legendre rule errs by ≲ ρ^−2n of the panel's
    integral when the Bernstein ellipse E_ρ with foci a, b holds no singularity, and the
    panels are built to an error budget (relative, in a_w²):

    * **poles** — a vehicle pole λ = −σ ± jω_d is a singularity at f_d ± j hw (hw = σ/2π):
      every panel keeps E_ρ, ρ = 3, clear of every pole with hw < 0.6 f_d:
      (|s − a| + |s − b|)/(b − a) ≥ (ρ + 1/ρ)/2, error ≲ 3^−16 ≈ 2e-8 per panel;
    * **everything else** — b/a ≤ 2 gives ρ ≥ 3 for a singularity at the origin (the f⁶ and
      f⁻⁶ power laws, ρ = 5.8), anywhere on the imaginary axis (the spectra's corners) and at
      any pole with hw ≥ 0.6 f_d (Q ≤ 0.97): the weightings' poles (Q ≤ 0.95) and the
      heavily damped bogie modes;
    * **kinks** — the spectrum's joints (``track.kink_frequencies_hz``, e.g. the Chinese
      spectrum's breakpoints, where S jumps by up to 0.4 %) are panel edges;
    * **delays** — |H|² carries cos 2πf(τ_i − τ_j), at most τ_max = (2l_b + 2l_w)/V: a panel
      of P periods 1/τ_max gets the cheapest of 8/12/16/24/32-point rules (on equal
      sub-panels) that integrates e^{j2πfτ_max} to 1e-10: up to 1.00, 2.40, 4.06, 7.80 and
      11.86 periods;
    * **ends** — [0, 0.02 Hz] is one 8-point panel (g ∝ f⁶). Above f_hi = 3 f_d,max clipped
      to [100, 200] Hz lies at most 2e-6 of a_w² in the hardest case (four modes, Chinese
      spectrum, Wb; 4e-8 for twelve FE modes to 450 Hz); it is mapped by f = f_hi/u,
      df = f_hi du/u², onto two 8-point panels in u ∈ (0, 1].

    The edges are a greedy walk from 0.02 Hz to f_hi, each panel as wide as these rules allow
    (:func:`fmu_carbody.analysis.batch.quadrature_grids`). Measured over 186 cases — 30–400
    km/h, f_1 = 4–14 Hz, ξ_1 = 0–5 %, rigid, four modes, German, FRA and Chinese spectra,
    Sperling and Wb weightings — against a far finer Gauss reference (itself converged to
    6e-11): the largest error in W_z is 1.7e-8, with 190–1400 nodes (about 320 at 200 km/h,
    950 at 30 km/h). tests/test_ride.py holds hard cases to 1e-6 of the dense reference.

    Parameters
    ----------
    vehicle : VerticalVehicle
        The vehicle (its poles).
    speed_kmh : float
        Running speed V [km/h] (the delays).
    track : str or TrackSpectrum
        Track spectrum (its kinks).
    """
    # np.linalg.eig, not eigvals: the same poles as the modal frequency response uses.
    spectrum = get_spectrum(track)
    return _grid(np.linalg.eig(vehicle.A)[0], vehicle.params, speed_kmh, spectrum)


def _grid(poles, params: VehicleParameters, speed_kmh: float, spectrum: TrackSpectrum):
    tau = max(params.wheelset_delays(speed_kmh))
    kinks = np.array([spectrum.kink_frequencies_hz(speed_kmh)])
    nodes, weights = quadrature_grids(poles[None, :], np.array([tau]), kinks)
    return nodes[0], weights[0]


class _Problem:
    """Validated inputs of one ride computation and its frequency-domain integrand."""

    def __init__(self, params, speed_kmh, positions, track) -> None:
        self.params = _check_params(params)
        self.speed_kmh = float(speed_kmh)
        self.delays = np.asarray(self.params.wheelset_delays(speed_kmh))  # checks the speed
        self.spectrum = get_spectrum(track)
        self.vehicle = VerticalVehicle(self.params)
        self.x = _check_positions(self.vehicle, positions)
        self.system = self.vehicle.state_space(self.x)

    def grid(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The :func:`quadrature_grid` of this vehicle, speed and track."""
        return _grid(self.system.poles(), self.params, self.speed_kmh, self.spectrum)

    def weighted_psd(self, f: NDArray[np.float64], weighting: Weighting) -> NDArray[np.float64]:
        """|W(f)|² |H(f)|² S_f(f) [(m/s²)²/Hz] per frequency and position, 0 at f = 0 (every
        weighting has a zero there; some spectra, e.g. FRA's, are infinite there)."""
        H = track_response(self.system, f, self.delays)
        pos = f > 0.0
        g = np.zeros(f.size)
        g[pos] = weighting.gain(f[pos]) ** 2 * self.spectrum.psd_hz(self.speed_kmh, f[pos])
        return g[:, None] * (H.real**2 + H.imag**2)

    def variance(
        self, f: NDArray[np.float64], w: NDArray[np.float64], weighting: Weighting
    ) -> NDArray[np.float64]:
        """a_w² = Σ w_k |W(f_k)|² |H(f_k)|² S_f(f_k) per position."""
        return np.einsum("f,fp->p", w, self.weighted_psd(f, weighting))


def weighted_acceleration_rms(
    params: VehicleParameters | None,
    speed_kmh: float,
    positions: ArrayLike,
    track: str | TrackSpectrum = "german_high",
    method: str = "frequency",
    *,
    weighting: str | Weighting = "sperling_z",
) -> NDArray[np.float64]:
    """RMS a_w [m/s²] of the weighted carbody acceleration at each position.

    a_w² = ∫_0^∞ |W(f)|² |H(f)|² S_f(f) df (``"frequency"``) or the covariance method with the
    weighting's state space (``"covariance"``, which needs a spectrum with a shaping filter).

    Parameters
    ----------
    params, speed_kmh, positions, track, method
        As :func:`sperling`.
    weighting : str or Weighting
        ``"sperling_z"`` (B(f), default), ``"Wb"`` (ISO 2631-4 rail), ``"Wk"``, ``"Wb_en12299"``,
        … (:func:`fmu_carbody.analysis.weightings.weighting`).
    """
    _check_method(method)
    w = get_weighting(weighting)
    prob = _Problem(params, speed_kmh, positions, track)
    if method == "frequency":
        var = prob.variance(*prob.grid(), w)
    else:
        from .covariance import weighted_variance_covariance

        var = weighted_variance_covariance(
            prob.vehicle, prob.speed_kmh, prob.x, prob.spectrum, prob.system, weighting=w
        )
    return np.sqrt(var)


def weighted_acceleration_psd(
    params: VehicleParameters | None,
    speed_kmh: float,
    positions: ArrayLike,
    freqs_hz: ArrayLike,
    track: str | TrackSpectrum = "german_high",
    *,
    weighting: str | Weighting = "sperling_z",
) -> NDArray[np.float64]:
    """One-sided PSD of the weighted carbody acceleration |W|² |H|² S_f [(m/s²)²/Hz],
    shape (n_freq, n_pos); :func:`acceleration_psd` times |W(f)|²."""
    prob = _Problem(params, speed_kmh, positions, track)
    return prob.weighted_psd(_check_freqs(freqs_hz), get_weighting(weighting))


def sperling(
    params: VehicleParameters | None,
    speed_kmh: float,
    positions: ArrayLike,
    track: str | TrackSpectrum = "german_high",
    method: str = "frequency",
) -> NDArray[np.float64]:
    """Sperling index W_z = 4.42 a_w^0.3 of carbody vertical acceleration at each position.

    Parameters
    ----------
    params : VehicleParameters or None
        Vehicle (defaults when None).
    speed_kmh : float
        Running speed V [km/h], > 0.
    positions : array_like
        Carbody positions x [m from the leading end], 0 ≤ x ≤ L.
    track : str or TrackSpectrum
        Track spectrum, default the German high-speed spectrum, high disturbance.
    method : {"frequency", "covariance"}
        ``"frequency"``: exact delays, Gauss quadrature (the reference, < 0.01 % from a dense
        reference). ``"covariance"``: the paper's Lyapunov method with Padé-cascade delays
        sized to agree with ``"frequency"`` to 0.1 %.

    Returns
    -------
    ndarray, shape (n_pos,)
        W_z [-].
    """
    a_w = weighted_acceleration_rms(params, speed_kmh, positions, track, method)
    return np.asarray(sperling_from_rms(a_w), dtype=float)


def weighted_rms_reference(
    params: VehicleParameters | None,
    speed_kmh: float,
    positions: ArrayLike,
    track: str | TrackSpectrum = "german_high",
    n_points: int = 200_001,
    f_max: float = 200.0,
    *,
    weighting: str | Weighting = "sperling_z",
) -> NDArray[np.float64]:
    """Dense reference a_w [m/s²]: composite Simpson rule on ``n_points`` uniform frequencies.

    Independent of :func:`quadrature_grid` (only the integrand is shared). The spacing
    f_max/(n_points − 1) = 1 mHz by default resolves the narrowest peak of the default and
    the ξ = 0 vehicles (half-width ≥ 20 mHz). Above f_max the integrand falls at least as f⁻⁶
    (B(f)) or f⁻¹⁰ (ISO weightings above their 100 Hz low-pass); the tail is added as
    g(f_max) f_max/5, the f⁻⁶ bound. Used by the benchmark and the accuracy tests.
    """
    prob = _Problem(params, speed_kmh, positions, track)
    w = get_weighting(weighting)
    if n_points < 20_001 or n_points % 2 == 0:
        raise ValueError(f"n_points = {n_points!r}: need an odd number ≥ 20001")
    total = np.zeros(prob.x.size)
    f_all = np.linspace(0.0, f_max, n_points)
    h = f_all[1] - f_all[0]
    simpson = np.ones(n_points)
    simpson[1:-1:2], simpson[2:-1:2] = 4.0, 2.0
    simpson *= h / 3.0
    for sl in np.array_split(np.arange(n_points), max(1, n_points // 20_000)):
        total += prob.variance(f_all[sl], simpson[sl], w)
    tail = prob.variance(f_all[-1:], np.ones(1), w)
    total += tail * f_max / 5.0
    return np.sqrt(total)


def sperling_reference(
    params: VehicleParameters | None,
    speed_kmh: float,
    positions: ArrayLike,
    track: str | TrackSpectrum = "german_high",
    n_points: int = 200_001,
    f_max: float = 200.0,
) -> NDArray[np.float64]:
    """Dense reference W_z = 4.42 a_w^0.3 with a_w of :func:`weighted_rms_reference` (B(f))."""
    a_w = weighted_rms_reference(params, speed_kmh, positions, track, n_points, f_max)
    return np.asarray(sperling_from_rms(a_w), dtype=float)


# ---------------------------------------------------------------------------- sweeps
def sweep(
    params: VehicleParameters | None,
    speed_kmh: float | Sequence[float],
    positions: ArrayLike,
    *,
    track: str | TrackSpectrum = "german_high",
    method: str = "frequency",
    **fields: Sequence,
) -> NDArray[np.float64]:
    """W_z over a grid of speeds and parameter values.

    The frequency method evaluates the whole grid in one batched pass
    (:func:`fmu_carbody.analysis.batch.sperling`, equal to calling :func:`sperling` per point
    to rounding); the covariance method calls :func:`sperling` per point.

    Parameters
    ----------
    params : VehicleParameters or None
        Base vehicle.
    speed_kmh : float or sequence of float
        One speed or a sequence of speeds [km/h].
    positions : array_like
        Carbody positions [m].
    track, method
        As :func:`sperling`.
    **fields : sequence
        Parameter sweeps by field name, e.g. ``primary_damping=[20e3, 40e3]``. The special
        names ``bending_frequency`` and ``bending_damping`` set the *first* bending mode's
        f_1 [Hz] and ξ_1 [-] (the paper's sweeps); the higher modes are left unchanged.

    Returns
    -------
    ndarray, shape (n_speed, n_field1, n_field2, ..., n_pos)
        W_z; axes in the order speed, then ``fields`` in keyword order, then position.
    """
    base = _check_params(params)
    _check_method(method)
    speeds = np.atleast_1d(np.asarray(speed_kmh, dtype=float))
    names = list(fields)
    values = [list(np.atleast_1d(fields[k])) for k in names]
    for k, vals in zip(names, values, strict=True):
        if len(vals) == 0:
            raise ValueError(f"{k}: sweep values must be a non-empty sequence")
    x = np.atleast_1d(np.asarray(positions, dtype=float))
    # The vehicles of the field grid (the same at every speed), in C order.
    vehicles = [
        _with_fields(base, {k: vals[i] for k, vals, i in zip(names, values, idx, strict=True)})
        for idx in np.ndindex(*(len(v) for v in values))
    ]
    shape = (speeds.size, *(len(v) for v in values), x.size)
    if method == "frequency":  # one batched evaluation (docs/design.md §8.1)
        all_params = vehicles * speeds.size
        all_speeds = np.repeat(speeds, len(vehicles))
        return batch_sperling(all_params, all_speeds, x, track).reshape(shape)
    out = [sperling(p, float(v), x, track=track, method=method) for v in speeds for p in vehicles]
    return np.array(out).reshape(shape)


def with_field(params: VehicleParameters, name: str, value: float) -> VehicleParameters:
    """``params`` with one field changed; ``bending_frequency``/``bending_damping`` address
    f_1 [Hz] and ξ_1 [-] of the first bending mode (higher modes unchanged)."""
    return _with_fields(params, {name: value})


_FIRST_MODE = {
    "bending_frequency": "bending_frequencies",
    "bending_damping": "bending_damping_ratios",
}


def _with_fields(params: VehicleParameters, values: dict) -> VehicleParameters:
    """``params`` with several fields changed at once (one validation), names as
    :func:`with_field`."""
    changes = {}
    for name, value in values.items():
        if name in _FIRST_MODE:
            attr = _FIRST_MODE[name]
            current = changes.get(attr, getattr(params, attr))  # as if applied in order
            if not current:
                raise ValueError(
                    f"{name}: the vehicle is rigid (no bending modes) so it has no f_1"
                )
            changes[attr] = (float(value), *current[1:])
        elif name in _FIELDS:
            changes[name] = value
        else:
            raise ValueError(f"{name!r}: not a VehicleParameters field")
    return params.replace(**changes)


def peak_bending_frequency(
    params: VehicleParameters | None,
    speed_kmh: float,
    position: float,
    f_range: tuple[float, float],
    *,
    damping: float | None = None,
    track: str | TrackSpectrum = "german_high",
    step_hz: float = 0.05,
) -> tuple[float, float]:
    """First bending frequency f_1 [Hz] in ``f_range`` that maximises W_z at ``position``.

    A grid of spacing ``step_hz`` locates the largest W_z, then bounded scalar maximisation
    refines it within ± one grid step (xatol 1e-4 Hz).

    Parameters
    ----------
    params : VehicleParameters or None
        Base vehicle (must have at least one bending mode).
    speed_kmh, position, track
        As :func:`sperling` (one position [m]).
    f_range : (float, float)
        Search interval of f_1 [Hz].
    damping : float, optional
        ξ_1 to use; the vehicle's own when None.

    Returns
    -------
    (f_peak, wz_peak) : (float, float)
        Frequency [Hz] and the index there.
    """
    base = _check_params(params)
    if damping is not None:
        base = with_field(base, "bending_damping", damping)
    lo, hi = (float(v) for v in f_range)
    if not (0.0 < lo < hi and math.isfinite(hi)):
        raise ValueError(f"f_range = {f_range!r}: need 0 < low < high (Hz)")

    def wz(f1: float) -> float:
        return float(
            sperling(with_field(base, "bending_frequency", f1), speed_kmh, [position], track)[0]
        )

    grid = np.linspace(lo, hi, max(3, round((hi - lo) / step_hz) + 1))
    values = np.array([wz(f) for f in grid])
    k = int(values.argmax())
    a, b = grid[max(k - 1, 0)], grid[min(k + 1, grid.size - 1)]
    res = scipy.optimize.minimize_scalar(
        lambda f: -wz(f), bounds=(a, b), method="bounded", options={"xatol": 1e-4}
    )
    if -res.fun >= values[k]:
        return float(res.x), float(-res.fun)
    return float(grid[k]), float(values[k])


def sperling_table(
    params: VehicleParameters | None,
    speed_kmh: float,
    positions: ArrayLike,
    track: str | TrackSpectrum = "german_high",
    method: str = "frequency",
) -> str:
    """Text table of W_z per position with its rating label (the ``fmu-carbody ride`` output)."""
    x = np.atleast_1d(np.asarray(positions, dtype=float))
    wz = sperling(params, speed_kmh, x, track, method)
    name = get_spectrum(track).name
    lines = [
        f"Sperling index W_z, {float(speed_kmh):g} km/h, track {name}, method {method} "
        "(RMS method: W_z = 4.42 a_w^0.3)",
        f"{'x (m)':>8} {'W_z':>7}  rating",
        "-" * 72,
    ]
    lines += [f"{xi:>8g} {w:>7.3f}  {rating(w)}" for xi, w in zip(x, wz, strict=True)]
    return "\n".join(lines)


# ---------------------------------------------------------------------------- EN 12299
@dataclass(frozen=True)
class BlockStatistics:
    """Distribution of the T-block mean square of the weighted acceleration, per position.

    For a zero-mean stationary Gaussian a(t) with autocorrelation R(τ) the block mean square
    M_T = (1/T) ∫_0^T a² dt is a weighted sum Σ μ_i χ²₁ of independent chi-squares, μ_i the
    eigenvalues of the covariance operator on [0, T] (docs/design.md §4.8). Its cumulants are
    κ_r = 2^(r−1) (r − 1)! Σ μ_i^r; in particular

        E[M_T] = σ² = R(0),     Var[M_T] = (2/T) ∫_{−T}^{T} (1 − |τ|/T) R(τ)² dτ.

    A gamma law fitted to the first three cumulants (Pearson type III: shape k = 4/γ², scale
    θ = √(Var/k), shift c = σ² − kθ, γ the skewness) stands for the distribution. The
    two-moment gamma law (c = 0) puts the 95 % point of √M_T about 1 % low for the default
    vehicle (its skewness is 2/√k, below the true one); the three-cumulant law is within
    0.3 % of a Monte Carlo of Σ μ_i χ²₁.

    Attributes
    ----------
    block_s : float
        T [s].
    mean_square : ndarray
        σ² [(m/s²)²] per position.
    variance : ndarray
        ``Var[M_T]`` [(m/s²)⁴] per position.
    third_cumulant : ndarray
        κ₃[M_T] = 8 Σ μ_i³ [(m/s²)⁶] per position.
    """

    block_s: float
    mean_square: NDArray[np.float64]
    variance: NDArray[np.float64]
    third_cumulant: NDArray[np.float64]

    @property
    def skewness(self) -> NDArray[np.float64]:
        """γ = κ₃/Var^(3/2) of M_T."""
        return self.third_cumulant / self.variance**1.5

    @property
    def shape(self) -> NDArray[np.float64]:
        """Pearson III shape k = 4/γ²."""
        return 4.0 / self.skewness**2

    @property
    def scale(self) -> NDArray[np.float64]:
        """Pearson III scale θ = √(Var/k) [(m/s²)²]."""
        return np.sqrt(self.variance / self.shape)

    @property
    def shift(self) -> NDArray[np.float64]:
        """Pearson III shift c = σ² − kθ [(m/s²)²] (M_T = c + Gamma(k, θ))."""
        return self.mean_square - self.shape * self.scale

    def _rms_ppf(self, u, i: int):
        from scipy.stats import gamma

        ms = self.shift[i] + gamma.ppf(u, self.shape[i], scale=self.scale[i])
        return np.sqrt(np.maximum(ms, 0.0))

    def rms_quantile(self, probability: float) -> NDArray[np.float64]:
        """The ``probability`` quantile of the block RMS √M_T [m/s²] under the fitted law."""
        return np.array([self._rms_ppf(probability, i) for i in range(self.mean_square.size)])

    def expected_sample_percentile(self, q: float, n_blocks: int) -> NDArray[np.float64]:
        """E[q-th sample percentile of n block RMS values], in m/s².

        The sample percentile interpolates linearly between order statistics at position
        h = (n − 1) q/100 (:func:`fmu_carbody.analysis.comfort.percentile`); E[X_(r)] =
        ∫_0^1 F⁻¹(u) β(u; r, n − r + 1) du with F the fitted law of √M_T, the blocks taken as
        independent (adjacent 5 s mean squares correlate by about 0.1 for the default vehicle,
        which lowers the expectation by at most 0.1 %, measured). For EN 12299's 60 blocks the
        95th sample percentile sits near the 93.5 % quantile, about 1 % below the population
        value (docs/design.md §4.8).
        """
        n = int(n_blocks)
        if n < 2:
            raise ValueError(f"n_blocks = {n_blocks!r}: need at least 2 blocks")
        h = (n - 1) * float(q) / 100.0
        j = min(math.floor(h), n - 2)
        g = h - j
        return np.array(
            [
                (1.0 - g) * self._order_statistic(j + 1, n, i)
                + g * self._order_statistic(j + 2, n, i)
                for i in range(self.mean_square.size)
            ]
        )

    def order_statistic_moments(self, rank: int, n_blocks: int) -> tuple:
        """(E[X_(r)], SD[X_(r)]) [m/s²] of the ``rank``-th smallest of n block RMS values,
        per position (independent blocks; the scatter of a sample percentile)."""
        m1 = np.array(
            [self._order_statistic(rank, n_blocks, i) for i in range(self.mean_square.size)]
        )
        m2 = np.array(
            [
                self._order_statistic(rank, n_blocks, i, power=2)
                for i in range(self.mean_square.size)
            ]
        )
        return m1, np.sqrt(np.maximum(m2 - m1**2, 0.0))

    def _order_statistic(self, r: int, n: int, i: int, power: int = 1) -> float:
        from scipy import integrate
        from scipy.stats import beta

        def f(u: float) -> float:
            return float(self._rms_ppf(u, i)) ** power * beta.pdf(u, r, n - r + 1)

        # The Beta density of rank r/n concentrates near u = r/(n + 1): split there.
        c = r / (n + 1.0)
        val = 0.0
        for lo, hi in ((0.0, c), (c, 1.0)):
            val += integrate.quad(f, lo, hi, limit=200, epsabs=0.0, epsrel=1e-10)[0]
        return val


#: Highest frequency of the weighted spectrum used for R(τ) [Hz] (above it S_w < 1e-12 of
#: its peak for the vehicle and weightings here: the weightings roll off from 100 Hz).
_R_F_MAX = 256.0
#: Step of the block covariance matrix whose eigenvalues give the cumulants of M_T [s]:
#: 200 Hz sampling of a weighted acceleration whose spectrum is negligible above 60 Hz.
_COV_STEP_S = 5e-3


def _autocorrelation(
    weighted_psd: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    sigma: float,
    tau_max: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """R(τ) [(m/s²)²] on 0 ≤ τ ≤ tau_max per position, from the one-sided weighted PSD
    ``weighted_psd(f)`` (shape (n_freq, n_pos)) of a system whose slowest decay rate is
    ``sigma`` = min |Re λ| [1/s].

    R(τ) = ∫_0^∞ S_w(f) cos(2πfτ) df by the trapezoid rule on a uniform grid (one inverse real
    FFT): spacing df ≤ 1/10 of the narrowest resonance half-width σ/2π, ≤ 5 mHz and
    ≤ 1/(4 tau_max), to f_max = 256 Hz; τ step 1/(2 f_max) ≈ 2 ms. Sampling in frequency makes
    R periodic with period 1/df ≥ 200 s, where the true R has decayed as e^{−σ/df}, σ ≥ 0.3 /s
    for any damped vehicle: no aliasing.
    """
    df = min(5e-3, sigma / (2 * np.pi) / 10.0, 0.25 / tau_max)
    n_half = math.ceil(_R_F_MAX / df)
    f = np.arange(n_half + 1) * df
    S = np.concatenate(
        [weighted_psd(f[sl]) for sl in np.array_split(np.arange(f.size), max(1, f.size // 20_000))]
    )
    n = 2 * n_half
    R = np.fft.irfft(S, n=n, axis=0) * (n / 2.0) * df  # trapezoid: S_0/2 + Σ S_k cos + S_K/2
    tau = np.arange(n) / (n * df)
    keep = tau <= tau_max * (1 + 1e-12) + 1.0 / (n * df)
    return tau[keep], R[keep]


def block_statistics(
    weighted_psd: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    mean_square: ArrayLike,
    sigma: float,
    block_s: float = EN12299_BLOCK_S,
) -> BlockStatistics:
    """Cumulants of the ``block_s`` mean square of a stationary Gaussian weighted acceleration
    from its one-sided PSD ``weighted_psd(f)`` [(m/s²)²/Hz] (shape (n_freq, n_pos), 0 at
    f = 0), its mean square σ² per position and the slowest decay rate ``sigma`` [1/s] of the
    system behind it (docs/design.md §4.8).

    Var[M_T] and κ₃[M_T] from the eigenvalues μ_i of the covariance matrix R(|t_i − t_j|)/N of
    the block sampled at 5 ms (N = T/5 ms points; R from :func:`_autocorrelation`):
    Var = 2 Σ μ², κ₃ = 8 Σ μ³, the Riemann sums of (2/T) ∫∫ R² and (8/T³) ∫∫∫ R R R. For
    blocks longer than 60 s only the variance is computed,
    Var = (4/T) ∫_0^{60 s} (1 − τ/T) R² dτ, and κ₃ is NaN.
    """
    import scipy.linalg

    T = float(block_s)
    if not (math.isfinite(T) and T > 0.0):
        raise ValueError(f"block_s = {block_s!r}: must be positive and finite (s)")
    ms = np.atleast_1d(np.asarray(mean_square, dtype=float))
    tau, R = _autocorrelation(weighted_psd, sigma, min(T, 60.0))
    npos = ms.size
    var, k3 = np.empty(npos), np.full(npos, np.nan)
    if T > 60.0:
        tri = np.clip(1.0 - tau / T, 0.0, None)[:, None] * R**2
        var[:] = 4.0 / T * np.trapezoid(tri, tau, axis=0)
    else:
        step = max(1, round(_COV_STEP_S / (tau[1] - tau[0])))
        N = max(round(T / (step * (tau[1] - tau[0]))), 2)
        for i in range(npos):
            mu = scipy.linalg.eigvalsh(scipy.linalg.toeplitz(R[::step, i][:N])) / N
            var[i] = 2.0 * np.sum(mu**2)
            k3[i] = 8.0 * np.sum(mu**3)
    return BlockStatistics(block_s=T, mean_square=ms, variance=var, third_cumulant=k3)


def block_rms_statistics(
    params: VehicleParameters | None,
    speed_kmh: float,
    positions: ArrayLike,
    track: str | TrackSpectrum = "german_high",
    *,
    weighting: str | Weighting = "Wb_en12299",
    block_s: float = EN12299_BLOCK_S,
    method: str = "frequency",
) -> BlockStatistics:
    """Cumulants of the ``block_s`` mean square of the weighted carbody acceleration
    (:func:`block_statistics` of this vehicle's weighted PSD).

    σ² = a_w² by ``method`` (:func:`weighted_acceleration_rms`).

    Parameters
    ----------
    params, speed_kmh, positions, track, method
        As :func:`sperling`.
    weighting : str or Weighting
        EN 12299's Wb by default.
    block_s : float
        T [s]; 5 s for EN 12299.
    """
    _check_method(method)
    T = float(block_s)
    if not (math.isfinite(T) and T > 0.0):
        raise ValueError(f"block_s = {block_s!r}: must be positive and finite (s)")
    w = get_weighting(weighting)
    prob = _Problem(params, speed_kmh, positions, track)
    a_w = weighted_acceleration_rms(params, speed_kmh, prob.x, prob.spectrum, method, weighting=w)
    sigma = float(np.abs(np.linalg.eigvals(prob.vehicle.A).real).min())  # narrowest: σ/2π Hz
    return block_statistics(lambda f: prob.weighted_psd(f, w), a_w**2, sigma, T)


def mean_comfort(
    params: VehicleParameters | None,
    speed_kmh: float,
    positions: ArrayLike,
    track: str | TrackSpectrum = "german_high",
    *,
    blocks_per_section: int | None = round(EN12299_SECTION_S / EN12299_BLOCK_S),
    method: str = "frequency",
) -> NDArray[np.float64]:
    """EN 12299 mean comfort N_MV,z = 6 a_ZP95^Wb, estimated from the spectrum, per position.

    a_ZP95 is the 95th percentile of the 5 s block RMS of the Wb-weighted vertical acceleration
    (:func:`block_rms_statistics`, gamma law). With ``blocks_per_section`` = 60 (default) it is
    the expected 95th sample percentile of one 5 min section, the quantity EN 12299's standard
    method reports (:meth:`BlockStatistics.expected_sample_percentile`); with None the
    population 95 % quantile. Vertical-only form: the model has no lateral motion.

    Returns
    -------
    ndarray, shape (n_pos,)
        N_MV [-].
    """
    stats = block_rms_statistics(params, speed_kmh, positions, track, method=method)
    if blocks_per_section is None:
        p95 = stats.rms_quantile(0.95)
    else:
        p95 = stats.expected_sample_percentile(95.0, blocks_per_section)
    return 6.0 * p95


def comfort_table(
    params: VehicleParameters | None,
    speed_kmh: float,
    positions: ArrayLike,
    track: str | TrackSpectrum = "german_high",
    method: str = "frequency",
    standard: str = "all",
) -> str:
    """Text table of the analytic comfort indices per position with their labels (the
    ``fmu-carbody ride --standard`` output): Sperling W_z, ISO 2631 a_w (Wb, Wk) and EN 12299
    N_MV,z (expected 5 min value)."""
    if standard not in ("sperling", "iso2631", "en12299", "all"):
        raise ValueError(
            f"standard = {standard!r}: choose 'sperling', 'iso2631', 'en12299' or 'all'"
        )
    x = np.atleast_1d(np.asarray(positions, dtype=float))
    name = get_spectrum(track).name
    blocks = []
    if standard in ("sperling", "all"):
        blocks.append(sperling_table(params, speed_kmh, x, track, method))
    if standard in ("iso2631", "all"):
        wb = weighted_acceleration_rms(params, speed_kmh, x, track, method, weighting="Wb")
        wk = weighted_acceleration_rms(params, speed_kmh, x, track, method, weighting="Wk")
        lines = [
            f"ISO 2631 weighted RMS a_w, {float(speed_kmh):g} km/h, track {name}, method {method}"
            " (Wb: ISO 2631-4 rail; Wk: ISO 2631-1)",
            f"{'x (m)':>8} {'a_w Wb':>9} {'a_w Wk':>9}  label (Wb, ISO 2631-1 Annex C)",
            "-" * 72,
        ]
        lines += [
            f"{xi:>8g} {b:>9.4f} {k:>9.4f}  {iso2631_label(b)}"
            for xi, b, k in zip(x, wb, wk, strict=True)
        ]
        blocks.append("\n".join(lines))
    if standard in ("en12299", "all"):
        nmv = mean_comfort(params, speed_kmh, x, track, method=method)
        lines = [
            f"EN 12299 mean comfort N_MV (vertical, 5 min sections of 5 s blocks, estimated from "
            f"the spectrum), {float(speed_kmh):g} km/h, track {name}",
            f"{'x (m)':>8} {'N_MV':>7} {'a_ZP95':>9}  label",
            "-" * 72,
        ]
        lines += [
            f"{xi:>8g} {n:>7.3f} {n / 6:>9.4f}  {en12299_label(n)}"
            for xi, n in zip(x, nmv, strict=True)
        ]
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks)
