"""Fig. 1: the coefficient of impact friction μ (3.1) versus tan β.

Continuous curve: the closed form for the sawtooth |g′| = tan α; markers: (2.8) evaluated
numerically by :class:`hybrid.RoughImpact`; broken curve: a C¹ profile with shading (a sinusoid
with the same largest slope), where grazing trajectories reach only the crests.
"""

from __future__ import annotations

import numpy as np

from figures._style import COLORS, figure, save, sized
from hybrid import RoughImpact
from hybrid.relief import Profile, Sawtooth
from systems.rough_plane import impact_coefficients

TAN_ALPHA = 1.0
E = 0.5  # μ does not depend on e: (1 + e) cancels in (3.1)


def mu_sawtooth(ta, tb):
    """μ of (3.1) for the sawtooth in closed form (both regimes, docs/rough-impact.md)."""
    return np.where(tb < 1 / ta, 2 * ta ** 2 * tb / (ta ** 2 * tb ** 2 + 1), ta)


def main():
    """Make the figure; return the paths of its PNG and PDF."""
    tb = np.linspace(0.0, 6.0, sized(601, 61))
    fig, ax = figure()
    ax.plot(tb, mu_sawtooth(TAN_ALPHA, tb), color=COLORS["analytic"],
            label=f"sawtooth, tan α = {TAN_ALPHA:g}: closed form (3.1)")
    tb_m = np.linspace(0.0, 6.0, sized(25, 7))
    mu_m, _ = impact_coefficients(RoughImpact(Sawtooth(TAN_ALPHA), E), tb_m)
    ax.plot(tb_m, mu_m, "o", ms=4.5, mfc="none", color=COLORS["numeric"],
            label=f"sawtooth: (2.8) evaluated numerically (e = {E:g})")
    tb_s = np.linspace(0.0, 6.0, sized(241, 25))
    prof = Profile.sinusoid(TAN_ALPHA)
    mu_s, _ = impact_coefficients(RoughImpact(prof, E), tb_s)
    ax.plot(tb_s, mu_s, "--", color=COLORS["shaded"],
            label=f"sinusoid, max slope {TAN_ALPHA:g}, exact shading (e = {E:g})")
    ax.axvline(1 / TAN_ALPHA, color=COLORS["grey"], lw=0.8, ls=":")
    ax.annotate("β = π/2 − α", (1 / TAN_ALPHA, 0.05), xytext=(4, 0), textcoords="offset points",
                color=COLORS["grey"], fontsize=8)
    ax.set_xlabel("tan β = |v_l| / |v_n|")
    ax.set_ylabel("coefficient of impact friction μ = |Δv_l| / |Δv_n|")
    ax.set_xlim(0, 6)
    ax.set_ylim(0, 1.1 * TAN_ALPHA)
    ax.set_title("Impact friction is an output: μ depends on the angle of attack")
    ax.legend(loc="lower right")
    return save(fig, "fig1_friction_coefficient")


if __name__ == "__main__":
    print(main())
