"""The contact mode of the engine against closed forms (persistent contact, friction)."""

import numpy as np
import pytest
from scipy.special import ellipk

import hybrid
from hybrid import Constraint, ContactEnd, ContactStart, MechanicalSystem, SlipState, simulate
from systems import bouncing_ball as bb

G = 9.81


def _floor(e=0.8, friction=None, tangent=None):
    return Constraint(lambda t, q: q[1], lambda t, q: np.array([0.0, 1.0]),
                      law=hybrid.Newton(e), name="floor", friction=friction, tangent=tangent)


def _particle(m=2.0, constraints=(), force=None):
    force = force or (lambda t, q, v: np.array([0.0, -m * G]))
    return MechanicalSystem(m * np.eye(2), force, constraints)


# ------------------------------------------------------------------ floor: Zeno, sliding, λ
def test_readme_quickstart_ball_slides_on_to_the_end_of_the_span():
    traj = simulate(_particle(constraints=[_floor()]), [0.0, 1.0], [1.0, 0.0], (0.0, 10.0))
    assert traj.status is hybrid.Status.COMPLETED
    (contact,) = traj.contacts
    assert (contact.entered_by, contact.ended_by) == (ContactStart.ZENO, ContactEnd.END_OF_RUN)
    t1 = np.sqrt(2 / G)
    assert contact.t_start == pytest.approx(t1 + 2 * 0.8 * G * t1 / (G * 0.2), rel=1e-12)
    q, v = traj(np.linspace(contact.t_start + 0.1, 10.0, 50))
    np.testing.assert_allclose(q[:, 0], np.linspace(contact.t_start + 0.1, 10.0, 50),
                               rtol=1e-12)  # x = vx t on a frictionless floor
    np.testing.assert_allclose(q[:, 1], 0.0, atol=1e-14)
    np.testing.assert_allclose(v[:, 1], 0.0, atol=1e-13)
    assert traj.contact_force(9.0) == pytest.approx([2.0 * G], rel=1e-12)
    assert traj.contact_force(0.2) == pytest.approx([0.0], abs=0.0)  # in flight


def test_start_at_rest_on_the_floor_is_a_direct_contact_with_weight_as_force():
    traj = simulate(_particle(m=3.0, constraints=[_floor()]), [0.5, 0.0], [0.0, 0.0],
                    (0.0, 2.0))
    (contact,) = traj.contacts
    assert contact.entered_by is ContactStart.DIRECT and contact.t_start == 0.0
    assert traj.impacts == []
    np.testing.assert_allclose(traj.contact_force(np.linspace(0, 2, 7)), 3.0 * G, rtol=1e-12)


@pytest.mark.parametrize("W, b, expected", [
    ([[2.0, 1.0], [1.0, 2.0]], [-3.0, -3.0], [1.0, 1.0]),   # both active: W λ = −b
    ([[2.0, 1.0], [1.0, 2.0]], [-1.0, 1.0], [0.5, 0.0]),    # one active: 2λ₁ = 1, w₂ = 1.5
    ([[4.0, 0.0], [0.0, 0.25]], [-2.0, -1.0], [0.5, 4.0]),  # eigenvalues far from 1
])
def test_contact_lcp_solves_the_complementarity_problem(W, b, expected):
    """λ ≥ 0, w = Wλ + b ≥ 0, λᵀw = 0 (the LCP by hand) from the nnls formulation."""
    from hybrid._engine._contact import _lcp_nnls
    lam = _lcp_nnls(np.array(W), np.array(b))
    np.testing.assert_allclose(lam, expected, atol=1e-14)


def test_plastic_impact_enters_contact_at_the_impact():
    traj = simulate(bb.fixed_floor(0.0), [1.0], [0.0], (0.0, 3.0))
    (contact,) = traj.contacts
    assert contact.entered_by is ContactStart.IMPACT
    assert contact.t_start == pytest.approx(np.sqrt(2 / G), rel=1e-12)


# ------------------------------------------------------------------ the vibrating table
@pytest.mark.parametrize("mass", [1.0, 1e-3])
@pytest.mark.parametrize("gamma", [1.2, 2.0, 4.0])
def test_ball_resting_on_the_table_lifts_off_where_the_table_decelerates_at_g(gamma, mass):
    """Stuck on the table, λ = m(g + s̈) = m g (1 − Γ sin ωt) reaches 0 at sin ωt = 1/Γ,
    whatever the mass (a light ball's λ is below 1 all along: its lift-off guard must be
    armed all the same)."""
    import dataclasses
    table = bb.vibrating_table(0.5, gamma)
    system = dataclasses.replace(table, mass=mass * np.eye(1),
                                 force=lambda t, q, v: np.array([-mass * G]))
    traj = simulate(system, [0.0], [2 * np.pi * gamma * G / (2 * np.pi) ** 2], (0.0, 0.99))
    contact = traj.contacts[0]
    assert contact.ended_by is ContactEnd.LIFT_OFF
    assert contact.t_end == pytest.approx(np.arcsin(1 / gamma) / (2 * np.pi), rel=1e-9)
    t = np.linspace(0.0, contact.t_end, 20)
    np.testing.assert_allclose(traj.contact_force(t)[:, 0],
                               mass * G * (1 - gamma * np.sin(2 * np.pi * t)), atol=1e-9 * mass)


def test_start_leaving_the_table_in_a_hop_below_the_gap_floor_rests_on_it():
    """Γ = 2 at t0 = 0.6 (the table accelerating up at 1.2 g): a ball on the table leaving it
    at 2e-8 m/s would hop u²/(2|f̈|) ≈ 1e-17 m, far below the gap's round-off floor (9e-14 m):
    the hop ends at once (a grazing record, ḟ = 0) and the ball rests on the table until it
    lifts off where the table decelerates at g, sin ωt = 1/Γ (before: the run never ended;
    the hop, its top below 0 in floating point, landed at the next sample as a "penetration"
    dated at the start, where the ball still left, captured unchanged, for ever)."""
    import signal

    def stuck(signum, frame):
        raise TimeoutError("the run from a start in a sub-floor hop did not end")

    gamma, t0 = 2.0, 0.6
    a, w = gamma * G / (2 * np.pi) ** 2, 2 * np.pi
    q0, v0 = [a * np.sin(w * t0)], [a * w * np.cos(w * t0) + 2e-8]
    previous = signal.signal(signal.SIGALRM, stuck)
    signal.alarm(20)
    try:
        traj = simulate(bb.vibrating_table(0.5, gamma), q0, v0, (t0, t0 + 0.6))
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    (graze,) = traj.impacts
    assert (graze.t, graze.kind) == (t0, hybrid.ImpactKind.GRAZING)
    assert graze.v_plus[0] == pytest.approx(a * w * np.cos(w * t0), abs=1e-15)  # ḟ = 0
    contact = traj.contacts[0]
    assert (contact.t_start, contact.ended_by) == (t0, ContactEnd.LIFT_OFF)
    assert contact.t_end == pytest.approx(1.0 + np.arcsin(1 / gamma) / w, rel=1e-9)


def test_table_below_gamma_one_sticks_every_period():
    """1 < Γ < Γ₁ = π(1−r)/(1+r): lift-off at sin ωt = 1/Γ, return, chatter, stick: the same
    every period (an eventually periodic orbit)."""
    r, gamma = 0.5, 1.02
    a = gamma * G / (2 * np.pi) ** 2  # at rest on the table at its top, t = 1/4
    traj = simulate(bb.vibrating_table(r, gamma), [a], [0.0], (0.25, 12.25))
    lifts = np.array([c.t_end for c in traj.contacts if c.ended_by is ContactEnd.LIFT_OFF])
    assert len(lifts) >= 10
    np.testing.assert_allclose(np.mod(lifts, 1.0), np.arcsin(1 / gamma) / (2 * np.pi),
                               rtol=1e-9)
    assert all(c.entered_by is ContactStart.ZENO for c in traj.contacts[1:])


# ------------------------------------------------------------------ friction on an incline
def _incline(theta, mu, tangent=None):
    n = np.array([-np.sin(theta), np.cos(theta)])
    plane = Constraint(lambda t, q: n @ q, lambda t, q: n, law=hybrid.Newton(0.0),
                       friction=hybrid.Coulomb(mu), tangent=tangent, name="incline")
    return _particle(m=1.0, constraints=[plane])


@pytest.mark.parametrize("tangent", [None, "given"])
@pytest.mark.parametrize("theta, mu", [(0.5, 0.2), (0.3, 0.1), (0.7, 0.0)])
def test_particle_slides_down_an_incline_with_coulomb_deceleration(theta, mu, tangent):
    """tan θ > μ: a = g (sin θ − μ cos θ) along the slope, from rest."""
    d = np.array([np.cos(theta), np.sin(theta)])
    T = (lambda t, q: d) if tangent else None
    traj = simulate(_incline(theta, mu, T), [0.0, 0.0], [0.0, 0.0], (0.0, 1.5))
    (contact,) = traj.contacts
    a = G * (np.sin(theta) - mu * np.cos(theta))
    t = np.linspace(0.1, 1.5, 15)
    q, _ = traj(t)
    np.testing.assert_allclose(q @ d, -0.5 * a * t**2, rtol=1e-9)
    np.testing.assert_allclose(traj.contact_force(t)[:, 0], G * np.cos(theta), rtol=1e-10)
    if mu > 0:
        assert [iv.state for iv in contact.slip] == [SlipState.SLIP]


@pytest.mark.parametrize("theta, mu", [(0.2, 0.5), (0.4, 0.6)])
def test_particle_on_a_rough_incline_stops_and_stays(theta, mu):
    """tan θ < μ: launched down the slope at u₀ it decelerates at g(μ cos θ − sin θ), stops
    at t* = u₀ / (g(μ cos θ − sin θ)) and sticks for ever."""
    d = np.array([np.cos(theta), np.sin(theta)])
    u0 = 2.0
    traj = simulate(_incline(theta, mu), [0.0, 0.0], -u0 * d, (0.0, 3.0))
    (contact,) = traj.contacts
    decel = G * (mu * np.cos(theta) - np.sin(theta))
    t_stop = u0 / decel
    slip, stick = contact.slip
    assert (slip.state, stick.state) == (SlipState.SLIP, SlipState.STICK)
    assert stick.t_start == pytest.approx(t_stop, rel=1e-9)
    q, v = traj(np.array([0.5 * t_stop, t_stop + 0.5, 3.0]))
    assert q[0] @ d == pytest.approx(-(u0 * 0.5 * t_stop - 0.5 * decel * (0.5 * t_stop) ** 2),
                                     rel=1e-9)
    np.testing.assert_allclose(q[1:] @ d, -0.5 * u0 * t_stop, rtol=1e-9)
    np.testing.assert_allclose(v[1:], 0.0, atol=1e-12)


def test_spatial_slide_across_an_incline_with_mu_tan_alpha_keeps_v_plus_v_down_constant():
    """3-D, plane z = 0 with gravity tilted by α (downhill +y), μ = tan α, launched across the
    slope at v₀: with φ the angle between the velocity and the downhill direction,
    dv/dt = g sin α (cos φ − 1) and v dφ/dt = −g sin α sin φ, so v (1 + cos φ) = v + v_y stays
    v₀ while the slip direction turns downhill (k = 2: the friction follows the slip)."""
    alpha, m, v0 = 0.3, 2.0, 1.5
    plane = Constraint(lambda t, q: q[2], lambda t, q: np.array([0.0, 0.0, 1.0]),
                       law=hybrid.Newton(0.0), friction=hybrid.Coulomb(np.tan(alpha)))
    gravity = m * G * np.array([0.0, np.sin(alpha), -np.cos(alpha)])
    system = MechanicalSystem(m * np.eye(3), lambda t, q, v: gravity, [plane])
    traj = simulate(system, [0.0, 0.0, 0.0], [v0, 0.0, 0.0], (0.0, 1.0))
    _, v = traj(np.linspace(0.0, 1.0, 41))
    np.testing.assert_allclose(np.hypot(v[:, 0], v[:, 1]) + v[:, 1], v0, rtol=1e-9)


def test_block_dropped_on_a_conveyor_belt_is_dragged_up_to_the_belt_speed():
    """Belt y = 0 moving at u (surface velocity w = (u, 0)), μ: from rest the block slips,
    accelerated by μg, until t* = u/(μg), then sticks and moves with the belt:
    x = μg t²/2, then x(t*) + u (t − t*)."""
    m, u, mu = 2.0, 0.8, 0.4
    belt = Constraint(lambda t, q: q[1], lambda t, q: np.array([0.0, 1.0]),
                      velocity=lambda t, q: np.array([u, 0.0]), law=hybrid.Newton(0.0),
                      friction=hybrid.Coulomb(mu))
    traj = simulate(_particle(m, [belt]), [0.0, 0.0], [0.0, 0.0], (0.0, 0.5))
    t_stick = u / (mu * G)
    t = np.linspace(0.0, 0.5, 26)
    x = np.where(t < t_stick, 0.5 * mu * G * t**2, 0.5 * mu * G * t_stick**2 + u * (t - t_stick))
    np.testing.assert_allclose(traj(t)[0][:, 0], x, rtol=1e-9, atol=1e-12)


def test_sticking_particle_slips_when_the_pull_leaves_the_cone():
    """A horizontal pull P(t) = k t on a particle at rest on a floor with μ: it sticks until
    k t = μ m g, then slides with m ẍ = k t − μ m g."""
    m, mu, k = 1.0, 0.3, 2.0
    system = MechanicalSystem(m * np.eye(2), lambda t, q, v: np.array([k * t, -m * G]),
                              [_floor(0.0, friction=hybrid.Coulomb(mu))])
    traj = simulate(system, [0.0, 0.0], [0.0, 0.0], (0.0, 3.0))
    (contact,) = traj.contacts
    stick, slip = contact.slip
    t_s = mu * m * G / k
    assert (stick.state, slip.state) == (SlipState.STICK, SlipState.SLIP)
    assert slip.t_start == pytest.approx(t_s, rel=1e-9)
    t = 3.0
    x_exact = (k * (t**3 - t_s**3) / 6 - k * t_s * t_s * (t - t_s) / 2
               - mu * G * (t - t_s) ** 2 / 2) / m
    assert traj(t)[0][0] == pytest.approx(x_exact, rel=1e-9)


# ------------------------------------------------------------------ bodies and long contacts
def test_falling_rod_on_a_frictionless_floor_keeps_its_centre_above_the_same_point():
    """A rod (m, L, I = mL²/12) standing at 60° on one end, at rest: no horizontal force, so
    the centre falls vertically (x = const) while the end slides; energy is conserved."""
    m, L = 1.0, 1.0
    I = m * L**2 / 12
    end = Constraint(lambda t, q: q[1] - 0.5 * L * np.sin(q[2]),
                     lambda t, q: np.array([0.0, 1.0, -0.5 * L * np.cos(q[2])]),
                     law=hybrid.Newton(0.0), name="end")
    system = MechanicalSystem(np.diag([m, m, I]), lambda t, q, v: np.array([0.0, -m * G, 0.0]),
                              [end])
    th = np.pi / 3
    traj = simulate(system, [0.3, 0.5 * L * np.sin(th), th], [0.0, 0.0, 0.0], (0.0, 0.35))
    assert traj.contacts[0].entered_by is ContactStart.DIRECT
    t = np.linspace(0, 0.35, 30)
    q, v = traj(t)
    np.testing.assert_allclose(q[:, 0], 0.3, atol=1e-12)
    energy = 0.5 * (m * v[:, 0] ** 2 + m * v[:, 1] ** 2 + I * v[:, 2] ** 2) + m * G * q[:, 1]
    np.testing.assert_allclose(energy, energy[0], atol=1e-9)
    assert q[-1, 2] < th - 0.1  # it did fall


def test_bead_in_a_circular_bowl_stays_on_it_with_the_pendulum_period():
    """Inside a circle |q| ≤ R the particle swings as a pendulum of length R (period
    4√(R/g) K(sin(φ₀/2))), held on the circle over 50 swings without drift."""
    R, phi0 = 2.0, 0.8
    bowl = Constraint(lambda t, q: R - np.hypot(q[0], q[1]),
                      lambda t, q: -q / np.hypot(q[0], q[1]), law=hybrid.Newton(0.0))
    system = _particle(m=1.0, constraints=[bowl])
    period = 4 * np.sqrt(R / G) * ellipk(np.sin(phi0 / 2) ** 2)
    ev = hybrid.Event(lambda t, q, v: q[0], hybrid.Direction.RISING)
    q0 = R * np.array([np.sin(-phi0), -np.cos(phi0)])
    traj = simulate(system, q0, [0.0, 0.0], (0.0, 50 * period + 0.1), events=[ev])
    (contact,) = traj.contacts
    assert contact.ended_by is ContactEnd.END_OF_RUN
    crossings = np.array([r.t for r in traj.events])
    np.testing.assert_allclose(np.diff(crossings), period, rtol=1e-9)
    q, _ = traj(np.linspace(0, 50 * period, 5000))
    assert np.max(np.abs(np.hypot(q[:, 0], q[:, 1]) - R)) < 1e-13


def test_block_resting_flat_on_two_corners_carries_half_its_weight_on_each():
    """A block (half-width b, half-height h) on a floor at rest: λ₁ = λ₂ = mg/2 by symmetry."""
    m, b, h = 2.0, 0.5, 0.2
    I = m * (4 * b * b + 4 * h * h) / 12

    def corner(s):
        return Constraint(
            lambda t, q: q[1] - h * np.cos(q[2]) + s * b * np.sin(q[2]),
            lambda t, q: np.array([0.0, 1.0, h * np.sin(q[2]) + s * b * np.cos(q[2])]),
            law=hybrid.Newton(0.0))
    system = MechanicalSystem(np.diag([m, m, I]), lambda t, q, v: np.array([0.0, -m * G, 0.0]),
                              [corner(1.0), corner(-1.0)])
    traj = simulate(system, [0.0, h, 0.0], [0.7, 0.0, 0.0], (0.0, 1.0))
    assert len(traj.contacts) == 2
    np.testing.assert_allclose(traj.contact_force(np.linspace(0, 1, 5)), m * G / 2, rtol=1e-12)
    assert traj(1.0)[0] == pytest.approx([0.7, h, 0.0], abs=1e-12)


def _cradle():
    """Three unit masses, gaps q₁ − q₀ and q₂ − q₁, q₀ = (−1, 0, 0), v₀ = (1, 0, 0), e = 1."""
    gaps = [Constraint(lambda t, q, i=i: q[i + 1] - q[i],
                       lambda t, q, i=i: np.eye(3)[i + 1] - np.eye(3)[i], law=hybrid.Newton(1.0))
            for i in range(2)]
    system = MechanicalSystem(np.eye(3), lambda t, q, v: np.zeros(3), gaps)
    return simulate(system, [-1.0, 0.0, 0.0], [1.0, 0.0, 0.0], (0.0, 2.0))


def test_newtons_cradle_passes_the_momentum_to_the_last_ball():
    """The textbook (sequential) outcome is v = (0, 0, 1)."""
    traj = _cradle()
    assert traj.status is hybrid.Status.COMPLETED
    np.testing.assert_allclose(traj(2.0)[1], [0.0, 0.0, 1.0], atol=1e-14)
    assert [imp.constraint for imp in traj.impacts] == [0, 1]


def test_newtons_cradle_impacts_are_recorded_as_simultaneous():
    """One gap fires, the other touches: both take impulses at the same instant."""
    assert [imp.kind for imp in _cradle().impacts] == [hybrid.ImpactKind.SIMULTANEOUS] * 2


def test_newtons_cradle_propagates_by_pairwise_exchanges():
    """Sequential impacts of equal elastic masses exchange the pair's velocities: (1, 0, 0) →
    (0, 1, 0) → (0, 0, 1), each impact starting from the velocity the previous one left."""
    first, second = _cradle().impacts
    np.testing.assert_allclose([first.v_minus, first.v_plus, second.v_minus, second.v_plus],
                               [[1, 0, 0], [0, 1, 0], [0, 1, 0], [0, 0, 1]], atol=1e-15)


def test_fast_slide_with_a_hop_below_round_off_is_captured_onto_the_floor():
    """m = 2, ẋ = 100 along the floor, ẏ = 5e-7 up: the hop (height ẏ²/2g ≈ 1e-14) stays below
    the gap's round-off floor, so the floor never re-arms; the particle returns at t = 2ẏ/g
    sinking at −ẏ, a sub-grazing approach (|ḟ| < grazing_rtol |v|): it is captured, the normal
    approach removed by a plastic impulse, v₊ = (100, 0), and slides on in contact."""
    vy = 5e-7
    traj = simulate(_particle(constraints=[_floor()]), [0.0, 0.0], [100.0, vy], (0.0, 1.0))
    capture = traj.impacts[-1]
    t_back = 2 * vy / G
    assert (capture.kind, capture.name, capture.constraint) == (hybrid.ImpactKind.CAPTURE,
                                                                "floor", 0)
    assert capture.t == pytest.approx(t_back, rel=1e-9)
    np.testing.assert_allclose(capture.q, [100.0 * t_back, 0.0], rtol=1e-9, atol=1e-20)
    np.testing.assert_allclose(capture.v_minus, [100.0, -vy], rtol=1e-9)
    np.testing.assert_allclose(capture.v_plus, [100.0, 0.0], rtol=0.0, atol=1e-20)


def test_contacts_survive_a_save_and_load(tmp_path):
    traj = simulate(_incline(0.2, 0.5), [0.0, 0.0], [-2.0, -0.4], (0.0, 2.0))
    back = hybrid.Trajectory.load(traj.save(tmp_path / "run.npz"))
    assert back.contacts == traj.contacts
    t = np.linspace(0, 2, 11)
    np.testing.assert_array_equal(back.contact_force(t), traj.contact_force(t))


def test_stop_option_keeps_the_old_ending():
    options = hybrid.EngineOptions(contact=hybrid.ContactHandling.STOP)
    traj = simulate(_particle(constraints=[_floor()]), [0.0, 1.0], [1.0, 0.0], (0.0, 10.0),
                    options=options)
    assert traj.status is hybrid.Status.ZENO and traj.contacts == ()


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize("mu", [-0.1, np.nan, "0.3", True, np.inf])
def test_bad_friction_coefficient_is_named(mu):
    with pytest.raises(ValueError, match="`mu`"):
        hybrid.Coulomb(mu)


def test_friction_must_be_a_coulomb_law():
    with pytest.raises(ValueError, match="`friction`"):
        _floor(friction=0.3)


def test_tangent_of_the_wrong_shape_is_named():
    system = _particle(constraints=[_floor(0.0, friction=hybrid.Coulomb(0.2),
                                           tangent=lambda t, q: np.ones(3))])
    with pytest.raises(hybrid.SimulationError, match="`tangent`"):
        simulate(system, [0.0, 0.0], [0.0, 0.0], (0.0, 1.0))


def test_contact_handling_must_be_the_enum():
    with pytest.raises(ValueError, match=r"`contact` must be a hybrid\.ContactHandling "
                       r"\(FOLLOW or STOP\); got 'stop'\."):
        hybrid.EngineOptions(contact="stop")
