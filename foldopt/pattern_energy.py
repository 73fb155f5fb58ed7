"""The energy of a crease pattern, as a function of its first crease's fields.

``docs/multi-crease.md`` (several creases): folding one crease folds the rest. The
free fields are those of crease 0 (``tau_0``, ``gamma_0``); each next crease's
series follow from the strip before it (:mod:`foldopt.strips`, propagation),
and the energy is the sum over the creases of their single-crease energies
(:class:`~foldopt.energy.EnergyModel` on each crease's own sheet) [eqs. 19-21]:

- crease 0: both sides (its left side is the inner band);
- crease ``k >= 1``: its right side (the strip to ``C_k+1``, or the outer band),
  and of its left side only the rulings that leave by an end (the corners of the
  strip before it that no ruling of ``C_k-1`` covers; the rest of that strip is
  ``C_k-1``'s right side, counted there);
- every crease's crease energy, with its own ``K`` and ``gamma0``.

Constraints: ``upsilon_exit >= margin`` on every counted ruling, each
crease's fold angle in ``(0, pi)`` with the sign its mountain/valley assignment
asks (``signs[k] gamma_k``), and at the inflections of the later creases of an open
pattern, their right side's ``tau_side = 0`` (:meth:`PatternModel.equalities`).
Exact gradients by the chain rule through the propagation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from foldopt.basis import Basis, FourierBasis, LegendreBasis
from foldopt.closure import Closure
from foldopt.conventions import EXIT_EDGE, SIDES, SIGMAS
from foldopt.crease import SheetError
from foldopt.energy import GAMMA_MARGIN, EnergyModel, Evaluation
from foldopt.pattern import Pattern
from foldopt.quadrature import gauss_legendre, periodic_trapezoid
from foldopt.strips import Propagated, TooFewArrivals, arrivals, propagate


def pattern_basis(pattern: Pattern, k: int, degree: int) -> Basis:
    """The basis of crease ``k``'s fields: Fourier on closed creases, Legendre on open."""
    c = pattern.creases[k]
    return FourierBasis(c.s0, c.s1, degree) if c.closed else LegendreBasis(c.s0, c.s1, degree)


#: The rulings that carry a crease's fold to the next: this many per quadrature node
#: (where rulings fan out across a strip few arrive, and the next crease's fields
#: vary quickly there).
FIT_DENSITY = 4


#: The largest degree of a propagated crease's series, or ``None``: no limit but the fit
#: points'. A knob for experiments (``docs/hat_series.py --propagated-max``,
#: ``docs/dev/propagation.md``), not a spec setting.
PROPAGATED_DEGREE_MAX: int | None = None

#: The propagated degrees a closed pattern is solved at (:func:`propagated_degrees`):
#: from this many times crease 0's degree ...
PROPAGATED_FIRST = 2.5
#: ... up in steps of this many times crease 0's degree (at least 1) to
#: :func:`propagated_degree`'s.
PROPAGATED_STEP = 0.5


def propagated_degree(degree: int, nodes: int, closed: bool) -> int:
    """The degree of a propagated crease's series: four times crease 0's, with at least
    four fit points (:data:`FIT_DENSITY` rulings per node) per coefficient (and at most
    :data:`PROPAGATED_DEGREE_MAX`, when set)."""
    points = FIT_DENSITY * nodes
    most = (points // 4 - 1) // 2 if closed else points // 4 - 1
    if PROPAGATED_DEGREE_MAX is not None:
        most = min(most, PROPAGATED_DEGREE_MAX)
    return max(degree, min(4 * degree, most))


def propagated_degrees(degree: int, nodes: int, closed: bool) -> list[int]:
    """The propagated degrees a pattern is solved at, in order: one, the full
    :func:`propagated_degree`, for an open pattern; for a closed one from
    :data:`PROPAGATED_FIRST` times crease 0's degree up to the full one
    in steps of :data:`PROPAGATED_STEP` times it (both rounded up; a last step shorter
    than half of one is left out) up to the full one
    (:func:`foldopt.continuation.raise_propagated_degree` keeps the highest whose circles
    close better than the one before).

    Why: a harmonic ``n`` of crease ``k`` reaches crease ``k + 1`` amplified like ``n^2``
    (:func:`smoothing_penalty`), so the harmonics a propagated circle can carry fall with
    every strip crossed. On the Bauhaus hat (degree 6, 64 nodes,
    ``docs/dev/propagation.md``) degree 24 is the converged fold of 4 circles, and from 6
    circles on no fold at 24 closes (seam gap 5e-2 and more), where 15 closes to 3e-3.
    """
    full = propagated_degree(degree, nodes, closed)
    if not closed:
        return [full]
    first = min(full, max(degree, math.ceil(PROPAGATED_FIRST * degree)))
    step = max(1, math.ceil(PROPAGATED_STEP * degree))
    # no step shorter than half of one to the full degree
    return [*(n for n in range(first, full, step) if n == first or full - n >= step / 2),
            full]


#: The smoothness penalty of a propagated closed crease's fit (:func:`smoothing_penalty`):
#: the harmonic it halves, as a fraction of the series' degree, and how steeply it cuts
#: above (the penalty grows like ``n^(2 ORDER)``). ``SMOOTHING_CUTOFF = None``: no penalty
#: (the plain least-squares fit, as before).
SMOOTHING_CUTOFF: float | None = 2.0 / 3.0
SMOOTHING_ORDER = 4


def smoothing_penalty(basis: Basis, ratio: float) -> np.ndarray | None:
    """The penalty per coefficient of a propagated closed crease's fit
    (:func:`foldopt.strips.propagate`); ``None`` (the plain fit) on open creases.

    Why: propagation across a strip loses derivatives (the next crease's fold angle
    takes the strip's principal curvature, which takes ``gamma''`` of the crease before,
    and its torsion ``gamma'`` of that), so a harmonic ``n`` of crease ``k`` arrives at
    crease ``k + 1`` amplified roughly like ``n^2``. Measured on the converged 4-circle
    hat (degree 6, ``docs/multi-crease.md``): crease 2's harmonics 16-24 (~2e-3) arrive
    at crease 3 some 30 times larger, and the outermost crease ripples; the data
    arriving there ripples itself (it is no artefact of the fit: more fit points change
    nothing), and a higher degree makes it worse (degree 31: +4 % energy; degree 48: an
    edge of regression inside the last strip). So the fit is regularised: a Tikhonov
    penalty ``sum_n P_n c_n^2``, ``P_n = g_n ratio (n / n_c)^(2 ORDER)`` (``g_n = int
    phi_n^2`` over the crease, ``ratio`` the length of the crease before over this one's,
    as the fit's weights are that crease's quadrature weights), which damps harmonic
    ``n`` by about ``1 / (1 + (n / n_c)^(2 ORDER))``: one half at ``n_c = SMOOTHING_CUTOFF
    * degree`` (16 for the hat's 24), by 2 % at 10, and the low harmonics stay as fitted.
    The hat's propagated fields are then no longer compatible with the strip before to
    round-off (the fit's residual), but to the size of the ripple removed.

    Open creases (curved pleats) keep the plain fit: their fields hardly ripple, they
    solve without it, and their compatibility holds to 1e-6
    (``tests/test_multi_crease_independent.py``).
    """
    if not SMOOTHING_CUTOFF or not isinstance(basis, FourierBasis):
        return None
    length = basis.s1 - basis.s0
    n = np.concatenate([[0], np.repeat(np.arange(1, basis.modes + 1), 2)])
    gram = np.where(n == 0, length, length / 2)
    return gram * ratio * (n / (SMOOTHING_CUTOFF * basis.degree)) ** (2 * SMOOTHING_ORDER)


@dataclass(frozen=True)
class PatternEvaluation:
    """One point of crease 0's coefficient space: every crease's evaluation, its
    coefficients, and ``d (coefficients of crease k) / d x`` (``x`` crease 0's)."""

    evaluations: tuple[Evaluation, ...]
    coefficients: tuple[tuple[np.ndarray, np.ndarray], ...]
    chains: tuple[np.ndarray, ...]
    propagated: tuple[Propagated, ...]
    total: float
    gradient: np.ndarray | None
    signs: tuple[int, ...]
    masks: tuple[np.ndarray, ...] = field(repr=False, default=())

    @property
    def crease(self):
        """Crease 0's fields at its nodes (what a single crease's evaluation gives)."""
        return self.evaluations[0].crease

    @property
    def min_upsilon(self) -> float:
        return float(min(np.min(u[m], initial=np.inf) for u, m in
                         zip(self._upsilons(), self.masks, strict=True)))

    def _upsilons(self) -> list[np.ndarray]:
        return [ev.upsilon_exit[name] for ev in self.evaluations for name in SIDES]

    @property
    def bending(self) -> dict[str, float]:
        """Bending per crease and side, ``"k/left"`` ... (what counts)."""
        return {f"{k}/{name}": v for k, ev in enumerate(self.evaluations)
                for name, v in ev.bending.items()}

    @property
    def crease_energy(self) -> float:
        return float(sum(ev.crease_energy for ev in self.evaluations))


class PatternModel:
    """The energy of a :class:`~foldopt.pattern.Pattern` (see the module docstring).

    Parameters
    ----------
    pattern : the flat creases, their sheets and links.
    degree : the degree of crease 0's series (Legendre; Fourier harmonics): the unknowns.
    nodes : quadrature nodes per crease.
    crease_energy : include the creases' energies (natural, fixed) or not (uniform).
    propagated : the degree of the later creases' series (default
        :func:`propagated_degree`'s).

    The later creases' series are fitted, not free: they take a higher degree
    (:func:`propagated_degree`) at no cost in unknowns, so that the fit follows
    what the strip gives (the propagated fields are not in crease 0's degree).
    """

    def __init__(self, pattern: Pattern, *, degree: int, nodes: int,
                 crease_energy: bool = True, propagated: int | None = None) -> None:
        self.pattern = pattern
        m = pattern.count
        if propagated is None:
            propagated = propagated_degree(degree, nodes, pattern.closed)
        #: the degree of the later creases' series
        self.propagated = propagated
        self.models = [
            EnergyModel(pattern.sheets[k], basis=pattern_basis(
                pattern, k, degree if k == 0 else propagated),
                nodes=nodes, K=pattern.K[k], gamma0=pattern.gamma0[k],
                crease_energy=crease_energy, counted=("all" if k == 0 else "ends", "all"))
            for k in range(m)]
        first = self.models[0]
        self.basis = first.basis
        self.inflections = first.inflections
        self.s, self.weights = first.s, first.weights
        self.matrices = first.matrices
        for k, model in enumerate(self.models):
            if model.inflections.size and pattern.closed:
                raise SheetError(f"crease {k} has inflections (kappa_g = 0 at s = "
                                 f"{model.inflections[0]:.4g}): a closed pattern of several "
                                 f"creases needs creases that turn one way; open patterns of "
                                 f"creases with inflections fold, closed ones are not "
                                 f"supported yet")
        #: per later crease with inflections, the rows giving its right (free) side's
        #: ``tau_side = tau + sigma gamma' / 2`` there from its coefficients
        #: (:meth:`equalities`)
        self._inflection_rows = []
        for k, model in enumerate(self.models[1:], start=1):
            if model.inflections.size:
                V, V1 = model.basis.matrices(model.inflections, derivatives=1)
                self._inflection_rows.append(
                    (k, np.concatenate([V, 0.5 * SIGMAS[1] * V1], axis=1)))
        self.evaluations = 0
        self._closures: list[Closure | None] | None = None  # built by seam_gaps
        #: per crease but the last, the right rulings that carry its fold to the next
        #: (FIT_DENSITY per node), their weights, and d(local inputs)/d(coefficients)
        self._carriers = []
        for mdl in self.models[:-1]:
            crease = mdl.sheet.crease
            count = FIT_DENSITY * mdl.s.size
            if crease.closed:
                s, w = periodic_trapezoid(crease.s0, crease.s1, count)
            else:
                s, w = gauss_legendre(crease.s0, crease.s1, count)
            pts = mdl.discretisation.points(np.ones(count, dtype=int), s, w, exact=True)
            self._carriers.append((pts, w, mdl.basis.local_jacobian_blocks(pts.vander)))
        #: per crease after the first, the smoothness penalty of its fit
        self._penalties = [
            smoothing_penalty(self.models[k].basis,
                              pattern.creases[k - 1].length / pattern.creases[k].length)
            for k in range(1, m)]

    def evaluate(self, tau_coeffs: np.ndarray, gamma_coeffs: np.ndarray, *,
                 gradient: bool = False) -> PatternEvaluation:
        """Every crease's evaluation (crease ``k + 1``'s series propagated from crease
        ``k``'s), the total energy and, with ``gradient``, its gradient by crease 0's
        ``concatenate([tau, gamma])``."""
        self.evaluations += 1
        size0 = self.basis.size
        coeffs = [(np.asarray(tau_coeffs, dtype=float), np.asarray(gamma_coeffs, dtype=float))]
        chains = [np.eye(2 * size0)]
        evs, props, masks = [], [], []
        grad = np.zeros(2 * size0) if gradient else None
        total = 0.0
        last = len(self.models) - 1
        for k, model in enumerate(self.models):
            # the derivatives are needed to go on to the next crease, not only for the gradient
            ev = model.evaluate(*coeffs[k], gradient=gradient or k < last)
            evs.append(ev)
            total += ev.total
            if gradient:
                grad += ev.gradient @ chains[k]
            counted = ev.rulings.exits.through[:2 * model.s.size]
            n = model.s.size
            left = np.ones(n, dtype=bool) if k == 0 else counted[:n] != EXIT_EDGE
            masks += [left, np.ones(n, dtype=bool)]
            if k < last:
                pts, w, blocks = self._carriers[k]
                local = model.basis.local_coefficients(*coeffs[k])
                with np.errstate(all="ignore"):
                    right = model._kernel(pts, local, True)
                nxt = self.models[k + 1]
                arr = arrivals(right, w, self.pattern.links[k], self.pattern.creases[k + 1])
                try:
                    prop = propagate(arr, nxt.basis, blocks, self._penalties[k])
                except TooFewArrivals as exc:
                    raise SheetError(
                        f"creases {k} and {k + 1}: only {exc.arrived} of the "
                        f"{pts.size} rulings of crease {k} that carry its fold reach crease "
                        f"{k + 1} (its series needs {exc.needed}); the others leave the "
                        f"strip by its ends or meet before it: make creases.spacing "
                        f"smaller, or the creases longer") from None
                props.append(prop)
                coeffs.append((prop.tau, prop.gamma))
                chains.append(prop.jacobian @ chains[k])
        return PatternEvaluation(tuple(evs), tuple(coeffs), tuple(chains), tuple(props),
                                 float(total), grad, self.pattern.signs, tuple(masks))

    def seam_gaps(self, ev: PatternEvaluation) -> np.ndarray:
        """Per crease, how far its folded 3-D curve misses closing: ``|X(L) - X(0)|``
        integrated from its own fields (:class:`~foldopt.closure.Closure`), in the
        pattern's units; NaN for an open crease.

        Crease 0 closes by a constraint of the solve; a later circle closes only as well
        as its series follows the strip before it (the exact propagation of a closed
        crease closes), so its gap measures the propagation's error without the
        optimizer (:func:`foldopt.continuation.raise_propagated_degree`)."""
        if self._closures is None:
            self._closures = [Closure(m.sheet.crease, m.basis) if m.sheet.crease.closed
                              else None for m in self.models]
        return np.array([np.nan if c is None else
                         c(*coeffs).position * c.crease.length
                         for c, coeffs in zip(self._closures, ev.coefficients, strict=True)])

    # ----------------------------------------------------------------------------------
    # The optimizer's view (foldopt.optimize.Problem)
    # ----------------------------------------------------------------------------------

    def inequalities(self, ev: PatternEvaluation, margin: float) -> np.ndarray:
        """Per crease: ``upsilon_exit - margin`` on the counted rulings of each side (1
        where a ruling does not count), then ``sign gamma - GAMMA_MARGIN`` and
        ``pi - GAMMA_MARGIN - sign gamma`` at the nodes; all >= 0."""
        out = []
        for k, e in enumerate(ev.evaluations):
            for j, name in enumerate(SIDES):
                mask = ev.masks[2 * k + j]
                out.append(np.where(mask, e.upsilon_exit[name] - margin, 1.0))
            g = ev.signs[k] * e.crease.gamma
            out += [g - GAMMA_MARGIN, (np.pi - GAMMA_MARGIN) - g]
        return np.concatenate(out)

    def inequality_jacobian(self, ev: PatternEvaluation) -> np.ndarray:
        rows = []
        for k, (e, model) in enumerate(zip(ev.evaluations, self.models, strict=True)):
            chain = ev.chains[k]
            for j, name in enumerate(SIDES):
                mask = ev.masks[2 * k + j]
                rows.append(np.where(mask[:, None], e.upsilon_jacobian[name] @ chain, 0.0))
            V = model.matrices[0]
            size = model.basis.size
            g_rows = ev.signs[k] * (V @ chain[size:])
            rows += [g_rows, -g_rows]
        return np.concatenate(rows)

    def equalities(self, ev: PatternEvaluation) -> np.ndarray | None:
        """At each inflection of a later crease, its right side's ``tau_side`` (to be 0),
        or None if no later crease has inflections.

        Crease 0 gets ``tau = gamma' = 0`` at its inflections as linear conditions
        (:class:`foldopt.optimize.Problem`; ``docs/geometry.md``, inflections). A later
        crease's left ``tau_side`` vanishes there by itself (the strip's rulings cross
        it where ``kappa_n = 0``), but its right one is ``-gamma_k'``, which nothing
        holds at 0: its rulings there turn along the crease, and beside the
        inflection they run back across it (an open crease's sheet has no boundary
        there, ``v_exit = 0``), so energy and gradient would be wrong. These
        conditions are nonlinear in crease 0's coefficients (through the propagation).
        """
        if not self._inflection_rows:
            return None
        return np.concatenate([R @ np.concatenate(ev.coefficients[k])
                               for k, R in self._inflection_rows])

    def equality_jacobian(self, ev: PatternEvaluation) -> np.ndarray:
        """The Jacobian of :meth:`equalities` by crease 0's ``concatenate([tau, gamma])``."""
        return np.concatenate([R @ ev.chains[k] for k, R in self._inflection_rows])

    @property
    def equality_count(self) -> int:
        """How many conditions :meth:`equalities` gives."""
        return sum(R.shape[0] for _, R in self._inflection_rows)

    def describe_violation(self, ev: PatternEvaluation, margin: float,
                           which: str = "starting") -> str:
        for k, (e, model) in enumerate(zip(ev.evaluations, self.models, strict=True)):
            for j, name in enumerate(SIDES):
                mask = ev.masks[2 * k + j]
                u = np.where(mask, e.upsilon_exit[name], np.inf)
                if not np.all(np.isfinite(u[mask])) or u.min() < margin:
                    i = int(np.nanargmin(u))
                    return (f"the {which} fold is infeasible: on crease {k}'s {name} side the "
                            f"ruling at s = {model.s[i]:.6g} reaches its edge of regression "
                            f"inside the sheet (upsilon_exit = {u[i]:.3g} < margin "
                            f"{margin:g}); start from another fold, or narrow that strip")
            g = ev.signs[k] * e.crease.gamma
            if g.min() < GAMMA_MARGIN or g.max() > np.pi - GAMMA_MARGIN:
                i = int(np.argmin(np.minimum(g - GAMMA_MARGIN, np.pi - GAMMA_MARGIN - g)))
                what = "the other way" if g[i] < 0 else "past pi"
                return (f"the {which} fold is infeasible: crease {k} folds {what} at "
                        f"s = {model.s[i]:.6g} (gamma = {e.crease.gamma[i]:.4g}, its "
                        f"assignment asks {'+' if ev.signs[k] > 0 else '-'}): the strip "
                        f"before it bends it so; change the mountain/valley assignment or "
                        f"the spacing")
        return f"the {which} fold is infeasible"
