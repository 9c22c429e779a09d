"""Figure 5: bifurcation diagram of the ball on a vibrating table (impact phase versus Γ).

Grey: brute force — for each Γ one long run from a fixed start (the runs in parallel,
:func:`hybrid.sweep`); after a transient the impact
phases ωt mod 2π are plotted (runs that end in chattering, status ZENO or CONTACT, are kept
up to where they stopped, transient excluded). On top: the period-1 branch continued with
:func:`hybrid.continue_orbit` in both directions from Γ = 0.6 (through the fold at Γ₁ onto the
unstable sin φ < 0 branch) and the period-2 branch born at the period doubling (branch
switching); stable solid, unstable dashed; fold, period doubling marked. Restitution r = 0.8:
for r = 0.5 many brute-force runs end in chattering (docs/vibrating-table.md), with r = 0.8
the attractors survive long enough to be seen.
"""

from __future__ import annotations

from functools import partial

import numpy as np

import hybrid
from figures._style import COLORS, figure, save, sized
from systems.bouncing_ball import period_m_stability_interval, vibrating_table

R = 0.8
OMEGA = 2 * np.pi
G = 9.81
GAMMAS = (0.3, 1.45)
N_GAMMA = sized(90, 6)


def _make(gamma):
    return hybrid.PoincareMap(vibrating_table(R, gamma), hybrid.ImpactSection(0))


def _wrap(phi):
    return (phi + np.pi) % (2 * np.pi) - np.pi


def _long_run(gamma, n_impacts, transient):
    """The impact times after the transient of one long run at Γ (one point of the sweep)."""
    a = gamma * G / OMEGA**2
    traj = hybrid.simulate(vibrating_table(R, gamma), [a + 1.25], [0.0], (0.0, 400.0),
                           max_impacts=n_impacts)
    return traj.impact_times[transient:]


def brute_force(n_gamma=N_GAMMA, n_impacts=160, transient=100):
    """(Γ, phase) pairs of the impacts after the transient (the runs on all cores)."""
    gammas = np.linspace(*GAMMAS, n_gamma)
    runs = hybrid.sweep(partial(_long_run, n_impacts=n_impacts, transient=transient), gammas)
    xs = [np.full(ts.shape, gamma) for gamma, ts in zip(gammas, runs)]
    return np.concatenate(xs), np.concatenate([_wrap(OMEGA * ts) for ts in runs])


def branches():
    """The continued branches (period 1 both ways from Γ = 0.6, and its doubled child)."""
    g0 = 0.6
    phi = np.arccos(np.pi * (1 - R) / ((1 + R) * g0))
    a = g0 * G / OMEGA**2
    orb = hybrid.find_periodic_orbit(_make(g0), phi / OMEGA, [a * np.sin(phi)], [np.pi * G / OMEGA])
    max_step = sized(0.02, 0.1)
    up = hybrid.continue_orbit(_make, (g0, GAMMAS[1]), orb, switch_branches=True,
                               max_step=max_step)
    down = hybrid.continue_orbit(_make, (g0, GAMMAS[0]), orb, max_step=max_step)
    return [up, down] + up.children


def _plot_branch(ax, br, label_done):
    """Each impact of the period as a curve.

    Bifurcation points are inserted into the branch so the stable (solid) and unstable
    (dashed) pieces meet exactly there.
    """
    pts = [(p, o, bool(st)) for p, o, st in zip(br.parameters, br.orbits, br.stable)]
    for b in sorted(br.bifurcations, key=lambda b: b.index, reverse=True):
        pts.insert(b.index + 1, (b.parameter, b.orbit, None))
    n_imp = len(br.orbits[0].impacts)
    # stability of each piece [i, i+1]; contiguous pieces of one kind form one polyline
    piece = [pts[i][2] if pts[i][2] is not None else pts[i + 1][2] for i in range(len(pts) - 1)]
    for k in range(n_imp):
        run: list = []
        for i, stable in enumerate(piece + [object()]):
            if run and (i == len(piece) or stable != piece[run[0]]):
                idx = run + [run[-1] + 1]
                P = [pts[j][0] for j in idx]
                Y = [_wrap(OMEGA * pts[j][1].impacts[k].t) for j in idx]
                key = "stable" if piece[run[0]] else "unstable"
                ax.plot(P, Y, "-" if key == "stable" else "--", color=COLORS[key], lw=1.8,
                        zorder=3, label=None if key in label_done else f"continued, {key}")
                label_done.add(key)
                run = []
            if i < len(piece):
                run.append(i)


def main():
    """Make the figure; return the paths of its PNG and PDF."""
    gx, gy = brute_force()
    fig, ax = figure(figsize=(7.0, 4.4))
    ax.plot(gx, gy, ".", color=COLORS["grey"], ms=1.5, alpha=0.6, zorder=1)
    ax.plot([], [], ".", color=COLORS["grey"], label="brute force (impacts 100–160)")
    done: set = set()
    marks = {hybrid.BifurcationKind.FOLD: ("s", "fold"),
             hybrid.BifurcationKind.PERIOD_DOUBLING: ("o", "period doubling"),
             hybrid.BifurcationKind.GRAZING: ("^", "grazing"),
             hybrid.BifurcationKind.NEIMARK_SACKER: ("D", "Neimark–Sacker")}
    for br in branches():
        _plot_branch(ax, br, done)
        for b in br.bifurcations:
            m, name = marks[b.kind]
            for imp in b.orbit.impacts:
                ax.plot(b.parameter, _wrap(OMEGA * imp.t), m, color="k", ms=6, mfc="none",
                        label=None if name in done else f"{name}")
                done.add(name)
    gm, gpd = period_m_stability_interval(R, 1)
    ax.axvline(gpd, color=COLORS["analytic"], lw=0.8, ls=":",
               label=r"closed form $\Gamma_{pd}$")
    ax.set_xlim(*GAMMAS)
    ax.set_ylim(-np.pi / 2, np.pi)
    ax.set_xlabel(r"table acceleration $\Gamma = a\omega^2/g$")
    ax.set_ylabel(r"impact phase $\omega t$ mod $2\pi$ (rad)")
    ax.set_title(f"Ball on a vibrating table, Newton r = {R}")
    ax.legend(loc="lower right", fontsize=8)
    return save(fig, "fig5_bifurcation_table")


if __name__ == "__main__":
    print(main())
