"""Where a return map samples the motion: Poincaré sections and their coordinates.

A section point is a triple (t, q, v). The extended state is x = (t, q, v) ∈ R^{2n+1}; a section
is a hypersurface s(x) = 0 in it. Multipliers are computed in *reduced coordinates* z on the
section, described by a :class:`SectionChart`:

* :class:`ImpactSection` — the state just after each impact on one constraint f(t, q) = 0.
  For a periodically forced system (``system.period`` set) z has 2n entries: the phase
  t mod T, the n − 1 configuration coordinates left after solving f(t, q) = 0 for the one
  with the largest |∂f/∂qᵢ| (for the vibrating table: the height), and the n post-impact
  velocities. For the table z = (t mod T, v₊). For an autonomous system time is dropped:
  2n − 1 entries.
* :class:`StroboscopicSection` — t = phase (mod period): z = (q, v), 2n entries.
* :class:`Section` — a general crossing s(t, q, v) = 0 in a given direction. The coordinate of
  x with the largest |∂s/∂xᵢ| is solved for (time only competes when the system is periodic);
  the phase t mod T is kept for a periodic system and dropped otherwise: 2n or 2n − 1 entries.

Pluggable parts: subclass :class:`PoincareSection` and implement the hooks ``_value``,
``_events``, ``_endpoint`` (and optionally ``_gradient``, ``_candidates``).
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np

from ._errors import ConvergenceError, StartError
from ._events import Direction, Event, ImpactEvent
from ._trajectory import Status
from ._validate import (
    check_callable,
    check_index,
    check_positive,
    check_real,
    check_scalar_output,
)

__all__ = ["ImpactSection", "PoincareSection", "Section", "SectionChart", "SectionPoint",
           "StroboscopicSection"]

_H = np.finfo(float).eps ** (1 / 3)
#: round-off scale (in ulps of the state) below which a point counts as on an impact surface,
#: and below which its normal speed counts as zero
_ON_SURFACE = 1024


class SectionPoint(NamedTuple):
    """A point on a section: time (phase modulo the period for a periodic system), q, v.

    Attributes
    ----------
    t : float
        Time of the point; modulo the period when a return map reports it for a periodic
        system or a stroboscopic section.
    q : ndarray, shape (n,)
        Configuration.
    v : ndarray, shape (n,)
        Generalized velocity (post-impact for an impact section).
    """

    t: float
    q: np.ndarray
    v: np.ndarray


def _split(x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
    n = (x.shape[0] - 1) // 2
    return float(x[0]), x[1:n + 1].copy(), x[n + 1:].copy()


def _join(t, q, v) -> np.ndarray:
    return np.concatenate(([float(t)], np.asarray(q, dtype=float), np.asarray(v, dtype=float)))


def _labels(n: int) -> list[str]:
    return ["t"] + [f"q[{i}]" for i in range(n)] + [f"v[{i}]" for i in range(n)]


@dataclass(frozen=True)
class SectionChart:
    """Reduced coordinates z on a section near a reference point.

    Attributes
    ----------
    kept : tuple of int
        Indices into x = (t, q, v) that form z (in this order), shape (d,).
    eliminated : int or None
        Index of x solved from s(x) = 0 in :meth:`lift` (None: nothing to solve).
    period : float or None
        When index 0 (time) is kept, it counts modulo `period`; :meth:`reduce` unwraps it to
        lie within half a period of the reference time, so z is continuous near the reference.
    reference : ndarray, shape (2n+1,)
        The reference point x; coordinates neither kept nor eliminated are copied from it.
    labels : tuple of str
        Names of the reduced coordinates, e.g. ``("t mod T", "v[0]")``.
    """

    kept: tuple
    eliminated: int | None
    period: float | None
    reference: np.ndarray
    labels: tuple
    value: Callable = field(repr=False)
    gradient: Callable = field(repr=False)

    @property
    def dim(self) -> int:
        """Number d of reduced coordinates."""
        return len(self.kept)

    @property
    def time_kept(self) -> bool:
        return 0 in self.kept

    def reduce(self, t, q, v) -> np.ndarray:
        """Reduced coordinates of a section point, shape (d,).

        Parameters
        ----------
        t : float
        q, v : array_like, shape (n,)
            A section point (not checked to lie on the section).

        Returns
        -------
        z : ndarray, shape (d,)
            The kept entries of x = (t, q, v); a kept phase is unwrapped to lie within half a
            period of the reference time.
        """
        x = _join(t, q, v)
        if self.time_kept and self.period is not None:
            T, t_ref = self.period, self.reference[0]
            x[0] = t_ref + (x[0] - t_ref + 0.5 * T) % T - 0.5 * T
        return x[list(self.kept)]

    def lift(self, z) -> SectionPoint:
        """The section point with reduced coordinates `z` (shape (d,)).

        The eliminated coordinate is found by Newton's method on s(x) = 0 from its reference
        value (exact in one step when s is linear in it, as for f = q − s(t)).

        Parameters
        ----------
        z : array_like, shape (d,)
            Reduced coordinates.

        Returns
        -------
        SectionPoint
            (t, q, v) with q, v of shape (n,); the time is not wrapped.

        Raises
        ------
        ValueError
            If `z` does not have shape (d,), or if the section is tangent to the eliminated
            coordinate (∂s/∂x_k = 0).
        ConvergenceError
            If Newton's method does not converge in 50 steps.
        """
        z = np.asarray(z, dtype=float)
        if z.shape != (self.dim,):
            raise ValueError(f"`z` must have shape ({self.dim},); got shape {z.shape}.")
        x = self.reference.copy()
        x[list(self.kept)] = z
        k = self.eliminated
        if k is not None:
            scale = max(1.0, abs(x[k]))
            for _ in range(50):
                s = self.value(x)
                ds = self.gradient(x)[k]
                if ds == 0.0:
                    raise ValueError("the section is tangent to the eliminated coordinate "
                                     f"{_labels((x.shape[0] - 1) // 2)[k]}; cannot lift `z`.")
                step = s / ds
                x[k] -= step
                if abs(step) <= 4 * np.finfo(float).eps * scale:
                    break
            else:
                raise ConvergenceError("lifting `z` onto the section did not converge in 50 "
                                       f"Newton steps (last step {step:.3g}).", iterations=50)
        return SectionPoint(*_split(x))

    def tangent(self, t, q, v) -> np.ndarray:
        """Derivative of :meth:`lift` at a section point: the map δz ↦ δx, shape (2n+1, d).

        Parameters
        ----------
        t : float
        q, v : array_like, shape (n,)
            The section point where the derivative is taken.

        Returns
        -------
        D : ndarray, shape (2n+1, d)
            Identity on the kept coordinates; the row of the eliminated coordinate k is
            −∂s/∂x_kept / ∂s/∂x_k (from s(x) = 0); other rows are zero.
        """
        x = _join(t, q, v)
        D = np.zeros((x.shape[0], self.dim))
        for j, i in enumerate(self.kept):
            D[i, j] = 1.0
        k = self.eliminated
        if k is not None:
            g = self.gradient(x)
            D[k, :] = -g[list(self.kept)] / g[k]
        return D

    def selection(self, n: int) -> np.ndarray:
        """The projection δx ↦ δz onto the kept coordinates, shape (d, 2n+1).

        Parameters
        ----------
        n : int
            Number of degrees of freedom.

        Returns
        -------
        ndarray, shape (d, 2n+1)
            0/1 matrix selecting the entries `kept` of x = (t, q, v).
        """
        P = np.zeros((self.dim, 2 * n + 1))
        P[np.arange(self.dim), list(self.kept)] = 1.0
        return P

    def difference(self, z1, z0) -> np.ndarray:
        """z1 − z0 with the phase difference wrapped to [−T/2, T/2), shape (d,).

        Parameters
        ----------
        z1, z0 : array_like, shape (d,)
            Reduced coordinates.

        Returns
        -------
        ndarray, shape (d,)
        """
        d = np.asarray(z1, dtype=float) - np.asarray(z0, dtype=float)
        if self.time_kept and self.period is not None:
            j = self.kept.index(0)
            T = self.period
            d[j] = (d[j] + 0.5 * T) % T - 0.5 * T
        return d

    def scales(self) -> np.ndarray:
        """A size for each reduced coordinate (finite-difference steps, tolerances), shape (d,).

        The period for the phase; for q and v entries the largest |entry| of that block at the
        reference (at least 1e-3 of the other block's, and never 0).

        Returns
        -------
        ndarray, shape (d,)
            Positive scales; 1.0 for the time of an aperiodic system.
        """
        return self.state_scales()[list(self.kept)]

    def state_scales(self) -> np.ndarray:
        """The sizes of :meth:`scales` for every entry of x = (t, q, v), shape (2n+1,).

        Returns
        -------
        ndarray, shape (2n+1,)
            The period (1.0 for an aperiodic system) for t, then the q block's and the v
            block's scales, kept or not.
        """
        n = (self.reference.shape[0] - 1) // 2
        q, v = self.reference[1:n + 1], self.reference[n + 1:]
        sq = max(np.max(np.abs(q), initial=0.0), 1e-12)
        sv = max(np.max(np.abs(v), initial=0.0), 1e-12)
        sq, sv = max(sq, 1e-3 * sv), max(sv, 1e-3 * sq)
        return np.concatenate(([self.period if self.period is not None else 1.0],
                               np.full(n, sq), np.full(n, sv)))

    def with_reference(self, value, gradient, t, q, v) -> SectionChart:
        """The same coordinate choice around a new reference (e.g. after a parameter change).

        Parameters
        ----------
        value : callable ``value(x) -> float``
            Section function s of the extended state x, ndarray of shape (2n+1,).
        gradient : callable ``gradient(x) -> ndarray, shape (2n+1,)``
            Its gradient ∇s.
        t : float
        q, v : array_like, shape (n,)
            The new reference point.

        Returns
        -------
        SectionChart
            Same `kept`, `eliminated`, `period` and `labels`; new reference, `value` and
            `gradient`.
        """
        return SectionChart(self.kept, self.eliminated, self.period, _join(t, q, v),
                            self.labels, value, gradient)


class PoincareSection(ABC):
    """Base class of sections.

    Template methods :meth:`value`, :meth:`gradient`, :meth:`chart`, :meth:`events`,
    :meth:`endpoint`; hooks ``_value``, ``_events``, ``_endpoint``, optional ``_gradient`` and
    ``_candidates``.
    """

    # ------------------------------------------------------------ template methods
    def value(self, system, t, q, v) -> float:
        """s(t, q, v): the section is s = 0.

        Parameters
        ----------
        system : MechanicalSystem
        t : float
        q, v : ndarray, shape (n,)

        Returns
        -------
        float
        """
        return float(self._value(system, float(t), np.asarray(q, float), np.asarray(v, float)))

    def gradient(self, system, t, q, v) -> np.ndarray:
        """∇s in x = (t, q, v), shape (2n+1,).

        Parameters
        ----------
        system : MechanicalSystem
        t : float
        q, v : ndarray, shape (n,)

        Returns
        -------
        ndarray, shape (2n+1,)
            (∂s/∂t, ∂s/∂q, ∂s/∂v); by central differences unless the section overrides
            ``_gradient``.
        """
        g = self._gradient(system, float(t), np.asarray(q, float), np.asarray(v, float))
        return np.asarray(g, dtype=float)

    def chart(self, system, t, q, v) -> SectionChart:
        """Reduced coordinates around the section point (t, q, v) (see the module docstring).

        Parameters
        ----------
        system : MechanicalSystem
        t : float
        q, v : array_like, shape (n,)
            The reference point, on the section.

        Returns
        -------
        SectionChart
            Eliminates the candidate coordinate with the largest |∂s/∂xᵢ|; keeps the phase
            only for a periodic system (and a section that keeps time).

        Raises
        ------
        ValueError
            If ∂s/∂xᵢ is zero for every candidate coordinate at the point.
        """
        q = np.asarray(q, dtype=float)
        n = q.shape[0]
        x = _join(t, q, v)
        g = self.gradient(system, t, q, v)
        cand = list(self._candidates(system, n))
        k = cand[int(np.argmax(np.abs(g[cand])))] if cand else None
        if k is not None and g[k] == 0.0:
            raise ValueError(f"the section has zero gradient at t={t!r}: cannot build "
                             "reduced coordinates there.")
        periodic = system.period is not None
        kept = tuple(i for i in range(2 * n + 1)
                     if i != k and (i != 0 or (periodic and self._keeps_time())))
        names = _labels(n)
        labels = tuple("t mod T" if i == 0 else names[i] for i in kept)

        def value(xx):
            return self.value(system, *_split(xx))

        def gradient(xx):
            return self.gradient(system, *_split(xx))

        return SectionChart(kept, k, system.period if periodic else None, x, labels,
                            value, gradient)

    def check_system(self, system) -> None:
        """Check that the section applies to `system` (e.g. its constraint index exists).

        Parameters
        ----------
        system : MechanicalSystem

        Raises
        ------
        ValueError
            If the section does not fit the system.
        """
        self._check_system(system)

    def check_start(self, system, t, q, v) -> None:
        """Check that (t, q, v) may start the return map.

        E.g. a post-impact state on an impact section.

        Parameters
        ----------
        system : MechanicalSystem
        t : float
        q, v : ndarray, shape (n,)

        Raises
        ------
        StartError
            If the point cannot start the map (a ValueError).
        """
        self._check_start(system, float(t), np.asarray(q, float), np.asarray(v, float))

    def events(self, t0: float, iterates: int) -> tuple:
        """Engine events that stop a run started at `t0` after `iterates` returns.

        Parameters
        ----------
        t0 : float
            Start time of the run.
        iterates : int
            Number of returns before the run stops (≥ 1).

        Returns
        -------
        tuple of Event or ImpactEvent
            Possibly empty (a stroboscopic section stops at the end of the time span).
        """
        return tuple(self._events(float(t0), iterates))

    def endpoint(self, system, traj, iterates: int) -> SectionPoint | None:
        """The final section point of a run (time not wrapped), or None if not reached.

        Parameters
        ----------
        system : MechanicalSystem
        traj : Trajectory
            The run started by the return map.
        iterates : int
            Number of returns requested.

        Returns
        -------
        SectionPoint or None
        """
        return self._endpoint(system, traj, iterates)

    def prepare(self, system, t, q, v) -> tuple[np.ndarray, np.ndarray]:
        """A start state the engine accepts: (q, v) with round-off violations removed.

        Parameters
        ----------
        system : MechanicalSystem
        t : float
        q, v : array_like, shape (n,)

        Returns
        -------
        q, v : ndarray, shape (n,)
            New arrays (the inputs are not modified).
        """
        return self._prepare(system, float(t), np.array(q, dtype=float), np.array(v, dtype=float))

    def span(self, system, t0: float, iterates: int, max_time: float | None) -> float:
        """End of the time span to simulate from t0.

        Parameters
        ----------
        system : MechanicalSystem
        t0 : float
            Start time.
        iterates : int
            Number of returns.
        max_time : float or None
            Longest run; None: the section's default (100·iterates periods of the system, or
            1000·iterates time units for an autonomous system).

        Returns
        -------
        float
            Final time of the simulation span.
        """
        if max_time is not None:
            return t0 + max_time
        return t0 + self._default_span(system, iterates)

    def wrap(self, system, t: float) -> float:
        """The reported time of a section point: modulo the period when there is one.

        Parameters
        ----------
        system : MechanicalSystem
        t : float
            Unwrapped time.

        Returns
        -------
        float
            t mod T in [0, T) (T the system's period, or the stroboscopic period), else t.
        """
        T = self._wrap_period(system)
        if T is None:
            return float(t)
        r = float(t % T)
        return r if r < T else 0.0  # t % T rounds to T for t just below a multiple of T

    # ------------------------------------------------------------------- hooks
    @abstractmethod
    def _value(self, system, t, q, v) -> float:
        """Hook: s(t, q, v)."""

    def _gradient(self, system, t, q, v) -> np.ndarray:
        """Hook: ∇s; default central differences with steps ε^(1/3)·max(1, |xᵢ|) (~1e-10)."""
        x = _join(t, q, v)
        g = np.empty_like(x)
        for i in range(x.shape[0]):
            h = _H * max(1.0, abs(x[i]))
            xp, xm = x.copy(), x.copy()
            xp[i] += h
            xm[i] -= h
            g[i] = (self._value(system, *_split(xp)) - self._value(system, *_split(xm))) / (2 * h)
        return g

    def _candidates(self, system, n: int):
        """Hook: indices of x that may be solved for in the chart.

        Default: all but time, plus time for a periodic system.
        """
        start = 0 if system.period is not None else 1
        return range(start, 2 * n + 1)

    def _keeps_time(self) -> bool:
        """Hook: whether the phase is a reduced coordinate of a periodic system."""
        return True

    def _wrap_period(self, system):
        return system.period

    def _prepare(self, system, t, q, v):
        """Hook: adjust a start state (default: unchanged)."""
        return q, v

    def _check_system(self, system) -> None:
        """Hook: validate the section against the system (default: nothing to check)."""
        return None

    def _check_start(self, system, t, q, v) -> None:
        """Hook: validate a start point (default: every point may start the map)."""
        return None

    def _default_span(self, system, iterates: int) -> float:
        T = system.period if system.period is not None else 10.0
        return 100.0 * iterates * T

    @abstractmethod
    def _events(self, t0: float, iterates: int):
        """Hook: the engine events of a run."""

    @abstractmethod
    def _endpoint(self, system, traj, iterates: int):
        """Hook: the final section point of a finished run."""


@dataclass(frozen=True)
class ImpactSection(PoincareSection):
    """The state just after each impact on one constraint.

    Parameters
    ----------
    constraint : int
        Index of the constraint in ``system.constraints``.

    Notes
    -----
    s(x) = f(t, q) with exact gradient (∂f/∂t, ∇f, 0), ∂f/∂t = −∇f·w. Reduced coordinates
    (2n for a periodic system, 2n − 1 otherwise): the phase, the q's except the one with the
    largest |∂f/∂qᵢ| (solved from f = 0), and the post-impact velocity v₊.

    A start on the surface (|f| at round-off level) must be a post-impact state, leaving the
    surface: ḟ = ∇f·(v − w) > 0 beyond round-off. An approaching state would "return" at
    once by an impact at the start time, and a sticking one (ḟ = 0) is a fixed point of that
    spurious map; both raise a :class:`~hybrid.StartError` (a ValueError). A start off the
    surface (f > 0) is a flight state, and the map gives its first impact.
    """

    constraint: int = 0

    def __post_init__(self):
        object.__setattr__(self, "constraint", check_index(self.constraint, "constraint"))

    def _con(self, system):
        if self.constraint >= len(system.constraints):
            raise ValueError(f"`constraint` must index one of the {len(system.constraints)} "
                             f"constraints of the system; got {self.constraint}.")
        return system.constraints[self.constraint]

    def _check_system(self, system):
        self._con(system)

    def _check_start(self, system, t, q, v):
        c = self._con(system)
        gap = c.gap_value(t, q)
        grad = c.gradient_value(t, q)
        w = c.surface_velocity(t, q)
        eps = np.finfo(float).eps
        scale_g = np.linalg.norm(grad)
        if abs(gap) > _ON_SURFACE * eps * (1.0 + scale_g * np.linalg.norm(q)):
            return  # a flight state: the map runs to its first impact
        fdot = float(grad @ (v - w))
        noise = _ON_SURFACE * eps * scale_g * (np.linalg.norm(v) + np.linalg.norm(w))
        if fdot > noise:
            return
        label = f"constraint {self.constraint}" + (f" ({c.name!r})" if c.name else "")
        why = ("it approaches the surface (an impact at the start time is not a return)"
               if fdot < -noise else "it slides or sticks on the surface (ḟ = 0 to round-off)")
        raise StartError(
            f"a point of ImpactSection({self.constraint}) on the surface must be a post-impact "
            f"state, leaving it (ḟ = ∇f·(v − w) > 0); got ḟ = {fdot:.3g} at t={t:.17g} on "
            f"{label}: {why}. Start from a recorded post-impact state, or off the surface.")

    def _value(self, system, t, q, v):
        return float(self._con(system).gap(t, q))

    def _gradient(self, system, t, q, v):
        c = self._con(system)
        grad = np.asarray(c.gradient(t, q), dtype=float)
        dfdt = -float(grad @ c.surface_velocity(t, q))
        return np.concatenate(([dfdt], grad, np.zeros_like(q)))

    def _candidates(self, system, n):
        return range(1, n + 1)

    def _events(self, t0, iterates):
        return [ImpactEvent(self.constraint, terminal=iterates, name="impact section")]

    def _endpoint(self, system, traj, iterates):
        if traj.status is not Status.EVENT or not traj.events:
            return None
        rec = traj.events[-1]
        return SectionPoint(float(rec.t), np.array(rec.q), np.array(rec.v))


@dataclass(frozen=True)
class StroboscopicSection(PoincareSection):
    """The state at t = phase (mod `period`): the map runs exactly ``iterates`` periods.

    Parameters
    ----------
    period : float
        Sampling period (usually ``system.period``).
    phase : float
        Sampling time modulo `period`.

    Notes
    -----
    Reduced coordinates: z = (q, v), 2n entries (time is fixed on the section).
    """

    period: float = 1.0
    phase: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "period", check_positive(self.period, "period"))
        object.__setattr__(self, "phase", check_real(self.phase, "phase"))

    def _value(self, system, t, q, v):
        return float(np.sin(np.pi * (t - self.phase) / self.period))

    def _gradient(self, system, t, q, v):
        g = np.zeros(2 * q.shape[0] + 1)
        g[0] = np.pi / self.period * np.cos(np.pi * (t - self.phase) / self.period)
        return g

    def _candidates(self, system, n):
        return (0,)

    def _keeps_time(self):
        return False

    def _wrap_period(self, system):
        return self.period

    def _default_span(self, system, iterates):
        return iterates * self.period

    def span(self, system, t0, iterates, max_time):
        """End of the time span: exactly `iterates` periods after t0 (`max_time` ignored).

        Parameters
        ----------
        system : MechanicalSystem
        t0 : float
            Start time.
        iterates : int
            Number of periods.
        max_time : float or None
            Ignored.

        Returns
        -------
        float
            ``t0 + iterates * period``.
        """
        return t0 + iterates * self.period

    def _events(self, t0, iterates):
        return []

    def _endpoint(self, system, traj, iterates):
        if traj.status is not Status.COMPLETED:
            return None
        return SectionPoint(float(traj.t[-1]), traj.q[-1].copy(), traj.v[-1].copy())


@dataclass(frozen=True)
class Section(PoincareSection):
    """A general hypersurface s(t, q, v) = 0 crossed by the flow in `direction`.

    Parameters
    ----------
    function : callable ``function(t, q, v) -> float``
        s; for a periodic system it should be periodic in t.
    direction : Direction
        RISING (s from < 0 to ≥ 0), FALLING, or EITHER.

    Notes
    -----
    A start point on the section (s = 0, or s of round-off size on the far side) is not a
    return: the map's run treats the start as not yet crossed. ∇s is by central differences
    (steps ε^(1/3)·max(1, |xᵢ|), error ~1e-10 relative) unless a subclass overrides
    ``_gradient``. Jumps of s at impacts are not crossings.
    """

    function: Callable
    direction: Direction = Direction.EITHER

    def __post_init__(self):
        check_callable(self.function, "function", "function(t, q, v)")
        if not isinstance(self.direction, Direction):
            raise ValueError(f"`direction` must be a hybrid.Direction; got {self.direction!r}.")

    def _value(self, system, t, q, v):
        return check_scalar_output(self.function(t, q, v), "`function` of the Section", t)

    def _events(self, t0, iterates):
        """The crossing event for a run starting at t0 (the start itself never counts)."""
        f, d = self.function, self.direction

        def s(t, q, v):
            val = check_scalar_output(f(t, q, v), "`function` of the Section", t)
            if t == t0:  # the start is not a crossing, whatever its round-off sign
                if d is Direction.RISING:
                    return max(val, 0.0)
                if d is Direction.FALLING:
                    return min(val, 0.0)
                return 0.0
            return val

        return (Event(s, d, terminal=iterates, name="section"),)

    def _endpoint(self, system, traj, iterates):
        if traj.status is not Status.EVENT or not traj.events:
            return None
        rec = traj.events[-1]
        return SectionPoint(float(rec.t), np.array(rec.q), np.array(rec.v))
