"""Batched frequency method: many vehicles and speeds in one vectorised pass (docs/design.md §8.1).

The per-call frequency method (:func:`fmu_carbody.analysis.ride.sperling`) evaluates, for one
vehicle at one speed,

    a_w² = Σ_k w_k G(f_k)² |H(f_k)|² S_f(f_k),    H(f) = C (j2πf − A)⁻¹ B u(f),

with u(f) = [e_j, j2πf e_j] and e_j = exp(−j2πf τ_j) the exact wheelbase delays, on the
Gauss grid (f_k, w_k) of :func:`~fmu_carbody.analysis.ride.quadrature_grid` built from that
vehicle's poles, that speed and that spectrum's kinks to the error budget of docs/design.md
§5.1. Here N such problems are evaluated at once:

* the vehicles' matrices are assembled as one :class:`~fmu_carbody.model.vehicle.VehicleStack`
  (each distinct vehicle once, however many speeds or tracks it is paired with);
* one stacked eigendecomposition A = V Λ V⁻¹ per vehicle gives the modal form
  H = (C V) diag(1/(jω − λ)) (V⁻¹ B), as :meth:`StateSpace.frequency_response` uses;
* every problem keeps **its own** grid (the same nodes as the per-call method):
  :func:`quadrature_grids` builds them all together and pads them to one length with zero
  weights, so the evaluation is a stacked product over
  problems × frequencies × modes, done a few problems at a time to stay in cache.

The result equals the per-call method to rounding (≤ 1e-12 relative, tests/test_batch.py);
only the order of floating-point sums differs. A vehicle whose eigenvector basis is
near-defective (condition number ≥ 1e8, where the per-call method switches to linear solves)
is evaluated by the per-call method.

The frequency weighting is a parameter: any object with ``gain(freq_hz) -> |W(f)|`` (default
the Sperling B(f), :data:`SPERLING`); several weightings share one evaluation of |H|².
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray
from threadpoolctl import threadpool_limits

from ..model.linear import MODAL_COND_LIMIT, StateSpace
from ..model.parameters import VehicleParameters, check_speed_kmh
from ..model.vehicle import N_WHEELSETS, VehicleStack
from ..track import TrackSpectrum, get_spectrum
from .comfort import sperling_from_rms
from .weightings import weighting as get_weighting

__all__ = [
    "SPERLING",
    "Weighting",
    "quadrature_grids",
    "sperling",
    "track_response",
    "weighted_variances",
]

#: A track spectrum for every problem, or one per problem.
Tracks = str | TrackSpectrum | Sequence[str | TrackSpectrum]

#: Problems evaluated together in one stacked product: arrays of ~8 × 1200 × 16 complex
#: values (≈ 2.5 MB) stay in cache; larger chunks are slower, smaller ones pay overhead.
_CHUNK = 8


@runtime_checkable
class Weighting(Protocol):
    """A frequency weighting of acceleration: ``gain(freq_hz)`` is |W(j2πf)| [-]."""

    name: str

    def gain(self, freq_hz: ArrayLike) -> NDArray[np.float64]: ...


#: The default weighting: Sperling's B(f) (docs/design.md §4.1); any weighting of
#: :func:`fmu_carbody.analysis.weightings.weighting` (ISO 2631 Wb, Wk, EN 12299 Wb, …) fits the
#: protocol.
SPERLING = get_weighting("sperling_z")


# ---------------------------------------------------------------------------- inputs
def _check_inputs(params, speed_kmh, track):
    """Validated lists: vehicles, speeds [km/h] and spectra, one of each per problem."""
    if isinstance(params, VehicleParameters) or params is None:
        raise TypeError("params: need a sequence of VehicleParameters (or None), one per problem")
    vehicles = [VehicleParameters() if p is None else p for p in params]
    count = len(vehicles)
    if count == 0:
        raise ValueError("params: need at least one problem")
    for i, p in enumerate(vehicles):
        if not isinstance(p, VehicleParameters):
            raise TypeError(
                f"params[{i}] must be a VehicleParameters instance, got {type(p).__name__}"
            )
    speeds = np.asarray(speed_kmh, dtype=object)
    if speeds.ndim > 1 or (speeds.ndim == 1 and speeds.size != count):
        raise ValueError(f"speed_kmh: {speeds.size} speeds for {count} problems")
    speeds = np.broadcast_to(speeds, (count,))
    checked = np.empty(count)
    for i, v in enumerate(speeds):
        try:
            check_speed_kmh(v)
        except ValueError as exc:
            raise ValueError(f"speed_kmh[{i}]: {exc}") from None
        checked[i] = float(v)
    if isinstance(track, (str, TrackSpectrum)):
        spectra = [get_spectrum(track)] * count
    else:
        tracks = list(track)
        if len(tracks) != count:
            raise ValueError(f"track: {len(tracks)} spectra for {count} problems")
        cache: dict = {}
        spectra = []
        for t in tracks:
            key = t if isinstance(t, str) else id(t)
            if key not in cache:
                cache[key] = get_spectrum(t)
            spectra.append(cache[key])
    return vehicles, checked, spectra


def _check_weightings(weightings) -> tuple[Weighting, ...]:
    if isinstance(weightings, Weighting):
        weightings = (weightings,)
    out = tuple(weightings)
    if not out:
        raise ValueError("weightings: need at least one weighting")
    for w in out:
        if not isinstance(w, Weighting):
            raise TypeError(f"weighting {w!r}: needs a name and a gain(freq_hz) method")
    return out


# ---------------------------------------------------------------------------- kernels
def track_response(
    system: StateSpace, freq_hz: NDArray[np.float64], delays: NDArray[np.float64]
) -> NDArray[np.complex128]:
    """Carbody response per unit track amplitude at wheelset 1, exact delays.

    The track enters as u = [e(ω), jω e(ω), 0, 0] with e_j(ω) = exp(−jωτ_j) (wheelset j sees
    wheelset 1's input τ_j later) and ż_w = jω z_w (docs/design.md §5).

    Parameters
    ----------
    system : StateSpace
        The vehicle's state space: inputs the wheelset displacements [m] and velocities
        [m/s], outputs p carbody accelerations [m/s²].
    freq_hz : ndarray, shape (k,)
        Frequencies [Hz].
    delays : ndarray, shape (4,)
        τ_j, the delay of wheelset j behind wheelset 1 [s] (τ_1 = 0).

    Returns
    -------
    ndarray, shape (k, p), complex
        The outputs per metre of track irregularity [m/s² per m].
    """
    jw = 2j * np.pi * freq_hz[:, None]
    e = np.exp(-jw * delays[None, :])
    U = np.zeros((freq_hz.size, system.n_inputs), complex)
    U[:, :N_WHEELSETS] = e
    U[:, N_WHEELSETS : 2 * N_WHEELSETS] = jw * e
    return system.frequency_response(freq_hz, U)


# ---------------------------------------------------------------------------- quadrature grid
# The error budget of the a_w² quadrature (docs/design.md §5.1): each constant is one line of it.
_F_LO = 0.02  # Hz: [0, f_lo] is one 8-point panel (the integrand ∝ f⁶ there)
_F_HI_MIN = 100.0  # Hz: lowest f_hi; above it ≤ 2e-6 of a_w² in the hardest test case
#: Hz: highest f_hi. Every weighting falls above 100 Hz (ISO band limit ∝ f⁻², Sperling ∝
#: f⁻¹), so modes above it sit in the mapped tail; walking to 3 f_d of a 450 Hz FE mode cost
#: 6× the nodes (the delay oscillation) for < 4e-8 of a_w² (docs/design.md §5.1).
_F_HI_MAX = 200.0
_TAIL_PANELS = 2  # 8-point panels on u ∈ (0, 1] for the mapped tail f = f_hi/u
#: Every panel [a, b] keeps the Bernstein ellipse E_ρ (foci a, b) free of the integrand's
#: singularities: the 8-point rule's error is then ≲ ρ^−16 ≈ 2e-8 of the panel's integral.
_RHO = 3.0
_ELLIPSE = (_RHO + 1.0 / _RHO) / 2.0  # (|s − a| + |s − b|)/(b − a) on the boundary of E_ρ
#: b/a ≤ 2 keeps ρ ≥ 3 for singularities at the origin (ρ = 5.8), on the imaginary axis and at
#: poles of half-width ≥ 0.6 f_d (Q ≤ 0.97): the weightings' and spectra's poles and the
#: heavily damped vehicle modes. Lighter vehicle poles are checked one by one.
_MAX_RATIO = 2.0
_LIGHT = 0.6
#: A panel is at least 1e-5 of its left edge wide (binding only at a pole of half-width
#: ≲ 1e-5 f_d, essentially undamped, whose peak the walk would otherwise approach forever).
_MIN_WIDTH = 1e-5
#: Gauss–Legendre orders and the longest panel each may cover, in periods 1/τ_max of the
#: fastest delay oscillation, with an error ≤ 1e-10 of ∫|e^{j2πfτ_max}| df on the panel.
_RULES = ((8, 1.00), (12, 2.40), (16, 4.06), (24, 7.80), (32, 11.86))
_ORDERS = np.array([o for o, _ in _RULES])
_PERIODS = np.array([p for _, p in _RULES])
_GL = [np.polynomial.legendre.leggauss(int(o)) for o in _ORDERS]
_GL_X = np.concatenate([x for x, _ in _GL])
_GL_W = np.concatenate([w for _, w in _GL])
_GL_OFFSET = np.concatenate([[0], np.cumsum(_ORDERS)[:-1]])


def _gauss8(edges: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
    """8-point Gauss–Legendre nodes and weights on the panels between sorted ``edges``."""
    x, w = _GL[0]
    mid, half = (edges[:-1] + edges[1:]) / 2, (edges[1:] - edges[:-1]) / 2
    return (mid[:, None] + half[:, None] * x).ravel(), (half[:, None] * w).ravel()


def quadrature_grids(
    poles: NDArray[np.complex128],
    tau_max_s: NDArray[np.float64],
    kinks_hz: NDArray[np.float64] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The grids of :func:`~fmu_carbody.analysis.ride.quadrature_grid` for N problems at once,
    padded to one length.

    Parameters
    ----------
    poles : ndarray of complex, shape (N, n)
        Vehicle poles λ [rad/s] of each problem (eigenvalues of A).
    tau_max_s : ndarray, shape (N,)
        Longest wheelset delay τ_max [s] of each problem (its speed).
    kinks_hz : ndarray, shape (N, m), optional
        Frequencies [Hz] where each problem's track spectrum is not smooth
        (:meth:`~fmu_carbody.track.TrackSpectrum.kink_frequencies_hz`), NaN-padded.

    Returns
    -------
    freq_hz, weights : ndarray, shape (N, K)
        Problem i's nodes and weights, exactly those of ``quadrature_grid`` and in the same
        order, in its row; a row with fewer nodes than the longest is padded at its end with
        f = 0 and weight 0, which adds nothing to any a_w² sum, so that a batched
        evaluation can give every problem its own grid.

    Notes
    -----
    Every step works on all rows at once and no row's result depends on another's.

    1. *Light poles*: s = f_d + j hw [Hz] of every λ with Im λ > 0 and hw < 0.6 f_d.
    2. *Edges*: a greedy walk from f_lo to f_hi. From an edge a the next is the farthest b for
       which [a, b] keeps E_ρ free of every light pole — (|s − a| + |s − b|)/(b − a) ≥ k,
       k = (ρ + 1/ρ)/2, which is b − a ≤ 2 (k |s − a| − Re(s − a))/(k² − 1) — with b ≤ 2a
       and no kink or f_hi passed.
    3. *Rules*: each panel gets the cheapest rule of :data:`_RULES` (on equal sub-panels)
       that covers its (b − a) τ_max periods of the delay oscillation.
    4. *Layout*: [0, f_lo] panel, the mapped tail, the panels in order, zero padding.
    """
    poles = np.asarray(poles, dtype=complex)
    tau = np.asarray(tau_max_s, dtype=float)
    count = poles.shape[0]
    fd = np.abs(poles.imag) / (2 * np.pi)
    f_hi = np.clip(3.0 * fd.max(axis=1, initial=0.0), _F_HI_MIN, _F_HI_MAX)
    f0, hw2 = _light_poles(poles)
    edges = _walk_edges(f0, hw2, _kinks(kinks_hz, count, f_hi), f_hi)
    return _layout(count, f_hi, *_panel_nodes(edges, tau))


def _light_poles(poles: NDArray[np.complex128]) -> tuple[NDArray, NDArray]:
    """Step 1: f_d [Hz] and hw² [Hz²] of each row's light poles s = f_d + j hw (Im λ > 0,
    hw < 0.6 f_d), NaN where a row has fewer."""
    f0, hw = poles.imag / (2 * np.pi), -poles.real / (2 * np.pi)
    light = (poles.imag > 0) & (hw < _LIGHT * f0)
    order = np.argsort(~light, axis=1, kind="stable")[:, : int(light.sum(axis=1).max())]
    keep = np.take_along_axis(light, order, axis=1)
    f0 = np.where(keep, np.take_along_axis(f0, order, axis=1), np.nan)
    hw2 = np.where(keep, np.take_along_axis(hw, order, axis=1) ** 2, np.nan)
    return f0, hw2


def _kinks(kinks_hz, count: int, f_hi: NDArray[np.float64]) -> NDArray[np.float64]:
    """Each row's spectrum kinks [Hz] strictly between f_lo and f_hi (inf where fewer)."""
    kinks = np.full((count, 0), np.inf) if kinks_hz is None else np.asarray(kinks_hz, dtype=float)
    kinks = kinks.reshape(count, -1).copy()
    kinks[~((kinks > _F_LO) & (kinks < f_hi[:, None]))] = np.inf
    return kinks


def _walk_edges(f0, hw2, kinks, f_hi: NDArray[np.float64]) -> NDArray[np.float64]:
    """Step 2, the greedy walk: from each edge a the farthest b allowed (Notes of
    :func:`quadrature_grids`). A finished row stays at f_hi, so every step is the same
    arithmetic on all rows; the edges, shape (N, steps + 1)."""
    c1 = 2.0 * _ELLIPSE / (_ELLIPSE**2 - 1.0)
    c2 = 2.0 / (_ELLIPSE**2 - 1.0)
    a = np.full(f_hi.size, _F_LO)
    edges = [a]
    while (a < f_hi).any():
        x = f0 - a[:, None]
        h = np.sqrt(x * x + hw2)
        h *= c1
        h -= c2 * x  # (2 k |s − a| − 2 Re(s − a))/(k² − 1)
        b = np.fmin.reduce(h, axis=1, initial=np.inf)  # NaN (no pole) ignored
        b = a + np.maximum(b, _MIN_WIDTH * a)
        b = np.minimum(np.minimum(b, _MAX_RATIO * a), f_hi)
        if kinks.shape[1]:
            b = np.minimum(b, np.where(kinks > a[:, None], kinks, np.inf).min(axis=1))
        a = b
        edges.append(a)
    return np.stack(edges, axis=1)


def _panel_nodes(edges: NDArray[np.float64], tau: NDArray[np.float64]):
    """Step 3: the cheapest rule per panel, order o on m equal sub-panels of ≤ P_o periods
    each; every node's row, the centre and half-width of its sub-panel [Hz] and its index
    in the concatenated Gauss–Legendre tables."""
    is_panel = edges[:, 1:] > edges[:, :-1]
    pid = np.nonzero(is_panel)[0]
    a, b = edges[:, :-1][is_panel], edges[:, 1:][is_panel]
    m = np.maximum(1, np.ceil((b - a)[:, None] * tau[pid, None] / _PERIODS)).astype(np.intp)
    rule = np.argmin(m * _ORDERS, axis=1)  # the first minimum: the lowest order on a tie
    m = m[np.arange(rule.size), rule]
    sub_rule = np.repeat(rule, m)
    k = np.arange(sub_rule.size) - np.repeat(np.cumsum(m) - m, m)
    sa, sb, sm = np.repeat(a, m), np.repeat(b, m), np.repeat(m, m)
    lo = sa + (sb - sa) * k / sm
    hi = np.where(k + 1 == sm, sb, sa + (sb - sa) * (k + 1) / sm)
    n_nodes = _ORDERS[sub_rule]
    j = np.arange(n_nodes.sum()) - np.repeat(np.cumsum(n_nodes) - n_nodes, n_nodes)
    table = np.repeat(_GL_OFFSET[sub_rule], n_nodes) + j
    mid, half = np.repeat((lo + hi) / 2, n_nodes), np.repeat((hi - lo) / 2, n_nodes)
    node_pid = np.repeat(np.repeat(pid, m), n_nodes)
    return node_pid, mid, half, table


def _layout(count, f_hi, node_pid, mid, half, table) -> tuple[NDArray, NDArray]:
    """Step 4, the rows: the [0, f_lo] panel, the mapped tail f = f_hi/u, the panels, zero
    padding (so that the columns a group of rows needs are a leading slice)."""
    n0, w0 = _gauss8(np.array([0.0, _F_LO]))
    u, wu = _gauss8(np.linspace(0.0, 1.0, _TAIL_PANELS + 1))
    head = n0.size + u.size
    per_row = np.bincount(node_pid, minlength=count)
    F = np.zeros((count, head + int(per_row.max())))
    W = np.zeros_like(F)
    F[:, : n0.size], W[:, : n0.size] = n0, w0
    F[:, n0.size : head] = f_hi[:, None] / u
    W[:, n0.size : head] = wu * f_hi[:, None] / u**2
    col = head + np.arange(node_pid.size) - np.repeat(np.cumsum(per_row) - per_row, per_row)
    F[node_pid, col] = mid + half * _GL_X[table]
    W[node_pid, col] = half * _GL_W[table]
    return F, W


# ---------------------------------------------------------------------------- evaluation
def weighted_variances(
    params: Sequence[VehicleParameters | None],
    speed_kmh: float | ArrayLike,
    positions: ArrayLike,
    track: Tracks = "german_high",
    weightings: Weighting | Sequence[Weighting] = (SPERLING,),
) -> NDArray[np.float64]:
    """Weighted acceleration variances a_w² [(m/s²)²] of N (vehicle, speed, track) problems.

    a_w² = Σ_k w_k |W(f_k)|² |H(f_k)|² S_f(f_k) on each problem's own grid (module notes).

    Parameters
    ----------
    params : sequence of VehicleParameters or None
        The vehicle of each problem (None: the defaults). Repeated vehicles are assembled and
        decomposed once.
    speed_kmh : float or array_like, shape (N,)
        Running speed V [km/h] of each problem (one value for all).
    positions : array_like
        Carbody positions x [m from the leading end], the same for every problem,
        0 ≤ x ≤ L of every vehicle.
    track : str, TrackSpectrum or sequence of them
        Track spectrum of every problem, or one per problem.
    weightings : Weighting or sequence of Weighting
        Frequency weightings (default the Sperling B(f)).

    Returns
    -------
    ndarray, shape (N, n_weightings, n_positions)
    """
    vehicles, speeds, spectra = _check_inputs(params, speed_kmh, track)
    weights_used = _check_weightings(weightings)
    x = np.atleast_1d(np.asarray(positions, dtype=float))
    if x.ndim != 1 or x.size == 0:
        raise ValueError(f"positions: need a non-empty 1-D sequence (m), got shape {x.shape}")
    out = np.empty((len(vehicles), len(weights_used), x.size))
    with threadpool_limits(1, user_api="blas"):  # small stacked products: threads only cost
        _evaluate_all(vehicles, speeds, spectra, x, weights_used, out)
    return out


def _evaluate_all(vehicles, speeds, spectra, x, weights_used, out) -> None:
    # Distinct vehicles, grouped by their numbers of modes and equipment items (one stack per
    # state dimension).
    index: dict[VehicleParameters, int] = {}
    vehicle_of = np.array([index.setdefault(p, len(index)) for p in vehicles])
    unique = list(index)
    by_modes: dict[tuple[int, int], list[int]] = {}
    for u, p in enumerate(unique):
        by_modes.setdefault((p.n_modes, p.n_equipment), []).append(u)
    for members in by_modes.values():
        stack = VehicleStack([unique[u] for u in members])
        local = np.full(len(unique), -1)
        local[members] = np.arange(len(members))
        problems = np.flatnonzero(np.isin(vehicle_of, members))
        _evaluate_stack(
            stack, local[vehicle_of[problems]], problems, speeds, spectra, x, weights_used, out
        )


def _evaluate_stack(stack, vidx, problems, speeds, spectra, x, weightings, out) -> None:
    """Fill ``out[problems]`` for problems whose vehicles are ``stack[vidx]``."""
    C_acc, D_acc = stack.carbody_acceleration(x)
    lam, V = np.linalg.eig(stack.A)
    # The per-call method's choice (StateSpace.frequency_response): modal unless
    # cond₂(V) ≥ 1e8. cond₂ ≤ ‖V‖_F ‖V⁻¹‖_F ≤ n cond₂, so the exact cond is needed only
    # between the two bounds.
    Vinv = np.linalg.inv(V)
    est = np.linalg.norm(V, axis=(1, 2)) * np.linalg.norm(Vinv, axis=(1, 2))
    modal = est < MODAL_COND_LIMIT
    unsure = ~modal & (est < MODAL_COND_LIMIT * V.shape[1])
    if unsure.any():
        modal[unsure] = np.linalg.cond(V[unsure]) < MODAL_COND_LIMIT
    n_track = 8  # u = [z_w1..4, ż_w1..4]; the actuator inputs are zero here
    bt = Vinv @ stack.B[:, :, :n_track]  # (M, n, 8)
    ct = C_acc @ V  # (M, p, n)
    ok = modal[vidx]
    # Near-defective bases: the per-call method's linear solves.
    for i, v in zip(problems[~ok], vidx[~ok], strict=True):
        system = StateSpace(stack.A[v], stack.B[v], C_acc[v], D_acc[v])
        tau_i = np.array(stack.params[v].wheelset_delays(speeds[i]))
        kinks = np.array([spectra[i].kink_frequencies_hz(speeds[i])])
        f, w = (g[0] for g in quadrature_grids(lam[v][None], tau_i[None].max(axis=1), kinks))
        H = track_response(system, f, tau_i)
        S = spectra[i].psd_hz(speeds[i], f)
        for k, weighting in enumerate(weightings):
            g = w * weighting.gain(f) ** 2 * S
            out[i, k] = np.einsum("f,fp->p", g, H.real**2 + H.imag**2)
    problems, vidx = problems[ok], vidx[ok]
    if problems.size == 0:
        return
    # τ_j = (x_j − x_1)/V (VehicleParameters.wheelset_delays), for all problems at once.
    x_w = np.array([p.wheelset_positions for p in stack.params])[vidx]
    tau = (x_w - x_w[:, :1]) / (speeds[problems] / 3.6)[:, None]
    # Each spectrum once for all its problems: kinks [Hz] and S_f per row at its speed.
    groups: dict[int, list[int]] = {}
    for row, i in enumerate(problems):
        groups.setdefault(id(spectra[i]), []).append(row)
    wavenumbers = {
        key: spectra[problems[rows[0]]].kink_wavenumbers() for key, rows in groups.items()
    }
    K = np.full((problems.size, max(map(len, wavenumbers.values()))), np.nan)
    for key, rows in groups.items():
        w = np.array(wavenumbers[key])
        # = TrackSpectrum.kink_frequencies_hz: f = V Ω/2π
        K[rows, : w.size] = (speeds[problems[rows]] / 3.6)[:, None] * w / (2.0 * math.pi)
    F, W = quadrature_grids(lam[vidx], tau.max(axis=1), K)
    # g_k = w_k |W(f_k)|² S_f(f_k) per weighting, in the per-call order of operations; 0 on
    # the padding (f = 0, where a spectrum may be infinite, e.g. FRA's 1/Ω²).
    S = np.empty_like(F)
    pad = W == 0
    for rows in groups.values():
        spectrum = spectra[problems[rows[0]]]
        S[rows] = spectrum.psd_hz_rows(speeds[problems[rows]], np.where(pad[rows], 1.0, F[rows]))
    S[pad] = 0.0
    G = np.stack([W * wt.gain(F) ** 2 * S for wt in weightings], axis=1)  # (P, n_w, K)
    # Chunks of problems with similar grid lengths, sorted once; the padding sits at the end
    # of each row, so a chunk needs only the leading columns of its longest row.
    used = (W != 0).sum(axis=1)
    order = np.argsort(used, kind="stable")
    F, G, used = F[order], G[order], used[order]
    tau, v_sorted, p_sorted = tau[order], vidx[order], problems[order]
    work = _Workspace()
    for start in range(0, order.size, _CHUNK):
        rows = slice(start, start + _CHUNK)
        cols = int(used[rows].max())
        v = v_sorted[rows]
        out[p_sorted[rows]] = _chunk_variances(
            F[rows, :cols], G[rows, :, :cols], tau[rows], lam[v], bt[v], ct[v], work
        )


class _Workspace:
    """Reused work arrays of the chunk products: fresh multi-megabyte temporaries for every
    chunk cost more in page faults than the arithmetic on them."""

    def __init__(self) -> None:
        self._arrays: dict[str, NDArray] = {}

    def get(self, name: str, shape: tuple[int, ...], dtype: type) -> NDArray:
        size = int(np.prod(shape))
        buf = self._arrays.get(name)
        if buf is None or buf.size < size or buf.dtype != dtype:
            buf = self._arrays[name] = np.empty(size, dtype)
        return buf[:size].reshape(shape)


def _chunk_variances(F, G, tau, lam, bt, ct, work: _Workspace) -> NDArray[np.float64]:
    """a_w² (c, n_w, p) of c problems: nodes F (c, K), weights G (c, n_w, K), delays
    tau (c, 4) [s], modal data λ (c, n), V⁻¹B (c, n, 8) and C V (c, p, n).

    The same products as the modal :meth:`StateSpace.frequency_response` (X = (V⁻¹B u)/(jω − λ),
    Y = C V X), stacked, with the frequencies on the last axis (long inner loops). Rewriting
    jω/(jω − λ) as 1 + λ/(jω − λ) would halve the first product but loses digits to
    cancellation (1e-12 off the per-call value for ξ_1 = 0).
    """
    c, K = F.shape
    n, p = ct.shape[2], ct.shape[1]
    jw = work.get("jw", (c, 1, K), complex)
    np.multiply(F[:, None, :], 2j * np.pi, out=jw)
    # u = [e, jω e], e_j = exp(−jωτ_j); τ_4 = τ_2 + τ_3 (2l_w + 2l_b), so e_4 = e_2 e_3.
    U = work.get("U", (c, 8, K), complex)
    U[:, 0] = 1.0  # τ_1 = 0
    for j in (1, 2):
        np.multiply(jw[:, 0], -tau[:, j : j + 1], out=U[:, j])
        np.exp(U[:, j], out=U[:, j])
    np.multiply(U[:, 1], U[:, 2], out=U[:, 3])
    np.multiply(jw, U[:, :4], out=U[:, 4:])
    X = work.get("X", (c, n, K), complex)
    np.matmul(bt, U, out=X)  # modal inputs
    D = work.get("D", (c, n, K), complex)
    np.subtract(jw, lam[:, :, None], out=D)
    np.divide(X, D, out=X)
    Y = work.get("Y", (c, p, K), complex)
    np.matmul(ct, X, out=Y)  # carbody accelerations
    P = work.get("P", (c, p, K), float)
    np.square(Y.real, out=P)
    R = work.get("R", (c, p, K), float)
    np.square(Y.imag, out=R)
    P += R
    return G @ P.transpose(0, 2, 1)


def sperling(
    params: Sequence[VehicleParameters | None],
    speed_kmh: float | ArrayLike,
    positions: ArrayLike,
    track: Tracks = "german_high",
) -> NDArray[np.float64]:
    """Sperling index W_z = 4.42 a_w^0.3 of N problems, shape (N, n_positions).

    Equal to ``[ride.sperling(p, v, positions, t) for p, v, t in ...]`` to ≤ 1e-12 relative
    (frequency method); parameters as :func:`weighted_variances`.
    """
    a_w = np.sqrt(weighted_variances(params, speed_kmh, positions, track, (SPERLING,))[:, 0])
    return np.asarray(sperling_from_rms(a_w), dtype=float)
