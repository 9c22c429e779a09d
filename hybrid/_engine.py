"""How time passes and impacts happen: :func:`simulate`.

One run alternates flow segments and resets. Per accepted solver step the guards of every
constraint are sampled at the step's Chebyshev–Lobatto points (see :mod:`hybrid._events`);
the first crossing is located by Brent's method on the dense output, the state is projected
back onto the surface (one Newton step in the metric of A), the impact law maps v₋ to v₊, both
sides are recorded and the flow restarts.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._dense import PiecewiseChebyshev, lobatto_nodes
from ._events import Event, EventRecord, ImpactEvent, scan_guards
from ._flow import Flow, NumericFlow
from ._metric import ContactFrame
from ._system import MechanicalSystem
from ._trajectory import Impact, ImpactKind, SimulationError, Status, Trajectory
from ._validate import check_int, check_vector

__all__ = ["EngineOptions", "simulate"]

_EPS = np.finfo(float).eps


@dataclass(frozen=True)
class EngineOptions:
    """Tuning of event handling (the defaults suit most systems).

    Parameters
    ----------
    grazing_rtol : float
        An impact is *grazing* (recorded, no impulse) when |ḟ₋| ≤ grazing_rtol · |N| |v_rel|
        (norms in the metric of A: the incidence angle is below `grazing_rtol` radians).
    simultaneity_rtol : float
        Crossings within ``simultaneity_rtol · max(1, |t|)`` of the first one in a step are
        simultaneous. They are resolved sequentially in constraint-index order, sweeping until
        no constraint of the set still approaches (ḟ < 0), each recorded with kind
        SIMULTANEOUS.
    zeno_impacts : int
        Zeno (chattering) is declared after this many consecutive impacts on one constraint
        with shrinking intervals...
    zeno_speed_ratio : float
        ...once the separation speed ḟ₊ has fallen below this fraction of its value at the
        start of that run of shrinking intervals.
    project : bool
        Project the impact configuration onto f = 0 (one Newton step along N).
    sample_spacing : float, optional
        Longest time between two guard samples. Features of f(t, q(t)) shorter than this
        can be missed (as with any sampled event detection), so it must resolve the time scale
        of moving constraints. Default: ``system.period / 16`` for periodically forced
        systems, otherwise only the solver's own steps (`flow.samples` points per step).
    """

    grazing_rtol: float = 1e-8
    simultaneity_rtol: float = 1e-12
    zeno_impacts: int = 10
    zeno_speed_ratio: float = 1e-3
    project: bool = True
    sample_spacing: float | None = None

    def __post_init__(self):
        if self.sample_spacing is not None and not self.sample_spacing > 0:
            raise ValueError(f"`sample_spacing` must be positive or None; "
                             f"got {self.sample_spacing!r}.")
        for name in ("grazing_rtol", "simultaneity_rtol", "zeno_speed_ratio"):
            val = getattr(self, name)
            if not (np.isfinite(val) and 0 <= val < 1):
                raise ValueError(f"`{name}` must lie in [0, 1); got {val!r}.")
        object.__setattr__(self, "zeno_impacts", check_int(self.zeno_impacts, "zeno_impacts", 2))
        if not isinstance(self.project, bool):
            raise ValueError(f"`project` must be a bool; got {self.project!r}.")


class _ZenoMonitor:
    """Detects impacts accumulating at a finite time on one constraint."""

    def __init__(self, options: EngineOptions):
        self.opt = options
        self.last_t = None
        self.last_dt = None
        self.run = 0
        self.run_speed = None

    def update(self, t: float, speed: float) -> float | None:
        """Record an impact; return the estimated accumulation time if Zeno is detected."""
        if self.last_t is None:
            self.last_t, self.run_speed = t, speed
            return None
        dt = t - self.last_t
        if self.last_dt is not None and dt < self.last_dt:
            self.run += 1
        else:
            self.run, self.run_speed = 0, speed
        prev_dt, self.last_dt, self.last_t = self.last_dt, dt, t
        if (self.run >= self.opt.zeno_impacts
                and speed <= self.opt.zeno_speed_ratio * self.run_speed):
            ratio = dt / prev_dt if prev_dt else 0.0
            return t + dt * ratio / (1.0 - ratio) if ratio < 1 else t
        return None


def _check_span(t_span) -> tuple[float, float]:
    try:
        t0, t1 = (float(x) for x in t_span)
    except (TypeError, ValueError):
        raise ValueError(f"`t_span` must be a pair (t0, t1); got {t_span!r}.") from None
    if not (np.isfinite(t0) and np.isfinite(t1)):
        raise ValueError(f"`t_span` must be finite; got {t_span!r}.")
    if not t1 > t0:
        raise ValueError(f"`t_span` must be increasing (t0 < t1); got {t_span!r}.")
    return t0, t1


def simulate(system, q0, v0, t_span, *, max_impacts=None, method="DOP853", rtol=1e-10,
             atol=1e-12, events=(), flow: Flow | None = None,
             options: EngineOptions | None = None) -> Trajectory:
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

    Returns
    -------
    Trajectory
        With ``status`` COMPLETED, EVENT (a terminal event), MAX_IMPACTS, ZENO (impacts
        accumulating; the message gives
        the accumulation time), CONTACT (persistent contact began) or FAILED (solver failure).

    Raises
    ------
    ValueError
        Bad input: shapes, non-finite state, reversed `t_span`, a start violating a
        constraint, an invalid mass matrix or force at the start.
    SimulationError
        A model error in mid-run (mass matrix not positive definite, non-finite force, zero
        constraint gradient at an impact); its ``.trajectory`` holds everything so far.
    """
    if not isinstance(system, MechanicalSystem):
        raise ValueError(f"`system` must be a hybrid.MechanicalSystem; "
                         f"got {type(system).__name__}.")
    t0, t1 = _check_span(t_span)
    if max_impacts is not None and not (isinstance(max_impacts, (int, np.integer))
                                        and max_impacts >= 1):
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
    q, v = system.validate_state(t0, q0, v0)
    return _Run(system, flow, options, max_impacts, events).run(t0, t1, q, v)


class _Run:
    """State of one simulation: the record so far, the armed flags, the monitors."""

    def __init__(self, system, flow, options, max_impacts, events=()):
        self.system = system
        self.user_events = tuple(events)
        self.event_counts = [0] * len(self.user_events)
        self.events: list[EventRecord] = []
        self.stop_message = ""
        self.flow = flow
        self.opt = options
        self.max_impacts = max_impacts
        self.cons = system.constraints
        self.zeno = [_ZenoMonitor(options) for _ in self.cons]
        self.impacts: list[Impact] = []
        self.n_impacts = 0
        self.rec_t: list[float] = []
        self.rec_y: list[np.ndarray] = []

    # ------------------------------------------------------------------ records
    def _trajectory(self, status, message):
        n = self.n
        Y = np.array(self.rec_y).reshape(-1, 2 * n)
        return Trajectory(np.array(self.rec_t), Y[:, :n], Y[:, n:], self.impacts, status,
                          message, self.dense, events=self.events)

    def _record(self, t, y):
        self.rec_t.append(t)
        self.rec_y.append(np.array(y, dtype=float))

    # --------------------------------------------------------------------- run
    def run(self, t0, t1, q, v):
        self.n = n = q.shape[0]
        self.dense = PiecewiseChebyshev(2 * n)
        y = np.concatenate((q, v))
        self._record(t0, y)
        self.pending = None  # (t, y₋) of an impact being resolved
        try:
            self.armed = [c.gap_value(t0, q) > 0.0 for c in self.cons]
            return self._loop(t0, t1, y)
        except SimulationError:
            raise
        except Exception as err:  # a model or user-callback error: keep what was computed
            if self.pending is not None and self.pending[0] > self.rec_t[-1]:
                self._record(*self.pending)
            t_fail = self.rec_t[-1]
            what = str(err) if isinstance(err, ValueError) else f"{type(err).__name__}: {err}"
            msg = (f"{what} (the run stopped at t={t_fail:.17g}; .trajectory holds the record "
                   "so far)")
            raise SimulationError(msg, self._trajectory(Status.FAILED, msg)) from err

    def _loop(self, t0, t1, y):
        n = self.n
        # a start on a surface with ḟ < 0 is an impact at t0
        touching = [i for i, c in enumerate(self.cons)
                    if not self.armed[i] and c.normal_speed(t0, y[:n], y[n:]) < 0.0]
        if touching:
            outcome = self._resolve(t0, y.copy(), touching)
            if outcome is not None:
                return outcome
            y = self.rec_y[-1]
        spacing = self.opt.sample_spacing
        if spacing is None and self.system.period is not None:
            spacing = self.system.period / 8
        m0 = self.flow.samples
        degree = self.flow.dense_degree
        keep = None if degree is None else degree + 1
        stepper = self.flow.start(self.system, t0, y, t1)
        while True:
            message = stepper.step()
            if stepper.status == "failed":
                msg = f"solver failed at t={stepper.t:.17g}: {message}"
                return self._trajectory(Status.FAILED, msg)
            ta, tb = stepper.t_old, stepper.t
            sol = stepper.dense_output()
            m = m0 if spacing is None else max(m0, 8 * int(np.ceil((tb - ta) / (8 * spacing))) + 1)
            lob = lobatto_nodes(2 * m - 1)  # the odd points check that the even ones resolve f
            nodes = ta + (tb - ta) * lob
            nodes[-1] = tb
            Y = np.asarray(sol(nodes)).T.copy()
            Y[-1] = stepper.y
            scan = scan_guards(self.cons, self.armed, nodes, Y, sol, n)
            if scan.contact is not None:
                c = self.cons[scan.contact]
                msg = (f"persistent contact on constraint {scan.contact} ({c.name!r}) from "
                       f"t={ta:.17g}: the motion stays on the surface after the last impact; "
                       "contact modes are not supported yet.")
                return self._trajectory(Status.CONTACT, msg)
            if scan.crossings:
                t_star = min(tc for tc, _ in scan.crossings)
                window = self.opt.simultaneity_rtol * max(1.0, abs(t_star))
                hit = sorted(i for tc, i in scan.crossings if tc - t_star <= window)
            else:
                t_star, hit = tb, []
            if self.user_events:
                t_event = self._user_events(nodes, Y, sol, t_star)
                if t_event is not None:
                    self.dense.append(ta, tb, Y, end=t_event, keep=keep)
                    self._record(t_event, np.asarray(sol(t_event)))
                    return self._trajectory(Status.EVENT, self.stop_message)
            for i, ti in scan.armed_at.items():
                if ti <= t_star:
                    self.armed[i] = True
            if t_star > ta:
                self.dense.append(ta, tb, Y, end=t_star, keep=keep)
            if not hit:
                self._record(tb, Y[-1])
                if stepper.status == "finished":
                    return self._trajectory(Status.COMPLETED, "reached the end of t_span.")
                continue
            y_minus = Y[-1].copy() if t_star == tb else np.asarray(sol(t_star), dtype=float)
            self.pending = (t_star, y_minus)
            outcome = self._resolve(t_star, y_minus, hit)
            self.pending = None
            if outcome is not None:
                return outcome
            if t_star >= t1:
                return self._trajectory(Status.COMPLETED, "reached the end of t_span.")
            # restart with the step size the solver had reached (a flight after an impact is
            # as smooth as the one before); the guard samples keep their spacing regardless
            stepper = self.flow.restart(stepper, self.system, t_star, self.rec_y[-1], t1,
                                        first_step=tb - ta)

    # ------------------------------------------------------------------ events
    def _user_events(self, nodes, Y, sol, t_end):
        """Record the flow events of one step up to `t_end` (an impact cuts the step short);
        return the stop time of a terminal one."""
        n = self.n
        found = []
        for k, ev in enumerate(self.user_events):
            if isinstance(ev, Event):
                found.extend((t, k) for t in ev.crossings(nodes, Y, sol, n) if t <= t_end)
        for t, k in sorted(found):
            ev = self.user_events[k]
            y = np.asarray(sol(t))
            self.events.append(EventRecord(t, y[:n].copy(), y[n:].copy(), k, ev.name))
            self.event_counts[k] += 1
            if ev.terminal is not None and self.event_counts[k] >= ev.terminal:
                self.stop_message = f"event {k} ({ev.name!r}) reached {ev.terminal} crossing(s)."
                return t
        return None

    # ------------------------------------------------------------------ resets
    def _frame(self, i, t, q):
        c = self.cons[i]
        grad = c.gradient_value(t, q)
        try:
            check_vector(grad, "gradient", self.n)
            return ContactFrame.from_cholesky(self.system.mass_matrix(t, q),
                                              self.system.cholesky(t, q), grad)
        except ValueError as err:
            raise ValueError(f"constraint {i} ({c.name!r}) at t={t:.17g}: {err}") from None

    def _resolve(self, t, y, hit):
        """Apply the impact laws of the constraints in `hit` at time t; record both sides."""
        n = self.n
        q, v_minus = y[:n], y[n:].copy()
        frames = {}
        for i in hit:
            frames[i] = frame = self._frame(i, t, q)
            if self.opt.project:
                q = frame.project(q, self.cons[i].gap_value(t, q))
        if self.opt.project and len(hit) > 1:
            frames = {i: self._frame(i, t, q) for i in hit}
        v = v_minus.copy()
        kind = ImpactKind.SIMULTANEOUS if len(hit) > 1 else ImpactKind.IMPACT
        new: list[Impact] = []
        for sweep in range(10 * len(hit)):
            changed = False
            for i in hit:
                c = self.cons[i]
                frame = frames[i]
                w = c.surface_velocity(t, q)
                v_rel = v - w
                fdot = frame.normal_speed(v_rel)
                threshold = self.opt.grazing_rtol * np.sqrt(frame.norm2 * frame.dot(v_rel, v_rel))
                if fdot < -threshold:
                    v_plus = c.law.post_velocity(frame, v_rel) + w
                    new.append(Impact(t, q, v.copy(), v_plus, i, c.name, kind))
                    v = v_plus
                    changed = True
                elif sweep == 0 and fdot <= threshold:
                    new.append(Impact(t, q, v.copy(), v.copy(), i, c.name,
                                      ImpactKind.GRAZING))
            if not changed:
                break
        for i in hit:
            self.armed[i] = False
        self._record(t, np.concatenate((q, v_minus)))
        self._record(t, np.concatenate((q, v)))
        self.impacts.extend(new)
        for imp in new:
            if imp.kind is ImpactKind.GRAZING:
                continue
            self.n_impacts += 1
            c = self.cons[imp.constraint]
            speed = c.normal_speed(t, q, imp.v_plus)
            t_acc = self.zeno[imp.constraint].update(t, speed)
            if t_acc is not None:
                msg = (f"Zeno: impacts on constraint {imp.constraint} ({c.name!r}) accumulate "
                       f"towards t≈{t_acc:.12g} (chattering; stopped at t={t:.17g}).")
                return self._trajectory(Status.ZENO, msg)
            for k, ev in enumerate(self.user_events):
                if isinstance(ev, ImpactEvent) and ev.constraint == imp.constraint:
                    self.events.append(EventRecord(t, q.copy(), imp.v_plus.copy(), k, ev.name))
                    self.event_counts[k] += 1
                    if ev.terminal is not None and self.event_counts[k] >= ev.terminal:
                        return self._trajectory(
                            Status.EVENT, f"event {k} ({ev.name!r}): {ev.terminal} impact(s) on "
                                          f"constraint {ev.constraint}.")
            if self.max_impacts is not None and self.n_impacts >= self.max_impacts:
                return self._trajectory(Status.MAX_IMPACTS,
                                        f"stopped after max_impacts={self.max_impacts} impacts.")
        return None
