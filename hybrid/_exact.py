"""Runs of a flow that knows its free flights in closed form: it finds its own crossings.

A flow whose free motion is known exactly (:class:`~hybrid.ParabolicFlow`: q(τ) = q + vτ + aτ²/2
with a = A⁻¹F constant) returns it from :meth:`~hybrid.Flow.exact_flight`. :func:`simulate`
then does not step such a flight: :class:`ExactRun` goes from impact to impact, each next
impact being the first root of the gap along the exact flight, g(τ) = f(t + τ, q(τ)):

* **sampling**: g and ġ = ḟ are sampled in windows of a time grid of spacing h =
  min(``flow.max_step``, ``system.period``/16, ``options.sample_spacing``), the first window
  preceded by τ = 0 and a geometric head of 8 samples from where the surface just hit has
  separated to 1000× its round-off floor (1000 δ/ḟ₊) up to h, so that a short flight is not
  missed. An interval between samples holds a crossing when g > 0 → g ≤ 0, or when the cubic
  Hermite interpolant of (g, ġ) dips below half its smaller end value inside it (two
  crossings between samples; :func:`interval_events`), tested on the true gap. This is the
  detector of :func:`~hybrid.simulate_ensemble`, one member at a time;
* **refinement**: a secant iteration on the gap alone, from the root of the Hermite
  interpolant, safeguarded by the bracket's Illinois point, to a few ulp of t + τ;
* **memory** grows with the impacts only: one flight is a few arrays of h-spaced samples
  whatever its length, and the record holds both sides of each impact and one exact
  quadratic piece of dense output per flight (whatever ``t_span``);
* **everything else is the engine's** (:mod:`hybrid._engine`): where a flight is not a plain
  free flight to a single clean impact — a start on a surface, a slow approach (a graze,
  |ḟ₋| ≤ 10⁻³ of the speed scale), an impact that leaves the surface resting or captured,
  another surface touched or several constraints at once, an impact that ends an
  accumulating sequence (the engine's own Zeno monitors are fed every impact here, so they
  fire at the same impact) or a hop below the gap's round-off — the run goes on in the
  engine from the start of that flight, with the same flow, options and monitors (an *engine
  leg*: chattering completed, contact, stick, slip, lift-off), and comes back to the exact
  flights after the first plain impact that follows a flight of at least h. The legs'
  records (contacts, contact forces, dense output) are joined into one trajectory.

The reset at each impact is the constraint's own law (:meth:`ImpactLaw.resolve
<hybrid.ImpactLaw.resolve>`) in the metric of the constant A, recorded with its impulse.
"""

from __future__ import annotations

import math
import sys
from typing import Any, NamedTuple

import numpy as np

from ._bracket import IllinoisBracket
from ._dense import PiecewiseChebyshev, lobatto_nodes, samples_to_coefficients
from ._engine._run import Run
from ._engine._run import _Stop as _EngineStop
from ._engine._zeno import ZenoMonitor
from ._errors import SimulationError
from ._flow import check_constant_acceleration
from ._laws import Newton
from ._metric import ContactFrame
from ._system import gap_floor
from ._trajectory import Impact, ImpactKind, Status, Trajectory

__all__ = ["ExactRun", "Parabola", "gap_floor", "hermite_root", "interval_events",
           "sampling_step", "speed_scale"]

_EPS = np.finfo(float).eps
#: samples per period of a forced system, per window of the grid, of the geometric head
_PER_PERIOD = 16
_WINDOW = 48
_HEAD = 8
_HEAD_POWERS = np.arange(_HEAD) / _HEAD
#: impacts made in Python before an exact run compiles its kernel (hybrid._compiled, numba:
#: about 2 s, once per process and set of callables, which a short run would not pay back);
#: at once when the kernel for these callables is compiled already
COMPILE_AFTER = 5000
_MAX_ITER = 100
#: approaches slower than this fraction of the speed scale go to the engine (grazing test)
_GRAZE_SPEED = 1e-3


class Parabola:
    """The exact free flight from (t, q, v) under the constant acceleration `a`.

    Parameters
    ----------
    t : float
    q, v, a : ndarray, shape (n,)
    """

    __slots__ = ("t", "q", "v", "a")

    def __init__(self, t: float, q: np.ndarray, v: np.ndarray, a: np.ndarray):
        self.t, self.q, self.v, self.a = t, q, v, a

    def at(self, tau: np.ndarray):
        """Times (S,), configurations and velocities (S, n) at the flight times `tau` (S,)."""
        tt = tau[:, None]
        return (self.t + tau, self.q + self.v * tt + 0.5 * self.a * (tt * tt),
                self.v + self.a * tt)

    def position(self, tau: float) -> np.ndarray:
        """q, shape (n,), at the flight time `tau`."""
        return self.q + self.v * tau + 0.5 * self.a * (tau * tau)

    def state(self, tau: float):
        """(q, v), shapes (n,), at the flight time `tau`."""
        return self.q + self.v * tau + 0.5 * self.a * (tau * tau), self.v + self.a * tau

    def pieces(self, tau: float):
        """One dense piece (t, t + tau, Chebyshev coefficients (3, 2n)): exact, degree 2."""
        _, Q, V = self.at(tau * lobatto_nodes(3))
        return [(self.t, self.t + tau, samples_to_coefficients(np.concatenate((Q, V), axis=1)))]

    def check(self, system, t, q, v) -> np.ndarray:
        """A⁻¹F at (t, q, v), which must be `a` (ParabolicFlow's condition).

        Raises
        ------
        FlowModelError
            When it is not.
        """
        acc = system.acceleration(t, q, v)
        check_constant_acceleration(self.a, acc, self.t, t)
        return acc


def sampling_step(flow, system, options) -> float:
    """The spacing h of the crossing search (inf: none).

    The smallest of the flow's `max_step`, the flow's own :meth:`~hybrid.Flow.sample_step`,
    a sixteenth of the system's period and the options' `sample_spacing`.
    """
    steps = [getattr(flow, "max_step", math.inf), flow.sample_step(system)]
    if system.period is not None:
        steps.append(system.period / _PER_PERIOD)
    if options.sample_spacing is not None:
        steps.append(options.sample_spacing)
    return min(steps)


def speed_scale(frame: ContactFrame, v_rel, w, acc_n: float, time_scale: float) -> float:
    """The speed a normal speed ḟ is compared with: |N| (|v_rel| + |w|) + |∇f·q̈| T.

    Norms in the metric of A; ``acc_n`` = ∇f·q̈ is the normal acceleration of the free
    forces, which builds up |acc_n| T over the time scale T.
    """
    return (math.sqrt(frame.norm2) * (math.sqrt(max(frame.dot(v_rel, v_rel), 0.0))
                                      + math.sqrt(max(frame.dot(w, w), 0.0)))
            + abs(acc_n) * time_scale)


# -- the crossing detector (shared with simulate_ensemble) -----------------------------------

class Intervals(NamedTuple):
    """The sample intervals of a window that may hold a crossing (shapes (..., S − 1))."""

    #: g > 0 → g ≤ 0 across the interval (g at its left end may be anything: see below)
    cross: np.ndarray
    #: the Hermite interpolant dips below half the smaller end value inside the interval
    dip: np.ndarray
    #: where (in u = (τ − τ_l)/Δ) the interpolant has its minimum (NaN for the intervals that
    #: are not dip candidates; a candidate without a dip may hold any value)
    u: np.ndarray
    #: the end slopes of the interval in u: ġ_l Δ and ġ_r Δ
    a1: np.ndarray
    b1: np.ndarray


def _dip_candidates(gl, gr, a1, b1):
    """Intervals whose Hermite interpolant may dip to half its smaller end value.

    P(u) = (1−u) g_l + u g_r + u(1−u)((1−u)(a1 − dg) − u(b1 − dg)) stays above
    min(g_l, g_r) − max|a1 − dg, b1 − dg|/4: only those intervals can dip to half of it.
    """
    dg = gr - gl
    return (gr > 0) & (2 * np.minimum(gl, gr) < np.maximum(np.abs(a1 - dg), np.abs(b1 - dg)))


def _hermite_coefficients(gl, gr, a1, b1):
    """The coefficients a2, a3 of the cubic Hermite interpolant P(u) = gl + a1 u + a2 u² + a3 u³.

    P interpolates an interval with end values gl, gr and end slopes (in u) a1, b1.
    """
    dg = gr - gl
    return 3 * dg - 2 * a1 - b1, a1 + b1 - 2 * dg


def _dip_minimum(gl, gr, a1, b1):
    """Whether the interpolant dips: an interior minimum below half min(gl, gr).

    Returns (whether, where in u), elementwise.
    """
    a2, a3 = _hermite_coefficients(gl, gr, a1, b1)
    with np.errstate(divide="ignore", invalid="ignore"):
        disc = a2 * a2 - 3 * a1 * a3
        root = np.sqrt(disc)
        # the root of P′ where P″ = 2√disc > 0, in the form without cancellation
        u = np.where(a2 >= 0, -a1 / (a2 + root), (root - a2) / (3 * a3))
        pmin = gl + u * (a1 + u * (a2 + u * a3))
        return (disc >= 0) & (u > 0) & (u < 1) & (pmin < 0.5 * np.minimum(gl, gr)), u


def _dip_minimum_scalar(gl: float, gr: float, a1: float, b1: float):
    """:func:`_dip_minimum` for one interval, in floats."""
    a2, a3 = _hermite_coefficients(gl, gr, a1, b1)
    disc = a2 * a2 - 3 * a1 * a3
    if disc < 0.0:
        return False, math.nan
    root = math.sqrt(disc)
    if a2 >= 0.0:  # the root of P′ where P″ = 2√disc > 0, without cancellation
        if a2 + root == 0.0:
            return False, math.nan
        u = -a1 / (a2 + root)
    else:
        u = (root - a2) / (3 * a3) if a3 != 0.0 else math.nan
    pmin = gl + u * (a1 + u * (a2 + u * a3))
    return 0.0 < u < 1.0 and pmin < 0.5 * min(gl, gr), u


def interval_events(G: np.ndarray, D: np.ndarray, taus: np.ndarray) -> Intervals:
    """Which intervals of sampled windows may hold the first crossing of a gap.

    Parameters
    ----------
    G, D : ndarray, shape (..., S)
        The gap g and its rate ġ at the samples.
    taus : ndarray, shape (..., S)
        The sample times (increasing along the last axis).

    Returns
    -------
    Intervals
        An interval holds the first root when g changes sign there (``cross``: the right
        end g ≤ 0, the left one > 0 being the scan's invariant), or when the cubic Hermite
        interpolant P(u) of (g, ġ) at its ends has an interior minimum below half the
        smaller end value (``dip``): two crossings between samples, to be tested on the true
        gap from the interpolant's minimum (`u`).
    """
    dt = np.diff(taus, axis=-1)
    gl, gr = G[..., :-1], G[..., 1:]
    a1, b1 = D[..., :-1] * dt, D[..., 1:] * dt
    cand = np.flatnonzero(_dip_candidates(gl, gr, a1, b1))
    u = np.full(gl.shape, np.nan)
    dip = np.zeros(gl.shape, dtype=bool)
    if cand.size:
        ok, U = _dip_minimum(*(x.ravel()[cand] for x in (gl, gr, a1, b1)))
        u.ravel()[cand], dip.ravel()[cand] = U, ok
    return Intervals(gr <= 0, dip, u, a1, b1)


def hermite_root(gl, gr, a1, b1):
    """The root in (0, 1) of the cubic Hermite interpolant P(u) of crossing intervals.

    P(0) = gl > 0 ≥ P(1) = gr, P′(0) = a1, P′(1) = b1 (slopes in u), arrays; three Newton
    steps on P from the secant point, kept inside (0, 1): the start of the root search on the
    true gap. :func:`_hermite_root_scalar` is the same for one interval, in floats.
    """
    a2, a3 = _hermite_coefficients(gl, gr, a1, b1)
    u = gl / (gl - gr)
    with np.errstate(divide="ignore", invalid="ignore"):
        for _ in range(3):
            step = (gl + u * (a1 + u * (a2 + u * a3))) / (a1 + u * (2 * a2 + 3 * u * a3))
            u = np.clip(np.where(np.isfinite(step), u - step, u), 0.0, 1.0)
    return u


def _hermite_root_scalar(gl: float, gr: float, a1: float, b1: float) -> tuple[float, float]:
    """:func:`hermite_root` for one interval, in floats: (u, P′(u))."""
    a2, a3 = _hermite_coefficients(gl, gr, a1, b1)
    u = gl / (gl - gr)
    slope = a1 + u * (2 * a2 + 3 * u * a3)
    for _ in range(3):
        if slope == 0.0:
            break
        u = min(max(u - (gl + u * (a1 + u * (a2 + u * a3))) / slope, 0.0), 1.0)
        slope = a1 + u * (2 * a2 + 3 * u * a3)
    return u, slope


# -- the run ---------------------------------------------------------------------------------

#: the message of an engine leg that hands the run back to the exact flights
_BACK = "handed back to the exact flights"


class _Handover(Exception):
    """Internal: the flight from the last recorded state is the engine's."""


class _Stop(Exception):
    """Internal: the run ends with `status` and `message`."""

    def __init__(self, status, message):
        super().__init__(message)
        self.status, self.message = status, message


class ExactRun:
    """One run of :func:`simulate` with a closed-form flow (see the module docstring).

    Parameters
    ----------
    system : MechanicalSystem
        With a constant mass matrix.
    flow : Flow
        A flow whose :meth:`~hybrid.Flow.exact_flight` gives the free flights.
    options : EngineOptions
    max_impacts : int or None
    h : float
        The sampling step (:func:`sampling_step`), finite.
    dense : bool
        Store the dense output (one exact piece per flight, the engine legs' pieces).
    """

    def __init__(self, system, flow, options, max_impacts, h, *, dense=True):
        self.system, self.flow, self.opt = system, flow, options
        #: store the dense output (False: the transitions only, as the engine's dense=False)
        self.store_dense = dense
        self.max_impacts, self.h = max_impacts, h
        #: τ = 0, the head (filled per flight), the grid h, 2h, ..., W h
        self.first_window = np.concatenate((np.zeros(_HEAD + 1), h * np.arange(1, _WINDOW + 1)))
        self.cons = system.constraints
        self.A = np.asarray(system.mass, dtype=float)
        self.L = np.linalg.cholesky(self.A)
        self.Ainv = np.linalg.inv(self.A)
        self.time_scale = system.period / (2 * np.pi) if system.period is not None else 1.0
        self.rec_t: list[float] = []
        self.rec_y: list[np.ndarray] = []
        self.impacts: list[Impact] = []
        #: the impacts that count towards max_impacts (not the GRAZING records)
        self.n_impacts = 0
        #: the flights since the last engine leg: (Parabola, duration)
        self.flights: list[tuple[Parabola, float]] = []
        #: dense output so far, as arrays of PiecewiseChebyshev.to_arrays (flights, legs)
        self.pieces: list[dict[str, np.ndarray]] = []
        #: what the engine legs recorded: contact phases, contact-force pieces
        self.contacts: list = []
        self.forces: list[dict[str, np.ndarray]] = []
        #: the engine's Zeno monitors, fed the same impacts (handed over with the run)
        self.zeno = [ZenoMonitor(options.zeno_impacts, options.zeno_speed_ratio)
                     for _ in self.cons]
        #: the compiled callables of the one constraint, for hybrid._compiled's kernel
        self.compiled: Any = None
        self.compile_tried = False
        #: a plain system: one constraint, Newton's law, no tangent, and the flow allows it
        self.compilable = (getattr(flow, "compiled", False) and len(self.cons) == 1
                           and type(self.cons[0].law) is Newton
                           and self.cons[0].tangent is None)
        self.chunk = 0
        #: the length of the last engine leg's last step (None: none yet)
        self.h_step: float | None = None

    # -------------------------------------------------------------------- records
    def _record(self, t, q, v):
        self.rec_t.append(float(t))
        self.rec_y.append(np.concatenate((q, v)))

    def _flight(self, flight, tau):
        if self.store_dense:
            self.flights.append((flight, tau))

    def _check_at_impact(self, flight, tau, T, Q, Vm) -> np.ndarray:
        """The flight's model check at its impact, or just before it on the admissible side.

        The located impact may lie on the side g ≤ 0 by round-off, where a force defined (or
        of the flow's form) only on the admissible side differs: then the check is made
        16 ulp earlier, and only that one must pass.
        """
        try:
            return flight.check(self.system, T, Q, Vm)
        except ValueError:  # FlowModelError, or a force undefined beyond the surface
            early = tau - 16 * _EPS * (abs(flight.t) + tau)
            q, v = flight.state(early)
            flight.check(self.system, flight.t + early, q, v)
            return self.system.acceleration(flight.t + early, q, v)

    def _unrecord_flight(self):
        """Take back the last flight and its pre-impact sample (handed to the engine)."""
        if self.store_dense:
            self.flights.pop()
        self.rec_t.pop()
        self.rec_y.pop()

    def _count(self, *impacts):
        """Record impacts; GRAZING records do not count towards max_impacts (as the engine)."""
        self.impacts.extend(impacts)
        self.n_impacts += sum(imp.kind is not ImpactKind.GRAZING for imp in impacts)

    def _flush_flights(self):
        """The flights so far as exact quadratic pieces of dense output."""
        if self.flights:
            pieces = [piece for f, tau in self.flights for piece in f.pieces(tau)]
            C = [c for _, _, c in pieces]
            m = max(c.shape[0] for c in C)
            b = np.array([p[1] for p in pieces])
            self.pieces.append({"dense_a": np.array([p[0] for p in pieces]), "dense_b": b,
                                "dense_end": b.copy(), "dense_c": np.array(
                                    [np.pad(c, ((0, m - c.shape[0]), (0, 0))) for c in C])})
            self.flights = []

    def _absorb(self, leg: Trajectory):
        """Append an engine leg's record (which starts at the last recorded state)."""
        self._flush_flights()
        self.rec_t.extend(leg.t[1:].tolist())
        self.rec_y.extend(np.concatenate((leg.q[1:], leg.v[1:]), axis=1))
        self._count(*leg.impacts)
        if leg._dense is not None:
            self.pieces.append(leg._dense.to_arrays())
        self.contacts.extend(leg.contacts)
        if leg._force is not None and len(leg._force):
            self.forces.append(leg._force.to_arrays())

    def _trajectory(self, status, message) -> Trajectory:
        n = self.A.shape[0]
        self._flush_flights()
        Y = np.array(self.rec_y).reshape(-1, 2 * n)
        dense = force = None
        if self.store_dense:
            dense = _concatenated(self.pieces, "dense", 2 * n)
            force = _concatenated(self.forces, "dense", len(self.cons)) if self.forces else None
        return Trajectory(np.array(self.rec_t), Y[:, :n], Y[:, n:], self.impacts, status,
                          message, dense,
                          contacts=self.contacts, contact_force=force,
                          n_constraints=len(self.cons))

    # ------------------------------------------------------------------------ run
    def run(self, t0, t1, q, v) -> Trajectory:
        """Simulate from (t0, q, v) to t1; return the Trajectory."""
        self._record(t0, q, v)
        try:
            self._legs(t0, t1, q, v)
        except _Stop as stop:
            return self._trajectory(stop.status, stop.message)
        except SimulationError:
            raise
        except KeyboardInterrupt as err:
            err.trajectory = self._trajectory(  # type: ignore[attr-defined]
                Status.FAILED, "interrupted (KeyboardInterrupt)")
            raise
        except Exception as err:  # a model or user-callback error: keep what was computed
            what = str(err) if isinstance(err, ValueError) else f"{type(err).__name__}: {err}"
            msg = (f"{what} (the run stopped at t={self.rec_t[-1]:.17g}; .trajectory holds the "
                   "record so far)")
            raise SimulationError(msg, self._trajectory(Status.FAILED, msg)) from err
        raise AssertionError("unreachable")

    def _legs(self, t, t1, q, v):
        """Exact legs, and engine legs where a flight is not a plain one, to the end."""
        last, sep, floor = -1, math.inf, 0.0
        if any(abs(c.gap_value(t, q)) <= self._floor(c, t, q) for c in self.cons):
            t, q, v, last, sep, floor = self._engine_leg(t1)  # a start on a surface
        while True:
            try:
                self._exact_leg(t, t1, q, v, last, sep, floor)
            except _Handover:
                t, q, v, last, sep, floor = self._engine_leg(t1)

    def _exact_leg(self, t, t1, q, v, last, sep, floor):
        """Exact flights from (t, q, v) until the run ends (_Stop) or the engine's turn.

        After an impact, the plain flights that follow go through the compiled kernel when
        there is one (:meth:`_compiled_flights`); the flight it leaves is done here.
        """
        while True:
            if self.compilable and not self.compile_tried and self._time_to_compile():
                self._compile(t, q)
            if self.compiled is not None and last >= 0:
                t, q, v, sep, floor = self._compiled_flights(t, t1, q, v, sep, floor)
            flight = self.flow.exact_flight(self.system, t, q, v)
            found = self._next_impact(flight, last, sep, floor, t1 - t)
            if found is None:
                q1, v1 = flight.state(t1 - t)
                flight.check(self.system, t1, q1, v1)
                self._flight(flight, t1 - t)
                self._record(t1, q1, v1)
                raise _Stop(Status.COMPLETED, "reached the end of t_span.")
            tau, i = found
            T = t + tau
            Q, Vm = flight.state(tau)
            # the flight and the pre-impact state are kept if the reset fails (an error)
            self._flight(flight, tau)
            self._record(T, Q, Vm)
            try:
                acc = self._check_at_impact(flight, tau, T, Q, Vm)
                impact, sep, floor = self._reset(i, T, Q, Vm, acc)
            except _Handover:  # the engine flies this flight again from its start
                self._unrecord_flight()
                raise
            self._record(T, Q, impact.v_plus)
            self._count(impact)
            if self.max_impacts is not None and self.n_impacts >= self.max_impacts:
                raise _Stop(Status.MAX_IMPACTS,
                            f"stopped after max_impacts={self.max_impacts} impacts.")
            t, q, v, last = T, Q, impact.v_plus, i

    # ------------------------------------------------------------ compiled flights
    def _time_to_compile(self) -> bool:
        """After COMPILE_AFTER impacts, or at once when the kernel is compiled already."""
        compiled = sys.modules.get("hybrid._compiled")
        return len(self.impacts) >= COMPILE_AFTER or (
            compiled is not None and compiled.is_warm(self.cons[0]))

    def _compile(self, t, q):
        """The compiled callables of the constraint (hybrid._compiled), or None."""
        from . import _compiled

        self.compile_tried = True
        if not _compiled.available():
            return
        self.compiled = _compiled.compile_constraint(self.cons[0], t, q)
        self.chunk = 1024 if self.max_impacts is None else min(1024, self.max_impacts)
        n = q.shape[0]
        self.out = (np.empty(self.chunk), np.empty((self.chunk, n)), np.empty((self.chunk, n)),
                    np.empty((self.chunk, n)), np.empty(self.chunk), np.empty(self.chunk),
                    np.empty(self.chunk))

    def _compiled_flights(self, t, t1, q, v, sep, floor):
        """The plain flights from a post-impact state in the compiled kernel, recorded.

        Returns the state after the last of them (unchanged when there is none, or when the
        acceleration at the end of the stretch is not the flight's: the flights are then done
        here, which locates the change).
        """
        from ._compiled import plain_flights

        left = self.chunk if self.max_impacts is None else min(
            self.chunk, self.max_impacts - self.n_impacts)
        a = self.system.acceleration(t, q, v)
        zm = self.zeno[0]
        zeno = (math.nan if zm.last_t is None else zm.last_t,
                math.nan if zm.last_dt is None else zm.last_dt, zm.run, zm.run_speed)
        law = self.cons[0].law
        settings = (self.A, self.Ainv, float(law.e), self.h, t1, left, self.time_scale,
                    self.opt.contact_vtol, self.opt.zeno_impacts, self.opt.zeno_speed_ratio,
                    self.first_window)
        k = plain_flights(self.compiled, (t, q, v, a, sep, floor), settings, zeno, self.out)
        if not k:
            return t, q, v, sep, floor
        k = self._constant_prefix(a, *(x[:k] for x in self.out[:4]))
        if not k:
            return t, q, v, sep, floor  # the flight itself locates the change of A⁻¹F
        T, Q, Vm, Vp, Pn, Sep, Res = (x[:k].copy() for x in self.out)
        self._record_compiled(t, q, v, a, T, Q, Vm, Vp, Pn)
        for j in range(k):
            zm.update(T[j], Sep[j], Res[j])
        if self.max_impacts is not None and self.n_impacts >= self.max_impacts:
            raise _Stop(Status.MAX_IMPACTS,
                        f"stopped after max_impacts={self.max_impacts} impacts.")
        return float(T[-1]), Q[-1], Vp[-1], float(Sep[-1]), gap_floor(
            0.0, self.cons[0].gradient_value(T[-1], Q[-1]),
            self.cons[0].surface_velocity(T[-1], Q[-1]), T[-1], Q[-1])

    def _constant_prefix(self, a, T, Q, Vm, Vp) -> int:
        """How many of the compiled impacts have A⁻¹F = a on both sides.

        The Python flights check it at each impact (and at window ends); the compiled stretch
        is kept up to its first impact where it fails, whose flight then runs in Python.
        """
        for j in range(T.shape[0]):
            try:  # before the impact, and after it (where the next flight starts)
                for v in (Vm[j], Vp[j]):
                    check_constant_acceleration(a, self.system.acceleration(float(T[j]), Q[j], v),
                                                0.0, float(T[j]))
            except ValueError:  # the flight runs again in Python, which locates the change
                return j
        return T.shape[0]

    def _record_compiled(self, t, q, v, a, T, Q, Vm, Vp, Pn):
        """The records of k compiled flights from (t, q, v): impacts, samples, dense pieces."""
        name = self.cons[0].name
        impulse = (Vp - Vm) @ self.A.T
        k, n = Q.shape
        self.impacts.extend(Impact(t_j, Q[j], Vm[j], Vp[j], 0, name, ImpactKind.IMPACT,
                                   impulse[j], p_j, None, None)
                            for j, (t_j, p_j) in enumerate(zip(T.tolist(), Pn.tolist())))
        self.n_impacts += T.shape[0]
        self.rec_t.extend(np.repeat(T, 2).tolist())
        Y = np.empty((k, 2, 2 * n))
        Y[:, :, :n] = Q[:, None]
        Y[:, 0, n:], Y[:, 1, n:] = Vm, Vp
        self.rec_y.extend(Y.reshape(2 * k, 2 * n))
        if self.store_dense:
            self._flush_flights()
            t0 = np.concatenate(([t], T[:-1]))
            q0, v0 = np.vstack((q, Q[:-1])), np.vstack((v, Vp[:-1]))
            tau = T - t0
            s = tau[:, None, None] * lobatto_nodes(3)[None, :, None]
            values = np.concatenate((q0[:, None] + v0[:, None] * s + 0.5 * a * s * s,
                                     v0[:, None] + a * s), axis=2)
            self.pieces.append({"dense_a": t0, "dense_b": T.copy(), "dense_end": T.copy(),
                                "dense_c": samples_to_coefficients(values)})

    def _engine_leg(self, t1, after=0, first_step=None):
        """The engine from the last recorded state, until it hands back or the run ends.

        The engine (:class:`_EngineLeg`) hands back after a plain impact that follows a
        flight of at least h (the chattering, contact or graze it was given is over), and
        not before it has made `after` impacts; its first step is `first_step` (None: the
        solver's choice). Returns the state after it: (t, q, v, constraint, ḟ₊, the gap's
        floor).
        """
        n = self.A.shape[0]
        t, y = self.rec_t[-1], self.rec_y[-1]
        left = None if self.max_impacts is None else self.max_impacts - self.n_impacts
        leg = _EngineLeg(self.system, self.flow, self.opt, left, self.h, self.zeno,
                         self.store_dense, after, first_step)
        try:
            tail = leg.run(t, t1, y[:n].copy(), y[n:].copy())
        except SimulationError as err:
            self._absorb(err.trajectory)
            raise SimulationError(str(err), self._trajectory(Status.FAILED, str(err))) from err
        except KeyboardInterrupt as err:
            part = getattr(err, "trajectory", None)
            if part is not None:
                self._absorb(part)
            raise
        self._absorb(tail)
        if tail.message != _BACK:
            raise _Stop(tail.status, tail.message)
        self.zeno = leg.zeno
        #: the length of the leg's last step (which held its last impact)
        self.h_step = getattr(leg.stepper, "step_size", None)
        return self._handed_state()

    def _handed_state(self):
        """(t, q, v, constraint, ḟ₊, the gap's floor) after the last recorded impact."""
        imp = self.impacts[-1]
        c = self.cons[imp.constraint]
        w = c.surface_velocity(imp.t, imp.q)
        sep = c.normal_speed(imp.t, imp.q, imp.v_plus)
        floor = gap_floor(0.0, c.gradient_value(imp.t, imp.q), w, imp.t, imp.q)
        return imp.t, imp.q, imp.v_plus, imp.constraint, sep, floor

    # ------------------------------------------------------------------ one flight
    @staticmethod
    def _floor(c, t, q) -> float:
        return gap_floor(c.gap_value(t, q), c.gradient_value(t, q), c.surface_velocity(t, q),
                         t, q)

    def _next_impact(self, flight, last, sep, floor, horizon):
        """(τ, constraint) of the first impact along `flight` within `horizon`, or None."""
        h = self.h
        first = 1e3 * floor / sep if last >= 0 else 0.0
        if not first < h:
            raise _Handover  # the surface just hit hardly separates: chattering, contact
        first = max(first, 1e-9 * h)
        taus = self.first_window.copy()
        taus[1:_HEAD + 1] = first * (h / first) ** _HEAD_POWERS
        start = 0
        while True:
            T, Q, V = flight.at(taus)
            best, which = math.inf, -1
            for i, c in enumerate(self.cons):
                G, D = c.sample(T, Q, V)
                s = self._check_start(i, c, flight, G, last, floor) if start == 0 else 0
                root = self._first_root(c, flight, taus[s:], G[s:], D[s:])
                if root < best:
                    if best - root <= self._window(flight.t + root):
                        raise _Handover  # simultaneous crossings
                    best, which = root, i
                elif root - best <= self._window(flight.t + best):
                    raise _Handover
            if best <= horizon:
                return best, which
            if taus[-1] >= horizon:
                return None
            flight.check(self.system, T[-1], Q[-1], V[-1])  # a long flight: the model holds
            start += _WINDOW
            taus = h * np.arange(start, start + _WINDOW + 1)

    def _check_start(self, i, c, flight, G, last, floor) -> int:
        """The first sample of the first window (which begins at τ = 0) of constraint `i`.

        The constraint just hit starts from its second sample, which must be above
        round-off; any other must not touch its surface at the flight's start.
        """
        if i == last:
            if G[1] <= floor:
                raise _Handover  # the first sample still at round-off
            return 1
        if G[0] <= 1e-6 * (1.0 + abs(G[0])) and G[0] <= self._floor(c, flight.t, flight.q):
            raise _Handover  # another surface touched at the flight's start
        return 0

    def _window(self, t) -> float:
        return self.opt.simultaneity_rtol * max(1.0, abs(t))

    def _first_root(self, c, flight, taus, G, D) -> float:
        """The first root of the gap of `c` on one window, inf where there is none.

        The intervals of :func:`interval_events`, in floats up to the first candidate: a
        crossing is refined (:meth:`_refine`), a dip tested (:meth:`_dip_root`), and the
        scan goes on after a dip that stays above the surface.
        """
        dt = taus[1:] - taus[:-1]
        a1, b1 = D[:-1] * dt, D[1:] * dt
        gl, gr = G[:-1], G[1:]
        for k in np.flatnonzero((gr <= 0) | _dip_candidates(gl, gr, a1, b1)).tolist():
            lo, hi = float(taus[k]), float(taus[k + 1])
            gk, gk1, ak, bk = float(G[k]), float(G[k + 1]), float(a1[k]), float(b1[k])
            if gk1 <= 0.0:
                u, slope = _hermite_root_scalar(gk, gk1, ak, bk)
                return self._refine(c, flight, lo, hi, gk, gk1, lo + u * (hi - lo),
                                    slope / (hi - lo))
            ok, u = _dip_minimum_scalar(gk, gk1, ak, bk)
            if ok:
                root = self._dip_root(c, flight, lo, hi, gk, float(D[k]), float(D[k + 1]),
                                      float(u))
                if root < math.inf:
                    return root
        return math.inf

    def _gap(self, c, flight, tau) -> float:
        return c.gap_value(flight.t + tau, flight.position(tau))

    def _refine(self, c, flight, lo, hi, glo, ghi, x, slope) -> float:
        """The root of the gap in [lo, hi] (g(lo) > 0 ≥ g(hi)) from the first guess `x`.

        Secant steps (the first with `slope`, the interpolant's) wherever they fall inside
        the bracket, its Illinois point elsewhere; a step below 4 ulp of t + τ (or below
        4000 ulp with the gap at round-off), or a bracket 4 ulp wide (then its end on the
        side g ≤ 0), ends the search.
        """
        if ghi == 0.0:
            return float(hi)
        br = IllinoisBracket(float(lo), float(hi), float(glo), float(ghi))
        ftol = None
        t_abs = abs(flight.t)
        if not br.lo < x < br.hi:
            x = br.secant()
        x_prev, g_prev = math.nan, math.nan
        for _ in range(_MAX_ITER):
            g = self._gap(c, flight, x)
            if g == 0.0:
                return x
            br.update(x, g)
            if g != g_prev and x != x_prev and not math.isnan(x_prev):
                slope = (g - g_prev) / (x - x_prev)
            xtol = 4 * _EPS * (t_abs + br.hi)
            step = g / slope if slope else math.inf
            if abs(step) <= xtol:
                return x
            if abs(step) <= 1e3 * xtol:  # and the gap at round-off
                if ftol is None:
                    ftol = 4 * _EPS * (1.0 + float(np.abs(flight.q).max()))
                if abs(g) <= ftol:
                    return x
            if br.width <= xtol:
                return br.hi
            x_prev, g_prev = x, g
            x = x - step
            if not br.lo < x < br.hi:
                x = br.secant()
        return br.hi

    def _dip_root(self, c, flight, lo, hi, glo, dlo, dhi, u) -> float:
        """The first root in [lo, hi] where the interpolant dips (inf where g stays > 0).

        The true minimum of g is where ġ changes sign (ġ(lo) = `dlo` < 0 < ġ(hi) = `dhi` at
        a dip): the interpolant's minimum lo + uΔ, then the Illinois points of that bracket on
        ġ, each a test of g; the first with g ≤ 0 brackets the crossing with lo (refined), a
        minimum located to 4 ulp with g > 0 says the gap stays above the surface. Without a
        sign change of ġ only the interpolant's minimum is tested.
        """
        x = lo + u * (hi - lo)
        br = IllinoisBracket(lo, hi, dlo, dhi) if dlo < 0.0 < dhi else None
        for _ in range(_MAX_ITER):
            T, Q, V = flight.at(np.array([x]))
            g, d = c.sample(T, Q, V)
            if g[0] <= 0.0:
                return self._refine(c, flight, lo, x, glo, g[0], 0.5 * (lo + x),
                                    (g[0] - glo) / (x - lo))
            if br is None or d[0] == 0.0 or br.width <= 4 * _EPS * (abs(flight.t) + hi):
                return math.inf
            br.update(x, d[0])
            x = br.secant()
        return math.inf

    # ---------------------------------------------------------------------- reset
    def _reset(self, i, t, q, v_minus, acc):
        """The law of constraint `i` at (t, q, v₋): (the Impact, ḟ₊, the gap's floor).

        Hands the flight over to the engine where the engine would do more than apply the
        law: a slow (grazing) approach, another surface touched, an output that rests on the
        surface or still approaches it, an impact that ends an accumulating sequence (its
        Zeno monitor, as the engine's, or a hop below the gap's round-off).
        """
        c = self.cons[i]
        try:
            grad = c.gradient_value(t, q)
            frame = ContactFrame.from_cholesky(self.A, self.L, grad, c.tangent_value(t, q))
        except ValueError as err:  # located as the engine's frame_of
            raise ValueError(f"constraint {i} ({c.name!r}) at t={t:.17g}: {err}") from None
        w = c.surface_velocity(t, q)
        acc_n = float(grad @ acc)
        fdot = frame.normal_speed(v_minus - w)
        scale = speed_scale(frame, v_minus - w, w, acc_n, self.time_scale)
        if -fdot <= _GRAZE_SPEED * scale:
            raise _Handover
        for j, other in enumerate(self.cons):
            if j != i and abs(other.gap_value(t, q)) <= self._floor(other, t, q):
                raise _Handover
        result = c.law.resolve(frame, v_minus - w)
        v_plus = result.v_plus + w
        sep = frame.normal_speed(result.v_plus)
        # a slow separation (the scale after the impact is at most about the one before: the
        # laws dissipate, |v_rel| does not grow): the engine's tests, with A⁻¹F at v₊
        slow = sep <= 2.0 * max(_GRAZE_SPEED, self.opt.contact_vtol) * scale
        if slow:
            acc_n = float(grad @ self.system.acceleration(t, q, v_plus))
            if sep <= self.opt.contact_vtol * speed_scale(frame, result.v_plus, w, acc_n,
                                                          self.time_scale):
                raise _Handover  # resting (a plastic impact) or captured: the engine's mode
        floor = gap_floor(0.0, grad, w, t, q)  # f = 0 at the located impact, to round-off
        monitor = self.zeno[i]
        hop_below_floor = False
        if slow:  # is the hop below the gap's round-off?
            a_n = acc_n + c.gamma_value(t, q, v_plus, self.time_scale)
            hop_below_floor = a_n < 0.0 and sep * sep <= 2.0 * -a_n * floor
        if monitor.peek(t, sep, floor / -fdot) is not None or hop_below_floor:
            raise _Handover  # the engine decides (and feeds its monitor this impact)
        monitor.update(t, sep, floor / -fdot)
        impulse, normal, tangent = frame.impulse_components(v_plus - v_minus)
        return (Impact(t, q, v_minus, v_plus, i, c.name, ImpactKind.IMPACT, impulse, normal,
                       tangent, result.regime), sep, floor)


def _concatenated(arrays: list[dict[str, np.ndarray]], prefix: str, dim: int
                  ) -> PiecewiseChebyshev:
    """One PiecewiseChebyshev of consecutive pieces given as ``to_arrays`` dicts."""
    if not arrays:
        return PiecewiseChebyshev(dim)
    m = max(d[f"{prefix}_c"].shape[1] for d in arrays)
    C = np.concatenate([np.pad(d[f"{prefix}_c"], ((0, 0), (0, m - d[f"{prefix}_c"].shape[1]),
                                                  (0, 0))) for d in arrays])
    a, b, end = (np.concatenate([d[f"{prefix}_{k}"] for d in arrays])
                 for k in ("a", "b", "end"))
    return PiecewiseChebyshev.from_arrays(a, b, end, C)


class _EngineLeg(Run):
    """The engine for a stretch of an exact run: it hands back after a plain impact.

    A plain impact: the only record of its transition, of kind IMPACT, in free flight with
    no contact open, after a flight of at least `h` since the previous transition (so not
    inside an accumulating sequence). The run then stops with the message :data:`_BACK`.
    """

    def __init__(self, system, flow, options, max_impacts, h, zeno, dense, after=0,
                 first_step=None):
        super().__init__(system, flow, options, max_impacts, dense=dense)
        self.zeno = zeno  # the accumulating sequence goes on in the engine
        self.h = h
        #: impacts to make before handing back
        self.after = after
        #: the first phase's first step (None: the solver's own choice)
        self.first_step = first_step
        self.t_prev: float | None = None

    def _phase(self, t, y, t1, first_step):
        if self.t_prev is None:
            self.t_prev = t
            if first_step is None:
                first_step = self.first_step
        before = len(self.impacts)
        out = super()._phase(t, y, t1, first_step)
        new = self.impacts[before:]
        t_now = self.rec_t[-1]
        if (len(new) == 1 and new[0].kind is ImpactKind.IMPACT and new[0].t == t_now
                and not self.mode and not self.open and t_now - self.t_prev >= self.h
                and len(self.impacts) >= self.after):
            raise _EngineStop(Status.EVENT, _BACK)
        self.t_prev = t_now
        return out
