"""Assembly of the vertical vehicle model: M, C, K, input matrices and state space.

This module is the single source of the physics (docs/design.md §2.3–2.4). Every consumer — the
frequency-domain and covariance analyses, the FMU slave and the host — uses these matrices.

Generalised coordinates (``n`` bending modes, ``m`` suspended equipment items)::

    y = [z_b, θ_b, q_1 … q_n, z_t1, θ_t1, z_t2, θ_t2, z_e1 … z_em]

Equation of motion (the paper's eq. (17), signs of docs/design.md §2.1)::

    M ÿ + C ẏ + K y = D_w z_w + D_dw ż_w + D_F F

where z_w = [z_w1 … z_w4] is the track irregularity under the wheelsets (leading first) and
F = [F_1, F_2] are actuator forces in parallel with the secondary suspensions.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .beam import mode_shapes
from .carbody import ModalCarbody
from .linear import StateSpace
from .parameters import VehicleParameters

__all__ = ["Mode", "VehicleStack", "VerticalVehicle"]

N_WHEELSETS = 4
N_ACTUATORS = 2
INPUT_NAMES = (
    *(f"z_w{j}" for j in range(1, 5)),
    *(f"dz_w{j}" for j in range(1, 5)),
    "F_1",
    "F_2",
)


@dataclass(frozen=True)
class Mode:
    """One vibration mode of the vehicle.

    Attributes
    ----------
    name : str
        Descriptive name ("carbody bounce", "1st bending", ...).
    frequency_hz : float
        Damped natural frequency Im(λ)/2π [Hz] (0 for an overdamped mode).
    damping_ratio : float
        ζ = −Re(λ)/|λ| [-].
    undamped_frequency_hz : float
        |λ|/2π [Hz].
    """

    name: str
    frequency_hz: float
    damping_ratio: float
    undamped_frequency_hz: float


def _ordinal(i: int) -> str:
    suffix = "th" if 10 <= i % 100 <= 20 else {1: "st", 2: "nd", 3: "rd"}.get(i % 10, "th")
    return f"{i}{suffix}"


def _carbody_rows(params: Sequence[VehicleParameters], x: NDArray) -> NDArray[np.float64]:
    """Displacement maps a_body(x) = [1, x_c − x, φ_1(x), …, φ_n(x), 0, 0, 0, 0, 0 …] of
    carbody points (docs/design.md §2.1, §2.7): ``x`` (N, p) [m] → shape (N, p, d).

    x_c = L/2 and φ_i = Y_i of the uniform beam unless a vehicle has a carbody description.
    """
    p0 = params[0]
    n, d = p0.n_modes, 6 + p0.n_modes + p0.n_equipment
    rows = np.zeros((*x.shape, d))
    rows[..., 0] = 1.0
    if all(p.carbody is None for p in params):
        L = np.array([p.carbody_length for p in params])[:, None]
        rows[..., 1] = L / 2.0 - x
        rows[..., 2 : 2 + n] = np.moveaxis(mode_shapes(x, L, n), 0, -1)
        return rows
    for i, p in enumerate(params):
        cb = p.carbody if p.carbody is not None else ModalCarbody.uniform_beam(p)
        rows[i, :, 1] = cb.centre_of_mass - x[i]
        rows[i, :, 2 : 2 + n] = cb.shape_values(x[i]).T
    return rows


def _modal_masses(p: VehicleParameters) -> tuple[float, ...]:
    """m_i of the flexible modes [kg]: m_b for the uniform beam (docs/design.md §2.2)."""
    return (p.carbody_mass,) * p.n_modes if p.carbody is None else p.carbody.modal_masses


def _checked_stack(params: Sequence[VehicleParameters]) -> tuple[VehicleParameters, ...]:
    """The vehicles of a :class:`VehicleStack`: at least one, all of one size (modes and
    equipment items)."""
    params = tuple(params)
    if not params:
        raise ValueError("params: need at least one vehicle")
    for i, p in enumerate(params):
        if not isinstance(p, VehicleParameters):
            raise TypeError(
                f"params[{i}] must be a VehicleParameters instance, got {type(p).__name__}"
            )
    n, m = params[0].n_modes, params[0].n_equipment
    for i, p in enumerate(params):
        if (p.n_modes, p.n_equipment) != (n, m):
            raise ValueError(
                f"params[{i}] has {p.n_modes} bending modes and {p.n_equipment} equipment "
                f"items, params[0] has {n} and {m}: a stack holds vehicles of one size"
            )
    return params


def _column(params: Sequence[VehicleParameters], name: str) -> NDArray[np.float64]:
    """One field of every vehicle, shape (N,)."""
    return np.array([getattr(p, name) for p in params], dtype=float)


def _outer(v: NDArray) -> NDArray:
    """v vᵀ of every row of v, shape (N, d, d)."""
    return v[:, :, None] * v[:, None, :]


def _rigid_masses(params, modal: NDArray, d: int) -> NDArray[np.float64]:
    """Diagonal of M [kg, kg m²] without the equipment masses (set by :func:`_add_equipment`):
    carbody bounce and pitch, the modal masses, the bogies' bounce and pitch."""
    n = modal.shape[1]
    mt, It = _column(params, "bogie_mass"), _column(params, "bogie_pitch_inertia")
    masses = np.empty((len(params), d))
    masses[:, 0] = _column(params, "carbody_mass")
    masses[:, 1] = _column(params, "carbody_pitch_inertia")
    masses[:, 2 : 2 + n] = modal
    masses[:, 2 + n : 6 + n] = np.stack([mt, It, mt, It], axis=1)
    return masses


def _suspensions(params, d: int) -> tuple[NDArray, ...]:
    """K, C [N/m, N s/m] of the secondary and primary suspensions, and the input matrices
    D_w, D_dw (track) and D_F (actuators) (docs/design.md §2.3–2.4)."""
    count, n = len(params), params[0].n_modes
    K = np.zeros((count, d, d))
    C = np.zeros((count, d, d))
    D_w = np.zeros((count, d, N_WHEELSETS))
    D_dw = np.zeros((count, d, N_WHEELSETS))
    D_F = np.zeros((count, d, N_ACTUATORS))
    positions = np.array([p.bogie_positions for p in params])
    bogies = (positions[:, 0], positions[:, 1])
    # Secondary suspensions and actuators: carbody point above bogie j ↔ bogie j centre.
    ks, cs = _column(params, "secondary_stiffness"), _column(params, "secondary_damping")
    for j, xj in enumerate(bogies):
        rel = _carbody_rows(params, xj[:, None])[:, 0]
        rel[:, 2 + n + 2 * j] -= 1.0  # bogie j centre: z_tj (its lever arm to itself is 0)
        K += ks[:, None, None] * _outer(rel)
        C += cs[:, None, None] * _outer(rel)
        D_F[:, :, j] = rel  # +F_j on the carbody at l_j, −F_j on z_tj (docs/design.md §2.4)
    # Primary suspensions: bogie point above wheelset j ↔ the track under wheelset j.
    kp, cp = _column(params, "primary_stiffness"), _column(params, "primary_damping")
    lw = _column(params, "half_wheelbase")
    wheelsets = (bogies[0] - lw, bogies[0] + lw, bogies[1] - lw, bogies[1] + lw)
    for j, xw in enumerate(wheelsets):
        bogie = 0 if j < 2 else 1
        a = np.zeros((count, d))
        a[:, 2 + n + 2 * bogie] = 1.0  # z_t + (x_t − x) θ_t
        a[:, 3 + n + 2 * bogie] = bogies[bogie] - xw
        K += kp[:, None, None] * _outer(a)
        C += cp[:, None, None] * _outer(a)
        D_w[:, :, j] = kp[:, None] * a
        D_dw[:, :, j] = cp[:, None] * a
    return K, C, D_w, D_dw, D_F


def _add_flexible_modes(K: NDArray, C: NDArray, params, modal: NDArray) -> None:
    """Modal stiffness m_i ω_i² and damping 2 m_i ξ_i ω_i of the flexible modes, added."""
    count, n = modal.shape
    omega = 2.0 * np.pi * np.array([p.bending_frequencies for p in params]).reshape(count, n)
    xi = np.array([p.bending_damping_ratios for p in params]).reshape(count, n)
    idx = np.arange(2, 2 + n)
    K[:, idx, idx] += modal * omega**2
    C[:, idx, idx] += 2.0 * modal * xi * omega


def _add_equipment(K: NDArray, C: NDArray, masses: NDArray, params) -> None:
    """Suspended equipment k: carbody point at x_e ↔ z_ek (docs/design.md §2.9), added to
    K and C, its mass to ``masses``."""
    n, m = params[0].n_modes, params[0].n_equipment
    for k in range(m):
        items = [p.carbody.equipment[k] for p in params]  # type: ignore[union-attr]
        x_e = np.array([[e.position] for e in items])
        rel = _carbody_rows(params, x_e)[:, 0]
        rel[:, 6 + n + k] -= 1.0
        K += np.array([e.stiffness for e in items])[:, None, None] * _outer(rel)
        C += np.array([e.damping for e in items])[:, None, None] * _outer(rel)
        masses[:, 6 + n + k] = [e.mass for e in items]


class VehicleStack:
    """The model matrices of N vehicles with the same number of bending modes, stacked on a
    leading axis: the one assembly of the equations of motion (docs/design.md §2.3).

    :class:`VerticalVehicle` is a stack of one; batched analyses (e.g.
    :mod:`fmu_carbody.analysis.batch`) build many vehicles at once with the same arithmetic.

    Parameters
    ----------
    params : sequence of VehicleParameters
        The vehicles, all with the same ``n_modes``.

    Attributes
    ----------
    masses : ndarray, shape (N, 6 + n)
        Diagonal of M per vehicle [kg, kg m²].
    K, C : ndarray, shape (N, 6 + n, 6 + n)
        Stiffness [N/m] and damping [N s/m] matrices.
    D_w, D_dw : ndarray, shape (N, 6 + n, 4)
        Track displacement and velocity input matrices.
    D_F : ndarray, shape (N, 6 + n, 2)
        Actuator force input matrix.
    A, B : ndarray, shape (N, 2(6 + n), 2(6 + n)) and (N, 2(6 + n), 10)
        State-space matrices of x = [y, ẏ], u = [z_w1..4, ż_w1..4, F_1, F_2].

    Notes
    -----
    Every spring-damper is a connection between two points with displacement maps a and b.
    It adds k (a − b)(a − b)ᵀ to K and c (a − b)(a − b)ᵀ to C (docs/design.md §2.3). A
    primary connection to wheelset j adds k_p a aᵀ to K, c_p a aᵀ to C, k_p a to column j of
    D_w and c_p a to column j of D_dw.
    """

    def __init__(self, params: Sequence[VehicleParameters]) -> None:
        params = _checked_stack(params)
        n, m = params[0].n_modes, params[0].n_equipment
        self.params = params
        self.n_modes = n
        self.n_equipment = m
        self.n_dof = d = 6 + n + m
        modal = np.array([_modal_masses(p) for p in params]).reshape(len(params), n)
        masses = _rigid_masses(params, modal, d)
        K, C, D_w, D_dw, D_F = _suspensions(params, d)
        _add_flexible_modes(K, C, params, modal)
        _add_equipment(K, C, masses, params)
        self.masses = masses
        self.K, self.C, self.D_w, self.D_dw, self.D_F = K, C, D_w, D_dw, D_F
        minv = 1.0 / masses
        # x = [y, ẏ]: ẋ = A x + B u with u = [z_w1..4, ż_w1..4, F_1, F_2].
        count = len(params)
        A = np.zeros((count, 2 * d, 2 * d))
        A[:, :d, d:] = np.eye(d)
        A[:, d:, :d] = -minv[:, :, None] * K
        A[:, d:, d:] = -minv[:, :, None] * C
        B = np.zeros((count, 2 * d, 2 * N_WHEELSETS + N_ACTUATORS))
        B[:, d:] = minv[:, :, None] * np.concatenate([D_w, D_dw, D_F], axis=2)
        self.A, self.B = A, B

    def __len__(self) -> int:
        return len(self.params)

    def carbody_acceleration(
        self, positions: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Output maps (C, D) of the carbody vertical accelerations at ``positions`` [m from the
        leading end, 0 ≤ x ≤ L of every vehicle], shapes (N, p, 2(6 + n)) and (N, p, 10).

        The acceleration of a point with displacement map a is aᵀ ÿ, ÿ the lower half of
        A x + B u (as :meth:`VerticalVehicle.carbody_acceleration`).
        """
        x = np.atleast_1d(np.asarray(positions, dtype=float))
        if x.ndim != 1 or x.size == 0:
            raise ValueError(f"positions: need a non-empty 1-D sequence (m), got shape {x.shape}")
        L = np.array([p.carbody_length for p in self.params])
        for i, length in enumerate(L):
            bad = ~np.isfinite(x) | (x < 0.0) | (x > length)
            if bad.any():
                raise ValueError(
                    f"position x = {float(x[bad][0])!r} m lies outside the carbody of vehicle "
                    f"{i}: positions are metres from the leading end, 0 ≤ x ≤ L = {length} m"
                )
        rows = _carbody_rows(self.params, np.broadcast_to(x, (L.size, x.size)))
        d = self.n_dof
        return rows @ self.A[:, d:], rows @ self.B[:, d:]


class VerticalVehicle:
    """Vertical model of a flexible carbody on two bogies (Zhou et al. 2009).

    Parameters
    ----------
    params : VehicleParameters, optional
        Vehicle data; the reconstructed defaults when omitted.

    Attributes
    ----------
    M, C, K : ndarray, shape (N, N)
        Mass, damping and stiffness matrices of the N = 6 + n generalised coordinates.
    D_w, D_dw : ndarray, shape (N, 4)
        Track displacement and velocity input matrices (eq. 17).
    D_F : ndarray, shape (N, 2)
        Actuator force input matrix (docs/design.md §2.4).
    A, B : ndarray
        State-space matrices of x = [y, ẏ]: A = [[0, I], [−M⁻¹K, −M⁻¹C]],
        B = [[0], [M⁻¹ [D_w D_dw D_F]]].

    Notes
    -----
    Every spring-damper is a connection between two points with displacement maps a and b
    (rows mapping y to a point's vertical displacement). It adds k (a − b)(a − b)ᵀ to K and
    c (a − b)(a − b)ᵀ to C (docs/design.md §2.3). A primary connection to wheelset j adds k_p a aᵀ
    to K, c_p a aᵀ to C, k_p a to column j of D_w and c_p a to column j of D_dw.
    """

    def __init__(self, params: VehicleParameters | None = None) -> None:
        if params is None:
            params = VehicleParameters()
        if not isinstance(params, VehicleParameters):
            raise TypeError(
                f"params must be a VehicleParameters instance, got {type(params).__name__}"
            )
        self.params = params
        p = params
        n = p.n_modes
        self.n_modes = n
        self.n_equipment = p.n_equipment
        self.n_dof = 6 + n + p.n_equipment
        self._bogie_index = (2 + n, 4 + n)  # index of z_t1, z_t2; θ_tj follows each

        self.coordinate_names: tuple[str, ...] = (
            "z_b",
            "theta_b",
            *(f"q_{i}" for i in range(1, n + 1)),
            "z_t1",
            "theta_t1",
            "z_t2",
            "theta_t2",
            *(f"z_e{k}" for k in range(1, p.n_equipment + 1)),
        )
        stack = VehicleStack((params,))
        self.M = np.diag(stack.masses[0])
        self.K = stack.K[0]
        self.C = stack.C[0]
        self.D_w = stack.D_w[0]
        self.D_dw = stack.D_dw[0]
        self.D_F = stack.D_F[0]
        self.A = stack.A[0]
        self.B = stack.B[0]

    # ------------------------------------------------------------------ point maps
    def _check_positions(self, x: ArrayLike) -> NDArray[np.float64]:
        xa = np.atleast_1d(np.asarray(x, dtype=float))
        if xa.ndim != 1:
            raise ValueError(f"positions must be a scalar or a 1-D sequence, got shape {xa.shape}")
        L = self.params.carbody_length
        bad = ~np.isfinite(xa) | (xa < 0.0) | (xa > L)
        if bad.any():
            raise ValueError(
                f"position x = {float(xa[bad][0])!r} m lies outside the carbody: "
                f"positions are metres from the leading end, 0 ≤ x ≤ L = {L} m"
            )
        return xa

    def carbody_point(self, x: ArrayLike) -> NDArray[np.float64]:
        """Displacement map a_body(x) of carbody points, z(x) = a_body(x)ᵀ y.

        a_body(x) = [1, x_c − x, φ_1(x), …, φ_n(x), 0, 0, 0, 0, 0 …] (docs/design.md §2.1,
        §2.7): x_c = L/2 and φ_i = Y_i for the uniform beam.

        Parameters
        ----------
        x : float or array_like
            Positions [m from the leading end].

        Returns
        -------
        ndarray
            Shape (N,) for a scalar x, (len(x), N) for a sequence.
        """
        scalar = np.ndim(x) == 0
        xa = self._check_positions(x)
        rows = _carbody_rows((self.params,), xa[None, :])[0]
        return rows[0] if scalar else rows

    def bogie_point(self, bogie: int, x: float) -> NDArray[np.float64]:
        """Displacement map of the point of bogie ``bogie`` (1 or 2) at x [m]:
        z = z_tj + (x_j − x) θ_tj."""
        if bogie not in (1, 2):
            raise ValueError(f"bogie = {bogie!r}: must be 1 (leading) or 2 (trailing)")
        row = np.zeros(self.n_dof)
        i = self._bogie_index[bogie - 1]
        row[i] = 1.0
        row[i + 1] = self.params.bogie_positions[bogie - 1] - float(x)
        return row

    # ------------------------------------------------------------------ state space
    @property
    def state_names(self) -> tuple[str, ...]:
        """``[y, ẏ]``: coordinates then their rates (prefix ``d``)."""
        return self.coordinate_names + tuple(f"d{c}" for c in self.coordinate_names)

    def acceleration_rows(
        self, rows: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Output maps (C, D) of the accelerations rowsᵀ ÿ of displacement maps ``rows``."""
        rows = np.atleast_2d(rows)
        return rows @ self.A[self.n_dof :], rows @ self.B[self.n_dof :]

    def displacement_rows(
        self, rows: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Output maps (C, D) of the displacements rowsᵀ y."""
        rows = np.atleast_2d(rows)
        zeros = np.zeros((rows.shape[0], self.n_dof))
        return np.hstack([rows, zeros]), np.zeros((rows.shape[0], len(INPUT_NAMES)))

    def velocity_rows(
        self, rows: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Output maps (C, D) of the velocities rowsᵀ ẏ."""
        rows = np.atleast_2d(rows)
        zeros = np.zeros((rows.shape[0], self.n_dof))
        return np.hstack([zeros, rows]), np.zeros((rows.shape[0], len(INPUT_NAMES)))

    def carbody_acceleration(
        self, positions: ArrayLike
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(C, D) of the carbody vertical acceleration at ``positions`` [m]; output in m/s².

        There is no feedthrough from the track (D is zero there) but there is from the
        actuator forces.
        """
        return self.acceleration_rows(self.carbody_point(np.atleast_1d(positions)))

    def bogie_acceleration(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(C, D) of the vertical accelerations of bogie centres 1 and 2 [m/s²]."""
        rows = np.vstack([self.bogie_point(j, self.params.bogie_positions[j - 1]) for j in (1, 2)])
        return self.acceleration_rows(rows)

    def secondary_relative_rows(self) -> NDArray[np.float64]:
        """Rows of the secondary deflections: carbody above bogie j minus bogie centre j [m],
        positive when the suspension extends."""
        return np.vstack(
            [
                self.carbody_point(xj) - self.bogie_point(j + 1, xj)
                for j, xj in enumerate(self.params.bogie_positions)
            ]
        )

    def secondary_deflection(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(C, D) of the two secondary deflections [m], positive in extension."""
        return self.displacement_rows(self.secondary_relative_rows())

    def secondary_velocity(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(C, D) of the two secondary deflection rates [m/s], positive in extension."""
        return self.velocity_rows(self.secondary_relative_rows())

    def primary_deflection(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(C, D) of the four primary deflections [m]: bogie point above wheelset j minus
        z_wj, positive in extension."""
        p = self.params
        rows = np.vstack(
            [self.bogie_point(1 if j < 2 else 2, xw) for j, xw in enumerate(p.wheelset_positions)]
        )
        C, D = self.displacement_rows(rows)
        D[:, :N_WHEELSETS] = -np.eye(N_WHEELSETS)
        return C, D

    def state_space(self, positions: ArrayLike) -> StateSpace:
        """Continuous state space with carbody accelerations at ``positions`` as outputs.

        Parameters
        ----------
        positions : float or array_like
            Carbody floor positions x [m from the leading end], 0 ≤ x ≤ L.

        Returns
        -------
        StateSpace
            States ``[y, ẏ]``, inputs ``[z_w1..z_w4, ż_w1..ż_w4, F_1, F_2]``, outputs the
            carbody vertical accelerations [m/s²] at each position.
        """
        xa = self._check_positions(positions)
        C, D = self.carbody_acceleration(xa)
        return StateSpace(
            A=self.A,
            B=self.B,
            C=C,
            D=D,
            state_names=self.state_names,
            input_names=INPUT_NAMES,
            output_names=tuple(f"acc(x={x:g} m)" for x in xa),
        )

    # ------------------------------------------------------------------ modes
    def modes(self) -> list[Mode]:
        """Damped vibration modes, sorted by frequency, each named by its dominant motion.

        The name comes from the share of kinetic energy ½ m_i |v_i|² of each coordinate in
        the mode's eigenvector. Bogie modes say which bogie moves (", bogie 1") or how the two
        move together (", in phase" / ", anti-phase"); when the two modes of a bogie group
        coincide (equal bogies whose motions do not couple, e.g. bogie pitch), any combination
        is a mode shape, so they are labelled ", bogie 1" and ", bogie 2" in order. Overdamped
        real poles are reported with frequency 0.
        """
        eigval, eigvec = np.linalg.eig(self.A)
        N = self.n_dof
        masses = np.diag(self.M)
        found = []  # (eigenvalue, group name, kinetic energies, displacement shape)
        for k in range(eigval.size):
            lam = eigval[k]
            if lam.imag < 0:
                continue
            energy = masses * np.abs(eigvec[:N, k]) ** 2
            found.append((lam, self._mode_group(energy), energy, eigvec[:N, k]))
        names = [group for _, group, _, _ in found]
        for group in ("bogie bounce", "bogie pitch"):
            members = [i for i, f in enumerate(found) if f[1] == group]
            lams = [found[i][0] for i in members]
            if len(members) == 2 and abs(lams[0] - lams[1]) <= 1e-6 * abs(lams[0]):
                first = max(members, key=lambda i: self._bogie_share(group, found[i][2]))
                for i in members:
                    names[i] = f"{group}, bogie {1 if i == first else 2}"
            else:
                for i in members:
                    names[i] = group + self._bogie_suffix(group, found[i][2], found[i][3])
        result: list[Mode] = []
        for (lam, _, _, _), name in zip(found, names, strict=True):
            mag = abs(lam)
            if abs(lam.imag) <= 1e-9 * max(mag, 1.0):
                name += " (overdamped)"
            result.append(
                Mode(
                    name=name,
                    frequency_hz=float(abs(lam.imag) / (2 * np.pi)),
                    damping_ratio=float(-lam.real / mag) if mag > 0 else 1.0,
                    undamped_frequency_hz=float(mag / (2 * np.pi)),
                )
            )
        # Rounded keys, then the name: coincident modes come out in the same order every run.
        result.sort(
            key=lambda m: (round(m.frequency_hz, 9), round(m.undamped_frequency_hz, 9), m.name)
        )
        return result

    def _mode_group(self, energy: NDArray[np.float64]) -> str:
        n = self.n_modes
        i1, i2 = self._bogie_index
        groups = {
            "carbody bounce": energy[0],
            "carbody pitch": energy[1],
            **{f"{_ordinal(i)} bending": energy[1 + i] for i in range(1, n + 1)},
            "bogie bounce": energy[i1] + energy[i2],
            "bogie pitch": energy[i1 + 1] + energy[i2 + 1],
            **{
                f"equipment {e.name}": energy[6 + n + k]
                for k, e in enumerate(self.params.carbody.equipment if self.n_equipment else ())
            },
        }
        return max(groups, key=groups.__getitem__)

    def _bogie_share(self, group: str, energy: NDArray[np.float64]) -> float:
        """Share of bogie 1 in the kinetic energy of the bounce or pitch coordinates."""
        off = 0 if group == "bogie bounce" else 1
        i1, i2 = self._bogie_index
        e1, e2 = energy[i1 + off], energy[i2 + off]
        return float(e1 / (e1 + e2))

    def _bogie_suffix(
        self, group: str, energy: NDArray[np.float64], shape: NDArray[np.complex128]
    ) -> str:
        share = self._bogie_share(group, energy)
        if share > 0.9:
            return ", bogie 1"
        if share < 0.1:
            return ", bogie 2"
        off = 0 if group == "bogie bounce" else 1
        i1, i2 = self._bogie_index
        same = (shape[i1 + off] * np.conj(shape[i2 + off])).real > 0
        return ", in phase" if same else ", anti-phase"

    def summary(self) -> str:
        """Human-readable model summary: geometry, sizes and the modal table."""
        p = self.params
        l1, l2 = p.bogie_positions
        lines = [
            f"Vertical vehicle model: {self.n_dof} degrees of freedom "
            f"(carbody bounce, pitch, {self.n_modes} bending mode(s); 2 bogies x bounce, pitch), "
            f"{2 * self.n_dof} states",
            f"  carbody length L = {p.carbody_length:g} m, mass m_b = {p.carbody_mass:g} kg, "
            f"pitch inertia I_b = {p.carbody_pitch_inertia:.5g} kg m^2",
            f"  bogie centres l1 = {l1:g} m, l2 = {l2:g} m from the leading end; wheelsets at "
            + ", ".join(f"{x:g}" for x in p.wheelset_positions)
            + " m",
            f"  secondary k_s = {p.secondary_stiffness:g} N/m, c_s = {p.secondary_damping:g} N s/m"
            f" per bogie; primary k_p = {p.primary_stiffness:g} N/m, "
            f"c_p = {p.primary_damping:g} N s/m per axle",
        ]
        bending = zip(p.bending_frequencies, p.bending_damping_ratios, strict=True)
        for i, (f, xi) in enumerate(bending, 1):
            lines.append(f"  bending mode {i}: f = {f:.4g} Hz, xi = {100 * xi:.3g} %")
        if p.carbody is not None:
            cb = p.carbody
            lines.append(
                f"  carbody description {cb.name!r}: centre of mass x_c = "
                f"{cb.centre_of_mass:g} m, modal masses "
                + ", ".join(f"{m:.4g}" for m in cb.modal_masses)
                + " kg"
            )
            for e in cb.equipment:
                lines.append(
                    f"  equipment {e.name!r}: m_e = {e.mass:g} kg at x_e = {e.position:g} m, "
                    f"f_e = {e.frequency_hz:.4g} Hz, zeta_e = {100 * e.damping_ratio:.3g} %"
                )
        lines.append("")
        lines.append(format_mode_table(self.modes()))
        return "\n".join(lines)


def format_mode_table(modes: list[Mode]) -> str:
    """Table of modes like the paper's Table 2."""
    header = f"{'mode':<28} {'damped freq (Hz)':>16} {'damping ratio (%)':>18}"
    lines = [header, "-" * len(header)]
    for m in modes:
        lines.append(f"{m.name:<28} {m.frequency_hz:>16.3f} {100 * m.damping_ratio:>18.1f}")
    return "\n".join(lines)
