"""Reliability (issue 9): missed impacts, impact-time error, penetration, memory, bad input.

Run alone with ``python -m benchmarks.bench_reliability`` (``HYBRID_SMOKE=1``: reduced sizes).

* **Impacts** on the vibrating table: the chaotic runs of ``tests/test_engine.py``, the
  chattering reproducer of issue 9 item 1, a long chaotic run and random tables (the property
  test's draw). Every free flight (two consecutive impacts with no contact phase between them)
  is compared with the exact parabola from the recorded post-impact state
  (:func:`systems.bouncing_ball.exact_table_impacts`): a recorded impact later than the exact
  one by more than 1e-7 s is *missed* (flown through), earlier (or an impact whose exact flight
  never comes back) is *spurious*. The impact-time error Δt = t_recorded − t_exact is given in
  ulps of t (brisk landings) and in units of the time's resolution (all landings). The
  penetration is the deepest sample of the dense output (:func:`penetration`), in m and in
  units of the resolution of f.
* **Memory**: a ball launched at 2000 m/s (two flights of 408 s and 204 s) on the fixed floor
  and on the table at rest (period 1, guard spacing T/8): peak traced memory (tracemalloc),
  memory still held after the trajectory is dropped, and wall time (without tracemalloc).
* **Bad input**: the census of ``tests/test_bad_input.py`` and the unusable files of
  ``tests/test_io.py``, run through pytest (needs the dev extra): cases that get a
  ValueError/TypeError naming the argument (or the file).
"""

from __future__ import annotations

import contextlib
import gc
import io
import json
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

import hybrid
from benchmarks import SMOKE
from systems import bouncing_ball as bb

G, OMEGA = 9.81, 2 * np.pi
#: a recorded impact this far (s) from the exact one is a missed or a spurious impact
MISS_TOL = 1e-7
#: landings at least this brisk (relative speed, m/s) enter the impact-time error in ulps of t
#: (slower ones are located to the gap's round-off over their speed, no better)
BRISK = 0.1


# ------------------------------------------------------------------ impacts on the table
def flight_deviations(traj, r, gamma):
    """Each free flight of a table run: t_recorded − t_exact, t_recorded, |ḟ₋|.

    Each of shape (k,); |ḟ₋| is the exact relative landing speed.
    NaN where the exact flight from the recorded post-impact state never comes back.
    """
    a = gamma * G / OMEGA**2
    imps = [i for i in traj.impacts if i.kind is not hybrid.ImpactKind.GRAZING]
    spans = np.array([(c.t_start, c.t_end) for c in traj.contacts]).reshape(-1, 2)
    dev, at, speed = [], [], []
    for first, second in zip(imps, imps[1:]):
        if np.any((first.t <= spans[:, 1]) & (spans[:, 0] <= second.t)):
            continue  # a contact phase in between: not a free flight
        t_exact, w_minus, _ = bb.exact_table_impacts(r, gamma, first.t,
                                                     a * np.sin(OMEGA * first.t),
                                                     first.v_plus[0], 1)
        if t_exact.size:
            dev.append(second.t - t_exact[0])
            speed.append(abs(w_minus[0] - a * OMEGA * np.cos(OMEGA * t_exact[0])))
        else:
            dev.append(np.nan)
            speed.append(np.nan)
        at.append(second.t)
    return np.array(dev), np.array(at), np.array(speed)


def penetration(traj, r, gamma):
    """The deepest sample of a table run's dense output: (min f [m], min f / resolution).

    Sampled uniformly and, in each interval between impacts and contact ends, at 64 even and
    64 geometric points from its start (where a flight leaves the table). The resolution of
    f at a sample is |ḟ|·ulp(t) + 4ε(|q| + a(1 + ω|t|)): the time's round-off times the
    speed, and that of q − a sin ωt. Below it, f has no sign.
    """
    a = gamma * G / OMEGA**2
    ends = [c.t_end for c in traj.contacts] + list(traj.impact_times)
    edges = np.unique(np.concatenate(([traj.t[0]], ends, [traj.t[-1]])))
    grids = [np.linspace(traj.t[0], traj.t[-1], 20_000)]
    for lo, hi in zip(edges, edges[1:]):
        grids += [np.linspace(lo, hi, 64), lo + np.geomspace(1e-9, 1.0, 64) * (hi - lo)]
    deepest, relative = np.inf, np.inf
    for chunk in np.array_split(np.concatenate(grids), max(1, len(grids) // 2000)):
        q, v = traj(chunk)
        f = q[:, 0] - a * np.sin(OMEGA * chunk)
        fdot = v[:, 0] - a * OMEGA * np.cos(OMEGA * chunk)
        eps = np.finfo(float).eps
        res = np.abs(fdot) * np.spacing(np.abs(chunk)) + 4 * eps * (
            np.abs(q[:, 0]) + a * (1 + OMEGA * np.abs(chunk)))
        deepest = min(deepest, float(np.min(f)))
        relative = min(relative, float(np.min(f / res)))
    return deepest, relative


def _table_run(label, r, gamma, t0, z0, v0, n, t_end):
    """One run's raw figures: its flights' deviations, times and landing speeds, and more."""
    system = bb.vibrating_table(r, gamma)
    start = time.perf_counter()
    traj = hybrid.simulate(system, [z0], [v0], (t0, t_end), max_impacts=n)
    seconds = time.perf_counter() - start
    dev, at, speed = flight_deviations(traj, r, gamma)
    a = gamma * G / OMEGA**2
    # resolution of an impact time: ulp(t), and the round-off of the gap, a·ulp(ωt) from the
    # table's sin ωt, over the landing speed
    resolution = np.spacing(np.abs(at)) + a * np.spacing(OMEGA * np.abs(at)) / speed
    return {"label": label, "impacts": len(traj.impacts), "contacts": len(traj.contacts),
            "seconds": seconds, "dev": dev, "at": at, "speed": speed, "res": resolution,
            "penetration": penetration(traj, r, gamma)}


def _summary(label, runs):
    """A table row over `runs` (their flights pooled)."""
    dev, at, speed, res = (np.concatenate([run[k] for run in runs])
                           for k in ("dev", "at", "speed", "res"))
    ok = np.isfinite(dev)
    brisk = ok & (speed >= BRISK)
    missed, spurious = int(np.sum(dev[ok] > MISS_TOL)), int(np.sum(dev[ok] < -MISS_TOL))
    spurious += int(np.sum(~ok))

    def spread(x):
        return "/".join(f"{v:.0f}" for v in np.percentile(x, [50, 99, 100])) if x.size else "–"
    cells = [label, f"{sum(run['impacts'] for run in runs):,}", f"{dev.size:,}",
             f"{missed} / {spurious}",
             spread(np.abs(dev[brisk]) / np.spacing(np.abs(at[brisk]))),
             spread(np.abs(dev[ok]) / res[ok]),
             f"{min(run['penetration'][0] for run in runs):.1e} / "
             f"{min(run['penetration'][1] for run in runs):.1f}",
             f"{sum(run['contacts'] for run in runs)}",
             f"{sum(run['seconds'] for run in runs):.1f}"]
    return "| " + " | ".join(cells) + " |", (dev.size, missed, spurious)


def table_runs():
    """The table runs: (label, r, Γ, t0, z0, v0, max_impacts, t_end)."""
    small = SMOKE
    runs = [(f"tests: r={r}, Γ={g}", r, g, 0.0, 0.05, w, 60 if small else n, 1e4)
            for r, g, w, n in [(0.5, 3.2, 3.0, 600), (0.5, 6.0, 2.0, 300), (0.8, 5.0, 1.0, 400)]]
    runs.append(("issue 9 item 1 (chattering)", 0.24129589050267924, 2.8455185427628944,
                 0.051081219356087684, 0.35827706213125066, 0.0, 150, 1e4))
    if not small:
        runs.append(("long chaotic run: r=0.8, Γ=5.0", 0.8, 5.0, 0.0, 0.05, 1.0, 100_000, 1e7))
    rng = np.random.default_rng(9)
    for k in range(3 if small else 200):
        r, gamma = rng.uniform(0.1, 0.95), rng.uniform(0.5, 8.0)
        a = gamma * G / OMEGA**2
        t0 = rng.uniform(0.0, 1.0)
        z0 = a * np.sin(OMEGA * t0) + rng.uniform(0.0, 1.0)
        runs.append((f"random {k}", r, gamma, t0, z0, rng.uniform(-3.0, 3.0), 150, t0 + 30))
    return runs


def _impact_table():
    runs = [_table_run(*run) for run in table_runs()]
    named = [run for run in runs if not run["label"].startswith("random")]
    randoms = [run for run in runs if run["label"].startswith("random")]
    out = ["| run | impacts | free flights checked | missed / spurious | abs(Δt) / ulp(t), "
           f"landings ≥ {BRISK} m/s: median/99th pct/max | abs(Δt) / resolution, all landings: "
           "median/99th pct/max | min gap of dense output [m] / [resolutions] | contact phases | "
           "run [s] |",
           "|---|---|---|---|---|---|---|---|---|"]
    for run in named:
        out.append(_summary(run["label"], [run])[0])
    if randoms:
        out.append(_summary(f"{len(randoms)} random tables (r ∈ [0.1, 0.95], Γ ∈ [0.5, 8], "
                            "30 s or 150 impacts)", randoms)[0])
    flights, missed, spurious = _summary("all", runs)[1]
    out += ["", f"In all: {sum(run['impacts'] for run in runs):,} impacts, {flights:,} free "
            f"flights checked, {missed} missed, {spurious} spurious; deepest sample of the "
            f"dense output {min(run['penetration'][0] for run in runs):.1e} m, "
            f"{min(run['penetration'][1] for run in runs):.1f} resolutions of f (the "
            "resolution of f: |ḟ|·ulp(t) + 4ε(|q| + a(1 + ω|t|))). Δt = t_recorded − "
            "t_exact; resolution = ulp(t) + a·ulp(ωt)/|ḟ₋|: the round-off of t and that of "
            "the gap (the table's a sin ωt) over the landing speed — no method locates a slow "
            "landing more sharply than the gap is computed."]
    return "\n".join(out)


# ------------------------------------------------------------------ memory
LAUNCH_SYSTEMS = {"fixed floor": lambda: bb.fixed_floor(0.5),
                  "table at rest (period 1: guard spacing T/8)":
                      lambda: bb.vibrating_table(0.5, 0.0)}


def _launch(system, spacing=None):
    v, e = 2000.0, 0.5
    t2 = 2 * v / G * (1 + e)
    options = hybrid.EngineOptions(sample_spacing=spacing)
    return hybrid.simulate(system, [0.0], [v], (0.0, t2 + e * e * v / G), options=options)


def launch_figures(name, spacing=None) -> dict:
    """Peak and held memory of the 2000 m/s launch, then its wall time (without tracemalloc).

    Meant for a fresh process (see :func:`_memory_row`): the first run fills the engine's
    bounded caches, which count in `held`.
    """
    system = LAUNCH_SYSTEMS[name]()
    gc.collect()
    tracemalloc.start()
    traj = _launch(system, spacing)
    impacts = len(traj.impacts)
    peak = tracemalloc.get_traced_memory()[1]
    del traj
    gc.collect()
    held = tracemalloc.get_traced_memory()[0]
    tracemalloc.stop()
    start = time.perf_counter()
    _launch(system, spacing)
    return {"impacts": impacts, "peak": peak, "held": held,
            "seconds": time.perf_counter() - start}


def _memory_row(name, spacing=None):
    """One row, measured in a fresh interpreter (so the caches start empty)."""
    root = Path(__file__).resolve().parent.parent
    code = ("import json; from benchmarks.bench_reliability import launch_figures; "
            f"print(json.dumps(launch_figures({name!r}, {spacing!r})))")
    out = subprocess.run([sys.executable, "-c", code], cwd=root, capture_output=True,
                         text=True, check=True).stdout
    f = json.loads(out.strip().splitlines()[-1])
    return (f"| {name} | {'default' if spacing is None else spacing} | {f['impacts']} | "
            f"{f['peak'] / 1e6:.2f} | {f['held'] / 1e6:.2f} | {f['seconds']:.2f} |")


def _memory_table():
    out = ["| 2000 m/s launch on | sample_spacing [s] | impacts | peak memory [MB] | held "
           "after the run, caches included [MB] | run [s] |", "|---|---|---|---|---|---|"]
    for name in LAUNCH_SYSTEMS:
        out.append(_memory_row(name))
    for spacing in () if SMOKE else (1e-2, 1e-3):
        out.append(_memory_row("fixed floor", spacing))
    return "\n".join(out)


# ------------------------------------------------------------------ bad input
class _Outcomes:
    """A pytest plugin that counts the outcomes of the tests it sees."""

    def __init__(self):
        self.counts: dict[str, int] = {}

    def pytest_runtest_logreport(self, report):
        if report.when == "call" or (report.when == "setup" and report.outcome != "passed"):
            key = "xfailed" if hasattr(report, "wasxfail") else report.outcome
            self.counts[key] = self.counts.get(key, 0) + 1


CENSUS = ("tests/test_bad_input.py",
          "tests/test_io.py::test_unusable_file_is_one_clear_error_naming_it",
          "tests/test_io.py::test_path_that_is_not_a_file_is_named",
          "tests/test_io.py::test_path_of_the_wrong_type_is_named")


def _census():
    try:
        import pytest
    except ImportError:  # `make bench` runs with the core dependencies only
        return "Bad-input census: not run (pytest is in the dev extra)."
    root = Path(__file__).resolve().parent.parent
    plugin = _Outcomes()
    with contextlib.redirect_stdout(io.StringIO()):
        pytest.main(["-q", "-p", "no:cacheprovider", "-o", "addopts=",
                     *(str(root / c) for c in CENSUS)], plugins=[plugin])
    c = plugin.counts
    total = sum(c.values())
    return (f"Bad-input census ({total} cases: every public constructor and function with "
            f"wrong types, shapes, NaN, out-of-range values, booleans, strings; corrupt, "
            f"truncated and foreign files): {c.get('passed', 0)} a ValueError/TypeError naming "
            f"the argument or the file, {c.get('failed', 0)} not, {c.get('xfailed', 0)} "
            "known (xfail).")


def main() -> str:
    """The markdown tables of the reliability figures."""
    return "\n\n".join((_impact_table(), _memory_table(), _census()))


if __name__ == "__main__":
    print(main())
