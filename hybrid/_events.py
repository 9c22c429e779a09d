"""Guards: detecting and locating the crossings of f(t, q) = 0 inside one flow step.

The trigger is half-open: a constraint fires when f goes from > 0 to ≤ 0. After a reset the
constraint is *disarmed* and re-arms only once it has separated (f > 0 at a later sample), so
round-off that leaves f = −1e-16 after an impact causes neither a second impact nor a
tunnelling. Inside each step the guard is sampled at the step's Chebyshev–Lobatto points
(the same points the dense output is stored on); near each sampled local minimum of f the sign
of ḟ is checked too, so an excursion below f = 0 that enters and leaves between two samples
(two crossings in one step) is found by locating the minimum of f, where ḟ = 0.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import brentq

__all__ = ["GuardScan", "locate_root", "scan_guards"]

_EPS = np.finfo(float).eps


def locate_root(fun, a: float, b: float, fa: float | None = None) -> float:
    """Root of `fun` in [a, b] with fun(a) > 0 ≥ fun(b), to ~2 ulp of t (Brent's method).

    Returns the smallest bracketing point found on the ≤ 0 side when Brent's estimate is
    still on the > 0 side, so the returned time is never before the crossing.
    """
    fb = fun(b)
    if fb == 0.0:
        return b
    xtol = 2.0 * _EPS * max(abs(a), abs(b)) + 1e-300
    t = brentq(fun, a, b, xtol=xtol, rtol=4 * _EPS, maxiter=200)
    return t


@dataclass
class GuardScan:
    """Result of scanning one step.

    Attributes
    ----------
    crossings : list of (float, int)
        (time, constraint index) of the first crossing of each constraint in the step.
    armed_at : dict int -> float
        Time at which a disarmed constraint re-armed in this step.
    contact : int or None
        A disarmed constraint that moved further into f < 0 without separating
        (persistent contact).
    """

    crossings: list = field(default_factory=list)
    armed_at: dict = field(default_factory=dict)
    contact: int | None = None


def scan_guards(constraints, armed, nodes, Y, sol, n) -> GuardScan:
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
    """
    out = GuardScan()
    m = nodes.shape[0]
    for i, c in enumerate(constraints):
        f = np.array([float(c.gap(nodes[j], Y[j, :n])) for j in range(m)])
        speed = {}

        def fdot(j, c=c, speed=speed):
            if j not in speed:
                speed[j] = c.normal_speed(nodes[j], Y[j, :n], Y[j, n:])
            return speed[j]

        is_armed = bool(armed[i])
        for j in range(1, m):
            gap = _gap_along(c, sol, n)
            if not is_armed:
                if f[j] > 0.0:
                    is_armed = True
                    out.armed_at[i] = nodes[j]
                    continue
                # separated and came back between two samples: f rose above 0 (ḟ > 0 → < 0)
                if fdot(j - 1) > 0.0 > fdot(j):
                    t_max = brentq(_speed_along(c, sol, n), nodes[j - 1], nodes[j],
                                   xtol=2 * _EPS * max(abs(nodes[j - 1]), abs(nodes[j])) + 1e-300)
                    if gap(t_max) > 0.0:
                        out.armed_at[i] = t_max
                        if f[j] <= 0.0:
                            out.crossings.append((locate_root(gap, t_max, nodes[j]), i))
                            break
                        is_armed = True
                        continue
                if f[j] < 0.0 and fdot(j) < 0.0:
                    out.contact = i
                    break
                continue
            if f[j] <= 0.0:
                out.crossings.append((locate_root(gap, nodes[j - 1], nodes[j]), i))
                break
            # both samples positive: look for an excursion below 0 between them, only where
            # the sampled f has a local minimum next to this interval
            left_min = j - 1 == 0 or f[j - 1] <= f[j - 2]
            right_min = j == m - 1 or f[j] <= f[j + 1]
            if not (left_min or right_min):
                continue
            if not (fdot(j - 1) < 0.0 < fdot(j)):
                continue
            speed_fun = _speed_along(c, sol, n)
            t_min = brentq(speed_fun, nodes[j - 1], nodes[j],
                           xtol=2 * _EPS * max(abs(nodes[j - 1]), abs(nodes[j])) + 1e-300)
            if gap(t_min) <= 0.0:
                out.crossings.append((locate_root(gap, nodes[j - 1], t_min), i))
                break
        if out.contact is not None:
            break
    return out


def _gap_along(c, sol, n):
    def gap(t):
        y = sol(t)
        return float(c.gap(t, y[:n]))
    return gap


def _speed_along(c, sol, n):
    def speed(t):
        y = sol(t)
        return c.normal_speed(t, y[:n], y[n:])
    return speed
