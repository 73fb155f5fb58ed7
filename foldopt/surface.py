"""The folded crease and its two fold surfaces in 3-D.

The folded crease has signed curvature ``kappa = kappa_g / cos(gamma/2)``
and torsion ``tau``; its Frenet frame follows ``T' = kappa n``,
``n' = -kappa T + tau b``, ``b' = -tau n`` [Badger 2019 Sec. 2.2], integrated by
the Magnus method of :mod:`foldopt.frenet`. Each side's
surface is ``S = F + v d`` with
``d = cos(beta) T + sin(beta) U``, ``U_L = cos(gamma/2) n + sin(gamma/2) b``,
``U_R = -cos(gamma/2) n + sin(gamma/2) b`` [eqs. 1-2].
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from foldopt import frenet

Function = Callable[[np.ndarray], np.ndarray]


#: the largest turn of the Frenet frame in one step of :func:`fold_crease` (radians).
#: In ``benchmarks/bench_fold.py`` the folded crease then agrees with an adaptive DOP853
#: integration at ``rtol = 1e-13`` to 7e-13 of its length and 4e-12 in the frame: at
#: least 1.5 to 77 times closer than DOP853 at ``rtol = 1e-11`` (at least: where the
#: Magnus error is below the reference's own, the reference's is what is measured;
#: ``docs/dev/performance.md``, "The folded crease by the Magnus method")
MAX_TURN = 0.005
#: points at which the angular speed ``|Omega|`` is taken to set the steps, spread over
#: the intervals of the grid (each one's ends and midpoint at least)
PROBES = 256
#: the most steps of one :func:`fold_crease` (about 70 MB of arrays); past it, near a
#: fold angle of ``pi`` where ``kappa = kappa_g / cos(gamma / 2)`` grows without bound,
#: the steps are made longer instead
MAX_STEPS = 1 << 17
#: the most the frame may turn along the grid (radians; ``|Omega|`` times the length):
#: past it :func:`fold_crease` refuses (the spec allows 2000 for the flat crease)
MAX_TURNING = 1e6


def _kappa(x: np.ndarray, kappa_g: Function, gamma: Function) -> np.ndarray:
    """The folded crease's curvature ``kappa = kappa_g / cos(gamma / 2)`` at ``x``."""
    return np.broadcast_to(kappa_g(x) / np.cos(0.5 * np.asarray(gamma(x))), x.shape)


def _omega(x: np.ndarray, kappa_g: Function, tau: Function, gamma: Function) -> np.ndarray:
    """``Omega = (tau, 0, kappa)`` at ``x``, ``(len(x), 3)``; raises where it is not
    finite (a field not defined there)."""
    out = frenet.omega(np.broadcast_to(tau(x), x.shape), _kappa(x, kappa_g, gamma))
    if not np.all(np.isfinite(out)):
        raise RuntimeError("Frenet-Serret integration failed: the curvature or the torsion "
                           "of the folded crease is not finite on its grid")
    return out


def _start(s: np.ndarray, origin: np.ndarray | None, frame: np.ndarray | None
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The grid, start point (default 0) and start frame rows (default the identity) of
    :func:`fold_crease` and :func:`fold_crease_ode` as float arrays; an empty grid is
    refused."""
    s = np.asarray(s, dtype=float)
    if s.size == 0:
        raise ValueError("fold_crease needs at least one point")
    origin = np.zeros(3) if origin is None else np.asarray(origin, dtype=float)
    frame = np.eye(3) if frame is None else np.asarray(frame, dtype=float)
    return s, origin, frame


def fold_crease(
    s: np.ndarray,
    kappa_g: Function,
    tau: Function,
    gamma: Function,
    *,
    origin: np.ndarray | None = None,
    frame: np.ndarray | None = None,
    max_turn: float = MAX_TURN,
) -> tuple[np.ndarray, np.ndarray]:
    """The folded crease on the grid ``s``: Frenet-Serret by the fourth-order Magnus
    method (:mod:`foldopt.frenet`), all steps at once.

    Each interval of ``s`` is cut into equal steps, as many as keep the frame's turn
    in a step below ``max_turn`` (at the angular speed ``|Omega|``, the largest at
    ``PROBES`` points over the grid; at most ``MAX_STEPS`` steps in all). The fields
    must be smooth: a kink in ``kappa_g`` costs the fourth order there. The position
    follows ``X' = T`` by the corrected trapezoid rule of each step,
    ``h/2 (T_k + T_{k+1}) + h^2/12 (T'_k - T'_{k+1})`` with ``T' = kappa n``
    (Euler-Maclaurin; also ``O(h^4)``). The reference it is tested against is
    :func:`fold_crease_ode`.

    Parameters
    ----------
    s : monotonic array (increasing, or decreasing to integrate backwards), ``s[0]``
        the start.
    kappa_g, tau, gamma : callables of an array of ``s``.
    origin : (3,) start point, default 0.
    frame : (3, 3) rows T, n, b at ``s[0]``; default the identity.

    Returns
    -------
    position : (len(s), 3)
    frame : (len(s), 3, 3), rows T, n, b.
    """
    s, origin, frame = _start(s, origin, frame)
    if s.size == 1:
        return origin[None, :], frame[None, :, :]
    delta = np.diff(s)
    # the angular speed: the largest |Omega| at PROBES points over the grid (both ends
    # of every interval and points between them)
    q = max(2, -(-PROBES // delta.size))
    probe = s[:-1, None] + delta[:, None] * (np.arange(q + 1) / q)
    at_probes = _omega(probe.ravel(), kappa_g, tau, gamma)
    rate = float(np.hypot(at_probes[:, 0], at_probes[:, 2]).max())  # |Omega|, no overflow
    if rate * float(np.abs(delta).sum()) > MAX_TURNING:
        raise RuntimeError(f"Frenet-Serret integration failed: the frame of the folded "
                           f"crease turns too fast to follow (|Omega| up to {rate:.3g} over "
                           f"a length of {float(np.abs(delta).sum()):.3g})")
    m = np.maximum(1.0, np.ceil(np.abs(delta) * rate / max_turn))
    if m.sum() > MAX_STEPS:  # bounded memory near a fold angle of pi: coarser steps
        m = np.maximum(1.0, np.floor(m * (MAX_STEPS / m.sum())))
    m = m.astype(int)
    first = np.cumsum(m) - m  # the first step of each interval
    h = np.repeat(delta / m, m)  # signed step lengths
    start = np.repeat(s[:-1], m) + (np.arange(h.size) - np.repeat(first, m)) * h
    ends = np.concatenate([start, s[-1:]])
    gauss = _omega((start[:, None] + h[:, None] * frenet.GAUSS).ravel(), kappa_g, tau, gamma)
    E = frenet.rotation_exp(frenet.step_vectors(h, gauss[0::2], gauss[1::2]))
    # F_k = F_0 Q_k (columns T, n, b), so the rows are Q_k^T times the start's rows
    rows = np.swapaxes(frenet.prefix_products(E), 1, 2) @ frame
    T = rows[:, 0]
    dT = _kappa(ends, kappa_g, gamma)[:, None] * rows[:, 1]
    step = (0.5 * h[:, None] * (T[:-1] + T[1:])
            + (h * h / 12.0)[:, None] * (dT[:-1] - dT[1:]))
    xyz = np.concatenate([origin[None, :], origin + np.cumsum(step, axis=0)])
    if not (np.all(np.isfinite(xyz)) and np.all(np.isfinite(rows))):
        raise RuntimeError("Frenet-Serret integration failed: the frame of the folded "
                           "crease turns too fast to follow on its grid")
    at = np.concatenate([[0], np.cumsum(m)])
    return xyz[at], rows[at]


def fold_crease_ode(
    s: np.ndarray,
    kappa_g: Function,
    tau: Function,
    gamma: Function,
    *,
    origin: np.ndarray | None = None,
    frame: np.ndarray | None = None,
    rtol: float = 1e-11,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`fold_crease` by scipy's adaptive DOP853, one right-hand side at a time:
    the reference the Magnus integration is tested against (the same arguments;
    ``rtol`` its tolerance, ``atol = rtol / 100``)."""
    from scipy.integrate import solve_ivp  # here: no solve imports scipy.integrate

    s, origin, frame = _start(s, origin, frame)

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
