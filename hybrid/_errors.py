"""The errors of a computation that failed, all under :class:`HybridError`.

Bad input (a wrong shape, a coefficient out of range, a start inside a constraint) raises a
:class:`ValueError` naming the argument, before any work is done. The classes here report what
went wrong *during* a computation that was set up correctly, so a caller can tell the two apart:

* :class:`SimulationError` — the model or a user callback failed in mid-run (the original error
  is chained as ``__cause__``; ``.trajectory`` holds the record so far);
* :class:`NoReturnError` — a return map's run ended before reaching the section;
* :class:`ConvergenceError` — Newton's method (fixed points, the continuation's corrector,
  lifting a point onto a section) did not converge;
* :class:`ContinuationError` — a continuation could not take a single step, or stopped on an
  error that is not one of its own step failures (then chained as ``__cause__``);
* :class:`SweepError` — the function of a parameter sweep raised for one point (the original
  chained as ``__cause__``; the results of the points that finished are kept).

One class here is bad input rather than a failure: :class:`StartError`, a start outside the
domain of a run or a return map (inside a constraint, or on an impact section but not leaving
it). It is a ValueError, not a HybridError; it has its own class so that a search that makes
its own trial points (Newton's line search for a periodic orbit) can reject such a point as a
failed trial while a user's own bad start still stops with its message.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover - annotations only
    from ._sections import SectionPoint
    from ._trajectory import Trajectory

__all__ = ["ContinuationError", "ConvergenceError", "FlowModelError", "HybridError",
           "NoReturnError", "SimulationError", "StartError", "SweepError"]


class HybridError(Exception):
    """Base class of the errors raised when a correctly set-up computation fails."""


class FlowModelError(HybridError, ValueError):
    """The system's force is not the model of a closed-form flow (ParabolicFlow, LinearFlow).

    A ValueError (the flow given does not fit the system); the engine does not retry the
    step that raised it as it retries a step whose stages fail.
    """


class StartError(ValueError):
    """A start outside the domain of a simulation or a return map (bad input).

    A configuration inside a constraint (a gap below minus its round-off floor,
    :func:`~hybrid._system.gap_floor`), or a point on the surface of an
    :class:`~hybrid.ImpactSection` that is not a post-impact state. Raised by
    :meth:`MechanicalSystem.validate_state`, :func:`~hybrid.simulate` and
    :class:`~hybrid.PoincareMap`; :func:`~hybrid.find_periodic_orbit` treats its own trial
    points that raise it as failed trials.
    """


class _RunError(HybridError):
    """A failure that comes with the record of the run up to where it stopped."""

    def __init__(self, message: str, trajectory: Trajectory):
        super().__init__(message)
        self.trajectory = trajectory


class SimulationError(_RunError):
    """A model error in mid-run (e.g. A(q) not positive definite, F not finite).

    The original exception is chained as ``__cause__``.

    Parameters
    ----------
    message : str
    trajectory : Trajectory
        Everything computed up to the failure (status FAILED).

    Attributes
    ----------
    trajectory : Trajectory
    """


class NoReturnError(_RunError):
    """The run did not reach the section (Zeno, persistent contact, solver failure, timeout).

    Parameters
    ----------
    message : str
    trajectory : Trajectory
        The run up to where it stopped.

    Attributes
    ----------
    trajectory : Trajectory
    """


class ConvergenceError(HybridError):
    """Newton's method did not converge.

    Parameters
    ----------
    message : str
    best : SectionPoint or None
        The iterate with the smallest scaled residual (None when the iteration does not run
        on section points, e.g. the continuation's corrector in (z, p)).
    residual : float
        Its scaled residual max |G(z)ᵢ| / scaleᵢ (inf when unknown).
    iterations : int
        Iterations done.

    Attributes
    ----------
    best : SectionPoint or None
    residual : float
    iterations : int
    """

    def __init__(self, message: str, best: SectionPoint | None = None,
                 residual: float = math.inf, iterations: int = 0):
        super().__init__(message)
        self.best = best
        self.residual = residual
        self.iterations = iterations


class ContinuationError(HybridError):
    """A continuation failed.

    Either not even one step succeeded (``failures`` says why), or the computation raised an
    error that is not a step failure of the continuation (a user's ``make_map`` raising, a
    :class:`SimulationError` of the model): that error is chained as ``__cause__``. The
    message names a parameter inside the continuation's range, and the points computed up to
    the failure are kept as ``branch``.

    Parameters
    ----------
    message : str
    failures : tuple of (float, Exception)
        The step failures met: (parameter of the failed trial point, the exception).
    branch : Branch, optional
        The branch computed up to the failure (at least its starting point; its ``message``
        says why it stopped).

    Attributes
    ----------
    failures : tuple of (float, Exception)
    branch : Branch or None
    """

    def __init__(self, message: str, failures: tuple = (), branch=None):
        super().__init__(message)
        self.failures = tuple(failures)
        self.branch = branch


class SweepError(HybridError):
    """The function of a :func:`~hybrid.sweep` raised for one of the points.

    The original exception is chained as ``__cause__``.

    Parameters
    ----------
    message : str
    index : int
        Position of the failing point in the sweep (the first failure in point order among
        the points that ran).
    point : object
        The failing point.
    results : dict of int to object
        The results of every point that finished, by position.

    Attributes
    ----------
    index : int
    point : object
    results : dict of int to object
    """

    def __init__(self, message: str, index: int, point, results: dict):
        super().__init__(message)
        self.index = index
        self.point = point
        self.results = dict(results)
