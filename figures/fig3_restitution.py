"""Fig. 3: the coefficient of restitution κ = −v_n₊ / v_n₋ versus tan β for several reliefs.

κ grows with |v_l| at fixed |v_n| (property 4°) and can pass 1; at v_l = 0 it is (4.2).
"""

from __future__ import annotations

import numpy as np

from figures._style import COLORS, figure, save, sized
from hybrid import RoughImpact
from hybrid.relief import ConstantSlope, Profile, Sawtooth, SlopeDistribution
from systems.rough_plane import impact_coefficients

E = 0.8


def main():
    """Make the figure; return the paths of its PNG and PDF."""
    tb = np.linspace(0.0, 6.0, sized(121, 13))
    cases = [
        (Sawtooth(0.5), 2, "sawtooth, tan α = 0.5 (2-D)", COLORS["analytic"], "-"),
        (ConstantSlope(0.5), 3, "constant slope tan α = 0.5, isotropic 3-D", COLORS["stable"],
         "-."),
        (SlopeDistribution.beckmann(0.5), 3, "Beckmann, roughness 0.5 (3-D)", COLORS["numeric"],
         "--"),
        (SlopeDistribution.ggx(0.5), 3, "GGX, roughness 0.5 (3-D)", "#6a4c93", ":"),
        (Profile.sinusoid(0.5), 2, "sinusoid, max slope 0.5, shading (2-D)", COLORS["shaded"],
         "-"),
    ]
    fig, ax = figure()
    for relief, dim, label, color, ls in cases:
        _, kappa = impact_coefficients(RoughImpact(relief, E), tb, dim)
        ax.plot(tb, kappa, ls, color=color, label=label)
    ax.axhline(1.0, color=COLORS["grey"], lw=0.8)
    ax.axhline(E, color=COLORS["grey"], lw=0.8, ls=":")
    ax.annotate(f"e = {E:g} (smooth)", (0.05, E), xytext=(0, 3), textcoords="offset points",
                fontsize=8, color=COLORS["grey"])
    ax.set_xlabel("tan β = |v_l| / |v_n|")
    ax.set_ylabel("coefficient of restitution κ = −v_n₊ / v_n₋")
    ax.set_xlim(0, 6)
    ax.set_title(f"Restitution grows with the tangential speed (micro-impacts e = {E:g})")
    ax.legend(loc="upper left", fontsize=8)
    return save(fig, "fig3_restitution")


if __name__ == "__main__":
    print(main())
