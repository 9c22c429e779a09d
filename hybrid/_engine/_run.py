"""The run loop: a small state machine over modes.

A *mode* is the set of active constraints with their friction states (empty: free flight).
One run is a sequence of phases; each phase integrates the smooth flow of its mode (free, or
constrained by :mod:`._contact`) and scans, piece by piece of each accepted step, three kinds of
guards: the gaps of the inactive constraints (impacts, :mod:`._guards`), the mode's own
guards (λ → 0: lift-off; μλ − |λ_t| → 0: stick → slip; slip velocity → 0: slip → stick or
reversal) and the user's events. The first guard that fires ends the phase with a
*transition*: an impact (:mod:`._resets`), a Zeno completion (:mod:`._zeno`), a lift-off or a
friction change, after which the next mode is selected (:func:`._contact.select_mode`) and a
new phase starts. Steps return transitions, never finished runs; the run ends at the end of
``t_span``, at a terminal event, after ``max_impacts``, or on a failure, always with the whole
record.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._dense import PiecewiseChebyshev, lobatto_nodes
from .._errors import FlowModelError
from .._events import Event, EventRecord, ImpactEvent
from .._system import gap_floor
from .._trajectory import (
    Contact,
    ContactEnd,
    ContactStart,
    Impact,
    ImpactKind,
    SimulationError,
    SlipInterval,
    Status,
    Trajectory,
)
from ._contact import ActiveContact, ContactDynamics, ModeError, select_mode
from ._guards import scan_guards, sign_crossing
from ._options import ContactHandling
from ._resets import Instant, resolve
from ._zeno import ZenoMonitor, accumulates

__all__ = ["Run"]

_EPS = np.finfo(float).eps
_TINY = np.finfo(float).tiny
#: approaches slower than this fraction of the motion's speed scale are tested for grazing
_GRAZE_SPEED = 1e-3
#: a step whose stages fail (e.g. the force is undefined beyond a surface) is retried this
#: many times, each 4× shorter
_RETRIES = 40


def _norm(x: np.ndarray) -> float:
    """The Euclidean norm of a real vector: np.linalg.norm's value, without its overhead."""
    return math.sqrt(x.dot(x))


class _Stop(Exception):
    """Internal: the run ends with `status` and `message` (not an error)."""

    def __init__(self, status, message):
        super().__init__(message)
        self.status, self.message = status, message


class Run:
    """State of one simulation: the record so far, the mode, the armed flags, the monitors."""

    def __init__(self, system, flow, options, max_impacts, events=(), *, dense=True):
        self.system = system
        #: store the dense output and every step's end (False: the transitions only)
        self.store_dense = dense
        #: the end (t, y) of the last accepted step, recorded at the end when not dense
        self.last: tuple[float, np.ndarray] | None = None
        self.free_flow = flow  # the user's flow, for free flight
        self.flow = flow  # the flow of the current phase (Flow.contact_flow in contact)
        self.stepper = None  # the last phase's solver, which the flow may reuse
        self.opt = options
        self.max_impacts = max_impacts
        self.user_events = tuple(events)
        self.event_counts = [0] * len(self.user_events)
        self.events: list[EventRecord] = []
        self.cons = system.constraints
        self.m = len(self.cons)
        #: the callables' values at the current transition instant (computed once each)
        self.at = Instant(system)
        self.zeno = [ZenoMonitor(options.zeno_impacts, options.zeno_speed_ratio)
                     for _ in self.cons]
        #: the accumulation time of a completed Zeno sequence while its limit motion (the
        #: law's :attr:`~hybrid.ImpactLaw.zeno_friction`) holds, before the contact's own
        #: friction starts; None otherwise
        self.zeno_until: float | None = None
        self.impacts: list[Impact] = []
        self.n_impacts = 0
        self.rec_t: list[float] = []
        self.rec_y: list[np.ndarray] = []
        self.mode: list[ActiveContact] = []
        #: open contact records by constraint: t_start, entered_by, slip, state, slip_t0
        self.open: dict[int, dict[str, Any]] = {}
        self.contacts: list[Contact] = []
        self.force = PiecewiseChebyshev(self.m)
        #: the pre-impact sample while an impact is resolved (kept if resolving fails)
        self.pending: tuple[float, np.ndarray] | None = None
        #: armed state of the current mode's guards (None until the phase's first sample)
        self.mode_armed: np.ndarray | None = None
        self.time_scale = (system.period / (2 * np.pi) if system.period is not None else 1.0)
        spacing = options.sample_spacing
        if spacing is None and system.period is not None:
            spacing = system.period / 8
        self.spacing = spacing

    # ------------------------------------------------------------------ records
    def _trajectory(self, status, message):
        n = self.n
        self._record_last()
        t_end = self.rec_t[-1]
        ended = ContactEnd.END_OF_RUN if status is Status.COMPLETED else ContactEnd.STOPPED
        contacts = list(self.contacts)
        for i in sorted(self.open):
            contacts.append(self._contact_record(i, t_end, ended))
        contacts.sort(key=lambda c: (c.t_start, c.constraint))
        Y = np.array(self.rec_y).reshape(-1, 2 * n)
        return Trajectory(np.array(self.rec_t), Y[:, :n], Y[:, n:], self.impacts, status,
                          message, self.dense if self.store_dense else None,
                          events=self.events, contacts=contacts,
                          contact_force=self.force if self.store_dense else None,
                          n_constraints=self.m)

    def _record_last(self):
        """Without dense storage: record the last step's end when the run stopped after it."""
        if self.last is not None and self.last[0] > self.rec_t[-1]:
            self._record(*self.last)
        self.last = None

    def _record(self, t, y):
        self.rec_t.append(float(t))
        self.rec_y.append(np.array(y, dtype=float))

    def _contact_record(self, i, t_end, ended_by) -> Contact:
        rec = self.open[i]
        t_start = min(rec["t_start"], t_end)  # a Zeno entry starts at the accumulation time
        pieces = list(rec["slip"])
        if rec["state"] is not None:
            pieces.append(SlipInterval(rec["slip_t0"], t_end, rec["state"]))
        slip = tuple(SlipInterval(max(iv.t_start, t_start), iv.t_end, iv.state)
                     for iv in pieces if iv.t_end >= t_start)
        return Contact(i, self.cons[i].name, t_start, t_end, ended_by, rec["entered_by"], slip)

    # --------------------------------------------------------------------- run
    def run(self, t0, t1, q, v):
        """Simulate from (t0, q, v) to t1; return the Trajectory."""
        self.n = n = q.shape[0]
        self.dense = PiecewiseChebyshev(2 * n)
        y = np.concatenate((q, v))
        self._record(t0, y)
        self.floors = [self._floor(i, t0, q) for i in range(self.m)]
        try:
            self.armed = [c.gap_value(t0, q) > self.floors[i] for i, c in enumerate(self.cons)]
            return self._loop(t0, t1, y)
        except _Stop as stop:
            return self._trajectory(stop.status, stop.message)
        except SimulationError:
            raise
        except KeyboardInterrupt as err:
            self._flush_pending()
            # the user's own interrupt, re-raised with the record attached (documented)
            err.trajectory = self._trajectory(  # type: ignore[attr-defined]
                Status.FAILED, "interrupted (KeyboardInterrupt)")
            raise
        except Exception as err:  # a model or user-callback error: keep what was computed
            self._flush_pending()
            self._record_last()
            t_fail = self.rec_t[-1]
            what = str(err) if isinstance(err, ValueError) else f"{type(err).__name__}: {err}"
            msg = (f"{what} (the run stopped at t={t_fail:.17g}; .trajectory holds the record "
                   "so far)")
            raise SimulationError(msg, self._trajectory(Status.FAILED, msg)) from err

    def _flush_pending(self):
        if self.pending is not None and self.pending[0] >= self.rec_t[-1]:
            self._record(*self.pending)
        self.pending = None

    def _floor(self, i, t, q) -> float:
        """Round-off floor of gap i near (t, q) (:func:`~hybrid._system.gap_floor`).

        Its |t| |∂f/∂t| term matters here: a floor without it makes the guard refine, at
        large t, gaps that are at round-off level (just after each lift-off) for ever.
        """
        return self.at.memo(("floor", i, q.tobytes()), t, lambda: gap_floor(
            self.cons[i].gap_value(t, q), self.at.gradient(i, t, q),
            self.at.surface_velocity(i, t, q), t, q))

    # ------------------------------------------------------------------- loop
    def _loop(self, t0, t1, y):
        t, first_step = t0, None
        y = self._start_transition(t0, y)
        while True:
            if t >= t1:
                raise _Stop(Status.COMPLETED, "reached the end of t_span.")
            t, y, first_step = self._phase(self.rec_t[-1], self.rec_y[-1], t1, first_step)

    def _rest_from_hop(self, i, t, y):
        """`y` at rest on constraint i (ḟ = 0) if it leaves it in a hop below the gap's floor.

        A penetration is dated at the sample before the gap fell below its floor. When the
        motion there still leaves the surface, in a hop too low for the gap to resolve (its
        top is not even above 0: e.g. a start leaving a table that accelerates up at 2e-8
        m/s), the capture there would leave it unchanged and the same step would find the
        same penetration for ever: the hop ends at once, as after an impact with such a hop.
        """
        n = self.n
        q, v = y[:n], y[n:]
        if not self._hop_below_floor(i, t, q, v):
            return y
        return np.concatenate((q, self._complete_zeno(t, q, v, i)))

    def _touching(self, t, q, exclude=()):
        """Inactive constraints at f = 0 up to round-off (the gap floor)."""
        out = []
        for i, c in enumerate(self.cons):
            if i in exclude:
                continue
            if abs(c.gap_value(t, q)) <= max(self.floors[i], self._floor(i, t, q)):
                out.append(i)
        return out

    def _start_transition(self, t0, y):
        """A start on surfaces: approaching ones are impacts, resting ones may be contacts.

        A start on a surface is not an impact: a normal speed within the contact tolerance
        is resting (:meth:`_resting`, not a round-off impact), and an approach that is a
        graze (no impulse) leaves no record (:meth:`_impact` with `start`). Every path of
        :func:`~hybrid.simulate` starts here (the exact and compiled runs through their
        engine legs).
        """
        n = self.n
        q, v = y[:n], y[n:]
        touching = self._touching(t0, q)
        if not touching:
            return y
        approaching = [i for i in touching if self.cons[i].normal_speed(t0, q, v) < 0.0
                       and not self._resting(i, t0, q, v)]
        if approaching:
            self._impact(t0, y.copy(), approaching, touching, start=True)
        else:
            self._select(t0, y, touching, entered_by=ContactStart.DIRECT)
        return self.rec_y[-1]

    # ------------------------------------------------------------------ phase
    def _phase(self, t, y, t1, first_step):
        """Integrate the current mode from (t, y) until a transition or the end."""
        if self.zeno_until is not None and self.zeno_until <= t:
            return self._zeno_limit_end(t, y, first_step)
        t_stop = t1 if self.zeno_until is None else min(t1, self.zeno_until)
        dyn = ContactDynamics(self.system, self.mode, self.time_scale) if self.mode else None
        field = self.system if dyn is None else dyn
        self.flow = self.free_flow if dyn is None else self.free_flow.contact_flow()
        # the flow's sampling, once per phase (properties of the flow, read at every step)
        degree = self.flow.dense_degree
        self.keep = None if degree is None else degree + 1
        self.samples = self.flow.samples
        self.mode_armed = None
        if self.stepper is None or first_step is None:
            stepper = self.flow.start(field, t, y, t_stop, first_step)
        else:  # the flow may reuse the previous phase's solver (NumericFlow.restart)
            stepper = self.flow.restart(self.stepper, field, t, y, t_stop, first_step)
        t_cur, y_cur = t, y
        while True:
            stepper, message, outcome = self._step(stepper, field, t_cur, y_cur, t_stop)
            self.stepper = stepper
            if outcome is not None:
                return outcome
            if stepper.status == "failed":
                raise _Stop(Status.FAILED, f"solver failed at t={stepper.t:.17g}: {message}")
            outcome = self._scan_step(stepper, dyn)
            if outcome is not None:
                return outcome
            ta, tb = stepper.t_old, stepper.t
            # in contact: hold f = 0 and the mode's velocity constraints exactly
            y_end = stepper.y if dyn is None else dyn.project(tb, stepper.y)
            if self.store_dense:
                self._record(tb, y_end)
            else:
                self.last = (tb, y_end)
            if stepper.status == "finished":
                if t_stop < t1:  # the accumulation time of a Zeno limit: friction starts
                    return self._zeno_limit_end(tb, y_end, tb - ta)
                raise _Stop(Status.COMPLETED, "reached the end of t_span.")
            if dyn is not None:  # go on with the step size the solver proposes next
                h_next = getattr(stepper, "h_abs", None) or (tb - ta)
                stepper = self.flow.restart(stepper, field, tb, y_end, t_stop, first_step=h_next)
            t_cur, y_cur = tb, y_end

    def _scan_step(self, stepper, dyn):
        """Scan one accepted step piece by piece and store it up to the first guard.

        Returns the transition (``(t, y, first_step)`` of the next phase, as
        :meth:`_transition`) of the first guard that fires in the step, or None when none
        does (the whole step is stored). A terminal user event ends the run.
        """
        ta, tb = stepper.t_old, stepper.t
        sol = stepper.dense_output()
        keep = self.keep
        state = _on_manifold(sol, dyn)
        for pa, pb, nodes in self._pieces(ta, tb, self.samples):
            Y = self._piece_states(sol, nodes, stepper.y if pb == tb else None, dyn)
            t_star, what, lam_nodes = self._first_guard(dyn, nodes, Y, sol, pb)
            if self.user_events:
                t_event = self._user_events(nodes, Y, state, t_star)
                if t_event is not None:
                    self._append(pa, pb, Y, t_event, keep, lam_nodes)
                    self._record(t_event, state(t_event))
                    raise _Stop(Status.EVENT, self.stop_message)
            if t_star > pa:
                self._append(pa, pb, Y, t_star, keep, lam_nodes)
            if what is not None:
                y_star = Y[-1].copy() if t_star == pb == tb else np.asarray(sol(t_star), float)
                if dyn is not None:  # a transition in contact starts on the manifold
                    y_star = dyn.project(t_star, y_star)
                return self._transition(t_star, y_star, what, tb - ta)
        return None

    @staticmethod
    def _piece_states(sol, nodes, y_end, dyn):
        """States at the nodes of a piece, shape (m, 2n), from the dense output `sol`.

        `y_end` (the step's own end state, when the piece ends the step) replaces the last
        sample; in contact (`dyn` given) the samples are projected onto the constraint
        manifold, where the record lies.
        """
        Y = np.asarray(sol(nodes)).T.copy()
        if y_end is not None:
            Y[-1] = y_end
        if dyn is not None:
            Y = np.array([dyn.project(tj, yj) for tj, yj in zip(nodes, Y)])
        return Y

    def _first_guard(self, dyn, nodes, Y, sol, pb):
        """The earliest guard crossing of one piece ending at `pb`.

        Scans the gaps of the inactive constraints (impacts, penetrations) and, in contact,
        the mode's guards; re-arms the disarmed constraints that separated before the
        crossing.

        Returns
        -------
        t_star : float
            Time of the first crossing, `pb` when there is none.
        what : tuple or None
            The transition, ``("impact", hit)``, ``("penetration", [i])`` or ``("mode",
            label)``; None when no guard fires in the piece.
        lam_nodes : ndarray, shape (m, m_constraints), or None
            Normal forces at the nodes (in contact).
        """
        active = {ac.index for ac in self.mode}
        scan = scan_guards(self.cons, self.armed, nodes, Y, sol, self.n, self.floors,
                           skip=active)
        t_star, what = pb, None
        if scan.crossings:
            t_c = min(tc for tc, _ in scan.crossings)
            window = self.opt.simultaneity_rtol * max(1.0, abs(t_c))
            hit = sorted(i for tc, i in scan.crossings if tc - t_c <= window)
            t_star, what = t_c, ("impact", hit)
        if scan.contact is not None and scan.contact[0] < t_star:
            t_star, what = scan.contact[0], ("penetration", [scan.contact[1]])
        lam_nodes = None
        if dyn is not None:
            values, labels, lam_nodes = self._mode_guards(dyn, nodes, Y)
            if self.mode_armed is None:
                self.mode_armed = values[0] > 0.0
            t_g, g_label, self.mode_armed = self._first_mode_crossing(
                dyn, values, labels, nodes, sol, self.mode_armed)
            if t_g is not None and t_g < t_star:
                t_star, what = t_g, ("mode", g_label)
        for i, ti in scan.armed_at.items():
            if ti <= t_star:
                self.armed[i] = True
        return t_star, what, lam_nodes

    def _step(self, stepper, field, t_cur, y_cur, t1):
        """One accepted step; a step whose stages fail is retried shorter (4× each time).

        Returns (stepper, message, outcome): `outcome` is a transition when the failing
        region starts at a surface reached from the admissible side.
        """
        h = None
        for attempt in range(_RETRIES + 1):
            try:
                return stepper, stepper.step(), None
            except FlowModelError:
                raise  # the flow does not fit the system: no shorter step will change that
            except (ValueError, ArithmeticError) as err:
                h_try = getattr(stepper, "h_abs", None) or h or (t1 - t_cur)
                h = 0.25 * min(h_try, t1 - t_cur)
                if attempt == _RETRIES or h <= 8 * _EPS * max(1.0, abs(t_cur)):
                    outcome = self._surface_from_left(t_cur, y_cur)
                    if outcome is None:
                        raise err
                    return stepper, None, outcome
                stepper = self.flow.start(field, t_cur, y_cur, t1, first_step=h)
        raise AssertionError("unreachable")

    def _surface_from_left(self, t, y):
        """An impact located from the admissible side when the model fails just ahead.

        An armed constraint about to be reached at (t, y) is the impact (within the failing
        step); None if there is none.
        """
        n = self.n
        q, v = y[:n], y[n:]
        near = [i for i, c in enumerate(self.cons) if self.armed[i]
                and c.normal_speed(t, q, v) < 0.0
                and c.gap_value(t, q) <= 1e-6 * abs(c.normal_speed(t, q, v)) * max(1.0, abs(t))]
        if not near:
            return None
        return self._transition(t, y.copy(), ("impact", near), None)

    def _pieces(self, ta, tb, m0):
        """Consecutive guard pieces of one step, each with at most `max_samples` samples."""
        m = m0
        if self.spacing is not None:
            m = max(m0, 8 * math.ceil((tb - ta) / (8 * self.spacing)) + 1)
        k = max(1, math.ceil((m - 1) / (self.opt.max_samples - 1)))
        m = max(m0, math.ceil((m - 1) / k) + 1)
        lob = lobatto_nodes(2 * m - 1)
        if k == 1:  # one piece: the whole step (the edges below are exactly ta and tb)
            nodes = ta + (tb - ta) * lob
            nodes[-1] = tb
            yield ta, tb, nodes
            return
        edges = ta + (tb - ta) * np.arange(k + 1) / k
        edges[-1] = tb
        for j in range(k):
            pa, pb = edges[j], edges[j + 1]
            nodes = pa + (pb - pa) * lob
            nodes[-1] = pb
            yield pa, pb, nodes

    def _append(self, pa, pb, Y, end, keep, lam_nodes):
        if not self.store_dense:
            return
        # in contact the projected samples are no longer the solver's polynomial: keep all
        self.dense.append(pa, pb, Y, end=end, keep=keep if lam_nodes is None else None)
        if lam_nodes is not None:
            self.force.append(pa, pb, lam_nodes, end=end)

    # --------------------------------------------------------- mode guards
    def _mode_guards(self, dyn, nodes, Y):
        n = self.n
        vals, lams = [], []
        labels = None
        for tj, yj in zip(nodes, Y):
            g, labels, lam = dyn.guard_values(tj, yj[:n], yj[n:])
            vals.append(g)
            full = np.zeros(self.m)
            for ac, x in zip(dyn.contacts, lam):
                full[ac.index] = x
            lams.append(full)
        return np.array(vals), labels, np.array(lams)

    def _first_mode_crossing(self, dyn, values, labels, nodes, sol, armed):
        """First crossing of an armed mode guard (a guard arms once it is > 0)."""
        n = self.n
        best, label = None, None
        armed = armed.copy()
        for j in range(values.shape[1]):
            col = values[:, j]
            start = 0
            if not armed[j]:
                pos = np.flatnonzero(col > 0.0)
                if not pos.size:
                    continue
                start = int(pos[0])
                armed[j] = True

            def fun(t, j=j):
                y = dyn.project(t, np.asarray(sol(t)))
                return float(dyn.guard_values(t, y[:n], y[n:])[0][j])
            tc = sign_crossing(col[start:], nodes[start:], fun)
            if tc is not None and (best is None or tc < best):
                best, label = tc, labels[j]
        return best, label, armed

    # ------------------------------------------------------------ transitions
    def _transition(self, t, y, what, last_step):
        """Apply a transition at (t, y); return (t, y, first_step) of the next phase."""
        self.zeno_until = None  # a transition inside [t_k, t∞] ends the Zeno limit's motion
        kind, data = what
        if kind == "impact":
            active = [ac.index for ac in self.mode]
            touching = self._touching(t, y[:self.n], exclude=set(data) | set(active))
            self.pending = (t, y)
            self._impact(t, y, data, active + touching)
            self.pending = None
        elif kind == "penetration":
            if self.opt.contact is ContactHandling.STOP:
                self._record(t, y)
                i = data[0]
                raise _Stop(Status.CONTACT, f"persistent contact on constraint {i} "
                            f"({self.cons[i].name!r}) from t={t:.17g}: the motion stays on the "
                            "surface after the last impact (contact=ContactHandling.STOP).")
            y = self._rest_from_hop(data[0], t, y)
            self.pending = (t, y)
            self._impact(t, y, data, [ac.index for ac in self.mode], capture=True)
            self.pending = None
        else:
            self._record(t, y)
            reason, k = data
            ac = self.mode[k]
            released = {ac.index} if reason == "lift" else set()
            slipping = {ac.index} if reason == "cone" else set()
            stopping = {ac.index} if reason == "slip" else set()
            self._select(t, y, [a.index for a in self.mode]
                         + self._touching(t, y[:self.n], {a.index for a in self.mode}),
                         entered_by=ContactStart.DIRECT, released=released, slipping=slipping,
                         stopping=stopping)
        return self.rec_t[-1], self.rec_y[-1], self._first_step(last_step)

    def _first_step(self, last_step):
        """Restart step: the last step, but short enough to resolve an impending flight."""
        if last_step is None or not self.impacts:
            return last_step
        t, y = self.rec_t[-1], self.rec_y[-1]
        n = self.n
        q, v = y[:n], y[n:]
        h = last_step
        if self.mode:
            return h
        acc = self.at.acceleration(t, q, v)
        for imp in self.impacts[-len(self.cons):]:
            if imp.t != t:
                continue
            i = imp.constraint
            u = self.at.normal_speed(i, t, q, v)
            a_n = float(self.at.gradient(i, t, q) @ acc) + self._gamma(i, t, q, v)
            if u > 0.0 and a_n < 0.0:
                h = min(h, 0.25 * u / -a_n)  # an eighth of the predicted flight 2u/|a_n|
        return h

    def _gamma(self, i, t, q, v) -> float:
        """γᵢ(t, q, v) of f̈ = ∇f·q̈ + γ (:meth:`Constraint.gamma_value`), once per instant."""
        return self.at.memo(("gamma", i, q.tobytes(), v.tobytes()), t,
                            lambda: self.cons[i].gamma_value(t, q, v, self.time_scale))

    def _slow(self, i, t, q, v) -> bool:
        """|ḟ| ≤ 10⁻³ of the motion's speed scale: an approach slow enough to be a graze."""
        fdot, scale = self._normal_speed_and_scale(i, t, q, v)
        return abs(fdot) <= _GRAZE_SPEED * scale

    def _depth(self, i, t, q) -> float:
        """How deep gap i is resolved near (t, q): Σ|∂f/∂qⱼ|(atol + rtol|qⱼ|), or its floor.

        The flow's local error tolerance carried to f (a closed-form flow, without
        tolerances: the gap's round-off floor).
        """
        rtol, atol = getattr(self.flow, "rtol", 0.0), getattr(self.flow, "atol", 0.0)
        grad = np.abs(self.at.gradient(i, t, q))
        return max(self._floor(i, t, q), float(grad @ (atol + rtol * np.abs(q))))

    def _hop_below_floor(self, i, t, q, v) -> bool:
        """The flight after an impact on constraint i rises no higher than the gap's round-off.

        The hop height u²/(2|f̈|) (u = ḟ₊, f̈ = ∇f·q̈ + γ < 0) at most the round-off floor of
        the gap: the flight cannot be resolved (late in a long run on a moving surface, whose
        gap carries an error ε|t||∂f/∂t|, chattering would otherwise go on at noise level);
        it is the end of the accumulating sequence.
        """
        u = self.at.normal_speed(i, t, q, v)
        if u <= 0.0:
            return False
        acc = self.at.acceleration(t, q, v)
        a_n = float(self.at.gradient(i, t, q) @ acc) + self._gamma(i, t, q, v)
        if a_n >= 0.0 or u * u > 2.0 * -a_n * self._floor(i, t, q):
            return False
        return not self._resting(i, t, q, v)  # a plastic impact: a plain contact entry

    def _impact(self, t, y, hit, touching, capture=False, start=False):
        """Resolve an impact at (t, y₋); record both sides; then select the next mode.

        At the `start` of a run the grazes are not recorded (no impulse: the motion starts on
        the surface); when nothing else is, a contact that follows begins DIRECT.
        """
        n = self.n
        q, v_minus = y[:n], y[n:].copy()
        depth = {i: self._depth(i, t, q) for i in hit if self._slow(i, t, q, v_minus)}
        q, v, new = resolve(self.system, self.opt, t, q, v_minus, hit, touching, capture, depth,
                            self.at)
        if start:
            new = [imp for imp in new if imp.kind is not ImpactKind.GRAZING]
        self._record(t, np.concatenate((q, v_minus)))
        self._record(t, np.concatenate((q, v)))
        self.pending = None  # both sides are recorded: a later failure must not re-add y₋
        self.impacts.extend(new)
        group = sorted(set(hit) | set(touching))
        zeno_at = None
        for imp in new:
            if imp.kind is ImpactKind.GRAZING:
                continue
            self.n_impacts += 1
            if imp.kind is not ImpactKind.CAPTURE:
                speed = self.at.normal_speed(imp.constraint, t, q, imp.v_plus)
                landing = abs(self.at.normal_speed(imp.constraint, t, q, imp.v_minus))
                resolution = self._floor(imp.constraint, t, q) / max(landing, _TINY)
                t_acc = self.zeno[imp.constraint].update(t, speed, resolution)
                if t_acc is not None and not self._zeno_holds(imp.constraint, t, q, imp.v_plus,
                                                              t_acc):
                    t_acc = None  # a slowing sequence that need not accumulate: go on
                if t_acc is None and self._hop_below_floor(imp.constraint, t, q, imp.v_plus):
                    t_acc = self.zeno[imp.constraint].accumulation()
                if t_acc is not None and zeno_at is None:
                    zeno_at = (imp.constraint, t_acc)
            self._impact_events(t, q, imp)
        if zeno_at is not None:
            i, t_acc = zeno_at
            c = self.cons[i]
            if self.opt.contact is ContactHandling.STOP:
                raise _Stop(Status.ZENO, f"Zeno: impacts on constraint {i} ({c.name!r}) "
                            f"accumulate towards t≈{t_acc:.12g} (chattering; stopped at "
                            f"t={t:.17g}).")
            v = self._complete_zeno(t, q, v, i)
            self.rec_y[-1] = np.concatenate((q, v))
            self.zeno[i].reset()
            # over [t_k, t∞] the motion is the impacts' limit (the law's friction, none for
            # Newton); the contact's own friction starts at t∞ (_zeno_limit_end)
            mu = c.law.zeno_friction
            own = None if c.friction is None else c.friction.mu
            self._select(t, self.rec_y[-1], group, entered_by=ContactStart.ZENO,
                         zeno=(i, t_acc), impulsive=True, limit={i: mu})
            if mu != own and t_acc > t and any(ac.index == i for ac in self.mode):
                self.zeno_until = t_acc
        else:
            self._select(t, self.rec_y[-1], group,
                         entered_by=ContactStart.IMPACT if new else ContactStart.DIRECT,
                         ended_by=ContactEnd.IMPACT, impulsive=True)
        if self.max_impacts is not None and self.n_impacts >= self.max_impacts:
            raise _Stop(Status.MAX_IMPACTS,
                        f"stopped after max_impacts={self.max_impacts} impacts.")

    def _zeno_holds(self, i, t, q, v_plus, t_acc) -> bool:
        """Whether the candidate on constraint i at `t` accumulates (:func:`accumulates`)."""
        end = t_acc + (self.zeno[i].last_dt or 0.0)
        return accumulates(self.system, i, t, q, v_plus, end, self.time_scale)

    def _zeno_limit_end(self, t, y, last_step):
        """At the accumulation time t∞ of a completed sequence the contact's friction starts.

        Returns the next phase's (t, y, first_step), as :meth:`_transition`.
        """
        self.zeno_until = None
        if self.rec_t[-1] < t:  # without dense storage the step's end is not yet recorded
            self._record(t, y)
        self.last = None
        held = [ac.index for ac in self.mode]
        self._select(t, self.rec_y[-1], held + self._touching(t, y[:self.n], set(held)),
                     entered_by=ContactStart.DIRECT)
        return self.rec_t[-1], self.rec_y[-1], last_step

    def _complete_zeno(self, t, q, v, i):
        """Set the relative normal velocity of constraint i to zero (the sequence's limit)."""
        frame = self.at.frame(i, t, q)
        w = self.at.surface_velocity(i, t, q)
        return v - frame.normal_speed(v - w) / frame.norm2 * frame.N

    def _impact_events(self, t, q, imp):
        for k, ev in enumerate(self.user_events):
            if isinstance(ev, ImpactEvent) and ev.constraint == imp.constraint:
                self.events.append(EventRecord(t, q.copy(), imp.v_plus.copy(), k, ev.name))
                self.event_counts[k] += 1
                if ev.terminal is not None and self.event_counts[k] >= ev.terminal:
                    raise _Stop(Status.EVENT, f"event {k} ({ev.name!r}): {ev.terminal} "
                                f"impact(s) on constraint {ev.constraint}.")

    def _select(self, t, y, candidates, *, entered_by, ended_by=ContactEnd.LIFT_OFF,
                released=(), zeno=None, slipping=(), stopping=(), impulsive=False,
                limit=None):
        """Choose the mode at (t, y) among `candidates` and update the contact records.

        The active contacts stay candidates (held at ḟ = 0 by the mode's projection), except
        after an impulse (`impulsive`): then every candidate must be resting, and an active
        contact that the impulse made separate ends (a rocking block's old pivot).
        """
        n = self.n
        q, v = y[:n], y[n:]
        if self.opt.contact is ContactHandling.STOP:
            cands = []
        else:
            held = set() if impulsive else {ac.index for ac in self.mode}
            cands = [i for i in candidates if i in held or self._resting(i, t, q, v)]
        previous = {ac.index: ac for ac in self.mode}
        try:
            mode = select_mode(self.system, t, q, v, cands, previous, self.time_scale,
                               vtol=1e-7 * (_norm(v) + _EPS), released=released,
                               slipping=slipping, stopping=stopping, limit=limit)
        except ModeError as err:
            raise SimulationError(str(err), self._trajectory(Status.FAILED, str(err))) from None
        new = {ac.index: ac for ac in mode}
        self._update_contacts(t, new, entered_by=entered_by, ended_by=ended_by,
                              released=released, zeno=zeno)
        self.mode = mode
        if mode:
            y_proj = ContactDynamics(self.system, mode, self.time_scale).project(t, y)
            self.rec_y[-1] = y_proj
        for i in candidates:
            if i not in new:
                self.armed[i] = False
                self.floors[i] = self._floor(i, t, q)
        for i in new:
            self.armed[i] = False
            self.zeno[i].reset()

    def _update_contacts(self, t, new, *, entered_by, ended_by, released, zeno):
        """Contact records at a mode change at `t` to the mode `new` (index -> ActiveContact).

        Closes the open records of the constraints that leave (`ended_by`, or LIFT_OFF for
        the `released` ones), opens one for each constraint that enters (`entered_by`; ZENO
        and the accumulation time for the constraint of a Zeno completion ``zeno = (i,
        t_acc)``), and notes a change of friction state as a slip interval.
        """
        for i in list(self.open):
            if i not in new:
                self.contacts.append(self._contact_record(i, t, ended_by if i not in released
                                                          else ContactEnd.LIFT_OFF))
                del self.open[i]
        for i, ac in new.items():
            rec = self.open.get(i)
            if rec is None:
                t_start = zeno[1] if zeno is not None and zeno[0] == i else t
                self.open[i] = {"t_start": t_start, "entered_by": (
                    ContactStart.ZENO if zeno is not None and zeno[0] == i else entered_by),
                    "slip": [], "state": ac.state, "slip_t0": t_start}
            elif rec["state"] is not ac.state:
                if t > rec["slip_t0"]:
                    rec["slip"].append(SlipInterval(rec["slip_t0"], t, rec["state"]))
                rec["state"], rec["slip_t0"] = ac.state, t

    def _resting(self, i, t, q, v) -> bool:
        """Constraint i is at f = 0 with |ḟ| below the contact tolerance."""
        fdot, scale = self._normal_speed_and_scale(i, t, q, v)
        return abs(fdot) <= self.opt.contact_vtol * scale

    def _normal_speed_and_scale(self, i, t, q, v) -> tuple[float, float]:
        """ḟ of constraint i, and the speed scale of the motion it is compared with.

        The scale is |N| (|q̇ − w| + |w|) (metric of A) plus the normal speed the free
        forces build up over the time scale, |∇f·q̈| T.
        """
        frame = self.at.frame(i, t, q)
        w = self.at.surface_velocity(i, t, q)
        v_rel = v - w
        fdot = frame.normal_speed(v_rel)
        acc = float(frame.grad @ self.at.acceleration(t, q, v))
        scale = (math.sqrt(frame.norm2) * (math.sqrt(max(frame.dot(v_rel, v_rel), 0.0))
                                           + math.sqrt(max(frame.dot(w, w), 0.0)))
                 + abs(acc) * self.time_scale)
        return fdot, scale

    # ------------------------------------------------------------------ events
    def _user_events(self, nodes, Y, state, t_end):
        """Record the flow events of one piece up to `t_end`; return a terminal stop time.

        `state(t)` is the state of the piece at t (in contact: on the mode's manifold, as the
        samples `Y` are), so an event's record, like every record in contact, holds the
        mode's constraints to round-off: it is a valid start of a new run.
        """
        n = self.n
        found: list[tuple[float, int]] = []
        for k, ev in enumerate(self.user_events):
            if isinstance(ev, Event):
                found.extend((t, k) for t in ev.crossings(nodes, Y, state, n) if t <= t_end)
        for t, k in sorted(found):
            ev = self.user_events[k]
            y = state(t)
            self.events.append(EventRecord(t, y[:n].copy(), y[n:].copy(), k, ev.name))
            self.event_counts[k] += 1
            if ev.terminal is not None and self.event_counts[k] >= ev.terminal:
                self.stop_message = f"event {k} ({ev.name!r}) reached {ev.terminal} crossing(s)."
                return t
        return None


def _on_manifold(sol, dyn):
    """The state of a step at t: its dense output `sol`, on the mode's manifold in contact.

    In contact (`dyn` given) the dense output is projected onto the mode's constraints, as the
    step's samples and records are.
    """
    if dyn is None:
        return lambda t: np.asarray(sol(t), dtype=float)
    return lambda t: dyn.project(t, np.asarray(sol(t), dtype=float))
