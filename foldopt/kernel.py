"""The ruling kernel: from the local inputs of crease points to their rulings' energy.

One pure chain, the same for every caller (the energy and its gradient, the
result's fields on the output grid, the breakpoint searches)::

    local inputs (tau, tau', gamma, gamma', gamma'') at a point
      -> crease fields   kappa_n = kappa_g tan(gamma/2), kappa_n'          [eq. 3]
      -> side fields     beta, beta', 1/v0, kappa_p, kappa_p^2 sin(beta)    [eqs. 3, 7, 13]
      -> exit            v_exit: where the ruling leaves the flat sheet     [eqs. 15-18]
      -> ruling length   l = int_0^v_exit dv / Upsilon = -v0 log(1 - v_exit/v0)   [eq. 19]
      -> density         e_R = kappa_p^2 sin(beta) l                        [eq. 23]
         and upsilon     Upsilon_exit = 1 - v_exit / v0                     [eqs. 11, 22]

With ``derivatives=True`` every step also returns its exact derivative, next
to the value it differentiates (:mod:`foldopt.fields` for the fields,
:func:`foldopt.domain.exits` for ``d v_exit / d beta``, :func:`ruling_length`
here), and the kernel carries ``e_R`` and ``Upsilon_exit`` back to the five
local inputs. The inner integral over ``v`` is in closed form because
``kappa_p(s, v) = kappa_p(s) / Upsilon`` and ``dA = sin(beta) Upsilon ds dv``.
"""

from __future__ import annotations

import contextlib
import importlib.util
import logging
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from types import ModuleType

import numpy as np

from foldopt.crease import Sheet
from foldopt.discretisation import Points
from foldopt.domain import Exits, exits
from foldopt.fields import (
    CreaseFields,
    RulingAngle,
    SideFields,
    crease_fields_from_values,
    side_fields,
    to_local_inputs,
)

#: ``1 - v_exit / v0`` below which ``l`` is continued by its quadratic Taylor
#: polynomial, so that infeasible trial points give large finite energies.
UPSILON_FLOOR = 1e-6


def ruling_length(v_exit: np.ndarray, inv_v0: np.ndarray, *, derivatives: bool = False
                  ) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """``l = int_0^v_exit dv / (1 - v / v0) = -v0 log(1 - v_exit / v0)`` [eq. 19], and with
    ``derivatives`` its exact partial derivatives ``dl/dv_exit``, ``dl/d(1/v0)``.

    Evaluated as ``l = v_exit g(x)``, ``x = v_exit / v0``, ``g = -log1p(-x) / x``,
    which tends to ``v_exit`` for a cylinder (``|v0| -> inf``); beyond the edge
    of regression (``x -> 1``) ``h(x) = x g(x) = -log(1 - x)`` is continued by
    its quadratic Taylor polynomial and stays finite. Derivatives:
    ``dl/dv_exit = h'(x)`` and ``dl/d(1/v0) = v_exit^2 g'(x)``, ``g' = (h' - g) / x``.
    """
    x = v_exit * inv_v0
    xc = 1.0 - UPSILON_FLOOR
    small = np.abs(x) < 1e-6
    beyond = x >= xc
    if not (small.any() or beyond.any()):  # the common case: l = -v0 log(1 - x)
        length = -np.log1p(-x) / inv_v0
        if not derivatives:
            return length, None, None
        h_prime = 1.0 / (1.0 - x)
        return length, h_prime, v_exit * v_exit * ((h_prime - length / v_exit) / x)
    xs = np.where(small | beyond, 0.5, x)
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        g = np.where(small, 1.0 + x / 2.0 + x * x / 3.0, -np.log1p(-xs) / xs)
        dx = x - xc
        h = -np.log1p(-xc) + dx / UPSILON_FLOOR + 0.5 * dx * dx / UPSILON_FLOOR**2
        g = np.where(beyond, h / np.where(x == 0, 1.0, x), g)
    length = v_exit * g
    if not derivatives:
        return length, None, None
    h_prime = np.where(beyond, 1.0 / UPSILON_FLOOR + (x - xc) / UPSILON_FLOOR**2,
                       1.0 / (1.0 - np.where(beyond, 0.0, x)))
    g = length / np.where(v_exit == 0, 1.0, v_exit)
    g_prime = np.where(small, 0.5 + 2.0 * x / 3.0, (h_prime - g) / np.where(small, 1.0, x))
    return length, h_prime, v_exit * v_exit * g_prime


@dataclass(frozen=True)
class Rulings:
    """What the kernel gives for a set of :class:`~foldopt.discretisation.Points`.

    ``d_density`` and ``d_upsilon``: derivatives of ``density`` and ``upsilon``
    by the five local inputs at each point, ``(5, n)`` (with ``derivatives``).
    """

    points: Points
    crease: CreaseFields
    side: SideFields
    exits: Exits
    length: np.ndarray
    #: ruling energy ``e_R = kappa_p^2 sin(beta) l`` per unit crease length [eq. 23]
    density: np.ndarray
    #: ``Upsilon`` at the exit point [eq. 11]
    upsilon: np.ndarray
    d_density: np.ndarray | None = None
    d_upsilon: np.ndarray | None = None

    def take(self, index: np.ndarray | slice) -> Rulings:
        """The rulings of some of the points."""
        p = self.points
        points = Points(p.side[index], p.vander[index], p.data[:, index])
        d = (None, None) if self.d_density is None else (self.d_density[:, index],
                                                          self.d_upsilon[:, index])
        return Rulings(points, self.crease.take(index), self.side.take(index),
                       self.exits.take(index), self.length[index], self.density[index],
                       self.upsilon[index], *d)


def rulings(sheet: Sheet, points: Points, values: np.ndarray, *, derivatives: bool = False,
            crease: CreaseFields | None = None, angle: RulingAngle | None = None,
            side: SideFields | None = None) -> Rulings:
    """Run the chain of the module docstring on ``points``.

    Parameters
    ----------
    sheet : the flat sheet (its boundary gives the exits).
    points : the crease points (sides as a column).
    values : the local inputs at the points, ``(5, n)``
        (:meth:`~foldopt.discretisation.Points.local_values`).
    derivatives : also the derivatives by the local inputs.
    crease, angle, side : the crease fields, ruling angles or side fields at
        ``points`` when already known (they are reused, not recomputed).
    """
    cf = crease if crease is not None else crease_fields_from_values(
        points.kappa_g, points.kappa_g_prime, *values)
    sigma = points.sigma
    sf = side if side is not None else side_fields(cf, sigma, angle=angle,
                                                   derivatives=derivatives)
    ex = exits(sheet, points.side, points.s, sf.beta, points.theta, points.start,
               edge_at_s=points.edge_at_s)
    length, dl_dv, dl_dq = ruling_length(ex.v_exit, sf.inv_v0, derivatives=derivatives)
    density = sf.kappa_p_sq_sin_beta * length
    upsilon = 1.0 - ex.v_exit * sf.inv_v0
    if not derivatives:
        return Rulings(points, cf, sf, ex, length, density, upsilon)
    d, dv = sf.d, ex.dv_dbeta
    # by the intermediates (kappa_n, kappa_n', tau_side, tau_side'), then to the inputs
    d_density = (d.kappa_p_sq_sin_beta * length
                 + sf.kappa_p_sq_sin_beta * (dl_dv * dv * d.beta + dl_dq * d.inv_v0))
    d_upsilon = -(dv * sf.inv_v0 * d.beta + ex.v_exit * d.inv_v0)
    both = to_local_inputs(cf, sigma, np.array([d_density, d_upsilon]).swapaxes(0, 1))
    return Rulings(points, cf, sf, ex, length, density, upsilon, both[:, 0], both[:, 1])


#: Points closer than this (times the crease's length) to an inflection take their
#: side fields from :func:`limit_at_inflections`.
INFLECTION_NEAR = 1e-5
#: ... interpolated from points this far (times the length) apart around it.
INFLECTION_STENCIL = 2e-4


def limit_at_inflections(sheet: Sheet, points: Points, values_at: Callable[[np.ndarray],
                         np.ndarray], inflections: np.ndarray, rulings_: Rulings,
                         points_at: Callable[[np.ndarray, np.ndarray], Points]) -> Rulings:
    """``rulings_`` with the side fields of points at (or within round-off of) an
    inflection replaced by their limit.

    At an inflection ``kappa_n = 0``, and the optimizer makes ``tau_side = 0``
    there too (``docs/geometry.md``, inflections), so ``cot beta = tau_side /
    kappa_n`` is 0/0: evaluated there, ``beta``, ``1/v0`` and ``kappa_p`` are
    round-off. Their limits exist (``beta`` tends to ``arccot(tau_side' /
    kappa_n')``, and every field is smooth through the inflection), so each
    such point gets the cubic through the fields at ``s_i -+ h``, ``s_i -+ 2 h``
    (``h`` = :data:`INFLECTION_STENCIL` of the length; interpolation error
    ``~h^4``), and its exit, length, density and ``upsilon`` are computed from
    those fields. ``values_at(s)`` gives the local inputs at any ``s``;
    ``points_at(side, s)`` the points.
    """
    crease = sheet.crease
    length = crease.length
    s = points.s
    if inflections.size == 0:
        return rulings_
    gap = s[:, None] - inflections[None, :]
    nearest = np.abs(gap).argmin(axis=1)
    offset = gap[np.arange(s.size), nearest]
    near = np.abs(offset) < INFLECTION_NEAR * length
    if not near.any():
        return rulings_
    h = INFLECTION_STENCIL * length
    steps = np.array([-2.0, -1.0, 1.0, 2.0]) * h
    index = np.flatnonzero(near)
    centre = inflections[nearest[index]]
    x = (centre[:, None] + steps[None, :]).ravel()
    inside = (x > crease.s0) & (x < crease.s1)
    if not inside.all():  # an inflection within 2 h of an end: leave those points as they are
        keep = inside.reshape(-1, 4).all(axis=1)
        index, centre = index[keep], centre[keep]
        x = (centre[:, None] + steps[None, :]).ravel()
        if index.size == 0:
            return rulings_
    stencil_side = np.repeat(points.side[index], 4)
    around = points_at(stencil_side, x)
    cf_a = crease_fields_from_values(around.kappa_g, around.kappa_g_prime, *values_at(x))
    sf_a = side_fields(cf_a, around.sigma)
    # Lagrange weights of the four stencil points at each near point
    u = (s[index] - centre)[:, None]
    weights = np.ones((index.size, 4))
    for j in range(4):
        for m in range(4):
            if m != j:
                weights[:, j] *= (u[:, 0] - steps[m]) / (steps[j] - steps[m])
    sf = rulings_.side
    replaced = {}
    for name in ("tau_side", "beta", "beta_prime", "inv_v0", "kappa_p", "kappa_p_sq_sin_beta"):
        column = getattr(sf, name).copy()
        column[index] = (weights * getattr(sf_a, name).reshape(-1, 4)).sum(axis=1)
        replaced[name] = column
    replaced["sin_beta"] = np.sin(replaced["beta"])
    replaced["cos_beta"] = np.cos(replaced["beta"])
    limit = SideFields(sf.sigma, **replaced)
    return rulings(sheet, points, np.empty((5, 0)), crease=rulings_.crease, side=limit)


#: The environment variable that picks the kernel: ``numpy`` (this module), ``numba``
#: (:mod:`foldopt.kernel_numba`; an error if numba is missing) or ``auto`` (the default).
KERNEL_VARIABLE = "FOLDOPT_KERNEL"
KERNELS = ("auto", "numba", "numpy")
#: With ``auto``, the models made once the process has done this many evaluations with
#: the numpy kernel get the compiled one (where numba is installed). Loading numba and
#: its cached code costs about as much CPU as one whole small solve saves
#: (``benchmarks/bench_kernel.py``); one ``foldopt solve`` takes 160-300 evaluations
#: (every degree of ``basis.degree: auto``), so it stays with numpy, and longer jobs
#: (sweeps, studies) switch after a few solves. A model keeps the kernel it was made
#: with, so no optimization mixes the two.
COMPILED_AFTER = 1000

_numba_installed: bool | None = None
#: evaluations this process said it is about to do (:func:`expect_evaluations`)
_expected = 0


@contextlib.contextmanager
def expect_evaluations(count: int) -> Iterator[None]:
    """Within this block, this process is about to do about ``count`` evaluations (a large
    sweep's point, :class:`foldopt.sweep.worker.PointTask`): with ``auto``, models made in
    it take the compiled kernel once ``count`` and the evaluations done reach
    :data:`COMPILED_AFTER`, instead of the first few solves waiting for the count. After
    the block, the expectation is what it was (a later solve in the same process, a
    serial sweep's or a test's, is not moved to the compiled kernel by it)."""
    global _expected
    before = _expected
    _expected = max(_expected, int(count))
    try:
        yield
    finally:
        _expected = before


class KernelChoiceError(ValueError):
    """``FOLDOPT_KERNEL`` names no kernel, or one that cannot be loaded."""


def kernel_setting() -> str:
    """``FOLDOPT_KERNEL`` checked: ``auto``, ``numba`` or ``numpy`` (``auto`` becomes
    ``numpy`` where numba is not installed); numba is not imported here."""
    global _numba_installed
    name = os.environ.get(KERNEL_VARIABLE, "auto").strip().lower() or "auto"
    if name not in KERNELS:
        raise KernelChoiceError(f"{KERNEL_VARIABLE}={name!r}: expected one of "
                                f"{', '.join(KERNELS)}")
    if name == "numpy":
        return name
    if _numba_installed is None:
        _numba_installed = importlib.util.find_spec("numba") is not None
    if not _numba_installed:
        if name == "numba":
            raise KernelChoiceError(f"{KERNEL_VARIABLE}=numba, but numba is not installed "
                                    f"(pip install 'foldopt[fast]')")
        return "numpy"
    return name


#: Said once per process when the compiled kernel is first used and numba's cache has
#: no copy of it (a fresh install): why the run pauses.
COMPILING = ("the fast kernel (numba) is not in numba's cache yet: its first use compiles "
             "it, about a minute of CPU once per install (later runs load it from the cache)")
_announced = False


def compiled(done: int = 0) -> ModuleType | None:
    """The compiled kernel (:mod:`foldopt.kernel_numba`, imported on first use) or None
    for this module's numpy kernel, by :func:`kernel_setting`; ``done``: the
    evaluations the process has done so far (see :data:`COMPILED_AFTER`)."""
    global _numba_installed
    setting = kernel_setting()
    if setting == "numpy" or (setting == "auto" and done + _expected < COMPILED_AFTER):
        return None
    try:
        from foldopt import kernel_numba
    except ImportError as exc:  # installed but broken (say, built for another numpy)
        if setting == "numba":
            raise KernelChoiceError(f"{KERNEL_VARIABLE}=numba, but numba cannot be imported "
                                    f"({exc})") from None
        _numba_installed = False  # auto: numpy, and do not try again
        return None
    global _announced
    if not _announced:
        _announced = True
        if kernel_numba.is_cached() is False:
            logging.getLogger("foldopt").info(COMPILING)
    return kernel_numba
