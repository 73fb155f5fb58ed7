"""Energies of a fold [Badger 2019 eqs. 19-23].

Bending of one side, with the inner integral over the ruling in closed form
(the ruling kernel, :mod:`foldopt.kernel`)::

    E_B = int kappa_p(s)^2 sin(beta) l(s) ds = int e_R(s) ds           [eqs. 19, 23]

and the crease [eq. 20]::

    E_C = K/2 int (cos(gamma/2) - cos(gamma0/2))^2 ds

:class:`EnergyModel` integrates both over the points of a
:class:`~foldopt.discretisation.Discretisation`, split at the breakpoints
(:mod:`foldopt.breakpoints`), and carries the exact gradient through the basis.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from foldopt.basis import Basis, LegendreBasis
from foldopt.breakpoints import Breakpoints
from foldopt.conventions import EXIT_EDGE, SIDES, SIGMAS
from foldopt.crease import Sheet
from foldopt.discretisation import Discretisation, Points
from foldopt.domain import Exits
from foldopt.fields import (
    CreaseFields,
    SideFields,
    crease_fields,
    ruling_angle,
    to_local_inputs,
)
from foldopt.fields import crease_fields_from_values as _crease_from_values
from foldopt.kernel import (
    UPSILON_FLOOR,
    Rulings,
    compiled,
    limit_at_inflections,
    ruling_length,
    rulings,
)

#: Keep ``gamma`` this far inside (0, pi) at the nodes (the optimizer's bounds).
GAMMA_MARGIN = 1e-3

__all__ = ["GAMMA_MARGIN", "UPSILON_FLOOR", "EnergyModel", "Evaluation", "crease_energy_density",
           "ruling_energy", "ruling_length_weight", "upsilon_exit"]


def ruling_length_weight(v_exit: np.ndarray, inv_v0: np.ndarray) -> np.ndarray:
    """``l = -v0 log(1 - v_exit / v0)`` [eq. 19] (:func:`foldopt.kernel.ruling_length`)."""
    return ruling_length(v_exit, inv_v0)[0]


def ruling_energy(side: SideFields, v_exit: np.ndarray) -> np.ndarray:
    """Bending energy per unit crease length, ``kappa_p^2 sin(beta) l`` [eq. 23]."""
    return side.kappa_p_sq_sin_beta * ruling_length_weight(v_exit, side.inv_v0)


def upsilon_exit(side: SideFields, v_exit: np.ndarray) -> np.ndarray:
    """Normalized coordinate at the exit point, ``1 - v_exit / v0`` [eq. 11]."""
    return 1.0 - v_exit * side.inv_v0


def crease_energy_density(gamma: np.ndarray, *, K: float, gamma0: float,
                          derivative: bool = False):
    """``K/2 (cos(gamma/2) - cos(gamma0/2))^2`` [eq. 20]; with ``derivative``, also its
    derivative by ``gamma``, ``-K/2 (cos(gamma/2) - cos(gamma0/2)) sin(gamma/2)``."""
    half = 0.5 * gamma
    gap = np.cos(half) - math.cos(0.5 * gamma0)
    density = 0.5 * K * gap**2
    if not derivative:
        return density
    return density, -0.5 * K * gap * np.sin(half)


@dataclass(frozen=True)
class Evaluation:
    """Everything one point of coefficient space gives.

    Per side (keyed by the names of :data:`~foldopt.conventions.SIDES`):
    ``upsilon_exit`` at the nodes, the ``bending`` energy, and with a
    gradient the Jacobian of ``upsilon_exit``; ``crease``, ``sides``,
    ``exits`` and ``ruling_energy`` at the nodes are cut from the kernel's
    output on first access (the optimizer needs none of them).
    """

    tau_coeffs: np.ndarray
    gamma_coeffs: np.ndarray
    upsilon_exit: dict[str, np.ndarray]
    bending: dict[str, float]
    crease_energy: float
    gradient: np.ndarray | None = None
    upsilon_jacobian: dict[str, np.ndarray] = field(default_factory=dict)
    #: per side, where the bending quadrature was split (rulings through a corner
    #: or grazing the edge; the inflections are split at always)
    breakpoints: dict[str, np.ndarray] = field(default_factory=dict)
    #: the kernel's output on every point (nodes of each side first, then panels)
    rulings: Rulings | None = field(default=None, repr=False, compare=False)
    #: ``gamma`` at the nodes (the optimizer's bounds; also ``crease.gamma``)
    node_gamma: np.ndarray | None = field(default=None, repr=False, compare=False)

    @property
    def total(self) -> float:
        return sum(self.bending.values()) + self.crease_energy

    @property
    def min_upsilon(self) -> float:
        return float(min(u.min() for u in self.upsilon_exit.values()))

    def _nodes(self, k: int) -> slice:
        n = self.upsilon_exit[SIDES[0]].size
        return slice(k * n, (k + 1) * n)

    @cached_property
    def crease(self) -> CreaseFields:
        """Crease fields at the nodes."""
        return self.rulings.crease.take(self._nodes(0))

    @cached_property
    def sides(self) -> dict[str, SideFields]:
        """Side fields at the nodes, per side."""
        return {name: self.rulings.side.take(self._nodes(k)) for k, name in enumerate(SIDES)}

    @cached_property
    def exits(self) -> dict[str, Exits]:
        """Exits of the nodes' rulings, per side."""
        return {name: self.rulings.exits.take(self._nodes(k)) for k, name in enumerate(SIDES)}

    @cached_property
    def ruling_energy(self) -> dict[str, np.ndarray]:
        """Ruling energy [eq. 23] at the nodes, per side."""
        return {name: self.rulings.density[self._nodes(k)] for k, name in enumerate(SIDES)}


def model_geometry(sheet: Sheet, basis: Basis, nodes: int) -> tuple:
    """What a model of ``sheet`` in ``basis`` on ``nodes`` nodes has whatever the fold and
    the material: ``(discretisation, breakpoints, basis matrices at the nodes, the local
    inputs' Jacobian blocks at the nodes)``, built once for the same sheet object, basis
    and nodes and kept on the sheet (``Sheet.built``), so that it lives as long as the
    sheet (a sweep's points share a few sheets, :func:`foldopt.pipeline.build_sheet`).
    All of it is read only."""
    key = ("model_geometry", basis, int(nodes))
    made = sheet.built.get(key)
    if made is None:
        disc = Discretisation(sheet, basis, nodes)
        made = (disc, None if sheet.closed else Breakpoints(disc), basis.matrices(disc.s),
                basis.local_jacobian_blocks(disc.base.rulings.vander))
        sheet.built[key] = made  # a race builds it twice, with the same result
    return made


class EnergyModel:
    """The energy of a sheet as a function of the coefficients.

    What does not change between evaluations (the points and their flat
    geometry, the basis at the nodes, the corner search's setup) is computed
    once here.

    Parameters
    ----------
    sheet : Sheet
    degree : int
        Legendre degree of ``tau`` and ``gamma`` (when no ``basis`` is given).
    nodes : int
        Gauss-Legendre nodes along the crease (composite: split at the
        inflections of ``kappa_g``, and, per evaluation, at the breakpoints).
    K, gamma0 : float
        Crease stiffness and preset angle [eq. 20].
    crease_energy : bool
        Include ``E_C`` (natural, fixed) or not (uniform).
    basis : Basis, optional
        The basis of ``tau`` and ``gamma`` (default: Legendre of ``degree``).
    counted : per side, ``"all"`` its rulings' bending energy counts, or ``"ends"`` only
        that of the rulings that leave by an end (a side whose strip another crease's
        rulings cover, :mod:`foldopt.pattern_energy`).
    """

    #: evaluations of every model in this process (the kernel choice of new models,
    #: :func:`foldopt.kernel.compiled`)
    process_evaluations = 0
    #: nonlinear equality conditions beside the linear ones of the optimizer (none for
    #: one crease; a pattern's later inflections, ``PatternModel.equality_count``)
    equality_count = 0

    def __init__(self, sheet: Sheet, *, degree: int | None = None, nodes: int, K: float,
                 gamma0: float, crease_energy: bool = True, basis: Basis | None = None,
                 counted: tuple[str, str] = ("all", "all")) -> None:
        crease = sheet.crease
        if basis is None:
            if degree is None:
                raise TypeError("EnergyModel: give a degree or a basis")
            basis = LegendreBasis(crease.s0, crease.s1, degree)
        self.sheet = sheet
        self.basis = basis
        disc, breakpoints, self.matrices, local_blocks = model_geometry(sheet, basis, nodes)
        self.discretisation = disc
        #: the corner and grazing searches (a closed crease has no corners)
        self.breakpoints = breakpoints
        self.inflections = disc.inflections
        self.s, self.weights = disc.s, disc.weights
        self.K = float(K)
        self.gamma0 = float(gamma0)
        self.crease_energy = bool(crease_energy)
        self.counted = tuple(counted)
        self.evaluations = 0
        #: d(local input)/d(coefficients) at the nodes of every side, (5, sides nodes, 2 size)
        self._local_blocks = local_blocks
        self.fast_crease = crease.table is not None
        self.fast_edges = sheet.edge_table is not None
        #: the compiled kernel (foldopt.kernel_numba) or None: the numpy kernel
        self._compiled = compiled(EnergyModel.process_evaluations)
        self._rulings_fn = rulings if self._compiled is None else self._compiled.rulings
        #: the whole evaluation compiled (:class:`foldopt.kernel_numba.FusedEnergy`), or None
        self._fused = (self._compiled.FusedEnergy(self) if self._compiled is not None
                       and self._compiled.FusedEnergy.supports(self) else None)

    @property
    def kernel(self) -> str:
        """Which kernel evaluates this model: ``numba`` or ``numpy``."""
        return "numpy" if self._compiled is None else "numba"

    def evaluate(self, tau_coeffs: np.ndarray, gamma_coeffs: np.ndarray, *,
                 gradient: bool = False) -> Evaluation:
        """Fields, exits, upsilon and energies.

        With ``gradient=True`` the evaluation also carries the exact gradient
        of the total energy and the Jacobian of ``upsilon_exit`` (per side)
        with respect to ``concatenate([tau_coeffs, gamma_coeffs])``.
        """
        self.evaluations += 1
        EnergyModel.process_evaluations += 1
        tau_coeffs = np.asarray(tau_coeffs, dtype=float)
        gamma_coeffs = np.asarray(gamma_coeffs, dtype=float)
        if self._fused is not None:  # the compiled evaluation, unless it hands back
            ev = self._fused.evaluate(tau_coeffs, gamma_coeffs, gradient)
            if ev is not None:
                return ev
        local = self.basis.local_coefficients(tau_coeffs, gamma_coeffs)
        with np.errstate(all="ignore"):
            r, breaks = self._rulings(local, gradient)
            used = r.points.weight != 0
            if "ends" in self.counted:  # those sides count only rulings leaving by an end
                ends_only = np.array([c == "ends" for c in self.counted])[r.points.side]
                used &= ~(ends_only & (r.exits.through == EXIT_EDGE))
            weighted = np.where(used, r.points.weight * r.density, 0.0)
            bending = np.bincount(r.points.side, weighted, minlength=len(SIDES))
            n = self.s.size
            gamma = r.crease.gamma[:n]
            ec, d_ec = 0.0, None
            if self.crease_energy:
                density, d_ec = crease_energy_density(gamma, K=self.K, gamma0=self.gamma0,
                                                      derivative=True)
                ec = float(self.weights @ density)
            grad, ups_jac = None, {}
            nodes = slice(0, len(SIDES) * n)
            if gradient:
                jac = np.einsum("rn,rnc->nc", r.d_upsilon[:, nodes], self._local_blocks)
                ups_jac = {name: jac[k * n:(k + 1) * n] for k, name in enumerate(SIDES)}
                grad = self.basis.local_gradient(np.where(used, r.d_density * r.points.weight,
                                                          0.0), r.points.vander)
                if d_ec is not None:
                    grad[tau_coeffs.size:] += (self.weights * d_ec) @ self.matrices[0]
                if "ends" in self.counted:
                    grad += self._moving_ends(breaks, local)
        ups = r.upsilon
        return Evaluation(
            tau_coeffs, gamma_coeffs,
            {name: ups[k * n:(k + 1) * n] for k, name in enumerate(SIDES)},
            {name: float(bending[k]) for k, name in enumerate(SIDES)}, ec, grad, ups_jac,
            dict(zip(SIDES, breaks, strict=True)), r, gamma)

    # ----------------------------------------------------------------------------------
    # The optimizer's view: constraints >= 0 with their Jacobian (foldopt.optimize.Problem)
    # ----------------------------------------------------------------------------------

    @cached_property
    def _gamma_rows(self) -> np.ndarray:
        V = self.matrices[0]
        rows = np.concatenate([np.zeros_like(V), V], axis=1)
        return np.concatenate([rows, -rows])

    def inequalities(self, ev: Evaluation, margin: float) -> np.ndarray:
        """``upsilon_exit - margin`` on every ruling of every side [eq. 22], then
        ``gamma - GAMMA_MARGIN`` and ``pi - GAMMA_MARGIN - gamma`` at the nodes: all >= 0."""
        g = ev.crease.gamma if ev.node_gamma is None else ev.node_gamma
        return np.concatenate([*(ev.upsilon_exit[name] - margin for name in SIDES),
                               g - GAMMA_MARGIN, (np.pi - GAMMA_MARGIN) - g])

    def inequality_jacobian(self, ev: Evaluation) -> np.ndarray:
        """The Jacobian of :meth:`inequalities` by ``concatenate([tau, gamma])``."""
        return np.concatenate([*(ev.upsilon_jacobian[name] for name in SIDES),
                               self._gamma_rows])

    def describe_violation(self, ev: Evaluation, margin: float, which: str = "starting") -> str:
        """What makes ``ev`` infeasible, in words (the first violated constraint)."""
        for name in SIDES:
            u = ev.upsilon_exit[name]
            if not np.all(np.isfinite(u)) or u.min() < margin:
                i = int(np.nanargmin(np.where(np.isfinite(u), u, -np.inf)))
                return (f"the {which} fold is infeasible: on the {name} side the ruling at "
                        f"s = {self.s[i]:.6g} reaches its edge of regression inside the "
                        f"sheet (upsilon_exit = {u[i]:.3g} < margin {margin:g}); start from "
                        f"another fold.gamma / fold.tau, or narrow the sheet there")
        g = ev.crease.gamma
        i = int(np.argmin(np.minimum(g, np.pi - g)))
        return (f"the {which} fold is infeasible: gamma = {g[i]:.6g} at s = {self.s[i]:.6g} "
                f"is outside [{GAMMA_MARGIN:g}, pi - {GAMMA_MARGIN:g}]; change fold.gamma")

    def _rulings(self, local: np.ndarray, derivatives: bool) -> tuple[Rulings, list[np.ndarray]]:
        """The kernel on the nodes and, where the quadrature is split, the panels.

        One pass: the fields at the nodes and ends locate the rulings through
        a corner, the quadrature is split there, and fields, exits and
        derivatives are evaluated on every point at once. Only where the node
        exits show a class change with no such ruling (a ruling grazing a
        concave edge) is the panel set built a second time.
        """
        disc, sheet = self.discretisation, self.sheet
        base = disc.base
        values = base.local_values(local)
        if self.breakpoints is None:  # nothing to split at: the nodes are the points
            return self._rulings_fn(sheet, base, values, derivatives=derivatives), [
                np.empty(0) for _ in SIDES]
        cf = _crease_from_values(base.kappa_g, base.kappa_g_prime, *values)
        angle = ruling_angle(cf, base.sigma)
        breaks, bracketed = self.breakpoints.corners(angle, local)
        points = disc.with_panels(breaks)
        e = base.ends
        if points is base:  # no panels: the base fields serve, without the ends
            r = self._rulings_fn(sheet, base.rulings, values[:, e:], derivatives=derivatives,
                                 crease=cf.take(slice(e, None)),
                                 angle=angle.take(slice(e, None)))
        else:
            r = self._kernel(points.rulings, local, derivatives)
        cos_ends = angle.cos_beta[:e].reshape(len(SIDES), 2)
        nodes = slice(0, len(SIDES) * disc.nodes)
        grazing = self.breakpoints.grazing(
            r.exits.through[nodes], cos_ends, bracketed,
            lambda side, x: self._kernel(disc.points(side, x), local, False).exits.through)
        if grazing is not None:
            breaks = [np.union1d(b, g) for b, g in zip(breaks, grazing, strict=True)]
            r = self._kernel(disc.with_panels(breaks).rulings, local, derivatives)
        return r, breaks

    def _moving_ends(self, breaks: list[np.ndarray], local: np.ndarray) -> np.ndarray:
        """The gradient's boundary terms on a side that counts only end-leaving rulings.

        There the integrand jumps at the ruling through a corner (``0`` on the rulings
        that reach the edge, the ruling energy on those that leave by the end), and
        that ruling moves with the fold: by Leibniz's rule the integral's derivative
        gains ``+- e_R(s*) ds*/dc``, with ``ds*/dc = -(dh/dbeta) (dbeta/dc) / (dh/ds)``
        from the corner condition ``h(s*) = cross(corner - f(s*), e(s*)) = 0``
        (:mod:`foldopt.breakpoints`; ``dh/dbeta = sigma (corner - f) . e``).
        """
        disc = self.discretisation
        out = np.zeros(2 * self.basis.size)
        eps = 1e-7 * max(1.0, self.sheet.crease.length)
        corners = self.sheet.corner_array[:, :, 1]  # (side, end, 2)
        for k, counted in enumerate(self.counted):
            if counted != "ends" or not breaks[k].size:
                continue
            for x in breaks[k].tolist():
                pts = disc.points(np.full(4, k), x + eps * np.array([-2.0, -1.0, 1.0, 2.0]))
                r = self._kernel(pts, local, False)
                ends = r.exits.through[1:3] != EXIT_EDGE
                if ends[0] == ends[1]:
                    continue  # no jump: not a corner of the counted class
                j = 1 if ends[1] else 0  # the counted side of x
                # e_R(s*) from the counted side: extrapolated linearly from s* -+ eps and
                # s* -+ 2 eps (their values differ from it by eps de_R/ds, and that is
                # large where the rulings fan out across a short end panel)
                e_at = 2.0 * r.density[1 + j] - r.density[3 * j]
                sigma = SIGMAS[k]
                at = self._kernel(disc.points(np.array([k]), np.array([x])), local, True)
                sf, cf = at.side, at.crease
                theta = at.points.theta[0]
                f = at.points.start[0]
                ex = np.cos(theta + sigma * sf.beta[0])
                ey = np.sin(theta + sigma * sf.beta[0])
                rel = corners[k] - f  # both corners; the one the ruling runs through
                h = rel[:, 0] * ey - rel[:, 1] * ex
                rel = rel[int(np.argmin(np.abs(h)))]
                along = rel[0] * ex + rel[1] * ey
                dh_ds = ((cf.kappa_g[0] + sigma * sf.beta_prime[0]) * along
                         - (np.cos(theta) * ey - np.sin(theta) * ex))
                d_beta = to_local_inputs(cf, sigma, sf.d.beta)[:, 0]  # (5,)
                blocks = self.basis.local_jacobian_blocks(at.points.vander)[:, 0]  # (5, 2size)
                ds = -(sigma * along) * (d_beta @ blocks) / dh_ds
                out += (-1.0 if j == 1 else 1.0) * e_at * ds
        return out

    def _kernel(self, points: Points, local: np.ndarray, derivatives: bool) -> Rulings:
        return self._rulings_fn(self.sheet, points, points.local_values(local),
                                derivatives=derivatives)

    def crease_fields_at(self, s: np.ndarray, tau_coeffs: np.ndarray,
                         gamma_coeffs: np.ndarray,
                         matrices: list[np.ndarray] | None = None) -> CreaseFields:
        """Crease fields at any points (basis matrices built on the fly)."""
        crease = self.sheet.crease
        k = np.broadcast_to(crease.kappa_g(s), s.shape).astype(float)
        kp = np.broadcast_to(crease.kappa_g_prime(s), s.shape).astype(float)
        matrices = self.basis.matrices(s) if matrices is None else matrices
        return crease_fields(k, kp, matrices, tau_coeffs, gamma_coeffs)

    def rulings_at(self, s: np.ndarray, tau_coeffs: np.ndarray,
                   gamma_coeffs: np.ndarray) -> list[Rulings]:
        """The kernel at any crease points ``s``, per side (the result's output grid);
        points at an inflection get their limits (:func:`foldopt.kernel.limit_at_inflections`)."""
        local = self.basis.local_coefficients(np.asarray(tau_coeffs, dtype=float),
                                              np.asarray(gamma_coeffs, dtype=float))
        disc = self.discretisation

        def values_at(x: np.ndarray) -> np.ndarray:
            return (self.basis.vander(x) @ local).T

        out = []
        with np.errstate(all="ignore"):
            for k in range(len(SIDES)):
                points = disc.points(np.full(s.shape, k), s, exact=True)
                out.append(limit_at_inflections(
                    self.sheet, points, values_at, disc.inflections,
                    self._kernel(points, local, False),
                    lambda side, x: disc.points(side, x, exact=True)))
        return out
