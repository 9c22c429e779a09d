"""Following a periodic orbit in one parameter: :func:`continue_orbit`.

Pseudo-arclength continuation of the fixed points of ``make_map(p)`` in Z = (z, p), z the
reduced coordinates of the starting orbit's chart. Each step predicts along the unit tangent
τ (the null vector of [J − I, ∂G/∂p], ∂G/∂p by central differences in p) and corrects with
Newton's method on {G(z, p) = 0, τ·W(Z − Z_pred) = 0} (W: the per-coordinate scaling, so the
phase, heights, velocities and p are comparable). A corrector that moves farther than the step
from its prediction, or reaches a point that cannot start the map (on an impact section, a
state entering the surface), fails; so does a corrected orbit whose impacts are not those of
the branch (a grazing crossed). After a failure the step is halved and retried; after easy
corrections it grows by 1.5. A step whose prediction leaves the parameter range is replaced by
one that lands on the range's end (corrected at that p, which is kept exactly), where the
branch ends.

Near grazing (:mod:`hybrid._grazing_distance`): every way the orbit can graze has a distance
ψ, an impact's normal speed or an interior minimum of a gap along a flight, smooth along the
branch (where the parameter is not: near grazing the orbit depends on p like a square root).
While a ψ decreases, each step goes at most half of the way to its zero extrapolated linearly
in the arclength from the last two points, so the points approach the grazing geometrically
and never jump past it. The grazing's parameter p_g is the value at ψ = 0 of the quadratic in ψ
through the last three points; it is reported, and the branch ends, once ψ is below 1e-3 of its
scale (so that what the grazing brings first, e.g. the period doubling from the saltation's
1/v⁻ term, has been passed) and the estimate agrees with the one a point earlier to
`locate_tol`, and after a trial step beyond p_g confirms that the orbit does not continue there
(the corrector fails or the orbit has other impacts: the sign change of the bracket).

Test functions on the branch, with μ the multipliers:

* fold (a multiplier through +1): ψ = det(J − I);
* period doubling (through −1): ψ = det(J + I);
* Neimark–Sacker (a complex pair through |μ| = 1): ψ = Πᵢ<ⱼ (μᵢμⱼ − 1) (bialternate
  product), accepted only if a complex pair sits on the unit circle at the zero (otherwise it is
  a neutral saddle, not reported).

A sign change between two branch points is located by the secant (Illinois) method on the
arclength along the chord, each trial corrected back onto the branch, to |Δp| ≤ `locate_tol`.

Near grazing the maps are re-integrated at tighter tolerances where their error (as in
:func:`find_periodic_orbit`) exceeds `tol`, for the rest of the branch, and ∂G/∂p takes a
step that keeps the impacts of the runs at p ± h those of p (normal speeds within 5 %),
shrinking 10 × until it does: a fixed step would cross the grazing.

At a period doubling, :func:`switch_period_doubling` starts the doubled branch (``iterates`` × 2)
from the bifurcation point plus ε times the eigenvector of −1.
"""

from __future__ import annotations

import dataclasses
import enum
from collections import OrderedDict
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np

from ._bracket import IllinoisBracket
from ._errors import ContinuationError, ConvergenceError, NoReturnError, StartError
from ._grazing_distance import GrazeScales, describe, extrapolate_to_zero, grazing_distances
from ._orbits import (
    PeriodicOrbit,
    _newton_step,
    map_error,
    orbit_from_linearization,
    tightened,
)
from ._poincare import JacobianMethod, PoincareMap, _method
from ._sections import SectionChart
from ._trajectory import ImpactKind
from ._validate import check_positive

__all__ = ["Bifurcation", "BifurcationKind", "Branch", "ContinuationError", "continue_orbit",
           "switch_period_doubling"]


#: near a grazing each step goes at most this fraction of the way to it
_APPROACH = 0.5
#: the approach to a grazing goes on at least until its distance ψ is below this
_NEAR = 1e-3
#: what a trial point may fail with: it is recorded on the branch and the step is retried
#: (smaller); any other error stops the continuation with a chained ContinuationError. A
#: predicted point outside the map's domain (StartError: inside a constraint, or an impact
#: section's point that does not leave the surface) is such a failed trial
_STEP_FAILURES = (ConvergenceError, NoReturnError, StartError, np.linalg.LinAlgError)
#: the default first step, in scaled arclength
_STEP = 0.01
#: the default `locate_tol` relative to the parameter's scale
_LOCATE_TOL = 1e-9
#: the maps kept by the continuer (make_map is called once per parameter while they last)
_CACHED_MAPS = 8


class BifurcationKind(enum.Enum):
    """What happens at a special point of a branch."""

    #: a multiplier crosses +1 (saddle-node of the map)
    FOLD = "fold"
    #: a multiplier crosses −1
    PERIOD_DOUBLING = "period_doubling"
    #: a complex pair crosses the unit circle
    NEIMARK_SACKER = "neimark_sacker"
    #: the orbit touches a constraint with zero normal velocity
    GRAZING = "grazing"


@dataclass(frozen=True)
class Bifurcation:
    """A located special point of a branch.

    Attributes
    ----------
    kind : BifurcationKind
    parameter : float
    orbit : PeriodicOrbit
        The orbit at the located point (its multipliers, eigenvectors, trajectory); for a
        GRAZING, which ends the branch where the orbit is singular, the branch's last orbit.
    test_value : float
        The test function there (≈ 0); for a GRAZING, the grazing distance ψ of the last
        orbit (module notes).
    index : int
        Position in the branch: between points ``index`` and ``index + 1`` (a GRAZING: after
        the last point, ``index``).
    bracket : (float, float)
        Parameters of two orbits on either side of the sign change of the test function,
        within `locate_tol` of each other (a GRAZING: the last point, and the trial beyond
        `parameter` where the orbit does not continue).
    """

    kind: BifurcationKind
    parameter: float
    orbit: PeriodicOrbit
    test_value: float
    index: int
    bracket: tuple = (np.nan, np.nan)

    def __repr__(self) -> str:
        return (f"Bifurcation({self.kind.name}, parameter={self.parameter:.12g}, "
                f"multipliers={np.round(self.orbit.multipliers, 8)})")


@dataclass
class Branch:
    """A continued branch of periodic orbits.

    Attributes
    ----------
    parameters : ndarray, shape (k,)
    points : ndarray, shape (k, d)
        Reduced coordinates (``chart.labels``) of each orbit's section point; a phase is
        continuous along the branch (it may leave [0, T), the orbits' ``t`` does not).
    multipliers : ndarray, shape (k, d), complex
    stable : ndarray, shape (k,), bool
    orbits : list of PeriodicOrbit
    bifurcations : list of Bifurcation
        In the order met along the branch.
    chart : SectionChart
    iterates : int
        Returns per period of the orbits.
    message : str
        Why the continuation stopped.
    children : list of Branch
        Branches started by branch switching (period-doubled orbits).
    failures : tuple of (float, Exception)
        Every trial point where the corrector failed, in order: the parameter of the trial
        point and the exception (:class:`ConvergenceError`, :class:`NoReturnError` or
        :class:`numpy.linalg.LinAlgError`), including the trial points of bifurcation
        location, the corrected points rejected for other impacts than the branch's, the
        trial beyond a grazing that confirms it, and a branch switch that could not start (at
        the bifurcation's parameter, the exception then possibly a
        :class:`ContinuationError`). After a failure the step is halved and retried.
    """

    parameters: np.ndarray
    points: np.ndarray
    multipliers: np.ndarray
    stable: np.ndarray
    orbits: list
    bifurcations: list
    chart: SectionChart
    iterates: int
    message: str
    children: list = field(default_factory=list)
    failures: tuple = ()

    def __len__(self) -> int:
        return self.parameters.shape[0]

    def __repr__(self) -> str:
        kinds = ", ".join(f"{b.kind.name}@{b.parameter:.8g}" for b in self.bifurcations)
        return (f"Branch({len(self)} points, p in [{self.parameters.min():.6g}, "
                f"{self.parameters.max():.6g}], iterates={self.iterates}, "
                f"bifurcations=[{kinds}])")


# --------------------------------------------------------------------------- test functions
def _psi_fold(mu):
    return float(np.real(np.prod(mu - 1.0)))


def _psi_pd(mu):
    return float(np.real(np.prod(mu + 1.0)))


def _psi_ns(mu):
    d = mu.shape[0]
    if d < 2:
        return 1.0
    val = 1.0 + 0j
    for i in range(d):
        for j in range(i + 1, d):
            val *= mu[i] * mu[j] - 1.0
    return float(np.real(val))


_PSI = {BifurcationKind.FOLD: _psi_fold, BifurcationKind.PERIOD_DOUBLING: _psi_pd,
        BifurcationKind.NEIMARK_SACKER: _psi_ns}


def _tests(orbit, kinds) -> dict:
    """The smooth test functions of `kinds` (not GRAZING) at the orbit."""
    return {k: f(orbit.multipliers) for k, f in _PSI.items() if k in kinds}


def _n_impacts(orbit: PeriodicOrbit) -> int:
    return sum(1 for i in orbit.impacts if i.kind is not ImpactKind.GRAZING)


class _OutOfRange(ConvergenceError):
    """A corrector iterate left the parameter range (the step lands on its end instead)."""

    def __init__(self, p: float):
        super().__init__(f"the corrector left the parameter range at p={p:.12g}.", None,
                         np.inf, 0)
        self.parameter = p


def _crossed(message: str, p: float) -> ConvergenceError:
    return ConvergenceError(f"{message} at p={p:.12g}: a grazing lies between it and the "
                            "branch; rejected.", None, np.inf, 0)


# --------------------------------------------------------------------------- the continuer
class _Continuer:
    def __init__(self, make_map, chart, iterates, tol, method, fd_parameter_step, bounds):
        self.make_map = make_map
        #: (lowest, highest) parameter: `make_map` is called only in between
        self.bounds = bounds
        self.chart0 = chart
        self.iterates = iterates
        self.tol = tol
        self.method = method
        self.hp = fd_parameter_step
        #: (parameter, exception) of each trial point where the corrector failed
        self.failures: list[tuple[float, Exception]] = []
        #: the parameter of the last call of `make_map` (where an error surfaced)
        self.last_parameter: float | None = None
        #: how many times the maps are tightened (100 × per level) for their sensitivity
        self.level = 0
        #: the last parameter step of the differences in p (reused, grown 10 × per call)
        self.h_last: float | None = None
        #: the branch being traced with this corrector (its points so far go with an error)
        self.tracer: _Tracer | None = None
        self._maps: OrderedDict[float, PoincareMap] = OrderedDict()

    def map_at(self, p) -> PoincareMap:
        p = float(p)
        self.last_parameter = p
        pm = self._maps.get(p)
        if pm is not None:
            self._maps.move_to_end(p)
        else:
            pm = self.make_map(p)
            if not isinstance(pm, PoincareMap):
                raise ValueError(f"`make_map` must return a hybrid.PoincareMap; got "
                                 f"{type(pm).__name__}.")
            if pm.iterates != self.iterates:
                pm = pm.with_iterates(self.iterates)
            self._maps[p] = pm
            if len(self._maps) > _CACHED_MAPS:
                self._maps.popitem(last=False)
        for _ in range(self.level):
            pm = tightened(pm) or pm
        return pm

    def refine(self, pm, lin, chart) -> bool:
        """Raise the tolerance level when the map's error at this point exceeds `tol`.

        True when the level was raised (the point must be corrected again).
        """
        if map_error(pm, lin.trajectory, chart) <= self.tol or tightened(pm) is None:
            return False
        self.level += 1
        return True

    def chart_at(self, pm, z):
        t, q, v = self.chart0.lift(z)
        return pm.chart_like(self.chart0, t, q, v)

    def start(self, pm, z, p):
        """(chart, section point) of `z` on the map `pm` at p, checked to start the map.

        A point that cannot start it (on an impact section: entering the surface, where the
        corrector goes beyond a grazing at the impact) is a step failure, ConvergenceError.
        """
        chart = self.chart_at(pm, z)
        pt = chart.lift(z)
        try:
            pm.section.check_start(pm.system, *pt)
        except ValueError as err:
            raise ConvergenceError(f"the corrector reached a point that cannot start the map "
                                   f"at p={p:.12g}: {err}", pt, np.inf, 0) from err
        return chart, pt

    def residual(self, z, p):
        """G(z, p), the Jacobian J − I and the linearization, at (z, p)."""
        pm = self.map_at(p)
        chart, pt = self.start(pm, z, p)
        lin = pm.linearize(pt.t, pt.q, pt.v, self.method, chart=chart)
        g = chart.difference(chart.reduce(*lin.point), z)
        return g, lin, pm, chart

    def image(self, z, p):
        """(P(z) ⊖ z at p, the run's impacts as in :func:`_impact_speeds`)."""
        pm = self.map_at(p)
        chart, pt = self.start(pm, z, p)
        ret = pm.run(*pt)
        return (chart.difference(chart.reduce(*ret.point), z),
                _impact_speeds(pm.system, ret.trajectory))

    def dg_dp(self, z, p, ref=None):
        """∂G/∂p by differences whose step cannot cross a grazing nor leave the range.

        Central differences, or second-order one-sided ones where p ± h would leave the range
        (so `make_map` is called only in the range). The step starts at
        ``fd_parameter_step · max(1, |p|)`` (or 10 × the last step accepted, if smaller) and
        is divided by 10 while the runs at p ± h do not have the impacts `ref` of the run at p
        (:func:`_impact_speeds`), each normal impact speed within 5 % (near grazing the impact
        velocity, and with it the map, changes on the scale of the dip depth v⁻²/2f̈, so a
        fixed step would cross the grazing or difference across its square root).
        """
        lo, hi = self.bounds
        h = min(self.hp * max(1.0, abs(p)), 0.25 * (hi - lo))
        if self.h_last is not None:
            h = min(h, 10.0 * self.h_last)
        for _ in range(12):
            offsets, weights, w0 = _difference_stencil(p, h, lo, hi)
            runs = [self.image(z, p + o) for o in offsets]
            if ref is None or all(_same_impacts(ref, imp) for _, imp in runs):
                break
            h *= 0.1
        self.h_last = h
        out = weights[0] * runs[0][0] + weights[1] * runs[1][0]
        if w0:
            out = out + w0 * self.image(z, p)[0]
        return out / h

    def tangent(self, Z, lin, pm, w, prev=None):
        """The unit tangent (in W-scaled units) at the branch point Z, oriented along `prev`.

        `lin` is the linearization of the map `pm` there (or the PeriodicOrbit: its
        ``jacobian`` and ``trajectory``).
        """
        d = Z.shape[0] - 1
        gp = self.dg_dp(Z[:d], Z[d], _impact_speeds(pm.system, lin.trajectory))
        A = np.hstack((lin.jacobian - np.eye(d), gp[:, None]))
        # null vector in scaled coordinates Y = Z / w
        _, _, Vt = np.linalg.svd(A * w[None, :])
        tau = Vt[-1] * w
        tau /= np.linalg.norm(tau / w)
        if prev is not None and np.dot(tau / w, prev / w) < 0:
            tau = -tau
        return tau

    def correct(self, Zp, row, w, *, radius=np.inf, pin=False, maxiter=10):
        """Newton on {G = 0, row·W⁻¹(Z − Zp) = 0}; returns (Z, lin, pm, chart, iterations).

        `row` is a unit vector in scaled units (the tangent for an arclength step); with `pin`
        the parameter is held at Zp's exactly (a step landing on the range's end). An iterate
        farther than `radius` (scaled) from Zp is a failure: the corrector is leaving the
        branch (near grazing, for another map).
        """
        Z = Zp.copy()
        d = Z.shape[0] - 1
        scale = w[:d]
        last, start = np.inf, 0
        for it in range(maxiter + 3):  # up to 3 more for tightened maps (refine)
            g, lin, pm, chart = self.residual(Z[:d], Z[d])
            c = float(np.dot(row, (Z - Zp) / w))
            res = max(float(np.max(np.abs(g) / scale)), abs(c))
            if it - start >= 3 and res > last:
                raise ConvergenceError(f"the corrector diverged (scaled residual {res:.3g} > "
                                       f"{last:.3g}) at p={Z[d]:.12g}.", None, res, it)
            last = res
            if res <= self.tol and it > start:
                if self.refine(pm, lin, chart):
                    last, start = np.inf, it + 1
                    continue
                return Z, lin, pm, chart, it
            if it - start >= maxiter:
                break
            A = np.zeros((d + 1, d + 1))
            A[:d, :d] = lin.jacobian - np.eye(d)
            A[:d, d] = self.dg_dp(Z[:d], Z[d], _impact_speeds(pm.system, lin.trajectory))
            A[d] = row / w
            dZ = np.linalg.solve(A, -np.concatenate((g, [c])))
            Z = self._moved(Z + dZ, Zp, w, radius, pin)
            if np.max(np.abs(dZ) / w) <= self.tol:
                g, lin, pm, chart = self.residual(Z[:d], Z[d])
                # the small step counts only if the next one is small too: near grazing the
                # map is so nonlinear (∝ √ of the dip) that a step from a Jacobian taken
                # away from the fixed point can be small while the point is still off
                # and the orbit at this p must be its fixed point to tol: the step at fixed p
                # too, (J − I)⁻¹G, or p absorbs a residual that moves a near-grazing orbit
                A[:d, :d] = lin.jacobian - np.eye(d)
                c = float(np.dot(row, (Z - Zp) / w))
                nxt = np.linalg.solve(A, -np.concatenate((g, [c])))
                at_p = _newton_step(lin.jacobian, g)
                if max(np.max(np.abs(nxt) / w), np.max(np.abs(at_p) / scale)) > self.tol:
                    last = np.inf
                    continue
                if self.refine(pm, lin, chart):
                    last, start = np.inf, it + 1
                    continue
                return Z, lin, pm, chart, it + 1
        raise ConvergenceError(f"the corrector did not converge in {maxiter} iterations (scaled "
                               f"residual {last:.3g}) at p={Z[d]:.12g}.", None, last, maxiter)

    def _moved(self, Z, Zp, w, radius, pin):
        """The corrector's new iterate, its p pinned.

        ConvergenceError beyond `radius`; _OutOfRange outside the parameter range.
        """
        if pin:
            Z[-1] = Zp[-1]
        dist = float(np.linalg.norm((Z - Zp) / w))
        if dist > radius:
            raise ConvergenceError(f"the corrector left the step: it moved {dist:.3g} from "
                                   f"the predicted point (at most {radius:.3g}, scaled) to "
                                   f"p={Z[-1]:.12g}.", None, np.inf, 0)
        lo, hi = self.bounds
        if not lo <= Z[-1] <= hi:
            raise _OutOfRange(float(Z[-1]))
        return Z

    def orbit(self, Z, lin, pm, chart):
        d = Z.shape[0] - 1
        return orbit_from_linearization(pm, chart.lift(Z[:d]), lin, chart)


def _impact_speeds(system, traj) -> list:
    """(constraint, |ḟ₋|) of each impulsive impact of `traj`, in order."""
    return [(i.constraint, abs(system.constraints[i.constraint].normal_speed(i.t, i.q,
                                                                            i.v_minus)))
            for i in traj.impacts if i.kind not in (ImpactKind.GRAZING, ImpactKind.CAPTURE)]


def _difference_stencil(p, h, lo, hi):
    """(offsets, weights, weight of G(p)) of a second-order difference in p within [lo, hi].

    The derivative is (w0·G(p) + Σ wₖ G(p + offsetₖ)) / h.
    """
    if lo <= p - h and p + h <= hi:
        return (h, -h), (0.5, -0.5), 0.0
    if lo <= p - 2 * h:
        return (-h, -2 * h), (-2.0, 0.5), 1.5
    return (h, 2 * h), (2.0, -0.5), -1.5


def _same_impacts(ref, other, rel=0.05) -> bool:
    """The same impacts (constraints, in order) with normal speeds within `rel` of `ref`."""
    return len(ref) == len(other) and all(
        a[0] == b[0] and abs(a[1] - b[1]) <= rel * a[1] for a, b in zip(ref, other))


def _check_range(parameter_range):
    try:
        p0, p1 = (float(x) for x in parameter_range)
    except (TypeError, ValueError):
        raise ValueError("`parameter_range` must be a pair (p_start, p_end); "
                         f"got {parameter_range!r}.") from None
    if not (np.isfinite(p0) and np.isfinite(p1) and p0 != p1):
        raise ValueError(f"`parameter_range` must be two distinct finite numbers; "
                         f"got {parameter_range!r}.")
    return p0, p1


def _check_kinds(detect) -> frozenset:
    kinds = set()
    for k in detect:
        try:
            kinds.add(BifurcationKind(k))
        except ValueError:
            raise ValueError(f"`detect` must hold BifurcationKind members (or their values "
                             f"{[b.value for b in BifurcationKind]}); got {k!r}.") from None
    return frozenset(kinds)


@dataclass(frozen=True)
class _Settings:
    """The validated options of one continuation (see :func:`continue_orbit`)."""

    p0: float
    p1: float
    step: float
    max_step: float
    min_step: float
    max_points: int
    tol: float
    locate_tol: float
    kinds: frozenset
    switch_branches: bool
    method: JacobianMethod
    fd_parameter_step: float
    direction: float | None

    @classmethod
    def check(cls, parameter_range, *, step=None, max_step=None, min_step=None, max_points=200,
              tol=1e-10, locate_tol=None, detect=tuple(BifurcationKind), switch_branches=False,
              method="variational", fd_parameter_step=1e-6, direction=None) -> _Settings:
        """The options of :func:`continue_orbit`, validated (a ValueError naming the bad one)."""
        p0, p1 = _check_range(parameter_range)
        method = _method(method)
        fd_parameter_step = check_positive(fd_parameter_step, "fd_parameter_step")
        if direction is not None and direction not in (-1, 1):
            raise ValueError(f"`direction` must be +1, -1 or None; got {direction!r}.")
        tol = check_positive(tol, "tol")
        locate_tol = (_LOCATE_TOL * _parameter_scale(p0, p1) if locate_tol is None
                      else check_positive(locate_tol, "locate_tol"))
        if not (isinstance(max_points, (int, np.integer)) and max_points >= 2):
            raise ValueError(f"`max_points` must be an int >= 2; got {max_points!r}.")
        kinds = _check_kinds(detect)
        step = _STEP if step is None else check_positive(step, "step")
        max_step = 10 * step if max_step is None else check_positive(max_step, "max_step")
        min_step = 1e-4 * step if min_step is None else check_positive(min_step, "min_step")
        if not (step > 0 and max_step >= step >= min_step > 0):
            raise ValueError(f"steps must satisfy max_step >= step >= min_step > 0; got "
                             f"{max_step!r}, {step!r}, {min_step!r}.")
        return cls(p0, p1, step, max_step, min_step, int(max_points), tol, locate_tol, kinds,
                   bool(switch_branches), method, fd_parameter_step,
                   None if direction is None else float(direction))

    @property
    def bounds(self) -> tuple[float, float]:
        """(lowest, highest) parameter of the range."""
        return min(self.p0, self.p1), max(self.p0, self.p1)

    def weights(self, chart: SectionChart) -> np.ndarray:
        """W: the scale of each coordinate of Z = (z, p), shape (d + 1,)."""
        return np.concatenate((chart.scales(), [_parameter_scale(self.p0, self.p1)]))

    def continuer(self, make_map, chart: SectionChart, iterates: int) -> _Continuer:
        """A corrector for the orbits of ``make_map`` with `iterates` returns per period."""
        return _Continuer(make_map, chart, iterates, self.tol, self.method,
                          self.fd_parameter_step, self.bounds)


def _parameter_scale(p0: float, p1: float) -> float:
    return max(abs(p0), abs(p1), abs(p1 - p0))


@contextmanager
def _surfacing(cont: _Continuer, s: _Settings):
    """Re-raise any error that is not a continuation failure as a ContinuationError (chained).

    The error carries the branch computed so far; its message names the parameter where the
    error surfaced when that lies in the range, else the branch's last parameter.
    """
    try:
        yield
    except ContinuationError:
        raise
    except Exception as err:
        why = f"{type(err).__name__}: {err}"
        tracer = cont.tracer
        branch = None if tracer is None else tracer.branch(f"stopped by {why}")
        lo, hi = s.bounds
        p = cont.last_parameter
        if (p is None or not lo <= p <= hi) and branch is not None:
            p = float(branch.parameters[-1])
        where = "" if p is None else f" at p={p:.12g}"
        kept = "" if branch is None else (f" (the branch so far, {len(branch)} points up to "
                                          f"p={branch.parameters[-1]:.12g}, is `.branch`)")
        raise ContinuationError(f"the continuation stopped{where}: {why}{kept}",
                                tuple(cont.failures), branch) from err


def continue_orbit(make_map, parameter_range, orbit: PeriodicOrbit, *, step=None,
                   max_step=None, min_step=None, max_points=200, tol=1e-10, locate_tol=None,
                   detect=tuple(BifurcationKind), switch_branches=False, method="variational",
                   fd_parameter_step=1e-6, direction=None, parameter=None) -> Branch:
    """Continue a periodic orbit in one parameter by pseudo-arclength continuation.

    Parameters
    ----------
    make_map : callable ``make_map(p) -> PoincareMap``
        The return map at parameter p (same section type and dimension for every p).
    parameter_range : (float, float)
        (p_start, p_end): the branch is followed from `orbit` towards p_end; it ends exactly
        on p_end, or on p_start if a fold turns it back (a step that would leave the range
        lands on its end), or at a grazing.
    orbit : PeriodicOrbit
        The starting orbit (e.g. from :func:`find_periodic_orbit`); its chart fixes the
        reduced coordinates of the whole branch.
    step : float, optional
        First arclength step in scaled units (default 0.01; the coordinates are scaled by the
        chart's scales, p by max(|p_start|, |p_end|, |p_end − p_start|)). Near a grazing the
        steps are limited by the distance to it, whatever the step bounds (module notes).
    max_step, min_step : float, optional
        Step bounds (defaults: 10 × and 1e-4 × the first step). The branch ends when
        failures halve the step below `min_step`.
    max_points : int
        Most branch points.
    tol : float
        Corrector tolerance (scaled residual).
    locate_tol : float, optional
        Bifurcations are located to |Δp| ≤ locate_tol (default 1e-9 × the parameter's scale
        above).
    detect : iterable of BifurcationKind
        Which special points to detect (a branch ends at a grazing whether GRAZING is
        detected or not: beyond it the orbit has other impacts).
    switch_branches : bool
        At each period doubling, continue the doubled branch (:func:`switch_period_doubling`)
        to the end of the range; the results go to ``branch.children``.
    method : {"variational", "fd"}
        Jacobian method.
    fd_parameter_step : float
        Relative step of the central differences in p (the largest; it shrinks near
        grazing, see the module notes).
    direction : float, optional
        Initial sign of dp (default: towards p_end).
    parameter : float, optional
        The parameter of `orbit` (default p_start).

    Returns
    -------
    Branch
        Its ``failures`` records the trial points where the corrector failed; each
        bifurcation is bracketed by a sign change of its test function (``bracket``).

    Raises
    ------
    ValueError
        Bad arguments.
    ContinuationError
        When not even one step can be taken, or when the computation raises an error that is
        not a step failure (:class:`ConvergenceError` of the corrector,
        :class:`NoReturnError`, :class:`numpy.linalg.LinAlgError`): e.g. `make_map` raising,
        or a :class:`SimulationError` of the model. That error is chained as ``__cause__``;
        the branch computed up to it is ``.branch``, and the message names a parameter in
        the range.
    """
    s = _Settings.check(parameter_range, step=step, max_step=max_step, min_step=min_step,
                        max_points=max_points, tol=tol, locate_tol=locate_tol, detect=detect,
                        switch_branches=switch_branches, method=method,
                        fd_parameter_step=fd_parameter_step, direction=direction)
    if not callable(make_map):
        raise ValueError(f"`make_map` must be callable as make_map(p) -> PoincareMap; "
                         f"got {type(make_map).__name__}.")
    if not isinstance(orbit, PeriodicOrbit):
        raise ValueError(f"`orbit` must be a hybrid.PeriodicOrbit; got {type(orbit).__name__}.")
    lo, hi = s.bounds
    pstart = s.p0 if parameter is None else float(parameter)
    if not lo <= pstart <= hi:
        raise ValueError(f"`parameter` must lie in `parameter_range`; got {parameter!r}.")
    cont = s.continuer(make_map, orbit.chart, orbit.map.iterates)
    with _surfacing(cont, s):
        return _continue(cont, s, orbit, pstart)


def _continue(cont: _Continuer, s: _Settings, orbit: PeriodicOrbit, pstart: float,
              tau: np.ndarray | None = None) -> Branch:
    """The branch through `orbit` at `pstart`.

    The initial tangent is `tau`, by default the null vector of [J − I, ∂G/∂p] oriented by
    `s.direction`. Errors other than step failures propagate.
    """
    chart = orbit.chart
    w = s.weights(chart)
    d = chart.dim
    Z = np.concatenate((orbit.z, [pstart]))
    tracer = _Tracer(cont, s, orbit, Z, w)
    if tau is None:
        sgn = np.sign(s.p1 - pstart) if s.direction is None else np.sign(s.direction)
        tau = cont.tangent(Z, orbit, orbit.map, w)
        if tau[d] * sgn < 0:
            tau = -tau
    tracer.tau = tau
    tracer.run()
    if len(tracer.orbits) < 2:
        cause = cont.failures[-1][1] if cont.failures else None
        branch = tracer.branch()
        branch.failures = tuple(cont.failures)
        raise ContinuationError(f"no continuation step succeeded from p={pstart!r}: "
                                f"{tracer.message}", tuple(cont.failures), branch) from cause
    branch = tracer.branch()
    if s.switch_branches:
        for b in tracer.bifs:
            if b.kind is BifurcationKind.PERIOD_DOUBLING:
                _switch_onto(branch, cont, s, b)
    branch.failures = tuple(cont.failures)
    return branch


def _switch_onto(branch: Branch, cont: _Continuer, s: _Settings, b: Bifurcation) -> None:
    """Append the doubled branch born at `b` to ``branch.children``, or record its failure."""
    child = dataclasses.replace(s, switch_branches=False)
    doubled = child.continuer(cont.make_map, b.orbit.chart, 2 * b.orbit.map.iterates)
    try:
        branch.children.append(_switch(doubled, b, child, 1e-3))
    except (ContinuationError, *_STEP_FAILURES) as err:  # ContinuationError: no step taken
        cont.failures.append((b.parameter, err))


@dataclass
class _Trial:
    """A corrected trial point: the corrector's result and the orbit there."""

    Z: np.ndarray
    lin: object
    pm: PoincareMap
    orbit: PeriodicOrbit
    gaps: dict
    iterations: int


@dataclass
class _Point:
    """One accepted point of a branch and what the tracer keeps of it."""

    Z: np.ndarray
    orbit: PeriodicOrbit
    tests: dict
    gaps: dict


class _Tracer:
    """One branch being traced: the accepted points, their test values, the bifurcations."""

    def __init__(self, cont: _Continuer, s: _Settings, orbit: PeriodicOrbit, Z, w):
        self.cont, self.s, self.w = cont, s, w
        self.d = Z.shape[0] - 1
        self.scales = GrazeScales.of(orbit)
        self.points = [_Point(Z, orbit, _tests(orbit, s.kinds),
                              grazing_distances(orbit, self.scales))]
        self.count = _n_impacts(orbit)
        self.bifs: list[Bifurcation] = []
        self.message = "reached max_points."
        self.tau = np.zeros_like(Z)
        self.ds = s.step
        #: the next step lands on this end of the range (an arclength step went past it)
        self.land: float | None = None
        cont.tracer = self

    @property
    def orbits(self) -> list:
        """The accepted orbits, in order."""
        return [pt.orbit for pt in self.points]

    @property
    def Z(self) -> np.ndarray:
        """The last accepted point."""
        return self.points[-1].Z

    def run(self) -> None:
        """Step until the branch ends (``message`` says why).

        It ends on an end of the range, at a grazing, when the step underflows or when the
        points run out.
        """
        while len(self.points) < self.s.max_points and self.step():
            pass

    def step(self) -> bool:
        """One predictor–corrector step; False when the branch ends here."""
        ds = min(self.ds, self._approach_limit())
        pred, row, bound, radius = self._prediction(ds)
        try:
            new = self._corrected(pred, row, radius, pin=bound is not None)
        except _OutOfRange as out:
            # past an end of the range: land on it next, if it lies ahead
            lo, hi = self.s.bounds
            self.land = lo if out.parameter < lo else hi
            if bound is None and (self.land - self.Z[self.d]) * self.tau[self.d] > 0:
                return True
            self.cont.failures.append((out.parameter, out))
            return self._after_failure(ds)
        except _STEP_FAILURES as err:
            self.cont.failures.append((float(pred[self.d]), err))
            return self._after_failure(ds)
        self.land = None
        return self._accept(new, ds, bound)

    def _prediction(self, ds):
        """(predicted Z, corrector row, the range end landed on or None, radius) for `ds`."""
        d, Z, tau = self.d, self.Z, self.tau
        lo, hi = self.s.bounds
        p = Z[d] + ds * tau[d]
        bound = self.land
        if bound is None and not lo <= p <= hi:
            bound = lo if p < lo else hi
        if bound is None or tau[d] == 0.0:
            return Z + ds * tau, tau / self.w, None, ds
        return self._pinned(bound)

    def _pinned(self, p):
        """The prediction at parameter `p` along the tangent, for a corrector holding p."""
        d, Z, tau = self.d, self.Z, self.tau
        arc = (p - Z[d]) / tau[d]
        pred = Z + arc * tau
        pred[d] = p
        row = np.zeros(d + 1)
        row[d] = 1.0
        return pred, row, p, max(abs(arc), self.ds)

    def _corrected(self, pred, row, radius, pin=False) -> _Trial:
        """The corrected trial point.

        A corrected orbit whose impacts are not the branch's, or whose flight crosses a
        constraint, is a failure (ConvergenceError): a grazing was crossed.
        """
        Zn, lin, pm, ch, its = self.cont.correct(pred, row, self.w, radius=radius, pin=pin)
        new = self.cont.orbit(Zn, lin, pm, ch)
        p = float(Zn[self.d])
        if _n_impacts(new) != self.count or any(
                i.kind is ImpactKind.GRAZING for i in new.impacts):
            raise _crossed(f"the corrected orbit has {_n_impacts(new)} impacts (the branch's "
                           f"{self.count}) or a grazing contact", p)
        gaps = grazing_distances(new, self.scales)
        if any(g <= 0 for g in gaps.values()):
            raise _crossed("the corrected orbit's flight crosses a constraint", p)
        return _Trial(Zn, lin, pm, new, gaps, its)

    def _after_failure(self, ds) -> bool:
        self.land = None
        self.ds = 0.5 * ds
        if self.ds < self.s.min_step:
            self.message = (f"the step fell below min_step={self.s.min_step:.3g} after "
                            f"p={self.Z[self.d]:.12g}.")
            return False
        return True

    def _accept(self, new: _Trial, ds, bound) -> bool:
        tn = _tests(new.orbit, self.s.kinds)
        self._detect(new.Z, tn)
        if bound is None:
            self.tau = self.cont.tangent(new.Z, new.lin, new.pm, self.w, prev=self.tau)
        self.points.append(_Point(new.Z, new.orbit, tn, new.gaps))
        if bound is not None:
            self.message = f"reached the end of the parameter range, p={bound:.12g}."
            return False
        self.ds = min(self.s.max_step, 1.5 * ds) if new.iterations <= 3 else ds
        return not self._grazed()

    # ------------------------------------------------------------------ grazing
    def _approach_limit(self) -> float:
        """The longest step towards the nearest grazing: `_APPROACH` of the way there.

        Each distance ψ that decreased over the last step is extrapolated linearly in the
        arclength to its zero; at the first point its rate is taken as 1 per unit (scaled)
        arclength.
        """
        last = self.points[-1].gaps
        if len(self.points) < 2:
            return _APPROACH * min(last.values(), default=np.inf)
        prev = self.points[-2]
        arc = float(np.linalg.norm((self.Z - prev.Z) / self.w))
        limit = np.inf
        for key, b in last.items():
            a = prev.gaps.get(key)
            if a is not None and b < a:
                limit = min(limit, _APPROACH * b * arc / (a - b))
        return limit

    def _approach(self, key) -> tuple[list, list]:
        """(ψ, p) of the trailing points along which the distance `key` decreases, last first."""
        psi: list = []
        ps: list = []
        for pt in reversed(self.points):
            g = pt.gaps.get(key)
            if g is None or (psi and g <= psi[-1]):
                break
            psi.append(g)
            ps.append(float(pt.Z[self.d]))
        return psi, ps

    def _grazing_estimate(self):
        """(key, p_g, bracket end beyond p_g) once the grazing is located, else None.

        p_g is the quadratic extrapolation in ψ through the last three points of the approach,
        accepted when ψ ≤ `_NEAR` and the estimate through the three before agrees to
        `locate_tol`, ahead of the branch and in the range.
        """
        last = self.points[-1].gaps
        if not last:
            return None
        key = min(last, key=last.__getitem__)
        psi, ps = self._approach(key)
        if len(psi) < 4 or psi[0] > _NEAR:
            return None
        pg = extrapolate_to_zero(psi[:3], ps[:3])
        if abs(pg - extrapolate_to_zero(psi[1:4], ps[1:4])) > self.s.locate_tol:
            return None
        lo, hi = self.s.bounds
        if (pg - ps[0]) * (ps[0] - ps[1]) < 0 or not lo <= pg <= hi:
            return None
        beyond = min(max(2 * pg - ps[0], lo), hi)
        return key, pg, beyond

    def _grazed(self) -> bool:
        """Report a located grazing confirmed by a trial beyond it; True: the branch ends.

        The trial (held at the parameter `beyond`) that fails, or finds other impacts, is the
        other side of the bracket. If instead it finds an orbit of the branch, that is a point
        of the branch (the distance had a positive minimum) and the branch goes on.
        """
        est = self._grazing_estimate()
        if est is None:
            return False
        key, pg, beyond = est
        pred, row, _, radius = self._pinned(beyond)
        try:
            new = self._corrected(pred, row, radius, pin=True)
        except _STEP_FAILURES as err:
            self.cont.failures.append((beyond, err))
        else:
            return not self._accept(new, self.ds, None)
        last = self.points[-1]
        p_last = float(last.Z[self.d])
        if BifurcationKind.GRAZING in self.s.kinds:
            self.bifs.append(Bifurcation(BifurcationKind.GRAZING, pg, last.orbit,
                                         last.gaps[key], len(self.points) - 1,
                                         (p_last, beyond)))
        self.message = (f"stopped at a grazing at p={pg:.12g}: {describe(last.orbit, key)}; "
                        "beyond it the orbit has other impacts.")
        return True

    # ------------------------------------------------------------------ smooth test functions
    def _detect(self, Zn, tn: dict) -> None:
        """Locate the zeros of the smooth test functions between the last point and `Zn`."""
        old = self.points[-1]
        k = len(self.points) - 1
        for kind, val in tn.items():
            if old.tests[kind] * val < 0:
                b = _locate(self.cont, kind, old.Z, Zn, old.tests[kind], val, self.w,
                            self.s.locate_tol, k, self.count)
                if isinstance(b, Bifurcation):
                    self.bifs.append(b)
                elif b is not None:  # None: a neutral saddle
                    self.cont.failures.append((float(Zn[self.d]), b))

    def branch(self, message: str | None = None) -> Branch:
        """The traced points as a :class:`Branch` (no children, no failures yet)."""
        d = self.d
        orbits = self.orbits
        return Branch(np.array([pt.Z[d] for pt in self.points]),
                      np.array([pt.Z[:d] for pt in self.points]),
                      np.array([o.multipliers for o in orbits]),
                      np.array([o.stable for o in orbits]), orbits, list(self.bifs),
                      self.cont.chart0, self.cont.iterates,
                      self.message if message is None else message)


def _locate(cont, kind, Za, Zb, fa, fb, w, locate_tol, index, count_a):
    """Zero of the smooth test function of `kind` between branch points Za and Zb.

    Trial points lie on hyperplanes perpendicular to the chord at arclength s, each corrected
    onto the branch (with the impacts of the branch); the Illinois method (secant with a
    bracket) on the test function. Returns the Bifurcation, or the ConvergenceError saying why
    it was not located to `locate_tol`.
    """
    chord = _Chord(cont, kind, Za, Zb, w, locate_tol, count_a)
    best = chord.illinois(fa, fb)
    if isinstance(best, ConvergenceError):
        return best
    Z, orb, val, bracket = best
    if kind is BifurcationKind.NEIMARK_SACKER:
        mu = orb.multipliers
        if not np.any((np.abs(mu.imag) > 1e-8) & (np.abs(np.abs(mu) - 1) < 1e-4)):
            return None  # a neutral saddle (two real μ with μᵢμⱼ = 1)
    return Bifurcation(kind, float(Z[-1]), orb, float(val), index, bracket)


class _Chord:
    """Trial points of :func:`_locate` on the chord from Za to Zb, by arclength s ∈ [0, L]."""

    def __init__(self, cont, kind, Za, Zb, w, locate_tol, count_a):
        self.cont, self.kind, self.Za, self.w = cont, kind, Za, w
        self.locate_tol, self.count_a = locate_tol, count_a
        chord = Zb - Za
        self.L = float(np.linalg.norm(chord / w))
        self.u = chord / self.L
        self.p = {0.0: float(Za[-1]), self.L: float(Zb[-1])}

    def at(self, s):
        """(Z, orbit, test value) of the branch point on the hyperplane at s, or None."""
        Zs = self.Za + s * self.u
        try:
            Z, lin, pm, ch, _ = self.cont.correct(Zs, self.u / self.w, self.w, radius=self.L)
            orb = self.cont.orbit(Z, lin, pm, ch)
            if _n_impacts(orb) != self.count_a:
                raise _crossed("the trial orbit of the location has other impacts", Z[-1])
        except _STEP_FAILURES as err:
            self.cont.failures.append((float(Zs[-1]), err))
            return None
        self.p[s] = float(Z[-1])
        return Z, orb, _PSI[self.kind](orb.multipliers)

    def narrow(self, sa, sb) -> bool:
        """The bracket [sa, sb] is below `locate_tol` in the parameter."""
        return abs(sb - sa) * abs(self.u[-1]) * self.w[-1] <= self.locate_tol

    def illinois(self, fa, fb):
        """(Z, orbit, value, bracket in p) at the zero, by the Illinois method.

        A ConvergenceError when a trial point and the bisection point after it both fail, or
        when 100 trials do not narrow the bracket to `locate_tol`.
        """
        bracket = IllinoisBracket(0.0, self.L, fa, fb)
        for _ in range(100):
            s = bracket.secant()
            trial = self.at(s)
            if trial is None:
                s = 0.5 * (bracket.lo + bracket.hi)
                trial = self.at(s)
                if trial is None:
                    break
            val = trial[2]
            bracket.update(s, val)
            if self.narrow(bracket.lo, bracket.hi) or val == 0.0:
                return (*trial, (self.p[bracket.lo], self.p[bracket.hi]))
        return ConvergenceError(f"the {self.kind.value} between p={self.p[0.0]:.12g} and "
                                f"p={self.p[self.L]:.12g} was not located to "
                                f"locate_tol={self.locate_tol:.3g}.", None, np.inf, 100)


def switch_period_doubling(make_map, bifurcation: Bifurcation, parameter_range, *,
                           amplitude=1e-3, **kwargs) -> Branch:
    """Continue the period-doubled branch born at a period doubling.

    The doubled map (``iterates`` × 2) has a pitchfork at the bifurcation: the new branch leaves
    perpendicular to p along the eigenvector e of the multiplier −1. Its first point solves
    P²(z, p) = z with e·W⁻²(z − z*) = ε (p free), ε = `amplitude` in scaled units; it is then
    continued by :func:`continue_orbit` with `kwargs`.

    Parameters
    ----------
    make_map : callable ``make_map(p) -> PoincareMap``
    bifurcation : Bifurcation
        Of kind PERIOD_DOUBLING.
    parameter_range : (float, float)
        The range of the doubled branch (it starts inside, next to the bifurcation, and
        leaves along increasing amplitude of the doubling).
    amplitude : float
        ε, the offset along e in scaled units.
    **kwargs
        Options of :func:`continue_orbit` for the doubled branch (``switch_branches`` is
        ignored: no cascade of doublings).

    Returns
    -------
    Branch
        With ``iterates`` twice the parent's.

    Raises
    ------
    ValueError
        Bad arguments.
    ContinuationError
        As for :func:`continue_orbit`; also when the first doubled orbit cannot be found
        (the corrector's failure chained).
    """
    if not isinstance(bifurcation, Bifurcation):
        raise ValueError(f"`bifurcation` must be a hybrid.Bifurcation; got "
                         f"{type(bifurcation).__name__}.")
    if bifurcation.kind is not BifurcationKind.PERIOD_DOUBLING:
        raise ValueError(f"`bifurcation` must be a period doubling; got {bifurcation.kind}.")
    if not callable(make_map):
        raise ValueError(f"`make_map` must be callable as make_map(p) -> PoincareMap; "
                         f"got {type(make_map).__name__}.")
    amplitude = check_positive(amplitude, "amplitude")
    s = dataclasses.replace(_Settings.check(parameter_range, **kwargs), switch_branches=False)
    orb = bifurcation.orbit
    cont = s.continuer(make_map, orb.chart, 2 * orb.map.iterates)
    with _surfacing(cont, s):
        return _switch(cont, bifurcation, s, amplitude)


def _switch(cont: _Continuer, bifurcation: Bifurcation, s: _Settings,
            amplitude: float) -> Branch:
    """:func:`switch_period_doubling` with validated settings.

    ``cont`` is a corrector for the doubled map; errors other than step failures propagate.
    """
    orb = bifurcation.orbit
    k = int(np.argmin(np.abs(orb.multipliers + 1.0)))
    e = np.real(orb.eigenvectors[:, k])
    chart = orb.chart
    w = s.weights(chart)
    u = np.concatenate((e, [0.0]))
    u /= np.linalg.norm(u / w)
    Z0 = np.concatenate((orb.z, [bifurcation.parameter]))
    Z, lin, pm, ch, _ = cont.correct(Z0 + amplitude * u, u / w, w)
    start = cont.orbit(Z, lin, pm, ch)
    # orient the new branch's tangent along increasing amplitude (the secant from the
    # bifurcation point), whichever side of p* the doubled orbits lie
    tau = Z - Z0
    tau /= np.linalg.norm(tau / w)
    tau_p = cont.tangent(Z, lin, pm, w, prev=tau)
    cont.chart0 = start.chart  # the doubled branch's reduced coordinates
    return _continue(cont, s, start, float(Z[-1]), tau_p)
