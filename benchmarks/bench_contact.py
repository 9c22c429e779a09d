"""The contact mode's cost: a long run on the table with sticking phases; contact vs flight.

1. A long run: r = 0.5, Γ = 1.02 (below Γ₁ = π(1 − r)/(1 + r): the ball lifts off at
   sin ωt = 1/Γ, returns, chatters and sticks once every period), started on the table
   moving with it, over `LONG_PERIODS` table periods: impacts, contact phases, the fraction
   of the time spent in contact, CPU time per table period, and the largest deviation of the
   lift-off phases from arcsin(1/Γ) over the whole run (the accuracy kept over a long run).
2. Contact against flight over the same span (`SPAN_PERIODS` periods), in the same run: the
   ball resting on the table all the time (Γ = 0.5 < 1, started on it: one contact, no
   impact) against the period-1 bouncing orbit (Γ = 1.3, started on the analytic orbit:
   one impact per period, never in contact); CPU time per period and their ratio.
3. The same motion (`CHUNK` periods from the table, moving with it) started at t = 0 and
   `SHIFT` periods later: the cost per period depends on the time t itself.
"""

from __future__ import annotations

import time

import numpy as np

import hybrid
from benchmarks import SMOKE, best_cpu
from systems.bouncing_ball import period_m_orbit, vibrating_table

R = 0.5
G, OMEGA = 9.81, 2 * np.pi
PERIOD = 2 * np.pi / OMEGA
LONG_GAMMA = 1.02
LONG_PERIODS = 100 if SMOKE else 10_000
LONG_BUDGET = 900.0  # CPU seconds: the long run stops after the chunk that exceeds it
CHUNK = 10           # periods per chunk of the long run
SHIFT = 30 if SMOKE else 300  # a later start of the same motion, in periods
SPAN_PERIODS = 10 if SMOKE else 100


def resting_start(gamma, periods):
    """A run over `periods` table periods starting on the table, moving with it.

    At t = 0 the ball is at height 0 with the table's velocity aω, so ḟ = 0 exactly and
    λ = m g > 0: a direct contact.
    """
    a = gamma * G / OMEGA**2
    return hybrid.simulate(vibrating_table(R, gamma, OMEGA, G), [0.0], [a * OMEGA],
                           (0.0, periods * PERIOD))


def period_one_start(gamma, periods):
    """A run starting on the analytic period-1 orbit (just after its impact)."""
    o = period_m_orbit(R, gamma, 1, OMEGA, G)
    return hybrid.simulate(vibrating_table(R, gamma, OMEGA, G), [o.height], [o.v_plus],
                           (o.t, o.t + periods * PERIOD))


def _contact_time(traj) -> float:
    return float(sum(c.t_end - c.t_start for c in traj.contacts))


def long_run() -> str:
    """The table rows of the long run with a sticking phase every period.

    The run is made of consecutive chunks of `CHUNK` periods, each continuing from the state
    (and the time) where the previous one ended, so that the cost per period can be followed
    along the run and the run stopped after `LONG_BUDGET` seconds of CPU time.
    """
    system = vibrating_table(R, LONG_GAMMA, OMEGA, G)
    a = LONG_GAMMA * G / OMEGA**2
    t, q, v = 0.0, np.array([0.0]), np.array([a * OMEGA])  # on the table, moving with it
    chunk_cpu, impacts, contacts, lifts, in_contact = [], 0, 0, [], 0.0
    begin = time.process_time()
    while len(chunk_cpu) * CHUNK < LONG_PERIODS and time.process_time() - begin < LONG_BUDGET:
        cpu, traj = best_cpu(hybrid.simulate, system, q, v, (t, t + CHUNK * PERIOD))
        if traj.status is not hybrid.Status.COMPLETED:
            raise RuntimeError(f"the long run stopped with {traj.status} at t={traj.t[-1]}")
        chunk_cpu.append(cpu)
        impacts += len(traj.impacts)
        contacts += sum(1 for c in traj.contacts  # not the continuation of the last chunk's
                        if not (c.t_start == t and c.entered_by is hybrid.ContactStart.DIRECT
                                and len(chunk_cpu) > 1))
        lifts += [c.t_end for c in traj.contacts if c.ended_by is hybrid.ContactEnd.LIFT_OFF]
        in_contact += _contact_time(traj)
        t = traj.t[-1]
        q, v = traj(t)
    periods = len(chunk_cpu) * CHUNK
    dev = np.max(np.abs(np.mod(OMEGA * np.array(lifts), 2 * np.pi) - np.arcsin(1 / LONG_GAMMA)))
    total = sum(chunk_cpu)
    row = (f"| {R}, {LONG_GAMMA} | {periods:,} of {LONG_PERIODS:,} | {impacts:,} | "
           f"{contacts:,} | {len(lifts):,} | {in_contact / (periods * PERIOD):.1%} | "
           f"{total:.1f} | {1e3 * total / periods:.1f} | {dev:.1e} |")
    per = 1e3 * np.array(chunk_cpu) / CHUNK
    tenth = max(len(per) // 10, 1)
    return (row + f"\n\nCPU per period [ms], chunks of {CHUNK} periods: median of the first "
            f"tenth of the run {np.median(per[:tenth]):.0f}, of the last tenth "
            f"{np.median(per[-tenth:]):.0f}; least {per.min():.0f}, most {per.max():.0f}.")


def contact_vs_flight(repeat: int) -> str:
    """The table row of resting (contact) against the period-1 orbit (flight)."""
    t_rest, rest = best_cpu(resting_start, 0.5, SPAN_PERIODS, repeat=repeat)
    t_fly, fly = best_cpu(period_one_start, 1.3, SPAN_PERIODS, repeat=repeat)
    span = SPAN_PERIODS * PERIOD
    cells = [f"{_contact_time(run) / span:.0%}, {len(run.impacts)}, "
             f"{len(run.t) / SPAN_PERIODS:.0f}" for run in (rest, fly)]
    return (f"| {SPAN_PERIODS} | {cells[0]} | {cells[1]} | "
            f"{1e3 * t_rest / SPAN_PERIODS:.2f} | {1e3 * t_fly / SPAN_PERIODS:.2f} | "
            f"{t_rest / t_fly:.1f} |")


def time_origin() -> str:
    """The table row of the same motion started at t = 0 and `SHIFT` periods later."""
    cells = []
    for start in (0, SHIFT):
        a = LONG_GAMMA * G / OMEGA**2
        t0 = start * PERIOD
        system = vibrating_table(R, LONG_GAMMA, OMEGA, G)
        cpu, traj = best_cpu(hybrid.simulate, system, [a * np.sin(OMEGA * t0)],
                             [a * OMEGA * np.cos(OMEGA * t0)], (t0, t0 + CHUNK * PERIOD))
        cells.append((1e3 * cpu / CHUNK, len(traj.impacts), len(traj.contacts)))
    (c0, i0, k0), (c1, i1, k1) = cells
    return (f"| {R}, {LONG_GAMMA} | {CHUNK} | {i0} / {i1} | {k0} / {k1} | {c0:.0f} | {c1:.0f} | "
            f"{c1 / c0:.1f} |")


def main(repeat: int = 1 if SMOKE else 3) -> str:
    """The markdown tables of the contact mode's cost."""
    rows = ["| r, Γ | table periods run | impacts | contacts | lift-offs | time in contact "
            "| CPU [s] | CPU per period [ms] | max abs(φ_lift − arcsin(1/Γ)) |",
            "|---|---|---|---|---|---|---|---|---|", long_run(), "",
            "| periods | resting (Γ = 0.5): in contact, impacts, stored points per period "
            "| period-1 orbit (Γ = 1.3): the same | resting: CPU per period [ms] "
            "| period-1: CPU per period [ms] | contact / flight |",
            "|---|---|---|---|---|---|", contact_vs_flight(repeat), "",
            f"| r, Γ | periods | impacts (t₀ = 0 / {SHIFT} periods) | contacts (the same) "
            f"| CPU per period from t₀ = 0 [ms] | from t₀ = {SHIFT} periods [ms] | ratio |",
            "|---|---|---|---|---|---|---|", time_origin(), "",
            f"CPU (process) time; the long run once (stopped after {LONG_BUDGET:.0f} s of CPU), "
            f"the comparison best of {repeat}; both runs of the comparison in the same process, "
            "so their ratio is what matters."]
    return "\n".join(rows)


if __name__ == "__main__":
    print(main())
