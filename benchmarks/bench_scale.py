"""Ensembles and sweeps: simulate_ensemble against the hand-written loop, sweep speed-up.

Ensemble: M trajectories of the ball on the vibrating table from random starts (height 0.01–0.5
above the table's mean, velocity −1…3), up to K impacts each, with ``ParabolicFlow`` (the
vectorized exact flights), against the hand-written ``solve_ivp`` loop of
:mod:`benchmarks.bench_engine` and against :func:`hybrid.simulate` (numeric engine, and
ParabolicFlow) on the first members, same process, CPU time. Every ensemble flight of the
first 300 members that leaves the table at ≥ 1e-4 is checked against the exact flight
(:func:`systems.bouncing_ball.exact_table_impacts` from the recorded post-impact state):
missed (the exact next impact comes earlier) or spurious (later, or none), and the largest
error of the well-conditioned ones (leaving at ≥ 1e-2).

Sweep: the brute-force run of Fig. 5 (one long run per Γ) through :func:`hybrid.sweep`, in this
process (``workers=1``) and on all cores, wall time.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from functools import partial
from pathlib import Path

import numpy as np

import hybrid
from benchmarks import SMOKE, best_cpu, best_cpu_and_wall
from benchmarks.bench_engine import handwritten_loop
from systems.bouncing_ball import exact_table_impacts, vibrating_table

G, OMEGA = 9.81, 2 * np.pi
M, K = (100, 20) if SMOKE else (2000, 100)
N_LOOP = 3 if SMOKE else 20          # members through the loop and simulate (numeric)
N_PARABOLIC = 2 if SMOKE else 3      # members through simulate with ParabolicFlow
FLIGHT_MEMBERS = 20 if SMOKE else 300  # members whose every flight is checked
# tame (period 2), the period-5 window and strong forcing (both chattering), below Γ = 1
CASES = [(0.8, 1.2), (0.5, 3.2), (0.5, 6.0), (0.8, 0.9)]


def _starts(gamma, m, seed=1):
    a = gamma * G / OMEGA**2
    rng = np.random.default_rng(seed)
    return (a + rng.uniform(0.01, 0.5, m))[:, None], rng.uniform(-1.0, 3.0, m)[:, None]


def _ensemble(r, gamma, q0, v0, compiled=False):
    return hybrid.simulate_ensemble(vibrating_table(r, gamma), q0, v0, (0.0, 1e4),
                                    max_impacts=K, flow=hybrid.ParabolicFlow(compiled=compiled))


def _warm_up():
    """The first compiled ensemble of the process, compilation included.

    10⁶ possible impacts, the threshold from which an ensemble compiles its kernel. Returns
    (wall time, impacts), or None without numba.
    """
    try:
        import numba  # noqa: F401 (the `fast` extra)
    except ImportError:
        return None
    members = 10_000  # also in the smoke run: below the threshold nothing compiles
    q0, v0 = _starts(1.2, members, seed=2)
    t0 = time.perf_counter()
    ens = hybrid.simulate_ensemble(vibrating_table(0.8, 1.2), q0, v0, (0.0, 1e4),
                                   max_impacts=100, flow=hybrid.ParabolicFlow())
    return time.perf_counter() - t0, int(ens.count.sum())


def _loop(r, gamma, q0, v0):
    return sum(handwritten_loop(r, gamma, q[0], v[0], K, "DOP853", 1e-10, 1e-12)[0].size
               for q, v in zip(q0, v0))


def _simulate(r, gamma, q0, v0, flow=None):
    """The number of impacts of simulate from each start.

    Chattering ends the run with ZENO, as it ends an ensemble member (``ContactHandling.STOP``:
    no contact mode).
    """
    system = vibrating_table(r, gamma)
    stop = hybrid.EngineOptions(contact=hybrid.ContactHandling.STOP)
    return sum(len(hybrid.simulate(system, q, v, (0.0, 1e4), max_impacts=K, flow=flow,
                                   options=stop).impacts) for q, v in zip(q0, v0))


def _flight_check(r, gamma, ens, members=FLIGHT_MEMBERS):
    """Every flight of the first `members` members leaving at ≥ 1e-4, against the exact one.

    Returns (max error in t and max error in v⁻, v⁺ over the well-conditioned flights, leaving
    at ≥ 1e-2; their number; missed: the exact next impact comes more than 1e-6 earlier;
    spurious: later; the number of flights checked).
    """
    a = gamma * G / OMEGA**2
    worst, worst_v, good, missed, spurious, checked = 0.0, 0.0, 0, 0, 0, 0
    for i in range(min(members, len(ens))):
        for k in range(ens.count[i] - 1):
            t, w = ens.t[i, k], ens.v_plus[i, k, 0]
            rel = w - a * OMEGA * np.cos(OMEGA * t)
            if rel < 1e-4:
                continue
            te, wm, wp = exact_table_impacts(r, gamma, t, a * np.sin(OMEGA * t), w, 1, OMEGA, G)
            checked += 1
            if not te.size or te[0] > ens.t[i, k + 1] + 1e-6:
                spurious += 1
            elif te[0] < ens.t[i, k + 1] - 1e-6:
                missed += 1
            if rel >= 1e-2 and te.size:
                good += 1
                worst = max(worst, abs(te[0] - ens.t[i, k + 1]))
                worst_v = max(worst_v, abs(wm[0] - ens.v_minus[i, k + 1, 0]),
                              abs(wp[0] - ens.v_plus[i, k + 1, 0]))
    return worst, worst_v, good, missed, spurious, checked


def _ensemble_rows():
    warm = _warm_up()
    threads = _threads()
    rows = ["| r, Γ | members × impacts | ensemble impacts/s: numpy | compiled, CPU time / wall "
            f"time ({threads} threads) | loop impacts/s | simulate impacts/s (numeric / "
            "ParabolicFlow) | numpy / loop | compiled / loop: CPU / wall | numpy / simulate "
            "(numeric) | max flight error t / v (flights): numpy | compiled | missed / spurious "
            "(flights checked): numpy; compiled | members ending ZENO: numpy / compiled |",
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r, gamma in CASES:
        q0, v0 = _starts(gamma, M)
        repeat = 1 if SMOKE else 3
        te, ens = best_cpu(_ensemble, r, gamma, q0, v0, repeat=repeat)
        if warm is not None:
            tc, wc, fast = best_cpu_and_wall(_ensemble, r, gamma, q0, v0, True, repeat=repeat)
        tl, n_loop = best_cpu(_loop, r, gamma, q0[:N_LOOP], v0[:N_LOOP])
        ts, n_sim = best_cpu(_simulate, r, gamma, q0[:N_LOOP], v0[:N_LOOP])
        parabolic = hybrid.ParabolicFlow(max_step=1 / 16)
        tp, n_par = best_cpu(_simulate, r, gamma, q0[:N_PARABOLIC], v0[:N_PARABOLIC], parabolic)
        rate_e, rate_l, rate_s, rate_p = (int(ens.count.sum()) / te, n_loop / tl, n_sim / ts,
                                          n_par / tp)
        checks = [_flight_check(r, gamma, ens)]
        zeno = [sum(s is hybrid.Status.ZENO for s in ens.status)]
        if warm is not None:
            rate_c, rate_w = int(fast.count.sum()) / tc, int(fast.count.sum()) / wc
            checks.append(_flight_check(r, gamma, fast))
            zeno.append(sum(s is hybrid.Status.ZENO for s in fast.status))
            compiled = (f"{rate_c:,.0f} / {rate_w:,.0f}",
                        f"{rate_c / rate_l:.0f} / {rate_w / rate_l:.0f}")
        else:
            compiled = ("n/a (no numba)", "n/a")
        errors = " | ".join(f"{c[0]:.1e} / {c[1]:.1e} ({c[2]})" for c in checks)
        if len(checks) == 1:
            errors += " | n/a"
        counts = "; ".join(f"{c[3]} / {c[4]} ({c[5]})" for c in checks)
        rows.append(f"| {r}, {gamma} | {M} × {K} ({int(ens.count.sum())} impacts) | "
                    f"{rate_e:,.0f} | {compiled[0]} | {rate_l:,.0f} | "
                    f"{rate_s:,.0f} / {rate_p:,.0f} | {rate_e / rate_l:.0f} | {compiled[1]} | "
                    f"{rate_e / rate_s:.0f} | {errors} | {counts} | "
                    f"{' / '.join(str(z) for z in zeno)} |")
    if warm is not None:
        rows += ["", f"The first compiled ensemble of the process ({warm[1]:,} impacts, "
                 "compilation included) took {:.1f} s of wall time.".format(warm[0])]
    return rows


def _threads() -> int:
    try:
        import numba
    except ImportError:
        return 1
    return numba.get_num_threads()


def brute_force_point(gamma, r=0.8, n_impacts=160):
    """A brute-force run of Fig. 5 without its contact phases: impact times of a run at Γ."""
    a = gamma * G / OMEGA**2
    traj = hybrid.simulate(vibrating_table(r, gamma), [a + 1.25], [0.0], (0.0, 400.0),
                           max_impacts=n_impacts,
                           options=hybrid.EngineOptions(contact=hybrid.ContactHandling.STOP))
    return traj.impact_times


def _sweep_rows():
    # Γ ≥ 0.6 and ContactHandling.STOP: no run rides on the table (the contact mode to t = 400
    # takes 100× longer, which would measure the imbalance of the points, not the sweep)
    points = list(np.linspace(0.6, 1.45, 4 if SMOKE else 16))
    fn = partial(brute_force_point, n_impacts=40 if SMOKE else 160)
    cores = os.cpu_count() or 1
    walls = {}
    for workers in (1, cores):
        t0 = time.perf_counter()
        out = hybrid.sweep(fn, points, workers=workers, progress=False)
        walls[workers] = time.perf_counter() - t0
    assert all(np.array_equal(a, b) for a, b in zip(out, [fn(p) for p in points[:1]]))
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return ["", "| sweep | points | workers=1 [s] | workers=" + str(cores) + " [s] | speed-up "
            "| load average (1 min) after |",
            "|---|---|---|---|---|---|",
            f"| Fig. 5 brute force (simulate, {160 if not SMOKE else 40} impacts per Γ, "
            "contact: STOP) | "
            f"{len(points)} | {walls[1]:.2f} | {walls[cores]:.2f} | "
            f"{walls[1] / walls[cores]:.2f} on {cores} cores | {load:.1f} |", "",
            "Wall time. The speed-up is bounded by the cores free at the time: the load average "
            "counts every process of the machine (other users' included)."]


#: impacts of the long runs whose peak memory is measured
MEMORY_RUNS = (1_000, 3_000) if SMOKE else (10_000, 100_000)

_MEMORY_RUN = """
import resource, sys, time
import hybrid
from systems.bouncing_ball import vibrating_table


def peak_kb():
    # VmHWM: the peak RSS of this process's own address space (ru_maxrss, the fallback, keeps
    # the parent's peak across fork and exec on Linux)
    try:
        with open("/proc/self/status") as status:
            for line in status:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


base = peak_kb()
n, flow, t_end = int(sys.argv[1]), sys.argv[2], float(sys.argv[3])
flow = {"ParabolicFlow": hybrid.ParabolicFlow(),
        "ParabolicFlow(compiled=False)": hybrid.ParabolicFlow(compiled=False),
        "NumericFlow(compiled=False)": hybrid.NumericFlow(compiled=False)}.get(flow)
t0 = time.process_time()
traj = hybrid.simulate(vibrating_table(0.8, 5.0), [0.05], [2.0], (0.0, t_end), max_impacts=n,
                       flow=flow)
cpu = time.process_time() - t0
peak = peak_kb()
print(len(traj.impacts), len(traj.t), base, peak, cpu)
"""


def _memory_rows() -> list[str]:
    """Peak RSS of a long chaotic run of `simulate` (a fresh process each), per impact."""
    rows = ["", "| run (simulate, r = 0.8, Γ = 5) | flow | t_span | impacts | stored points "
            "| peak RSS [MB] | RSS after imports [MB] | growth per impact [kB] | CPU [s] |",
            "|---|---|---|---|---|---|---|---|---|"]
    root = Path(__file__).resolve().parent.parent
    runs = [(n, "default", 1e7) for n in MEMORY_RUNS] + [
        (MEMORY_RUNS[1], "NumericFlow(compiled=False)", 1e7)] + [
        (MEMORY_RUNS[0], flow, 1e5) for flow in ("ParabolicFlow", "ParabolicFlow(compiled=False)")]
    for n, flow, t_end in runs:
        out = subprocess.run([sys.executable, "-c", _MEMORY_RUN, str(n), flow, str(t_end)],
                             cwd=root, check=True, capture_output=True, text=True).stdout.split()
        impacts, points, base, peak = (int(x) for x in out[:4])
        rows.append(f"| {n:,} impacts | {flow} | (0, {t_end:.0e}) | {impacts:,} | {points:,} | "
                    f"{peak / 1024:.0f} | {base / 1024:.0f} | {(peak - base) / impacts:.2f} | "
                    f"{float(out[4]):.1f} |")
    rows.append("")
    rows.append("Peak resident set (VmHWM of /proc/self/status on Linux) of a fresh Python "
                "process running one `simulate`; the growth per impact is (peak − RSS after "
                "the imports) / impacts: the record (both sides of each impact, the dense "
                "output) and the caches. The default flow compiles its numeric kernel after "
                "10⁴ impacts, ParabolicFlow its exact-flight kernel after 5000 (the `fast` "
                "extra): their peaks include numba and LLVM, which `compiled=False` does not "
                "load.")
    return rows


def main() -> str:
    """The markdown tables of the ensemble, of the sweep and of a long run's memory."""
    rows = _ensemble_rows()
    rows.append("")
    rows.append(f"Impacts/s from CPU time (ensemble: best of 3); the loop and simulate run the "
                f"first {N_LOOP} members ({N_PARABOLIC} with ParabolicFlow, max_step T/16), "
                "K impacts each. Members of the period-5 window that chatter end with ZENO "
                "(fewer impacts). Flight error: max over the flights leaving at ≥ 1e-2 of the "
                "error in t and in v⁻, v⁺ (the gap is evaluated to ~1e-14 (1 + |ωt|): that "
                "moves a flight's end by about that over ḟ₊, and its velocities by Γg times "
                "more, whatever the method); missed / spurious: "
                f"every flight of the first {FLIGHT_MEMBERS} members leaving at ≥ 1e-4, "
                "tolerance 1e-6.")
    rows += _sweep_rows()
    rows += _memory_rows()
    return "\n".join(rows)


if __name__ == "__main__":
    print(main())
