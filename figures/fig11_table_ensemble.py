"""Figure 10: the ball on the vibrating table at scale, on the ensemble path.

Restitution r = 0.8. (a) Brute-force bifurcation diagram: for each Γ an ensemble of
`MEMBERS` random starts (:func:`hybrid.simulate_ensemble` with the exact parabolic flights),
the impact phases ωt mod 2π of the last `RECORD` of `IMPACTS` impacts of every member (grey),
so coexisting attractors show side by side (a member whose impacts accumulate ends with
status ZENO, the ensemble has no contact mode: it adds nothing after that); on top the
analytic period-m orbits cos φ* = πm(1 − r)/((1 + r)Γ) (m = 1, 2), solid where stable
(Γ_m < Γ < Γ_pd). (b) Basins of attraction at Γ = 0.9, where the period-1 and period-2 (one
impact every two periods) orbits are both stable and the ball can also come to rest on the
table (Γ < 1): a grid of starts at t = 0 (height above the table, velocity), each member
classified by its last flights (all one table period: period 1; all two: period 2; status
ZENO: chattering to rest; anything else: not settled). The ensembles of each panel run in
parallel (:func:`hybrid.sweep`); the time each took is in its title.
"""

from __future__ import annotations

import time

import numpy as np
from matplotlib.colors import ListedColormap

import hybrid
from figures._style import COLORS, figure, save, sized
from systems.bouncing_ball import period_m_stability_interval, vibrating_table

R = 0.8
OMEGA = 2 * np.pi
G = 9.81
T = 2 * np.pi / OMEGA
GAMMAS = (0.3, 2.0)
N_GAMMA = sized(120, 8)
MEMBERS = sized(48, 8)
IMPACTS = sized(200, 60)
RECORD = sized(80, 20)
BASIN_GAMMA = 0.9
BASIN_GRID = sized(200, 16)
BASIN_IMPACTS = sized(150, 60)
SETTLED = 6  # flights that must repeat for a member to count as settled
FLOW = hybrid.ParabolicFlow()


def _wrap(phi):
    return (phi + np.pi) % (2 * np.pi) - np.pi


def _bifurcation_point(gamma):
    """(impact phases of the last RECORD impacts of every member, impacts done) at Γ."""
    rng = np.random.default_rng(int(gamma * 1e6))
    a = gamma * G / OMEGA**2
    q0 = (a + rng.uniform(0.05, 5.0, MEMBERS))[:, None]
    v0 = rng.uniform(-2.0, 8.0, MEMBERS)[:, None]
    ens = hybrid.simulate_ensemble(vibrating_table(R, gamma), q0, v0, (0.0, 1e4),
                                   max_impacts=IMPACTS, flow=FLOW)
    last = ens.t[:, IMPACTS - RECORD:]
    return _wrap(OMEGA * last[np.isfinite(last)]), int(ens.count.sum())


def bifurcation():
    """Γ and phase of every recorded impact, the impacts computed and the wall time."""
    gammas = np.linspace(*GAMMAS, N_GAMMA)
    t0 = time.perf_counter()
    out = hybrid.sweep(_bifurcation_point, gammas)
    wall = time.perf_counter() - t0
    xs = np.concatenate([np.full(ph.shape, g) for g, (ph, _) in zip(gammas, out)])
    ys = np.concatenate([ph for ph, _ in out])
    return xs, ys, sum(n for _, n in out), wall


def _classify(ens) -> np.ndarray:
    """0: period 1, 1: period 2 (one impact per two periods), 2: chattering to rest, 3: other."""
    kind = np.full(len(ens), 3)
    for i in range(len(ens)):
        k = ens.count[i]
        if ens.status[i] is hybrid.Status.ZENO:
            kind[i] = 2
        elif k > SETTLED:
            flights = np.diff(ens.t[i, k - SETTLED - 1:k]) / T
            for m in (1, 2):
                if np.all(np.abs(flights - m) < 1e-6):
                    kind[i] = m - 1
    return kind


def _basin_chunk(starts):
    """The classes of the starts (rows (height, velocity)) of one chunk of the basin grid."""
    system = vibrating_table(R, BASIN_GAMMA)
    ens = hybrid.simulate_ensemble(system, starts[:, :1], starts[:, 1:], (0.0, 1e4),
                                   max_impacts=BASIN_IMPACTS, flow=FLOW)
    return _classify(ens), int(ens.count.sum())


def basins():
    """Heights, velocities, classes (grid), impacts computed and wall time of panel (b)."""
    z = np.linspace(0.01, 6.0, BASIN_GRID)
    w = np.linspace(-8.0, 8.0, BASIN_GRID)
    Z, W = np.meshgrid(z, w)
    starts = np.column_stack((Z.ravel(), W.ravel()))
    t0 = time.perf_counter()
    out = hybrid.sweep(_basin_chunk, np.array_split(starts, 2 * 4))
    wall = time.perf_counter() - t0
    kind = np.concatenate([k for k, _ in out]).reshape(Z.shape)
    return z, w, kind, sum(n for _, n in out), wall


def _analytic(ax):
    for m, style in ((1, "-"), (2, "--")):
        gm, gpd = period_m_stability_interval(R, m)
        g = np.linspace(max(gm * 1.0001, GAMMAS[0]), GAMMAS[1], 400)
        phi = np.arccos(gm / g)
        for stable, lw in ((g < gpd, 1.6), (g >= gpd, 0.7)):
            ax.plot(np.where(stable, g, np.nan), phi, style, color=COLORS["analytic"], lw=lw,
                    label=f"period {m}, analytic (stable)" if lw > 1 else None)


def main():
    """Make the figure; return the paths of its PNG and PDF."""
    gx, gy, n_bif, wall_bif = bifurcation()
    z, w, kind, n_basin, wall_basin = basins()
    fig, (ax, bx) = figure(1, 2, figsize=(12.0, 4.8))
    ax.plot(gx, gy, ".", color=COLORS["grey"], ms=0.8, alpha=0.4, zorder=1, rasterized=True)
    ax.plot([], [], ".", color=COLORS["grey"], label=f"ensembles, impacts "
            f"{IMPACTS - RECORD}–{IMPACTS}")
    _analytic(ax)
    ax.set_xlim(*GAMMAS)
    ax.set_ylim(-np.pi, np.pi)
    ax.set_xlabel(r"table acceleration $\Gamma = a\omega^2/g$")
    ax.set_ylabel(r"impact phase $\omega t$ mod $2\pi$ (rad)")
    ax.set_title(f"(a) {N_GAMMA} Γ × {MEMBERS} starts: {n_bif:,} impacts in {wall_bif:.1f} s",
                 fontsize=10)
    ax.legend(loc="lower right", fontsize=8)
    colors = [COLORS["stable"], COLORS["shaded"], COLORS["grey"], "white"]
    bx.pcolormesh(z, w, kind, cmap=ListedColormap(colors), vmin=-0.5, vmax=3.5,
                  shading="nearest", rasterized=True)
    for c, name in zip(colors, ("period 1", "period 2 (every 2 periods)", "chattering to rest",
                                "not settled")):
        bx.plot([], [], "s", color=c, mec="k", mew=0.3, label=name)
    bx.set_xlabel("start height above the table at t = 0")
    bx.set_ylabel("start velocity")
    bx.set_title(f"(b) basins at Γ = {BASIN_GAMMA}: {kind.size:,} starts, {n_basin:,} impacts "
                 f"in {wall_basin:.1f} s", fontsize=10)
    bx.legend(loc="upper right", fontsize=8, framealpha=0.9)
    fig.suptitle(f"Ball on a vibrating table at scale (Newton r = {R}): "
                 "hybrid.simulate_ensemble with exact parabolic flights, hybrid.sweep on all "
                 "cores", fontsize=10)
    return save(fig, "fig11_table_ensemble")


if __name__ == "__main__":
    print(main())
