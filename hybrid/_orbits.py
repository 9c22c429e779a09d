"""Periodic orbits as fixed points of a return map: :func:`find_periodic_orbit`.

Newton's method on G(z) = P(z) ⊖ z = 0 in the reduced coordinates z of the section (⊖ wraps the
phase difference), with the Jacobian J − I of :meth:`PoincareMap.linearize` and a backtracking
line search on |G|∞ (scaled per coordinate). A trial point of the search that the map cannot
run from (no return, or outside its domain: a :class:`~hybrid.StartError`, e.g. a point of an
impact section that approaches the surface) is a failed trial; a search that cannot decrease
G ends in a :class:`~hybrid.ConvergenceError` with its best iterate. The multipliers are the
eigenvalues of J at the fixed point.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from ._errors import ConvergenceError, NoReturnError, StartError
from ._poincare import PoincareMap
from ._sections import SectionChart, SectionPoint
from ._trajectory import Impact, ImpactKind, Trajectory
from ._validate import check_int, check_positive

__all__ = ["ConvergenceError", "PeriodicOrbit", "find_periodic_orbit", "map_error",
           "newton_fixed_point", "orbit_from_linearization", "tightened"]

#: what a trial point of the line search may fail with (it is then rejected and the step
#: halved): no return, no convergence, or a point outside the map's domain (StartError: inside
#: a constraint, or on an impact section but not leaving it); any other error (a user's model
#: raising, a SimulationError) propagates
_TRIAL_FAILURES = (NoReturnError, ConvergenceError, StartError, np.linalg.LinAlgError)


@dataclass(frozen=True)
class PeriodicOrbit:
    """A periodic orbit: a fixed point of a return map and its linear stability.

    Attributes
    ----------
    t : float
        Time (phase modulo the period for a periodic system) of the section point.
    q, v : ndarray, shape (n,)
        Configuration and velocity at the section point.
    multipliers : ndarray, shape (d,), complex
        Eigenvalues of the reduced Jacobian, by decreasing modulus.
    eigenvectors : ndarray, shape (d, d), complex
        Column k is the eigenvector of ``multipliers[k]`` in the reduced coordinates
        (``chart.labels`` names them).
    jacobian : ndarray, shape (d, d)
        Derivative of the return map in reduced coordinates at the fixed point.
    stable : bool
        All multipliers strictly inside the unit circle.
    trajectory : Trajectory
        One period of the orbit (one evaluation of the map from the fixed point).
    impacts : list of Impact
        The impacts of that period.
    chart : SectionChart
        The reduced coordinates.
    residual : float
        Scaled residual of the fixed point.
    iterations : int
        Newton iterations used.
    map : PoincareMap
        The map whose fixed point this is.
    """

    t: float
    q: np.ndarray
    v: np.ndarray
    multipliers: np.ndarray
    eigenvectors: np.ndarray
    jacobian: np.ndarray
    stable: bool
    trajectory: Trajectory
    impacts: list
    chart: SectionChart
    residual: float
    iterations: int
    map: PoincareMap

    @property
    def point(self) -> SectionPoint:
        """(t, q, v) on the section."""
        return SectionPoint(self.t, self.q, self.v)

    @property
    def z(self) -> np.ndarray:
        """Reduced coordinates of the section point, shape (d,)."""
        return self.chart.reduce(self.t, self.q, self.v)

    @property
    def spectral_radius(self) -> float:
        return float(np.abs(self.multipliers[0]))

    def __repr__(self) -> str:
        mu = ", ".join(f"{m:.6g}" for m in self.multipliers)
        return (f"PeriodicOrbit(t={self.t:.10g}, q={self.q}, v={self.v}, multipliers=[{mu}], "
                f"stable={self.stable}, impacts={len(self.impacts)})")


def _spectrum(J):
    mu, V = np.linalg.eig(J)
    order = np.argsort(-np.abs(mu), kind="stable")
    return mu[order].astype(complex), V[:, order].astype(complex)


def orbit_from_linearization(pm, point, lin, chart, residual=0.0, iterations=0) -> PeriodicOrbit:
    """A :class:`PeriodicOrbit` from the linearization `lin` of `pm` at the fixed point."""
    mu, V = _spectrum(lin.jacobian)
    traj = lin.trajectory
    impacts: list[Impact] = list(traj.impacts)
    t = pm.section.wrap(pm.system, point.t)
    return PeriodicOrbit(t, np.array(point.q), np.array(point.v), mu, V, lin.jacobian,
                         bool(np.all(np.abs(mu) < 1.0)), traj, impacts, chart, residual,
                         iterations, pm)


#: each tightening of a return map's integration divides its rtol and atol by this
_TIGHTEN = 100.0
#: the tightest tolerances a tightened map uses (scipy's least rtol is 100 ε)
_RTOL_FLOOR = 101 * np.finfo(float).eps
_ATOL_FLOOR = 1e-18
_TINY = np.finfo(float).tiny


def map_error(pm: PoincareMap, traj: Trajectory, chart: SectionChart) -> float:
    """The estimated error of one evaluation of `pm` due to its impacts, in scaled units.

    An error δ of the gap at an impact (the flow's tolerance carried to f, δ = Σⱼ|∂f/∂qⱼ|(atol +
    rtol|qⱼ|); rtol = 64 ε for a closed-form flow) moves the impact time by δ/|ḟ₋| and the impact
    velocity by |f̈|δ/|ḟ₋| (f̈ = ∇f·q̈ + γ of the free motion): as ḟ₋ → 0 near grazing the map's
    error grows like 1/ḟ₋ however small the tolerances. Returned: the largest of these over the
    impacts of `traj`, the time shift over the chart's time scale and the velocity change
    (over |∇f|) over its velocity scale; inf when `traj` has a GRAZING record (the map is not
    smooth at these tolerances).

    Parameters
    ----------
    pm : PoincareMap
    traj : Trajectory
        One evaluation of `pm`.
    chart : SectionChart

    Returns
    -------
    float
    """
    sysm = pm.system
    n = (chart.reference.shape[0] - 1) // 2
    scales = dict(zip(chart.kept, chart.scales()))
    ref = chart.reference
    sv = min((scales[i] for i in scales if i > n),
             default=max(float(np.max(np.abs(ref[n + 1:]))), 1e-12))
    st = scales.get(0, sysm.period if sysm.period is not None else 1.0)
    time_scale = sysm.period / (2 * np.pi) if sysm.period is not None else 1.0
    rtol, atol = _flow_tolerances(pm)
    err = 0.0
    for imp in traj.impacts:
        if imp.kind is ImpactKind.GRAZING:
            return np.inf
        if imp.kind is ImpactKind.CAPTURE:
            continue
        c = sysm.constraints[imp.constraint]
        t, q, v = imp.t, imp.q, imp.v_minus
        grad = np.asarray(c.gradient_value(t, q), dtype=float)
        fdot = max(abs(c.normal_speed(t, q, v)), _TINY)
        fdd = abs(float(grad @ sysm.acceleration(t, q, v)) + c.gamma_value(t, q, v, time_scale))
        delta = float(np.abs(grad) @ (atol + rtol * np.abs(q)))
        gnorm = max(float(np.linalg.norm(grad)), _TINY)
        err = max(err, delta / fdot / st, fdd * delta / fdot / gnorm / sv)
    return err


def _flow_tolerances(pm: PoincareMap) -> tuple[float, float]:
    """(rtol, atol) of the map's flow.

    Its own for a user `flow` (round-off, 64 ε, for a closed-form one without tolerances),
    else the map's.
    """
    flow = pm.simulate_options.get("flow")
    if flow is None:
        return pm.rtol, pm.atol
    return (float(getattr(flow, "rtol", 64 * np.finfo(float).eps)),
            float(getattr(flow, "atol", 0.0)))


def tightened(pm: PoincareMap) -> PoincareMap | None:
    """`pm` integrated at tolerances 100 × tighter (floored), or None at the floor.

    None also for a map with a user ``flow`` (its tolerances are not the map's).
    """
    if "flow" in pm.simulate_options or pm.rtol <= _RTOL_FLOOR:
        return None
    return pm.with_tolerances(max(pm.rtol / _TIGHTEN, _RTOL_FLOOR),
                              max(pm.atol / _TIGHTEN, _ATOL_FLOOR))


def newton_fixed_point(pm: PoincareMap, z0, chart: SectionChart, *, tol=1e-10, maxiter=50,
                       method="variational"):
    """Newton's method for P(z) = z, with the integration tightened where the map needs it.

    Newton (:func:`_newton`) runs on `pm`; at its fixed point the map's own error due to its impacts
    (:func:`map_error`, scaled) is estimated. When it exceeds `tol` (near grazing: a small impact
    velocity), or the map meets a GRAZING record on the way, the map is re-integrated at tolerances
    100 × tighter (down to rtol = 101 ε, atol = 1e-18; the variational tolerances are kept) and
    Newton continues from there. A fixed point is accepted when the
    map's error estimate is within `tol`, or when the change of the fixed point from the
    previous level, scaled by the ratio of their rtol (the error of the tighter one), is.
    Otherwise ConvergenceError: the orbit cannot be computed to `tol` in double precision.

    Parameters
    ----------
    pm : PoincareMap
    z0 : ndarray, shape (d,)
    chart : SectionChart
    tol : float
        Converged when max |Gᵢ| / scaleᵢ ≤ tol, when a full Newton step is below tol·scale,
        or when no step decreases a residual ≤ 10·tol (the integration noise floor); and the
        accuracy test above.
    maxiter : int
        Newton iterations per tolerance level.
    method : str
        Jacobian method.

    Returns
    -------
    z : ndarray, shape (d,)
    lin : Linearization
        At the converged point.
    residual : float
    iterations : int
        Newton iterations, over all levels.
    pm : PoincareMap
        The map at the tolerances accepted.

    Raises
    ------
    ConvergenceError
    """
    scale = chart.scales()
    z = np.asarray(z0, dtype=float).copy()
    level, prev, total = pm, None, 0
    while True:
        try:
            z_k, lin, res, it = _newton(level, z, chart, tol=tol, maxiter=maxiter,
                                        method=method, polish=level is not pm)
        except _Coarse as coarse:  # a GRAZING record at this level: tighten at once
            nxt = tightened(level)
            if nxt is None:
                raise ConvergenceError(
                    f"the return map meets a grazing contact at the tightest tolerances "
                    f"(rtol={level.rtol:.3g}): no smooth fixed point here.",
                    chart.lift(coarse.z), np.inf, total) from None
            level, z = nxt, coarse.z
            continue
        except ConvergenceError as err:
            nxt = tightened(level)
            if nxt is None and level is not pm:
                raise ConvergenceError(
                    f"{err} The map was re-integrated down to rtol={level.rtol:.3g} for an "
                    "impact velocity small against its scale (near grazing): its integration "
                    f"noise stays above tol={tol:.3g}; a larger `tol` may be met.",
                    err.best, err.residual, total + err.iterations) from err
            if nxt is None or err.best is None or not _sensitive(level, err.best, chart, tol):
                raise
            level, z, total = nxt, chart.reduce(*err.best), total + err.iterations
            continue
        total += it
        err_map = map_error(level, lin.trajectory, chart)
        if err_map <= tol:
            return z_k, lin, res, total, level
        if prev is not None:
            change = float(np.max(np.abs(chart.difference(z_k, prev[0])) / scale))
            if change * level.rtol / prev[1] <= tol:
                return z_k, lin, res, total, level
        nxt = tightened(level)
        if nxt is None:
            raise ConvergenceError(
                f"near grazing the fixed point cannot be computed to tol={tol:.3g}: the return "
                f"map's integration error (estimated {err_map:.3g} in scaled units, from an "
                f"impact velocity small against its scale) does not fall below tol at the "
                f"tightest tolerances rtol={level.rtol:.3g}, atol={level.atol:.3g}; a larger "
                f"`tol` may be met (the best iterate is attached as `.best`).",
                chart.lift(z_k), res, total)
        prev = (z_k, level.rtol)
        level, z = nxt, z_k


class _Coarse(Exception):
    """The map at these tolerances meets a GRAZING record at z: tighten before Newton."""

    def __init__(self, z):
        super().__init__("grazing record at this tolerance")
        self.z = z


def _sensitive(pm, point, chart, tol) -> bool:
    """The map's error at `point` exceeds `tol` (worth tightening), or it cannot run there."""
    try:
        ret = pm.run(*point)
    except _TRIAL_FAILURES:
        return False
    return map_error(pm, ret.trajectory, chart) > tol


def _newton(pm: PoincareMap, z0, chart: SectionChart, *, tol, maxiter, method, polish=False):
    """Newton's method with line search on one map (see :func:`newton_fixed_point`).

    With `polish` (a start from the fixed point of a less accurate map) at least one Newton
    step is taken, so the result is this map's fixed point, not the start.
    """
    scale = chart.scales()
    z = np.asarray(z0, dtype=float).copy()
    best = (np.inf, z.copy())

    def evaluate(zz):
        p = chart.lift(zz)
        lin = pm.linearize(*p, method, chart=chart)
        g = chart.difference(chart.reduce(*lin.point), zz)
        return p, lin, g

    lin, g = _first(pm, evaluate, z, chart)
    res = float(np.max(np.abs(g) / scale))
    for it in range(maxiter + 1):
        if res < best[0]:
            best = (res, z.copy())
        if res <= tol and not (polish and it == 0):
            return z, lin, res, it
        if it == maxiter:
            break
        dz = _newton_step(lin.jacobian, g)
        if np.max(np.abs(dz) / scale) <= tol:
            settled = _settle(evaluate, z + dz, scale, tol)
            if settled is None:
                break
            z, lin, g, res, done = settled
            if done:
                return z, lin, res, it + 1
            continue
        step = _line_search(lambda zz: _quiet(evaluate, zz), z, dz, res, scale)
        if step is None:
            if res <= 10 * tol:  # stagnation at the integration noise, just above tol
                return z, lin, res, it
            break
        z, lin, g, res = step
    raise ConvergenceError(
        f"Newton's method did not converge in {maxiter} iterations: best scaled residual "
        f"{best[0]:.3g} > tol={tol:.3g} (the best iterate is attached as `.best`).",
        chart.lift(best[1]), best[0], maxiter)


def _first(pm, evaluate, z, chart):
    """(lin, g) at the start; ConvergenceError if it does not return, _Coarse at a graze."""
    try:
        _, lin, g = _quiet(evaluate, z)
    except NoReturnError as err:
        raise ConvergenceError(f"the start point does not return to the section: {err}",
                               chart.lift(z), np.inf, 0) from err
    if map_error(pm, lin.trajectory, chart) == np.inf and tightened(pm) is not None:
        raise _Coarse(z)
    return lin, g


def _settle(evaluate, z, scale, tol):
    """After a small Newton step: (z, lin, g, residual, done) at `z`, or None if it fails.

    `done` only if the next step is small too: near grazing the map is so nonlinear (∝ √ of
    the dip) that a step from a Jacobian taken off the fixed point can be small while the
    point is still off.
    """
    try:
        _, lin, g = _quiet(evaluate, z)
    except _TRIAL_FAILURES:
        return None
    res = float(np.max(np.abs(g) / scale))
    done = bool(np.max(np.abs(_newton_step(lin.jacobian, g)) / scale) <= tol)
    return z, lin, g, res, done


def _quiet(evaluate, z):
    """`evaluate(z)` without the Jacobian's grazing warning (a graze is handled by tightening)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="grazing contact", category=RuntimeWarning)
        return evaluate(z)


def _newton_step(J, g) -> np.ndarray:
    """The Newton step dz of (J − I) dz = −g (least squares when J − I is singular)."""
    A = J - np.eye(g.shape[0])
    try:
        return np.linalg.solve(A, -g)
    except np.linalg.LinAlgError:
        return np.linalg.lstsq(A, -g, rcond=None)[0]


def _line_search(evaluate, z, dz, res, scale):
    """Backtrack along `dz` until the scaled residual decreases (Armijo, 10 halvings).

    Returns (z, lin, g, residual) at the accepted point, or None. A trial point that fails
    (:data:`_TRIAL_FAILURES`) counts as no decrease.
    """
    lam = 1.0
    for _ in range(10):
        zt = z + lam * dz
        try:
            _, lint, gt = evaluate(zt)
        except _TRIAL_FAILURES:
            lam *= 0.5
            continue
        rt = float(np.max(np.abs(gt) / scale))
        if rt < (1 - 1e-4 * lam) * res:
            return zt, lint, gt, rt
        lam *= 0.5
    return None


def find_periodic_orbit(pm: PoincareMap, t, q, v, *, tol=1e-10, maxiter=50,
                        method="variational") -> PeriodicOrbit:
    """A periodic orbit through a section point near (t, q, v), by Newton's method.

    Parameters
    ----------
    pm : PoincareMap
        The return map; its `iterates` is the period in returns.
    t : float
    q, v : array_like, shape (n,)
        Initial guess on (or near) the section; it is lifted onto the section first.
    tol : float
        Tolerance on the scaled residual max |P(z)ᵢ − zᵢ| / scaleᵢ (scales:
        :meth:`SectionChart.scales`), and on the estimated error of the fixed point due to
        the map's integration (below).
    maxiter : int
        Most Newton iterations (per tolerance level).
    method : {"variational", "fd"}
        Jacobian used by Newton's method (and for the multipliers).

    Returns
    -------
    PeriodicOrbit
        Its ``map`` is the map at the tolerances the orbit needed (`pm` itself, or `pm`
        re-integrated at tighter ones).

    Notes
    -----
    Near grazing a return map is very sensitive to its own integration error: a gap error
    δ (the flow's tolerance carried to f) moves an impact's velocity by |f̈|δ/|ḟ₋|, so as
    the impact velocity ḟ₋ → 0 the map's error grows like 1/ḟ₋. At the converged point that
    error (in the chart's scales) must be within `tol`;
    otherwise (or when the map meets a GRAZING record, i.e. its tolerances cannot resolve the
    impact) the map is re-integrated at rtol, atol 100 × tighter (down to rtol = 101 ε,
    atol = 1e-18; the variational equations keep their tolerances) and Newton continues.
    A fixed point is accepted when the error estimate is within `tol`, or when the change
    from the previous level scaled by the ratio of their rtol is. When even the tightest
    level cannot meet `tol`, ConvergenceError (never a converged flag on an orbit the
    integration cannot resolve). A small Newton step counts as convergence only if the next
    step is small too.

    Raises
    ------
    ConvergenceError
        Newton did not converge; ``.best`` holds the best iterate. Its own trial points that
        leave the map's domain are failed trials, not errors.
    ValueError
        Bad arguments.
    StartError
        The guess (t, q, v) itself cannot start the map (a ValueError), e.g. a point of an
        impact section that approaches the surface.
    """
    tol = check_positive(tol, "tol")
    maxiter = check_int(maxiter, "maxiter", 1)
    if not isinstance(pm, PoincareMap):
        raise ValueError(f"`pm` must be a hybrid.PoincareMap; got {type(pm).__name__}.")
    q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
    chart = pm.chart(t, q, v)
    z0 = chart.reduce(t, q, v)
    z, lin, res, it, level = newton_fixed_point(pm, z0, chart, tol=tol, maxiter=maxiter,
                                                method=method)
    return orbit_from_linearization(level, chart.lift(z), lin, chart, res, it)
