"""Many trajectories of one system at once: :func:`simulate_ensemble`.

For a closed-form flow (:class:`ParabolicFlow`: constant A, constant force) and vectorized
constraints the members advance together, one impact per member per round, in numpy:

* **the next impact** of each member is the first root of its gap along the exact parabola,
  g(τ) = f(t + τ, q + vτ + aτ²/2). g and ġ = ḟ are sampled on a time grid of spacing
  h = min(``flow.max_step``, ``system.period``/16), preceded after every impact by a geometric
  head of 8 samples from where the surface just hit has separated to 1000× round-off
  (1000 · 64ε(1 + |q|)/ḟ₊) up to h, so that a short flight is not missed. A root is bracketed
  by a sign change g > 0 → g ≤ 0 between samples, or found at an interior minimum of the cubic
  Hermite interpolant of (g, ġ) that dips below half its end values (two crossings between
  samples), located by Newton steps on ġ = 0 and tested on the true gap. The windows are
  sampled in blocks of ≤ 32k samples (numpy's temporaries then stay in cache). All brackets
  of a round are refined together (:meth:`_Vectorized._refine`): steps to the root of the
  quadratic model g + ġδ + cδ²/2 (Newton with the curvature, which also lands a near-tangent
  landing in a step or two), safeguarded by the Illinois rule
  (:class:`~hybrid._bracket.IllinoisBrackets`), to a few ulp of the impact time, or to the
  gap's noise where the steps stall there (slow landings: their end is known only to the
  gap's round-off over the landing speed);
* **the reset** is the constraint's law applied to v − w: for :class:`Newton`, vectorized in
  the metric of A, v⁺ = v − (1 + e) (∇f·(v − w)) / (∇fᵀA⁻¹∇f) A⁻¹∇f; any other law member by
  member;
* a member whose surface does not separate after an impact (its normal speed is at round-off:
  chattering has accumulated, or a plastic impact left it on the surface) stops with
  ``Status.ZENO``; the ensemble has no contact mode (as :func:`simulate` with
  ``ContactHandling.STOP``).

Any other flow or system (numeric flows, a callable mass, constraints that are not vectorized)
runs member by member through :func:`simulate`, optionally in processes (:func:`sweep`).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ._bracket import IllinoisBrackets
from ._engine import ContactHandling, EngineOptions, simulate
from ._engine._zeno import RATE_TOLERANCE, accumulates
from ._errors import StartError
from ._exact import hermite_root, interval_events
from ._flow import Flow, NumericFlow, ParabolicFlow, check_constant_acceleration
from ._laws import Newton
from ._system import MechanicalSystem
from ._trajectory import Status
from ._validate import check_int, check_span

__all__ = ["Ensemble", "simulate_ensemble"]

#: samples per period of a forced system, and per window of the flight grid
_PER_PERIOD = 16
_WINDOW = 24
#: samples of the geometric head after an impact
_HEAD = 8
_EPS = np.finfo(float).eps
_TINY = np.finfo(float).tiny
_MAX_ITER = 200
#: refinement steps by the quadratic model before every other one is an Illinois step
_MODEL_STEPS = 8
#: samples per block of a window scan
_BLOCK = 32768
#: impacts from which the ensembles of one set of callables compile their kernel: those made
#: in numpy in this process and those the next ensemble may make (members × max_impacts).
#: Compiling takes about 6 s, once per process and set of callables, as long as numpy takes
#: for ~2·10⁶ impacts; the kernel then makes them about 2× faster per core, on every core
COMPILE_AFTER = 1_000_000
#: impacts made in numpy in this process, by the constraint's callables (hybrid._compiled)
_MADE: dict = {}
#: the callables whose kernel raised in this process (numpy alone from then on)
_BROKEN: set = set()


@dataclass(frozen=True)
class Ensemble:
    """The impacts of M trajectories of one system, NaN-padded to K = `max_impacts` columns.

    Attributes
    ----------
    t : ndarray, shape (M, K)
        Impact times (NaN after the member's last impact).
    q : ndarray, shape (M, K, n)
        Configurations at the impacts.
    v_minus, v_plus : ndarray, shape (M, K, n)
        Generalized velocities before and after each impact.
    constraint : ndarray of int, shape (M, K)
        Index of the constraint hit (−1 after the last impact).
    count : ndarray of int, shape (M,)
        Number of impacts of each member.
    status : ndarray of Status, shape (M,)
        How each member ended: MAX_IMPACTS, COMPLETED (end of `t_span`), ZENO (vectorized
        path: the surface did not separate after an impact), FAILED (vectorized path: the reset
        gave a non-finite velocity, e.g. a zero gradient), or what :func:`simulate` returned.
    """

    t: np.ndarray
    q: np.ndarray
    v_minus: np.ndarray
    v_plus: np.ndarray
    constraint: np.ndarray
    count: np.ndarray
    status: np.ndarray

    def __post_init__(self):
        for name in ("t", "q", "v_minus", "v_plus", "constraint", "count", "status"):
            getattr(self, name).setflags(write=False)

    def __len__(self) -> int:
        return self.t.shape[0]


def simulate_ensemble(system, q0, v0, t_span, *, max_impacts, flow: Flow | None = None,
                      method="DOP853", rtol=1e-10, atol=1e-12,
                      options: EngineOptions | None = None, workers: int = 1) -> Ensemble:
    """Simulate M trajectories of `system` from the rows of `q0`, `v0`, up to `max_impacts` each.

    Parameters
    ----------
    system : MechanicalSystem
    q0, v0 : array_like, shape (M, n)
        Initial configurations (admissible: every gap ≥ 0) and velocities, one row per member.
    t_span : (float, float)
        Start and end times, common to all members.
    max_impacts : int
        Impacts per member, ≥ 1 (the number K of columns of the result).
    flow : Flow, optional
        The flow between impacts. ``ParabolicFlow`` with a constant mass matrix and vectorized
        constraints takes the vectorized path (module docstring); it needs a sampling step:
        ``ParabolicFlow(max_step=...)`` or a system with a `period`. Anything else (default
        ``NumericFlow(method, rtol, atol)``) runs :func:`simulate` member by member.
    method, rtol, atol :
        As in :func:`simulate`, for the default flow.
    options : EngineOptions, optional
        Default ``EngineOptions(contact=ContactHandling.STOP)``: chattering ends a member with
        ``Status.ZENO`` at the impact where :func:`simulate` with these options stops (the
        same Zeno test on every path: ``zeno_impacts``, ``zeno_speed_ratio``); the vectorized
        path takes its `contact_vtol` and `grazing_rtol` for a start on a surface, which is
        not an impact unless the member approaches it faster (as in :func:`simulate`); the
        member-by-member path, every option of :func:`simulate`.
    workers : int
        Processes for the member-by-member path (> 1: through :func:`sweep`, the system must
        pickle); the vectorized path runs in this process.

    Returns
    -------
    Ensemble
        The impacts, NaN-padded, with ``count`` and ``status`` per member.

    Raises
    ------
    ValueError
        Bad input: `q0`, `v0` not finite arrays of the same shape (M, n), a start violating a
        constraint, `max_impacts` not an int ≥ 1, a reversed `t_span`; on the vectorized
        path, a force that is not constant (ParabolicFlow's condition) or no sampling step.
    """
    if not isinstance(system, MechanicalSystem):
        raise ValueError(f"`system` must be a hybrid.MechanicalSystem; "
                         f"got {type(system).__name__}.")
    t0, t1 = check_span(t_span)
    K = check_int(max_impacts, "max_impacts", 1)
    workers = check_int(workers, "workers", 1)
    Q0, V0 = _states(system, q0, v0)
    if flow is None:
        flow = NumericFlow(method=method, rtol=rtol, atol=atol)
    elif not isinstance(flow, Flow):
        raise ValueError(f"`flow` must be a hybrid Flow; got {type(flow).__name__}.")
    if options is None:
        options = EngineOptions(contact=ContactHandling.STOP)
    if isinstance(flow, ParabolicFlow) and _vectorizable(system):
        return _Vectorized(system, flow, t0, t1, K, options).run(Q0, V0)
    return _member_by_member(system, Q0, V0, (t0, t1), K, flow, options, workers)


def _states(system, q0, v0) -> tuple[np.ndarray, np.ndarray]:
    """`q0`, `v0` as float arrays of shape (M, n), validated."""
    out = []
    for name, x in (("q0", q0), ("v0", v0)):
        try:
            arr = np.array(x, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"`{name}` must be an array of shape (M, n) of real numbers; "
                             f"got {x!r}.") from None
        if arr.ndim != 2 or arr.shape[0] < 1 or arr.shape[1] < 1:
            raise ValueError(f"`{name}` must have shape (M, n) (one row per member); "
                             f"got shape {arr.shape}.")
        if system.dim is not None and arr.shape[1] != system.dim:
            raise ValueError(f"`{name}` must have shape (M, {system.dim}) for this system; "
                             f"got shape {arr.shape}.")
        bad = ~np.all(np.isfinite(arr), axis=1)
        if bad.any():
            raise ValueError(f"`{name}` must be finite; row {int(np.argmax(bad))} is "
                             f"{arr[int(np.argmax(bad))]!r}.")
        out.append(arr)
    if out[0].shape != out[1].shape:
        raise ValueError(f"`q0` and `v0` must have the same shape (M, n); got {out[0].shape} "
                         f"and {out[1].shape}.")
    return out[0], out[1]


def _vectorizable(system: MechanicalSystem) -> bool:
    """A constant mass matrix and constraints whose callables take arrays."""
    return (system.dim is not None and len(system.constraints) > 0
            and all(c.vectorized for c in system.constraints))


# -- member by member --------------------------------------------------------------------------

def _run_member(state, system, t_span, max_impacts, flow, options):
    """One member through :func:`simulate`: (t, q, v_minus, v_plus, constraint, status)."""
    q0, v0 = state
    traj = simulate(system, q0, v0, t_span, max_impacts=max_impacts, flow=flow, options=options)
    imp = traj.impacts
    n = q0.shape[0]
    return (np.array([i.t for i in imp]), np.array([i.q for i in imp]).reshape(-1, n),
            np.array([i.v_minus for i in imp]).reshape(-1, n),
            np.array([i.v_plus for i in imp]).reshape(-1, n),
            np.array([i.constraint for i in imp], dtype=int), traj.status)


def _member_by_member(system, Q0, V0, t_span, K, flow, options, workers) -> Ensemble:
    from ._sweep import sweep

    for i in range(Q0.shape[0]):  # every start checked before any work is done
        system.validate_state(t_span[0], Q0[i], V0[i])
    fn = functools.partial(_run_member, system=system, t_span=t_span, max_impacts=K, flow=flow,
                           options=options)
    results = sweep(fn, list(zip(Q0, V0)), workers=workers, progress=workers > 1)
    rec = _Record(Q0.shape[0], K, Q0.shape[1])
    for i, (t, q, vm, vp, con, status) in enumerate(results):
        k = t.shape[0]
        rec.t[i, :k], rec.q[i, :k], rec.vm[i, :k], rec.vp[i, :k] = t, q, vm, vp
        rec.con[i, :k], rec.count[i], rec.status[i] = con, k, status
    return rec.result()


class _Record:
    """The NaN-padded arrays of an :class:`Ensemble` being filled."""

    def __init__(self, M, K, n):
        self.t = np.full((M, K), np.nan)
        self.q, self.vm, self.vp = (np.full((M, K, n), np.nan) for _ in range(3))
        self.con = np.full((M, K), -1, dtype=int)
        self.count = np.zeros(M, dtype=int)
        self.status = np.full(M, Status.MAX_IMPACTS, dtype=object)

    def truncate(self, m, k):
        """Keep the first `k` impacts of member `m`."""
        self.t[m, k:] = np.nan
        self.q[m, k:] = self.vm[m, k:] = self.vp[m, k:] = np.nan
        self.con[m, k:] = -1
        self.count[m] = min(self.count[m], k)

    def result(self) -> Ensemble:
        return Ensemble(self.t, self.q, self.vm, self.vp, self.con, self.count, self.status)


class _ZenoMonitors:
    """:class:`~hybrid._engine._zeno.ZenoMonitor` of M members as arrays (the same rule).

    Each member's last impact time, last interval, run of shrinking intervals, the
    separation speed at the run's start and the run's last `impacts` ratios (a ring).
    """

    def __init__(self, M, impacts, speed_ratio):
        self.impacts, self.speed_ratio = impacts, speed_ratio
        self.last_t = np.full(M, np.nan)
        self.last_dt = np.full(M, np.nan)
        self.run = np.zeros(M, dtype=int)
        self.run_speed = np.zeros(M)
        self.ratio = np.zeros(M)
        self.ratios = np.zeros((M, impacts))

    def update(self, rows, t, speed, resolution):
        """Record an impact of each member `rows`; the accumulation time of the candidates.

        Returns an array (m,): t∞ = t_k + Δt_k ρ/(1 − ρ) where the member's sequence is a
        candidate, NaN elsewhere.
        """
        first = np.isnan(self.last_t[rows])
        dt = t - self.last_t[rows]
        prev = self.last_dt[rows]
        shrink = ~first & ~np.isnan(prev) & (dt < prev + 2.0 * resolution)
        run = np.where(shrink, self.run[rows] + 1, 0)
        self.run_speed[rows] = np.where(shrink, self.run_speed[rows], speed)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(~np.isnan(prev) & (prev != 0), dt / prev, 0.0)
        ring = self.ratios[rows]
        ring[~shrink] = np.nan
        pos = np.flatnonzero(shrink)
        ring[pos, (run[pos] - 1) % self.impacts] = ratio[pos]
        self.ratios[rows] = ring
        self.run[rows] = run
        self.ratio[rows] = np.where(first, self.ratio[rows], ratio)
        self.last_dt[rows] = np.where(first, prev, dt)
        self.last_t[rows] = t
        full = run >= self.impacts
        with np.errstate(invalid="ignore"):
            mean = np.where(full, np.mean(ring, axis=1), np.nan)
            spread = np.max(np.abs(ring - mean[:, None]), axis=1)
            cand = (full & (speed <= self.speed_ratio * self.run_speed[rows])
                    & (0.0 < mean) & (mean < 1.0) & (spread <= RATE_TOLERANCE * (1.0 - mean)))
            r = self.ratio[rows]
            t_acc = np.where(cand & (0.0 < r) & (r < 1.0),
                             t + self.last_dt[rows] * r / (1.0 - r), t)
        return np.where(cand, t_acc, np.nan)


# -- the vectorized path -----------------------------------------------------------------------

class _Flights:
    """The parabolas of m members from their last impacts: start times t (m,), q, v, a (m, n).

    The members of a round are gathered once into these compact arrays (rows of the active
    members only), and every later selection takes rows of them.
    """

    __slots__ = ("t", "q", "v", "a")

    def __init__(self, t, q, v, a):
        self.t, self.q, self.v, self.a = t, q, v, a

    def take(self, idx) -> _Flights:
        """The flights `idx` (an index array or a slice)."""
        return _Flights(self.t[idx], self.q[idx], self.v[idx], self.a[idx])

    def at(self, tau):
        """Times, configurations and velocities at flight times `tau`, shape (m,) or (m, S).

        Returns T of the shape of `tau`, Q and V of that shape + (n,): t + τ,
        q + vτ + aτ²/2, v + aτ.
        """
        if tau.ndim == 1:
            t, q, v, a, tt = self.t, self.q, self.v, self.a, tau[:, None]
        else:
            t, q, v, a = self.t[:, None], self.q[:, None], self.v[:, None], self.a[:, None]
            tt = tau[..., None]
        return t + tau, q + (v + 0.5 * a * tt) * tt, v + a * tt


class _Brackets(NamedTuple):
    """Brackets [lo, hi] of first roots, g(lo) > 0 ≥ g(hi), with ġ at both ends (shape (k,)).

    `rows` says whose flights they are; `guess` is where to start the search (NaN: none).
    """

    rows: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    flo: np.ndarray
    fhi: np.ndarray
    dlo: np.ndarray
    dhi: np.ndarray
    guess: np.ndarray

    @staticmethod
    def concat(parts: list[_Brackets]) -> _Brackets:
        if len(parts) == 1:
            return parts[0]
        if not parts:
            return _Brackets(np.empty(0, dtype=int), *(np.empty(0) for _ in range(7)))
        return _Brackets(*(np.concatenate(x) for x in zip(*parts)))

    def take(self, sel) -> _Brackets:
        return _Brackets(*(x[sel] for x in self))


class _Vectorized:
    """The members advancing together on exact parabolas (see the module docstring)."""

    def __init__(self, system: MechanicalSystem, flow: ParabolicFlow, t0, t1, K,
                 options: EngineOptions):
        steps = [flow.max_step] + ([system.period / _PER_PERIOD] if system.period else [])
        self.h = min(steps)
        if not math.isfinite(self.h):
            raise ValueError("simulate_ensemble with ParabolicFlow samples each flight on a "
                             "time grid: give `flow=ParabolicFlow(max_step=...)` (the time "
                             "scale of the constraints) or a system with a `period`.")
        self.system, self.flow, self.t0, self.t1, self.K = system, flow, t0, t1, K
        self.opt = options  # the Zeno test, and the tolerances of a start on a surface
        self.cons = system.constraints
        self.A = np.asarray(system.mass, dtype=float)  # constant
        self.Ainv = np.linalg.inv(self.A)
        #: the callables' key of the compiled kernel's bookkeeping (None: no kernel possible)
        self.key: tuple | None = None
        #: the kernel raised (e.g. a callable that numba does not type for its windows)
        self.broken = False

    def _both(self, c, fl: _Flights, tau):
        """The gap and its rate ġ = ḟ along the flights `fl` at times `tau`, (m,) or (m, S)."""
        T, Q, V = fl.at(tau)
        n = Q.shape[-1]
        f, fdot = self.cons[c].sample(T.ravel(), Q.reshape(-1, n), V.reshape(-1, n))
        return f.reshape(tau.shape), fdot.reshape(tau.shape)

    def run(self, Q0, V0) -> Ensemble:
        M, n = Q0.shape
        self._check_starts(Q0, V0)
        self.t = np.full(M, self.t0)
        self.q, self.v = Q0.copy(), V0.copy()
        self.a = np.array([self.system.acceleration(self.t0, q, v) for q, v in zip(Q0, V0)])
        self.last = np.full(M, -1)
        self.sep = np.full(M, np.inf)  # ḟ₊ of the constraint just hit
        rec = _Record(M, self.K, n)
        self.monitors = _ZenoMonitors(M, self.opt.zeno_impacts, self.opt.zeno_speed_ratio)
        kernel = None
        active = np.arange(M)
        while active.size:
            before = rec.count.copy()
            active = self._round(active, rec)
            if kernel is None and active.size:
                kernel = self._kernel(Q0)
            if kernel and active.size and not self.broken:
                active = self._compiled_round(kernel, active, rec)
            active = self._zeno(active, before, rec)
        if kernel:  # the one constraint: every impact the kernel recorded is on it
            rec.con[~np.isnan(rec.t)] = 0
        elif self.key is not None:
            _MADE[self.key] = _MADE.get(self.key, 0) + int(rec.count.sum())
        self._check_constant_force()
        return rec.result()

    def _round(self, active, rec: _Record):
        """The next impact of each member of `active` (or its end): the members to go on."""
        fl = _Flights(self.t[active], self.q[active], self.v[active], self.a[active])
        tau, con, ended = self._next_impacts(fl, self.last[active], self.sep[active])
        rec.status[active[ended == 1]] = Status.COMPLETED
        rec.status[active[ended == 2]] = Status.ZENO
        hit = np.flatnonzero(ended == 0)
        rows, tau, con = active[hit], tau[hit], con[hit]
        T, Q, Vm = fl.take(hit).at(tau)
        Vp, sp = self._reset(con, T, Q, Vm)
        bad = ~np.all(np.isfinite(Vp), axis=1)  # e.g. a zero gradient at the impact
        if bad.any():
            rec.status[rows[bad]] = Status.FAILED
            rows, T, Q, Vm, Vp, con, sp = (x[~bad] for x in (rows, T, Q, Vm, Vp, con, sp))
        k = rec.count[rows]
        rec.t[rows, k], rec.q[rows, k], rec.vm[rows, k], rec.vp[rows, k] = T, Q, Vm, Vp
        rec.con[rows, k] = con
        rec.count[rows] += 1
        self.t[rows], self.q[rows], self.v[rows], self.last[rows] = T, Q, Vp, con
        self.sep[rows] = sp
        return rows[rec.count[rows] < self.K]

    def _zeno(self, active, before, rec: _Record):
        """Feed the members' Zeno monitors the impacts made since `before` (counts, (M,)).

        The engine's test, impact by impact (:class:`~hybrid._engine._zeno.ZenoMonitor` and
        :func:`~hybrid._engine._zeno.accumulates`): a member whose impacts accumulate ends
        ``Status.ZENO`` at the impact where :func:`~hybrid.simulate` with
        ``ContactHandling.STOP`` stops, whichever path (numpy or the kernel) made them; its
        later records are dropped. Returns the members of `active` that go on.
        """
        ended = np.zeros(rec.count.size, dtype=bool)
        for k in range(int(before.min(initial=0)), int(rec.count.max(initial=0))):
            rows = np.flatnonzero((before <= k) & (k < rec.count) & ~ended)
            if not rows.size:
                continue
            T, Q, Vm, Vp = rec.t[rows, k], rec.q[rows, k], rec.vm[rows, k], rec.vp[rows, k]
            con = rec.con[rows, k]
            con = np.where(con < 0, 0, con)  # the kernel's records name no constraint (one)
            for c in np.unique(con):
                sel = con == c
                r = rows[sel]
                fm, fp, floor = self._normal_speeds(c, T[sel], Q[sel], Vm[sel], Vp[sel])
                t_acc = self.monitors.update(r, T[sel], fp, floor / np.maximum(-fm, _TINY))
                for j in np.flatnonzero(np.isfinite(t_acc)):
                    m = r[j]
                    end = t_acc[j] + self.monitors.last_dt[m]
                    time_scale = (self.system.period / (2 * np.pi) if self.system.period
                                  else 1.0)
                    if accumulates(self.system, int(c), float(T[sel][j]), Q[sel][j],
                                   Vp[sel][j], end, time_scale):
                        ended[m] = True
                        rec.status[m] = Status.ZENO
                        rec.truncate(m, k + 1)
        return active[~ended[active]]

    def _geometry(self, c, T, Q):
        """∇f and w of constraint c at the members' (T, Q), shapes (n, m)."""
        cst = self.cons[c]
        n = Q.shape[1]
        G = np.broadcast_to(np.asarray(cst.gradient(T, Q.T), dtype=float), (n, T.size))
        W = (np.zeros_like(G) if cst.velocity is None
             else np.broadcast_to(np.asarray(cst.velocity(T, Q.T), dtype=float), (n, T.size)))
        return G, W

    def _floors(self, c, T, Q, f=0.0, geometry=None):
        """The gap's round-off floor (:func:`~hybrid._system.gap_floor`) of each member, (m,).

        `geometry`: (∇f, w) at (T, Q) when already evaluated (:meth:`_geometry`).
        """
        G, W = self._geometry(c, T, Q) if geometry is None else geometry
        return 64 * _EPS * (np.abs(f) + np.linalg.norm(G, axis=0) * (
            1.0 + np.linalg.norm(Q, axis=1) + np.abs(T) * np.linalg.norm(W, axis=0)))

    def _normal_speeds(self, c, T, Q, Vm, Vp):
        """ḟ₋, ḟ₊ and the gap's round-off floor of constraint c at impacts, shapes (m,)."""
        G, W = self._geometry(c, T, Q)
        fm = np.sum(G * (Vm.T - W), axis=0)
        fp = np.sum(G * (Vp.T - W), axis=0)
        return fm, fp, self._floors(c, T, Q, geometry=(G, W))

    # -- the compiled kernel (hybrid._compiled_ensemble) -------------------------------------

    def _kernel(self, Q0):
        """The compiled callables for :mod:`hybrid._compiled_ensemble`, or False.

        Used for one constraint with a Newton law whose callables compile, when the flow
        allows it (``ParabolicFlow(compiled=True)``, numba installed) and the kernel is
        compiled in this process already, or the impacts made in numpy with these callables
        and those this ensemble may make reach `COMPILE_AFTER` (compiling takes seconds:
        fewer run faster in numpy).
        """
        from . import _compiled

        if not (self.flow.compiled and _compiled.available() and len(self.cons) == 1
                and type(self.cons[0].law) is Newton):
            return False
        from . import _compiled_ensemble

        self.key = _compiled._functions(self.cons[0])
        made = _MADE.get(self.key, 0) + Q0.shape[0] * self.K
        if self.key in _BROKEN or not (made >= COMPILE_AFTER
                                       or _compiled_ensemble.is_warm(self.cons[0])):
            return False
        cc = _compiled_ensemble.compile_vectorized(self.cons[0], self.t0, Q0)
        return False if cc is None else cc

    def _compiled_round(self, cc, active, rec: _Record):
        """The plain impacts of `active` in the kernel: the members handed back to numpy."""
        from . import _compiled_ensemble as kernel

        law = self.cons[0].law
        assert isinstance(law, Newton)  # (_kernel's condition)
        try:
            ended = kernel.members(cc, active, (self.t, self.q, self.v, self.a, self.sep,
                                                rec.count),
                                   (self.Ainv, float(law.e), self.h, self.t1, self.K),
                                   (rec.t, rec.q, rec.vm, rec.vp))
        except Exception as err:  # numba's typing of the kernel, or an error raised in it
            # each member's state is written back whole at its end: numpy goes on from there
            from numba.core.errors import NumbaError

            self.broken = True
            if isinstance(err, NumbaError):  # not compilable: numpy for these callables
                _BROKEN.add(self.key)
            return active[rec.count[active] < self.K]
        rec.status[active[ended == kernel.COMPLETED]] = Status.COMPLETED
        rec.status[active[ended == kernel.ZENO]] = Status.ZENO
        return active[ended == kernel.HANDED]

    def _check_starts(self, Q0, V0):
        """Admissible starts: the full checks on the first member, the gaps on all of them."""
        self.system.validate_state(self.t0, Q0[0], V0[0])
        for i, c in enumerate(self.cons):
            c.law.check_dimension(Q0.shape[1])
            T0 = np.full(Q0.shape[0], self.t0)
            f = c.sample(T0, Q0)
            bad = f < -self._floors(i, T0, Q0, f)  # simulate's test: the gap's round-off floor
            if bad.any():
                j = int(np.argmax(bad))
                raise StartError(f"`q0[{j}]` violates constraint {i} ({c.name!r}): gap = "
                                 f"{f[j]:.6g} < 0 at t={self.t0:.17g}; start on the admissible "
                                 "side (gap >= 0).")

    def _check_constant_force(self):
        """ParabolicFlow's condition, A⁻¹F unchanged, at the last state of every member.

        Elementwise |A⁻¹F − a| ≤ 1e-12 (|a| + max |a|) (``np.allclose`` of each member).
        """
        acc = np.array([self.system.acceleration(t, q, v)
                        for t, q, v in zip(self.t, self.q, self.v)]).reshape(self.a.shape)
        scale = np.abs(self.a)
        ok = np.abs(acc - self.a) <= 1e-12 * (scale + scale.max(axis=1, keepdims=True))
        bad = ~np.all(ok, axis=1)
        if bad.any():
            i = int(np.argmax(bad))
            check_constant_acceleration(self.a[i], acc[i], self.t0, float(self.t[i]))

    # -- the next impact -----------------------------------------------------------------

    def _next_impacts(self, fl: _Flights, last, sep):
        """Flight time, constraint and ending (0: impact, 1: end of span, 2: Zeno) of `fl`.

        The windows are scanned for brackets of first roots (:meth:`_scan`) until every
        flight has one, stops (Zeno) or reaches the end of the span; then all brackets of
        a constraint are refined together (:meth:`_refine`), and the earliest root wins.
        """
        m = fl.t.size
        tau = np.full(m, np.inf)
        con = np.full(m, -1)
        zeno = np.zeros(m, dtype=bool)
        self._immediate(fl, last, tau, con)
        pending = np.flatnonzero(con < 0)
        noise = self._noise(fl.q[pending])
        # the first sample: where the surface just hit has separated 1000× above round-off
        with np.errstate(divide="ignore"):
            first = 1e3 * noise / sep[pending]
        soon = first < self.h
        zeno[pending[~soon]] = True
        pending, first, noise = pending[soon], first[soon], noise[soon]
        # a geometric head from there to h (ratio ≤ 1e9^(1/8) ≈ 13), so that a short flight is
        # not missed
        first = np.maximum(first, 1e-9 * self.h)
        taus = np.empty((pending.size, _HEAD + _WINDOW))
        taus[:, 0] = first
        taus[:, 1:_HEAD] = (self.h / first)[:, None] ** (1 / _HEAD)
        np.cumprod(taus[:, :_HEAD], axis=1, out=taus[:, :_HEAD])
        taus[:, _HEAD:] = self.h * np.arange(1, _WINDOW + 1)
        found: list[list[_Brackets]] = [[] for _ in self.cons]
        flp = fl.take(pending)
        start = 0
        while pending.size:
            stop = np.zeros(pending.size, dtype=bool)
            for c in range(len(self.cons)):
                br, low = self._scan(c, flp, taus, noise if start == 0 else None)
                if low is not None:  # the first sample must be above round-off
                    zeno[pending[low]] = True
                stop[br.rows] = True
                found[c].append(br._replace(rows=pending[br.rows]))
            keep = np.flatnonzero(~stop & ~zeno[pending] & (taus[:, -1] < self.t1 - flp.t))
            pending, flp = pending[keep], flp.take(keep)
            start += _WINDOW
            taus = np.broadcast_to(self.h * np.arange(start, start + _WINDOW + 1),
                                   (pending.size, _WINDOW + 1))
        for c, parts in enumerate(found):
            br = _Brackets.concat(parts)
            br = br.take(~zeno[br.rows])
            if br.rows.size:
                root = self._refine(c, fl.take(br.rows), br)
                better = root < tau[br.rows]
                tau[br.rows[better]], con[br.rows[better]] = root[better], c
        return tau, con, np.where(zeno, 2, np.where(fl.t + tau <= self.t1, 0, 1))

    @staticmethod
    def _noise(q):
        """Round-off level of the gaps at `q` (m, n), shape (m,): 64 ε (1 + max |qᵢ|)."""
        return 64 * _EPS * (1.0 + np.abs(q).max(axis=1))

    def _immediate(self, fl: _Flights, last, tau, con):
        """Impacts at τ = 0: on a surface (f ≈ 0) approaching it, other than the one just hit.

        Simultaneous impacts are so resolved one after the other, in constraint order. At the
        start (`last` < 0) only an approach faster than :meth:`_start_tolerance` is one.
        """
        for c in range(len(self.cons) - 1, -1, -1):
            sel = np.flatnonzero(last != c)
            if not sel.size:
                continue
            q, v = fl.q[sel], fl.v[sel]
            f, fdot = self.cons[c].sample(fl.t[sel], q, v)
            scale = 1.0 + np.abs(q).max(axis=1) + np.abs(v).max(axis=1)
            now = (f <= self._noise(q)) & (fdot < -64 * _EPS * scale)
            start = np.flatnonzero(now & (last[sel] < 0))
            if start.size:
                now[start] = fdot[start] < -self._start_tolerance(c, fl.take(sel[start]))
            tau[sel[now]], con[sel[now]] = 0.0, c

    def _start_tolerance(self, c, fl: _Flights) -> np.ndarray:
        """The normal speeds (m,) below which a start on surface `c` is not an impact.

        As the engine's start (``Run._start_transition``): resting, |ḟ| ≤ contact_vtol ·
        (|N| (|v − w| + |w|) + |∇f·a| T), or grazing, |ḟ| ≤ grazing_rtol · |N| |v − w|
        (norms in the metric of A, N = A⁻¹∇f, T = period/2π or 1).
        """
        cst, n = self.cons[c], fl.q.shape[1]
        G = np.broadcast_to(cst._vectorized_call("gradient", fl.t, fl.q), (n, fl.t.size))
        W = (np.zeros_like(G) if cst.velocity is None
             else np.broadcast_to(cst._vectorized_call("velocity", fl.t, fl.q), (n, fl.t.size)))
        vrel = fl.v.T - W
        norm = np.sqrt(np.sum(G * (self.Ainv @ G), axis=0))
        speed = np.sqrt(np.sum(vrel * (self.A @ vrel), axis=0))
        surface = np.sqrt(np.sum(W * (self.A @ W), axis=0))
        period = self.system.period
        T = period / (2 * np.pi) if period is not None else 1.0
        pull = np.abs(np.sum(G * fl.a.T, axis=0)) * T
        return np.maximum(self.opt.contact_vtol * (norm * (speed + surface) + pull),
                          self.opt.grazing_rtol * norm * speed)

    def _scan(self, c, fl: _Flights, taus, noise=None):
        """Brackets of the first roots of the gap of `c` on the windows `taus` (m, S).

        The windows are sampled in blocks of at most `_BLOCK` samples (numpy's temporaries
        then stay in cache: a 2000 × 33 window costs 1.45× more per sample in one piece).
        With `noise` (the first window), also whether the first sample is at round-off.
        Returns the brackets (rows: indices into `fl`) and that test (or None).
        """
        m, S = taus.shape
        step = max(1, _BLOCK // S)
        parts = []
        low = None if noise is None else np.zeros(m, dtype=bool)
        for s in range(0, m, step):
            sl = slice(s, s + step)
            sub, ts = fl.take(sl), taus[sl]
            G, D = self._both(c, sub, ts)
            if low is not None:
                low[sl] = G[:, 0] <= noise[sl]
            br = self._first_events(c, sub, ts, G, D)
            parts.append(br._replace(rows=br.rows + s) if s else br)
        return _Brackets.concat(parts), low

    def _first_events(self, c, fl: _Flights, taus, G, D) -> _Brackets:
        """The bracket of the first root of the gap of `c` on each sampled window, if any.

        An interval between samples holds the first root when g changes sign there
        (g > 0 → g ≤ 0), or when the cubic Hermite interpolant of (g, ġ) at its ends has an
        interior minimum below half the smaller end value (:func:`interval_events`): that
        minimum is tested on the true gap (:meth:`_dip_search`) and scanning goes on after
        the interval when the gap stays positive.
        """
        ev = interval_events(G, D, taus)
        event = ev.cross | ev.dip
        todo = np.flatnonzero(event.any(axis=1))
        i = event[todo].argmax(axis=1)
        parts = []
        while todo.size:
            at = ev.cross[todo, i]
            r, k = todo[at], i[at]
            if r.size:
                gl, gr, lo, hi = G[r, k], G[r, k + 1], taus[r, k], taus[r, k + 1]
                guess = lo + hermite_root(gl, gr, ev.a1[r, k], ev.b1[r, k]) * (hi - lo)
                parts.append(_Brackets(r, lo, hi, gl, gr, D[r, k], D[r, k + 1], guess))
            r, k = todo[~at], i[~at]
            if not r.size:
                break
            lo = taus[r, k]
            x, gx, dx = self._dip_search(c, fl.take(r), lo, taus[r, k + 1], D[r, k],
                                         D[r, k + 1], ev.u[r, k])
            neg = gx <= 0
            if neg.any():
                rn, kn = r[neg], k[neg]
                parts.append(_Brackets(rn, lo[neg], x[neg], G[rn, kn], gx[neg], D[rn, kn],
                                       dx[neg], np.full(rn.size, np.nan)))
            r, k = r[~neg], k[~neg]
            later = event[r] & (np.arange(event.shape[1]) > k[:, None])
            more = later.any(axis=1)
            todo, i = r[more], later[more].argmax(axis=1)
        return _Brackets.concat(parts)

    def _dip_search(self, c, fl: _Flights, lo, hi, dlo, dhi, u):
        """Where the gap is ≤ 0 in [lo, hi], an interval where the interpolant dips.

        The true minimum of g is where ġ changes sign (ġ(lo) = `dlo` < 0 < ġ(hi) = `dhi` at
        a dip): the interpolant's minimum lo + uΔ, then the Illinois points of that bracket
        on ġ (:class:`~hybrid._bracket.IllinoisBrackets`), each a test of g, until g ≤ 0
        there or the minimum is located to 4 ulp with g > 0 (the gap stays above the
        surface); without a sign change of ġ only the interpolant's minimum is tested (the
        scalar search of :meth:`hybrid._exact.ExactRun._dip_root`, on arrays). Returns that
        point, g and ġ there (g = +inf where the gap stays > 0), shapes (m,).
        """
        x = lo + u * (hi - lo)
        gx, dx = np.full(lo.size, np.inf), np.zeros(lo.size)
        signed = (dlo < 0) & (dhi > 0)
        br = IllinoisBrackets(lo, hi, np.where(signed, dlo, -1.0), np.where(signed, dhi, 1.0))
        act = np.arange(lo.size)
        xtol = 4 * _EPS * (np.abs(fl.t) + hi)
        for _ in range(_MAX_ITER):
            g, d = self._both(c, fl.take(act), x[act])
            neg = g <= 0
            gx[act[neg]], dx[act[neg]] = g[neg], d[neg]
            go = ~neg & signed[act] & (d != 0) & (br.hi[act] - br.lo[act] > xtol[act])
            act, d = act[go], d[go]
            if not act.size:
                break
            br.update(act, x[act], d)
            x[act] = br.secant(act)
        return x, gx, dx

    def _refine(self, c, fl: _Flights, br: _Brackets):
        """The root of the gap in each bracket (shape (m,)).

        From the bracket's `guess` (where inside; else the model's root below from its end of
        smaller |g|), each step goes to the root inside the bracket, nearer first, of the
        quadratic model g + ġδ + cδ²/2 at the last point, c the divided difference of ġ with
        the point before (with c = 0, Newton's step; with the curvature, superlinear at a
        simple root and one or two steps at a near-tangent landing, whose double root Newton
        approaches by halving); where there is none, the bracket's Illinois point
        (:class:`~hybrid._bracket.IllinoisBrackets`), which also takes every other step
        after `_MODEL_STEPS`. The search ends at a point whose Newton step δ is below 4 ulp
        of t + τ (xtol), or below 1000 xtol with the gap at round-off (4ε(1 + |q|)), or has
        stalled (not below half the previous one: the evaluations are at their noise) with
        δ ≤ 1000 xtol or the gap ≤ 64ε(1 + |q|); at Newton's point itself, without another
        evaluation, when the model bounds its error |c|δ²/(2|ġ|) below xtol (c from the
        trial before); or when the bracket is xtol wide (then its end on the side g ≤ 0).
        """
        out = np.where(br.flo == 0, br.lo, br.hi)
        idx = np.flatnonzero((br.flo != 0) & (br.fhi != 0))
        if not idx.size:
            return out
        fl, (_, lo, hi, flo, fhi, dlo, dhi, guess) = fl.take(idx), br.take(idx)
        ib = IllinoisBrackets(lo, hi, flo, fhi)
        res = np.empty(idx.size)
        ftol = 4 * _EPS * (1.0 + np.abs(fl.q).max(axis=1))
        t_abs = np.abs(fl.t)
        # the first trial, and the point before it: the end nearer to it
        near_hi = np.abs(fhi) < flo
        x0, g0, d0 = (np.where(near_hi, b, a) for a, b in ((lo, hi), (flo, fhi), (dlo, dhi)))
        xo, do = np.where(near_hi, lo, hi), np.where(near_hi, dlo, dhi)
        trial = np.where((lo < guess) & (guess < hi), guess,
                         _model_root(x0, g0, d0, xo, do, lo, hi))
        xp = np.where(trial - lo < hi - trial, lo, hi)
        dp = np.where(trial - lo < hi - trial, dlo, dhi)
        act = np.arange(idx.size)
        last_step = np.full(idx.size, np.inf)
        for it in range(_MAX_ITER):
            bad = ~((ib.lo[act] < trial) & (trial < ib.hi[act]))  # NaN: no model root
            if bad.any():
                trial[bad] = ib.secant(act[bad])
            val, slope = self._both(c, fl.take(act), trial)
            ib.update(act, trial, val)
            xtol = 4 * _EPS * (t_abs[act] + ib.hi[act])
            with np.errstate(divide="ignore", invalid="ignore"):
                step = val / slope
            size, gap = np.abs(step), np.abs(val)
            small = size <= 1e3 * xtol
            done = (val == 0) | (size <= xtol) | (small & (gap <= ftol[act])) | (
                (size >= 0.5 * last_step) & (small | (gap <= 16 * ftol[act])))
            res[act[done]] = trial[done]
            # Newton's point, where the model's error after it, |c| δ²/(2|ġ|), is below xtol
            # (c from the trial before: a local estimate)
            with np.errstate(divide="ignore", invalid="ignore"):
                newton = trial - step
                curv = (slope - dp) / (trial - xp)
                final = ~done & (it > 0) & (
                    np.abs(curv) * size * size <= 2 * np.abs(slope) * xtol) & (
                    ib.lo[act] < newton) & (newton < ib.hi[act])
            res[act[final]] = newton[final]
            done |= final
            narrow = ~done & (ib.hi[act] - ib.lo[act] <= xtol)
            res[act[narrow]] = ib.hi[act[narrow]]
            keep = ~done & ~narrow
            if not keep.any():
                break
            act, x, val, slope, xp, dp = (a[keep] for a in (act, trial, val, slope, xp, dp))
            last_step = size[keep]
            if it >= _MODEL_STEPS and it % 2:
                trial = ib.secant(act)
            else:
                trial = _model_root(x, val, slope, xp, dp, ib.lo[act], ib.hi[act])
            xp, dp = x, slope
        else:
            res[act] = ib.hi[act]
        out[idx] = res
        return out

    # -- the reset ---------------------------------------------------------------------------

    def _reset(self, con, T, Q, Vm):
        """Post-impact velocities (m, n), each constraint's law applied to v − w, and ḟ₊ (m,)."""
        Vp = np.empty_like(Vm)
        sep = np.empty(Vm.shape[0])
        for c in np.unique(con):
            sel = np.flatnonzero(con == c)
            cst = self.cons[c]
            G = np.asarray(cst.gradient(T[sel], Q[sel].T), dtype=float)
            W = (np.zeros_like(G) if cst.velocity is None
                 else np.asarray(cst.velocity(T[sel], Q[sel].T), dtype=float))
            G, W = (np.broadcast_to(x, (Q.shape[1], sel.size)) for x in (G, W))
            vrel = Vm[sel].T - W
            if type(cst.law) is Newton:
                N = self.Ainv @ G
                fdot = np.sum(G * vrel, axis=0)
                Vp[sel] = (Vm[sel].T - (1.0 + cst.law.e) * fdot / np.sum(G * N, axis=0) * N).T
            else:  # each member's own mass matrix and contact tangent (Coulomb, rough laws)
                for k, i in enumerate(sel):
                    A = self.system.mass_matrix(T[i], Q[i])
                    Vp[i] = W[:, k] + cst.law(A, G[:, k], vrel[:, k],
                                              cst.tangent_value(T[i], Q[i]))
            sep[sel] = np.sum(G * (Vp[sel].T - W), axis=0)
        return Vp, sep


def _model_root(x, g, d, xp, dp, lo, hi):
    """The root in (lo, hi) nearest `x` of the model g + dδ + cδ²/2 at `x`, c = (d − dp)/(x − xp).

    The quadratic's roots in the stable form (δ = g/q or 2q/c, q = −(d + sign(d)√(d² − 2cg))/2;
    Newton's step −g/d when c = 0); NaN where neither lies strictly inside the bracket
    (shapes (m,)).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        curv = (d - dp) / (x - xp)
        q = -0.5 * (d + np.copysign(np.sqrt(d * d - 2 * curv * g), d))
        near, far = x + g / q, x + 2 * q / curv
    return np.where((lo < near) & (near < hi), near,
                    np.where((lo < far) & (far < hi), far, np.nan))
