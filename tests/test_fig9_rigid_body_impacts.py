"""figures.fig9_rigid_body_impacts: the physics the comparison figure relies on, and a smoke run.

The figure's rod contact is checked against systems.rigid_body, its matched Coulomb
coefficients against the sawtooth's closed form, the energy statements along its sweeps
against the laws' theory, and the largest Kane–Levinson gain it reports against an independent
piecewise-linear impulse analysis.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("matplotlib")  # the `figures` extra (in `dev`; not in CI's oldest job)

from figures import fig9_rigid_body_impacts as fig  # noqa: E402
from hybrid import ImpactRegime  # noqa: E402
from systems import rigid_body as rb  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SWEEPS = [("theta", fig.THETAS, fig.BETA_REF), ("beta", fig.THETA_REF, fig.BETAS)]


@pytest.fixture(scope="module")
def coulomb_sweeps():
    """{(axis, hypothesis): (quantities, regimes)} on the figure's full grids."""
    mu, e = fig.matched_coefficients()
    return {(axis, h): fig.sweep(fig.CoulombImpact(mu, e, h), th, be)
            for axis, th, be in SWEEPS for h in fig.HYPOTHESES}


def test_matched_coefficients_are_the_sawtooth_closed_form():
    """Both facets of the sawtooth (normals (±sin α, cos α), equal areas) are reached for
    tan β < 1/tan α; (2.8) with v = (b, −1), b = tan β, t = tan α gives
    Δv = (1 + e)(−2 sin²α b, sin²α b² + cos²α), so μ = 2t²b / (t²b² + 1) and
    κ = (1 + e)(t²b² + 1)/(1 + t²) − 1: for t = 1/2, b = 1, e = 0.9, μ = 0.4 and κ = 0.9."""
    t, b, e = fig.SLOPE, math.tan(fig.BETA_REF), fig.E_MICRO
    mu, kappa = fig.matched_coefficients()
    assert (mu, kappa) == pytest.approx((2 * t * t * b / (t * t * b * b + 1),
                                         (1 + e) * (t * t * b * b + 1) / (1 + t * t) - 1),
                                        rel=1e-12)


@pytest.mark.parametrize("theta", [0.1, math.pi / 4, 1.4])
def test_rod_contact_is_the_lower_end_of_the_rod_system(theta):
    end = rb.rod(1.0, 1.0, 0.5).constraints[0]
    q = np.array([0.0, 0.5 * math.sin(theta), theta])
    grad, T = fig.rod_contact(theta)
    assert end.gap_value(0.0, q) == pytest.approx(0.0, abs=1e-15)
    np.testing.assert_allclose(grad, end.gradient_value(0.0, q), atol=1e-15)
    np.testing.assert_allclose(T, end.tangent_value(0.0, q)[0], atol=1e-15)


@pytest.mark.parametrize("axis", ["theta", "beta"])
@pytest.mark.parametrize("hypothesis", ["poisson", "stronge"])
def test_kinetic_and_energetic_laws_never_create_energy_along_the_sweeps(coulomb_sweeps, axis,
                                                                        hypothesis):
    assert np.max(coulomb_sweeps[axis, hypothesis][0][:, 3]) <= 1e-12


@pytest.mark.parametrize("axis, thetas, betas", SWEEPS)
def test_rough_law_never_creates_energy_along_the_sweeps(axis, thetas, betas):
    """(2.8) is a beam average of dissipative micro-impacts (e ≤ 1): the energy of the mean
    velocity is at most the mean energy (convexity), which is at most the initial energy."""
    assert np.max(fig.sweep(fig.rough_law(), thetas, betas)[0][:, 3]) <= 1e-12


@pytest.mark.parametrize("axis", ["theta", "beta"])
def test_coulomb_hypotheses_agree_where_the_slip_never_stops(coulomb_sweeps, axis):
    """Slip throughout: u_n is linear in p, so u_n⁺ = −e u_n⁻, p_f = (1 + e) p_c and equal
    works of compression and restitution (× e²) all end the impact at the same p."""
    runs = [coulomb_sweeps[axis, h] for h in fig.HYPOTHESES]
    slip = np.array([all(r[1][i] is ImpactRegime.SLIP for r in runs)
                     for i in range(len(runs[0][1]))])
    assert slip.any() and not slip.all()
    for r in runs[1:]:
        np.testing.assert_allclose(r[0][slip, :3], runs[0][0][slip, :3], rtol=1e-12,
                                   atol=1e-12)


@pytest.mark.parametrize("axis", ["theta", "beta"])
def test_kinematic_law_creates_energy_only_when_the_slip_stops(coulomb_sweeps, axis):
    values, regimes = coulomb_sweeps[axis, "newton"]
    gains = np.flatnonzero(values[:, 3] > 0.0)
    assert all(regimes[i] in (ImpactRegime.STICK, ImpactRegime.REVERSAL) for i in gains)


def _newton_coulomb_by_hand(theta, beta, mu, e):
    """Planar Coulomb impact ended by u_n⁺ = −e u_n⁻, piecewise linear in p (independent of
    hybrid's path code): slip at ŝ = sgn u_t, du/dp = W (1, −μŝ), until the slip stops; then
    stick (du_n/dp = W_nn − W_nt²/W_tt, dP_t/dp = −W_nt/W_tt) if |W_nt/W_tt| ≤ μ, else the
    reversed slip du/dp = W (1, +μŝ); the impact ends where u_n = −e u_n⁻."""
    grad, T = fig.rod_contact(theta)
    v = fig.incidence(beta)
    G = np.array([grad, T])
    Ainv = np.linalg.inv(fig.MASS)
    W = G @ Ainv @ G.T
    un, ut = G @ v
    target, s = -e * un, math.copysign(1.0, ut)
    rate = W @ [1.0, -mu * s]
    p1 = -ut / rate[1] if rate[1] * s < 0 else math.inf
    p_end = (target - un) / rate[0]
    if p_end <= p1:
        P = np.array([p_end, -mu * s * p_end])
    else:
        un1 = un + rate[0] * p1
        if abs(W[0, 1] / W[1, 1]) <= mu:
            dn, dt = W[0, 0] - W[0, 1] ** 2 / W[1, 1], -W[0, 1] / W[1, 1]
        else:
            dn, dt = W[0, 0] + mu * s * W[0, 1], mu * s
        dp = (target - un1) / dn
        P = np.array([p1 + dp, -mu * s * p1 + dt * dp])
    vp = v + Ainv @ G.T @ P
    return (0.5 * vp @ fig.MASS @ vp - 0.5 * v @ fig.MASS @ v) / (0.5 * v @ fig.MASS @ v)


def test_largest_kane_levinson_gain_matches_an_independent_impulse_analysis(coulomb_sweeps):
    gain = coulomb_sweeps["theta", "newton"][0][:, 3]
    k = int(np.argmax(gain))
    mu, e = fig.matched_coefficients()
    expected = _newton_coulomb_by_hand(fig.THETAS[k], fig.BETA_REF, mu, e)
    assert expected > 0.0
    assert gain[k] == pytest.approx(expected, rel=1e-12)


def test_smoke_run_writes_the_figure(tmp_path):
    env = os.environ | {"HYBRID_SMOKE": "1", "HYBRID_FIGURES_DIR": str(tmp_path),
                        "MPLBACKEND": "Agg"}
    subprocess.run([sys.executable, "-m", "figures", "fig9"], cwd=ROOT, env=env, check=True,
                   capture_output=True, timeout=300)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig9_rigid_body_impacts.pdf",
                                                          "fig9_rigid_body_impacts.png"]


ROUGH_IN_THE_METRIC = pytest.mark.xfail(not fig.rough_uses_tangent(), strict=True, reason=(
    "RoughImpact ignores the constraint's tangent (before issue 11 item 3): its facets tilt in "
    "the kinetic metric, rotation included, so its impulse holds a couple"))


@ROUGH_IN_THE_METRIC
@pytest.mark.parametrize("axis, thetas, betas", SWEEPS)
def test_rough_impulse_acts_at_the_contact_point(axis, thetas, betas):
    """On the physical surface every micro-impulse is λ(cos α ∇f + sin α T), so the total
    generalized impulse A Δv lies in the span of ∇f and T."""
    for theta, beta in zip(*np.broadcast_arrays(thetas, betas), strict=True):
        grad, T = fig.rod_contact(theta)
        v = fig.incidence(beta)
        impulse = fig.MASS @ (fig.rough_law()(fig.MASS, grad, v, tangent=T) - v)
        coef, *_ = np.linalg.lstsq(np.array([grad, T]).T, impulse, rcond=None)
        np.testing.assert_allclose(np.array([grad, T]).T @ coef, impulse, atol=1e-12)


@ROUGH_IN_THE_METRIC
@pytest.mark.parametrize("axis, thetas, betas", SWEEPS)
def test_rough_impulse_lies_in_the_cone_of_the_facets(axis, thetas, betas):
    """Each micro-impulse at the contact point has |P_t| = tan α P_n, so their sum has
    |P_t| ≤ tan α P_n (|P_t|/P_n is column 4 of the figure's quantities)."""
    ratio = fig.sweep(fig.rough_law(), thetas, betas)[0][:, 4]
    assert np.max(ratio) <= fig.SLOPE * (1 + 1e-12)
