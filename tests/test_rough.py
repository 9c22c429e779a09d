"""RoughImpact: the constructive law (2.8) against closed forms, limits and Monte Carlo."""

from __future__ import annotations

import math

import independent
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from hybrid import Newton, RoughImpact
from hybrid.relief import ConstantSlope, Profile, Sawtooth, SlopeDistribution

RELIEFS = [
    Sawtooth(0.8),
    ConstantSlope(0.8),
    SlopeDistribution.beckmann(0.6),
    SlopeDistribution.ggx(0.4),
    Profile.sinusoid(1.2),
]
IDS = ["sawtooth", "constant-slope", "beckmann", "ggx", "sinusoid"]


def random_contact(rng, n):
    X = rng.standard_normal((n, n))
    A = X @ X.T + 0.5 * np.eye(n)
    grad = rng.standard_normal(n)
    v = rng.standard_normal(n)
    if grad @ v > 0:
        v = -v
    return A, grad, v


def plane_frame(A, grad):
    N = np.linalg.solve(A, grad)
    n0 = N / math.sqrt(grad @ N)
    return n0


# -- limits and closed forms -------------------------------------------------------------------

@pytest.mark.parametrize("relief", [Sawtooth(0.0), ConstantSlope(0.0), Profile.sinusoid(0.0),
                                    SlopeDistribution.beckmann(1e-9)],
                         ids=["sawtooth", "constant", "flat-profile", "beckmann-1e-9"])
@pytest.mark.parametrize("n", [2, 3, 5])
def test_zero_slope_recovers_newton(relief, n):
    """Property 5°: g ≡ 0 gives the smooth impact Δq̇ = −(1 + e)ḟ₋ A⁻¹∇f / |N|²."""
    rng = np.random.default_rng(n)
    for _ in range(5):
        A, grad, v = random_contact(rng, n)
        expected = Newton(0.7)(A, grad, v)
        got = RoughImpact(relief, 0.7)(A, grad, v)
        np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12 * np.abs(v).max())


@pytest.mark.parametrize("relief", [Sawtooth(0.9), ConstantSlope(0.9)], ids=["saw", "const"])
@pytest.mark.parametrize("n", [2, 3, 4])
def test_normal_impact_is_corrected_2_11(relief, n):
    """(2.11), sign corrected: Δq̇ = +(1 + e)|v_n| cos²α n° for v_l = 0."""
    rng = np.random.default_rng(10 + n)
    A, grad, _ = random_contact(rng, n)
    n0 = plane_frame(A, grad)
    v = -2.5 * n0
    e, ca = 0.4, math.cos(math.atan(0.9))
    dv = RoughImpact(relief, e)(A, grad, v) - v
    np.testing.assert_allclose(dv, (1 + e) * 2.5 * ca ** 2 * n0, rtol=1e-13, atol=1e-13)


def sawtooth_jump(ta, e, vn, vl):
    """Corrected (2.12)/(2.13) derived from (2.8) for facets (∓sin α, cos α), true-area weights.

    Coordinates (tangential, normal), vn < 0 ≤ vl: facet N₊ = (−sin α, cos α) faces the motion.
    """
    a = math.atan(ta)
    sa, ca = math.sin(a), math.cos(a)
    if math.atan2(vl, -vn) < math.pi / 2 - a:  # both facets reached: (2.12)
        return (1 + e) * np.array([-2 * vl * sa ** 2,
                                   vl ** 2 / abs(vn) * sa ** 2 + abs(vn) * ca ** 2])
    return (1 + e) * (vl * sa + abs(vn) * ca) * np.array([-sa, ca])  # (2.13)


@pytest.mark.parametrize("ta", [0.3, 1.0, 2.5])
@pytest.mark.parametrize("tb", [0.0, 0.2, 0.9, 1.5, 4.0, 30.0])
def test_sawtooth_matches_corrected_2_12_2_13(ta, tb):
    e = 0.55
    v = np.array([tb * 1.7, -1.7])
    got = RoughImpact(Sawtooth(ta), e)(np.eye(2), [0.0, 1.0], v) - v
    np.testing.assert_allclose(got, sawtooth_jump(ta, e, v[1], v[0]), rtol=1e-13, atol=1e-13)


def test_sawtooth_regime_boundary_is_continuous():
    ta = 0.8
    law = RoughImpact(Sawtooth(ta), 0.3)
    tb0 = 1.0 / ta
    lo = law(np.eye(2), [0, 1], [tb0 * (1 - 1e-9), -1.0])
    hi = law(np.eye(2), [0, 1], [tb0 * (1 + 1e-9), -1.0])
    np.testing.assert_allclose(lo, hi, atol=1e-8)


# -- properties 1°-2° of §3 ------------------------------------------------------------------

@pytest.mark.parametrize("relief", RELIEFS, ids=IDS)
@pytest.mark.parametrize("n", [2, 3, 4])
def test_jump_direction_independent_of_speed_and_in_plane_of_v_and_normal(relief, n):
    """1°: Δv(λv) = λ Δv(v); 2°: Δv ∈ span(n°, v) and (Δv_l, v_l) < 0 (A-metric)."""
    rng = np.random.default_rng(20 + n)
    law = RoughImpact(relief, 0.5)
    for _ in range(3):
        A, grad, v = random_contact(rng, n)
        dv = law(A, grad, v) - v
        dv3 = law(A, grad, 3.7 * v) - 3.7 * v
        np.testing.assert_allclose(dv3, 3.7 * dv, rtol=1e-11, atol=1e-12)
        n0 = plane_frame(A, grad)
        vl = v - (v @ A @ n0) * n0
        dvl = dv - (dv @ A @ n0) * n0
        # in the plane: the tangential jump is parallel to v_l
        cos = (dvl @ A @ vl) / math.sqrt((dvl @ A @ dvl) * (vl @ A @ vl))
        assert cos == pytest.approx(-1.0, abs=1e-10)
        assert dv @ A @ n0 > 0  # along +n°


# -- energy and coordinates ------------------------------------------------------------------

@given(seed=st.integers(0, 2 ** 31 - 1), n=st.integers(2, 4),
       which=st.sampled_from(range(len(RELIEFS))), e=st.floats(0.0, 1.0))
def test_kinetic_energy_never_increases(seed, n, which, e):
    """Averaging smooth impacts with e ≤ 1 cannot raise T = ½ vᵀAv (Jensen).

    See docs/rough-impact.md.
    """
    rng = np.random.default_rng(seed)
    A, grad, v = random_contact(rng, n)
    vp = RoughImpact(RELIEFS[which], e)(A, grad, v)
    T0, T1 = v @ A @ v, vp @ A @ vp
    assert T1 <= T0 * (1 + 1e-12)


@pytest.mark.parametrize("relief", RELIEFS, ids=IDS)
@pytest.mark.parametrize("n", [2, 3])
def test_independent_of_generalized_coordinates(relief, n):
    """q = T q′: A′ = TᵀAT, ∇f′ = Tᵀ∇f, v = Tv′ give the same physical jump and Jacobian."""
    rng = np.random.default_rng(30 + n)
    law = RoughImpact(relief, 0.35)
    A, grad, v = random_contact(rng, n)
    T = rng.standard_normal((n, n)) + 2 * np.eye(n)
    Ti = np.linalg.inv(T)
    A2, g2, v2 = T.T @ A @ T, T.T @ grad, Ti @ v
    np.testing.assert_allclose(T @ law(A2, g2, v2), law(A, grad, v), rtol=1e-10, atol=1e-11)
    J, J2 = law.jacobian(A, grad, v), law.jacobian(A2, g2, v2)
    np.testing.assert_allclose(T @ J2 @ Ti, J, rtol=1e-7, atol=1e-7)


# -- Monte Carlo checks ----------------------------------------------------------------------

def raycast_sawtooth(ta, tb, rays, rng, L=1.0):
    """First hits of straight trajectories on the triangle wave (independent implementation)."""
    h = ta * L / 4
    d = np.array([math.sin(math.atan(tb)), -math.cos(math.atan(tb))])
    x0 = rng.uniform(0, L, rays)
    y0 = h + 1e-9
    normals = np.empty((rays, 2))
    for i, x in enumerate(x0):
        best = math.inf
        for k in range(-1, 2 + int(4 * h * tb / L + 2)):
            for rising in (True, False):
                xa = k * L + (0.0 if rising else L / 2)
                ya = -h if rising else h
                xb, yb = xa + L / 2, (h if rising else -h)
                # solve (x, y0) + s d = (xa, ya) + u ((xb, yb) − (xa, ya))
                M = np.array([[d[0], -(xb - xa)], [d[1], -(yb - ya)]])
                if abs(np.linalg.det(M)) < 1e-15:
                    continue
                s, u = np.linalg.solve(M, [xa - x, ya - y0])
                if s > 0 and 0 <= u <= 1 and s < best:
                    best = s
                    nrm = np.array([-(yb - ya), xb - xa])
                    normals[i] = nrm / np.linalg.norm(nrm)
    return normals


@pytest.mark.parametrize("tb", [0.4, 1.1, 3.0])
def test_raycast_monte_carlo_on_sawtooth_agrees_with_2_8(tb):
    ta, e = 0.7, 0.5
    rng = np.random.default_rng(7)
    N = raycast_sawtooth(ta, tb, 4000, rng)
    v = np.array([tb, -1.0])
    jumps = -(1 + e) * (N @ v)[:, None] * N
    mean, se = jumps.mean(axis=0), jumps.std(axis=0, ddof=1) / math.sqrt(len(N))
    got = RoughImpact(Sawtooth(ta), e)(np.eye(2), [0, 1], v) - v
    assert np.all(np.abs(got - mean) <= 4 * se + 1e-12)


@pytest.mark.parametrize("tb", [0.3, 1.2, 4.0])
def test_constant_slope_3d_against_monte_carlo_over_azimuths(tb):
    ta, e = 1.3, 0.6
    rng = np.random.default_rng(11)
    a = math.atan(ta)
    phi = rng.uniform(0, 2 * math.pi, 200_000)
    N = np.stack([math.sin(a) * np.cos(phi), math.sin(a) * np.sin(phi),
                  np.full_like(phi, math.cos(a))], axis=1)
    v = np.array([tb, 0.0, -1.0])
    vn = N @ v
    hit = vn < 0
    num = np.where(hit, vn, 0.0)[:, None] ** 2 * N
    den = np.where(hit, vn, 0.0)
    est = -(1 + e) * num.mean(axis=0) / den.mean()
    # delta-method standard error of the ratio estimator
    r = -(1 + e) * (num + (est / (1 + e))[None, :] * den[:, None]) / den.mean()
    se = r.std(axis=0, ddof=1) / math.sqrt(len(phi))
    got = RoughImpact(ConstantSlope(ta), e)(np.eye(3), [0, 0, 1], v) - v
    assert np.all(np.abs(got - est) <= 4 * se + 1e-12)
    assert abs(got[1]) < 1e-14


# -- derivative ------------------------------------------------------------------------------

@pytest.mark.parametrize("relief", RELIEFS, ids=IDS)
@pytest.mark.parametrize("n", [2, 3, 4])
def test_jacobian_matches_finite_differences(relief, n):
    rng = np.random.default_rng(40 + n)
    law = RoughImpact(relief, 0.45)
    for _ in range(2):
        A, grad, v = random_contact(rng, n)
        J = law.jacobian(A, grad, v)
        h = 1e-5 * np.linalg.norm(v)
        E = np.eye(n)
        Jfd = np.stack([(-law(A, grad, v + 2 * h * E[j]) + 8 * law(A, grad, v + h * E[j])
                         - 8 * law(A, grad, v - h * E[j]) + law(A, grad, v - 2 * h * E[j]))
                        / (12 * h) for j in range(n)], axis=1)
        np.testing.assert_allclose(J, Jfd, rtol=1e-7, atol=1e-7)


@pytest.mark.parametrize("relief", RELIEFS, ids=IDS)
def test_smooth_through_normal_incidence(relief):
    """Near v_l = 0 the law and its Jacobian are continuous (needed by the §4 return map)."""
    law = RoughImpact(relief, 0.5)
    A, grad = np.eye(3), np.array([0.0, 0.0, 1.0])
    v0 = np.array([0.0, 0.0, -1.0])
    J0 = law.jacobian(A, grad, v0)
    for eps in (1e-9, 1e-6):
        for t in (np.array([1.0, 0, 0]), np.array([0.6, 0.8, 0])):
            v = v0 + eps * t
            np.testing.assert_allclose(law(A, grad, v), law(A, grad, v0) + J0 @ (v - v0),
                                       atol=1e-8 * eps + 1e-15)
            np.testing.assert_allclose(law.jacobian(A, grad, v), J0, atol=10 * eps + 1e-9)
    # the tangential block at v_l = 0 is −λ of (4.1): Δv_l = −λ v_l
    lam = independent.lambda_kappa(relief, 0.5, 3)[0]
    np.testing.assert_allclose(J0[:2, :2], (1 - lam) * np.eye(2), atol=1e-10)


def test_receding_velocity_is_unchanged():
    law = RoughImpact(Sawtooth(1.0), 0.5)
    v = np.array([0.3, 0.2])
    np.testing.assert_array_equal(law(np.eye(2), [0, 1], v), v)


def test_bad_arguments_get_clear_errors():
    with pytest.raises(ValueError, match=r"`e` must lie in \[0, 1\]; got 1.3."):
        RoughImpact(Sawtooth(1.0), 1.3)
    with pytest.raises(ValueError, match="`relief` must be a hybrid.relief.Relief"):
        RoughImpact(0.5, 0.5)
    with pytest.raises(ValueError, match="`v_rel` must have shape"):
        RoughImpact(Sawtooth(1.0), 0.5)(np.eye(2), [0, 1], [1, 2, 3])


def test_one_degree_of_freedom_is_rejected_by_check_dimension():
    with pytest.raises(ValueError, match="RoughImpact needs a system with n ≥ 2"):
        RoughImpact(Sawtooth(0.5), 0.5).check_dimension(1)


@pytest.mark.parametrize("n", [2, 3, np.int64(5)])
def test_two_or_more_degrees_of_freedom_pass_check_dimension(n):
    assert RoughImpact(Sawtooth(0.5), 0.5).check_dimension(n) is None


def test_one_degree_of_freedom_call_is_a_clear_error():
    with pytest.raises(ValueError, match="RoughImpact needs a system with n ≥ 2"):
        RoughImpact(Sawtooth(0.5), 0.5)(np.eye(1), [1.0], [-1.0])


def test_one_degree_of_freedom_system_fails_before_the_run():
    import hybrid

    floor = hybrid.Constraint(lambda t, q: q[0], lambda t, q: np.ones(1),
                              law=RoughImpact(Sawtooth(0.5), 0.5))
    ball = hybrid.MechanicalSystem(np.eye(1), lambda t, q, v: np.array([-9.81]), [floor])
    with pytest.raises(ValueError, match="RoughImpact needs a system with n ≥ 2") as info:
        hybrid.simulate(ball, [1.0], [0.0], (0.0, 1.0))
    assert not isinstance(info.value, hybrid.SimulationError)  # not mid-run, at the start
