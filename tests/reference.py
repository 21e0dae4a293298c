"""Independent reference solutions for the step tests (scipy.signal.lsim)."""

import numpy as np
import scipy.signal


def lsim_states(vehicle, t_nodes, z_nodes, F, x0, refine):
    """States at the nodes from scipy.signal.lsim on a grid `refine` times finer.

    By linearity: z by first-order hold (exact for the piecewise-linear track), ż = chord
    slope and F by zero-order hold (exact for inputs constant over each step).
    """
    n = vehicle.A.shape[0]
    dt = np.diff(t_nodes)
    base = dt.min() / refine
    counts = np.rint(dt / base).astype(int)
    assert np.allclose(counts * base, dt, rtol=1e-12)
    t_fine = np.concatenate([[0.0], np.cumsum(np.repeat(np.full(len(dt), base), counts))])
    t_fine = t_nodes[0] + t_fine
    z_fine = np.column_stack([np.interp(t_fine, t_nodes, z_nodes[:, j]) for j in range(4)])
    slope = np.diff(z_nodes, axis=0) / dt[:, None]
    held = np.repeat(np.hstack([slope, F]), counts, axis=0)
    held = np.vstack([held, held[-1]])  # lsim wants a value at the last instant too
    eye = np.eye(n)
    zero = np.zeros((n, 4))
    sys_z = (vehicle.A, vehicle.B[:, :4], eye, zero)
    sys_h = (vehicle.A, vehicle.B[:, 4:], eye, np.zeros((n, 6)))
    _, _, xz = scipy.signal.lsim(sys_z, z_fine, t_fine, X0=x0, interp=True)
    _, _, xh = scipy.signal.lsim(sys_h, held, t_fine, X0=np.zeros(n), interp=False)
    idx = np.concatenate([[0], np.cumsum(counts)])
    return (xz + xh)[idx]
