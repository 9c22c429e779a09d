"""Fig. 2: shading on a C¹ profile. A beam at grazing incidence reaches only the crests.

The reached pieces come from :meth:`hybrid.relief.Profile.visible_intervals` (exact shading by
ray casting); a few trajectories of the beam are drawn up to their first hit.
"""

from __future__ import annotations

import math

import numpy as np

from figures._style import COLORS, figure, save
from hybrid.relief import Profile

MAX_SLOPE = 1.0
TAN_BETA = 4.0
PERIODS = 3


def main():
    """Make the figure; return the paths of its PNG and PDF."""
    prof = Profile.sinusoid(MAX_SLOPE)
    L = prof.period
    x = np.linspace(0, PERIODS * L, 1200)
    fig, ax = figure(figsize=(7.0, 2.5))
    ax.fill_between(x, prof.height(x), -0.3, color="#e6e6e6", lw=0)
    ax.plot(x, prof.height(x), color=COLORS["grey"], lw=1.2,
            label="profile (shaded or facing away)")
    vis = prof.visible_intervals(TAN_BETA)
    first = True
    for k in range(-1, PERIODS + 1):
        for a, b in vis:
            xs = np.linspace(a, b, 100) + k * L
            keep = (xs >= 0) & (xs <= PERIODS * L)
            if keep.any():
                ax.plot(xs[keep], prof.height(xs[keep]), color=COLORS["numeric"], lw=3,
                        label="reached by the beam" if first else None)
                first = False
    # a few beam trajectories, each to its first hit
    xh, _ = prof.hit_points(TAN_BETA)
    d = np.array([math.sin(math.atan(TAN_BETA)), -math.cos(math.atan(TAN_BETA))])
    top = 0.32
    for k in range(PERIODS):
        for xi in xh[:: max(1, len(xh) // 4)]:
            xe = xi + k * L
            ye = prof.height(np.array([xe]))[0]
            s = (top - ye) / -d[1]
            xs = xe - s * d[0]
            ax.plot([xs, xe], [top, ye], color=COLORS["analytic"], lw=0.7, alpha=0.8)
            ax.annotate("", (xe, ye), xytext=(xe - 0.06 * d[0] / -d[1] * 1, ye + 0.06),
                        arrowprops=dict(arrowstyle="->", color=COLORS["analytic"], lw=0.7))
    ax.plot([], [], color=COLORS["analytic"], lw=0.7, label=f"beam, tan β = {TAN_BETA:g}")
    ax.set_xlim(0, PERIODS * L)
    ax.set_ylim(-0.3, 0.36)
    ax.set_aspect("equal")
    ax.set_xlabel("x₁ (periods)")
    ax.set_ylabel("x₂ = g(x₁)")
    ax.set_title(f"Shading: sinusoid with max slope {MAX_SLOPE:g}, grazing beam tan β = "
                 f"{TAN_BETA:g}")
    ax.legend(loc="lower left", fontsize=8, ncol=3)
    return save(fig, "fig2_shading")


if __name__ == "__main__":
    print(main())
