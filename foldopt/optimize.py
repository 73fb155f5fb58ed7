"""Minimise the fold energy over the Legendre coefficients of ``tau`` and ``gamma``.

Modes [Badger 2019 Secs. 4.1-4.2; contract]:

- ``uniform``: ``gamma`` fixed, ``tau`` free, bending energy only.
- ``natural``: ``tau`` and ``gamma`` free, total energy [eq. 21].
- ``fixed``: no optimization, the energy of the given fields.

Constraints: ``upsilon_exit >= margin`` on every ruling of both sides
[eq. 22] and ``0 < gamma < pi`` at every node. At an inflection of the
crease (``kappa_g = 0``) the bending integrand behaves like
``|tau +- gamma'/2|^3 / |kappa_n|``, whose integral is infinite unless
``tau = 0`` and ``gamma' = 0`` there; those two linear conditions are imposed
as equality constraints (``docs/geometry.md``, inflections). SLSQP, with the objective, the
constraints and their exact derivatives (``EnergyModel.evaluate(...,
gradient=True)``) computed together once per point.
"""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize
from threadpoolctl import ThreadpoolController

from foldopt.closure import Closure, ClosureResidual
from foldopt.conventions import MODES
from foldopt.energy import GAMMA_MARGIN, EnergyModel, Evaluation  # noqa: F401 (the bound)
from foldopt.reach import ReachConstraint

#: The largest closure residual (rotation in rad, position in crease lengths) of a
#: converged closed fold.
CLOSURE_TOL = 1e-9
#: How far a start may sit outside a bound (a solution on a bound, used as a start).
START_TOL = 1e-9


@contextlib.contextmanager
def single_threaded_blas() -> Iterator[None]:
    """Run every BLAS loaded in the process (numpy's and scipy's OpenBLAS, MKL, ...) on
    one thread inside the block (through ``threadpoolctl``).

    SLSQP's subproblems are small dense ones (tens of variables, a few
    hundred constraints); BLAS threads make each iteration tens of times
    slower on a busy machine.
    """
    global _controller
    if _controller is None:  # finding the loaded libraries costs ~5 ms: once per process
        _controller = ThreadpoolController()
    with _controller.limit(limits=1, user_api="blas"):
        yield


_controller: ThreadpoolController | None = None


class InfeasibleStartError(ValueError):
    """The starting fold violates the constraints."""


class BasisTooSmallError(InfeasibleStartError):
    """More equality constraints than the basis has free coefficients."""


@dataclass(frozen=True)
class Solution:
    """Optimizer outcome."""

    tau_coeffs: np.ndarray
    gamma_coeffs: np.ndarray
    evaluation: Evaluation
    success: bool
    message: str
    iterations: int
    evaluations: int
    seconds: float


class _OutOfTime(Exception):
    """The time limit ran out inside an iteration (between two evaluations)."""


class Problem:
    """What SLSQP sees in one mode: the free variables, the scaled objective and the
    constraints with their exact derivatives, all from one shared evaluation per point.

    ``uniform`` frees the ``tau`` coefficients (``gamma`` fixed at the start),
    ``natural`` both. The equality constraints are ``tau = 0`` and ``gamma' = 0``
    at the inflections (``docs/geometry.md``).
    """

    def __init__(self, model: EnergyModel, mode: str, tau_start: np.ndarray,
                 gamma_start: np.ndarray, margin: float, scale: float, *,
                 closure: Closure | None = None, gauge: np.ndarray | None = None,
                 deadline: float | None = None, reach: ReachConstraint | None = None) -> None:
        self.model, self.mode, self.margin, self.scale = model, mode, margin, scale
        #: ``time.perf_counter()`` after which no new point is evaluated (``_OutOfTime``)
        self.deadline = deadline
        self.gamma_start = gamma_start
        self.closure = closure
        #: linear gauge rows on (tau, gamma) coefficients (a closed crease's free rotation)
        self.gauge = gauge
        #: the ruling angles that reach the edge of a wider target sheet (a widening step)
        self.reach = reach
        # the last point of each cache by its bytes (the point exactly; comparing bytes
        # costs a microsecond where np.array_equal costs tens, at every SLSQP callback)
        self._last_closure: tuple[bytes, ClosureResidual] | None = None
        self.size = tau_start.size
        self.x0 = tau_start if mode == "uniform" else np.concatenate([tau_start, gamma_start])
        self._last: tuple[bytes, Evaluation] | None = None
        V = model.matrices[0]
        rows = np.concatenate([np.zeros_like(V), V], axis=1)
        self._gamma_rows = np.concatenate([rows, -rows])

    def unpack(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(tau, gamma)`` coefficients of the free variables ``x``."""
        if self.mode == "uniform":
            return x, self.gamma_start
        return x[:self.size], x[self.size:]

    def at(self, x: np.ndarray) -> Evaluation:
        """One shared evaluation (energy, gradient, constraints) per point."""
        x = np.asarray(x, dtype=float)
        key = x.tobytes()
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        if self.deadline is not None and time.perf_counter() > self.deadline:
            raise _OutOfTime
        ev = self.model.evaluate(*self.unpack(x), gradient=True)
        self._last = (key, ev)
        return ev

    def feasible_energy(self, x: np.ndarray) -> float:
        """The energy at ``x``, or NaN where ``x`` is no fold: a ruling past its edge of
        regression (``upsilon_exit < 0``) or ``gamma`` outside its bounds. (An iterate
        may sit a little inside ``margin``: SLSQP restores it.)"""
        ev = self.at(x)
        g = self.model.inequalities(ev, 0.0)  # one crease or a pattern alike
        return float(ev.total) if np.all(g >= -START_TOL) else float("nan")

    def _select(self, columns: np.ndarray) -> np.ndarray:
        """Derivatives by [tau, gamma] coefficients -> by the free variables."""
        return columns[..., :self.size] if self.mode == "uniform" else columns

    def objective(self, x: np.ndarray) -> float:
        return self.at(x).total / self.scale

    def objective_gradient(self, x: np.ndarray) -> np.ndarray:
        return self._select(self.at(x).gradient) / self.scale

    def inequalities(self, x: np.ndarray) -> np.ndarray:
        return self.model.inequalities(self.at(x), self.margin)

    def inequalities_jacobian(self, x: np.ndarray) -> np.ndarray:
        return self._select(self.model.inequality_jacobian(self.at(x)))

    def equalities(self) -> np.ndarray | None:
        """The matrix ``A`` of the linear equality constraints ``A x = 0``, or None:
        ``tau = gamma' = 0`` at the inflections, and the gauge rows."""
        model = self.model
        rows = []
        if model.inflections.size:
            V, V1 = model.basis.matrices(model.inflections, derivatives=1)
            zero = np.zeros_like(V)
            rows.append(np.block([[V, zero], [zero, V1]]))
        if self.gauge is not None:
            rows.append(self.gauge)
        if not rows:
            return None
        A = self._select(np.concatenate(rows))
        return A[np.any(A != 0, axis=1)]  # uniform: the gamma' rows are gone

    def check_counts(self) -> None:
        """Refuse more equality constraints than free coefficients (SLSQP's native
        routine is driven past what it supports there, and can crash the process)."""
        A = self.equalities()
        later = self.model.equality_count
        rows = (0 if A is None else A.shape[0]) + (6 if self.closure is not None else 0) + later
        free = self.x0.size
        if rows < free:
            return
        n = self.model.inflections.size
        raise BasisTooSmallError(
            f"the crease has {n} inflection(s); foldopt sets tau = 0"
            + ("" if self.mode == "uniform" else " and gamma' = 0")
            + " at each (docs/geometry.md, inflections)"
            + (" and closes the fold (6 conditions)" if self.closure is not None else "")
            + (f", and on the pattern's later creases tau_side = 0 at theirs ({later} "
               f"conditions)" if later else "")
            + f": {rows} equality conditions, but the basis has only {free} free "
            f"coefficients; raise basis.degree until there are more than {rows}")

    def closure_at(self, x: np.ndarray) -> ClosureResidual:
        """The closure residuals and their Jacobian at ``x`` (cached per point)."""
        x = np.asarray(x, dtype=float)
        key = x.tobytes()
        if self._last_closure is not None and self._last_closure[0] == key:
            return self._last_closure[1]
        r = self.closure(*self.unpack(x), jacobian=True)
        self._last_closure = (key, r)
        return r

    def constraints(self) -> list[dict]:
        """The constraints in ``scipy.optimize.minimize``'s form."""
        out = [{"type": "ineq", "fun": self.inequalities, "jac": self.inequalities_jacobian}]
        A = self.equalities()
        if A is not None:
            out.append({"type": "eq", "fun": lambda x: A @ x, "jac": lambda x: A})
        if self.model.equality_count:  # a pattern's later inflections
            out.append({"type": "eq", "fun": lambda x: self.model.equalities(self.at(x)),
                        "jac": lambda x: self._select(self.model.equality_jacobian(
                            self.at(x)))})
        if self.closure is not None:
            out.append({"type": "eq", "fun": lambda x: self.closure_at(x).residual,
                        "jac": lambda x: self._select(self.closure_at(x).jacobian)})
        if self.reach is not None and self.reach.active:
            out.append({"type": "ineq", "fun": lambda x: self.reach.values(*self.unpack(x)),
                        "jac": lambda x: self._select(self.reach.jacobian(*self.unpack(x)))})
        return out


def solve(
    model: EnergyModel,
    *,
    mode: str,
    tau_coeffs: np.ndarray,
    gamma_coeffs: np.ndarray,
    margin: float = 1e-3,
    maxiter: int = 300,
    ftol: float = 1e-12,
    callback: Callable[[int, float], None] | None = None,
    closure: Closure | None = None,
    gauge: np.ndarray | None = None,
    start_margin: float | None = None,
    time_limit: float | None = None,
    reach: ReachConstraint | None = None,
) -> Solution:
    """Minimise the energy of ``model`` from the given start.

    Parameters
    ----------
    model : EnergyModel
    mode : "natural", "uniform" or "fixed"
    tau_coeffs, gamma_coeffs : arrays
        The start (uniform: ``gamma_coeffs`` stays fixed; fixed: both do).
    margin : float
        Required ``upsilon_exit`` on every ruling.
    maxiter, ftol : SLSQP's iteration limit and tolerance.
    callback : called as ``callback(iteration, energy)`` after each iteration; the
        energy is NaN where the iterate is no fold (SLSQP's iterates may pass an edge
        of regression on the way; energies there mean nothing), see
        :meth:`Problem.feasible_energy`.
    closure : for a closed crease, the closure residuals (six equality
        constraints; :mod:`foldopt.closure`); the start must be closed.
    gauge : linear equality rows on ``concatenate([tau, gamma])`` that fix a free
        symmetry (the rotation of a circle along itself).
    time_limit : seconds after which the optimizer stops (the last iterate is
        returned, not converged).
    start_margin : the ``upsilon_exit`` the start must have (default ``margin``);
        a continuation step may start below the margin (SLSQP restores it), but
        never at or past an edge of regression.
    reach : during a widening, the ruling angles that reach the edge of the target
        sheet (:mod:`foldopt.reach`), inequality constraints with their exact
        derivatives; the start may be outside them (SLSQP restores them), the end
        counts as feasible only inside.

    Raises
    ------
    InfeasibleStartError
        If the start violates the constraints (except in ``fixed`` mode,
        where the energy of the given fields is reported as it is).
    """
    if mode not in MODES:
        raise ValueError(f"fold.mode: unknown mode {mode!r}; expected one of {MODES}")
    tau_start = np.asarray(tau_coeffs, dtype=float).copy()
    gamma_start = np.asarray(gamma_coeffs, dtype=float).copy()
    t_begin = time.perf_counter()
    evals_before = model.evaluations
    start = model.evaluate(tau_start, gamma_start)
    if mode == "fixed":  # the given fields must be a fold that exists
        violated = model.inequalities(start, 0.0)
        if not np.all(np.isfinite(violated)) or violated.min() < -START_TOL:
            raise InfeasibleStartError(model.describe_violation(start, 0.0, "given"))
        return Solution(tau_start, gamma_start, start, True, "fixed fields: no optimization",
                        0, model.evaluations - evals_before, time.perf_counter() - t_begin)
    required = margin if start_margin is None else start_margin
    violated = model.inequalities(start, required)
    if not np.all(np.isfinite(violated)) or violated.min() < -START_TOL:
        raise InfeasibleStartError(model.describe_violation(start, required))
    problem = Problem(model, mode, tau_start, gamma_start, margin,
                      max(abs(start.total), 1e-12), closure=closure, gauge=gauge,
                      deadline=None if time_limit is None else t_begin + time_limit,
                      reach=reach)
    problem.check_counts()
    iteration = [0]
    timed_out = [False]
    last_x = [problem.x0]  # the last iterate (the start before the first)

    def on_iteration(xk):
        iteration[0] += 1
        last_x[0] = np.array(xk, dtype=float)
        if callback is not None:
            callback(iteration[0], problem.feasible_energy(xk))
        if time_limit is not None and time.perf_counter() - t_begin > time_limit:
            timed_out[0] = True
            raise StopIteration

    with single_threaded_blas():
        try:
            res = minimize(problem.objective, problem.x0, jac=problem.objective_gradient,
                           method="SLSQP", constraints=problem.constraints(),
                           options={"maxiter": maxiter, "ftol": ftol}, callback=on_iteration)
            x_end, nit, converged = np.asarray(res.x, dtype=float), int(res.nit), bool(res.success)
            message = str(res.message)
        except _OutOfTime:  # inside an iteration (a line search): keep the last iterate
            timed_out[0] = True
            x_end, nit, converged, message = last_x[0], iteration[0], False, ""
    tau_c, gamma_c = problem.unpack(x_end)
    final = model.evaluate(tau_c, gamma_c)
    feasible = bool(np.all(model.inequalities(final, margin) >= -1e-9))
    if reach is not None and reach.active:
        feasible = feasible and bool(np.all(reach.values(tau_c, gamma_c) >= -1e-9))
    if closure is not None:
        r_end = closure(tau_c, gamma_c)
    closed = closure is None or (np.abs(r_end.residual).max() <= CLOSURE_TOL
                                 and r_end.rotation <= CLOSURE_TOL)
    success = converged and feasible and closed and np.isfinite(final.total)
    if timed_out[0]:
        success = False
        message = (f"time limit reached: stopped after {iteration[0]} iterations and "
                   f"{time.perf_counter() - t_begin:.0f} s ({time_limit:.4g} s of "
                   f"solver.time_limit were left when this solve began); the fold written "
                   f"is the last iterate")
    if converged and not feasible:
        message += f"; but the end point violates the constraints (min upsilon_exit " \
                   f"{final.min_upsilon:.3g} < margin {margin:g})"
    if converged and not closed:
        r = closure(tau_c, gamma_c)
        message += (f"; but the fold does not close (rotation {r.rotation:.3g} rad, "
                    f"position {r.position:.3g} of the length)")
    return Solution(
        tau_c.copy(), gamma_c.copy(), final, success, message, nit,
        model.evaluations - evals_before, time.perf_counter() - t_begin,
    )
