"""Following a periodic orbit in one parameter: :func:`continue_orbit`.

Pseudo-arclength continuation of the fixed points of ``make_map(p)`` in Z = (z, p), z the
reduced coordinates of the starting orbit's chart. Each step predicts along the unit tangent
τ (the null vector of [J − I, ∂G/∂p], ∂G/∂p by central differences in p) and corrects with
Newton's method on {G(z, p) = 0, τ·W(Z − Z_pred) = 0} (W: the per-coordinate scaling, so the
phase, heights, velocities and p are comparable). The step grows after easy corrections and is
halved after failures.

Test functions on the branch, with μ the multipliers:

* fold (a multiplier through +1): ψ = det(J − I);
* period doubling (through −1): ψ = det(J + I);
* Neimark–Sacker (a complex pair through |μ| = 1): ψ = Πᵢ<ⱼ (μᵢμⱼ − 1) (bialternate
  product), accepted only if a complex pair sits on the unit circle at the zero (otherwise it is
  a neutral saddle, not reported);
* grazing: ψ = the smallest interior local minimum of any constraint gap along the orbit's flight
  segments (a flight touching a constraint with zero normal velocity), and a change in the number
  of impacts per period; and, for an impacting orbit whose impact velocity vanishes (the branch
  ends there), the smallest normal impact speed over the chart's velocity scale: while it
  decreases, each step goes at most 80 % of the way to its linearly extrapolated zero (so the
  predictor never crosses the grazing), and GRAZING is reported at the extrapolated zero once
  two successive estimates agree to `locate_tol` (v⁻ is linear in the parameter near a generic
  grazing of a periodic orbit: docs/impact-oscillator.md).

Near grazing the maps are re-integrated at tighter tolerances where their error (as in
:func:`find_periodic_orbit`) exceeds `tol`, for the rest of the branch, and ∂G/∂p takes a
step that keeps the impacts of the runs at p ± h those of p (normal speeds within 5 %),
shrinking 10 × until it does: a fixed step would cross the grazing.

A sign change between two branch points is located by the secant (Illinois) method on the
arclength along the chord, each trial corrected back onto the branch, to |Δp| ≤ `locate_tol`.
At a period doubling, :func:`switch_period_doubling` starts the doubled branch (``iterates`` × 2)
from the bifurcation point plus ε times the eigenvector of −1.
"""

from __future__ import annotations

import dataclasses
import enum
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import minimize_scalar

from ._bracket import IllinoisBracket
from ._errors import ContinuationError, ConvergenceError, NoReturnError
from ._orbits import (
    PeriodicOrbit,
    _newton_step,
    map_error,
    orbit_from_linearization,
    tightened,
)
from ._poincare import JacobianMethod, PoincareMap, _method
from ._sections import ImpactSection, SectionChart
from ._trajectory import ImpactKind
from ._validate import check_positive

__all__ = ["Bifurcation", "BifurcationKind", "Branch", "ContinuationError", "continue_orbit",
           "switch_period_doubling"]


#: a located grazing must bring the relative flight gap below this
_GRAZE_TOL = 1e-6
_GRAZED = "stopped at a grazing: beyond it the orbit has other impacts."
#: what a trial point may fail with: it is recorded on the branch and the step is retried
#: (smaller); any other error stops the continuation with a chained ContinuationError
_STEP_FAILURES = (ConvergenceError, NoReturnError, np.linalg.LinAlgError)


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
        The orbit at the located point (its multipliers, eigenvectors, trajectory).
    test_value : float
        The test function there (≈ 0).
    index : int
        Position in the branch: between points ``index`` and ``index + 1``.
    """

    kind: BifurcationKind
    parameter: float
    orbit: PeriodicOrbit
    test_value: float
    index: int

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
        Reduced coordinates (``chart.labels``) of each orbit's section point.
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
        location and a branch switch that could not start (at the bifurcation's parameter,
        the exception then possibly a :class:`ContinuationError`). After a failure the step
        is halved and retried.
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


def _flight_min_gap(orbit: PeriodicOrbit) -> float:
    """Smallest interior local minimum of every constraint gap over the flights.

    Normalized by the largest gap over the flights; inf when there is no interior minimum.
    """
    traj = orbit.trajectory
    sysm = orbit.map.system
    times = [traj.t[0]] + [i.t for i in traj.impacts] + [traj.t[-1]]
    best, top = np.inf, 0.0
    for a, b in zip(times[:-1], times[1:]):
        if b - a <= 1e-12 * max(1.0, abs(b)):
            continue
        ts = np.linspace(a, b, 257)[1:-1]
        Q, _ = traj(ts)
        for c in sysm.constraints:
            f = np.array([float(c.gap(tt, qq)) for tt, qq in zip(ts, Q)])
            top = max(top, float(np.max(f)))
            for j in range(1, f.shape[0] - 1):
                if f[j] <= f[j - 1] and f[j] <= f[j + 1]:
                    def gap(tt, c=c):
                        qq, _ = traj(tt)
                        return float(c.gap(tt, qq))
                    res = minimize_scalar(gap, bounds=(ts[j - 1], ts[j + 1]), method="bounded",
                                          options={"xatol": 1e-13 * max(1.0, abs(b))})
                    best = min(best, float(res.fun))
    if not np.isfinite(best):
        return np.inf
    return best / max(top, np.finfo(float).tiny)


def _impact_speed(orbit: PeriodicOrbit, speed_scale: float) -> float:
    """Smallest normal impact speed of the orbit's impacts over `speed_scale` (inf: none).

    It goes to 0 where an impacting orbit grazes (its impact velocity vanishes). On an
    impact section the last impact of the period is the one the orbit starts from, and its
    recorded pre-impact speed is that of the map's image, which near grazing carries the
    map's large integration error; that impact is measured instead by the section point's
    own post-impact normal speed |ḟ₊| (exact on the branch; for Newton's law r|ḟ₋|).
    """
    sysm = orbit.map.system
    impacts = [i for i in orbit.impacts
               if i.kind not in (ImpactKind.GRAZING, ImpactKind.CAPTURE)]
    section = orbit.map.section
    own = None
    if isinstance(section, ImpactSection) and impacts \
            and impacts[-1].constraint == section.constraint:
        impacts = impacts[:-1]
        c = sysm.constraints[section.constraint]
        own = abs(c.normal_speed(orbit.t, orbit.q, orbit.v))
    speeds = [abs(sysm.constraints[i.constraint].normal_speed(i.t, i.q, i.v_minus))
              for i in impacts] + ([] if own is None else [own])
    return min(speeds, default=np.inf) / speed_scale


def _velocity_scale(chart: SectionChart) -> float:
    """The chart's smallest velocity scale (its v entries), or 1."""
    n = (chart.reference.shape[0] - 1) // 2
    sc = [s for i, s in zip(chart.kept, chart.scales()) if i > n]
    return min(sc, default=1.0)


def _n_impacts(orbit: PeriodicOrbit) -> int:
    return sum(1 for i in orbit.impacts if i.kind is not ImpactKind.GRAZING)


# --------------------------------------------------------------------------- the continuer
class _Continuer:
    def __init__(self, make_map, chart, iterates, tol, method, fd_parameter_step):
        self.make_map = make_map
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

    def map_at(self, p) -> PoincareMap:
        self.last_parameter = float(p)
        pm = self.make_map(float(p))
        if not isinstance(pm, PoincareMap):
            raise ValueError(f"`make_map` must return a hybrid.PoincareMap; got "
                             f"{type(pm).__name__}.")
        if pm.iterates != self.iterates:
            pm = pm.with_iterates(self.iterates)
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

    def residual(self, z, p):
        """G(z, p), the Jacobian J − I and the linearization, at (z, p)."""
        pm = self.map_at(p)
        chart = self.chart_at(pm, z)
        pt = chart.lift(z)
        lin = pm.linearize(pt.t, pt.q, pt.v, self.method, chart=chart)
        g = chart.difference(chart.reduce(*lin.point), z)
        return g, lin, pm, chart

    def dg_dp(self, z, p, traj=None):
        """∂G/∂p by central differences whose step cannot cross a grazing.

        The step starts at ``fd_parameter_step · max(1, |p|)`` (or 10 × the last step
        accepted, if smaller) and is divided by 10 while the runs at p ± h do not have the
        impacts of the run `traj` at p, each normal impact speed within 5 % (near grazing the
        impact velocity, and with it the map, changes on the scale of the dip depth v⁻²/2f̈,
        so a fixed step would cross the grazing or difference across its square root).
        """
        h = self.hp * max(1.0, abs(p))
        if self.h_last is not None:
            h = min(h, 10.0 * self.h_last)
        ref = None if traj is None else _impact_speeds(self.map_at(p).system, traj)
        out: list = []
        for _ in range(12):
            out, ok = [], True
            for s in (1.0, -1.0):
                pm = self.map_at(p + s * h)
                chart = self.chart_at(pm, z)
                ret = pm.run(*chart.lift(z))
                out.append(chart.difference(chart.reduce(*ret.point), z))
                if ref is not None:
                    ok = ok and _same_impacts(ref, _impact_speeds(pm.system, ret.trajectory))
            if ok:
                break
            h *= 0.1
        self.h_last = h
        return (out[0] - out[1]) / (2 * h)

    def tangent(self, z, p, J, prev=None, w=None, traj=None):
        d = z.shape[0]
        A = np.hstack((J - np.eye(d), self.dg_dp(z, p, traj)[:, None]))
        # null vector in scaled coordinates Y = Z / w
        _, _, Vt = np.linalg.svd(A * w[None, :])
        tau = Vt[-1] * w
        tau /= np.linalg.norm(tau / w)
        if prev is not None and np.dot(tau / w, prev / w) < 0:
            tau = -tau
        return tau

    def correct(self, Zp, tau, w, maxiter=10):
        """Newton on {G = 0, τ·W⁻²(Z − Zp) = 0}; returns (Z, lin, pm, chart, iterations)."""
        Z = Zp.copy()
        d = Z.shape[0] - 1
        scale = w[:d]
        last, start = np.inf, 0
        for it in range(maxiter + 3):  # up to 3 more for tightened maps (refine)
            g, lin, pm, chart = self.residual(Z[:d], Z[d])
            c = float(np.dot(tau / w, (Z - Zp) / w))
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
            Gp = self.dg_dp(Z[:d], Z[d], lin.trajectory)
            A = np.zeros((d + 1, d + 1))
            A[:d, :d] = lin.jacobian - np.eye(d)
            A[:d, d] = Gp
            A[d] = tau / w**2
            dZ = np.linalg.solve(A, -np.concatenate((g, [c])))
            Z = Z + dZ
            if np.max(np.abs(dZ) / w) <= self.tol:
                g, lin, pm, chart = self.residual(Z[:d], Z[d])
                # the small step counts only if the next one is small too: near grazing the
                # map is so nonlinear (∝ √ of the dip) that a step from a Jacobian taken
                # away from the fixed point can be small while the point is still off
                # and the orbit at this p must be its fixed point to tol: the step at fixed p
                # too, (J − I)⁻¹G, or p absorbs a residual that moves a near-grazing orbit
                A[:d, :d] = lin.jacobian - np.eye(d)
                c = float(np.dot(tau / w, (Z - Zp) / w))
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

    def orbit(self, Z, lin, pm, chart):
        d = Z.shape[0] - 1
        return orbit_from_linearization(pm, chart.lift(Z[:d]), lin, chart)


def _impact_speeds(system, traj) -> list:
    """(constraint, |ḟ₋|) of each impulsive impact of `traj`, in order."""
    return [(i.constraint, abs(system.constraints[i.constraint].normal_speed(i.t, i.q,
                                                                            i.v_minus)))
            for i in traj.impacts if i.kind not in (ImpactKind.GRAZING, ImpactKind.CAPTURE)]


def _same_impacts(ref, other, rel=0.05) -> bool:
    """The same impacts (constraints, in order) with normal speeds within `rel` of `ref`."""
    return len(ref) == len(other) and all(
        a[0] == b[0] and abs(a[1] - b[1]) <= rel * a[1] for a, b in zip(ref, other))


def _tests(orbit, kinds):
    mu = orbit.multipliers
    out = {}
    if BifurcationKind.FOLD in kinds:
        out[BifurcationKind.FOLD] = _psi_fold(mu)
    if BifurcationKind.PERIOD_DOUBLING in kinds:
        out[BifurcationKind.PERIOD_DOUBLING] = _psi_pd(mu)
    if BifurcationKind.NEIMARK_SACKER in kinds:
        out[BifurcationKind.NEIMARK_SACKER] = _psi_ns(mu)
    if BifurcationKind.GRAZING in kinds:
        out[BifurcationKind.GRAZING] = _flight_min_gap(orbit)
    return out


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
              tol=1e-10, locate_tol=1e-8, detect=tuple(BifurcationKind), switch_branches=False,
              method="variational", fd_parameter_step=1e-6, direction=None) -> _Settings:
        """The options of :func:`continue_orbit`, validated (a ValueError naming the bad one)."""
        p0, p1 = _check_range(parameter_range)
        method = _method(method)
        fd_parameter_step = check_positive(fd_parameter_step, "fd_parameter_step")
        if direction is not None and direction not in (-1, 1):
            raise ValueError(f"`direction` must be +1, -1 or None; got {direction!r}.")
        tol = check_positive(tol, "tol")
        locate_tol = check_positive(locate_tol, "locate_tol")
        if not (isinstance(max_points, (int, np.integer)) and max_points >= 2):
            raise ValueError(f"`max_points` must be an int >= 2; got {max_points!r}.")
        kinds = _check_kinds(detect)
        span = abs(p1 - p0) / _parameter_scale(p0, p1)
        step = 0.01 * span if step is None else check_positive(step, "step")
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
                          self.fd_parameter_step)


def _parameter_scale(p0: float, p1: float) -> float:
    return max(abs(p0), abs(p1), abs(p1 - p0))


@contextmanager
def _surfacing(cont: _Continuer):
    """Re-raise any error that is not a continuation failure as a ContinuationError (chained)."""
    try:
        yield
    except ContinuationError:
        raise
    except Exception as err:
        where = "" if cont.last_parameter is None else f" at p={cont.last_parameter:.12g}"
        raise ContinuationError(f"the continuation stopped{where}: {type(err).__name__}: "
                                f"{err}", tuple(cont.failures)) from err


def continue_orbit(make_map, parameter_range, orbit: PeriodicOrbit, *, step=None,
                   max_step=None, min_step=None, max_points=200, tol=1e-10, locate_tol=1e-8,
                   detect=tuple(BifurcationKind), switch_branches=False, method="variational",
                   fd_parameter_step=1e-6, direction=None, parameter=None) -> Branch:
    """Continue a periodic orbit in one parameter by pseudo-arclength continuation.

    Parameters
    ----------
    make_map : callable ``make_map(p) -> PoincareMap``
        The return map at parameter p (same section type and dimension for every p).
    parameter_range : (float, float)
        (p_start, p_end): the branch is followed from `orbit` towards p_end until p leaves the
        closed interval between them (folds may turn it back).
    orbit : PeriodicOrbit
        The starting orbit (e.g. from :func:`find_periodic_orbit`); its chart fixes the
        reduced coordinates of the whole branch.
    step : float, optional
        First arclength step in scaled units (default 1 % of |p_end − p_start| / scale_p).
    max_step, min_step : float, optional
        Step bounds (defaults: 10 × and 1e-4 × the first step).
    max_points : int
        Most branch points.
    tol : float
        Corrector tolerance (scaled residual).
    locate_tol : float
        Bifurcations are located to |Δp| ≤ locate_tol.
    detect : iterable of BifurcationKind
        Which special points to detect.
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
        Its ``failures`` records the trial points where the corrector failed.

    Raises
    ------
    ValueError
        Bad arguments.
    ContinuationError
        When not even one step can be taken, or when the computation raises an error that is
        not a step failure (:class:`ConvergenceError` of the corrector,
        :class:`NoReturnError`, :class:`numpy.linalg.LinAlgError`): e.g. `make_map` raising,
        or a :class:`SimulationError` of the model. That error is chained as ``__cause__``.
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
    with _surfacing(cont):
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
    if tau is None:
        sgn = np.sign(s.p1 - pstart) if s.direction is None else np.sign(s.direction)
        tau = cont.tangent(Z[:d], pstart, orbit.jacobian, w=w, traj=orbit.trajectory)
        if tau[d] * sgn < 0:
            tau = -tau
    tracer = _Tracer(cont, s, orbit, Z, tau, w)
    tracer.run()
    if len(tracer.orbits) < 2:
        cause = cont.failures[-1][1] if cont.failures else None
        raise ContinuationError(f"no continuation step succeeded from p={pstart!r}: "
                                f"{tracer.message}", tuple(cont.failures)) from cause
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


class _Tracer:
    """One branch being traced: the accepted points, their test values, the bifurcations."""

    def __init__(self, cont: _Continuer, s: _Settings, orbit: PeriodicOrbit, Z, tau, w):
        self.cont, self.s, self.w = cont, s, w
        self.d = Z.shape[0] - 1
        self.orbits = [orbit]
        self.Zs = [Z]
        self.tests = [_tests(orbit, s.kinds)]
        self.counts = [_n_impacts(orbit)]
        self.bifs: list[Bifurcation] = []
        self.message = "reached max_points."
        self.Z, self.tau = Z, tau
        self.ds = s.step
        self.tried_graze = False
        #: the smallest impact speed of each point over the chart's velocity scale, and the
        #: parameters where it extrapolates to zero (an impacting orbit grazing)
        self.speed_scale = _velocity_scale(orbit.chart)
        self.speeds = [_impact_speed(orbit, self.speed_scale)]
        self.graze_at: list[float] = []

    def run(self) -> None:
        """Step until the branch ends (``message`` says why).

        It ends when the range is left, a grazing is met, the step underflows or the points
        run out.
        """
        while len(self.orbits) < self.s.max_points and self.step():
            pass

    def step(self) -> bool:
        """One predictor–corrector step; False when the branch ends here."""
        self._towards_grazing()
        pred = self.Z + self.ds * self.tau
        try:
            Zn, lin, pm, ch, its = self.cont.correct(pred, self.tau, self.w)
        except _STEP_FAILURES as err:
            self.cont.failures.append((float(pred[self.d]), err))
            return self._after_failure(pred)
        self.tried_graze = False
        return self._accept(Zn, lin, pm, ch, its)

    def _after_failure(self, pred) -> bool:
        gz = self.tests[-1].get(BifurcationKind.GRAZING, np.inf)
        if not self.tried_graze and np.isfinite(gz) and gz > 0:
            # past a grazing the map is another (nonsmooth) one and the corrector fails:
            # bisect between the last point and the failed prediction
            self.tried_graze = True
            b = _locate(self.cont, BifurcationKind.GRAZING, self.Z, pred, gz, -1.0, self.w,
                        self.s.locate_tol, len(self.orbits) - 1, self.counts[-1])
            if b is not None and b.test_value < _GRAZE_TOL:
                self.bifs.append(b)
                self.message = _GRAZED
                return False
        self.ds *= 0.5
        if self.ds < self.s.min_step:
            self.message = (f"the step fell below min_step={self.s.min_step:.3g} at "
                            f"p={self.Z[self.d]:.12g}.")
            return False
        return True

    def _accept(self, Zn, lin, pm, ch, its) -> bool:
        d = self.d
        new = self.cont.orbit(Zn, lin, pm, ch)
        tau_n = self.cont.tangent(Zn[:d], Zn[d], lin.jacobian, prev=self.tau, w=self.w,
                                  traj=lin.trajectory)
        tn = _tests(new, self.s.kinds)
        if self._detect(Zn, new, tn):
            self.message = _GRAZED
            return False
        self.orbits.append(new)
        self.Zs.append(Zn)
        self.tests.append(tn)
        self.counts.append(_n_impacts(new))
        self.speeds.append(_impact_speed(new, self.speed_scale))
        self.Z, self.tau = Zn, tau_n
        if self._grazed_by_impact_speed():
            return False
        self.ds = min(self.s.max_step, self.ds * 1.5) if its <= 3 else self.ds
        lo, hi = self.s.bounds
        if not lo <= Zn[d] <= hi:
            self.message = "left the parameter range."
            return False
        return True

    def _arclength_to_grazing(self) -> float:
        """Arclength to where the impact speed extrapolates (linearly) to zero; inf if rising."""
        if BifurcationKind.GRAZING not in self.s.kinds or len(self.speeds) < 2:
            return np.inf
        a, b = self.speeds[-2], self.speeds[-1]
        if not (np.isfinite(a) and np.isfinite(b) and b < a):
            return np.inf
        ds = float(np.linalg.norm((self.Zs[-1] - self.Zs[-2]) / self.w))
        return b * ds / (a - b)

    def _towards_grazing(self) -> None:
        """Near an impacting orbit's grazing, steps go at most 80 % of the way to it.

        The distance is estimated from the impact velocity (linear in the arclength near
        grazing, docs/impact-oscillator.md): the predictor never jumps past the grazing,
        where the map loses its impact, and the points approach it geometrically.
        """
        self.ds = min(self.ds, 0.8 * self._arclength_to_grazing())

    def _grazed_by_impact_speed(self) -> bool:
        """Report GRAZING where the impact speed's extrapolated zero is known to `locate_tol`.

        The zero p_g of the linear extrapolation of the impact speed through the last two
        points is recomputed at each point of the approach; when two successive estimates
        agree to ``locate_tol`` the branch ends there with a GRAZING bifurcation at p_g (the
        orbit: the last point, its test value its impact speed over the velocity scale).
        """
        if not np.isfinite(self._arclength_to_grazing()):
            self.graze_at.clear()
            return False
        d = self.d
        pa, pb = self.Zs[-2][d], self.Zs[-1][d]
        a, b = self.speeds[-2], self.speeds[-1]
        self.graze_at.append(float(pb - b * (pb - pa) / (b - a)))
        if len(self.graze_at) < 2 or abs(self.graze_at[-1] - self.graze_at[-2]) \
                > self.s.locate_tol:
            return False
        pg = self.graze_at[-1]
        self.bifs.append(Bifurcation(BifurcationKind.GRAZING, pg, self.orbits[-1], b,
                                     len(self.orbits) - 1))
        self.message = (f"stopped at a grazing: the impact velocity vanishes at p={pg:.12g}; "
                        "beyond it the orbit has other impacts.")
        return True

    def _detect(self, Zn, new: PeriodicOrbit, tn: dict) -> bool:
        """Locate the zeros of the test functions between the last point and `Zn`.

        Returns True when the orbit grazed (the branch ends there).
        """
        k = len(self.orbits) - 1
        grazed = False
        for kind, val in tn.items():
            old = self.tests[-1][kind]
            if kind is BifurcationKind.GRAZING:
                grazed = _n_impacts(new) != self.counts[-1] or (
                    np.isfinite(old) and np.isfinite(val) and old * val < 0)
                crossed = grazed
            else:
                crossed = old * val < 0
            if crossed:
                b = _locate(self.cont, kind, self.Z, Zn, old, val, self.w, self.s.locate_tol,
                            k, self.counts[-1])
                if b is not None:
                    self.bifs.append(b)
        return grazed

    def branch(self) -> Branch:
        """The traced points as a :class:`Branch` (no children, no failures yet)."""
        d = self.d
        orbits = self.orbits
        return Branch(np.array([z[d] for z in self.Zs]), np.array([z[:d] for z in self.Zs]),
                      np.array([o.multipliers for o in orbits]),
                      np.array([o.stable for o in orbits]), orbits, self.bifs,
                      self.cont.chart0, self.cont.iterates, self.message)


def _locate(cont, kind, Za, Zb, fa, fb, w, locate_tol, index, count_a):
    """Zero of the test function between branch points Za and Zb.

    Trial points lie on hyperplanes perpendicular to the chord at arclength s, each corrected
    onto the branch. Fold, period doubling and Neimark–Sacker: Illinois (secant with a bracket)
    on the smooth test function. Grazing: bisection on "the orbit still clears the constraint
    with the same impacts" (past the grazing the map is a different one).
    """
    chord = _Chord(cont, kind, Za, Zb, w, locate_tol, count_a)
    best = chord.bisect_grazing(fa) if chord.grazing else chord.illinois(fa, fb)
    if best is None:
        return None
    Z, orb, val = best
    if kind is BifurcationKind.NEIMARK_SACKER:
        mu = orb.multipliers
        if not np.any((np.abs(mu.imag) > 1e-8) & (np.abs(np.abs(mu) - 1) < 1e-4)):
            return None  # a neutral saddle (two real μ with μᵢμⱼ = 1)
    return Bifurcation(kind, float(Z[-1]), orb, float(val), index)


class _Chord:
    """Trial points of :func:`_locate` on the chord from Za to Zb, by arclength s ∈ [0, L]."""

    def __init__(self, cont, kind, Za, Zb, w, locate_tol, count_a):
        self.cont, self.kind, self.Za, self.w = cont, kind, Za, w
        self.locate_tol, self.count_a = locate_tol, count_a
        chord = Zb - Za
        self.L = float(np.linalg.norm(chord / w))
        self.u = chord / self.L
        self.grazing = kind is BifurcationKind.GRAZING

    def at(self, s):
        """(Z, orbit, test value) of the branch point on the hyperplane at s, or None."""
        Zs = self.Za + s * self.u
        try:
            Z, lin, pm, ch, _ = self.cont.correct(Zs, self.u, self.w)
        except _STEP_FAILURES as err:
            self.cont.failures.append((float(Zs[-1]), err))
            return None
        orb = self.cont.orbit(Z, lin, pm, ch)
        if not self.grazing:
            return Z, orb, _tests(orb, {self.kind})[self.kind]
        val = _flight_min_gap(orb)
        if _n_impacts(orb) != self.count_a or not np.isfinite(val) or val <= 0:
            return Z, orb, -1.0
        return Z, orb, val

    def narrow(self, sa, sb) -> bool:
        """The bracket [sa, sb] is below `locate_tol` in the parameter."""
        return abs(sb - sa) * abs(self.u[-1]) * self.w[-1] <= self.locate_tol

    def bisect_grazing(self, fa):
        """The last trial point that still clears the constraint, by bisection."""
        sa, sb, best = 0.0, self.L, None
        for _ in range(100):
            s = 0.5 * (sa + sb)
            trial = self.at(s)
            if trial is None:
                sb = s
                continue
            val = trial[2]
            if val * fa > 0:
                sa, fa, best = s, val, trial
            else:
                sb = s
            if self.narrow(sa, sb) or val == 0.0:
                break
        return best

    def illinois(self, fa, fb):
        """The zero of the smooth test function, by the Illinois method."""
        bracket, best = IllinoisBracket(0.0, self.L, fa, fb), None
        for _ in range(100):
            s = bracket.secant()
            trial = self.at(s)
            if trial is None:
                s = 0.5 * (bracket.lo + bracket.hi)
                trial = self.at(s)
                if trial is None:
                    return None
            val = trial[2]
            bracket.update(s, val)
            best = trial
            if self.narrow(bracket.lo, bracket.hi) or val == 0.0:
                break
        return best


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
    with _surfacing(cont):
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
    d = chart.dim
    w = s.weights(chart)
    u = np.concatenate((e, [0.0]))
    u /= np.linalg.norm(u / w)
    Z0 = np.concatenate((orb.z, [bifurcation.parameter]))
    Z, lin, pm, ch, _ = cont.correct(Z0 + amplitude * u, u, w)
    start = cont.orbit(Z, lin, pm, ch)
    # orient the new branch's tangent along increasing amplitude (the secant from the
    # bifurcation point), whichever side of p* the doubled orbits lie
    tau = Z - Z0
    tau /= np.linalg.norm(tau / w)
    tau_p = cont.tangent(Z[:d], Z[d], lin.jacobian, prev=tau, w=w, traj=lin.trajectory)
    cont.chart0 = start.chart  # the doubled branch's reduced coordinates
    return _continue(cont, s, start, float(Z[d]), tau_p)
