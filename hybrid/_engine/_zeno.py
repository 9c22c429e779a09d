"""Zeno (chattering): impacts accumulating at a finite time on one constraint."""

from __future__ import annotations

__all__ = ["ZenoMonitor"]


class ZenoMonitor:
    """Detects an accumulating impact sequence on one constraint and extrapolates its end.

    A run of at least `impacts` consecutive shrinking inter-impact intervals whose separation
    speed has fallen below `speed_ratio` of its value at the start of the run is Zeno. An
    interval counts as shrinking when it exceeds the previous one by no more than twice the
    resolution of the impact times (the gap's round-off over the landing speed: slow landings
    late in a long run are located no more sharply than that, and their intervals would
    otherwise look randomly growing). The
    accumulation time is the sum of the geometric series of the remaining intervals,
    t∞ = t_k + Δt_k r/(1 − r) with r = Δt_k/Δt_{k−1} (exact for a constant normal
    acceleration and restitution: a ball dropped on a floor).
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

    def update(self, t: float, speed: float, resolution: float = 0.0) -> float | None:
        """Record an impact at `t` with separation speed `speed`.

        `resolution` is how sharply `t` is known (s).

        Returns
        -------
        float or None
            The extrapolated accumulation time if Zeno is detected, else None.
        """
        if self.last_t is None:
            self.last_t, self.run_speed = t, speed
            return None
        dt = t - self.last_t
        if self.last_dt is not None and dt < self.last_dt + 2.0 * resolution:
            self.run += 1
        else:
            self.run, self.run_speed = 0, speed
        prev_dt, self.last_dt, self.last_t = self.last_dt, dt, t
        self.ratio = dt / prev_dt if prev_dt else 0.0
        if self.run >= self.impacts and speed <= self.speed_ratio * self.run_speed:
            return self.accumulation()
        return None

    def accumulation(self) -> float:
        """The accumulation time extrapolated from the last impact: t_k + Δt_k r/(1 − r).

        The last impact's time when there is no shrinking interval to extrapolate (the
        remaining flights are then taken as negligible: see :meth:`ZenoRun` users).
        """
        if self.last_t is None:
            raise ValueError("no impact recorded")
        if self.last_dt is None or not 0.0 < self.ratio < 1.0:
            return self.last_t
        return self.last_t + self.last_dt * self.ratio / (1.0 - self.ratio)
