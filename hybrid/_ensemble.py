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
  samples), located by Newton steps on ġ = 0 and tested on the true gap. Each bracket is
  refined by Newton steps safeguarded by the Illinois rule
  (:class:`~hybrid._bracket.IllinoisBrackets`) to a few ulp of the impact time;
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

import numpy as np

from ._bracket import IllinoisBrackets
from ._engine import ContactHandling, EngineOptions, simulate
from ._exact import hermite_root, interval_events
from ._flow import Flow, NumericFlow, ParabolicFlow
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
_MAX_ITER = 200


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
        For the member-by-member path (default ``EngineOptions(contact=ContactHandling.STOP)``,
        so that chattering ends with ``Status.ZENO`` there too).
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
        return _Vectorized(system, flow, t0, t1, K).run(Q0, V0)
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

    def result(self) -> Ensemble:
        return Ensemble(self.t, self.q, self.vm, self.vp, self.con, self.count, self.status)


# -- the vectorized path -----------------------------------------------------------------------

class _Vectorized:
    """The members advancing together on exact parabolas (see the module docstring)."""

    def __init__(self, system: MechanicalSystem, flow: ParabolicFlow, t0, t1, K):
        steps = [flow.max_step] + ([system.period / _PER_PERIOD] if system.period else [])
        self.h = min(steps)
        if not math.isfinite(self.h):
            raise ValueError("simulate_ensemble with ParabolicFlow samples each flight on a "
                             "time grid: give `flow=ParabolicFlow(max_step=...)` (the time "
                             "scale of the constraints) or a system with a `period`.")
        self.system, self.t0, self.t1, self.K = system, t0, t1, K
        self.cons = system.constraints
        self.Ainv = np.linalg.inv(np.asarray(system.mass, dtype=float))  # constant

    # the state of the members being advanced: t (m,), q, v, a (m, n)
    def _flight(self, rows, tau):
        """Times (m, S) and configurations (m, S, n) along the parabolas of `rows`."""
        tt = tau[..., None]
        T = self.t[rows][:, None] + tau
        Q = self.q[rows][:, None, :] + self.v[rows][:, None, :] * tt + (
            0.5 * self.a[rows][:, None, :] * tt * tt)
        return T, Q

    def _both(self, c, rows, tau):
        """The gap and its rate ġ = ḟ along the flights of `rows` at times `tau` (m, S)."""
        T, Q = self._flight(rows, tau)
        V = self.v[rows][:, None, :] + self.a[rows][:, None, :] * tau[..., None]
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
        active = np.arange(M)
        for k in range(self.K):
            if not active.size:
                break
            tau, con, ended = self._next_impacts(active)
            rec.status[active[ended == 1]] = Status.COMPLETED
            rec.status[active[ended == 2]] = Status.ZENO
            hit = ended == 0
            rows, tau, con = active[hit], tau[hit], con[hit]
            T, Q = self._flight(rows, tau[:, None])
            T, Q = T[:, 0], Q[:, 0]
            Vm = self.v[rows] + self.a[rows] * tau[:, None]
            Vp, sep = self._reset(con, T, Q, Vm)
            bad = ~np.all(np.isfinite(Vp), axis=1)  # e.g. a zero gradient at the impact
            rec.status[rows[bad]] = Status.FAILED
            rows, T, Q, Vm, Vp, con, sep = (x[~bad] for x in (rows, T, Q, Vm, Vp, con, sep))
            rec.t[rows, k], rec.q[rows, k], rec.vm[rows, k], rec.vp[rows, k] = T, Q, Vm, Vp
            rec.con[rows, k] = con
            rec.count[rows] += 1
            self.t[rows], self.q[rows], self.v[rows], self.last[rows] = T, Q, Vp, con
            self.sep[rows] = sep
            active = rows
        self._check_constant_force()
        return rec.result()

    def _check_starts(self, Q0, V0):
        """Admissible starts: the full checks on the first member, the gaps on all of them."""
        self.system.validate_state(self.t0, Q0[0], V0[0])
        for i, c in enumerate(self.cons):
            c.law.check_dimension(Q0.shape[1])
            f = c.sample(np.full(Q0.shape[0], self.t0), Q0)
            bad = f < -64 * _EPS * (1.0 + np.abs(Q0).max(axis=1))
            if bad.any():
                j = int(np.argmax(bad))
                raise ValueError(f"`q0[{j}]` violates constraint {i} ({c.name!r}): gap = "
                                 f"{f[j]:.6g} < 0 at t={self.t0:.17g}; start on the admissible "
                                 "side (gap >= 0).")

    def _check_constant_force(self):
        """ParabolicFlow's condition, A⁻¹F unchanged, at the last state of every member."""
        for t, q, v, a in zip(self.t, self.q, self.v, self.a):
            acc = self.system.acceleration(t, q, v)
            if not np.allclose(acc, a, rtol=1e-12, atol=1e-12 * np.abs(a).max()):
                raise ValueError(f"ParabolicFlow needs a constant acceleration A⁻¹F; it changed "
                                 f"from {a} to {acc} by t={t:.17g} (use NumericFlow).")

    # -- the next impact -----------------------------------------------------------------

    def _next_impacts(self, rows):
        """Flight time, constraint and ending (0: impact, 1: end of span, 2: Zeno) of `rows`."""
        m = rows.size
        tau = np.full(m, np.inf)
        con = np.full(m, -1)
        zeno = np.zeros(m, dtype=bool)
        self._immediate(rows, tau, con)
        pending = np.flatnonzero(con < 0)
        # the first sample: where the surface just hit has separated 1000× above round-off
        with np.errstate(divide="ignore"):
            first = 1e3 * self._noise(rows) / self.sep[rows]
        zeno[pending[~(first[pending] < self.h)]] = True
        # a geometric head from there to h (ratio ≤ 1e9^(1/8) ≈ 13), so that a short flight is
        # not missed
        first = np.clip(first, 1e-9 * self.h, self.h)
        head = first[:, None] * (self.h / first[:, None]) ** (np.arange(_HEAD) / _HEAD)
        grid = np.concatenate((head, np.broadcast_to(self.h * np.arange(1, _WINDOW + 1),
                                                     (m, _WINDOW))), axis=1)
        pending = pending[~zeno[pending]]
        taus = grid[pending]
        start = 0
        while pending.size:
            best = np.full(pending.size, np.inf)
            which = np.full(pending.size, -1)
            for c in range(len(self.cons)):
                G, D = self._both(c, rows[pending], taus)
                if start == 0:  # the first sample must be above round-off
                    low = G[:, 0] <= self._noise(rows[pending])
                    zeno[pending[low]] = True
                root = self._first_root(c, rows[pending], taus, G, D)
                better = root < best
                best[better], which[better] = root[better], c
            found = np.isfinite(best) & ~zeno[pending]
            tau[pending[found]], con[pending[found]] = best[found], which[found]
            horizon = self.t1 - self.t[rows[pending]]
            keep = ~found & ~zeno[pending] & (taus[:, -1] < horizon)
            pending = pending[keep]
            start += _WINDOW
            taus = np.broadcast_to(self.h * np.arange(start, start + _WINDOW + 1),
                                   (pending.size, _WINDOW + 1))
        return tau, con, np.where(zeno, 2, np.where(self.t[rows] + tau <= self.t1, 0, 1))

    def _noise(self, rows):
        """Round-off level of the gaps of `rows` (shape (m,)): 64 ε (1 + max |qᵢ|)."""
        return 64 * _EPS * (1.0 + np.abs(self.q[rows]).max(axis=1))

    def _immediate(self, rows, tau, con):
        """Impacts at τ = 0: on a surface (f ≈ 0) approaching it, other than the one just hit.

        Simultaneous impacts are so resolved one after the other, in constraint order.
        """
        for c in range(len(self.cons) - 1, -1, -1):
            sel = np.flatnonzero(self.last[rows] != c)
            if not sel.size:
                continue
            r = rows[sel]
            f, fdot = self.cons[c].sample(self.t[r], self.q[r], self.v[r])
            scale = 1.0 + np.abs(self.q[r]).max(axis=1) + np.abs(self.v[r]).max(axis=1)
            now = (f <= self._noise(r)) & (fdot < -64 * _EPS * scale)
            tau[sel[now]], con[sel[now]] = 0.0, c

    def _first_root(self, c, rows, taus, G, D):
        """First root of the gap of `c` on sampled windows (g and ġ at the samples `taus`).

        An interval between samples holds the first root when g changes sign there
        (g > 0 → g ≤ 0, refined by :meth:`_refine`), or when the cubic Hermite interpolant of
        (g, ġ) at its ends has an interior minimum below half the smaller end value: that
        minimum is tested on the true gap (:meth:`_dip_root`) and scanning goes on after the
        interval when the gap stays positive. Returns shape (m,), inf where there is none.
        """
        m, S = G.shape
        ev = interval_events(G, D, taus)
        cross, event, u, curv, a1, b1 = ev.cross, ev.cross | ev.dip, ev.u, ev.curv, ev.a1, ev.b1
        root = np.full(m, np.inf)
        cols = np.arange(S - 1)
        todo = np.arange(m)
        st = np.zeros(m, dtype=int)
        while todo.size:
            ev = event[todo] & (cols[None, :] >= st[todo][:, None])
            has = ev.any(axis=1)
            todo, i = todo[has], ev[has].argmax(axis=1)
            at = cross[todo, i]
            r, k = todo[at], i[at]
            if r.size:
                guess = hermite_root(G[r, k], G[r, k + 1], a1[r, k], b1[r, k])
                lo, hi = taus[r, k], taus[r, k + 1]
                root[r] = self._refine(c, rows[r], lo, hi, G[r, k], G[r, k + 1],
                                       lo + guess * (hi - lo))
            r, k = todo[~at], i[~at]
            if r.size:
                found = self._dip_root(c, rows[r], taus[r, k], taus[r, k + 1], G[r, k],
                                       u[r, k], curv[r, k])
                root[r] = found
                stays = ~np.isfinite(found)
                st[r[stays]] = k[stays] + 1
                r = r[stays]
            todo = r
        return root

    def _dip_root(self, c, rows, lo, hi, glo, u, curv):
        """The first root in [lo, hi] where the interpolant dips (inf where g stays > 0).

        From the interpolant's minimum lo + uΔ, a few Newton steps on ġ = 0 with the
        interpolant's curvature `curv` (in u) locate the true minimum; as soon as the gap is
        ≤ 0 there, the root is refined between lo and that point.
        """
        width = hi - lo
        tau = lo + u * width
        slope = curv / (width * width)  # g̈ near the minimum
        root = np.full(lo.size, np.inf)
        act = np.arange(lo.size)
        for _ in range(4):
            g, d = self._both(c, rows[act], tau[act][:, None])
            g, d = g[:, 0], d[:, 0]
            neg = g <= 0
            if neg.any():
                a = act[neg]
                root[a] = self._refine(c, rows[a], lo[a], tau[a], glo[a], g[neg])
            act, d = act[~neg], d[~neg]
            step = d / slope[act]
            moving = np.abs(step) > 1e-6 * width[act]
            act, step = act[moving], step[moving]
            if not act.size:
                break
            tau[act] = np.clip(tau[act] - step, lo[act], hi[act])
        return root

    def _refine(self, c, rows, lo, hi, flo, fhi, guess=None):
        """The root of the gap in each bracket (shape (m,)).

        From `guess` (where inside the bracket; default: its secant point), Newton steps with
        ġ wherever they fall inside the bracket, Illinois points elsewhere;
        a Newton step below 4 ulp of t + τ (or below 4000 ulp with the gap at round-off), or
        a bracket 4 ulp wide (then its end on the side g ≤ 0), ends the search.
        """
        br = IllinoisBrackets(lo, hi, flo, fhi)
        out = np.where(flo == 0, lo, hi)
        ftol = 4 * _EPS * (1.0 + np.abs(self.q[rows]).max(axis=1))
        t = self.t[rows]
        idx = np.flatnonzero((flo != 0) & (fhi != 0))
        trial = br.secant(idx)
        if guess is not None:
            g0 = guess[idx]
            trial = np.where((lo[idx] < g0) & (g0 < hi[idx]), g0, trial)
        for _ in range(_MAX_ITER):
            if not idx.size:
                break
            val, slope = self._both(c, rows[idx], trial[:, None])
            val, slope = val[:, 0], slope[:, 0]
            br.update(idx, trial, val)
            xtol = 4 * _EPS * (np.abs(t[idx]) + br.hi[idx])
            with np.errstate(divide="ignore", invalid="ignore"):
                step = val / slope
            done = (val == 0) | (np.abs(step) <= xtol) | (
                (np.abs(val) <= ftol[idx]) & (np.abs(step) <= 1e3 * xtol))
            out[idx[done]] = trial[done]
            narrow = ~done & (br.hi[idx] - br.lo[idx] <= xtol)
            out[idx[narrow]] = br.hi[idx[narrow]]
            keep = ~done & ~narrow
            idx, trial, step = idx[keep], trial[keep], step[keep]
            newton = trial - step
            inside = (br.lo[idx] < newton) & (newton < br.hi[idx])
            trial = np.where(inside, newton, br.secant(idx))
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
            else:
                A = self.system.mass_matrix(self.t0, Q[0])
                for k, i in enumerate(sel):
                    Vp[i] = W[:, k] + cst.law(A, G[:, k], vrel[:, k])
            sep[sel] = np.sum(G * (Vp[sel].T - W), axis=0)
        return Vp, sep
