"""The engine against the hand-written loop a user would write, on the vibrating table.

The hand-written loop is a terminal ``solve_ivp`` event on the gap with direction −1, restarted
after each impact with Newton's reset, using the same method and tolerances. Both run in the
same process; impacts per second and their ratio are reported. Each impact sequence is then
checked flight by flight against the exact parabolic flight (the next impact found by root
finding from the method's own post-impact state, :func:`exact_table_impacts`): a flight whose
exact next impact comes earlier than the recorded one is a missed impact. The engine also
runs with ``dense=False`` (impact records only), and a floor table measures what scipy's own
stepping costs per impact, for the engine's steps with the engine's vector field and with the
loop's bare one, against the loop's total. The same loop (:func:`event_loop`) runs on the
double pendulum against a wall (``systems.pendulum``, a configuration-dependent A(q)), with
Newton's jump in the metric of A, against the engine on scipy's solver.
"""

from __future__ import annotations

import dataclasses
from functools import partial

import numpy as np
from scipy.integrate import DOP853, RK45, solve_ivp

import hybrid
from benchmarks import SMOKE, best_cpu
from systems.bouncing_ball import exact_table_impacts, vibrating_table
from systems.bouncing_ball import flight_errors as plain_flight_errors
from systems.pendulum import pendulum_wall

G, OMEGA = 9.81, 2 * np.pi
_LAST_STATUS: dict = {}


def event_loop(rhs, gap, jump, t0, y0, n_impacts, method="DOP853", rtol=1e-10, atol=1e-12,
               t_max=1e4, steps=None):
    """Impact times and post-impact states of the hand-written loop a user would write.

    A terminal ``solve_ivp`` event on the gap with direction −1, restarted from the state
    ``jump(t, y)`` after each impact, until `n_impacts` impacts or `t_max`.

    Parameters
    ----------
    rhs : callable ``rhs(t, y)``
        The vector field, as given to ``solve_ivp``.
    gap : callable ``gap(t, y)``
        The gap; its ``terminal`` and ``direction`` attributes are set here.
    jump : callable ``jump(t, y) -> ndarray``
        The state just after an impact at (t, y).
    t0 : float
    y0 : array_like, shape (2n,)
    n_impacts : int or float
        Stop after this many impacts (``np.inf``: at `t_max` only).
    method : str
    rtol, atol : float
    t_max : float
    steps : list, optional
        The number of solver steps of each flight is appended to it.

    Returns
    -------
    ts : ndarray, shape (k,)
        Impact times.
    Y : ndarray, shape (k, 2n)
        Post-impact states.
    """
    gap.terminal = True
    gap.direction = -1
    t, y = t0, np.array(y0, dtype=float)
    ts, ys = [], []
    while len(ts) < n_impacts and t < t_max:
        sol = solve_ivp(rhs, (t, t_max), y, method=method, rtol=rtol, atol=atol, events=gap)
        if steps is not None:
            steps.append(sol.t.size - 1)
        if sol.status != 1 or not sol.t_events[0].size:
            break
        t = float(sol.t_events[0][0])
        y = jump(t, sol.y_events[0][0])
        ts.append(t)
        ys.append(y)
    return np.array(ts), np.array(ys).reshape(len(ys), y.size)


def handwritten_loop(r, gamma, z0, w0, n_impacts, method, rtol, atol, t_max=1e4, steps=None):
    """Impact times and post-impact velocities of :func:`event_loop` on the table.

    The number of solver steps taken is appended to the list `steps` when given.
    """
    a = gamma * G / OMEGA**2

    def rhs(t, y):
        return [y[1], -G]

    def gap(t, y):
        return y[0] - a * np.sin(OMEGA * t)

    def jump(t, y):
        s_dot = a * OMEGA * np.cos(OMEGA * t)
        return np.array([y[0], s_dot - r * (y[1] - s_dot)])

    ts, Y = event_loop(rhs, gap, jump, 0.0, [z0, w0], n_impacts, method, rtol, atol, t_max,
                       steps)
    return ts, Y[:, 1]


class FreshSolverFlow(hybrid.NumericFlow):
    """The default flow without solver reuse: a new scipy solver after every reset."""

    def restart(self, stepper, system, t0, y0, t_bound, first_step=None):
        """Start a new solver (:meth:`hybrid.Flow.restart`), never reuse `stepper`."""
        return hybrid.Flow.restart(self, stepper, system, t0, y0, t_bound, first_step)


def engine_run(r, gamma, z0, w0, n_impacts, method, rtol, atol, t_max=1e4, reuse=True,
               dense=True, compiled=False):
    """Impact times and post-impact velocities of :func:`hybrid.simulate` on the table.

    Also records, in ``_LAST_STATUS["free"]``, which consecutive pairs of impacts are a free
    flight (no contact phase between them). `method` may be an OdeSolver subclass.
    `compiled` allows the compiled numeric flights (hybrid._compiled_numeric; numba).
    """
    system = vibrating_table(r, gamma, OMEGA, G)
    flow = (hybrid.NumericFlow if reuse else FreshSolverFlow)(method, rtol=rtol, atol=atol,
                                                              compiled=compiled)
    traj = hybrid.simulate(system, [z0], [w0], (0.0, t_max), max_impacts=n_impacts, flow=flow,
                           dense=dense)
    imps = [i for i in traj.impacts if i.kind is not hybrid.ImpactKind.GRAZING]
    ts = np.array([i.t for i in imps])
    ws = np.array([i.v_plus[0] for i in imps])
    _LAST_STATUS["engine"] = traj.status
    _LAST_STATUS["traj"] = traj
    _LAST_STATUS["free"] = np.array([not any(ta <= c.t_start < tb for c in traj.contacts)
                                     for ta, tb in zip(ts, ts[1:])], dtype=bool)
    _LAST_STATUS["contacts"] = len(traj.contacts)
    return ts, ws


def flight_errors(r, gamma, ts, ws, tol=1e-7, free=None):
    """Count the missed and spurious impacts of a run against the exact flights.

    Returns (missed, spurious): flights whose exact next impact, computed from the recorded
    post-impact state, comes earlier than the recorded one (an impact flown through) or later
    (an impact that did not happen, e.g. a re-fire at the restart instant). Only the pairs
    marked in `free` (all by default) are free flights; the others contain a contact phase.
    """
    a = gamma * G / OMEGA**2
    missed = spurious = 0
    for k in range(len(ts) - 1):
        if free is not None and not free[k]:
            continue
        t_exact, _, _ = exact_table_impacts(r, gamma, ts[k], a * np.sin(OMEGA * ts[k]), ws[k], 1,
                                            OMEGA, G)
        if not t_exact.size or t_exact[0] > ts[k + 1] + tol:
            spurious += 1
        elif t_exact[0] < ts[k + 1] - tol:
            missed += 1
    return missed, spurious


def _comes_back(r, gamma, t, w):
    """Whether the exact flight from an impact at t with velocity w hits the table again."""
    a = gamma * G / OMEGA**2
    t_next, _, _ = exact_table_impacts(r, gamma, t, a * np.sin(OMEGA * t), w, 1, OMEGA, G)
    return bool(t_next.size)


def _time(fun, *args, repeat=1 if SMOKE else 3):
    """Best CPU time (process time: robust to other load on the machine) of `repeat` runs."""
    return best_cpu(fun, *args, repeat=repeat)


CASES = [
    # (r, Γ, z0, w0, impacts): regimes chosen as in docs/vibrating-table.md
    (0.5, 3.2, 0.05, 3.0, 2000),   # period-5 window, where hand loops are known to miss impacts
    (0.5, 6.0, 0.05, 2.0, 300),    # strong forcing: chattering after a few impacts
    (0.8, 1.2, 0.05, 4.905, 500),  # stable period-1 orbit (tame reference)
]


def _warm_up_numeric() -> str:
    """Compile the numeric kernel for the table's callables (a run past COMPILE_AFTER).

    Returns what the compilation cost, as a sentence for the notes of the table.
    """
    from hybrid import _compiled, _numeric_run

    if not _compiled.available():
        return "numba is not installed: the compiled column is the engine on scipy's solver."
    n = _numeric_run.COMPILE_AFTER + 1000
    args = (0.8, 1.2, 0.05, 4.905, n, "DOP853", 1e-10, 1e-12, 1e5)
    t_engine, _ = best_cpu(engine_run, *args)
    t_first, _ = best_cpu(lambda *a: engine_run(*a, compiled=True), *args)
    return (f"The first run past COMPILE_AFTER = {_numeric_run.COMPILE_AFTER} impacts "
            f"compiles the numeric kernel for the table's callables, once per process: {n} "
            f"impacts took {t_first:.1f} s against {t_engine:.1f} s on scipy's solver.")


def main() -> str:
    """The markdown table of the engine against the hand-written loop."""
    note = _warm_up_numeric()
    rows = ["| r, Γ | method | impacts (engine / loop) | contact phases (engine) "
            "| engine impacts/s: compiled flights / scipy | engine on scipy, dense=False "
            "| loop impacts/s | speed ratio: compiled / scipy | ratio, dense=False (scipy) "
            "| missed / spurious / zero-length flights: compiled; scipy | ... loop "
            "| max flight error Δt: compiled / scipy (flights) |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r, gamma, z0, w0, n in CASES:
        n = min(n, 60) if SMOKE else n
        for method in ("DOP853", "RK45"):
            args = (r, gamma, z0, w0, n, method, 1e-10, 1e-12)
            tc, (ts_c, ws_c) = _time(lambda *a: engine_run(*a, compiled=True), *args)
            free_c, contacts_c = _LAST_STATUS["free"], _LAST_STATUS["contacts"]
            traj_c = _LAST_STATUS["traj"]
            te, (ts_e, ws_e) = _time(engine_run, *args)
            free, contacts = _LAST_STATUS["free"], _LAST_STATUS["contacts"]
            traj_e = _LAST_STATUS["traj"]
            ts_, (ts_s, ws_s) = _time(lambda *a: engine_run(*a, dense=False), *args)
            if not (np.array_equal(ts_s, ts_e) and np.array_equal(ws_s, ws_e)):
                raise AssertionError("dense=False changed the impacts")
            tl, (ts_l, ws_l) = _time(handwritten_loop, *args)
            me, se = flight_errors(r, gamma, ts_e, ws_e, free=free)
            mc, sc = flight_errors(r, gamma, ts_c, ws_c, free=free_c)
            ml, sl = flight_errors(r, gamma, ts_l, ws_l)
            (dt_c, _, n_c), (dt_e, _, n_e) = (plain_flight_errors(traj, r, gamma)
                                              for traj in (traj_c, traj_e))
            # a run that stops short of n impacts has flown through the table if the exact
            # flight from its last impact comes back to it
            if len(ts_l) < n and _comes_back(r, gamma, ts_l[-1], ws_l[-1]):
                ml += 1
            zc, ze, zl = (int(np.sum(np.diff(ts) < 1e-12)) for ts in (ts_c, ts_e, ts_l))
            rate_c, rate_e, rate_s, rate_l = (len(ts_c) / tc, len(ts_e) / te, len(ts_s) / ts_,
                                              len(ts_l) / tl)
            chatter = contacts or contacts_c or ze or zl
            ratio = ("n/a (chattering)" if chatter
                     else f"{rate_c / rate_l:.2f} / {rate_e / rate_l:.2f}")
            ratio_s = "n/a" if chatter else f"{rate_s / rate_l:.2f}"
            rows.append(f"| {r}, {gamma} | {method} | {len(ts_c)}, {len(ts_e)} / {len(ts_l)} | "
                        f"{contacts_c}, {contacts} | {rate_c:,.0f} / {rate_e:,.0f} | "
                        f"{rate_s:,.0f} | {rate_l:,.0f} | {ratio} | {ratio_s} "
                        f"| {mc} / {sc} / {zc}; {me} / {se} / {ze} | {ml} / {sl} / {zl} "
                        f"| {dt_c:.1e} / {dt_e:.1e} ({n_c}, {n_e}) |")
    rows += ["", "Impacts/s from CPU time, best of 3. Where the ball chatters the engine "
             "completes the accumulation and continues in contact (the contact phases column; "
             "flights across a contact phase are not compared with a free parabola); the loop "
             "either keeps re-firing at the restart instant (zero-length flights) or misses "
             "an impact and falls through the table, so rates mean nothing there. dense=False "
             "gives the same impacts (checked). Compiled flights: `NumericFlow(compiled=True)` "
             "with the kernel warm (" + note + ") Flight error: every plain flight leaving at "
             "≥ 1e-2 against exact_table_impacts from its recorded post-impact state.", "",
             pendulum_table(), "", reuse_table(), "", floor_table(), "", memory_table(), "",
             exact_table(), "", linear_table()]
    return "\n".join(rows)


#: the double pendulum against a wall of issue 21: restitution, wall, q0, v0
PENDULUM = (0.9, 0.5, (0.2, 0.3), (1.5, 1.0))


def pendulum_loop(restitution, wall, q0, v0, t_end):
    """Impact times and post-impact states of :func:`event_loop` on ``pendulum_wall``.

    The loop integrates A(q) q̈ = F with the system's own callables and ``np.linalg.solve``
    (DOP853, rtol 1e-10, atol 1e-12) and restarts after Newton's jump in the metric of A,
    v⁺ = v − (1 + e) (∇f·v) / (∇fᵀA⁻¹∇f) A⁻¹∇f.
    """
    system = pendulum_wall(restitution, wall)
    mass, force, wall_c = system.mass, system.force, system.constraints[0]

    def rhs(t, y):
        q, v = y[:2], y[2:]
        return np.concatenate((v, np.linalg.solve(mass(t, q), force(t, q, v))))

    def gap(t, y):
        return wall_c.gap(t, y[:2])

    def jump(t, y):
        q, v = y[:2], y[2:]
        grad = wall_c.gradient(t, q)
        N = np.linalg.solve(mass(t, q), grad)
        return np.concatenate((q, v - (1 + restitution) * (grad @ v) / (grad @ N) * N))

    return event_loop(rhs, gap, jump, 0.0, np.concatenate((q0, v0)), np.inf, t_max=t_end)


def pendulum_engine(restitution, wall, q0, v0, t_end, vectorized=True):
    """Impact times and trajectory of :func:`hybrid.simulate` on ``pendulum_wall``.

    The engine on scipy's DOP853 (``NumericFlow(compiled=False)``), default tolerances;
    `vectorized` False declares the wall's callables scalar-only (the guard then calls them
    once per sample).
    """
    system = pendulum_wall(restitution, wall)
    if not vectorized:
        wall_c = dataclasses.replace(system.constraints[0], vectorized=False)
        system = dataclasses.replace(system, constraints=[wall_c])
    traj = hybrid.simulate(system, q0, v0, (0.0, t_end), flow=hybrid.NumericFlow(compiled=False))
    ts = np.array([i.t for i in traj.impacts if i.kind is not hybrid.ImpactKind.GRAZING])
    return ts, traj


def pendulum_table() -> str:
    """The engine on scipy's solver against the loop on the double pendulum (A(q) varies)."""
    e, wall, q0, v0 = PENDULUM
    t_end = 4.0 if SMOKE else 40.0
    tl, (ts_l, _) = _time(pendulum_loop, e, wall, q0, v0, t_end)
    rows = ["| system | wall constraint | t_span | impacts (engine / loop) | engine status "
            "| engine impacts/s (scipy's DOP853) | loop impacts/s | ratio engine / loop "
            "| max abs(Δ impact time) |", "|---|---|---|---|---|---|---|---|---|"]
    for vectorized in (True, False):
        te, (ts_e, traj) = _time(pendulum_engine, e, wall, q0, v0, t_end, vectorized)
        k = min(ts_e.size, ts_l.size)
        dt = float(np.max(np.abs(ts_e[:k] - ts_l[:k]))) if k else float("nan")
        rate_e, rate_l = ts_e.size / te, ts_l.size / tl
        rows.append(f"| pendulum_wall({e}, {wall}), q0 = {q0}, v0 = {v0} | "
                    f"{'vectorized' if vectorized else 'scalar-only'} | (0, {t_end:g}) | "
                    f"{ts_e.size} / {ts_l.size} | {traj.status.name} | {rate_e:,.1f} | "
                    f"{rate_l:,.1f} | {rate_e / rate_l:.2f} | {dt:.1e} |")
    rows += ["", "A double pendulum whose tip strikes a wall (systems.pendulum: A(q) depends on "
             "the configuration): `simulate(..., flow=NumericFlow(compiled=False))` against "
             ":func:`pendulum_loop` (a terminal event on the wall's gap, Newton's jump in the "
             "metric of A), DOP853, rtol 1e-10, atol 1e-12, CPU time, best of 3, same run. "
             "The wall as systems.pendulum declares it (vectorized: the guard samples a step in "
             "one call), and declared scalar-only (one call per sample)."]
    return "\n".join(rows)


def reuse_table() -> str:
    """The engine with and without reuse of scipy's solver across resets, same run."""
    rows = ["| r, Γ | method | impacts | impacts/s: reusing the solver | a new solver per flight "
            "| ratio | identical records |", "|---|---|---|---|---|---|---|"]
    r, gamma, z0, w0, n = CASES[0]
    n = min(n, 60) if SMOKE else n
    for method in ("DOP853", "RK45"):
        args = (r, gamma, z0, w0, n, method, 1e-10, 1e-12)
        t_new, (ts_new, ws_new) = _time(lambda *a: engine_run(*a, reuse=False), *args)
        t_re, (ts_re, ws_re) = _time(engine_run, *args)
        same = np.array_equal(ts_new, ts_re) and np.array_equal(ws_new, ws_re)
        rows.append(f"| {r}, {gamma} | {method} | {len(ts_re)} | {len(ts_re) / t_re:,.0f} | "
                    f"{len(ts_new) / t_new:,.0f} | {t_new / t_re:.2f} | {same} |")
    return "\n".join(rows)


_SOLVERS = {"DOP853": DOP853, "RK45": RK45}


def _counting(method):
    """`method`'s scipy solver class, counting its accepted steps in ``.steps``."""
    class Counting(_SOLVERS[method]):
        steps = 0

        def step(self):
            Counting.steps += 1
            return super().step()
    return Counting


def _step_cost(method, fun, h, n_steps=4000):
    """CPU time of one scipy step of `fun` (best of 3), steps of length `h` on the flight.

    The flight from (z0, w0) is a parabola, so the steps stay at ``max_step = h``: the time
    is the solver's own cost per step (stages, error estimate), whatever the step length.
    """
    def run():
        solver = _SOLVERS[method](fun, 0.0, np.array([0.05, 3.0]), 1e12, rtol=1e-10,
                                  atol=1e-12, max_step=h, first_step=h)
        for _ in range(n_steps):
            solver.step()
    return _time(run)[0] / n_steps


def floor_table() -> str:
    """What scipy's stepping alone costs per impact, against the loop's whole run."""
    rows = ["| r, Γ | method | solver steps: engine / loop | scipy µs per step: engine field "
            "/ bare `[y[1], -g]` | stepping µs per impact, engine's steps: engine field / "
            "bare field | loop total µs per impact | engine total µs per impact: dense / "
            "dense=False | ratio bound: loop total / stepping with the engine field |",
            "|---|---|---|---|---|---|---|---|"]
    r, gamma, z0, w0, n = CASES[0]
    n = min(n, 60) if SMOKE else n
    system = vibrating_table(r, gamma, OMEGA, G)

    def bare(t, y):
        return [y[1], -G]
    for method in ("DOP853", "RK45"):
        args = (r, gamma, z0, w0, n, method, 1e-10, 1e-12)
        solver = _counting(method)
        ts_c, ws_c = engine_run(r, gamma, z0, w0, n, solver, 1e-10, 1e-12, reuse=False)
        steps_e = solver.steps
        te, (ts_e, ws_e) = _time(engine_run, *args)
        if not (np.array_equal(ts_c, ts_e) and np.array_equal(ws_c, ws_e)):
            raise AssertionError("the counting solver changed the impacts")
        ts_, _ = _time(lambda *a: engine_run(*a, dense=False), *args)
        loop_steps: list[int] = []
        handwritten_loop(*args, steps=loop_steps)
        tl, (ts_l, _) = _time(handwritten_loop, *args)
        h = float(ts_e[-1]) / steps_e  # the engine's mean step
        c_field, c_bare = (_step_cost(method, f, h) for f in (system.vector_field, bare))
        k = len(ts_e)
        per = [c * steps_e / k * 1e6 for c in (c_field, c_bare)]
        loop_us = tl / len(ts_l) * 1e6
        rows.append(f"| {r}, {gamma} | {method} | {steps_e} / {sum(loop_steps)} | "
                    f"{c_field * 1e6:.1f} / {c_bare * 1e6:.1f} | {per[0]:.0f} / {per[1]:.0f} | "
                    f"{loop_us:.0f} | {te / k * 1e6:.0f} / {ts_ / k * 1e6:.0f} | "
                    f"{loop_us / per[0]:.2f} |")
    rows += ["", "The ratio bound is the engine/loop speed ratio if everything but scipy's "
             "stepping (guard sampling, dense output, impact resolution, records) were free."]
    return "\n".join(rows)


def memory_table() -> str:
    """Peak traced memory and record size of one run on scipy's solver, dense and not."""
    import tracemalloc

    rows = ["| r, Γ | method | impacts | dense | records (t rows) | peak traced memory [MB] |",
            "|---|---|---|---|---|---|"]
    r, gamma, z0, w0, n = CASES[0]
    n = min(n, 60) if SMOKE else n
    system = vibrating_table(r, gamma, OMEGA, G)
    for dense in (True, False):
        tracemalloc.start()
        traj = hybrid.simulate(system, [z0], [w0], (0.0, 1e4), max_impacts=n, dense=dense,
                               flow=hybrid.NumericFlow(compiled=False))
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        rows.append(f"| {r}, {gamma} | DOP853 | {len(traj.impacts)} | {dense} | {len(traj.t)} "
                    f"| {peak / 2**20:.2f} |")
    return "\n".join(rows)


def exact_run(r, gamma, z0, w0, n_impacts, stepped=False, compiled=True, t_max=1e4):
    """The impacts of simulate with ParabolicFlow: (t, v⁺ arrays, trajectory).

    `stepped` runs the engine's stepping loop on the same flow instead of the exact flights
    (what simulate did with ParabolicFlow before the exact path), from the same start;
    `compiled` allows the compiled kernel (hybrid._compiled, with numba installed).
    """
    from hybrid._engine._run import Run

    system = vibrating_table(r, gamma, OMEGA, G)
    flow = hybrid.ParabolicFlow(compiled=compiled)
    if stepped:
        q, v = system.validate_state(0.0, [z0], [w0])
        traj = Run(system, flow, hybrid.EngineOptions(), n_impacts).run(0.0, t_max, q, v)
    else:
        traj = hybrid.simulate(system, [z0], [w0], (0.0, t_max), max_impacts=n_impacts,
                               flow=flow)
    imps = [i for i in traj.impacts if i.kind is not hybrid.ImpactKind.GRAZING]
    return np.array([i.t for i in imps]), np.array([i.v_plus[0] for i in imps]), traj


def _warm_up() -> str:
    """Compile the kernel for the table's callables (a run past COMPILE_AFTER impacts).

    Returns what the compilation cost, as a sentence for the notes of the table.
    """
    from hybrid import _compiled, _exact

    if not _compiled.available():
        return "numba is not installed: the compiled column is the Python path."
    n = _exact.COMPILE_AFTER + 1000
    t_py, _ = best_cpu(exact_run, 0.8, 1.2, 0.05, 4.905, n, False, False, 1e5)
    t_first, _ = best_cpu(exact_run, 0.8, 1.2, 0.05, 4.905, n, False, True, 1e5)
    return (f"The first run past COMPILE_AFTER = {_exact.COMPILE_AFTER} impacts compiles the "
            f"kernel for the table's callables, once per process: {n} impacts took "
            f"{t_first:.1f} s against {t_py:.1f} s in Python.")


def exact_table() -> str:
    """The exact flights of simulate with ParabolicFlow against the loop and stepped engine."""
    note = _warm_up()
    rows = ["| r, Γ | impacts (exact / loop) | contact phases | exact flights impacts/s: "
            "compiled / Python | stepped engine (same flow) | loop (DOP853) "
            "| compiled / loop | Python / loop | max flight error, compiled: Δt / Δv rel. "
            "(flights) | the same, Python | missed / spurious (compiled, Python) |",
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r, gamma, z0, w0, n in CASES:
        n = min(n, 60) if SMOKE else n
        tc, (ts_c, ws_c, traj_c) = _time(exact_run, r, gamma, z0, w0, n)
        tx, (ts_x, ws_x, traj) = _time(lambda *a: exact_run(*a, compiled=False),
                                       r, gamma, z0, w0, n)
        tsx, (ts_s, _, _) = _time(lambda *a: exact_run(*a, stepped=True), r, gamma, z0, w0, n)
        tl, (ts_l, _) = _time(handwritten_loop, r, gamma, z0, w0, n, "DOP853", 1e-10, 1e-12)
        counts = []
        for ts, ws, tr in ((ts_c, ws_c, traj_c), (ts_x, ws_x, traj)):
            free = np.array([not any(ta <= c.t_start < tb for c in tr.contacts)
                             for ta, tb in zip(ts, ts[1:])], dtype=bool)
            counts.append("{} / {}".format(*flight_errors(r, gamma, ts, ws, free=free)))
        errs = ["{:.1e} / {:.1e} ({})".format(*plain_flight_errors(tr, r, gamma, 0.1))
                for tr in (traj_c, traj)]
        rc, rx, rs, rl = (len(ts) / t for ts, t in ((ts_c, tc), (ts_x, tx), (ts_s, tsx),
                                                   (ts_l, tl)))
        chatter = bool(traj.contacts)
        ratios = ["n/a (chattering)"] * 2 if chatter else [f"{rc / rl:.1f}", f"{rx / rl:.2f}"]
        rows.append(f"| {r}, {gamma} | {len(ts_x)} / {len(ts_l)} | {len(traj.contacts)} | "
                    f"{rc:,.0f} / {rx:,.0f} | {rs:,.0f} | {rl:,.0f} | {ratios[0]} | "
                    f"{ratios[1]} | {errs[0]} | {errs[1]} | {counts[0]}; {counts[1]} |")
    rows += ["", "CPU time, best of 3, same run. The stepped engine is the engine's stepping "
             "loop on the same ParabolicFlow (guard samples every T/8), the path simulate "
             "took before the exact flights. Flight errors: every plain flight (leaving the "
             "table at ≥ 0.1 m/s, no contact phase) against exact_table_impacts from the "
             "recorded post-impact state; Δv relative to |v| + aω. Slower flights are "
             "conditioned by the gap's round-off at large t (ε ωt a over the landing speed: "
             "6e-11 s at t = 400 for a landing at 1e-2 m/s, for any method). " + note]
    return "\n".join(rows)


def oscillator_loop(d, r, zeta, omega, x0, v0, n_impacts, t0=0.0, rtol=1e-10, atol=1e-12,
                    t_max=1e4):
    """Impact times of :func:`event_loop` on the impact oscillator (gap d − x, ẋ⁺ = −rẋ⁻)."""
    def rhs(t, y):
        return [y[1], np.cos(omega * t) - y[0] - 2 * zeta * y[1]]

    def gap(t, y):
        return d - y[0]

    def jump(t, y):
        return np.array([y[0], -r * y[1]])

    return event_loop(rhs, gap, jump, t0, [x0, v0], n_impacts, "DOP853", rtol, atol, t_max)[0]


def linear_table() -> str:
    """LinearFlow's exact flights on the impact oscillator against the engine and the loop."""
    from systems.impact_oscillator import free_response, impact_oscillator, period_one_orbit

    rows = ["| ε = (X − d)/X | impacts | LinearFlow impacts/s | engine (DOP853) impacts/s "
            "| loop (DOP853) impacts/s | LinearFlow / loop | engine / loop "
            "| max abs(Δt) from the closed-form period-1 orbit: LinearFlow / engine / loop |",
            "|---|---|---|---|---|---|---|---|"]
    zeta, omega, r = 0.05, 2.0, 0.8
    period = 2 * np.pi / omega
    flow = hybrid.LinearFlow([[1.0]], [[2 * zeta]], harmonics=[(omega, [1.0], [0.0])])
    for eps in (0.1, 0.3):
        d = (1 - eps) * free_response(zeta, omega).amplitude
        orbit = period_one_orbit(d, r, zeta, omega)
        system = impact_oscillator(d, r, zeta, omega)
        n = 20 if SMOKE else 400
        span = (orbit.t, orbit.t + (n + 0.5) * period)

        run = partial(hybrid.simulate, system, [d], [orbit.v_plus], span, max_impacts=n)
        t_lin, lin = _time(partial(run, flow=flow))
        t_eng, eng = _time(run)
        t_loop, ts_loop = _time(oscillator_loop, d, r, zeta, omega, d, orbit.v_plus, n, orbit.t)
        ref = orbit.t + period * np.arange(1, n + 1)
        errs = [np.max(np.abs(ts - ref[:ts.size])) for ts in (lin.impact_times,
                                                              eng.impact_times, ts_loop)]
        rl, re, rp = n / t_lin, n / t_eng, len(ts_loop) / t_loop
        rows.append(f"| {eps} | {n} | {rl:,.0f} | {re:,.0f} | {rp:,.0f} | {rl / rp:.1f} | "
                    f"{re / rp:.2f} | {errs[0]:.1e} / {errs[1]:.1e} / {errs[2]:.1e} |")
    rows += ["", "x'' + 2ζx' + x = cos ωt (ζ = 0.05, ω = 2, r = 0.8) started just after an "
             "impact of the closed-form period-1 orbit (systems.impact_oscillator), CPU time, "
             "best of 3, same run; the loop: the same system, a terminal event on d − x, "
             "restarted with ẋ⁺ = −rẋ⁻, from the same state."]
    return "\n".join(rows)


if __name__ == "__main__":
    print(main())
