"""CoulombImpact (Darboux–Keller impact with Coulomb friction) against closed forms.

Every expected value below is computed independently of the law: by the piecewise-linear
impulse analysis written out by hand (the 45° rod), by conservation of angular momentum about
the contact point (Housner's block, the sphere that starts rolling), by Newton's law (μ = 0),
by a change of coordinates, by the planar law (a spatial incidence in a plane) and by a
fixed-step Runge–Kutta integration of the impulse ODE (a rotating slip).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import hybrid
from hybrid import ContactFrame, CoulombImpact, ImpactRegime, Restitution
from systems import rigid_body as rb

HYPOTHESES = ["newton", "poisson", "stronge"]


def _energy(A, v):
    return 0.5 * float(v @ A @ v)


# ------------------------------------------------------------------ the 45° rod (issue 11)
ROD_A = np.diag([1.0, 1.0, 1.0 / 12.0])          # m = L = 1, I = mL²/12
ROD_C = math.sqrt(2.0) / 4.0                      # (L/2) cos 45° = (L/2) sin 45°
ROD_GRAD = np.array([0.0, 1.0, -ROD_C])           # f = y − (L/2) sin θ (lower end)
ROD_T = np.array([1.0, 0.0, ROD_C])               # x_p = x − (L/2) cos θ
ROD_V = np.array([0.5, -1.0, 0.0])                # centre velocity (0.5, −1), no spin


def _rod_by_hand(hypothesis):
    """The 45° rod of issue 11 by the piecewise-linear impulse analysis.

    Lower end on the floor, q = (x, y, θ), A = diag(1, 1, 1/12), c = (L/2) cos 45° = √2/4:
    ∇f = (0, 1, −c), T = (1, 0, c), A⁻¹ = diag(1, 1, 12), so

        W = [[1 + 12c², −12c²], [−12c², 1 + 12c²]] = [[5/2, −3/2], [−3/2, 5/2]],

    u⁻ = (u_n, u_t) = (−1, 1/2). μ = 0.55, e = 0.9.

    1. Forward slip (ŝ = +1): du/dp = W (1, −μ) = (5/2 + 3μ/2, −3/2 − 5μ/2) = (3.325, −2.875).
       The slip stops at p₁ = 0.5 / 2.875 = 4/23, where u_n = −1 + 3.325 · 4/23 = −9.7/23.
       The end of compression (u_n = 0) would come at p = 1/3.325 > p₁: it is later.
    2. Sticking needs |W_tn / W_tt| = 3/5 ≤ μ: false, so the slip reverses (ŝ = −1):
       du/dp = W (1, +μ) = (5/2 − 3μ/2, −3/2 + 5μ/2) = (1.675, −0.125).
       Compression ends at p_c = p₁ + (9.7/23) / 1.675.
    3. The end of the impact, in phase 2 (u_n = 1.675 (p − p_c)):
       newton:  u_n = −e u_n⁻ = 0.9        ⇒ p_f = p_c + 0.9 / 1.675;
       poisson: p_f = (1 + e) p_c;
       stronge: ½ 1.675 (p_f − p_c)² = −e² W_c, with the compression work
                W_c = u_n⁻ p₁ + ½ 3.325 p₁² + u_n(p₁)(p_c − p₁) + ½ 1.675 (p_c − p₁)².
    4. P_n = p_f, P_t = −μ p₁ + μ (p_f − p₁), v⁺ = v⁻ + A⁻¹ (P_n ∇f + P_t T).
    """
    mu, e = 0.55, 0.9
    w_nn = w_tt = 1.0 + 12.0 * ROD_C ** 2
    w_nt = -12.0 * ROD_C ** 2
    assert (w_nn, w_nt) == pytest.approx((2.5, -1.5), rel=1e-15)
    un0, ut0 = -1.0, 0.5
    dn1, dt1 = w_nn - mu * w_nt, w_nt - mu * w_tt
    p1 = -ut0 / dt1
    un1 = un0 + dn1 * p1
    assert p1 < -un0 / dn1 and abs(w_nt) / w_tt > mu  # stops in compression, cannot stick
    dn2 = w_nn + mu * w_nt
    pc = p1 - un1 / dn2
    work_c = un0 * p1 + 0.5 * dn1 * p1 ** 2 + un1 * (pc - p1) + 0.5 * dn2 * (pc - p1) ** 2
    pf = {"newton": pc + e * -un0 / dn2,
          "poisson": (1.0 + e) * pc,
          "stronge": pc + math.sqrt(2.0 * e * e * -work_c / dn2)}[hypothesis]
    Pn, Pt = pf, -mu * p1 + mu * (pf - p1)
    v_plus = ROD_V + np.diag([1.0, 1.0, 12.0]) @ (Pn * ROD_GRAD + Pt * ROD_T)
    return v_plus, Pn, Pt


@pytest.mark.parametrize("hypothesis", HYPOTHESES)
def test_rod_at_45_degrees_matches_the_hand_analysis(hypothesis):
    expected, _, _ = _rod_by_hand(hypothesis)
    law = CoulombImpact(0.55, 0.9, hypothesis)
    np.testing.assert_allclose(law(ROD_A, ROD_GRAD, ROD_V, tangent=ROD_T), expected,
                               rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("hypothesis", HYPOTHESES)
def test_rod_at_45_degrees_slip_reverses(hypothesis):
    frame = ContactFrame.from_metric(ROD_A, ROD_GRAD, ROD_T)
    result = CoulombImpact(0.55, 0.9, hypothesis).resolve(frame, ROD_V)
    assert result.regime is ImpactRegime.REVERSAL


def test_kinematic_restitution_creates_energy_on_the_45_degree_rod():
    """Kane & Levinson's paradox: with u_n⁺ = −e u_n⁻ imposed after a slip reversal, the
    impulse overshoots. By hand: ΔT = ½ v⁺ᵀAv⁺ − ½ v⁻ᵀAv⁻ ≈ +0.0198 > 0 (e = 0.9)."""
    expected, _, _ = _rod_by_hand("newton")
    gain = _energy(ROD_A, expected) - _energy(ROD_A, ROD_V)
    assert gain > 0.019
    v_plus = CoulombImpact(0.55, 0.9, "newton")(ROD_A, ROD_GRAD, ROD_V, tangent=ROD_T)
    assert _energy(ROD_A, v_plus) - _energy(ROD_A, ROD_V) == pytest.approx(gain, rel=1e-12)


@pytest.mark.parametrize("hypothesis", ["poisson", "stronge"])
def test_kinetic_and_energetic_restitution_dissipate_on_the_45_degree_rod(hypothesis):
    v_plus = CoulombImpact(0.55, 0.9, hypothesis)(ROD_A, ROD_GRAD, ROD_V, tangent=ROD_T)
    assert _energy(ROD_A, v_plus) < _energy(ROD_A, ROD_V)


# ------------------------------------------------------------------ Housner's rocking block
@pytest.mark.parametrize("hypothesis", HYPOTHESES)
@pytest.mark.parametrize("b_over_h", [0.2, 0.5, 1.0])
def test_housner_plastic_rough_corner_ratio(hypothesis, b_over_h):
    """A block (half-width b, half-height h, I = m(b² + h²)/3) rocking about its left corner
    lands flat on its right corner (b, −h). A perfectly rough plastic impact stops that corner,
    and angular momentum about it is conserved: ω₊/ω₋ = 1 − (3/2) sin²α, α = atan(b/h)
    (Housner 1963)."""
    h, m = 1.0, 2.0
    b = b_over_h * h
    A = np.diag([m, m, m * (b * b + h * h) / 3.0])
    omega = -1.3  # about the left corner (−b, −h): the centre moves as ω × (b, h)
    v = np.array([-h * omega, b * omega, omega])
    grad, T = np.array([0.0, 1.0, b]), np.array([1.0, 0.0, h])  # corner (b, −h) at θ = 0
    v_plus = CoulombImpact(10.0, 0.0, hypothesis)(A, grad, v, tangent=T)
    alpha = math.atan(b / h)
    assert v_plus[2] / omega == pytest.approx(1.0 - 1.5 * math.sin(alpha) ** 2, rel=1e-12)


@pytest.mark.parametrize("hypothesis", HYPOTHESES)
def test_housner_corner_is_at_rest_after_the_impact(hypothesis):
    b, h = 0.2, 1.0
    A = np.diag([1.0, 1.0, (b * b + h * h) / 3.0])
    v = np.array([h, -b, -1.0])
    grad, T = np.array([0.0, 1.0, b]), np.array([1.0, 0.0, h])
    v_plus = CoulombImpact(10.0, 0.0, hypothesis)(A, grad, v, tangent=T)
    np.testing.assert_allclose([grad @ v_plus, T @ v_plus], 0.0, atol=1e-14)


# ------------------------------------------------------------------ the sphere on a floor
SPHERE_M, SPHERE_R = 2.0, 0.3
SPHERE_A = np.diag([SPHERE_M, SPHERE_M, 0.4 * SPHERE_M * SPHERE_R ** 2])
SPHERE_GRAD = np.array([0.0, 1.0, 0.0])          # f = y − R
SPHERE_T = np.array([1.0, 0.0, -SPHERE_R])       # contact point: ẋ − Rω (rolling: ẋ = Rω)


@pytest.mark.parametrize("hypothesis", HYPOTHESES)
@pytest.mark.parametrize("e", [0.0, 0.6])
def test_sphere_sliding_starts_rolling(hypothesis, e):
    """Angular momentum about the contact point, m v R + I ω, is conserved; rolling after:
    v⁺ = Rω⁺ ⇒ v⁺ = (5v⁻ + 2Rω⁻)/7."""
    v = np.array([1.5, -2.0, -1.0])
    v_plus = CoulombImpact(2.0, e, hypothesis)(SPHERE_A, SPHERE_GRAD, v, tangent=SPHERE_T)
    roll = (5.0 * v[0] + 2.0 * SPHERE_R * v[2]) / 7.0
    np.testing.assert_allclose(v_plus, [roll, -e * v[1], roll / SPHERE_R], rtol=1e-13,
                               atol=1e-14)


@pytest.mark.parametrize("hypothesis", HYPOTHESES)
def test_sphere_keeps_sliding_when_friction_is_too_small(hypothesis):
    """W_nt = 0: P_n = m(1 + e)|v_y| under every hypothesis, P_t = −μ P_n sgn(ẋ − Rω) while
    the slip does not stop (μ(1 + e)|v_y| W_tt < |ẋ − Rω|, W_tt = 7/(2m))."""
    mu, e = 0.1, 0.5
    v = np.array([1.5, -2.0, -1.0])
    frame = ContactFrame.from_metric(SPHERE_A, SPHERE_GRAD, SPHERE_T)
    result = CoulombImpact(mu, e, hypothesis).resolve(frame, v)
    Pn = SPHERE_M * (1.0 + e) * 2.0
    Pt = -mu * Pn
    expected = [v[0] + Pt / SPHERE_M, -e * v[1], v[2] - SPHERE_R * Pt / SPHERE_A[2, 2]]
    np.testing.assert_allclose(result.v_plus, expected, rtol=1e-13)
    assert result.regime is ImpactRegime.SLIP


# ------------------------------------------------------------------ limits and invariances
def _random_contact(seed, n=3, k=1):
    rng = np.random.default_rng(seed)
    X = rng.standard_normal((n, n))
    A = X @ X.T + 0.3 * np.eye(n)
    grad = rng.standard_normal(n)
    T = rng.standard_normal((k, n)) if k > 1 else rng.standard_normal(n)
    v = rng.standard_normal(n)
    return A, grad, T, (v if grad @ v < 0 else -v)


@pytest.mark.parametrize("hypothesis", HYPOTHESES)
@pytest.mark.parametrize(("seed", "n", "k"), [(1, 2, 1), (2, 3, 1), (3, 4, 2), (4, 6, 2)])
def test_frictionless_reduces_to_newton(hypothesis, seed, n, k):
    A, grad, T, v = _random_contact(seed, n, k)
    np.testing.assert_allclose(CoulombImpact(0.0, 0.7, hypothesis)(A, grad, v, tangent=T),
                               hybrid.Newton(0.7)(A, grad, v), rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("hypothesis", HYPOTHESES)
def test_rod_described_by_its_contact_point_gives_the_same_motion(hypothesis):
    """q′ = (x_p, y_p, θ), the lower end: x = x_p + (L/2) cos θ, y = y_p + (L/2) sin θ, so
    q̇ = J q̇′ with J = [[1, 0, −(L/2) sin θ], [0, 1, (L/2) cos θ], [0, 0, 1]],
    A′ = JᵀAJ, ∇f′ = Jᵀ∇f = (0, 1, 0), T′ = T J = (1, 0, 0)."""
    J = np.array([[1.0, 0.0, -ROD_C], [0.0, 1.0, ROD_C], [0.0, 0.0, 1.0]])
    grad_p, T_p = J.T @ ROD_GRAD, ROD_T @ J
    np.testing.assert_allclose([grad_p, T_p], [[0, 1, 0], [1, 0, 0]], atol=1e-15)
    law = CoulombImpact(0.55, 0.9, hypothesis)
    v_plus_p = law(J.T @ ROD_A @ J, grad_p, np.linalg.solve(J, ROD_V), tangent=T_p)
    np.testing.assert_allclose(J @ v_plus_p, law(ROD_A, ROD_GRAD, ROD_V, tangent=ROD_T),
                               rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("hypothesis", HYPOTHESES)
def test_spatial_incidence_in_a_plane_equals_the_planar_impact(hypothesis):
    """The rod with an out-of-plane coordinate z (mass 1) and the second tangent row
    (0, 0, 0, 1): with ż = 0 the slip stays in the plane and the planar answer comes out."""
    A = np.diag([1.0, 1.0, 1.0 / 12.0, 1.0])
    grad = np.append(ROD_GRAD, 0.0)
    T = np.array([np.append(ROD_T, 0.0), [0.0, 0.0, 0.0, 1.0]])
    law = CoulombImpact(0.55, 0.9, hypothesis)
    v_plus = law(A, grad, np.append(ROD_V, 0.0), tangent=T)
    np.testing.assert_allclose(v_plus, np.append(_rod_by_hand(hypothesis)[0], 0.0),
                               rtol=1e-12, atol=1e-13)


# ------------------------------------------------------------------ rotating slip (k = 2)
def _body_3d():
    """A rigid body, q̇ = (v, ω) (centre velocity, angular velocity, principal axes along the
    world axes), touching the floor z = 0 at r = (0.3, −0.2, −0.5) from its centre: the
    contact point moves with v + ω × r = J_p q̇, J_p = [I | −[r]×]."""
    r = np.array([0.3, -0.2, -0.5])
    cross = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
    Jp = np.hstack([np.eye(3), -cross])
    A = np.diag([1.0, 1.0, 1.0, 0.04, 0.08, 0.1])
    v = np.array([1.0, 0.3, -1.0, 0.5, -0.8, 0.2])
    return A, Jp[2], Jp[:2], v


def _rk4_impulse(W, u0, mu, e, hypothesis, steps=20000):
    """The impulse ODE du/dp = W (1, −μ û_t), dP_t/dp = −μ û_t, dw/dp = u_n by classical
    fourth-order Runge–Kutta with a fixed step; each end (u_n = 0, then the hypothesis) is
    located by bisection on the length of the last step. Valid while the slip does not stop."""

    def rhs(y):
        ut = y[1:3]
        s = ut / np.linalg.norm(ut)
        dP = -mu * s
        return np.concatenate((W[:, 0] + W[:, 1:] @ dP, dP, [y[0]]))

    def rk4(y, h):
        k1 = rhs(y)
        k2 = rhs(y + 0.5 * h * k1)
        k3 = rhs(y + 0.5 * h * k2)
        k4 = rhs(y + h * k3)
        return y + h / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)

    def run(y, p, goal, h):
        while goal(rk4(y, h), p + h) < 0.0:
            y, p = rk4(y, h), p + h
        lo, hi = 0.0, h
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if goal(rk4(y, mid), p + mid) < 0.0 else (lo, mid)
        return rk4(y, hi), p + hi

    h = -u0[0] / W[0, 0] / steps * 4.0
    y, p = run(np.concatenate((u0, [0.0, 0.0, 0.0])), 0.0, lambda y, p: y[0], h)
    pc, wc = p, y[5]
    goal = {"newton": lambda y, p: y[0] + e * u0[0],
            "poisson": lambda y, p: p - (1.0 + e) * pc,
            "stronge": lambda y, p: y[5] - (1.0 - e * e) * wc}[hypothesis]
    y, p = run(y, p, goal, h)
    return np.array([p, y[3], y[4]]), y[1:3]


@pytest.mark.parametrize("hypothesis", HYPOTHESES)
def test_rotating_slip_matches_an_independent_integration(hypothesis):
    A, grad, T, v = _body_3d()
    mu, e = 0.25, 0.8
    G = np.vstack([grad, T])
    W = G @ np.linalg.solve(A, G.T)
    P, ut_end = _rk4_impulse(W, G @ v, mu, e, hypothesis)
    u0t = (G @ v)[1:]
    turn = math.degrees(math.acos(ut_end @ u0t / np.linalg.norm(ut_end) / np.linalg.norm(u0t)))
    assert turn > 10.0  # the slip direction rotates
    expected = v + np.linalg.solve(A, G.T @ P)
    frame = ContactFrame.from_metric(A, grad, T)
    result = CoulombImpact(mu, e, hypothesis).resolve(frame, v)
    assert result.regime is ImpactRegime.SLIP
    np.testing.assert_allclose(result.v_plus, expected, rtol=1e-10, atol=1e-10)


# ------------------------------------------------------------------ energy (hypothesis)
@st.composite
def _incidences(draw, k):
    n = 3 if k == 1 else 6
    seed = draw(st.integers(0, 2 ** 32 - 1))
    rng = np.random.default_rng(seed)
    X = rng.standard_normal((n, n))
    A = X @ X.T + 0.05 * np.eye(n)
    grad = rng.standard_normal(n)
    T = rng.standard_normal((k, n))
    v = rng.standard_normal(n)
    mu = draw(st.floats(0.0, 3.0))
    e = draw(st.floats(0.0, 1.0))
    return A, grad, T, (v if grad @ v < 0 else -v), mu, e


@pytest.mark.parametrize("hypothesis", ["poisson", "stronge"])
@given(case=_incidences(1))
def test_planar_impact_never_creates_energy(hypothesis, case):
    A, grad, T, v, mu, e = case
    v_plus = CoulombImpact(mu, e, hypothesis)(A, grad, v, tangent=T)
    assert _energy(A, v_plus) <= _energy(A, v) * (1.0 + 1e-12)


@pytest.mark.parametrize("hypothesis", ["poisson", "stronge"])
@given(case=_incidences(2))
def test_spatial_impact_never_creates_energy(hypothesis, case):
    A, grad, T, v, mu, e = case
    v_plus = CoulombImpact(mu, e, hypothesis)(A, grad, v, tangent=T)
    assert _energy(A, v_plus) <= _energy(A, v) * (1.0 + 1e-10)


@pytest.mark.parametrize("hypothesis", HYPOTHESES)
@given(case=_incidences(1))
def test_impulse_acts_at_the_contact_point(hypothesis, case):
    """A Δv = Gᵀ P: the angular momentum about the contact point is unchanged, so the jump
    lies in A⁻¹ span(∇f, T) (checked by projecting it out)."""
    A, grad, T, v, mu, e = case
    dv = CoulombImpact(mu, e, hypothesis)(A, grad, v, tangent=T) - v
    G = np.vstack([grad, T])
    B = np.linalg.solve(A, G.T)
    rest = dv - B @ np.linalg.lstsq(B, dv, rcond=None)[0]
    assert np.linalg.norm(rest) <= 1e-10 * max(np.linalg.norm(dv), np.linalg.norm(v))


# ------------------------------------------------------------------ the Jacobian
@pytest.mark.parametrize("hypothesis", HYPOTHESES)
@pytest.mark.parametrize("case", ["rod", "rotating"])
def test_jacobian_obeys_euler_homogeneity(hypothesis, case):
    """v⁺ is positively homogeneous of degree one in v⁻, so J(v⁻) v⁻ = v⁺."""
    if case == "rod":
        A, grad, T, v = ROD_A, ROD_GRAD, ROD_T, ROD_V
    else:
        A, grad, T, v = _body_3d()
    law = CoulombImpact(0.25 if case == "rotating" else 0.55, 0.8, hypothesis)
    J = law.jacobian(A, grad, v, tangent=T)
    np.testing.assert_allclose(J @ v, law(A, grad, v, tangent=T), rtol=1e-8, atol=1e-8)


@pytest.mark.parametrize("hypothesis", HYPOTHESES)
def test_jacobian_matches_differences_of_the_law_with_a_tangent(hypothesis):
    """Fourth-order central differences of the whole law on the rod (regime REVERSAL, away
    from the boundaries: the slip stops at p₁ = 4/23, well inside compression)."""
    law = CoulombImpact(0.55, 0.9, hypothesis)
    h = 1e-4

    def f(x):
        return law(ROD_A, ROD_GRAD, x, tangent=ROD_T)

    E = np.eye(3)
    Jfd = np.column_stack([(-f(ROD_V + 2 * h * E[j]) + 8 * f(ROD_V + h * E[j])
                            - 8 * f(ROD_V - h * E[j]) + f(ROD_V - 2 * h * E[j])) / (12 * h)
                           for j in range(3)])
    np.testing.assert_allclose(law.jacobian(ROD_A, ROD_GRAD, ROD_V, tangent=ROD_T), Jfd,
                               rtol=0, atol=1e-9 * np.abs(Jfd).max())


# ------------------------------------------------------------------ configuration
@pytest.mark.parametrize("given_as", ["stronge", Restitution.STRONGE])
def test_restitution_is_stored_as_the_enum(given_as):
    assert CoulombImpact(0.3, 0.5, given_as).restitution is Restitution.STRONGE


def test_default_restitution_is_poisson():
    assert CoulombImpact(0.3, 0.5).restitution is Restitution.POISSON


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"mu": -0.1, "e": 0.5}, r"`mu` must be >= 0; got -0\.1"),
    ({"mu": math.nan, "e": 0.5}, "`mu` must be"),
    ({"mu": math.inf, "e": 0.5}, "`mu` must be"),
    ({"mu": 0.3, "e": 1.3}, r"`e` must .*\[0, 1\]"),
    ({"mu": 0.3, "e": -0.1}, r"`e` must .*\[0, 1\]"),
    ({"mu": 0.3, "e": math.nan}, "`e` must"),
    ({"mu": 0.3, "e": 0.5, "restitution": "routh"},
     "`restitution` must be 'newton', 'poisson' or 'stronge'.*'routh'"),
    ({"mu": 0.3, "e": 0.5, "restitution": 2}, "`restitution` must be"),
])
def test_bad_configuration_is_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        CoulombImpact(**kwargs)


@pytest.mark.parametrize(("tangent", "match"), [
    (np.ones(4), r"`tangent` must have shape \(3,\) or \(k, 3\)"),
    (np.ones((3, 3)), r"`tangent` must have shape \(3,\) or \(k, 3\) with k = 1 or 2"),
    (np.ones((1, 2, 3)), r"`tangent` must have shape"),
    (np.array([1.0, np.nan, 0.0]), "`tangent` must be finite"),
    (np.zeros(3), "`tangent` rows must be nonzero"),
    (2.0 * ROD_GRAD, "`tangent` rows must be linearly independent of `grad_f`"),
    (np.array([ROD_T, 3.0 * ROD_T]), "`tangent` rows must be linearly independent"),
    ("abc", "`tangent` must be an array of real numbers"),
])
def test_bad_tangent_is_named(tangent, match):
    with pytest.raises(ValueError, match=match):
        CoulombImpact(0.3, 0.5)(ROD_A, ROD_GRAD, ROD_V, tangent=tangent)


def test_receding_velocity_is_unchanged_with_no_regime():
    frame = ContactFrame.from_metric(ROD_A, ROD_GRAD, ROD_T)
    result = CoulombImpact(0.3, 0.5).resolve(frame, -ROD_V)
    np.testing.assert_array_equal(result.v_plus, -ROD_V)
    assert result.regime is None


# ------------------------------------------------------------------ in the engine
def _rod_system(law, g=9.81, one_end=False):
    if one_end:
        return rb.body([[-0.5, 0.0]], 1.0, 1.0 / 12.0, law=law, g=g, names=["left end"])
    return rb.rod(1.0, 1.0, law=law, g=g)


@pytest.mark.parametrize("hypothesis", HYPOTHESES)
def test_simulated_rod_records_the_hand_impact(hypothesis):
    """Without gravity the rod reaches the floor at 45° with the velocity of the hand case."""
    law = CoulombImpact(0.55, 0.9, hypothesis)
    q0 = np.array([0.0, ROD_C + 0.1, math.pi / 4])  # lower end 0.1 above the floor
    traj = hybrid.simulate(_rod_system(law, g=0.0), q0, ROD_V, (0.0, 0.2), max_impacts=1)
    imp = traj.impacts[0]
    expected, Pn, Pt = _rod_by_hand(hypothesis)
    assert (imp.t, imp.constraint, imp.regime) == (pytest.approx(0.1, rel=1e-9), 0,
                                                   ImpactRegime.REVERSAL)
    np.testing.assert_allclose(imp.v_plus, expected, rtol=1e-9, atol=1e-9)
    assert imp.impulse_normal == pytest.approx(Pn, rel=1e-9)
    np.testing.assert_allclose(imp.impulse_tangent, [Pt], rtol=1e-9)


@pytest.mark.parametrize("hypothesis", HYPOTHESES)
def test_recorded_impulse_is_the_contact_impulse(hypothesis):
    """impulse = A(v⁺ − v⁻) = P_n ∇f + P_t T at the recorded configuration."""
    traj = hybrid.simulate(_rod_system(CoulombImpact(0.55, 0.9, hypothesis)),
                           [0.0, 0.5, math.pi / 4], [0.5, 0.0, 0.0], (0.0, 1.0), max_impacts=6)
    for imp in traj.impacts:
        a = -0.5 if imp.constraint == 0 else 0.5
        th = imp.q[2]
        grad = np.array([0.0, 1.0, a * math.cos(th)])
        T = np.array([1.0, 0.0, -a * math.sin(th)])
        np.testing.assert_allclose(imp.impulse, ROD_A @ (imp.v_plus - imp.v_minus), rtol=1e-13)
        np.testing.assert_allclose(imp.impulse, imp.impulse_normal * grad
                                   + imp.impulse_tangent[0] * T, rtol=1e-10, atol=1e-12)


def test_metric_law_records_have_no_regime_and_no_tangential_impulse():
    traj = hybrid.simulate(hybrid.MechanicalSystem(
        np.eye(2), lambda t, q, v: np.array([0.0, -9.81]),
        [hybrid.Constraint(lambda t, q: q[1], lambda t, q: np.array([0.0, 1.0]),
                           law=hybrid.Newton(0.5))]), [0.0, 1.0], [1.0, 0.0], (0.0, 1.0),
        max_impacts=1)
    imp = traj.impacts[0]
    assert imp.regime is None and imp.impulse_tangent is None
    assert imp.impulse_normal == pytest.approx(1.5 * math.sqrt(2 * 9.81), rel=1e-9)


@pytest.mark.parametrize("hypothesis", HYPOTHESES)
@pytest.mark.parametrize(("mu", "start"), [
    (0.3, ([0.0, 0.6, 0.7], [0.5, 0.0, 0.0])),
    (0.1, ([0.0, 0.6, 0.9], [2.0, 0.0, 1.0])),
])
def test_poincare_jacobian_methods_agree_through_a_coulomb_impact(hypothesis, mu, start):
    """A rod with one rough end, the return map of that end's impacts: variational (saltation
    with the law's Jacobian) against finite differences of the whole map."""
    sysm = _rod_system(CoulombImpact(mu, 0.8, hypothesis), one_end=True)
    pm = hybrid.PoincareMap(sysm, hybrid.ImpactSection(0))
    t, q, v = pm(0.0, np.array(start[0]), np.array(start[1]))
    lin = pm.linearize(t, q, v)
    assert any(imp.regime is not None for imp in lin.trajectory.impacts)
    Jf = pm.jacobian(t, q, v, method="fd")
    np.testing.assert_allclose(lin.jacobian, Jf, rtol=2e-6, atol=2e-6 * np.abs(Jf).max())


@pytest.mark.parametrize("hypothesis", HYPOTHESES)
@given(case=st.one_of(_incidences(1), _incidences(2)))
def test_total_impulse_lies_in_the_friction_cone(hypothesis, case):
    """Coulomb's law holds at every instant of the impact, so the total impulse, an integral
    of impulses inside the (convex) cone, satisfies P_n ≥ 0 and |P_t| ≤ μ P_n."""
    A, grad, T, v, mu, e = case
    frame = ContactFrame.from_metric(A, grad, T)
    result = CoulombImpact(mu, e, hypothesis).resolve(frame, v)
    _, Pn, Pt = frame.impulse_components(result.v_plus - v)
    assert Pn >= 0.0
    assert np.linalg.norm(Pt) <= mu * Pn * (1.0 + 1e-9) + 1e-12 * np.linalg.norm(v)


@pytest.mark.parametrize("hypothesis", HYPOTHESES)
@pytest.mark.parametrize(("n", "k"), [(3, 1), (6, 2)])
def test_a_sticking_impact_ends_with_the_contact_point_at_rest_tangentially(hypothesis, n, k):
    """Over 60 random incidences (μ up to 3), every one reported STICK has T v⁺ = 0."""
    stuck = 0
    for seed in range(60):
        A, grad, T, v = _random_contact(100 + seed, n, k)
        mu = 3.0 * np.random.default_rng(seed).random()
        result = CoulombImpact(mu, 0.5, hypothesis).resolve(ContactFrame.from_metric(
            A, grad, T), v)
        if result.regime is ImpactRegime.STICK:
            stuck += 1
            assert np.linalg.norm(T @ result.v_plus) <= 1e-9 * np.linalg.norm(v)
    assert stuck >= 10
