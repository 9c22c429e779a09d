"""Figure 8: brute-force bifurcation diagram of the ball on a vibrating table with sticking.

Restitution r = 0.5, Γ ∈ [0.9, 8]. For each Γ one long run from a fixed start (the ball
released from rest 0.25 above the table's top at t = 0) in the engine's contact mode: a
chattering sequence is completed at its accumulation point, the ball then rides on the table
(λ = m g (1 − Γ sin ωt) ≥ 0) and lifts off where λ reaches 0, at sin ωt = 1/Γ. After a
transient (the first `TRANSIENT` impacts, at most half the run) the figure shows the impact
phases ωt mod 2π, in [−π, π), of the next `RECORD` impacts (grey), the sticking phases as
segments from the contact's start to its lift-off (a whole column when the ball rests on the
table for a whole period: Γ < 1), and the lift-off phases (red), which must lie on the
analytic curve φ = arcsin(1/Γ) (their largest deviation is printed on the figure). Also
shown: the period-1 existence boundary Γ₁ = π(1 − r)/(1 + r) (below it, down to Γ = 1, every
orbit sticks once per period) and the analytic period-1 impact phase cos φ* = Γ₁/Γ (solid
where stable, up to the period doubling Γ_pd).

Cost: the contact phases dominate (each step in contact solves the contact problem and
projects onto f = 0), so the run length is bounded both in impacts and in table periods.
"""

from __future__ import annotations

import numpy as np

import hybrid
from figures._style import COLORS, figure, save, sized
from systems.bouncing_ball import period_m_orbit, period_m_stability_interval, vibrating_table

R = 0.5
OMEGA = 2 * np.pi
G = 9.81
GAMMAS = (0.9, 8.0)
N_GAMMA = sized(300, 20)
TRANSIENT = 60     # impacts discarded...
RECORD = 100       # ...then impacts recorded
PERIODS = sized(40, 20)  # longest run, in table periods (the transient is at most half of it)
TWO_PI = 2 * np.pi


def _phase(t):
    """ωt wrapped into [−π, π).

    A sticking phase, from its accumulation point (φ < 0, typically) to its lift-off
    (0 < φ ≤ π/2), is then one segment.
    """
    return np.mod(OMEGA * np.asarray(t) + np.pi, TWO_PI) - np.pi


def run(gamma):
    """One brute-force run at Γ: impact phases, sticking intervals and lift-off phases.

    Returns
    -------
    impacts : ndarray, shape (k,)
        Impact phases after the transient.
    sticking : list of (float, float)
        Contact phases after the transient, as (start, end) times.
    lift_offs : ndarray, shape (j,)
        Phases of the lift-offs after the transient.
    """
    period = TWO_PI / OMEGA
    a = gamma * G / OMEGA**2
    traj = hybrid.simulate(vibrating_table(R, gamma, OMEGA, G), [a + 0.25], [0.0],
                           (0.0, PERIODS * period), max_impacts=TRANSIENT + RECORD)
    times = traj.impact_times
    t_cut = min(times[TRANSIENT] if times.size > TRANSIENT else np.inf,
                0.5 * PERIODS * period)
    sticking = [(max(c.t_start, t_cut), c.t_end) for c in traj.contacts if c.t_end > t_cut]
    lifts = [c.t_end for c in traj.contacts
             if c.t_end > t_cut and c.ended_by is hybrid.ContactEnd.LIFT_OFF]
    return _phase(times[times >= t_cut]), sticking, _phase(lifts)


def _sticking_segments(gamma, intervals):
    """Vertical segments (Γ, φ₀) → (Γ, φ₁) of the sticking intervals, wrapped into [−π, π)."""
    segs = []
    for t0, t1 in intervals:
        if OMEGA * (t1 - t0) >= TWO_PI:
            segs.append([(gamma, -np.pi), (gamma, np.pi)])
            continue
        p0, p1 = _phase(t0), _phase(t1)
        if p1 >= p0:
            segs.append([(gamma, p0), (gamma, p1)])
        else:  # wraps through π
            segs += [[(gamma, p0), (gamma, np.pi)], [(gamma, -np.pi), (gamma, p1)]]
    return segs


def brute_force(n_gamma=N_GAMMA):
    """Impacts (Γ, φ), sticking segments and lift-offs (Γ, φ) over the Γ grid."""
    imp, segs, lift = [], [], []
    for gamma in np.linspace(*GAMMAS, n_gamma):
        phases, sticking, lifts = run(gamma)
        imp.append(np.column_stack((np.full(phases.shape, gamma), phases)))
        lift.append(np.column_stack((np.full(lifts.shape, gamma), lifts)))
        segs += _sticking_segments(gamma, sticking)
    return np.concatenate(imp), segs, np.concatenate(lift)


def _overlays(ax):
    """Analytic lift-off curve, Γ₁ and the period-1 impact phase."""
    g1, gpd = period_m_stability_interval(R, 1)
    gam = np.linspace(1.0, GAMMAS[1], 400)
    ax.plot(gam, np.arcsin(1 / gam), color=COLORS["analytic"], lw=1.2, zorder=4,
            label=r"lift-off, closed form $\varphi = \arcsin(1/\Gamma)$")
    ax.axvline(g1, color=COLORS["analytic"], lw=0.9, ls=":", zorder=2,
               label=r"$\Gamma_1 = \pi(1-r)/(1+r)$ (period-1 orbit exists)")
    gam = np.linspace(g1 * (1 + 1e-9), GAMMAS[1], 400)
    orbits = [period_m_orbit(R, g, 1, OMEGA, G) for g in gam]
    phase = np.array([o.phase for o in orbits])
    stable = np.array([o.stable for o in orbits])
    ax.plot(gam[stable], phase[stable], color=COLORS["shaded"], lw=1.4, zorder=3,
            label=r"period-1 impact phase $\cos\varphi^* = \Gamma_1/\Gamma$, stable")
    ax.plot(gam[~stable], phase[~stable], color=COLORS["shaded"], lw=0.9, ls="--", zorder=3,
            label="... unstable")
    return g1, gpd


def main():
    """Make the figure; return the paths of its PNG and PDF."""
    from matplotlib.collections import LineCollection

    imp, segs, lift = brute_force()
    fig, ax = figure(figsize=(7.4, 5.6))
    ax.add_collection(LineCollection(segs, colors=COLORS["stable"], linewidths=0.6,
                                     alpha=0.35, zorder=1))
    ax.plot([], [], color=COLORS["stable"], lw=2, alpha=0.6, label="sticking (in contact)")
    ax.plot(imp[:, 0], imp[:, 1], ".", color=COLORS["grey"], ms=1.2, alpha=0.6, zorder=2)
    ax.plot([], [], ".", color=COLORS["grey"], label="impacts after the transient")
    ax.plot(lift[:, 0], lift[:, 1], "o", color=COLORS["numeric"], ms=2.5, mfc="none",
            mew=0.8, zorder=5, label="lift-off (located on λ = 0)")
    _overlays(ax)
    dev = np.max(np.abs(lift[:, 1] - np.arcsin(1 / lift[:, 0]))) if lift.size else np.nan
    ax.text(0.99, 0.98, f"{len(lift)} lift-offs: max |φ − arcsin(1/Γ)| = {dev:.1e}",
            transform=ax.transAxes, ha="right", va="top", fontsize=8,
            bbox={"fc": "white", "ec": "none", "alpha": 0.8})
    ax.set_xlim(*GAMMAS)
    ax.set_ylim(-np.pi, np.pi)
    ax.set_yticks((np.arange(5) - 2) * np.pi / 2,
                  [r"$-\pi$", r"$-\pi/2$", "0", r"$\pi/2$", r"$\pi$"])
    ax.set_xlabel(r"table acceleration $\Gamma = a\omega^2/g$")
    ax.set_ylabel(r"phase $\omega t$ mod $2\pi$ (in $[-\pi, \pi)$)")
    ax.set_title(f"Ball on a vibrating table with sticking, Newton r = {R}")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=2, fontsize=7.5,
              frameon=False)
    return save(fig, "fig8_table_sticking")


if __name__ == "__main__":
    print(main())
