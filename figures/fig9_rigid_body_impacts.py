"""Fig. 9 (new): the constructive law, the three Coulomb laws and compliant micro-contact on a rod.

A uniform rod (m = L = 1, I = 1/12, q = (x, y, θ)) hits the floor y = 0 with its lower end at
the angle θ to the floor; its centre moves at unit speed along (sin β, −cos β) (β: the angle of
attack, > 0 towards the side the rod leans to) without spin, so the contact point arrives with
the same velocity. The lower end is the body point (−L/2, 0): ∇f = (0, 1, −(L/2) cos θ), tangent
row T = (1, 0, (L/2) sin θ) (``systems.rigid_body.rod``), contact velocity u = (∇f·v, T·v).

Laws, each called through the rod's constraint with its tangent (``law(A, ∇f, v, tangent=T)``):

* the constructive law (2.8), ``RoughImpact(Sawtooth(0.5), e = 0.8)``: uses the contact geometry
  when the law does (a relief on the physical surface), the kinetic metric otherwise;
* ``CoulombImpact(μ, e, restitution)`` for "newton", "poisson" and "stronge", with μ and e
  matched to the rough law at the reference angle of attack β₀ = 45°: μ = μ(β₀) and
  e = κ(β₀), the relief's coefficients of friction (3.1) and restitution for a particle;
* ``KelvinVoigt`` on the explicit sawtooth of the same slope, rigid limit M → ∞ with the same
  micro-restitution, averaged over the impact point, repeated micro-impacts followed (its relief
  lives in the kinetic metric, see its docstring).

Left column: against θ at β = β₀; right column: against β at θ₀ = 45°. Rows: the contact point's
normal and tangential velocity and the spin after the impact, the energy change ΔT/T⁻ (red
band: the Kane–Levinson region, where the kinematic law creates energy), and the effective
friction |P_t|/P_n of each impulse with the relief's μ(β) for a particle.

``summary()`` computes every number docs/guide/laws.md quotes; ``main()`` prints it.
"""

from __future__ import annotations

import math

import numpy as np

from figures._style import COLORS, figure, save, sized
from hybrid import (
    ContactFrame,
    CoulombImpact,
    ImpactRegime,
    KelvinVoigt,
    RoughImpact,
    kelvin_voigt_damping,
)
from hybrid.relief import Profile, Sawtooth
from systems.rough_plane import impact_coefficients

MASS = np.diag([1.0, 1.0, 1.0 / 12.0])
SLOPE, E_MICRO = 0.5, 0.9
THETA_REF, BETA_REF = math.pi / 4, math.pi / 4
HYPOTHESES = ("newton", "poisson", "stronge")
N_THETA, N_BETA = sized((80, 120), (6, 8))
#: even counts: the grids miss the reference point (θ, β) = (45°, 45°), where KelvinVoigt's
#: rigid limit meets a trajectory parallel to a facet and fails
THETAS = np.radians(np.linspace(4.0, 86.0, N_THETA))
BETAS = np.radians(np.linspace(-79.3, 79.3, N_BETA))
QUANTITIES = ("u_n", "u_t", "omega", "dT", "mu_eff")


def rod_contact(theta):
    """∇f and the tangent row T of the rod's lower end (−L/2, 0) at the angle θ, shape (3,)."""
    return (np.array([0.0, 1.0, -0.5 * math.cos(theta)]),
            np.array([1.0, 0.0, 0.5 * math.sin(theta)]))


def incidence(beta):
    """Pre-impact velocity: the centre at unit speed along (sin β, −cos β), no spin."""
    return np.array([math.sin(beta), -math.cos(beta), 0.0])


def rough_law():
    """The constructive law (2.8) on the sawtooth."""
    return RoughImpact(Sawtooth(SLOPE), E_MICRO)


def rough_uses_tangent() -> bool:
    """Whether RoughImpact puts its relief on the physical surface, not in the kinetic metric.

    True when its output at the reference incidence changes with the constraint's tangent T.
    """
    grad, T = rod_contact(THETA_REF)
    v = incidence(BETA_REF)
    law = rough_law()
    return not np.allclose(law(MASS, grad, v, tangent=T), law(MASS, grad, v), rtol=1e-13,
                           atol=1e-13)


def matched_coefficients():
    """μ(β₀) and κ(β₀) of the rough law for a particle: the Coulomb laws' μ and e."""
    mu, kappa = impact_coefficients(rough_law(), math.tan(BETA_REF))
    return float(mu), float(kappa)


def laws():
    """The compared laws by name, in plotting order."""
    mu, e = matched_coefficients()
    out = {"rough (2.8)": rough_law(),
           "Kelvin–Voigt": KelvinVoigt(kelvin_voigt_damping(E_MICRO), math.inf,
                                       Profile.sawtooth(SLOPE, nodes=10, resolution=256),
                                       max_micro_impacts=2000)}
    for h in HYPOTHESES:
        out[f"Coulomb, {h}"] = CoulombImpact(mu, e, h)
    return out


def outcome(law, theta, beta):
    """The impact of the rod at (θ, β) under `law`.

    Returns the quantities (u_n⁺, u_t⁺, ω⁺, ΔT/T⁻, |P_t|/P_n), shape (5,), and the regime
    (None for laws without one); NaN quantities where the law fails (RuntimeError).
    """
    grad, T = rod_contact(theta)
    v = incidence(beta)
    frame = ContactFrame.from_metric(MASS, grad, T)
    try:
        result = law.resolve(frame, v)
    except RuntimeError:
        return np.full(len(QUANTITIES), np.nan), None
    vp = result.v_plus
    _, Pn, Pt = frame.impulse_components(vp - v)
    T0 = 0.5 * float(v @ MASS @ v)
    dT = (0.5 * float(vp @ MASS @ vp) - T0) / T0
    return np.array([grad @ vp, T @ vp, vp[2], dT, abs(Pt[0]) / Pn]), result.regime


def sweep(law, thetas, betas):
    """Quantities, shape (m, 5), and regimes over the pairs (θ_i, β_i) (broadcast)."""
    th, be = np.broadcast_arrays(np.asarray(thetas, float), np.asarray(betas, float))
    rows, regimes = [], []
    for t, b in zip(th.ravel(), be.ravel(), strict=True):
        q, r = outcome(law, t, b)
        rows.append(q)
        regimes.append(r)
    return np.array(rows), regimes


def compute(thetas=THETAS, betas=BETAS):
    """Both sweeps for every law: {"theta"|"beta": {name: (quantities, regimes)}}."""
    return {"theta": {n: sweep(law, thetas, BETA_REF) for n, law in laws().items()},
            "beta": {n: sweep(law, THETA_REF, betas) for n, law in laws().items()}}


def _intervals(x, mask):
    """The [first, last] grid values of each run of True in `mask`."""
    out, start = [], None
    for i, m in enumerate(mask):
        if m and start is None:
            start = i
        if start is not None and (not m or i == len(mask) - 1):
            end = i if m else i - 1
            out.append((float(x[start]), float(x[end])))
            start = None
    return out


def summary(data=None, thetas=THETAS, betas=BETAS):
    """Every number docs/guide/laws.md quotes about the figure (angles in degrees)."""
    data = compute(thetas, betas) if data is None else data
    mu, e = matched_coefficients()
    out = {"mu": mu, "e": e, "rough law on the physical surface": rough_uses_tangent(),
           "rough |P_t|/P_n at the reference": float(
               outcome(rough_law(), THETA_REF, BETA_REF)[0][4])}
    for axis, x in (("theta", np.degrees(thetas)), ("beta", np.degrees(betas))):
        d = data[axis]
        gain = d["Coulomb, newton"][0][:, 3]
        k = int(np.nanargmax(gain))
        out[f"{axis}: newton max dT/T"] = (float(gain[k]), float(x[k]))
        out[f"{axis}: Kane–Levinson region"] = _intervals(x, gain > 0.0)
        for h in ("poisson", "stronge"):
            out[f"{axis}: {h} max dT/T"] = float(np.nanmax(d[f"Coulomb, {h}"][0][:, 3]))
        slip = [all(d[f"Coulomb, {h}"][1][i] is ImpactRegime.SLIP for h in HYPOTHESES)
                for i in range(len(x))]
        out[f"{axis}: Coulomb laws slip throughout"] = _intervals(x, np.array(slip))
        for name in ("rough (2.8)", "Kelvin–Voigt"):
            m = d[name][0][:, 4]
            out[f"{axis}: {name} |P_t|/P_n range"] = (float(np.nanmin(m)), float(np.nanmax(m)))
            out[f"{axis}: {name} failures"] = int(np.sum(np.isnan(m)))
        diff = np.abs(d["rough (2.8)"][0][:, :3] - d["Kelvin–Voigt"][0][:, :3])
        out[f"{axis}: max |rough - Kelvin–Voigt| velocity"] = float(np.nanmax(diff))
    mu_particle, _ = impact_coefficients(rough_law(), np.tan(np.abs(betas)))
    out["particle mu(beta) range"] = (float(np.min(mu_particle)), float(np.max(mu_particle)))
    return out


STYLE = {
    "rough (2.8)": dict(color=COLORS["analytic"], lw=2.0),
    "Kelvin–Voigt": dict(color=COLORS["shaded"], ls="none", marker="o", ms=2.5),
    "Coulomb, newton": dict(color=COLORS["numeric"], lw=1.4),
    "Coulomb, poisson": dict(color=COLORS["stable"], lw=1.4, ls="--"),
    "Coulomb, stronge": dict(color="#6a4c93", lw=1.4, ls=":"),
}
LEGEND = {"rough (2.8)": "rough (2.8), relief on the " + (
              "physical surface" if rough_uses_tangent() else "kinetic metric"),
          "Kelvin–Voigt": "Kelvin–Voigt, rigid limit (relief in the kinetic metric)"}
LABELS = ("contact normal velocity u_n⁺", "contact slip velocity u_t⁺", "spin ω⁺",
          "energy change ΔT/T⁻", "impulse ratio |P_t|/P_n")


def main():
    """Make the figure, print the summary; return the paths of its PNG and PDF."""
    data = compute()
    numbers = summary(data)
    for key, value in numbers.items():
        print(f"  {key}: {value}")
    fig, axes = figure(len(QUANTITIES), 2, figsize=(10.0, 13.0), sharex="col")
    for col, (axis, x, ref) in enumerate((("theta", np.degrees(THETAS), 45.0),
                                          ("beta", np.degrees(BETAS),
                                           math.degrees(BETA_REF)))):
        d = data[axis]
        gain = d["Coulomb, newton"][0][:, 3]
        for row in range(len(QUANTITIES)):
            ax = axes[row, col]
            for name, (vals, _) in d.items():
                ax.plot(x, vals[:, row], label=LEGEND.get(name, name), **STYLE[name])
            ax.axvline(ref, color=COLORS["grey"], lw=0.8, ls="--")
            for lo, hi in _intervals(x, gain > 0.0):
                ax.axvspan(lo, hi, color=COLORS["numeric"], alpha=0.12, lw=0)
            if col == 0:
                ax.set_ylabel(LABELS[row])
        axes[3, col].axhline(0.0, color="k", lw=0.6)
        axes[4, col].axhline(numbers["mu"], color=COLORS["grey"], lw=1.0,
                             label=f"μ = μ(β₀) = {numbers['mu']:.4f}")
    mu_particle, _ = impact_coefficients(rough_law(), np.tan(np.abs(BETAS)))
    axes[4, 1].plot(np.degrees(BETAS), mu_particle, color=COLORS["grey"], lw=1.0, ls="-.",
                    label="μ(β) of the relief (particle)")
    axes[4, 0].set_xlabel("rod angle θ (deg), β = β₀ = 45°")
    axes[4, 1].set_xlabel("angle of attack β (deg), θ = 45°")
    axes[0, 0].legend(loc="best", fontsize=7)
    axes[4, 1].legend(loc="best", fontsize=7)
    fig.suptitle(f"A rod (m = L = 1, no spin, unit speed) hitting a rough floor: sawtooth "
                 f"tan α = {SLOPE:g}, micro-restitution {E_MICRO:g}\nCoulomb laws: μ = μ(β₀) "
                 f"= {numbers['mu']:.3f}, e = κ(β₀) = {numbers['e']:.3f}; red band: the "
                 "kinematic (Newton) Coulomb law creates energy (Kane–Levinson)", fontsize=10)
    return save(fig, "fig9_rigid_body_impacts")


if __name__ == "__main__":
    print(main())
