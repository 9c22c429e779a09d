"""User events: flow crossings of hypersurfaces s(t, q, v) = 0 and impact counts.

The engine samples them on the same per-step points as its guards (:mod:`hybrid._engine`)
and locates crossings with :func:`locate_root` (Brent's method on the dense output).
"""

from __future__ import annotations

import enum
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.optimize import brentq

from ._validate import check_callable, check_index, check_scalar_output, check_str

__all__ = ["Direction", "Event", "EventRecord", "ImpactEvent", "locate_root"]

_EPS = np.finfo(float).eps


def locate_root(fun, a: float, b: float) -> float:
    """Root of `fun` in [a, b] with fun(a) > 0 ≥ fun(b), to ~2 ulp of t (Brent's method)."""
    if fun(b) == 0.0:
        return b
    xtol = 2.0 * _EPS * max(abs(a), abs(b)) + 1e-300
    return brentq(fun, a, b, xtol=xtol, rtol=4 * _EPS, maxiter=200)


# ----------------------------------------------------------------------------- user events
class Direction(enum.Enum):
    """Which sign changes of an event function count."""

    #: from < 0 to ≥ 0
    RISING = 1
    #: from > 0 to ≤ 0
    FALLING = -1
    #: both
    EITHER = 0


@dataclass(frozen=True)
class Event:
    """A hypersurface s(t, q, v) = 0 crossed by the flow, recorded and optionally terminal.

    Crossings are detected on the same per-step samples as the guards and located by Brent's
    method on the dense output. Jumps of s across an impact are not crossings (only the flow
    crosses a section).

    Parameters
    ----------
    function : callable ``function(t, q, v) -> float``
    direction : Direction
    terminal : int, optional
        Stop the run (status EVENT) at this crossing count; None records without stopping.
    name : str
    """

    function: Callable[..., Any]
    direction: Direction = Direction.EITHER
    terminal: int | None = None
    name: str = ""

    def __post_init__(self):
        check_callable(self.function, "function", "function(t, q, v)")
        if not isinstance(self.direction, Direction):
            raise ValueError(f"`direction` must be a hybrid.Direction; got {self.direction!r}.")
        _check_terminal(self.terminal)
        check_str(self.name, "name")

    def value(self, t, q, v) -> float:
        """s(t, q, v), validated: a finite real scalar.

        Parameters
        ----------
        t : float
        q, v : ndarray, shape (n,)

        Returns
        -------
        float

        Raises
        ------
        ValueError
            If `function` returns something that is not a real scalar (a vector, a string),
            or NaN or ±inf: an event that silently never fires is worse than an error.
        """
        label = f"`function` of event {self.name!r}" if self.name else "`function` of the Event"
        return check_scalar_output(self.function(t, q, v), label, t)

    def crossings(self, nodes, Y, sol, n) -> list[float]:
        """Times of the crossings inside one flow piece sampled at `nodes`.

        Parameters
        ----------
        nodes : ndarray, shape (m,)
            Increasing sample times of the piece.
        Y : ndarray, shape (m, 2n)
            States (q, v) at the nodes.
        sol : callable ``sol(t) -> ndarray, shape (2n,)``
            Dense output of the piece.
        n : int
            Degrees of freedom.

        Returns
        -------
        list of float
            Crossing times in `direction`, in increasing order, each located by Brent's
            method between the two samples that bracket a sign change (at most one crossing
            per sample interval).

        Raises
        ------
        ValueError
            If `function` returns a non-scalar or non-finite value (see :meth:`value`).
        """
        s = np.array([self.value(nodes[j], Y[j, :n], Y[j, n:]) for j in range(nodes.shape[0])])

        def fun(t):
            y = sol(t)
            return self.value(t, y[:n], y[n:])

        out = []
        d = self.direction.value
        for j in range(1, s.shape[0]):
            if d >= 0 and s[j - 1] < 0.0 <= s[j]:
                out.append(locate_root(lambda t: -fun(t), nodes[j - 1], nodes[j]))
            elif d <= 0 and s[j - 1] > 0.0 >= s[j]:
                out.append(locate_root(fun, nodes[j - 1], nodes[j]))
        return out


@dataclass(frozen=True)
class ImpactEvent:
    """The impacts on one constraint, counted (and optionally terminal after `terminal`).

    Parameters
    ----------
    constraint : int
        Index of the constraint in ``system.constraints`` (≥ 0).
    terminal : int or None, optional
        Stop the run (status EVENT) at this impact count (≥ 1); None records without
        stopping. Default 1: stop at the first impact.
    name : str
        Label copied into each :class:`EventRecord` and used in messages.

    Notes
    -----
    Grazing contacts are not impacts and are not counted.
    """

    constraint: int
    terminal: int | None = 1
    name: str = ""

    def __post_init__(self):
        object.__setattr__(self, "constraint", check_index(self.constraint, "constraint"))
        _check_terminal(self.terminal)
        check_str(self.name, "name")


def _check_terminal(terminal):
    if terminal is not None and (isinstance(terminal, bool) or not (
            isinstance(terminal, (int, np.integer)) and terminal >= 1)):
        raise ValueError(f"`terminal` must be a positive int or None; got {terminal!r}.")


@dataclass(frozen=True)
class EventRecord:
    """One recorded event: time, state (post-impact for an ImpactEvent), event index.

    Attributes
    ----------
    t : float
        Time of the crossing or impact.
    q : ndarray, shape (n,)
        Configuration at `t`.
    v : ndarray, shape (n,)
        Velocity at `t`: the post-impact velocity v₊ for an :class:`ImpactEvent`.
    event : int
        Index of the event in the `events` passed to :func:`~hybrid.simulate`.
    name : str
        The event's `name`.
    """

    t: float
    q: np.ndarray
    v: np.ndarray
    event: int
    name: str = ""
