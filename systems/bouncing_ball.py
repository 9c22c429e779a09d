"""The bouncing ball: on a fixed floor, and on a harmonically vibrating table.

The table height is s(t) = a sin ωt with a = Γ g / ω² (Γ: dimensionless acceleration). The ball
has q = [height], A = [[1]], F = [−g] and the constraint f = q − s(t) ≥ 0 with surface velocity
ṡ(t) = aω cos ωt; in contact f̈ = q̈ + aω² sin ωt (the exact γ = aω² sin ωt is given to the
constraint). Between impacts the flight is an exact parabola, which gives an impact
sequence independent of any integrator (:func:`exact_table_impacts`).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial

import numpy as np
from scipy.optimize import brentq

from hybrid import (
    Constraint,
    MechanicalSystem,
    Newton,
    check_int,
    check_nonnegative,
    check_positive,
    check_real,
    check_restitution,
)

__all__ = [
    "PeriodicOrbitData",
    "exact_table_impacts",
    "flight_errors",
    "fixed_floor",
    "floor_impact_times",
    "period_m_orbit",
    "period_m_stability_interval",
    "vibrating_table",
]


def vibrating_table(restitution, gamma, omega=2 * np.pi, g=9.81, law=None):
    """A ball bouncing on a table that oscillates as s(t) = a sin ωt, a = Γ g / ω².

    Parameters
    ----------
    restitution : float
        Newton's coefficient r in [0, 1] (ignored when `law` is given).
    gamma : float
        Dimensionless table acceleration Γ = a ω² / g, ≥ 0.
    omega : float
        Angular frequency ω of the table.
    g : float
        Gravity.
    law : ImpactLaw, optional
        Impact law (default ``Newton(restitution)``).

    Returns
    -------
    MechanicalSystem
        q = [height], constraint "table" f = q − a sin ωt (with its surface velocity and the
        exact γ = aω² sin ωt of f̈ = q̈ + γ), ``period = 2π/ω``.
    """
    r = check_restitution(restitution, "restitution")
    gamma = check_nonnegative(gamma, "gamma")
    omega = check_positive(omega, "omega")
    g = check_positive(g, "g")
    a = gamma * g / omega**2
    law = Newton(r) if law is None else law
    table = Constraint(
        gap=partial(_table_gap, a=a, omega=omega),
        gradient=_unit_gradient,
        velocity=partial(_table_velocity, a=a, omega=omega),
        gamma=partial(_table_gamma, a=a, omega=omega),
        law=law,
        name="table",
        vectorized=True,
    )
    return MechanicalSystem(np.eye(1), partial(_constant, value=np.array([-g])), [table],
                            period=2 * np.pi / omega)


# The callables of the systems are module-level functions (bound with functools.partial), so
# that the systems pickle (hybrid.sweep runs them in other processes), written in the numpy
# that numba compiles, with positional-or-keyword parameters (hybrid._compiled runs them).

def _table_gap(t, q, a, omega):
    return q[0] - a * np.sin(omega * t)


def _unit_gradient(t, q):
    return np.ones_like(q)


def _table_velocity(t, q, a, omega):
    return a * omega * np.cos(omega * t) + 0.0 * q  # shape of q, vectorized or not


def _table_gamma(t, q, v, *, a, omega):
    return a * omega**2 * np.sin(omega * t)


def _constant(t, q, v, value):
    """`value`, whatever (t, q, v): a constant force."""
    return value


def _height(t, q):
    return q[0]


def fixed_floor(restitution, g=9.81):
    """A ball above a fixed floor q ≥ 0 under gravity (Newton impacts with `restitution`).

    Parameters
    ----------
    restitution : float
        Newton's coefficient r in [0, 1].
    g : float
        Gravity, > 0.

    Returns
    -------
    MechanicalSystem
        q = [height], A = [[1]], F = [−g], one constraint "floor" f = q ≥ 0.
    """
    r = check_restitution(restitution, "restitution")
    g = check_positive(g, "g")
    floor = Constraint(_height, _unit_gradient, law=Newton(r), name="floor", vectorized=True)
    return MechanicalSystem(np.eye(1), partial(_constant, value=np.array([-g])), [floor])


def floor_impact_times(height, restitution, count, g=9.81, velocity=0.0, t0=0.0):
    """Closed-form impact times of a ball released at `height` with upward `velocity`.

    The first impact is at t₁ = t₀ + (w + √(w² + 2gh))/g with speed u₁ = √(w² + 2gh); the k-th
    flight lasts 2 r^k u₁ / g.

    Parameters
    ----------
    height : float
        Release height h ≥ 0.
    restitution : float
        r in [0, 1].
    count : int
        Number of impacts, ≥ 1.
    g, velocity, t0 : float
        Gravity (> 0), upward release velocity w and release time.

    Returns
    -------
    ndarray, shape (count,)
    """
    r = check_restitution(restitution, "restitution")
    height = check_nonnegative(height, "height")
    count = check_int(count, "count", 1)
    g = check_positive(g, "g")
    velocity, t0 = check_real(velocity, "velocity"), check_real(t0, "t0")
    u1 = np.sqrt(velocity**2 + 2 * g * height)
    t1 = t0 + (velocity + u1) / g
    flights = 2 * u1 / g * r ** np.arange(1, count)
    return t1 + np.concatenate(([0.0], np.cumsum(flights)))


def flight_errors(traj, restitution, gamma, leaving=1e-2, omega=2 * np.pi, g=9.81):
    """The largest errors of a table run's plain flights against the exact parabola.

    Each flight from a recorded post-impact state that leaves the table at ≥ `leaving` and
    holds no contact phase is compared with :func:`exact_table_impacts` from that state.

    Parameters
    ----------
    traj : Trajectory
        A run of :func:`vibrating_table` (grazing records are left out).
    restitution, gamma, omega, g : float
        As in :func:`vibrating_table`.
    leaving : float
        The slowest separation speed of the flights compared (slower ones are conditioned by
        the gap's round-off over it, for any method).

    Returns
    -------
    dt : float
        max |Δt| of the next impact.
    dv : float
        max |Δv⁻|, |Δv⁺| relative to |v| + aω (the table's speed amplitude).
    checked : int
        The number of flights compared.
    """
    a = gamma * g / omega**2
    imps = [i for i in traj.impacts if i.kind.name != "GRAZING"]
    worst_t = worst_v = 0.0
    checked = 0
    for prev, nxt in zip(imps, imps[1:]):
        w = prev.v_plus[0]
        if (w - a * omega * np.cos(omega * prev.t) < leaving
                or any(prev.t <= c.t_start < nxt.t for c in traj.contacts)):
            continue
        te, wm, wp = exact_table_impacts(restitution, gamma, prev.t, a * np.sin(omega * prev.t),
                                         w, 1, omega, g)
        worst_t = max(worst_t, abs(te[0] - nxt.t))
        worst_v = max(worst_v, abs(wm[0] - nxt.v_minus[0]) / (abs(wm[0]) + a * omega),
                      abs(wp[0] - nxt.v_plus[0]) / (abs(wp[0]) + a * omega))
        checked += 1
    return worst_t, worst_v, checked


def ensemble_flight_errors(ens, restitution, gamma, leaving=1e-2, omega=2 * np.pi, g=9.81):
    """The largest error of an ensemble's flights of the table against the exact parabola.

    Each flight from a recorded post-impact state that leaves the table at ≥ `leaving` is
    compared with :func:`exact_table_impacts` from that state (the ensemble's counterpart of
    :func:`flight_errors`).

    Parameters
    ----------
    ens : hybrid.Ensemble
        An ensemble of :func:`vibrating_table`.
    restitution, gamma, omega, g : float
        As in :func:`vibrating_table`.
    leaving : float
        The slowest separation speed of the flights compared.

    Returns
    -------
    worst : float
        max |Δt|, |Δv⁻|, |Δv⁺| of the next impact.
    checked : int
        The number of flights compared.
    """
    a = gamma * g / omega**2
    worst, checked = 0.0, 0
    for i in range(len(ens)):
        for k in range(ens.count[i] - 1):
            t, w = ens.t[i, k], ens.v_plus[i, k, 0]
            if w - a * omega * np.cos(omega * t) < leaving:
                continue
            te, wm, wp = exact_table_impacts(restitution, gamma, t, a * np.sin(omega * t), w, 1,
                                             omega, g)
            worst = max(worst, abs(te[0] - ens.t[i, k + 1]),
                        abs(wm[0] - ens.v_minus[i, k + 1, 0]),
                        abs(wp[0] - ens.v_plus[i, k + 1, 0]))
            checked += 1
    return worst, checked


def exact_table_impacts(restitution, gamma, t0, z0, w0, count, omega=2 * np.pi, g=9.81):
    """The exact impact sequence on the vibrating table, by root finding on the parabola.

    Between impacts the ball follows z(t) = z₀ + w₀ (t − t₀) − g (t − t₀)²/2 exactly; the next
    impact is the first root of z(t) − a sin ωt. The first root is bracketed by a sampling
    that starts at the guaranteed-positive flight time 2 ẇ/(g + aω²) and refines near every
    sampled local minimum, so double crossings are not missed. Independent of the engine.

    Parameters
    ----------
    restitution, gamma, omega, g : float
        As in :func:`vibrating_table`.
    t0, z0, w0 : float
        Start time, height (≥ table) and velocity.
    count : int
        Number of impacts.

    Returns
    -------
    t, w_minus, w_plus : ndarray, shape (k,)
        Impact times and ball velocities before/after; k < count when the flights shrink
        below 1e-12 (chattering) before `count` impacts.
    """
    r = check_restitution(restitution, "restitution")
    count = check_int(count, "count", 1)
    gamma, omega, g = (check_nonnegative(gamma, "gamma"), check_positive(omega, "omega"),
                       check_positive(g, "g"))
    t0, z0, w0 = check_real(t0, "t0"), check_real(z0, "z0"), check_real(w0, "w0")
    a = gamma * g / omega**2
    if z0 < a * np.sin(omega * t0) - 1e-12 * max(1.0, abs(z0)):
        raise ValueError(f"`z0` must be on or above the table (≥ {a * np.sin(omega * t0):.6g} "
                         f"at t0); got {z0!r}.")
    ts, wm, wp = [], [], []
    t, z, w = float(t0), float(z0), float(w0)
    for _ in range(count):
        root = _next_flight(t, z, w, a, omega, g)
        if root is None:
            break
        t_new = t + root
        w_minus = w - g * root
        s_dot = a * omega * np.cos(omega * t_new)
        w_plus = s_dot - r * (w_minus - s_dot)
        ts.append(t_new)
        wm.append(w_minus)
        wp.append(w_plus)
        t, z, w = t_new, a * np.sin(omega * t_new), w_plus
        if root < 1e-12:
            break
    return np.array(ts), np.array(wm), np.array(wp)


def _next_flight(t, z, w, a, omega, g) -> float | None:
    """Duration of the exact flight from (t, z, w) to the next impact (None: none found)."""
    T = 2 * np.pi / omega

    def h(tau):
        return z + w * tau - 0.5 * g * tau**2 - a * np.sin(omega * (t + tau))

    def dh(tau):
        return w - g * tau - a * omega * np.cos(omega * (t + tau))

    rel = w - a * omega * np.cos(omega * t)
    on_table = z - a * np.sin(omega * t) <= 1e-15
    lo = 2 * max(rel, 0.0) / (g + a * omega**2) * (1 - 1e-9) if on_table else 0.0
    # a surely-negative time: the parabola below the table's lowest point
    hi = (w + np.sqrt(w * w + 2 * g * (z + a))) / g + T
    if hi - lo < 1e-12:
        return None
    return _first_root(h, dh, _flight_grid(lo, hi, T / 400))


def _flight_grid(lo, hi, du) -> np.ndarray:
    """Samples of the flight time from `lo` to past `hi`, spacing `du` (geometric near 0)."""
    if 0 < lo < du:  # geometric sampling from the shortest possible flight up to du
        head = lo * 1.02 ** np.arange(int(np.log(du / lo) / np.log(1.02)) + 1)
        return np.concatenate((head, np.arange(head[-1] + du, hi + du, du)))
    return np.arange(lo, hi + du, du)


def _first_root(h, dh, grid) -> float | None:
    """First root of h on the sampled `grid` (None when h stays positive).

    Refines near sampled local minima: a dip below the table between two samples.
    """
    vals = h(grid)
    rtol = 4 * np.finfo(float).eps
    for j in range(1, grid.size):
        if vals[j] <= 0:
            a0 = grid[j - 1]
            return a0 if h(a0) <= 0 else brentq(h, a0, grid[j], xtol=1e-15, rtol=rtol)
        if (j + 1 < grid.size and vals[j] <= vals[j - 1] and vals[j] <= vals[j + 1]
                and dh(grid[j - 1]) < 0 < dh(grid[j + 1])):
            tm = brentq(dh, grid[j - 1], grid[j + 1], xtol=1e-15)
            if h(tm) <= 0:
                return brentq(h, grid[j - 1], tm, xtol=1e-15, rtol=rtol)
    return None


@dataclass(frozen=True)
class PeriodicOrbitData:
    """The analytic period-m orbit of the vibrating table (one impact every m periods).

    Attributes
    ----------
    phase : float
        Impact phase φ* = ω t* mod 2π, with sin φ* > 0 (the branch that can be stable).
    t : float
        An impact time, φ*/ω.
    height : float
        Table height at impact, a sin φ*.
    v_minus, v_plus : float
        Ball velocity just before and after the impact (v_plus = π m g / ω = −v_minus).
    stable : bool
        Whether Γ lies in the stability interval.
    """

    phase: float
    t: float
    height: float
    v_minus: float
    v_plus: float
    stable: bool


def period_m_stability_interval(restitution, m):
    """(Γ_m, Γ_pd): the period-m orbit exists for Γ > Γ_m and is stable up to Γ_pd.

    Γ_m = π m (1 − r)/(1 + r) and Γ_pd = √(Γ_m² + (2(1 + r²)/(1 + r)²)²) (docs/vibrating-table.md).

    Parameters
    ----------
    restitution : float
        Newton's coefficient r in [0, 1].
    m : int
        Number of table periods between impacts, an int ≥ 1.

    Returns
    -------
    gamma_m : float
        Existence threshold Γ_m of the dimensionless table acceleration.
    gamma_pd : float
        Period-doubling threshold Γ_pd ≥ Γ_m, where the orbit loses stability.

    Raises
    ------
    ValueError
        If `restitution` is not in [0, 1] or `m` is not an int ≥ 1.
    """
    r = check_restitution(restitution, "restitution")
    m = check_int(m, "m", 1)
    gm = np.pi * m * (1 - r) / (1 + r)
    return gm, float(np.hypot(gm, 2 * (1 + r * r) / (1 + r) ** 2))


def period_m_orbit(restitution, gamma, m=1, omega=2 * np.pi, g=9.81) -> PeriodicOrbitData:
    """The analytic period-m orbit: cos φ* = π m (1 − r)/((1 + r) Γ), v₊ = π m g / ω.

    Parameters
    ----------
    restitution : float
        Newton's coefficient r in [0, 1].
    gamma : float
        Dimensionless table acceleration Γ = a ω² / g; must exceed Γ_m.
    m : int
        Number of table periods between impacts, ≥ 1.
    omega : float
        Angular frequency ω of the table.
    g : float
        Gravity.

    Returns
    -------
    PeriodicOrbitData
        Impact phase φ* in (0, π/2], impact time and height, velocities v∓ = ∓π m g / ω,
        and whether Γ_m < Γ < Γ_pd (stable).

    Raises
    ------
    ValueError
        If `restitution` is not in [0, 1], if `m` is not a positive int, or if Γ ≤ Γ_m (no
        such orbit).
    """
    r = check_restitution(restitution, "restitution")
    if not (isinstance(m, (int, np.integer)) and m >= 1):
        raise ValueError(f"`m` must be a positive int; got {m!r}.")
    gamma = check_nonnegative(gamma, "gamma")
    omega, g = check_positive(omega, "omega"), check_positive(g, "g")
    gm, gpd = period_m_stability_interval(r, m)
    c = gm / gamma if gamma > 0 else np.inf
    if not c < 1:
        raise ValueError(f"`gamma` must exceed Γ_m = {gm:.6g} for a period-{m} orbit; "
                         f"got {gamma!r}.")
    phase = float(np.arccos(c))  # in (0, π/2]: sin φ* > 0
    a = gamma * g / omega**2
    u = np.pi * m * g / omega
    return PeriodicOrbitData(phase, phase / omega, a * np.sin(phase), -u, u, bool(gm < gamma < gpd))
