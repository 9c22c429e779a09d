"""Fig. 4 (new): where the single-micro-impact average (2.8) stops describing compliant contact.

For each slope tan α of an explicit sawtooth and each micro-restitution e, the Kelvin–Voigt
contact is followed on the explicit profile and averaged over the impact point (exact
shading, Gauss–Legendre over the beam offset), in the rigid limit M → ∞ (each micro-impact a
smooth Newton impact with e(k); tests check that finite-M compliant impacts converge to it).
Trajectories may hit a second facet after leaving the first. Colour: relative difference
|Δv_compliant − Δv_(2.8)| / |Δv_(2.8)|; white contours: fraction of the beam with two or more
micro-impacts; black dashed: where (2.8) predicts κ = 0 (below it the averaged particle would
still move into the surface).
"""

from __future__ import annotations

import math

import numpy as np
from matplotlib.colors import LogNorm

from figures._style import figure, save, sized
from hybrid import KelvinVoigt, RoughImpact, kelvin_voigt_damping
from hybrid.relief import Profile, Sawtooth

TAN_BETAS = (0.0, 1.0)
N_ALPHA, N_E = sized((28, 24), (5, 4))
FLOOR = 1e-4


def compute(tan_beta):
    """Relative difference compliant vs (2.8) and the multi-impact fraction on a (tan α, e) grid."""
    ta = np.linspace(0.05, 2.0, N_ALPHA)
    es = np.linspace(0.04, 1.0, N_E)
    rel = np.empty((N_E, N_ALPHA))
    multi = np.empty((N_E, N_ALPHA))
    A, grad, v = np.eye(2), np.array([0.0, 1.0]), np.array([tan_beta, -1.0])
    for j, t in enumerate(ta):
        prof = Profile.sawtooth(t, nodes=10, resolution=256)
        for i, e in enumerate(es):
            avg = RoughImpact(Sawtooth(t), e)(A, grad, v) - v
            res = KelvinVoigt(kelvin_voigt_damping(e), math.inf, prof,
                              max_micro_impacts=400).contact(A, grad, v)
            rel[i, j] = np.linalg.norm(res.v_plus - v - avg) / np.linalg.norm(avg)
            multi[i, j] = res.multi_impact_fraction
    return ta, es, rel, multi


def main():
    """Make the figure; return the paths of its PNG and PDF."""
    fig, axes = figure(1, len(TAN_BETAS), figsize=(10.0, 4.2), sharey=True)
    norm = LogNorm(FLOOR, 1.0)
    for ax, tb in zip(axes, TAN_BETAS, strict=True):
        ta, es, rel, multi = compute(tb)
        im = ax.pcolormesh(ta, es, np.clip(rel, FLOOR, 1.0), norm=norm, cmap="magma_r",
                           shading="nearest")
        cs = ax.contour(ta, es, multi, levels=[0.01, 0.5, 0.99], colors="white",
                        linewidths=1.0)
        ax.clabel(cs, fmt={0.01: "1% multi", 0.5: "50%", 0.99: "99%"}, fontsize=7)
        if tb == 0.0:
            a = np.linspace(0.05, 2.0, 200)
            ek = 1 / np.cos(np.arctan(a)) ** 2 - 1  # (1 + e) cos²α = 1
            ax.plot(a, ek, "k--", lw=1.0, label="(2.8): κ = 0")
            ax.legend(loc="upper right", fontsize=8)
        ax.set_ylim(es[0], es[-1])
        ax.set_xlabel("sawtooth slope tan α")
        ax.set_title(f"tan β = {tb:g}" + (" (normal incidence)" if tb == 0 else ""))
    axes[0].set_ylabel("micro-impact restitution e = e(k)")
    cb = fig.colorbar(im, ax=axes, shrink=0.9)
    cb.set_label("|Δv compliant − Δv (2.8)| / |Δv (2.8)|")
    fig.suptitle("Compliant contact on an explicit sawtooth (M → ∞, averaged over the impact "
                 "point) versus the averaged law (2.8)", fontsize=10)
    return save(fig, "fig4_compliant_vs_averaged")


if __name__ == "__main__":
    print(main())
