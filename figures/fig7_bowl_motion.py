"""Fig. 7: a small deviation from the axis of the vibrating rough bowl decays or grows.

3-D, isotropic constant tilt tan α = 0.6, e = 0.8 (λ, κ of (4.1)–(4.2)), period-1 axial orbit,
Γ mid-band. Stable: 1/ρ = 0.6 B; unstable: 1/ρ = 1.1 B (past the flip, a transverse multiplier
below −1: the particle alternates sides of the axis). Full nonlinear simulation by the engine
from the axial orbit with a deviation x = 10⁻³ (stable) or 10⁻⁵ (unstable), v_y = 10⁻³ or 10⁻⁵;
dashed: the envelope C·|μ|ᵏ of the closed-form transverse multipliers at the impacts k (C fitted
to bound the impact states (x, y, v_x, v_y)).
"""

from __future__ import annotations

import math

import numpy as np

from figures._style import COLORS, figure, save
from hybrid import ParabolicFlow, simulate
from hybrid.relief import ConstantSlope
from systems.vibrating_bowl import (
    RoughBowl,
    centered_gamma,
    impact_parameters,
    stability_bound,
    transverse_matrix,
)

RELIEF, E, M, DIM = ConstantSlope(0.6), 0.8, 1, 3


def _run(frac, d, periods):
    lam, kappa = impact_parameters(RELIEF, E, DIM)
    B = stability_bound(lam, kappa, M)
    bowl = RoughBowl(1.0 / (frac * B), centered_gamma(kappa, M), RELIEF, E, dim=DIM)
    t0, q0, v0 = bowl.axial_guess(M)
    q0 = q0 + np.array([d, 0.0, 0.0])
    q0[-1] = bowl.amplitude * math.sin(t0) + float(bowl.shape.height(d)) + 1e-13
    v0 = v0 + np.array([0.0, d, 0.0])
    traj = simulate(bowl.system, q0, v0, (t0, t0 + periods * bowl.period),
                    flow=ParabolicFlow(max_step=bowl.period / 32))
    mu = np.linalg.eigvals(transverse_matrix(lam, kappa, M, frac * B))
    return bowl, traj, float(np.max(np.abs(mu))), lam, kappa


def main():
    """Make the figure; return the paths of its PNG and PDF."""
    fig, axes = figure(2, 2, figsize=(10.0, 7.0))
    for col, (frac, d, periods, name) in enumerate(((0.6, 1e-3, 20, "stable"),
                                                   (1.1, 1e-5, 14, "unstable"))):
        bowl, traj, radius, lam, kappa = _run(frac, d, periods)
        t = np.linspace(traj.t[0], traj.t[-1], 4000)
        q, _ = traj(t)
        ax = axes[0, col]
        ax.plot(t / bowl.period, q[:, 0], color=COLORS[name], lw=1.0, label="x(t)")
        ax.plot(t / bowl.period, q[:, 1], color=COLORS["grey"], lw=1.0, label="y(t)")
        k = np.arange(len(traj.impacts) + 1)
        tk = (traj.t[0] + k * bowl.period) / bowl.period
        dev = np.array([max(abs(imp.q[0]), abs(imp.q[1]), abs(imp.v_plus[0]),
                            abs(imp.v_plus[1])) for imp in traj.impacts])
        env = np.max(dev / radius ** k[1:]) * radius**k
        ax.plot(tk, env, "--", color=COLORS["analytic"], lw=1.0,
                label=f"∝ |μ|ᵏ, |μ| = {radius:.3f} (closed form)")
        ax.plot(tk, -env, "--", color=COLORS["analytic"], lw=1.0)
        if name == "unstable":
            ax.set_yscale("symlog", linthresh=d)
        ax.set_xlabel("t / (2π/ω)")
        ax.set_ylabel("deviation from the axis  [g/ω²]")
        ax.set_title(f"({'ab'[col]}) {name}: 1/ρ = {frac:g} B, λ = {lam:.3f}, κ = {kappa:.3f}",
                     fontsize=10)
        ax.legend(fontsize=7, loc="upper left")
        ax = axes[1, col]
        ax.plot(q[:, 0], q[:, 1], color=COLORS[name], lw=0.8)
        xs = np.array([imp.q[0] for imp in traj.impacts])
        ys = np.array([imp.q[1] for imp in traj.impacts])
        ax.plot(xs, ys, ".", color=COLORS["analytic"], ms=4, label="impacts")
        ax.plot([q[0, 0]], [q[0, 1]], "o", mfc="none", color="k", ms=5, label="start")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x  [g/ω²]")
        ax.set_ylabel("y  [g/ω²]")
        ax.set_title(f"({'cd'[col]}) top view, {name}", fontsize=10)
        ax.legend(fontsize=7)
    fig.suptitle(f"Rough bowl, 3-D, isotropic tilt tan α = 0.6, e = {E:g}, period-1 axial "
                 f"orbit, Γ = {centered_gamma(kappa, M):.3f} (mid-band)", fontsize=10)
    return save(fig, "fig7_bowl_motion")


if __name__ == "__main__":
    print(main())
