"""Periodic orbits as fixed points of a return map: :func:`find_periodic_orbit`.

Newton's method on G(z) = P(z) ⊖ z = 0 in the reduced coordinates z of the section (⊖ wraps the
phase difference), with the Jacobian J − I of :meth:`PoincareMap.linearize` and a backtracking
line search on |G|∞ (scaled per coordinate). The multipliers are the eigenvalues of J at the
fixed point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._errors import ConvergenceError, NoReturnError
from ._poincare import PoincareMap
from ._sections import SectionChart, SectionPoint
from ._trajectory import Impact, Trajectory
from ._validate import check_int, check_positive

__all__ = ["ConvergenceError", "PeriodicOrbit", "find_periodic_orbit", "newton_fixed_point",
           "orbit_from_linearization"]

#: what a trial point of the line search may fail with (it is then rejected and the step
#: halved); any other error (a user's model raising, a SimulationError) propagates
_TRIAL_FAILURES = (NoReturnError, ConvergenceError, np.linalg.LinAlgError)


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


def newton_fixed_point(pm: PoincareMap, z0, chart: SectionChart, *, tol=1e-10, maxiter=50,
                       method="variational"):
    """Newton's method for P(z) = z in the reduced coordinates of `chart`.

    Parameters
    ----------
    pm : PoincareMap
    z0 : ndarray, shape (d,)
    chart : SectionChart
    tol : float
        Converged when max |Gᵢ| / scaleᵢ ≤ tol, when a full Newton step is below tol·scale,
        or when no step decreases a residual ≤ 10·tol (the integration noise floor).
    maxiter : int
    method : str
        Jacobian method.

    Returns
    -------
    z : ndarray, shape (d,)
    lin : Linearization
        At the converged point.
    residual : float
    iterations : int

    Raises
    ------
    ConvergenceError
    """
    scale = chart.scales()
    z = np.asarray(z0, dtype=float).copy()
    best = (np.inf, z.copy())

    def evaluate(zz):
        p = chart.lift(zz)
        lin = pm.linearize(*p, method, chart=chart)
        g = chart.difference(chart.reduce(*lin.point), zz)
        return p, lin, g

    try:
        p, lin, g = evaluate(z)
    except NoReturnError as err:
        raise ConvergenceError(f"the start point does not return to the section: {err}",
                               chart.lift(z), np.inf, 0) from err
    res = float(np.max(np.abs(g) / scale))
    for it in range(maxiter + 1):
        if res < best[0]:
            best = (res, z.copy())
        if res <= tol:
            return z, lin, res, it
        if it == maxiter:
            break
        dz = _newton_step(lin.jacobian, g)
        if np.max(np.abs(dz) / scale) <= tol:
            z = z + dz
            try:
                p, lin, g = evaluate(z)
            except _TRIAL_FAILURES:
                break
            return z, lin, float(np.max(np.abs(g) / scale)), it + 1
        step = _line_search(evaluate, z, dz, res, scale)
        if step is None:
            if res <= 10 * tol:  # stagnation at the integration noise, just above tol
                return z, lin, res, it
            break
        z, lin, g, res = step
    raise ConvergenceError(
        f"Newton's method did not converge in {maxiter} iterations: best scaled residual "
        f"{best[0]:.3g} > tol={tol:.3g} (the best iterate is attached as `.best`).",
        chart.lift(best[1]), best[0], maxiter)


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
        :meth:`SectionChart.scales`).
    maxiter : int
        Most Newton iterations.
    method : {"variational", "fd"}
        Jacobian used by Newton's method (and for the multipliers).

    Returns
    -------
    PeriodicOrbit

    Raises
    ------
    ConvergenceError
        Newton did not converge; ``.best`` holds the best iterate.
    ValueError
        Bad arguments.
    """
    tol = check_positive(tol, "tol")
    maxiter = check_int(maxiter, "maxiter", 1)
    if not isinstance(pm, PoincareMap):
        raise ValueError(f"`pm` must be a hybrid.PoincareMap; got {type(pm).__name__}.")
    q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
    chart = pm.chart(t, q, v)
    z0 = chart.reduce(t, q, v)
    z, lin, res, it = newton_fixed_point(pm, z0, chart, tol=tol, maxiter=maxiter, method=method)
    return orbit_from_linearization(pm, chart.lift(z), lin, chart, res, it)
