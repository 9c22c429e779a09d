"""How time passes, impacts and contacts happen: :func:`simulate`.

The engine is a small state machine over *modes* (the set of constraints in contact, each
sticking or slipping): :mod:`._run` is the loop, :mod:`._guards` detects and locates gap
crossings, :mod:`._resets` resolves impacts, :mod:`._contact` is the constrained flow with its
contact forces (an LCP solved by non-negative least squares), stick and slip, and
:mod:`._zeno` detects and completes accumulating impact sequences.
"""

from __future__ import annotations

import math

import numpy as np

from .. import _numeric_run
from .._events import Event, ImpactEvent
from .._exact import ExactRun, sampling_step
from .._flow import Flow, NumericFlow
from .._numeric_run import NumericRun
from .._system import MechanicalSystem
from .._trajectory import Trajectory
from .._validate import check_bool, check_span
from ._options import ContactHandling, EngineOptions
from ._resets import project_onto
from ._run import Run

__all__ = ["ContactHandling", "EngineOptions", "simulate"]


def simulate(system, q0, v0, t_span, *, max_impacts=None, method="DOP853", rtol=1e-10,
             atol=1e-12, events=(), flow: Flow | None = None,
             options: EngineOptions | None = None, dense: bool = True) -> Trajectory:
    """Simulate a mechanical system through its impacts.

    Parameters
    ----------
    system : MechanicalSystem
    q0, v0 : array_like, shape (n,)
        Initial configuration (admissible: every gap ≥ 0) and velocity.
    t_span : (float, float)
        Start and end times, t0 < t1.
    max_impacts : int, optional
        Stop (status MAX_IMPACTS) after this many impacts.
    method : str or OdeSolver subclass
        Any ``solve_ivp`` method; ignored when `flow` is given.
    rtol, atol : float
        Solver tolerances; ignored when `flow` is given.
    events : sequence of Event or ImpactEvent
        Flow crossings of hypersurfaces and impact counts to record in ``traj.events``; a
        terminal one stops the run (status EVENT).
    flow : Flow, optional
        The flow between impacts (default ``NumericFlow(method, rtol, atol)``).
    options : EngineOptions, optional
        Event-handling tuning.
    dense : bool
        Store the dense output (default). With False the run keeps only the records of its
        transitions: ``t``, ``q``, ``v`` at the start, on both sides of each impact, at each
        contact start and end and at the end, and no per-step samples or Chebyshev pieces
        (the impacts, contacts and events are the same); ``traj(t)`` and
        ``traj.contact_force(t)`` then raise a ValueError.

    Returns
    -------
    Trajectory
        With ``status`` COMPLETED (the end of `t_span` was reached, in flight or in contact),
        EVENT (a terminal event), MAX_IMPACTS, FAILED (solver failure), or, with
        ``options.contact = ContactHandling.STOP`` only, ZENO (impacts accumulating; the
        message gives the accumulation time) or CONTACT (persistent contact began).
        ``traj.contacts`` lists the contact phases, ``traj.contact_force(t)`` the normal
        forces.

    Raises
    ------
    ValueError
        Bad input: shapes, non-finite state, reversed `t_span`, a start violating a
        constraint, an invalid mass matrix or force at the start.
    SimulationError
        A model error in mid-run (mass matrix not positive definite, non-finite force, zero
        constraint gradient at an impact, no consistent contact mode); its ``.trajectory``
        holds everything so far. A ``KeyboardInterrupt`` is re-raised with the record so far
        attached as its ``.trajectory``.
    """
    if not isinstance(system, MechanicalSystem):
        raise ValueError(f"`system` must be a hybrid.MechanicalSystem; "
                         f"got {type(system).__name__}.")
    t0, t1 = check_span(t_span)
    if max_impacts is not None and (isinstance(max_impacts, bool) or not (
            isinstance(max_impacts, (int, np.integer)) and max_impacts >= 1)):
        raise ValueError(f"`max_impacts` must be a positive int or None; got {max_impacts!r}.")
    if flow is None:
        flow = NumericFlow(method=method, rtol=rtol, atol=atol)
    elif not isinstance(flow, Flow):
        raise ValueError(f"`flow` must be a hybrid Flow; got {type(flow).__name__}.")
    options = EngineOptions() if options is None else options
    if not isinstance(options, EngineOptions):
        raise ValueError(f"`options` must be a hybrid.EngineOptions or None; "
                         f"got {type(options).__name__}.")
    if isinstance(events, (Event, ImpactEvent)):
        raise ValueError("`events` must be a sequence of events; got a single "
                         f"{type(events).__name__} (wrap it in a list).")
    events = tuple(events)
    for k, ev in enumerate(events):
        if not isinstance(ev, (Event, ImpactEvent)):
            raise ValueError(f"`events[{k}]` must be a hybrid.Event or hybrid.ImpactEvent; "
                             f"got {type(ev).__name__}.")
        if isinstance(ev, ImpactEvent) and ev.constraint >= len(system.constraints):
            raise ValueError(f"`events[{k}].constraint` must index one of the "
                             f"{len(system.constraints)} constraints; got {ev.constraint}.")
    dense = check_bool(dense, "dense")
    q, v = _validated_start(system, t0, q0, v0)
    return _run(system, flow, options, max_impacts, events, dense, t0, q, v).run(t0, t1, q, v)


def _run(system, flow, options, max_impacts, events, dense, t0, q, v):
    """The run that simulates: exact flights, compiled numeric stretches, or the engine."""
    if not events:
        exact = flow.exact_flight(system, t0, q, v) is not None  # hybrid._exact
        if exact or _numeric_run.eligible(system, flow, events):  # hybrid._numeric_run
            h = sampling_step(flow, system, options)
            if math.isfinite(h):
                kind = ExactRun if exact else NumericRun
                return kind(system, flow, options, max_impacts, h, dense=dense)
    return Run(system, flow, options, max_impacts, events, dense=dense)


def _validated_start(system, t0, q0, v0):
    """(q, v) of an admissible start, with every law's dimension checked.

    The one place where a start is accepted: gaps down to minus their round-off floor
    (:func:`~hybrid._system.gap_floor`, :meth:`MechanicalSystem.validate_state`), e.g. a
    recorded impact or a return map's section point; the negative ones are then moved onto
    their surfaces (A-orthogonally, :func:`~hybrid._engine._resets.project_onto`).
    """
    q, v = system.validate_state(t0, q0, v0)
    for i, c in enumerate(system.constraints):
        try:
            c.law.check_dimension(q.shape[0])
        except ValueError as err:
            raise ValueError(f"constraint {i} ({c.name!r}): {err}") from None
    below = [i for i, c in enumerate(system.constraints) if c.gap_value(t0, q) < 0.0]
    if below:
        q = project_onto(system, t0, q, below)
    return q, v


