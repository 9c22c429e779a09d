"""Fig. 6: stability of the axial periodic motion on a vibrating rough bowl, eq. (4.3).

The axial period-m orbit is transversally stable iff 0 < 1/ρ < B, B = (2 − λ)(1 + κ) /
(2π²m²(1 + κ − λ)) (ρ in units of g/ω²), with λ, κ of (4.1)–(4.2). Curves: B from the relief's
moments. Markers: the 1/ρ where the full numerical monodromy of the 2-D or 3-D system loses a
transverse multiplier through −1 (:func:`systems.vibrating_bowl.critical_curvature`), the
points of each curve in parallel (:func:`hybrid.sweep`). Γ is set per (κ, m) in the middle
of the vertical stable band, where the vertical multipliers are ±iκ:
Γ = √(Γ_m² + ((1 + κ²)/(1 + κ)²)²), Γ_m = πm(1 − κ)/(1 + κ).

(a) sawtooth (the paper's example), 2-D and ridged 3-D; (b) isotropic constant tilt in 3-D;
(c) beyond the paper: a shaded C¹ sinusoid (2-D) and Beckmann slopes (3-D); (d) the viscous
friction law of /6/ with κ = 0.5 fixed and λ given.
"""

from __future__ import annotations

from functools import partial

import numpy as np

from figures._style import COLORS, figure, save, sized
from hybrid import ViscousFriction, sweep
from hybrid.relief import ConstantSlope, Profile, Sawtooth, SlopeDistribution
from systems.vibrating_bowl import (
    RoughBowl,
    VibratingBowl,
    centered_gamma,
    critical_curvature,
    impact_parameters,
    stability_bound,
)

E = 0.9
MS = (1, 2)
M_STYLE = {1: "-", 2: "--"}
YLIM = (3e-3, 3.0)


def _bound_curve(make, s, dim, m):
    """B along the slope parameter s (nan where κ ≤ 0), and the masks κ ≤ 0, λ > 1 + κ."""
    B = np.full(s.shape, np.nan)
    no_rebound = np.zeros(s.shape, bool)
    no_stable = np.zeros(s.shape, bool)
    for i, si in enumerate(s):
        lam, kappa = impact_parameters(make(si), E, dim)
        if kappa <= 0 or lam > 2:
            no_rebound[i] = True
        elif lam >= 1 + kappa:
            no_stable[i] = True
        else:
            B[i] = stability_bound(lam, kappa, m)
    return B, no_rebound, no_stable


def _critical(s, make, dim, m, law):
    """The critical 1/ρ of the monodromy at one slope parameter s (one point of a sweep)."""
    if law is None:
        relief = make(s)
        lam, kappa = impact_parameters(relief, E, dim)
        bowl = RoughBowl(1.0, centered_gamma(kappa, m), relief, E, dim=dim)
    else:
        lam, kappa = s, law
        bowl = VibratingBowl(1.0, centered_gamma(kappa, m), ViscousFriction(kappa, lam),
                             dim=dim)
    return critical_curvature(bowl, m)[0]


def _numeric(make, s_points, dim, m, law=None):
    """The critical 1/ρ at each of `s_points`, on all cores (:func:`hybrid.sweep`)."""
    return np.array(sweep(partial(_critical, make=make, dim=dim, m=m, law=law), s_points))


def _unstable_everywhere(make, s_points, dim, m=1):
    """(s, 1/ρ) samples in the region λ > 1 + κ, all checked unstable from the monodromy."""
    pts = []
    for s in s_points:
        relief = make(s)
        lam, kappa = impact_parameters(relief, E, dim)
        ref = None
        for inv_rho in (0.01, 0.1, 1.0):
            ax = RoughBowl(1 / inv_rho, centered_gamma(kappa, m), relief, E,
                           dim=dim).axial_orbit(m, start=ref)
            ref = ax
            assert ax.transverse_radius > 1, (s, inv_rho)
            pts.append((s, inv_rho))
    return np.array(pts)


def _shade(ax, s, mask, **kw):
    if mask.any():
        ax.fill_between(s, 1e-6, 1e3, where=mask, step="mid", lw=0, **kw)


def _panel(ax, make, s, s_points, dims, title, xlabel, colors, unstable_points=None,
           same_curve=False):
    for k, dim in enumerate(dims):
        for m in MS:
            B, no_reb, no_st = _bound_curve(make, s, dim, m)
            if k == 0 or not same_curve:
                ax.plot(s, B, M_STYLE[m], color=colors[dim],
                        label=f"(4.3), m = {m}" + ("" if same_curve else f", {dim}-D"))
            num = _numeric(make, s_points, dim, m)
            ax.plot(s_points, num, "o" if dim == 2 else "s", ms=5, mfc="none",
                    color=COLORS["numeric"],
                    label=f"monodromy {dim}-D" if m == 1 else None)
    _shade(ax, s, no_st, color=COLORS["unstable"], alpha=0.18,
           label="1 + κ < λ: no stable ρ")
    _shade(ax, s, no_reb, color=COLORS["grey"], alpha=0.25, label="κ ≤ 0: no rebound")
    if unstable_points is not None and len(unstable_points):
        ax.plot(unstable_points[:, 0], unstable_points[:, 1], "x", color=COLORS["unstable"],
                ms=5, label="monodromy: unstable")
    ax.set_yscale("log")
    ax.set_ylim(*YLIM)
    ax.set_xlim(s[0], s[-1])
    ax.set_title(title, fontsize=10)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("1/ρ   [ω²/g]")
    ax.legend(fontsize=7, loc="upper left")


def main():
    """Make the figure; return the paths of its PNG and PDF."""
    fig, axes = figure(2, 2, figsize=(11.0, 8.2))
    colors = {2: COLORS["analytic"], 3: COLORS["stable"]}

    # (a) sawtooth, 2-D and ridged 3-D (same λ, κ); shaded region for tan α ∈ (1/√2, √0.9)
    s = np.linspace(0.0, 1.0, sized(401, 41))
    _panel(axes[0, 0], Sawtooth, s, sized([0.1, 0.3, 0.5, 0.65], [0.3]), (2, 3),
           f"(a) sawtooth |g′| = tan α, e = {E:g} (2-D; ridged in 3-D: same λ, κ)",
           "tan α", colors, _unstable_everywhere(Sawtooth, sized([0.78, 0.88], [0.88]), 2),
           same_curve=True)

    # (b) isotropic constant tilt, 3-D
    _panel(axes[0, 1], ConstantSlope, s, sized([0.1, 0.4, 0.7, 0.9], [0.4]), (3,),
           f"(b) isotropic constant tilt, 3-D, e = {E:g}: λ < 1 + κ whenever κ > 0", "tan α",
           colors)

    # (c) beyond the paper: shaded C¹ sinusoid (2-D) and Beckmann slopes (3-D)
    ax = axes[1, 0]
    s2 = np.linspace(0.02, 1.7, sized(120, 12))
    for make, dim, pts, lab, col in (
            (Profile.sinusoid, 2, sized([0.3, 0.7, 1.0], [0.7]), "sinusoid, max slope",
             COLORS["analytic"]),
            (SlopeDistribution.beckmann, 3, sized([0.3, 0.6, 0.9], [0.6]), "Beckmann, roughness",
             COLORS["stable"])):
        for m in MS:
            B, no_reb, no_st = _bound_curve(make, s2, dim, m)
            ax.plot(s2, B, M_STYLE[m], color=col, label=f"{lab} ({dim}-D), m = {m}")
            ax.plot(pts, _numeric(make, pts, dim, m), "o" if dim == 2 else "s", ms=5,
                    mfc="none", color=COLORS["numeric"])
        if dim == 2:
            _shade(ax, s2, no_st, color=COLORS["unstable"], alpha=0.18,
                   label="sinusoid: 1 + κ < λ")
            _shade(ax, s2, no_reb, color=COLORS["grey"], alpha=0.25,
                   label="sinusoid: κ ≤ 0 (Beckmann: curves end at κ = 0)")
            unst = _unstable_everywhere(make, [1.35], 2)
            ax.plot(unst[:, 0], unst[:, 1], "x", color=COLORS["unstable"], ms=5,
                    label="monodromy: unstable")
    ax.plot([], [], "o", mfc="none", color=COLORS["numeric"], label="monodromy (2-D ○, 3-D □)")
    ax.set_yscale("log")
    ax.set_ylim(2e-4, YLIM[1])  # room for the legend below the curves
    ax.set_xlim(s2[0], s2[-1])
    ax.set_title(f"(c) beyond the paper: shaded C¹ profile and Gaussian slopes, e = {E:g}",
                 fontsize=10)
    ax.set_xlabel("slope parameter (max slope of the sinusoid; Beckmann roughness)")
    ax.set_ylabel("1/ρ   [ω²/g]")
    ax.legend(fontsize=7, loc="lower left")

    # (d) viscous friction of /6/, κ = 0.5, λ given
    ax = axes[1, 1]
    kappa = 0.5
    lam = np.linspace(0.0, 2.0, sized(401, 41))
    pts = sized([0.2, 0.6, 1.0, 1.3], [0.6])
    for m in MS:
        B = np.array([stability_bound(x, kappa, m) if x < 1 + kappa else np.nan for x in lam])
        ax.plot(lam, B, M_STYLE[m], color=COLORS["analytic"], label=f"(4.3), m = {m}")
        for dim, mk in ((2, "o"), (3, "s")):
            ax.plot(pts, _numeric(None, pts, dim, m, law=kappa), mk, ms=5, mfc="none",
                    color=COLORS["numeric"],
                    label=f"ViscousFriction monodromy {dim}-D" if m == 1 else None)
    ax.fill_between(lam, YLIM[0], YLIM[1], where=lam > 1 + kappa, color=COLORS["unstable"],
                    alpha=0.18, lw=0, label="1 + κ < λ: no stable ρ")
    ax.axvline(1.0, color=COLORS["grey"], lw=0.8, ls=":")
    ax.annotate("classical viscous\nfriction: λ ≤ 1", (0.97, 4e-3), ha="right", fontsize=7,
                color=COLORS["grey"])
    ax.set_yscale("log")
    ax.set_ylim(*YLIM)
    ax.set_xlim(0, 2)
    ax.set_title(f"(d) viscous friction of /6/: κ = {kappa:g}, λ given", fontsize=10)
    ax.set_xlabel("λ")
    ax.set_ylabel("1/ρ   [ω²/g]")
    ax.legend(fontsize=7, loc="upper left")

    fig.suptitle("Axial bouncing on a vibrating rough bowl: stable for 0 < 1/ρ < B (below the "
                 "curves); Γ = √(Γ_m² + ((1+κ²)/(1+κ)²)²), mid-band (vertical multipliers ±iκ)",
                 fontsize=10)
    return save(fig, "fig6_bowl_stability")


if __name__ == "__main__":
    print(main())
