"""Guards: detecting and locating the crossings of f(t, q) = 0 inside one flow piece.

The trigger is half-open: a constraint fires when f goes from > 0 to ≤ 0. After a reset the
constraint is *disarmed* and re-arms only once it has separated (f above the round-off floor
at a later sample), so round-off that leaves f = −1e-16 after an impact (or the double and
triple zeros of f after a lift-off) causes neither a second impact nor a tunnelling. Inside
each piece the guard is sampled at the piece's Chebyshev–Lobatto points (the same points the
dense output is stored on); near each sampled local minimum of f the sign of ḟ is checked
too, so an excursion below f = 0 that enters and leaves between two samples (two crossings
in one piece) is found by locating the minimum of f, where ḟ = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np

from .._bracket import IllinoisBracket
from .._dense import _fit_matrix, lobatto_nodes
from .._events import locate_root

__all__ = ["GuardScan", "locate_crossing", "scan_guards", "sign_crossing"]

_EPS = np.finfo(float).eps


def _hermite_root(a, b, fa, fb, da, db) -> float:
    """Root in [a, b] of the cubic Hermite interpolant of (f, ḟ) at a and b (fa > 0 ≥ fb)."""
    h = b - a
    c0, c1 = float(fa), float(h * da)
    c2 = float(-3 * fa - 2 * h * da + 3 * fb - h * db)
    c3 = float(2 * fa + h * da - 2 * fb + h * db)
    lo, hi = 0.0, 1.0
    for _ in range(40):  # bisection on the cubic: plain float arithmetic
        mid = 0.5 * (lo + hi)
        if ((c3 * mid + c2) * mid + c1) * mid + c0 > 0.0:
            lo = mid
        else:
            hi = mid
    return a + h * 0.5 * (lo + hi)


def locate_crossing(c, sol, n, a, b, fa, fb, da, db) -> float:
    """First crossing of constraint `c` in [a, b]: f(a) > 0 ≥ f(b) along the dense output.

    A cubic Hermite estimate from the samples (f, ḟ at a and b) is polished by Newton's
    method on the true f(t, q(t)) with derivative ḟ (quadratic convergence, two or three
    evaluations); if Newton leaves the bracket or stalls, Brent's method on [a, b] decides.
    """
    t = _hermite_root(a, b, fa, fb, da, db)
    tol = 2.0 * _EPS * max(abs(a), abs(b)) + 1e-300
    # after a Newton step of size s the error is ~ s² |f̈ / 2ḟ| ~ s² / (b − a): accept once
    # that is below tol (with a factor 100 of safety) without another evaluation
    accept = 0.1 * np.sqrt(tol * (b - a))
    for _ in range(6):
        y = sol(t)
        q, v = y[:n], y[n:]
        f = c.gap_value(t, q)
        d = c.normal_speed(t, q, v)
        if f == 0.0:
            return t
        if not d < 0.0:
            break
        step = f / d
        t_new = t - step
        if not a <= t_new <= b:
            break
        t = t_new
        if abs(step) <= accept:
            return t
    return locate_root(_gap_along(c, sol, n), a, b)


@dataclass
class GuardScan:
    """Result of scanning one step.

    Attributes
    ----------
    crossings : list of (float, int)
        (time, constraint index) of the first crossing of each constraint in the step.
    armed_at : dict int -> float
        Time at which a disarmed constraint re-armed in this step.
    contact : (float, int) or None
        (time, index) of a disarmed constraint that moved into f < 0 without separating
        (below the round-off floor, ḟ < 0): a persistent contact that the impacts did not
        resolve; the time is the last sample before.
    """

    crossings: list[tuple[float, int]] = field(default_factory=list)
    armed_at: dict[int, float] = field(default_factory=dict)
    contact: tuple[float, int] | None = None


def scan_guards(constraints, armed, nodes, Y, sol, n, floors=None, skip=()) -> GuardScan:
    """Scan every constraint over one step sampled at `nodes`.

    Parameters
    ----------
    constraints : sequence of Constraint
    armed : sequence of bool
        Armed state of each constraint at ``nodes[0]``.
    nodes : ndarray, shape (m,)
        Sample times, ``nodes[0] = t_old`` and ``nodes[-1] = t``.
    Y : ndarray, shape (m, 2n)
        States at the nodes.
    sol : callable
        Dense output of the step, ``sol(t) -> (2n,)``.
    n : int
        Degrees of freedom.
    floors : sequence of float, optional
        Round-off floor of each gap: a disarmed constraint re-arms once f exceeds it.
    skip : collection of int
        Constraints not to scan (active contacts, held at f = 0).
    """
    out = GuardScan()
    for i, c in enumerate(constraints):
        if i in skip:
            continue
        f, fd, fdot = _samples(c, nodes, Y, n)
        gap = _gap_along(c, sol, n)
        start = 0
        if not armed[i]:
            start = _rearm(c, sol, n, nodes, f, fdot, out, i, 0.0 if floors is None
                           else floors[i])
            if start is None:  # crossing or contact found before re-arming
                if out.contact is not None:
                    break
                continue
        crossing = _armed_crossing(c, sol, n, nodes, f, fd, fdot, start, gap,
                                   floor=0.0 if floors is None else floors[i])
        if crossing is not None:
            out.crossings.append((crossing, i))
    return out


def _samples(c, nodes, Y, n):
    """Gap at the nodes, and ḟ: all of it (vectorized constraints) or lazily per node."""
    if c.vectorized:
        f, fd = c.sample(nodes, Y[:, :n], Y[:, n:])
        return f, fd, lambda j: fd[j]
    f = c.sample(nodes, Y[:, :n])
    speed: dict[int, float] = {}

    def fdot(j):
        if j not in speed:
            speed[j] = c.normal_speed(nodes[j], Y[j, :n], Y[j, n:])
        return speed[j]
    return f, None, fdot


def _rearm(c, sol, n, nodes, f, fdot, out, i, floor=0.0):
    """Walk a disarmed constraint until it separates (f > floor); return that sample index.

    Returns None when a crossing (a whole flight between two samples) or a persistent
    contact (f < −floor with ḟ < 0 before separating) was recorded in `out` instead; returns
    the number of samples m when the constraint stays disarmed through the step.
    """
    m = nodes.shape[0]
    for j in range(1, m):
        if f[j] > floor:
            out.armed_at[i] = nodes[j]
            return j
        # separated and came back between two samples: f rose above 0 (ḟ > 0 → < 0)
        if fdot(j - 1) > 0.0 > fdot(j):
            t_max, f_max = _extremum(c, sol, n, nodes[j - 1], nodes[j], f[j - 1], f[j],
                                     fdot(j - 1), fdot(j), maximum=True)
            gap = _gap_along(c, sol, n)
            if f_max > 0.0 and gap(nodes[j]) <= 0.0:
                out.armed_at[i] = t_max
                out.crossings.append((locate_root(gap, t_max, nodes[j]), i))
                return None
        if f[j] < -floor and fdot(j) < 0.0:
            out.contact = (nodes[j - 1], i)
            return None
    return m


#: resolution check: the gap at the odd samples may differ from the interpolant of the even
#: ones by at most this fraction of the distance to the surface
RESOLUTION_RTOL = 1e-3
#: refinement levels for unresolved intervals (each resamples one at 17 points: up to 8⁵ finer)
REFINE_LEVELS = 5
_REFINE_NODES = 17


@lru_cache(maxsize=32)
def _odd_from_even(M: int) -> np.ndarray:
    """Even-to-odd Lobatto interpolation matrix, shape ((M−1)/2, (M+1)/2).

    Samples at the even Lobatto points of `M` → their Chebyshev interpolant at the odd points
    (the θ-midpoints of the even ones).
    """
    m = (M + 1) // 2
    x = -np.cos(np.pi * (np.arange(m - 1) + 0.5) / (m - 1))
    return np.polynomial.chebyshev.chebvander(x, m - 1) @ _fit_matrix(m)


def _unresolved(f, lo, hi, floor=0.0):
    """Fine intervals in [lo, hi] that the samples do not resolve (f has 2m − 1 samples).

    The gap at the odd samples is compared with the Chebyshev interpolant of the even ones
    (spectrally accurate where f is resolved). A pair of fine intervals (2i, 2i+1), (2i+1,
    2i+2) is unresolved when they differ by more than RESOLUTION_RTOL of the distance to the
    surface (for a crossing pair: of its positive end, so an earlier root cannot hide), floored
    at 1e-3 of the range of |f| on the step and at the gap's round-off floor (so that f at the
    level of round-off, e.g. just after a lift-off, is not refined for ever).
    """
    fe, fo = f[0::2], f[1::2]
    err = np.abs(fo - _odd_from_even(f.shape[0]) @ fe)
    # every threshold below is at least RESOLUTION_RTOL·(1e-3 max|f|) and `floor`: when no
    # error exceeds both bounds, no interval is unresolved (the common case, decided cheaply)
    emax, fmax = float(err.max()), float(np.abs(f).max())
    if emax <= floor or emax <= RESOLUTION_RTOL * (1e-3 * fmax):
        return set()
    fa, fb = fe[:-1], fe[1:]
    scale = np.maximum(np.minimum(fa, np.where(fb > 0.0, fb, np.inf)), 0.0)
    bad = np.flatnonzero((err > RESOLUTION_RTOL * np.maximum(scale, 1e-3 * fmax))
                         & (err > floor))
    if not bad.size:
        return set()
    return {j for i in bad.tolist() for j in (2 * i + 1, 2 * i + 2) if lo <= j <= hi}


def _armed_crossing(c, sol, n, nodes, f, fd, fdot, start, gap, depth=REFINE_LEVELS, floor=0.0):
    """First crossing of an armed constraint after sample `start`, or None.

    A crossing is a sign change f > 0 → f ≤ 0 between two samples, or an excursion below 0
    between two positive samples. Intervals where the samples do not resolve f
    (:func:`_unresolved`) are scanned again on finer points (up to REFINE_LEVELS times).
    Otherwise an excursion can only hide where ḟ goes from < 0 to > 0, which is tested on
    every interval for vectorized constraints and, to save evaluations of ḟ, next to each
    sampled local minimum of f otherwise. `nodes` are the Lobatto points of an odd count.
    """
    m = nodes.shape[0]
    if start >= m - 1:
        return None
    nonpos = (f[start + 1:] <= 0.0).nonzero()[0]
    j_cross = start + 1 + int(nonpos[0]) if nonpos.size else m
    lo = start + 1
    refine = _unresolved(f, lo, min(j_cross, m - 1), floor) if depth > 0 else set()
    if fd is not None:
        cand = np.zeros(m, dtype=bool)
        cand[1:] = (fd[:-1] < 0.0) & (fd[1:] > 0.0)
    else:
        left = np.empty(m - 1, dtype=bool)
        left[0] = f[0] <= f[1]
        left[1:] = f[1:m - 1] <= f[:m - 2]
        right = np.ones(m - 1, dtype=bool)
        right[:-1] = f[1:m - 1] <= f[2:m]
        cand = np.concatenate(([False], left | right))
    dips = (cand[lo:j_cross].nonzero()[0] + lo).tolist()
    for j in sorted(refine.union(dips)) if refine else dips:
        if j in refine:
            sub = nodes[j - 1] + (nodes[j] - nodes[j - 1]) * lobatto_nodes(_REFINE_NODES)
            sub[-1] = nodes[j]
            fs, fds, fdots = _samples(c, sub, np.asarray(sol(sub)).T, n)
            fs[0], fs[-1] = f[j - 1], f[j]
            crossing = _armed_crossing(c, sol, n, sub, fs, fds, fdots, 0, gap, depth - 1, floor)
            if crossing is not None or j == j_cross:
                return crossing
            continue
        if j >= j_cross or not (fdot(j - 1) < 0.0 < fdot(j)):
            continue
        t_min, f_min = _extremum(c, sol, n, nodes[j - 1], nodes[j], f[j - 1], f[j],
                                 fdot(j - 1), fdot(j))
        if f_min <= 0.0:
            return locate_root(gap, nodes[j - 1], t_min)
    if j_cross < m:
        j = j_cross
        return locate_crossing(c, sol, n, nodes[j - 1], nodes[j], f[j - 1], f[j], fdot(j - 1),
                               fdot(j))
    return None


def _extremum(c, sol, n, a, b, fa, fb, da, db, maximum=False):
    """Decide whether f crosses 0 at its extremum in [a, b], where ḟ changes sign.

    Starts from the extremum of the cubic Hermite interpolant of the samples and refines by
    the Illinois (modified regula falsi) method on the true ḟ(t). It stops as soon as the
    answer is known: f(t) ≤ 0 seen near a minimum (or f(t) > 0 near a maximum); or f(t) is
    farther from 0 than the curvature allows the extremum to be, |f(t) − f_ext| ≤
    k (hi − lo)² with k = |Δḟ / Δt| over the bracket (a factor 2 of safety on f̈); or the
    bracket is below 1e-7 (b − a). Returns (t, f(t)) with f(t) ≤ 0 (min) or > 0 (max)
    exactly when the extremum crosses 0.
    """
    h = b - a
    c1 = h * da
    c2 = -3 * fa - 2 * h * da + 3 * fb - h * db
    c3 = 2 * fa + h * da - 2 * fb + h * db
    x = _quadratic_root_in_unit_interval(3 * c3, 2 * c2, c1)
    t = a + h * x if x is not None else a - h * da / (db - da)
    bracket = IllinoisBracket(a, b, da, db)
    f = fa
    for _ in range(60):
        y = sol(t)
        f = c.gap_value(t, y[:n])
        if (f > 0.0) if maximum else (f <= 0.0):
            return t, f
        d = c.normal_speed(t, y[:n], y[n:])
        if d == 0.0:
            return t, f
        bracket.update(t, d)
        width = bracket.width
        margin = abs(bracket.fhi - bracket.flo) * width  # k (hi − lo)² with k = |Δḟ|/(hi − lo)
        if abs(f) > margin or width <= 1e-7 * h:
            return t, f
        t_new = bracket.secant()
        if abs(t_new - t) <= 1e-9 * h:
            return t, f
        t = t_new
    return t, f


def _quadratic_root_in_unit_interval(A, B, C):
    """A root of A x² + B x + C in (0, 1), or None (plain floats; stable formula)."""
    if A == 0.0:
        x = -C / B if B != 0.0 else None
        return x if x is not None and 0.0 < x < 1.0 else None
    disc = B * B - 4 * A * C
    if disc < 0.0:
        return None
    q = -0.5 * (B + math.copysign(math.sqrt(disc), B))
    for x in (q / A, C / q if q != 0.0 else None):
        if x is not None and 0.0 < x < 1.0:
            return x
    return None


def _gap_along(c, sol, n):
    def gap(t):
        return c.gap_value(t, np.asarray(sol(t))[:n])
    return gap




def sign_crossing(values, nodes, fun):
    """First time in `nodes` where sampled `values` go from > 0 to ≤ 0, located on `fun`.

    Parameters
    ----------
    values : ndarray, shape (m,)
        The guard at the nodes; ``values[0]`` is its value at the start of the piece.
    nodes : ndarray, shape (m,)
        Increasing sample times.
    fun : callable ``fun(t) -> float``
        The guard along the dense output.

    Returns
    -------
    float or None
        The crossing time (Brent's method, ~2 ulp), or None without a sign change.
    """
    if not values[0] > 0.0:
        return nodes[0]
    nonpos = np.flatnonzero(values <= 0.0)
    if not nonpos.size:
        return None
    j = int(nonpos[0])
    a, b = nodes[j - 1], nodes[j]
    if not (fun(a) > 0.0 >= fun(b)):  # the samples and the function disagree at round-off
        return b
    return locate_root(fun, a, b)
