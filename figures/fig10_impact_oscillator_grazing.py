"""Figure 9: the impact oscillator near grazing (x'' + 2ζx' + x = cos ωt, stop at x = d).

ζ = 0.05, ω = 2, r = 0.8; ε = (X − d)/X is the stop's distance inside the free response
(``systems.impact_oscillator``, docs/impact-oscillator.md).

(a) The impacting period-1 branch continued in d by :func:`hybrid.continue_orbit` from
ε = 1e-3 up to its grazing (markers) against the closed form (line): impact velocity v⁻
against ε, with the two regimes v⁻ ∝ ε^(1/2) (ε ≫ ε_c = k²/2) and v⁻ ∝ ε (ε → 0).
(b) Its multipliers |μ| against ε: closed form (lines), continued (markers); the leading one
follows the 1/v⁻ of the saltation matrix, hence the ε⁻¹ asymptote (dashed) as ε → 0; the
ε^(−1/2) law (dotted, through the closed form at ε_pd) is drawn for comparison.
(c) Brute force across grazing: for each d a run from the free response, the impact
velocities of the impacts after a transient (grey), with the closed-form period-1 branch
(stable solid, unstable dashed), the period doubling ε_pd and the grazing ε = 0.
"""

from __future__ import annotations

import numpy as np

import hybrid
from figures._style import COLORS, figure, save, sized
from systems import impact_oscillator as io

R = 0.8  # the default restitution of io.impact_oscillator
FREE = io.free_response()
X = FREE.amplitude
T = 2 * np.pi / FREE.omega
N_BRUTE = sized(50, 3)
PERIODS, TRANSIENT = sized(160, 30), sized(100, 20)
EPS_RANGE = (-1e-5, 5e-5)


def _make(d):
    return hybrid.PoincareMap(io.impact_oscillator(d), hybrid.ImpactSection(0))


def continued_branch():
    """The branch from ε = 1e-3 towards d = X (as in tests/test_continuation.py)."""
    d0 = X * (1 - 1e-3)
    ref = io.period_one_orbit(d0)
    orb = hybrid.find_periodic_orbit(_make(d0), ref.t, [d0], [ref.v_plus])
    return hybrid.continue_orbit(_make, (d0, X * (1 + 1e-4)), orb, step=0.02, max_step=0.2,
                                 locate_tol=1e-11, max_points=sized(200, 4))


def brute_force():
    """(ε, v⁻) of the impacts after the transient, one run per d from the free response."""
    x0, v0, _ = FREE(0.0)
    xs, ys = [], []
    for eps in np.linspace(*EPS_RANGE, N_BRUTE):
        d = X * (1 - eps)
        traj = hybrid.simulate(io.impact_oscillator(d), [min(x0, d)], [v0],
                               (0.0, PERIODS * T))
        v = [imp.v_minus[0] for imp in traj.impacts
             if imp.kind is hybrid.ImpactKind.IMPACT and imp.t > TRANSIENT * T]
        xs.extend([eps] * len(v))
        ys.extend(v)
    return np.array(xs), np.array(ys)


def _closed_form(eps):
    orbits = [io.period_one_orbit(X * (1 - e)) for e in eps]
    return np.array([o.v_minus for o in orbits]), np.array([np.abs(o.multipliers)
                                                           for o in orbits])


def _panel_velocity(ax, eps, vm, br_eps, br_v, eps_pd):
    ax.loglog(eps, vm, color=COLORS["analytic"], label="closed form")
    ax.loglog(br_eps, br_v, "o", color=COLORS["numeric"], ms=4, mfc="none",
              label="continue_orbit")
    lo, hi = eps[eps < 1e-6], eps[eps > 3e-3]
    ax.loglog(lo, 0.5 * vm[0] / eps[0] * lo, ":", color="k", lw=1, label=r"$\propto\varepsilon$")
    ax.loglog(hi, 2 * vm[-1] * np.sqrt(hi / eps[-1]), "--", color="k", lw=1,
              label=r"$\propto\varepsilon^{1/2}$")
    ax.axvline(eps_pd, color=COLORS["grey"], lw=0.8, ls=":")
    ax.set_xlabel(r"$\varepsilon = (X - d)/X$")
    ax.set_ylabel(r"impact velocity $v^-$")
    ax.set_title("(a) period-1 branch up to grazing")
    ax.legend(fontsize=7, loc="upper left")


def _panel_multipliers(ax, eps, mu, br_eps, br_mu, eps_pd):
    for k, name in enumerate((r"$|\mu_1|$", r"$|\mu_2|$")):
        ax.loglog(eps, mu[:, k], color=COLORS["analytic"], lw=1.4 if k == 0 else 1.0,
                  ls="-" if k == 0 else "-.", label=f"{name}, closed form")
    if br_mu.size:
        ax.loglog(br_eps, br_mu[:, 0], "o", color=COLORS["numeric"], ms=4, mfc="none",
                  label="continue_orbit")
        ax.loglog(br_eps, br_mu[:, 1], "o", color=COLORS["numeric"], ms=3, mfc="none")
    small = eps[eps < 1e-4]
    c = mu[0, 0] * eps[0]
    ax.loglog(small, c / small, "--", color="k", lw=1, label=rf"${c:.3g}/\varepsilon$")
    mu_pd = np.interp(np.log(eps_pd), np.log(eps), mu[:, 0])
    ax.loglog(small, mu_pd * np.sqrt(eps_pd / small), ":", color="k", lw=1,
              label=r"$\propto\varepsilon^{-1/2}$ (comparison)")
    ax.axhline(1.0, color=COLORS["grey"], lw=0.8)
    ax.axvline(eps_pd, color=COLORS["grey"], lw=0.8, ls=":")
    ax.set_xlabel(r"$\varepsilon = (X - d)/X$")
    ax.set_ylabel("multiplier modulus")
    ax.set_title("(b) multipliers")
    ax.legend(fontsize=7, loc="upper right")


def _panel_brute(ax, bx, by, eps_pd):
    ax.plot(bx, by, ".", color=COLORS["grey"], ms=2, alpha=0.7, label="brute force")
    for lo, hi, key in ((eps_pd, EPS_RANGE[1], "stable"), (1e-9, eps_pd, "unstable")):
        e = np.linspace(lo, hi, 200)
        vm, _ = _closed_form(e)
        ax.plot(e, vm, "-" if key == "stable" else "--", color=COLORS[key],
                label=f"period 1, {key}")
    ax.axvline(eps_pd, color=COLORS["grey"], lw=0.8, ls=":", label=r"$\varepsilon_{pd}$")
    ax.axvline(0.0, color="k", lw=0.8, label="grazing")
    ax.axvspan(EPS_RANGE[0], 0.0, color=COLORS["shaded"], alpha=0.15, lw=0)
    ax.text(0.5 * EPS_RANGE[0], 0.9 * max(by.max() if by.size else 1e-2, 1e-2),
            "no impacts", ha="center", fontsize=8)
    ax.set_xlim(*EPS_RANGE)
    ax.set_ylim(bottom=0.0)
    ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 0))
    ax.set_xlabel(r"$\varepsilon = (X - d)/X$")
    ax.set_ylabel(r"impact velocity $v^-$")
    ax.set_title("(c) brute force across grazing")
    ax.legend(fontsize=7, loc="upper right")


def main():
    """Make the figure; return the paths of its PNG and PDF."""
    eps_pd = io.period_doubling_distance()
    eps = np.logspace(-10, -1, 200)
    vm, mu = _closed_form(eps)
    br = continued_branch()
    br_eps = (X - br.parameters) / X
    br_v = np.array([o.v[0] for o in br.orbits]) / -R  # v₊ = −r v⁻
    br_mu = np.abs(br.multipliers)
    bx, by = brute_force()
    fig, axes = figure(ncols=3, figsize=(15.0, 4.4))
    _panel_velocity(axes[0], eps, vm, br_eps, br_v, eps_pd)
    _panel_multipliers(axes[1], eps, mu, br_eps, br_mu, eps_pd)
    _panel_brute(axes[2], bx, by, eps_pd)
    graze = [b for b in br.bifurcations if b.kind is hybrid.BifurcationKind.GRAZING]
    if graze:
        axes[0].text(0.98, 0.04, f"GRAZING at d/X − 1 = {graze[0].parameter / X - 1:.1e}",
                     transform=axes[0].transAxes, ha="right", fontsize=8)
    return save(fig, "fig10_impact_oscillator_grazing")


if __name__ == "__main__":
    print(main())
