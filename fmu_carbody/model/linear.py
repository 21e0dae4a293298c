"""The one linear-system type of the project: continuous-time state space (docs/design.md §1.3).

Every linear block — the vehicle, a track shaping filter, a Padé delay cascade, a comfort
weighting filter, the covariance method's augmented system — is a :class:`StateSpace`, and
every frequency response goes through :meth:`StateSpace.frequency_response`.

    ẋ = A x + B u,    y = C x + D u,    H(s) = C (sI − A)⁻¹ B + D
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["MODAL_COND_LIMIT", "StateSpace"]

#: Eigenvector bases with a condition number above this are treated as defective: the
#: frequency response then uses linear solves instead of the modal form.
MODAL_COND_LIMIT = 1e8


def _matrix(name: str, value: ArrayLike, shape: tuple[int | None, int | None]) -> NDArray:
    a = np.array(value, dtype=float, copy=True)
    if a.ndim != 2:
        raise ValueError(f"{name}: must be a 2-D matrix, got shape {a.shape}")
    for axis, n in enumerate(shape):
        if n is not None and a.shape[axis] != n:
            raise ValueError(f"{name}: shape {a.shape} does not match the system ({shape})")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: entries must be finite")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class StateSpace:
    """Continuous-time linear system ẋ = A x + B u, y = C x + D u.

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix [1/s].
    B : array_like, shape (n, m)
        Input matrix.
    C : array_like, shape (p, n)
        Output matrix.
    D : array_like, shape (p, m), optional
        Feedthrough; zero when omitted.
    state_names, input_names, output_names : tuple of str, optional
        Labels; ``x1 …``, ``u1 …``, ``y1 …`` when omitted.

    Notes
    -----
    The matrices are stored read-only, so a system can be shared safely.

    Examples
    --------
    >>> sys = StateSpace([[-1.0]], [[1.0]], [[1.0]])   # 1/(s + 1)
    >>> abs(sys.frequency_response([0.0])[0, 0, 0])
    1.0
    """

    A: NDArray[np.float64]
    B: NDArray[np.float64]
    C: NDArray[np.float64]
    D: NDArray[np.float64] | None = None
    state_names: tuple[str, ...] = ()
    input_names: tuple[str, ...] = ()
    output_names: tuple[str, ...] = ()
    _modal: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        A = _matrix("A", self.A, (None, None))
        n = A.shape[0]
        if A.shape != (n, n):
            raise ValueError(f"A: must be square, got shape {A.shape}")
        B = _matrix("B", self.B, (n, None))
        C = _matrix("C", self.C, (None, n))
        m, p = B.shape[1], C.shape[0]
        D = _matrix("D", np.zeros((p, m)) if self.D is None else self.D, (p, m))
        names = {
            "state_names": (self.state_names, n, "x"),
            "input_names": (self.input_names, m, "u"),
            "output_names": (self.output_names, p, "y"),
        }
        for attr, value in (("A", A), ("B", B), ("C", C), ("D", D)):
            object.__setattr__(self, attr, value)
        for attr, (given, count, prefix) in names.items():
            labels = tuple(given) if given else tuple(f"{prefix}{i}" for i in range(1, count + 1))
            if len(labels) != count:
                raise ValueError(f"{attr}: {len(labels)} names for {count} {prefix} entries")
            object.__setattr__(self, attr, labels)

    # ------------------------------------------------------------------ shape
    @property
    def n_states(self) -> int:
        """Number of states n."""
        return self.A.shape[0]

    @property
    def n_inputs(self) -> int:
        """Number of inputs m."""
        return self.B.shape[1]

    @property
    def n_outputs(self) -> int:
        """Number of outputs p."""
        return self.C.shape[0]

    def poles(self) -> NDArray[np.complex128]:
        """Eigenvalues of A [rad/s]."""
        return self._eig()[0]

    # ------------------------------------------------------------------ frequency response
    def _eig(self) -> tuple[NDArray, NDArray | None, NDArray | None]:
        """(λ, V, V⁻¹) of A, with V None when the eigenvector basis is near-defective."""
        if "eig" not in self._modal:
            if self.n_states == 0:
                self._modal["eig"] = (np.zeros(0, complex), np.zeros((0, 0)), np.zeros((0, 0)))
            else:
                lam, V = np.linalg.eig(self.A)
                if np.linalg.cond(V) < MODAL_COND_LIMIT:
                    self._modal["eig"] = (lam, V, np.linalg.inv(V))
                else:
                    self._modal["eig"] = (lam, None, None)
        return self._modal["eig"]

    def frequency_response(
        self,
        freq_hz: ArrayLike,
        input_amplitudes: ArrayLike | None = None,
        *,
        method: str = "auto",
    ) -> NDArray[np.complex128]:
        """H(j2πf) = C (j2πf I − A)⁻¹ B + D for every frequency, or its product with given
        input amplitudes.

        Parameters
        ----------
        freq_hz : array_like, shape (k,)
            Frequencies f [Hz] (any real values; 0 gives the static gain).
        input_amplitudes : array_like, shape (k, m), optional
            Complex input amplitudes U(f) per frequency. When given, the output amplitudes
            Y(f) = H(j2πf) U(f) are returned without forming the full H, which is cheaper when
            the inputs are tied together (e.g. the delayed wheelset inputs of a track).
        method : {"auto", "modal", "solve"}
            ``"modal"``: one eigendecomposition A = V Λ V⁻¹ for all frequencies,
            H = (C V) diag(1/(jω − λ)) (V⁻¹ B) + D. ``"solve"``: one batched linear solve per
            frequency. ``"auto"`` uses the modal form unless the eigenvector basis is
            near-defective (condition number ≥ 1e8).

        Returns
        -------
        ndarray of complex
            H with shape (k, p, m), or Y with shape (k, p) when ``input_amplitudes`` is given.
        """
        f = np.atleast_1d(np.asarray(freq_hz, dtype=float))
        if f.ndim != 1 or not np.all(np.isfinite(f)):
            raise ValueError("freq_hz: need a 1-D array of finite frequencies (Hz)")
        if method not in ("auto", "modal", "solve"):
            raise ValueError(f"method = {method!r}: choose 'auto', 'modal' or 'solve'")
        U = None
        if input_amplitudes is not None:
            U = np.asarray(input_amplitudes, dtype=complex)
            if U.shape != (f.size, self.n_inputs):
                raise ValueError(
                    f"input_amplitudes: need shape ({f.size}, {self.n_inputs}), got {U.shape}"
                )
        jw = 2j * np.pi * f
        lam, V, Vinv = self._eig()
        if method == "modal" and V is None:
            raise ValueError("method = 'modal': A has a near-defective eigenvector basis")
        # einsum, not @: threaded BLAS on these skinny products costs more than it saves.
        if self.n_states == 0:
            X = None
        elif method != "solve" and V is not None:
            resolvent = 1.0 / (jw[:, None] - lam[None, :])  # (k, n) in modal coordinates
            if U is None:
                X = np.einsum("fk,km->fkm", resolvent, Vinv @ self.B)
            else:
                X = resolvent * np.einsum("fm,km->fk", U, Vinv @ self.B)
            C = self.C @ V
        else:
            n = self.n_states
            rhs = self.B.astype(complex) if U is None else np.einsum("km,fm->fk", self.B, U)
            M = jw[:, None, None] * np.eye(n) - self.A
            if U is None:
                X = np.linalg.solve(M, np.broadcast_to(rhs, (f.size, n, self.n_inputs)))
            else:
                X = np.linalg.solve(M, rhs[:, :, None])[:, :, 0]
            C = self.C
        if U is None:
            H = np.broadcast_to(self.D.astype(complex), (f.size, *self.D.shape)).copy()
            if X is not None:
                H += np.einsum("pk,fkm->fpm", C, X)
            return H
        Y = (
            np.einsum("fm,pm->fp", U, self.D)
            if np.any(self.D)
            else np.zeros((f.size, self.n_outputs), complex)
        )
        if X is not None:
            Y += np.einsum("fk,pk->fp", X, C)
        return Y

    # ------------------------------------------------------------------ constructors
    @classmethod
    def from_transfer_function(
        cls, numerator: ArrayLike, denominator: ArrayLike, **names: tuple[str, ...]
    ) -> StateSpace:
        """Controllable-canonical realisation of a SISO transfer function.

        Parameters
        ----------
        numerator, denominator : array_like
            Polynomial coefficients in descending powers of s; the denominator's degree must be
            at least the numerator's (a proper system).
        """
        import scipy.signal

        A, B, C, D = scipy.signal.tf2ss(numerator, denominator)
        return cls(A, B, C, D, **names)

    @classmethod
    def second_order_section(
        cls, numerator: ArrayLike, natural_frequency: float, q: float, **names: tuple[str, ...]
    ) -> StateSpace:
        """(b0 s² + b1 s + b2)/(s² + (ω/Q) s + ω²) in a scaled realisation.

        A = [[0, ω], [−ω, −ω/Q]], B = [0, 1]ᵀ, C = [(b2 − b0 ω²)/ω, b1 − b0 ω/Q], D = b0: both
        states have the size of the output, so a cascade of sections stays well conditioned
        where the companion form of the product polynomial (coefficients spanning ω^n) does
        not. C B = 0 whenever b0 = 0 (relative degree ≥ 1 gives D = 0; b0 = b1 = 0 gives
        relative degree 2).

        Parameters
        ----------
        numerator : array_like
            (b0, b1, b2), descending powers of s.
        natural_frequency : float
            ω > 0 [rad/s].
        q : float
            Quality factor Q > 0 (0.5: a double real pole at −ω).
        """
        b0, b1, b2 = (float(v) for v in np.asarray(numerator, dtype=float).reshape(3))
        w, q = float(natural_frequency), float(q)
        if not (np.isfinite(w) and w > 0.0 and np.isfinite(q) and q > 0.0):
            raise ValueError(f"second-order section: need ω > 0 and Q > 0, got {w!r}, {q!r}")
        a1 = w / q
        return cls(
            A=[[0.0, w], [-w, -a1]],
            B=[[0.0], [1.0]],
            C=[[(b2 - b0 * w * w) / w, b1 - b0 * a1]],
            D=[[b0]],
            **names,
        )

    def series(self, other: StateSpace, **names: tuple[str, ...]) -> StateSpace:
        """The series connection u → self → other → y (outputs of self feed other's inputs).

        A = [[A1, 0], [B2 C1, A2]], B = [B1; B2 D1], C = [D2 C1, C2], D = D2 D1.
        """
        if other.n_inputs != self.n_outputs:
            raise ValueError(
                f"series: {other.n_inputs} inputs cannot take {self.n_outputs} outputs"
            )
        n1, n2 = self.n_states, other.n_states
        A = np.block([[self.A, np.zeros((n1, n2))], [other.B @ self.C, other.A]])
        B = np.vstack([self.B, other.B @ self.D])
        C = np.hstack([other.D @ self.C, other.C])
        return StateSpace(A, B, C, other.D @ self.D, **names)

    def with_names(self, **names: tuple[str, ...]) -> StateSpace:
        """The same system with new labels (``state_names=…``, ``input_names=…``, …)."""
        labels = {
            "state_names": self.state_names,
            "input_names": self.input_names,
            "output_names": self.output_names,
            **names,
        }
        return StateSpace(self.A, self.B, self.C, self.D, **labels)
