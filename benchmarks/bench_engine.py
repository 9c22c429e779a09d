"""The engine against the hand-written loop a user would write, on the vibrating table.

The hand-written loop is a terminal ``solve_ivp`` event on the gap with direction −1, restarted
after each impact with Newton's reset, using the same method and tolerances. Both run in the
same process; impacts per second and their ratio are reported. Each impact sequence is then
checked flight by flight against the exact parabolic flight (the next impact found by root
finding from the method's own post-impact state, :func:`exact_table_impacts`): a flight whose
exact next impact comes earlier than the recorded one is a missed impact.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

import hybrid
from benchmarks import SMOKE, best_cpu
from systems.bouncing_ball import exact_table_impacts, vibrating_table

G, OMEGA = 9.81, 2 * np.pi
_LAST_STATUS: dict = {}


def handwritten_loop(r, gamma, z0, w0, n_impacts, method, rtol, atol, t_max=1e4):
    """Impact times and post-impact velocities from a restarted terminal-event loop."""
    a = gamma * G / OMEGA**2

    def rhs(t, y):
        return [y[1], -G]

    def gap(t, y):
        return y[0] - a * np.sin(OMEGA * t)

    gap.terminal = True
    gap.direction = -1
    t, y = 0.0, np.array([z0, w0])
    ts, ws = [], []
    while len(ts) < n_impacts and t < t_max:
        sol = solve_ivp(rhs, (t, t_max), y, method=method, rtol=rtol, atol=atol, events=gap)
        if sol.status != 1 or not sol.t_events[0].size:
            break
        t = float(sol.t_events[0][0])
        z, w = sol.y_events[0][0]
        s_dot = a * OMEGA * np.cos(OMEGA * t)
        w_plus = s_dot - r * (w - s_dot)
        ts.append(t)
        ws.append(w_plus)
        y = np.array([z, w_plus])
    return np.array(ts), np.array(ws)


class FreshSolverFlow(hybrid.NumericFlow):
    """The default flow without solver reuse: a new scipy solver after every reset."""

    def restart(self, stepper, system, t0, y0, t_bound, first_step=None):
        """Start a new solver (:meth:`hybrid.Flow.restart`), never reuse `stepper`."""
        return hybrid.Flow.restart(self, stepper, system, t0, y0, t_bound, first_step)


def engine_run(r, gamma, z0, w0, n_impacts, method, rtol, atol, t_max=1e4, reuse=True):
    """Impact times and post-impact velocities of :func:`hybrid.simulate` on the table.

    Also records, in ``_LAST_STATUS["free"]``, which consecutive pairs of impacts are a free
    flight (no contact phase between them).
    """
    system = vibrating_table(r, gamma, OMEGA, G)
    flow = (hybrid.NumericFlow if reuse else FreshSolverFlow)(method, rtol=rtol, atol=atol)
    traj = hybrid.simulate(system, [z0], [w0], (0.0, t_max), max_impacts=n_impacts, flow=flow)
    imps = [i for i in traj.impacts if i.kind is not hybrid.ImpactKind.GRAZING]
    ts = np.array([i.t for i in imps])
    ws = np.array([i.v_plus[0] for i in imps])
    _LAST_STATUS["engine"] = traj.status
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


def main() -> str:
    """The markdown table of the engine against the hand-written loop."""
    rows = ["| r, Γ | method | impacts (engine / loop) | contact phases (engine) "
            "| engine impacts/s | loop impacts/s "
            "| speed ratio "
            "| missed / spurious / zero-length flights: engine | ... loop |",
            "|---|---|---|---|---|---|---|---|---|"]
    for r, gamma, z0, w0, n in CASES:
        n = min(n, 60) if SMOKE else n
        for method in ("DOP853", "RK45"):
            args = (r, gamma, z0, w0, n, method, 1e-10, 1e-12)
            te, (ts_e, ws_e) = _time(engine_run, *args)
            free, contacts = _LAST_STATUS["free"], _LAST_STATUS["contacts"]
            tl, (ts_l, ws_l) = _time(handwritten_loop, *args)
            me, se = flight_errors(r, gamma, ts_e, ws_e, free=free)
            ml, sl = flight_errors(r, gamma, ts_l, ws_l)
            # a run that stops short of n impacts has flown through the table if the exact
            # flight from its last impact comes back to it
            if len(ts_l) < n and _comes_back(r, gamma, ts_l[-1], ws_l[-1]):
                ml += 1
            ze, zl = (int(np.sum(np.diff(ts) < 1e-12)) for ts in (ts_e, ts_l))
            rate_e, rate_l = len(ts_e) / te, len(ts_l) / tl
            chatter = contacts or ze or zl
            ratio = "n/a (chattering)" if chatter else f"{rate_e / rate_l:.2f}"
            rows.append(f"| {r}, {gamma} | {method} | {len(ts_e)} / {len(ts_l)} | {contacts} | "
                        f"{rate_e:,.0f} | {rate_l:,.0f} | {ratio} | {me} / {se} / {ze} "
                        f"| {ml} / {sl} / {zl} |")
    rows += ["", "Impacts/s from CPU time, best of 3. Where the ball chatters the engine "
             "completes the accumulation and continues in contact (the contact phases column; "
             "flights across a contact phase are not compared with a free parabola); the loop "
             "either keeps re-firing at the restart instant (zero-length flights) or misses "
             "an impact and falls through the table, so rates mean nothing there.", "",
             reuse_table()]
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
    return "\n".join(rows)


if __name__ == "__main__":
    print(main())
