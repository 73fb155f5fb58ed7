"""The Frenet frame of a folded crease by the fourth-order Magnus method.

The folded crease has curvature ``kappa = kappa_g / cos(gamma / 2)`` and torsion
``tau`` [Badger 2019 Sec. 2.2]; its Frenet frame ``F = [T n b]`` (columns) follows
``F' = F [Omega]_x`` with the body angular velocity ``Omega = (tau, 0, kappa)``
(``T' = kappa n``, ``n' = -kappa T + tau b``, ``b' = -tau n``; ``docs/geometry.md``).

One step of length ``h`` from ``s_k`` (Magnus, two Gauss points ``s_k + g_i h``,
``g = 1/2 -+ sqrt(3)/6``; local error ``O(h^5)``, global ``O(h^4)``)::

    w_k = h/2 (Omega_1 + Omega_2) + (sqrt(3)/12) h^2 Omega_1 x Omega_2,
    F_{k+1} = F_k exp([w_k]_x),

and the step rotations multiplied by a prefix product (a scan in blocks). Exact for a
constant ``Omega`` (a helix). Two users: :mod:`foldopt.closure` (one loop, with the
exact derivative of this discrete map) and :func:`foldopt.surface.fold_crease` (the
folded crease on an output grid).
"""

from __future__ import annotations

import numpy as np

#: the two Gauss points of a step, as fractions of it
GAUSS = np.array([0.5 - np.sqrt(3.0) / 6.0, 0.5 + np.sqrt(3.0) / 6.0])
#: the commutator term's factor, ``sqrt(3) / 12``
MAGNUS = np.sqrt(3.0) / 12.0


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise ``a x b`` of ``(n, 3)`` arrays (cheaper than ``np.cross`` here)."""
    return np.stack([a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1], a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
                     a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]], axis=1)


def skew(w: np.ndarray) -> np.ndarray:
    """``[w]_x`` for each row of ``w`` ``(n, 3)``: ``(n, 3, 3)``."""
    out = np.zeros((*w.shape[:-1], 3, 3))
    out[..., 0, 1], out[..., 0, 2] = -w[..., 2], w[..., 1]
    out[..., 1, 0], out[..., 1, 2] = w[..., 2], -w[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -w[..., 1], w[..., 0]
    return out


def omega(tau: np.ndarray, kappa: np.ndarray) -> np.ndarray:
    """The body angular velocity ``Omega = (tau, 0, kappa)`` at each point, ``(n, 3)``."""
    out = np.zeros((np.size(tau), 3))
    out[:, 0], out[:, 2] = tau, kappa
    return out


def step_vectors(h: np.ndarray | float, O1: np.ndarray, O2: np.ndarray) -> np.ndarray:
    """The Magnus step vectors ``w_k`` (``(n, 3)``) from ``Omega`` at each step's two
    Gauss points ``O1, O2`` (``(n, 3)``) and the step lengths ``h`` (scalar or ``(n,)``;
    negative integrates backwards)."""
    h = np.asarray(h, dtype=float)
    h = h[:, None] if h.ndim else h
    return 0.5 * h * (O1 + O2) + MAGNUS * h * h * cross(O1, O2)


def step_jacobian(h: np.ndarray | float, O1: np.ndarray, O2: np.ndarray) -> np.ndarray:
    """The derivative of :func:`step_vectors` by ``(tau_1, kappa_1, tau_2, kappa_2)``,
    ``Omega``'s two free components at the two Gauss points: ``(n, 3, 4)``.

    ``d w = h/2 (dO1 + dO2) + c (dO1 x O2 - dO2 x O1)``, ``c = sqrt(3)/12 h^2``, with
    ``e_1 x v = (0, -v_z, v_y)`` and ``e_3 x v = (-v_y, v_x, 0)``.
    """
    h = np.asarray(h, dtype=float)
    c = MAGNUS * h * h
    dw = np.zeros((len(O1), 3, 4))
    for col, (other, sign) in enumerate(((O2, 1.0), (O1, -1.0))):
        t_col, k_col = 2 * col, 2 * col + 1
        dw[:, 0, t_col] = 0.5 * h
        dw[:, 1, t_col] = -sign * c * other[:, 2]
        dw[:, 2, t_col] = sign * c * other[:, 1]
        dw[:, 0, k_col] = -sign * c * other[:, 1]
        dw[:, 1, k_col] = sign * c * other[:, 0]
        dw[:, 2, k_col] = 0.5 * h
    return dw


def _rodrigues(w: np.ndarray, jacobian: bool) -> tuple[np.ndarray, np.ndarray | None]:
    t2 = np.einsum("ij,ij->i", w, w)
    t = np.sqrt(t2)
    small = t < 1e-4
    ts = np.where(small, 1.0, t)
    a = np.where(small, 1.0 - t2 / 6.0 + t2 * t2 / 120.0, np.sin(ts) / ts)
    b = np.where(small, 0.5 - t2 / 24.0 + t2 * t2 / 720.0, (1.0 - np.cos(ts)) / ts**2)
    K = skew(w)
    K2 = K @ K
    eye = np.eye(3)
    E = eye + a[:, None, None] * K + b[:, None, None] * K2
    if not jacobian:
        return E, None
    c = np.where(small, 1.0 / 6.0 - t2 / 120.0 + t2 * t2 / 5040.0, (ts - np.sin(ts)) / ts**3)
    return E, eye + b[:, None, None] * K + c[:, None, None] * K2


def rotation_exp(w: np.ndarray) -> np.ndarray:
    """``exp([w]_x)`` of each row of ``w`` (Rodrigues; :func:`exp_and_jacobian`)."""
    return _rodrigues(w, False)[0]


def exp_and_jacobian(w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``exp([w]_x)`` (Rodrigues) and the left Jacobian ``J_l(w)`` of each row of ``w``::

        exp = I + a [w] + b [w]^2,   J_l = I + b [w] + c [w]^2,
        a = sin t / t, b = (1 - cos t) / t^2, c = (t - sin t) / t^3,  t = |w|

    (series for small ``t``).
    """
    E, J = _rodrigues(w, True)
    return E, J


def prefix_products(E: np.ndarray) -> np.ndarray:
    """``Q_k = E_0 E_1 .. E_{k-1}`` for ``k = 0 .. n`` (``Q_0 = I``), ``(n + 1, 3, 3)``.

    A scan in blocks of ``b = ceil(sqrt(n))``: the running products inside every block
    at once (``b`` batched products), then the blocks' own running product (``n / b``
    single ones), then each block times the product of the blocks before it (one
    batched product): ``2 sqrt(n)`` small numpy calls and one large one.
    """
    n = len(E)
    eye = np.eye(3)
    if n == 0:
        return eye[None].copy()
    b = int(np.ceil(np.sqrt(n)))
    m = -(-n // b)
    P = np.concatenate([E, np.broadcast_to(eye, (m * b - n, 3, 3))]).reshape(m, b, 3, 3)
    for j in range(1, b):
        P[:, j] = P[:, j - 1] @ P[:, j]
    before = np.empty((m, 3, 3))  # the product of the blocks before each block
    before[0] = eye
    for k in range(1, m):
        before[k] = before[k - 1] @ P[k - 1, -1]
    return np.concatenate([eye[None], (before[:, None] @ P).reshape(-1, 3, 3)[:n]])
