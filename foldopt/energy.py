"""Energies of a fold [Badger 2019 eqs. 19-23].

Bending of one side, with the inner integral over the ruling in closed form
(``kappa_p(s, v) = kappa_p(s) / Upsilon``, ``dA = sin(beta) Upsilon ds dv``)::

    E_B = int kappa_p(s)^2 sin(beta) l(s) ds,   l(s) = int_0^v_exit dv / Upsilon
        = -v0 log(1 - v_exit / v0)                                  [eq. 19]

``e_R(s) = kappa_p^2 sin(beta) l(s)`` is the ruling energy [eq. 23], and
``E_C = K/2 int (cos(gamma/2) - cos(gamma0/2))^2 ds`` the crease [eq. 20].
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np
from numpy.polynomial.legendre import legvander

from foldopt.basis import LegendreBasis, composite_gauss
from foldopt.crease import SIGMA, Sheet
from foldopt.domain import EXIT_END, EXIT_START, Exits, FlatExits, exits_flat
from foldopt.fields import (
    CreaseFields,
    SideFields,
    crease_fields,
    crease_fields_from_values,
    side_field_derivatives,
    side_fields,
)

#: ``1 - v_exit / v0`` below which ``l`` is continued by its quadratic Taylor
#: polynomial, so that infeasible trial points give large finite energies.
UPSILON_FLOOR = 1e-6


def upsilon_exit(side: SideFields, v_exit: np.ndarray) -> np.ndarray:
    """Normalized coordinate at the exit point, ``1 - v_exit / v0`` [eq. 11]."""
    return 1.0 - v_exit * side.inv_v0


def ruling_length_weight(v_exit: np.ndarray, inv_v0: np.ndarray) -> np.ndarray:
    """``l = int_0^v_exit dv / (1 - v / v0) = -v0 log(1 - v_exit / v0)``.

    Evaluated as ``v_exit * g(x)``, ``x = v_exit / v0``, ``g = -log1p(-x) / x``,
    which tends to ``v_exit`` for a cylinder (``|v0| -> inf``); beyond the edge
    of regression (``x -> 1``) it is continued smoothly and stays finite.
    """
    x = v_exit * inv_v0
    xc = 1.0 - UPSILON_FLOOR
    small = np.abs(x) < 1e-6
    xs = np.where(small | (x >= xc), 0.5, x)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        g = np.where(small, 1.0 + x / 2.0 + x * x / 3.0, -np.log1p(-xs) / xs)
        # h(x) = -log(1 - x) continued past xc by its Taylor polynomial
        dx = x - xc
        h = -np.log1p(-xc) + dx / UPSILON_FLOOR + 0.5 * dx * dx / UPSILON_FLOOR**2
        g = np.where(x >= xc, h / np.where(x == 0, 1.0, x), g)
    return v_exit * g


def ruling_length_weight_derivatives(
    v_exit: np.ndarray, inv_v0: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``l`` and its exact partial derivatives ``dl/dv_exit``, ``dl/d(1/v0)``."""
    x = v_exit * inv_v0
    xc = 1.0 - UPSILON_FLOOR
    small = np.abs(x) < 1e-6
    beyond = x >= xc
    length = ruling_length_weight(v_exit, inv_v0)
    xs = np.where(small | (x == 0), 1.0, x)
    g = np.where(small, 1.0 + x / 2.0 + x * x / 3.0,
                 length / np.where(v_exit == 0, 1.0, v_exit))
    g = np.where(v_exit == 0, 1.0 + x / 2.0, g)
    # g' = (h'(x) - g) / x with h = -log(1 - x) (or its continuation past xc)
    h_prime = np.where(beyond, 1.0 / UPSILON_FLOOR + (x - xc) / UPSILON_FLOOR**2,
                       1.0 / (1.0 - np.where(beyond, 0.0, x)))
    g_prime = np.where(small, 0.5 + 2.0 * x / 3.0, (h_prime - g) / xs)
    return length, g + v_exit * g_prime * inv_v0, v_exit * v_exit * g_prime


def ruling_energy(side: SideFields, v_exit: np.ndarray) -> np.ndarray:
    """Bending energy per unit crease length, ``kappa_p^2 sin(beta) l`` [eq. 23]."""
    return side.kappa_p_sq_sin_beta * ruling_length_weight(v_exit, side.inv_v0)


def crease_energy_density(gamma: np.ndarray, *, K: float, gamma0: float) -> np.ndarray:
    """``K/2 (cos(gamma/2) - cos(gamma0/2))^2`` [eq. 20]."""
    return 0.5 * K * (np.cos(0.5 * gamma) - np.cos(0.5 * gamma0)) ** 2


@dataclass(frozen=True)
class Evaluation:
    """Everything one point of coefficient space gives, at the nodes."""

    tau_coeffs: np.ndarray
    gamma_coeffs: np.ndarray
    crease: CreaseFields
    sides: dict[str, SideFields]
    exits: dict[str, Exits]
    upsilon_exit: dict[str, np.ndarray]
    ruling_energy: dict[str, np.ndarray]
    bending: dict[str, float]
    crease_energy: float
    gradient: np.ndarray | None = None
    upsilon_jacobian: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def total(self) -> float:
        return self.bending["left"] + self.bending["right"] + self.crease_energy

    @property
    def min_upsilon(self) -> float:
        return float(min(self.upsilon_exit["left"].min(), self.upsilon_exit["right"].min()))


class EnergyModel:
    """The energy of a sheet as a function of the coefficients.

    What does not change between evaluations (flat crease at the nodes,
    basis matrices, quadrature weights, the fast tables of the crease and
    the edges) is computed once here. Both sides are evaluated together:
    the per-node arrays are the left side's nodes followed by the right's.

    Parameters
    ----------
    sheet : Sheet
    degree : int
        Legendre degree of ``tau`` and ``gamma``.
    nodes : int
        Gauss-Legendre nodes along the crease (composite: split at the
        inflections of ``kappa_g``, and, per evaluation, where rulings start
        leaving through an end; see :func:`foldopt.domain.corner_breakpoints`).
    K, gamma0 : float
        Crease stiffness and preset angle [eq. 20].
    crease_energy : bool
        Include ``E_C`` (natural, fixed) or not (uniform).
    """

    def __init__(
        self,
        sheet: Sheet,
        *,
        degree: int,
        nodes: int,
        K: float,
        gamma0: float,
        crease_energy: bool = True,
    ) -> None:
        crease = sheet.crease
        self.sheet = sheet
        self.basis = LegendreBasis(crease.s0, crease.s1, degree)
        self.inflections = crease.inflections()
        self.s, self.weights = composite_gauss(crease.s0, crease.s1, self.inflections, nodes)
        self.matrices = self.basis.matrices(self.s)
        self.panel_size = max(16, (nodes + 1) // 2)
        self.kappa_g = np.broadcast_to(crease.kappa_g(self.s), self.s.shape).astype(float)
        self.kappa_g_prime = np.broadcast_to(crease.kappa_g_prime(self.s), self.s.shape)
        self.theta = crease.theta(self.s)
        self.K = float(K)
        self.gamma0 = float(gamma0)
        self.crease_energy = bool(crease_energy)
        self.evaluations = 0
        # both sides stacked: rows 0 (left) then 1 (right)
        n = self.s.size
        self._n = n
        self._rows = np.repeat(np.arange(2), n)
        self._sigma = 1.0 - 2.0 * self._rows
        self._s2 = np.tile(self.s, 2)
        self._weights2 = np.tile(self.weights, 2)
        self._matrices2 = [np.vstack([m, m]) for m in self.matrices]
        self._kappa_g2 = np.tile(self.kappa_g, 2)
        self._kappa_g_prime2 = np.tile(np.asarray(self.kappa_g_prime, dtype=float), 2)
        theta_s, start = crease.evaluate(self.s)
        self._theta2 = np.tile(self.theta, 2)
        self._theta_s2 = np.tile(theta_s, 2)
        self._start2 = np.tile(start, (2, 1))
        # the crease at its ends, for the corner search
        ends = np.array([crease.s0, crease.s1])
        theta_e, start_e = crease.evaluate(ends)
        self._ends_matrices = self.basis.matrices(ends)
        self._ends_kappa = np.broadcast_to(crease.kappa_g(ends), ends.shape).astype(float)
        self._ends_kappa_prime = np.broadcast_to(crease.kappa_g_prime(ends),
                                                 ends.shape).astype(float)
        # per side: [s0, nodes, s1] for the brackets of the corner search
        self._ext_s = np.concatenate([[crease.s0], self.s, [crease.s1]])
        self._ext_theta = np.concatenate([[theta_e[0]], theta_s, [theta_e[1]]])
        self._ext_start = np.concatenate([start_e[:1], start, start_e[1:]])
        self._ends_tiled = (np.tile(self._ends_matrices[0], (2, 1)), np.tile(self._ends_kappa, 2),
                            np.tile(self._ends_kappa_prime, 2))
        self._sigma_ends = np.array([1.0, 1.0, -1.0, -1.0])
        self._ext_cos_theta = np.cos(self._ext_theta)
        self._ext_sin_theta = np.sin(self._ext_theta)
        self._corner_points = sheet.corner_array[:, :, 1]  # (side, end, 2): chi(s0), chi(s1)
        self.fast_crease = crease.table is not None
        self.fast_edges = sheet.edge_table is not None

    def evaluate(self, tau_coeffs: np.ndarray, gamma_coeffs: np.ndarray, *,
                 gradient: bool = False) -> Evaluation:
        """Fields, exits, upsilon and energies at the nodes.

        With ``gradient=True`` the evaluation also carries the exact gradient
        of the total energy and the Jacobian of ``upsilon_exit`` (per side)
        with respect to ``concatenate([tau_coeffs, gamma_coeffs])``.
        """
        self.evaluations += 1
        tau_coeffs = np.asarray(tau_coeffs, dtype=float)
        gamma_coeffs = np.asarray(gamma_coeffs, dtype=float)
        n = self._n
        parts = (slice(0, n), slice(n, 2 * n))
        with np.errstate(all="ignore"):
            cf2 = crease_fields(self._kappa_g2, self._kappa_g_prime2, self._matrices2,
                                tau_coeffs, gamma_coeffs)
            sf2 = side_fields(cf2, self._sigma)
            ex2 = exits_flat(self.sheet, self._rows, self._s2, sf2.beta, self._theta2,
                             self._theta_s2, self._start2)
            ups2 = 1.0 - ex2.v_exit * sf2.inv_v0
            dens2 = ruling_energy(sf2, ex2.v_exit)
            breaks = self._breakpoints(cf2, sf2, ex2, tau_coeffs, gamma_coeffs)
            bend = {}
            split = [k for k in range(2) if breaks[k].size]
            for k, name in enumerate(SIGMA):
                if not breaks[k].size:
                    bend[name] = float(self.weights @ dens2[parts[k]])
            panels = None
            if split:
                panels = self._panels(split, breaks, tau_coeffs, gamma_coeffs)
                for k, value in zip(split, panels[-1], strict=True):
                    bend[list(SIGMA)[k]] = value
            ec = 0.0
            if self.crease_energy:
                ec = float(self.weights @ crease_energy_density(cf2.gamma[:n], K=self.K,
                                                                gamma0=self.gamma0))
            grad = None
            ups_jac: dict[str, np.ndarray] = {}
            if gradient:
                d_rho, d_ups = _local_derivatives(cf2, sf2, ex2)
                jac = _to_coefficients(d_ups, self._matrices2)
                ups_jac = {name: jac[parts[k]] for k, name in enumerate(SIGMA)}
                weights = self._weights2
                if split:
                    weights = weights.copy()
                    for k in split:
                        weights[parts[k]] = 0.0
                grad = _to_coefficients(d_rho, self._matrices2, weights)
                if panels is not None:
                    cf_p, sf_p, ex_p, w_p, mats_p, _ = panels
                    d_rho_p = _energy_derivatives(cf_p, sf_p, ex_p)
                    grad = grad + _to_coefficients(d_rho_p, mats_p, w_p)
                if self.crease_energy:
                    half = 0.5 * cf2.gamma[:n]
                    d_gamma = -0.5 * self.K * (np.cos(half) - np.cos(0.5 * self.gamma0)) \
                        * np.sin(half)
                    grad[tau_coeffs.size:] += (self.weights * d_gamma) @ self.matrices[0]
        crease = CreaseFields(*(getattr(cf2, f.name)[:n] for f in fields(CreaseFields)))
        sides, exits, ups, dens = {}, {}, {}, {}
        for k, (name, sigma) in enumerate(SIGMA.items()):
            part = parts[k]
            sides[name] = SideFields(sigma, *(getattr(sf2, f.name)[part]
                                              for f in fields(SideFields)[1:]))
            exits[name] = ex2.side(k, part)
            ups[name] = ups2[part]
            dens[name] = dens2[part]
        return Evaluation(tau_coeffs, gamma_coeffs, crease, sides, exits, ups, dens, bend, ec,
                          grad, ups_jac)

    def crease_fields_at(self, s: np.ndarray, tau_coeffs: np.ndarray,
                         gamma_coeffs: np.ndarray,
                         matrices: list[np.ndarray] | None = None) -> CreaseFields:
        """Crease fields at any points (basis matrices built on the fly)."""
        crease = self.sheet.crease
        k = np.broadcast_to(crease.kappa_g(s), s.shape).astype(float)
        kp = np.broadcast_to(crease.kappa_g_prime(s), s.shape).astype(float)
        matrices = self.basis.matrices(s) if matrices is None else matrices
        return crease_fields(k, kp, matrices, tau_coeffs, gamma_coeffs)

    # ----------------------------------------------------------------------------------
    # Where rulings start leaving through an end: the quadrature's breakpoints
    # ----------------------------------------------------------------------------------

    def _crease_at(self, x: np.ndarray):
        """``theta``, ``f`` (x, y), ``kappa_g``, ``kappa_g'`` at any points, fast.

        From the crease's table when it has one (``kappa_g'`` there is only
        good for Newton derivatives), else exactly.
        """
        crease = self.sheet.crease
        table = crease.table
        if table is not None:
            r = table(x)
            return r[:, 0], r[:, 1], r[:, 2], r[:, 3], r[:, 6]
        theta, f = crease.evaluate(x)
        k = np.broadcast_to(crease.kappa_g(x), x.shape).astype(float)
        kp = np.broadcast_to(crease.kappa_g_prime(x), x.shape).astype(float)
        return theta, f[:, 0], f[:, 1], k, kp

    def _side_at(self, x: np.ndarray, sigma: np.ndarray, tau_coeffs: np.ndarray,
                 gamma_coeffs: np.ndarray):
        theta, fx, fy, k, kp = self._crease_at(x)
        cf = crease_fields(k, kp, self.basis.matrices(x), tau_coeffs, gamma_coeffs)
        return theta, fx, fy, k, side_fields(cf, sigma)

    def _ruling_trig(self, V: np.ndarray, k: np.ndarray, kp: np.ndarray, sigma: np.ndarray,
                     coeffs: np.ndarray):
        """``cos beta``, ``sin beta`` and ``beta'`` from the Legendre rows ``V`` at some points.

        :func:`foldopt.fields.side_fields` at points given by their Legendre
        rows ``V``: ``coeffs`` maps ``V`` to ``(tau, tau', gamma, gamma', gamma'')``
        in one product.
        """
        sf = side_fields(crease_fields_from_values(k, kp, *(V @ coeffs).T), sigma)
        return sf.cos_beta, sf.sin_beta, sf.beta_prime

    def _breakpoints(self, cf2: CreaseFields, sf2: SideFields, ex2: FlatExits,
                     tau_coeffs: np.ndarray, gamma_coeffs: np.ndarray) -> list[np.ndarray]:
        """Per side, the crease points whose ruling runs exactly through a corner.

        The same points as :func:`foldopt.domain.corner_breakpoints` (each
        change of the exit class at the nodes brackets a root of
        ``h(s) = cross(corner - f(s), e(s))``; a change with no such root is a
        ruling grazing the edge, located by sectioning on the exit class),
        for both sides at once, refined by a safeguarded Newton iteration with
        ``dh/ds = -cross(T, e) + (kappa_g + sigma beta') cross(corner - f, e_perp)``.
        """
        n = self._n
        through = ex2.through.reshape(2, n)
        if not through.any():  # every ruling leaves by the edge
            return [np.empty(0), np.empty(0)]
        crease = self.sheet.crease
        s0, s1 = crease.s0, crease.s1
        D1, D2 = self.basis._scaled_derivatives(2)
        coeffs = np.stack([tau_coeffs, D1 @ tau_coeffs, gamma_coeffs, D1 @ gamma_coeffs,
                           D2 @ gamma_coeffs], axis=1)
        sig_end = self._sigma_ends
        cos_e, sin_e, _ = self._ruling_trig(*self._ends_tiled, sig_end, coeffs)
        cos_e, sin_e = cos_e.reshape(2, 2), sin_e.reshape(2, 2)
        # classes at [s0, nodes, s1] per (side, code); the ruling on an end itself:
        # out of the sheet means its neighbours leave by that end
        inside = through[:, None, :] == np.array([EXIT_START, EXIT_END])[None, :, None]
        first = np.stack([cos_e[:, 0] < 0, inside[:, 1, 0]], axis=1)
        last = np.stack([inside[:, 0, -1], cos_e[:, 1] > 0], axis=1)
        cls = np.concatenate([first[..., None], inside, last[..., None]], axis=2)
        side, code, j = np.nonzero(cls[..., :-1] != cls[..., 1:])
        if side.size == 0:
            return [np.empty(0), np.empty(0)]
        sigma = 1.0 - 2.0 * side
        cos_b = np.concatenate([cos_e[:, :1], sf2.cos_beta.reshape(2, n), cos_e[:, 1:]], axis=1)
        sin_b = np.concatenate([sin_e[:, :1], sf2.sin_beta.reshape(2, n), sin_e[:, 1:]], axis=1)
        corner = self._corner_points[side, code]  # chi(s0) for EXIT_START, chi(s1) for EXIT_END
        idx = np.concatenate([j, j + 1])
        sides2 = np.concatenate([side, side])
        sig2 = np.concatenate([sigma, sigma])
        ct, st = self._ext_cos_theta[idx], self._ext_sin_theta[idx]
        cb, sb = cos_b[sides2, idx], sin_b[sides2, idx]
        ex, ey = ct * cb - sig2 * st * sb, st * cb + sig2 * ct * sb
        rel = np.concatenate([corner, corner]) - self._ext_start[idx]
        h = rel[:, 0] * ey - rel[:, 1] * ex
        ha, hb = h[:side.size], h[side.size:]
        a, b = self._ext_s[j], self._ext_s[j + 1]
        ok = (np.sign(ha) != np.sign(hb)) & (ha != 0) & (hb != 0)
        tol = 1e-13 * max(1.0, crease.length)
        found: list[list[np.ndarray]] = [[], []]
        if ok.any():
            x = self._corner_newton(side[ok], corner[ok], a[ok], b[ok], ha[ok], hb[ok], coeffs,
                                    tol)
            for k in range(2):
                found[k].append(x[side[ok] == k])
        if not ok.all():  # not a corner: a ruling grazing the edge, where v_exit jumps
            for k in range(2):
                for c in (EXIT_START, EXIT_END):
                    sel = ~ok & (side == k) & (code == c - 1)
                    if sel.any():
                        found[k].append(self._section_class(k, c, a[sel], b[sel], tau_coeffs,
                                                            gamma_coeffs, tol))
        out = []
        for k in range(2):
            if not found[k]:
                out.append(np.empty(0))
                continue
            x = np.unique(np.concatenate(found[k]))
            out.append(x[(x > s0) & (x < s1)])
        return out

    def _corner_newton(self, rows, corner, a, b, ha, hb, coeffs, tol, steps: int = 50):
        """Roots of ``h`` in the brackets ``[a, b]`` (sign change), Newton kept inside."""
        sigma = 1.0 - 2.0 * rows
        h_scale = float(np.max(np.abs(np.concatenate([ha, hb]))))
        x = (a * hb - b * ha) / (hb - ha)
        degree = self.basis.degree
        for _ in range(steps):
            theta, fx, fy, k, kp = self._crease_at(x)
            V = legvander(self.basis.t(x), degree)
            cos_b, sin_b, beta_p = self._ruling_trig(V, k, kp, sigma, coeffs)
            ct, st = np.cos(theta), np.sin(theta)
            ex, ey = ct * cos_b - sigma * st * sin_b, st * cos_b + sigma * ct * sin_b
            rx, ry = corner[:, 0] - fx, corner[:, 1] - fy
            h = rx * ey - ry * ex
            # dh/ds = cross(-T, e) + (kappa_g + sigma beta') cross(corner - f, e_perp)
            dh = -ct * ey + st * ex + (k + sigma * beta_p) * (rx * ex + ry * ey)
            same = np.sign(h) == np.sign(ha)
            a, ha = np.where(same, x, a), np.where(same, h, ha)
            b, hb = np.where(same, b, x), np.where(same, hb, h)
            newton = x - h / dh
            inside = (newton >= a) & (newton <= b)  # False for nan
            done = ((inside & (np.abs(newton - x) <= tol)) | (np.abs(h) <= 1e-13 * h_scale)
                    | (b - a <= tol))
            x = np.where(h == 0, x, np.where(inside, newton, 0.5 * (a + b)))
            if done.all():
                break
        return x

    def _section_class(self, k: int, code: int, a: np.ndarray, b: np.ndarray,
                       tau_coeffs: np.ndarray, gamma_coeffs: np.ndarray, tol: float,
                       parts: int = 16) -> np.ndarray:
        """Where the exit class (``== code`` or not) flips in each bracket ``[a, b]``."""
        sigma = 1.0 - 2.0 * k
        frac = np.arange(1, parts) / parts

        def is_code(x: np.ndarray) -> np.ndarray:
            theta, fx, fy, _, sf = self._side_at(x, np.full(x.shape, sigma), tau_coeffs,
                                                 gamma_coeffs)
            start = np.stack([fx, fy], axis=-1)
            ex = exits_flat(self.sheet, np.full(x.shape, k), x, sf.beta, theta, theta, start)
            return ex.through == code

        ca = is_code(a)
        while np.any(b - a > tol):
            m = a[:, None] + (b - a)[:, None] * frac  # (brackets, parts - 1)
            flips = is_code(m.ravel()).reshape(m.shape) != ca[:, None]
            j = np.where(flips.any(axis=1), np.argmax(flips, axis=1), parts - 1)
            grid = np.concatenate([a[:, None], m, b[:, None]], axis=1)
            rows = np.arange(a.size)
            a, b = grid[rows, j], grid[rows, j + 1]
        return 0.5 * (a + b)

    def _panels(self, split: list[int], breaks: list[np.ndarray], tau_coeffs: np.ndarray,
                gamma_coeffs: np.ndarray):
        """Fields, exits and E_B on the panels of the sides in ``split`` [eq. 19].

        The breakpoints move with the coefficients, but at a kink the
        integrand is continuous, so (Leibniz) their motion adds nothing to
        the gradient; at a grazing jump it would, and is neglected.
        """
        crease = self.sheet.crease
        s_all, w_all, rows = [], [], []
        for k in split:
            s, w = composite_gauss(crease.s0, crease.s1,
                                   np.concatenate([breaks[k], self.inflections]), 0,
                                   per_panel=self.panel_size)
            s_all.append(s)
            w_all.append(w)
            rows.append(np.full(s.size, k))
        s, w, rows = np.concatenate(s_all), np.concatenate(w_all), np.concatenate(rows)
        sigma = 1.0 - 2.0 * rows
        matrices = self.basis.matrices(s)
        cf = self.crease_fields_at(s, tau_coeffs, gamma_coeffs, matrices)
        sf = side_fields(cf, sigma)
        theta, fx, fy, _, _ = self._crease_at(s)
        ex = exits_flat(self.sheet, rows, s, sf.beta, theta, theta,
                        np.stack([fx, fy], axis=-1))
        wd = w * ruling_energy(sf, ex.v_exit)
        values = [float(np.sum(wd[rows == k])) for k in split]
        return cf, sf, ex, w, matrices, values


def _energy_derivatives(cf: CreaseFields, sf: SideFields, ex: Exits | FlatExits) -> np.ndarray:
    """d(ruling energy) by the five local inputs, ``(5, n)``."""
    d = side_field_derivatives(cf, sf)
    length, dl_dv, dl_dq = ruling_length_weight_derivatives(ex.v_exit, sf.inv_v0)
    dv = ex.dv_dbeta * d.beta
    return (d.kappa_p_sq_sin_beta * length
            + sf.kappa_p_sq_sin_beta * (dl_dv * dv + dl_dq * d.inv_v0))


def _local_derivatives(cf: CreaseFields, sf: SideFields,
                       ex: Exits | FlatExits) -> tuple[np.ndarray, np.ndarray]:
    """d(ruling energy) and d(upsilon_exit) by the five local inputs, ``(5, n)`` each."""
    d = side_field_derivatives(cf, sf)
    length, dl_dv, dl_dq = ruling_length_weight_derivatives(ex.v_exit, sf.inv_v0)
    dv = ex.dv_dbeta * d.beta
    d_rho = (d.kappa_p_sq_sin_beta * length
             + sf.kappa_p_sq_sin_beta * (dl_dv * dv + dl_dq * d.inv_v0))
    d_ups = -(dv * sf.inv_v0 + ex.v_exit * d.inv_v0)
    return d_rho, d_ups


def _to_coefficients(d_local: np.ndarray, matrices: list[np.ndarray],
                     weights: np.ndarray | None = None) -> np.ndarray:
    """Chain rule through the basis: local rows ``(5, n)`` -> coefficients.

    With ``weights``: the gradient of ``sum(w * f)``, shape ``(2 size,)``;
    without: the Jacobian of ``f`` at each node, shape ``(n, 2 size)``.
    """
    V, V1, V2 = matrices[:3]
    if weights is not None:
        d_local = d_local * weights
        tau = d_local[0] @ V + d_local[1] @ V1
        gamma = d_local[2] @ V + d_local[3] @ V1 + d_local[4] @ V2
        return np.concatenate([tau, gamma])
    tau = d_local[0][:, None] * V + d_local[1][:, None] * V1
    gamma = d_local[2][:, None] * V + d_local[3][:, None] * V1 + d_local[4][:, None] * V2
    return np.concatenate([tau, gamma], axis=1)
