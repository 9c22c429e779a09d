"""Zeno (chattering): impacts accumulating at a finite time on one constraint."""

from __future__ import annotations

import copy
from collections import deque

import numpy as np

__all__ = ["RATE_TOLERANCE", "ZenoMonitor", "accumulates"]

#: the ratios Δt_j/Δt_{j−1} of the run's last intervals must agree with their mean ρ̄ to
#: within this fraction of 1 − ρ̄: the extrapolated remainder Δt ρ̄/(1 − ρ̄) is then known to
#: about ±30 % (a run whose ratios drift towards 1 is a slowing sequence that need not
#: accumulate: the relative acceleration of a vibrating table weakening towards lift-off)
RATE_TOLERANCE = 0.25


class ZenoMonitor:
    """Detects an accumulating impact sequence on one constraint and extrapolates its end.

    A run of at least `impacts` consecutive shrinking inter-impact intervals whose separation
    speed has fallen below `speed_ratio` of its value at the start of the run, and whose last
    `impacts` intervals fit one geometric rate ρ < 1 (each ratio Δt_j/Δt_{j−1} within
    :data:`RATE_TOLERANCE` · (1 − ρ̄) of their mean ρ̄), is a Zeno candidate. An interval
    counts as shrinking when it exceeds the previous one by no more than twice the resolution
    of the impact times (the gap's round-off over the landing speed: slow landings late in a
    long run are located no more sharply than that, and their intervals would otherwise look
    randomly growing). The accumulation time is the sum of the geometric series of the
    remaining intervals, t∞ = t_k + Δt_k ρ/(1 − ρ) with the last ratio ρ (exact for a
    constant normal acceleration and restitution: a ball dropped on a floor). The engine
    completes a candidate only when the free normal acceleration also stays negative up to
    t∞ (:func:`accumulates`).
    """

    def __init__(self, impacts: int, speed_ratio: float):
        self.impacts = impacts
        self.speed_ratio = speed_ratio
        self.reset()

    def reset(self) -> None:
        """Forget the impact history (after a contact phase, say)."""
        self.last_t: float | None = None
        self.last_dt: float | None = None
        self.run = 0
        self.run_speed = 0.0
        self.ratio = 0.0
        #: the ratios Δt_j/Δt_{j−1} of the current run of shrinking intervals (the last ones)
        self.ratios: deque[float] = deque(maxlen=self.impacts)

    def update(self, t: float, speed: float, resolution: float = 0.0) -> float | None:
        """Record an impact at `t` with separation speed `speed`.

        `resolution` is how sharply `t` is known (s).

        Returns
        -------
        float or None
            The extrapolated accumulation time if the sequence is a Zeno candidate, else None.
        """
        if self.last_t is None:
            self.last_t, self.run_speed = t, speed
            return None
        dt = t - self.last_t
        if self.last_dt is not None and dt < self.last_dt + 2.0 * resolution:
            self.run += 1
        else:
            self.run, self.run_speed = 0, speed
            self.ratios.clear()
        prev_dt, self.last_dt, self.last_t = self.last_dt, dt, t
        self.ratio = dt / prev_dt if prev_dt else 0.0
        if self.run:
            self.ratios.append(self.ratio)
        if (self.run >= self.impacts and speed <= self.speed_ratio * self.run_speed
                and self.geometric()):
            return self.accumulation()
        return None

    def peek(self, t: float, speed: float, resolution: float = 0.0) -> float | None:
        """What :meth:`update` would return for this impact, leaving the monitor unchanged."""
        trial = copy.copy(self)
        trial.ratios = deque(self.ratios, maxlen=self.impacts)
        return trial.update(t, speed, resolution)

    def geometric(self) -> bool:
        """The run's last intervals fit one rate ρ̄ < 1 (see :data:`RATE_TOLERANCE`)."""
        if not self.ratios:
            return False
        mean = sum(self.ratios) / len(self.ratios)
        if not 0.0 < mean < 1.0:
            return False
        return max(abs(r - mean) for r in self.ratios) <= RATE_TOLERANCE * (1.0 - mean)

    def accumulation(self) -> float:
        """The accumulation time extrapolated from the last impact: t_k + Δt_k ρ/(1 − ρ).

        ρ = Δt_k/Δt_{k−1} is the last ratio (under a slowly varying normal acceleration it is
        the one closest to the remaining ones). The last impact's time when there is no
        shrinking interval to extrapolate (the remaining flights are then taken as
        negligible: a hop below the gap's round-off).
        """
        if self.last_t is None:
            raise ValueError("no impact recorded")
        if self.last_dt is None or not 0.0 < self.ratio < 1.0:
            return self.last_t
        return self.last_t + self.last_dt * self.ratio / (1.0 - self.ratio)


def accumulates(system, i: int, t: float, q, v_plus, t_end: float, time_scale: float) -> bool:
    """Whether a Zeno candidate on constraint `i` at t_k = `t` accumulates.

    It does when the free normal acceleration f̈ = ∇f·A⁻¹F + γ stays negative from t_k to
    `t_end` (t∞ + Δt_k), sampled at 9 Lobatto points along the completed motion predicted to
    first order, q(s) = q + (s − t_k) v_c, where v_c is `v_plus` with the relative normal
    velocity set to zero (in the metric of A). A surface that stops pressing the motion onto
    it before then (a vibrating table lifting the ball off) ends the sequence by a flight,
    not by an accumulation; the margin Δt_k (the last interval) keeps the contact that
    follows a completion at least that long, so no completion is followed by an immediate
    lift-off. One function for every path (:func:`~hybrid.simulate`, the ensembles).

    Parameters
    ----------
    system : MechanicalSystem
    i : int
        The constraint.
    t : float
        The last impact t_k.
    q, v_plus : ndarray, shape (n,)
        The configuration and post-impact velocity at t_k.
    t_end : float
        The end of the check, ≥ `t`.
    time_scale : float
        Scale of γ's difference steps (``system.period / 2π`` or 1).
    """
    from .._dense import lobatto_nodes

    c = system.constraints[i]
    grad = c.gradient_value(t, q)
    N = np.linalg.solve(system.mass_matrix(t, q), grad)
    w = c.surface_velocity(t, q)
    v_c = v_plus - float(grad @ (v_plus - w)) / float(grad @ N) * N
    for s in t + (t_end - t) * lobatto_nodes(9):
        qs = q + (s - t) * v_c
        a_n = (float(c.gradient_value(s, qs) @ system.acceleration(s, qs, v_c))
               + c.gamma_value(s, qs, v_c, time_scale))
        if not a_n < 0.0:
            return False
    return True
