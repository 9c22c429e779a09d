"""systems.rigid_body: a rod, a block and a disc on a floor, against closed forms of rigid-body
statics and dynamics (resting loads, a flat landing, a frictionless fall, a push against
friction, a sphere that starts rolling, Housner's rocking block)."""

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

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


# ------------------------------------------------------------------ the impact law of the corners
HYPOTHESES = ["newton", "poisson", "stronge"]


@pytest.mark.parametrize("make", [
    lambda law: rb.rod(1.0, 1.0, law=law),
    lambda law: rb.block(0.5, 0.2, 1.0, law=law),
    lambda law: rb.body([[0.1, -0.3], [0.4, 0.2], [-0.2, 0.0]], 1.0, 0.2, law=law),
])
def test_law_is_the_law_of_every_point(make):
    law = hybrid.CoulombImpact(0.4, 0.7, "stronge")
    assert all(c.law is law for c in make(law).constraints)


def test_restitution_gives_newton_impacts():
    assert all(c.law == hybrid.Newton(0.3) for c in rb.block(0.5, 0.2, 1.0, 0.3).constraints)


@pytest.mark.parametrize("make, points", [
    (lambda law: rb.rod(1.2, 1.0, law=law), [(-0.6, 0.0), (0.6, 0.0)]),
    (lambda law: rb.block(0.5, 0.2, 1.0, law=law), BLOCK_CORNERS),
])
def test_every_point_carries_the_tangent_of_its_contact_point(make, points):
    """T = ∂x_p/∂q of each body point, by central differences of the rotated point, when the
    body is given a law (and no sustained friction)."""
    constraints = make(hybrid.CoulombImpact(0.5, 0.5)).constraints
    q, h = np.array([0.4, 0.9, 0.7]), 1e-6
    for c, point in zip(constraints, points, strict=True):
        dx = [(_world(q + h * d, point)[0] - _world(q - h * d, point)[0]) / (2 * h)
              for d in np.eye(3)]
        np.testing.assert_allclose(c.tangent_value(0.0, q)[0], dx, atol=1e-9)


@pytest.mark.parametrize("hypothesis", HYPOTHESES)
def test_rough_plastic_corner_gives_housners_ratio_in_a_simulation(hypothesis):
    """The block pivoting on its lower-left corner lands on its lower-right corner: with
    CoulombImpact(large μ, e = 0) the recorded impact has ω₊/ω₋ = 1 − (3/2) sin²α,
    α = atan(b/h) (Housner 1963; angular momentum about the new corner)."""
    b, h = 0.2, 1.0
    traj = _rock(b, h, 0.1, hypothesis)
    imp = _impacts(traj)[0]
    assert imp.constraint == 1 and imp.regime is hybrid.ImpactRegime.STICK
    alpha = math.atan(b / h)
    assert imp.v_plus[2] / imp.v_minus[2] == pytest.approx(1.0 - 1.5 * math.sin(alpha) ** 2,
                                                           rel=1e-11)


# ------------------------------------------------------------------ Housner's rocking block
def _rock(b, h, theta0, hypothesis="poisson", t_end=5.0, q=None, v=None, t0=0.0, **kwargs):
    """A block (m = 1) released at rest on its lower-left corner at the tilt θ₀ > 0, rough
    plastic corners (CoulombImpact(10, 0)) and sustained friction μ = 10 (no sliding)."""
    block = rb.block(b, h, 1.0, mu=10.0, law=hybrid.CoulombImpact(10.0, 0.0, hypothesis))
    if q is None:
        q = [b * math.cos(theta0) - h * math.sin(theta0),
             b * math.sin(theta0) + h * math.cos(theta0), theta0]
        v = [0.0, 0.0, 0.0]
    return simulate(block, q, v, (t0, t0 + t_end), **kwargs)


def _impacts(traj):
    return [imp for imp in traj.impacts if imp.kind is not hybrid.ImpactKind.GRAZING]


def _housner_peaks(theta0, alpha, cycles):
    """Housner's recursion for the peak tilts φ_k of a rigid block rocking on rough plastic
    corners.

    Pivoting on a corner, the block is a compound pendulum: its centre is at the distance
    R = √(b² + h²) from the pivot, at the angle α − φ from the vertical (tilt φ ≥ 0 towards the
    pivot's side), so ½ I_O φ̇² + m g R cos(α − φ) is conserved (I_O = (4/3) m R²). From the
    peak φ_k (φ̇ = 0) to the impact (φ = 0): ½ I_O ω_k² = m g R (cos(α − φ_k) − cos α). The
    impact multiplies ω by r = 1 − (3/2) sin²α, the kinetic energy by r², and the block rises
    on the other corner to φ_{k+1} with ½ I_O r² ω_k² = m g R (cos(α − φ_{k+1}) − cos α):

        cos(α − φ_{k+1}) − cos α = r² (cos(α − φ_k) − cos α).

    Exact for the rigid block as long as the pivot neither slides nor lifts off.
    """
    r = 1.0 - 1.5 * math.sin(alpha) ** 2
    peaks = [theta0]
    for _ in range(cycles):
        c = math.cos(alpha) + r * r * (math.cos(alpha - peaks[-1]) - math.cos(alpha))
        peaks.append(alpha - math.acos(c))
    return np.array(peaks)


def _rocking(b, h, theta0, hypothesis, cycles):
    """The rocking block over `cycles` half-cycles in one run (stopped at impact cycles + 1),
    and the peak tilts |θ| between consecutive impacts (ω = 0, Brent on the dense output)."""
    traj = _rock(b, h, theta0, hypothesis, t_end=20.0, max_impacts=cycles + 1)
    imps = _impacts(traj)
    assert len(imps) == cycles + 1
    peaks = [theta0]
    for first, second in zip(imps, imps[1:]):
        ts = np.linspace(first.t, second.t, 200)[1:-1]
        w = traj(ts)[1][:, 2]
        j = int(np.flatnonzero(np.sign(w[1:]) != np.sign(w[:-1]))[0])
        tp = brentq(lambda s: traj(s)[1][2], ts[j], ts[j + 1], xtol=1e-15)
        peaks.append(abs(traj(tp)[0][2]))
    return traj, np.array(peaks)


@pytest.mark.parametrize("hypothesis", HYPOTHESES)
@pytest.mark.parametrize("b, h, ratio", [(0.2, 1.0, 0.6), (0.5, 1.0, 0.3)])
def test_rocking_block_amplitude_follows_housners_recursion(hypothesis, b, h, ratio):
    """Four half-cycles of rocking in one run of the contact mode (pivot sticking, the other
    corner free; at each impact the old pivot separates and its contact ends) against
    :func:`_housner_peaks`."""
    alpha = math.atan(b / h)
    _, peaks = _rocking(b, h, ratio * alpha, hypothesis, 4)
    np.testing.assert_allclose(peaks, _housner_peaks(ratio * alpha, alpha, 4), rtol=0,
                               atol=1e-10)


def test_rocking_block_pivots_on_one_sticking_corner_per_half_cycle():
    """Between impacts exactly one corner is in contact, sticking all along; the corners
    alternate, and each pivot's contact ends at the impact on the other corner (the impact
    makes it separate: before this was fixed the old pivot stayed in the mode and the block
    stopped flat at its first impact)."""
    traj, _ = _rocking(0.2, 1.0, 0.1, "poisson", 3)
    imps = _impacts(traj)
    assert [imp.constraint for imp in imps] == [1, 0, 1, 0]
    for first, second in zip(imps, imps[1:]):
        spans = [c for c in traj.contacts if first.t <= c.t_start < second.t]
        assert [c.constraint for c in spans] == [first.constraint]
        assert spans[0].t_end == second.t and spans[0].ended_by is hybrid.ContactEnd.IMPACT
        assert [iv.state for iv in spans[0].slip] == [SlipState.STICK]
    # the run stops at max_impacts with the last pivot's contact open: it ends STOPPED
    assert traj.status is hybrid.Status.MAX_IMPACTS
    assert traj.contacts[-1].ended_by is hybrid.ContactEnd.STOPPED


# ------------------------------------------------------------------ the disc and the sphere
R_DISC, M_DISC = 0.3, 2.0


def test_disc_gap_gradient_and_tangent():
    c = rb.disc(R_DISC, M_DISC, hybrid.Newton(0.5)).constraints[0]
    q = np.array([0.7, 1.1, 2.3])
    assert c.gap_value(0.0, q) == pytest.approx(1.1 - R_DISC, abs=1e-15)
    np.testing.assert_array_equal(c.gradient_value(0.0, q), [0.0, 1.0, 0.0])
    np.testing.assert_array_equal(c.tangent_value(0.0, q), [[1.0, 0.0, -R_DISC]])


def test_disc_rolling_clockwise_has_no_slip():
    """θ counts clockwise: rolling towards +x at speed v turns at θ̇ = v/R, slip ẋ − Rθ̇ = 0."""
    c = rb.disc(R_DISC, M_DISC, hybrid.Newton(0.5)).constraints[0]
    assert c.tangent_value(0.0, np.zeros(3)) @ [1.5, 0.0, 1.5 / R_DISC] == pytest.approx([0.0])


@pytest.mark.parametrize("inertia, expected", [(None, 0.5 * M_DISC * R_DISC**2),
                                               (0.01, 0.01)])
def test_disc_inertia(inertia, expected):
    sysm = rb.disc(R_DISC, M_DISC, hybrid.Newton(0.5), inertia=inertia)
    np.testing.assert_allclose(sysm.mass, np.diag([M_DISC, M_DISC, expected]), rtol=1e-15)


def _sphere(law, mu=None):
    return rb.disc(R_DISC, M_DISC, law, inertia=0.4 * M_DISC * R_DISC**2, mu=mu)


@pytest.mark.parametrize("hypothesis", HYPOTHESES)
@pytest.mark.parametrize("e", [0.0, 0.6])
def test_sliding_sphere_starts_rolling_at_a_rough_impact(hypothesis, e):
    """Dropped spinning on a floor with CoulombImpact(μ = 2, e) (the slip stops during the
    impact): angular momentum about the contact point, m v R + I ω, is conserved, and the
    sphere leaves rolling, v⁺ = Rω⁺ ⇒ v⁺ = (5v⁻ + 2Rω⁻)/7, v_y⁺ = −e v_y⁻."""
    law = hybrid.CoulombImpact(2.0, e, hypothesis)
    v0, w0, drop = 1.5, -4.0, 0.2
    traj = simulate(_sphere(law), [0.0, R_DISC + drop, 0.0], [v0, 0.0, w0], (0.0, 1.0),
                    max_impacts=1)
    imp = traj.impacts[0]
    roll = (5 * v0 + 2 * R_DISC * w0) / 7
    vy = -math.sqrt(2 * G * drop)
    assert imp.regime is hybrid.ImpactRegime.STICK
    np.testing.assert_allclose(imp.v_plus, [roll, -e * vy, roll / R_DISC], rtol=1e-10,
                               atol=1e-12)


MU_ROLL = 0.25
SLIDES = [(3.0, -2.0), (1.0, 8.0), (-2.0, 1.0)]  # (v₀, ω₀): slip ẋ − Rω of both signs


def _rolling_onset(v0, w0, inertia_ratio=0.4):
    """Sliding on the floor, friction ∓μ m g at the contact point (against the slip
    s = v − Rω): v̇ = ∓μg, ω̇ = ±μ m g R / I, so ṡ = ∓μ g (1 + m R²/I) and the slip stops at
    t* = |s₀| / (μ g (1 + m R²/I)); then v* = v₀ ∓ μ g t*. Sphere (I = (2/5) m R²):
    t* = 2|v₀ − Rω₀| / (7 μ g), v* = (5v₀ + 2Rω₀)/7."""
    s0 = v0 - R_DISC * w0
    t_star = abs(s0) / (MU_ROLL * G * (1.0 + 1.0 / inertia_ratio))
    return t_star, v0 - math.copysign(MU_ROLL * G * t_star, s0)


@pytest.mark.parametrize("v0, w0", SLIDES)
def test_sliding_sphere_sticks_at_the_closed_form_time(v0, w0):
    traj = simulate(_sphere(hybrid.Newton(0.0), MU_ROLL), [0.0, R_DISC, 0.0], [v0, 0.0, w0],
                    (0.0, 2.0))
    t_star, v_star = _rolling_onset(v0, w0)
    assert t_star == pytest.approx(2 * abs(v0 - R_DISC * w0) / (7 * MU_ROLL * G), rel=1e-15)
    assert v_star == pytest.approx((5 * v0 + 2 * R_DISC * w0) / 7, rel=1e-14)
    slip = traj.contacts[0].slip
    assert [iv.state for iv in slip] == [SlipState.SLIP, SlipState.STICK]
    assert slip[0].t_end == pytest.approx(t_star, rel=1e-10)


@pytest.mark.parametrize("v0, w0", SLIDES)
@pytest.mark.parametrize("inertia_ratio", [0.4, 0.5, 1.0])
def test_sliding_disc_rolls_on_at_constant_speed(v0, w0, inertia_ratio):
    """After t*: v = v* = Rω for good (sphere, solid disc, ring)."""
    sysm = rb.disc(R_DISC, M_DISC, hybrid.Newton(0.0),
                   inertia=inertia_ratio * M_DISC * R_DISC**2, mu=MU_ROLL)
    traj = simulate(sysm, [0.0, R_DISC, 0.0], [v0, 0.0, w0], (0.0, 2.0))
    t_star, v_star = _rolling_onset(v0, w0, inertia_ratio)
    _, v = traj(np.linspace(t_star * 1.001, 2.0, 9))
    np.testing.assert_allclose(v, np.tile([v_star, 0.0, v_star / R_DISC], (9, 1)), rtol=1e-9,
                               atol=1e-12)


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


@pytest.mark.parametrize("kwargs, match", [
    ({"e": 0.5, "law": hybrid.Newton(0.5)}, "exactly one of `e`.*and `law`"),
    ({}, "exactly one of `e`.*and `law`"),
    ({"law": 0.5}, "`law` must be a hybrid.ImpactLaw.*float"),
])
def test_restitution_or_law_is_required(kwargs, match):
    with pytest.raises(ValueError, match=match):
        rb.rod(1.0, 1.0, **kwargs)


@pytest.mark.parametrize("kwargs, match", [
    ({"radius": 0.0}, "`radius`"), ({"mass": -1.0}, "`mass`"), ({"inertia": 0.0}, "`inertia`"),
    ({"mu": -0.2}, "`mu`"), ({"g": -9.81}, "`g`"), ({"law": None}, "`law` must be"),
])
def test_bad_disc_argument_is_named(kwargs, match):
    args = {"radius": 0.3, "mass": 1.0, "law": hybrid.Newton(0.5)} | kwargs
    with pytest.raises(ValueError, match=match):
        rb.disc(**args)


@pytest.mark.parametrize("kwargs, match", [
    ({"spokes": 2}, "`spokes` must be an integer >= 3"), ({"spokes": 8.5}, "`spokes`"),
    ({"length": 0.0}, "`length`"), ({"mass": -1.0}, "`mass`"), ({"inertia": 0.0}, "`inertia`"),
    ({"slope": np.pi / 2}, r"`slope` must lie in \[0, 1\.5708\)"), ({"slope": -0.1}, "`slope`"),
    ({"law": None}, "`law` must be"), ({"g": -1.0}, "`g`"),
])
def test_bad_rimless_wheel_argument_is_named(kwargs, match):
    args = {"spokes": 8, "length": 1.0, "mass": 1.0, "inertia": 0.1, "slope": 0.08,
            "law": hybrid.CoulombImpact(10.0, 0.0)} | kwargs
    with pytest.raises(ValueError, match=match):
        rb.rimless_wheel(**args)


def test_rimless_wheel_stands_on_spoke_0_tilted_by_the_slope():
    """At θ = 0 spoke 0 is perpendicular to the slope and carries the whole normal weight
    m g cos γ; the force pulls downhill with m g sin γ; spoke 1 is the next to strike."""
    slope = 0.2
    system = rb.rimless_wheel(8, 1.5, 2.0, 0.3, slope, hybrid.CoulombImpact(10.0, 0.0), mu=1.0)
    q = np.array([0.0, 1.5, 0.0])
    gaps = [c.gap_value(0.0, q) for c in system.constraints]
    assert gaps[0] == pytest.approx(0.0, abs=1e-15) and min(gaps[1:]) > 0.0
    np.testing.assert_allclose(system.generalized_force(0.0, q, np.zeros(3)),
                               [2.0 * G * np.sin(slope), -2.0 * G * np.cos(slope), 0.0])
    tilted = np.array([0.0, 1.5, -np.pi / 8])  # rolled downhill by α: spokes 0 and 1 touch
    assert [c.gap_value(0.0, tilted) for c in system.constraints][:2] == \
        pytest.approx([1.5 * (1 - np.cos(np.pi / 8))] * 2, abs=1e-14)
    assert [c.name for c in system.constraints][:2] == ["spoke 0", "spoke 1"]
