"""systems.rigid_body: a rod and a block on a floor, against closed forms of rigid-body statics
and dynamics (resting loads, a flat landing, a frictionless fall, a push against friction)."""

import numpy as np
import pytest
from scipy.integrate import quad

import hybrid
from hybrid import ContactEnd, SlipState, simulate
from systems import rigid_body as rb

G = 9.81


def _world(q, point):
    """The world position of body point (a, b) at q = (x, y, θ), by the rotation matrix."""
    c, s = np.cos(q[2]), np.sin(q[2])
    return q[:2] + np.array([[c, -s], [s, c]]) @ np.asarray(point)


# ------------------------------------------------------------------ geometry
BLOCK_CORNERS = [(-0.5, -0.2), (0.5, -0.2), (0.5, 0.2), (-0.5, 0.2)]


@pytest.mark.parametrize("i, corner", list(enumerate(BLOCK_CORNERS)))
def test_block_gap_is_the_height_of_its_corner(i, corner):
    c = rb.block(0.5, 0.2, 1.0, 0.5).constraints[i]
    for q in ([0.1, 0.7, 0.3], [-2.0, 1.1, 2.5], [0.0, 0.2, 0.0]):
        q = np.array(q)
        assert c.gap_value(0.0, q) == pytest.approx(_world(q, corner)[1], abs=1e-15)


@pytest.mark.parametrize("i, corner", list(enumerate(BLOCK_CORNERS)))
def test_block_gradient_and_tangent_are_the_derivatives_of_the_corner(i, corner):
    """∇f = ∂y_p/∂q and T = ∂x_p/∂q, against central differences of the rotated point."""
    c = rb.block(0.5, 0.2, 1.0, 0.5, mu=0.3).constraints[i]
    q, h = np.array([0.4, 0.9, 0.7]), 1e-6
    jac = np.column_stack([(_world(q + h * d, corner) - _world(q - h * d, corner)) / (2 * h)
                           for d in np.eye(3)])
    np.testing.assert_allclose(c.gradient_value(0.0, q), jac[1], atol=1e-9)
    np.testing.assert_allclose(c.tangent_value(0.0, q)[0], jac[0], atol=1e-9)


def test_gap_curvature_term_is_the_second_derivative_of_the_corner_height():
    """γ = f̈ − ∇f·q̈ for a body rotating at constant rate: f̈ of y_p(θ(t)) by differences."""
    c = rb.rod(1.2, 1.0, 0.5).constraints[1]
    q, v, h = np.array([0.0, 1.0, 0.4]), np.array([0.0, 0.0, 2.5]), 1e-4
    y = [_world(q + k * h * v, (0.6, 0.0))[1] for k in (-1, 0, 1)]
    assert c.gamma_value(0.0, q, v) == pytest.approx((y[0] - 2 * y[1] + y[2]) / h**2, rel=1e-7)


# ------------------------------------------------------------------ statics
@pytest.mark.parametrize("m, w, h", [(2.0, 0.5, 0.2), (0.7, 0.1, 0.9)])
def test_block_resting_flat_carries_half_its_weight_on_each_lower_corner(m, w, h):
    traj = simulate(rb.block(w, h, m, 0.0), [0.3, h, 0.0], [0.0, 0.0, 0.0], (0.0, 1.0))
    t = np.linspace(0.0, 1.0, 5)
    np.testing.assert_allclose(traj.contact_force(t),
                               np.tile([m * G / 2, m * G / 2, 0.0, 0.0], (5, 1)), rtol=1e-12)


# ------------------------------------------------------------------ a rod dropped flat
@pytest.mark.parametrize("e", [0.0, 0.5])
def test_rod_dropped_flat_lands_on_both_ends_at_once(e):
    height = 0.5
    traj = simulate(rb.rod(1.0, 1.0, e), [0.0, height, 0.0], [0.0, 0.0, 0.0], (0.0, 3.0))
    first = [imp for imp in traj.impacts if imp.t == traj.impacts[0].t]
    assert traj.impacts[0].t == pytest.approx(np.sqrt(2 * height / G), rel=1e-12)
    assert {imp.constraint for imp in first} == {0, 1}
    # resolved together: a sequential sweep (e > 0) or its plastic completion (e = 0)
    assert {imp.kind for imp in first} <= {hybrid.ImpactKind.SIMULTANEOUS,
                                           hybrid.ImpactKind.CAPTURE}


@pytest.mark.parametrize("e", [0.0, 0.5])
def test_rod_dropped_flat_comes_to_rest_on_both_ends_carrying_its_weight(e):
    m = 1.3
    traj = simulate(rb.rod(1.0, m, e), [0.0, 0.5, 0.0], [0.0, 0.0, 0.0], (0.0, 3.0))
    assert traj.status is hybrid.Status.COMPLETED
    assert sorted(c.constraint for c in traj.contacts
                  if c.ended_by is ContactEnd.END_OF_RUN) == [0, 1]
    t = np.linspace(2.0, 3.0, 5)
    assert traj.contact_force(t).sum(axis=1) == pytest.approx(np.full(5, m * G), rel=1e-12)
    q, v = traj(3.0)
    np.testing.assert_allclose(v, 0.0, atol=1e-12)
    np.testing.assert_allclose(q[1:], 0.0, atol=1e-12)


# ------------------------------------------------------------------ a rod falling on one end
def _falling_rod(theta0, m=1.3, L=0.8):
    """A rod standing at θ₀ on its right end on a frictionless floor, at rest."""
    q0 = [0.3, 0.5 * L * np.sin(theta0), -theta0]
    return simulate(rb.rod(L, m, 0.5), q0, [0.0, 0.0, 0.0], (0.0, 1.0))


THETAS = [0.3, np.pi / 3, 1.2]


@pytest.mark.parametrize("theta0", THETAS)
def test_rod_on_a_frictionless_floor_keeps_its_centre_above_the_same_point(theta0):
    """No horizontal force (frictionless contact, frictionless impacts): ẍ = 0, x = x₀."""
    q, _ = _falling_rod(theta0)(np.linspace(0.0, 1.0, 300))
    np.testing.assert_allclose(q[:, 0], 0.3, atol=1e-14)


@pytest.mark.parametrize("theta0", THETAS)
def test_rod_falling_on_one_end_conserves_energy(theta0):
    m, L = 1.3, 0.8
    traj = _falling_rod(theta0, m, L)
    q, v = traj(np.linspace(0.0, traj.impacts[0].t * (1 - 1e-9), 200))
    energy = (0.5 * (m * v[:, 0] ** 2 + m * v[:, 1] ** 2 + m * L * L / 12 * v[:, 2] ** 2)
              + m * G * q[:, 1])
    np.testing.assert_allclose(energy, energy[0], rtol=1e-9)


@pytest.mark.parametrize("theta0", THETAS)
def test_rod_falling_on_one_end_lands_flat_at_the_time_of_the_energy_integral(theta0):
    """With φ the angle to the floor, ½(m (L/2)² cos²φ + I) φ̇² = m g (L/2)(sin φ₀ − sin φ),
    so the fall takes ∫₀^φ₀ dφ/|φ̇| (quadrature with the 1/√ endpoint weight)."""
    m, L = 1.3, 0.8
    traj = _falling_rod(theta0, m, L)

    def smooth(u):  # |φ̇|⁻¹ √u at φ = φ₀ − u
        phi = theta0 - u
        k = m * (L / 2) ** 2 * np.cos(phi) ** 2 + m * L * L / 12
        drop = np.sin(theta0) - np.sin(phi)
        return np.sqrt(k * u / (2 * m * G * (L / 2) * drop)) if u > 0 else np.sqrt(
            k / (2 * m * G * (L / 2) * np.cos(theta0)))
    t_fall, _ = quad(smooth, 0.0, theta0, weight="alg", wvar=(-0.5, 0.0), epsabs=0,
                     epsrel=1e-13)
    landing = traj.impacts[0]
    assert landing.constraint == 0
    assert landing.t == pytest.approx(t_fall, rel=1e-9)


@pytest.mark.parametrize("theta0", THETAS)
def test_rod_released_on_one_end_starts_with_the_closed_form_floor_force(theta0):
    """At rest at angle θ₀: λ = m g / (1 + 3 cos²θ₀) (I = m L²/12)."""
    m = 1.3
    force = _falling_rod(theta0, m).contact_force(0.0)
    assert force == pytest.approx([0.0, m * G / (1 + 3 * np.cos(theta0) ** 2)], rel=1e-12)


# ------------------------------------------------------------------ a block pushed on a rough floor
M, W, H, MU = 2.0, 0.5, 0.1, 0.6  # μ h / w < 1: the push cannot tip the block


def _pushed_block(push):
    system = rb.block(W, H, M, 0.0, mu=MU, load=[push, 0.0, 0.0])
    return simulate(system, [0.0, H, 0.0], [0.0, 0.0, 0.0], (0.0, 1.0))


@pytest.mark.parametrize("ratio", [0.2, 0.5, 0.85, 0.95, 0.99, 0.999])
def test_block_pushed_inside_the_friction_cone_sticks(ratio):
    """P < μ m g: the total friction needed, P, is inside the total cone μ(λ₁ + λ₂) = μ m g.

    Both corners stick for every P below μ m g, up to 0.999 μ m g: the friction is split in
    proportion to the corners' loads (an equal split would put the lightly loaded rear corner
    out of its cone from P = μ m g / (1 + μ h / w) = 0.893 μ m g on, and make it slip).
    """
    traj = _pushed_block(ratio * MU * M * G)
    assert [[iv.state for iv in c.slip] for c in traj.contacts] == [[SlipState.STICK]] * 2
    q, v = traj(np.linspace(0.0, 1.0, 11))
    np.testing.assert_allclose(q, np.tile([0.0, H, 0.0], (11, 1)), atol=1e-12)


@pytest.mark.parametrize("ratio", [1.05, 1.5, 3.0])
def test_block_pushed_beyond_the_friction_cone_slides_with_coulomb_acceleration(ratio):
    """m ẍ = P − μ m g from rest: x = (P − μ m g) t² / (2m)."""
    push = ratio * MU * M * G
    traj = _pushed_block(push)
    assert [[iv.state for iv in c.slip] for c in traj.contacts] == [[SlipState.SLIP]] * 2
    t = np.linspace(0.1, 1.0, 10)
    q, _ = traj(t)
    np.testing.assert_allclose(q[:, 0], 0.5 * (push - MU * M * G) / M * t**2, rtol=1e-9)


@pytest.mark.parametrize("ratio", [0.5, 1.5])
def test_friction_at_the_corners_loads_the_leading_corner(ratio):
    """Moments about the centre: the friction F acting at the floor, a height h below the
    centre, shifts the normal load by w(λ_right − λ_left) = h |F|, with |F| = P sticking and
    μ m g sliding; friction applied at the centre would load both corners alike."""
    push = ratio * MU * M * G
    friction = min(push, MU * M * G)
    lam = _pushed_block(push).contact_force(np.linspace(0.0, 1.0, 5))
    np.testing.assert_allclose(lam[:, 1] - lam[:, 0], H * friction / W, rtol=1e-9)
    np.testing.assert_allclose(lam[:, 0] + lam[:, 1], M * G, rtol=1e-12)


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize("kwargs, match", [
    ({"length": 0.0}, "`length`"), ({"length": np.nan}, "`length`"),
    ({"mass": -1.0}, "`mass`"), ({"e": 1.3}, "`e`"), ({"mu": -0.1}, "`mu`"),
    ({"mu": np.nan}, "`mu`"), ({"g": -1.0}, "`g`"), ({"g": np.nan}, "`g`"),
    ({"load": [1.0, 0.0]}, "`load`"),
    ({"load": [np.inf, 0.0, 0.0]}, "`load`"),
])
def test_bad_rod_argument_is_named(kwargs, match):
    args = {"length": 1.0, "mass": 1.0, "e": 0.5} | kwargs
    with pytest.raises(ValueError, match=match):
        rb.rod(**args)


@pytest.mark.parametrize("kwargs, match", [
    ({"half_width": -0.5}, "`half_width`"), ({"half_height": "0.2"}, "`half_height`"),
    ({"mass": True}, "`mass`"), ({"e": -0.1}, "`e`"), ({"mu": -1.0}, "`mu`"),
])
def test_bad_block_argument_is_named(kwargs, match):
    args = {"half_width": 0.5, "half_height": 0.2, "mass": 1.0, "e": 0.5} | kwargs
    with pytest.raises(ValueError, match=match):
        rb.block(**args)


@pytest.mark.parametrize("kwargs, match", [
    ({"points": [1.0, 2.0]}, "`points`"), ({"points": [[0.0, np.nan]]}, "`points`"),
    ({"points": np.zeros((0, 2))}, "`points`"), ({"inertia": 0.0}, "`inertia`"),
    ({"names": ["a"]}, "`names`"),
])
def test_bad_body_argument_is_named(kwargs, match):
    args = {"points": [[-1.0, 0.0], [1.0, 0.0]], "mass": 1.0, "inertia": 0.1, "e": 0.5} | kwargs
    with pytest.raises(ValueError, match=match):
        rb.body(**args)
