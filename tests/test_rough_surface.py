"""RoughImpact on a physical surface (a constraint with `tangent`), hybrid/_laws/rough.py.

The micro-relief lives on the surface at the contact point: a facet of slope α is the
constraint with gradient g = cos α ∇f + sin α dᵀT, each micro-impact is Newton's in the metric
of A, facets are weighted by the contact point's flux −ν·u (u = [∇f; T] v). Every expected
value here is computed without the law: by rigid-body mechanics written out by hand (the
impulse of a rod's end on an inclined plane), by conservation of angular momentum about the
contact point, by the law without a tangent (the point mass, whose A-metric tangent is the
physical one), by a change of coordinates, and by the finite differences of a return map.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import hybrid
from hybrid import RoughImpact
from hybrid.relief import ConstantSlope, Profile, Sawtooth, SlopeDistribution

RELIEFS = {
    "sawtooth": Sawtooth(0.5),
    "constant-slope": ConstantSlope(0.7),
    "beckmann": SlopeDistribution.beckmann(0.5),
    "ggx": SlopeDistribution.ggx(0.4),
    "sinusoid": Profile.sinusoid(0.9),
}


# ------------------------------------------------------------------ a rod, q = (x, y, θ)
def _rod(m, L, inertia, theta):
    """A, ∇f, T of a rod's lower end (body point (−L/2, 0)) on the floor y = 0.

    The end is at p = (x − (L/2) cos θ, y − (L/2) sin θ): f = y − (L/2) sin θ, so
    ∇f = (0, 1, −(L/2) cos θ), and T = ∂p_x/∂q = (1, 0, (L/2) sin θ). The end relative to the
    centre is r = (−(L/2) cos θ, −(L/2) sin θ).
    """
    a = 0.5 * L
    A = np.diag([m, m, inertia])
    grad = np.array([0.0, 1.0, -a * math.cos(theta)])
    T = np.array([1.0, 0.0, a * math.sin(theta)])
    r = np.array([-a * math.cos(theta), -a * math.sin(theta)])
    return A, grad, T, r


def _cross(a, b):
    return a[0] * b[1] - a[1] * b[0]


def _angular_momentum_change(m, inertia, r, dv):
    """Change of the angular momentum about the (fixed) point where the end touches:
    L_c = m (r_G − c) × v_G + I ω with r_G − c = −r."""
    return m * _cross(-r, dv[:2]) + inertia * dv[2]


ROD_CASES = [  # (m, L, I, θ, v = (ẋ, ẏ, ω))
    (1.0, 1.0, 1.0 / 12.0, math.pi / 4, (0.5, -1.0, 0.0)),
    (2.0, 0.7, 0.05, 0.3, (-1.5, -0.4, 2.0)),
    (0.5, 1.3, 0.2, 1.2, (3.0, -0.2, 1.0)),     # grazing: only facets facing the motion
    (1.0, 1.0, 1.0 / 12.0, 0.9, (0.0, -1.0, 0.0)),
]


@pytest.mark.parametrize("relief", RELIEFS.values(), ids=RELIEFS.keys())
@pytest.mark.parametrize("case", ROD_CASES)
def test_angular_momentum_about_the_contact_point_is_conserved(relief, case):
    """Every micro-impulse acts at the contact point (along a combination of ∇f and T)."""
    m, L, inertia, theta, v = case
    A, grad, T, r = _rod(m, L, inertia, theta)
    v = np.array(v)
    dv = RoughImpact(relief, 0.6)(A, grad, v, tangent=T) - v
    p = m * np.linalg.norm(dv[:2])
    assert p > 0.1
    assert abs(_angular_momentum_change(m, inertia, r, dv)) <= 1e-14 * p * L


def test_without_tangent_the_rod_gets_a_couple():
    """The A-metric law (no tangent) tilts the facets into the rotation: the same impact then
    changes the angular momentum about the contact point by a finite fraction of |p| L (the
    check above can fail)."""
    m, L, inertia, theta, v = ROD_CASES[1]
    A, grad, T, r = _rod(m, L, inertia, theta)
    v = np.array(v)
    dv = RoughImpact(Sawtooth(0.5), 0.6)(A, grad, v) - v
    p = m * np.linalg.norm(dv[:2])
    assert abs(_angular_momentum_change(m, inertia, r, dv)) > 0.02 * p * L


def _sawtooth_by_hand(m, L, inertia, theta, v, slope, e):
    """The rod's end on a floor with a sawtooth of slope ±tan α, by rigid-body mechanics.

    Facet normals n± = (±sin α, cos α) (world frame), equal true areas. The end moves with
    w = v_G + ω × r = (ẋ − ω r_y, ẏ + ω r_x). A facet is reached when n·w < 0; the impact on
    it is the smooth impact of the end on an inclined plane: impulse J n with
    J = −(1 + e)(n·w) / (1/m + (r × n)²/I), Δv_G = J n/m, Δω = J (r × n)/I. The beam of
    trajectories meets the facets in proportion to their projected area, ½ (−n·w) each:
    Δv = Σ ½(−n·w) Δv_n / Σ ½(−n·w).
    """
    a = 0.5 * L
    r = np.array([-a * math.cos(theta), -a * math.sin(theta)])
    alpha = math.atan(slope)
    w = np.array([v[0] - v[2] * r[1], v[1] + v[2] * r[0]])
    num, den = np.zeros(3), 0.0
    for sign in (1.0, -1.0):
        nvec = np.array([sign * math.sin(alpha), math.cos(alpha)])
        wn = float(nvec @ w)
        if wn >= 0.0:
            continue
        rxn = _cross(r, nvec)
        J = -(1.0 + e) * wn / (1.0 / m + rxn ** 2 / inertia)
        dv = np.array([J * nvec[0] / m, J * nvec[1] / m, J * rxn / inertia])
        num += 0.5 * (-wn) * dv
        den += 0.5 * (-wn)
    return np.asarray(v, dtype=float) + num / den


@pytest.mark.parametrize("case", ROD_CASES)
@pytest.mark.parametrize("e", [0.0, 0.6, 1.0])
def test_rod_on_a_physical_sawtooth_averages_the_two_facet_impacts(case, e):
    m, L, inertia, theta, v = case
    A, grad, T, _ = _rod(m, L, inertia, theta)
    got = RoughImpact(Sawtooth(0.5), e)(A, grad, np.array(v), tangent=T)
    np.testing.assert_allclose(got, _sawtooth_by_hand(m, L, inertia, theta, v, 0.5, e),
                               rtol=1e-13, atol=1e-13)


def test_grazing_rod_reaches_only_the_facets_facing_the_motion():
    """At the grazing case only one facet is reached: the result is that facet's impact."""
    m, L, inertia, theta, v = ROD_CASES[2]
    A, grad, T, r = _rod(m, L, inertia, theta)
    w = np.array([v[0] - v[2] * r[1], v[1] + v[2] * r[0]])
    assert math.atan2(abs(w[0]), -w[1]) > 0.5 * math.pi - math.atan(0.5)
    alpha = math.atan(0.5)
    g = math.cos(alpha) * grad - math.sin(alpha) * T   # the facet (−sin α, cos α)
    expected = hybrid.Newton(0.6)(A, g, np.array(v))
    got = RoughImpact(Sawtooth(0.5), 0.6)(A, grad, np.array(v), tangent=T)
    np.testing.assert_allclose(got, expected, rtol=1e-13, atol=1e-13)


# ------------------------------------------------------------------ a spatial contact (k = 2)
def _spatial_body():
    """A rigid body, q̇ = (v, ω) (principal axes along the world axes), touching the floor
    z = 0 at r = (0.3, −0.2, −0.5) from its centre: the point moves with v + ω × r."""
    r = np.array([0.3, -0.2, -0.5])
    cross = np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
    Jp = np.hstack([np.eye(3), -cross])
    A = np.diag([1.0, 1.0, 1.0, 0.04, 0.08, 0.1])
    return A, Jp[2], Jp[:2]


def _average_of_newton_impacts(A, grad, T, v, facet_normals, e):
    """∫ w(φ) Newton_e(A, g_φ, v) dφ / ∫ w(φ) dφ, g_φ = cos α ∇f + sin α (T row combination),
    w = max(−g_φ·v, 0): the beam's flux on each facet, by adaptive quadrature."""
    from scipy.integrate import quad_vec

    newton = hybrid.Newton(e)

    def integrand(phi):
        g = facet_normals(phi) @ np.vstack([grad, T])
        w = max(-float(g @ v), 0.0)
        return np.append(w * newton(A, g, v) if w > 0 else np.zeros(v.shape[0]), w)

    total, _ = quad_vec(integrand, 0.0, 2.0 * math.pi, epsabs=1e-14, epsrel=1e-13,
                        limit=400)
    return total[:-1] / total[-1]


@pytest.mark.parametrize("v", [(1.0, 0.3, -1.0, 0.5, -0.8, 0.2), (0.1, 0.0, -1.0, 0.0, 0.0, 0.3),
                               (3.0, -2.0, -0.5, 1.0, 0.0, 0.0)])
def test_isotropic_relief_at_a_spatial_contact_averages_newton_over_azimuths(v):
    """ConstantSlope: facets ν(φ) = (cos α, sin α cos φ, sin α sin φ), φ uniform (W has
    eigenvalues 1, 5.6, 9.2: the 1/(νᵀWν) of each micro-impact matters). Measured ≤ 7e-15."""
    A, grad, T = _spatial_body()
    alpha = math.atan(0.7)
    expected = _average_of_newton_impacts(
        A, grad, T, np.array(v), lambda phi: np.array([math.cos(alpha),
                                                       math.sin(alpha) * math.cos(phi),
                                                       math.sin(alpha) * math.sin(phi)]), 0.6)
    got = RoughImpact(ConstantSlope(0.7), 0.6)(A, grad, np.array(v), tangent=T)
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=1e-12)


def test_ridged_relief_at_a_spatial_contact_has_its_ridges_across_the_slip():
    """Sawtooth at a spatial contact: the facets n° cos α ± û sin α, û = u_t/|u_t|."""
    A, grad, T = _spatial_body()
    v = np.array([1.0, 0.3, -1.0, 0.5, -0.8, 0.2])
    ut = T @ v
    uh = ut / np.linalg.norm(ut)
    alpha = math.atan(0.5)
    num, den = np.zeros(6), 0.0
    for sign in (1.0, -1.0):
        g = math.cos(alpha) * grad + sign * math.sin(alpha) * (uh @ T)
        w = max(-float(g @ v), 0.0)
        num += w * hybrid.Newton(0.6)(A, g, v)
        den += w
    got = RoughImpact(Sawtooth(0.5), 0.6)(A, grad, v, tangent=T)
    np.testing.assert_allclose(got, num / den, rtol=1e-13, atol=1e-13)


# ------------------------------------------------------------------ the point mass
def _point_mass(n, m, seed):
    """A = m I in a rotated frame: ∇f = c n̂ and T = c × (orthonormal rows of n̂^⊥) — the
    A-orthogonal complement of N scaled like ∇f (the physical tangent plane)."""
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    c = 1.7
    return m * np.eye(n), c * Q[:, 0], c * Q[:, 1:].T, Q


@pytest.mark.parametrize("relief", RELIEFS.values(), ids=RELIEFS.keys())
@pytest.mark.parametrize("n", [2, 3])
@pytest.mark.parametrize("tan_beta", [0.0, 0.3, 1.0, 4.0])
def test_point_mass_with_its_tangent_is_the_law_without_tangent(relief, n, tan_beta):
    """Measured ≤ 2e-15, except the slope distributions at a spatial contact (≤ 1.4e-14:
    about 10⁴ facet nodes summed)."""
    A, grad, T, Q = _point_mass(n, 2.3, n)
    d = np.zeros(n)
    d[1] = 1.0
    if n == 3:
        d[1:] = (0.6, 0.8)
    v = 1.3 * Q @ (tan_beta * d - np.eye(n)[0])
    law = RoughImpact(relief, 0.7)
    tol = 5e-14 if (n == 3 and isinstance(relief, SlopeDistribution)) else 1e-14
    np.testing.assert_allclose(law(A, grad, v, tangent=T), law(A, grad, v), rtol=0,
                               atol=tol * np.abs(v).max())


@pytest.mark.parametrize("relief", RELIEFS.values(), ids=RELIEFS.keys())
def test_point_mass_jacobian_with_its_tangent_is_the_one_without(relief):
    A, grad, T, Q = _point_mass(2, 2.3, 5)
    v = Q @ np.array([-1.0, 0.6])
    law = RoughImpact(relief, 0.7)
    np.testing.assert_allclose(law.jacobian(A, grad, v, tangent=T), law.jacobian(A, grad, v),
                               rtol=0, atol=1e-9)


# ------------------------------------------------------------------ energy
_ENERGY_RELIEFS = [Sawtooth(0.5), ConstantSlope(1.2), SlopeDistribution.beckmann(0.6),
                   Profile.sinusoid(1.0)]


@given(m=st.floats(0.1, 10.0), L=st.floats(0.1, 3.0), inertia_ratio=st.floats(0.01, 2.0),
       theta=st.floats(-3.1, 3.1), v=st.tuples(*[st.floats(-5.0, 5.0)] * 3),
       which=st.integers(0, len(_ENERGY_RELIEFS) - 1), e=st.floats(0.0, 1.0))
def test_rod_energy_never_increases(m, L, inertia_ratio, theta, v, which, e):
    """Each micro-impact is Newton's with e ≤ 1 and the average of their outcomes cannot have
    more energy (Jensen): T(v⁺) ≤ T(v⁻) over random rods, incidences and reliefs."""
    A, grad, T, _ = _rod(m, L, inertia_ratio * m * L * L, theta)
    v = np.array(v)
    if abs(grad @ v) < 1e-6 * (1.0 + np.abs(v).max()):
        return
    if grad @ v > 0:
        v = -v
    v_plus = RoughImpact(_ENERGY_RELIEFS[which], e)(A, grad, v, tangent=T)
    assert v_plus @ A @ v_plus <= (v @ A @ v) * (1.0 + 1e-12)


@given(seed=st.integers(0, 10 ** 6), which=st.integers(0, 2), e=st.floats(0.0, 1.0))
def test_spatial_contact_energy_never_increases(seed, which, e):
    """A random body (n = 6, random SPD A) touching at a point with two tangent rows."""
    rng = np.random.default_rng(seed)
    X = rng.standard_normal((6, 6))
    A = X @ X.T + 0.1 * np.eye(6)
    G = rng.standard_normal((3, 6))
    v = rng.standard_normal(6)
    if G[0] @ v > 0:
        v = -v
    v_plus = RoughImpact(_ENERGY_RELIEFS[which], e)(A, G[0], v, tangent=G[1:])
    assert v_plus @ A @ v_plus <= (v @ A @ v) * (1.0 + 1e-12)


# ------------------------------------------------------------------ coordinates
@pytest.mark.parametrize("relief", RELIEFS.values(), ids=RELIEFS.keys())
def test_rod_described_by_its_end_point_gives_the_same_motion(relief):
    """q′ = (x_e, y_e, θ), the lower end: x = x_e + (L/2) cos θ, y = y_e + (L/2) sin θ. The
    kinetic energy of the rod in these coordinates, by hand:
    A′ = [[m, 0, −m a sin θ], [0, m, m a cos θ], [−m a sin θ, m a cos θ, I + m a²]] (a = L/2);
    the end's gap is y_e: ∇f′ = (0, 1, 0), T′ = (1, 0, 0). Then q̇ = J q̇′ with
    J = [[1, 0, −a sin θ], [0, 1, a cos θ], [0, 0, 1]] must carry v′⁺ to v⁺."""
    m, L, inertia, theta, v = ROD_CASES[1]
    a = 0.5 * L
    A, grad, T, _ = _rod(m, L, inertia, theta)
    sn, cs = math.sin(theta), math.cos(theta)
    A_end = np.array([[m, 0.0, -m * a * sn], [0.0, m, m * a * cs],
                      [-m * a * sn, m * a * cs, inertia + m * a * a]])
    J = np.array([[1.0, 0.0, -a * sn], [0.0, 1.0, a * cs], [0.0, 0.0, 1.0]])
    v = np.array(v)
    law = RoughImpact(relief, 0.6)
    v_end_plus = law(A_end, np.array([0.0, 1.0, 0.0]), np.linalg.solve(J, v),
                     tangent=np.array([1.0, 0.0, 0.0]))
    np.testing.assert_allclose(J @ v_end_plus, law(A, grad, v, tangent=T), rtol=1e-12,
                               atol=1e-12)


def test_common_scale_of_gradient_and_tangent_cancels():
    """∇f and T scaled together (f = 3 × distance, T = 3 × the tangential displacement)."""
    m, L, inertia, theta, v = ROD_CASES[0]
    A, grad, T, _ = _rod(m, L, inertia, theta)
    law = RoughImpact(Sawtooth(0.5), 0.6)
    np.testing.assert_allclose(law(A, 3.0 * grad, np.array(v), tangent=3.0 * T),
                               law(A, grad, np.array(v), tangent=T), rtol=1e-14, atol=1e-14)


# ------------------------------------------------------------------ in the engine
def _end_constraint(b, law, name):
    """The floor y ≥ 0 for the rod's body point (b, 0), with its tangent row: the point is
    at (x + b cos θ, y + b sin θ)."""

    def gap(t, q):
        return q[1] + b * math.sin(q[2])

    def gradient(t, q):
        return np.array([0.0, 1.0, b * math.cos(q[2])])

    def tangent(t, q):
        return np.array([1.0, 0.0, -b * math.sin(q[2])])

    return hybrid.Constraint(gap, gradient, law=law, name=name, tangent=tangent)


def _rough_rod_system(law, g=9.81, both_ends=False):
    """A rod (m = L = 1, I = 1/12) whose lower end at θ ∈ (0, π) (body point (−1/2, 0)),
    and with `both_ends` also the other one, cannot enter the floor."""
    ends = [_end_constraint(-0.5, law, "left")]
    if both_ends:
        ends.append(_end_constraint(0.5, law, "right"))
    return hybrid.MechanicalSystem(np.diag([1.0, 1.0, 1.0 / 12.0]),
                                   lambda t, q, v: np.array([0.0, -g, 0.0]), ends)


def test_simulated_rod_conserves_angular_momentum_about_the_contact_point():
    """Every law impact of both ends: ΔL about the touching end is zero."""
    law = RoughImpact(Sawtooth(0.5), 0.7)
    traj = hybrid.simulate(_rough_rod_system(law, both_ends=True), [0.0, 0.8, 0.6],
                           [1.0, 0.0, 0.5], (0.0, 1.5), max_impacts=6)
    impacts = [imp for imp in traj.impacts if imp.kind is hybrid.ImpactKind.IMPACT]
    assert len(impacts) >= 3
    for imp in impacts:
        b = -0.5 if imp.constraint == 0 else 0.5
        r = b * np.array([math.cos(imp.q[2]), math.sin(imp.q[2])])
        dv = imp.v_plus - imp.v_minus
        p = np.linalg.norm(dv[:2])
        assert abs(_angular_momentum_change(1.0, 1.0 / 12.0, r, dv)) <= 1e-13 * p
        assert abs(imp.impulse_tangent[0]) > 1e-3 * p


def test_simulated_rod_impact_is_the_hand_computed_sawtooth_impact():
    traj = hybrid.simulate(_rough_rod_system(RoughImpact(Sawtooth(0.5), 0.7)),
                           [0.0, 0.8, 0.6], [1.0, 0.0, 0.5], (0.0, 1.5), max_impacts=1)
    imp = traj.impacts[0]
    np.testing.assert_allclose(
        imp.v_plus, _sawtooth_by_hand(1.0, 1.0, 1.0 / 12.0, imp.q[2], imp.v_minus, 0.5, 0.7),
        rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("relief", [Sawtooth(0.5), SlopeDistribution.beckmann(0.4),
                                    Profile.sinusoid(0.8)], ids=["sawtooth", "beckmann",
                                                                 "sinusoid"])
def test_poincare_jacobian_methods_agree_through_a_rough_surface_impact(relief):
    """The return map of the end's impacts: variational (saltation with the law's Jacobian
    on the physical surface) against finite differences of the whole map."""
    pm = hybrid.PoincareMap(_rough_rod_system(RoughImpact(relief, 0.8), both_ends=True),
                            hybrid.ImpactSection(0))
    t, q, v = pm(0.0, np.array([0.0, 0.6, 0.7]), np.array([0.5, 0.0, 0.0]))
    lin = pm.linearize(t, q, v)
    assert {imp.constraint for imp in lin.trajectory.impacts} == {0, 1}
    Jf = pm.jacobian(t, q, v, method="fd")
    np.testing.assert_allclose(lin.jacobian, Jf, rtol=2e-6, atol=2e-6 * np.abs(Jf).max())
