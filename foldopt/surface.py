"""The folded crease and its two fold surfaces in 3-D.

The folded crease has signed curvature ``kappa = kappa_g / cos(gamma/2)``
and torsion ``tau``; its Frenet frame follows ``T' = kappa n``,
``n' = -kappa T + tau b``, ``b' = -tau n`` [Badger 2019 Sec. 2.2]. Each side's
surface is ``S = F + v d`` with
``d = cos(beta) T + sin(beta) U``, ``U_L = cos(gamma/2) n + sin(gamma/2) b``,
``U_R = -cos(gamma/2) n + sin(gamma/2) b`` [eqs. 1-2].
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.integrate import solve_ivp

Function = Callable[[np.ndarray], np.ndarray]


def fold_crease(
    s: np.ndarray,
    kappa_g: Function,
    tau: Function,
    gamma: Function,
    *,
    origin: np.ndarray | None = None,
    frame: np.ndarray | None = None,
    rtol: float = 1e-11,
) -> tuple[np.ndarray, np.ndarray]:
    """Integrate Frenet-Serret for the folded crease.

    Parameters
    ----------
    s : increasing array, ``s[0]`` is the start.
    kappa_g, tau, gamma : callables of ``s``.
    origin : (3,) start point, default 0.
    frame : (3, 3) rows T, n, b at ``s[0]``; default the identity.

    Returns
    -------
    position : (len(s), 3)
    frame : (len(s), 3, 3), rows T, n, b.
    """
    s = np.asarray(s, dtype=float)
    origin = np.zeros(3) if origin is None else np.asarray(origin, dtype=float)
    frame = np.eye(3) if frame is None else np.asarray(frame, dtype=float)

    def rhs(x, y):
        at = np.array([x])  # one point: the callables' one-point paths
        k = float(kappa_g(at)[0]) / np.cos(0.5 * float(gamma(at)[0]))
        t = float(tau(at)[0])
        T, n, b = y[3:6], y[6:9], y[9:12]
        out = np.empty(12)
        out[:3] = T
        out[3:6] = k * n
        out[6:9] = -k * T + t * b
        out[9:] = -t * n
        return out

    y0 = np.concatenate([origin, frame.ravel()])
    if s.size == 1:
        return origin[None, :], frame[None, :, :]
    sol = solve_ivp(rhs, (s[0], s[-1]), y0, method="DOP853", t_eval=s, rtol=rtol,
                    atol=rtol * 1e-2)
    if not sol.success:
        raise RuntimeError(f"Frenet-Serret integration failed: {sol.message}")
    y = sol.y.T
    return y[:, :3], y[:, 3:].reshape(-1, 3, 3)


def ruling_vectors(
    frame: np.ndarray, beta: np.ndarray, gamma: np.ndarray, sigma: int
) -> np.ndarray:
    """Unit ruling direction ``d = cos(beta) T + sin(beta) U_side`` (n, 3)."""
    T, n, b = frame[:, 0], frame[:, 1], frame[:, 2]
    half = 0.5 * gamma[:, None]
    U = sigma * np.cos(half) * n + np.sin(half) * b
    return np.cos(beta)[:, None] * T + np.sin(beta)[:, None] * U
