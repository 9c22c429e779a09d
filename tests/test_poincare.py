"""Return maps and their Jacobians: sections, reduced coordinates, variational vs differences.

References are independent of the code under test: the vibrating table's impact map
differentiated by hand (implicit function theorem on the exact parabolic flight), the flux
argument for the determinant, central differences of the whole map, and McGeer's rimless wheel
(energy along the stance, angular momentum about the new tip at each heel strike).
"""

import numpy as np
import pytest

import hybrid
from hybrid import Direction, ImpactSection, PoincareMap, Section, StroboscopicSection
from systems.bouncing_ball import (
    exact_table_impacts,
    fixed_floor,
    period_m_orbit,
    vibrating_table,
)
from systems.pendulum import pendulum_wall
from systems.rigid_body import rimless_wheel

G, OMEGA = 9.81, 2 * np.pi


def table_map_jacobian(r, gamma, t0, u0, t1, u1):
    """Closed-form Jacobian of (t_k, u_k) ↦ (t_{k+1}, u_{k+1}) of the table's impact map.

    F = a sin ωt_k + u_k τ − gτ²/2 − a sin ωt_{k+1} = 0, τ = t_{k+1} − t_k, and
    u_{k+1} = (1 + r) aω cos ωt_{k+1} − r (u_k − gτ). Derived by hand, not by the library.
    """
    a = gamma * G / OMEGA**2
    tau = t1 - t0
    Ft0 = a * OMEGA * np.cos(OMEGA * t0) - u0 + G * tau
    Fu0 = tau
    Ft1 = u0 - G * tau - a * OMEGA * np.cos(OMEGA * t1)
    dt1 = np.array([-Ft0 / Ft1, -Fu0 / Ft1])
    k = -(1 + r) * a * OMEGA**2 * np.sin(OMEGA * t1) + r * G
    du1 = k * dt1 + np.array([-r * G, -r])
    return np.vstack((dt1, du1))


def table_point(r, gamma, t0, z0, w0):
    """A post-impact section point from the exact flight (independent of the engine)."""
    t, wm, wp = exact_table_impacts(r, gamma, t0, z0, w0, 1)
    a = gamma * G / OMEGA**2
    return float(t[0]), np.array([a * np.sin(OMEGA * t[0])]), np.array([wp[0]])


@pytest.mark.parametrize("r, gamma", [(0.5, 1.3), (0.8, 0.9), (0.5, 3.0)])
def test_table_jacobian_matches_hand_derived_impact_map(r, gamma):
    t0, q0, v0 = table_point(r, gamma, 0.0, 1.0, 0.3)
    pm = PoincareMap(vibrating_table(r, gamma), ImpactSection(0))
    t1, q1, v1 = pm(t0, q0, v0)
    te, _, wp = exact_table_impacts(r, gamma, t0, q0[0], v0[0], 1)
    T = 2 * np.pi / OMEGA
    assert abs((te[0] - t1 + T / 2) % T - T / 2) < 1e-9
    ref = table_map_jacobian(r, gamma, t0, v0[0], te[0], wp[0])
    for method in ("variational", "fd"):
        J = pm.jacobian(t0, q0, v0, method=method)
        tol = 1e-8 if method == "variational" else 1e-6
        np.testing.assert_allclose(J, ref, rtol=tol, atol=tol * np.abs(ref).max())


@pytest.mark.parametrize("r", [0.5, 0.8, 1.0])
def test_determinant_is_r_squared_times_flux_ratio(r):
    """Volume of (t, z, ż) is conserved by free flight; the reset scales the flux |ḟ| dt dv by
    r², so det J = r² ḟ₊(start) / ḟ₊(end): r² at a fixed point."""
    gamma = 1.1
    a = gamma * G / OMEGA**2
    t0, q0, v0 = table_point(r, gamma, 0.0, 0.7, 0.0)
    pm = PoincareMap(vibrating_table(r, gamma), ImpactSection(0))
    t1, q1, v1 = pm(t0, q0, v0)
    rel0 = v0[0] - a * OMEGA * np.cos(OMEGA * t0)
    rel1 = v1[0] - a * OMEGA * np.cos(OMEGA * t1)
    J = pm.jacobian(t0, q0, v0)
    assert np.linalg.det(J) == pytest.approx(r * r * rel0 / rel1, rel=1e-9)
    o = period_m_orbit(r, 1.3, 1)
    pm1 = PoincareMap(vibrating_table(r, 1.3), ImpactSection(0))
    J1 = pm1.jacobian(o.t, [o.height], [o.v_plus])
    assert np.linalg.det(J1) == pytest.approx(r * r, rel=1e-9)


def _pendulum_point():
    sysm = pendulum_wall(0.8, wall=0.3)
    pm = PoincareMap(sysm, ImpactSection(0))
    return sysm, pm(0.0, np.zeros(2), np.array([2.0, 3.0]))


def _moving_wall_system():
    """A point mass in polar coordinates (A = diag(1, ρ²)) on a spring, hitting a wall that
    oscillates horizontally: x = ρ sin θ ≥ −d + b sin ωt."""
    k, L0, d, b, w = 20.0, 1.0, 0.25, 0.05, 3.0

    def force(t, q, v):
        rho, th = q
        return np.array([rho * v[1] ** 2 - k * (rho - L0) + G * np.cos(th),
                         -2 * rho * v[0] * v[1] - G * rho * np.sin(th)])

    def grad(t, q):
        return np.array([np.sin(q[1]), q[0] * np.cos(q[1])])

    def vel(t, q):  # any w with ∇f·w = −∂f/∂t = b ω cos ωt (the law sees only ḟ for Newton)
        g = grad(t, q)
        return b * w * np.cos(w * t) * g / (g @ g)

    wall = hybrid.Constraint(lambda t, q: q[0] * np.sin(q[1]) + d - b * np.sin(w * t), grad,
                             vel, hybrid.Newton(0.7), "moving wall")
    return hybrid.MechanicalSystem(lambda t, q: np.diag([1.0, q[0] ** 2]), force, [wall],
                                   period=2 * np.pi / w)


CASES = {
    "double pendulum, impact section (autonomous, A(q))": lambda: (
        pendulum_wall(0.8, wall=0.3), ImpactSection(0), 1, (0.0, [0.0, 0.0], [2.0, 3.0]), True),
    "double pendulum, section θ₁ = 0 rising, 2 returns": lambda: (
        pendulum_wall(0.8, wall=0.3), Section(lambda t, q, v: q[0], Direction.RISING), 2,
        (0.0, [0.0, 0.0], [2.0, 3.0]), False),
    "double pendulum, stroboscopic 1.3": lambda: (
        pendulum_wall(0.8, wall=0.3), StroboscopicSection(1.3), 1,
        (0.0, [0.0, 0.0], [2.0, 3.0]), False),
    "polar spring mass, moving wall, impact section": lambda: (
        _moving_wall_system(), ImpactSection(0), 1, (0.0, [1.0, 0.0], [0.0, -1.5]), True),
}


@pytest.mark.parametrize("case", list(CASES))
def test_variational_matches_finite_differences(case):
    sysm, section, iterates, start, first_return = CASES[case]()
    pm = PoincareMap(sysm, section, iterates=iterates)
    t, q, v = start
    if first_return:  # start from a genuine post-impact point
        t, q, v = PoincareMap(sysm, section)(t, q, v)
    elif isinstance(section, Section):
        t, q, v = PoincareMap(sysm, section)(t, q, v)
    lin = pm.linearize(t, q, v)
    assert len(lin.trajectory.impacts) >= 1  # the map goes through impacts
    Jf = pm.jacobian(t, q, v, method="fd")
    np.testing.assert_allclose(lin.jacobian, Jf, rtol=2e-6, atol=2e-6 * np.abs(Jf).max())


def test_reduced_dimensions_follow_the_docstring():
    sysm, p = _pendulum_point()
    n = 2
    assert PoincareMap(sysm, ImpactSection(0)).chart(*p).dim == 2 * n - 1  # autonomous
    assert PoincareMap(sysm, StroboscopicSection(1.0)).chart(*p).dim == 2 * n
    sec = Section(lambda t, q, v: q[0] - p.q[0], Direction.EITHER)
    assert PoincareMap(sysm, sec).chart(*p).dim == 2 * n - 1
    table = vibrating_table(0.5, 1.3)
    o = period_m_orbit(0.5, 1.3)
    ch = PoincareMap(table, ImpactSection(0)).chart(o.t, [o.height], [o.v_plus])
    assert ch.labels == ("t mod T", "v[0]")
    moving = _moving_wall_system()
    pt = PoincareMap(moving, ImpactSection(0))(0.0, [1.0, 0.0], [0.0, -1.5])
    assert PoincareMap(moving, ImpactSection(0)).chart(*pt).dim == 2 * n  # phase + 2n − 1


def test_lift_inverts_reduce_on_the_constraint():
    moving = _moving_wall_system()
    pm = PoincareMap(moving, ImpactSection(0))
    t, q, v = pm(0.0, [1.0, 0.0], [0.0, -1.5])
    ch = pm.chart(t, q, v)
    z = ch.reduce(t, q, v)
    t2, q2, v2 = ch.lift(z + 1e-3 * ch.scales())
    assert abs(moving.constraints[0].gap(t2, q2)) < 1e-13
    np.testing.assert_allclose(ch.reduce(*ch.lift(z)), z, rtol=0, atol=1e-13)


def test_start_on_a_section_is_not_a_return():
    sysm = pendulum_wall(0.8, wall=0.3)
    sec = Section(lambda t, q, v: q[0], Direction.RISING)
    pm = PoincareMap(sysm, sec)
    p1 = pm(0.0, [0.0, 0.0], [2.0, 3.0])  # q₁ = 0 at the start, rising: not counted
    assert p1.t > 0.1 and abs(p1.q[0]) < 1e-12 and p1.v[0] > 0
    # an independent count: the rising zeros of θ₁ sampled from a plain simulation
    traj = hybrid.simulate(sysm, [0.0, 0.0], [2.0, 3.0], (0.0, p1.t + 1e-9))
    ts = np.linspace(1e-6, p1.t - 1e-6, 20001)
    th = traj(ts)[0][:, 0]
    assert not np.any((th[:-1] < 0) & (th[1:] >= 0))
    p2 = pm(*p1)
    assert p2.t > p1.t + 0.1


def test_stroboscopic_runs_exact_periods_and_wraps_time():
    sysm = vibrating_table(0.95, 0.5)
    pm = PoincareMap(sysm, StroboscopicSection(1.0, phase=0.25), iterates=3)
    t, q, v = pm(0.25, [1.0], [0.0])
    assert t == pytest.approx(0.25, abs=1e-12)
    traj = hybrid.simulate(sysm, [1.0], [0.0], (0.25, 3.25))
    np.testing.assert_allclose(q, traj.q[-1], rtol=1e-12)


def test_bad_arguments_are_named():
    sysm = vibrating_table(0.5, 1.0)
    with pytest.raises(ValueError, match="`iterates`"):
        PoincareMap(sysm, ImpactSection(0), iterates=0)
    with pytest.raises(ValueError, match="`section`"):
        PoincareMap(sysm, "impact")
    with pytest.raises(ValueError, match="`method`"):
        PoincareMap(sysm, ImpactSection(0)).jacobian(0.0, [0.5], [1.0], method="complex")
    with pytest.raises(ValueError, match="`period`"):
        StroboscopicSection(-1.0)
    with pytest.raises(ValueError, match="`constraint`"):
        ImpactSection(-1)
    with pytest.raises(ValueError, match="`events`"):
        PoincareMap(sysm, ImpactSection(0), events=())


# With ContactHandling.STOP (the ending before the contact mode) a return map meets the old
# statuses; with the default FOLLOW the ball rests on the floor and no return comes either.
_STOP = hybrid.EngineOptions(contact=hybrid.ContactHandling.STOP)


def test_chattering_before_the_last_return_is_no_return_with_the_zeno_trajectory():
    """Dropped from rest at 1 on a floor with e = 0.5, the ball chatters to rest by
    t∞ = 3√(2/g) after 12 impacts: a 500-th return never comes."""
    pm = PoincareMap(fixed_floor(0.5), ImpactSection(0), iterates=500, options=_STOP)
    with pytest.raises(hybrid.NoReturnError, match="status ZENO") as info:
        pm(0.0, [1.0], [0.0])
    assert info.value.trajectory.status is hybrid.Status.ZENO


def test_plastic_impact_is_no_return_with_the_contact_trajectory():
    pm = PoincareMap(fixed_floor(0.0), ImpactSection(0), iterates=2, options=_STOP)
    with pytest.raises(hybrid.NoReturnError, match="status CONTACT") as info:
        pm(0.0, [1.0], [0.0])
    assert info.value.trajectory.status is hybrid.Status.CONTACT


def test_a_ball_at_rest_on_the_floor_never_returns():
    """In the contact mode the chattering ball comes to rest at t∞ = 3√(2/g) and stays."""
    pm = PoincareMap(fixed_floor(0.5), ImpactSection(0), iterates=500)
    with pytest.raises(hybrid.NoReturnError, match="status COMPLETED") as info:
        pm(0.0, [1.0], [0.0])
    (contact,) = info.value.trajectory.contacts
    assert contact.t_start == pytest.approx(3 * np.sqrt(2 / 9.81), rel=1e-11)
    assert contact.ended_by is hybrid.ContactEnd.END_OF_RUN


def test_wrong_shape_of_the_point_is_named():
    from systems.bouncing_ball import vibrating_table

    pm = hybrid.PoincareMap(vibrating_table(0.5, 1.3), hybrid.ImpactSection(0))
    with pytest.raises(ValueError, match=r"`q` must have shape \(1,\); got shape \(2,\)"):
        pm.jacobian(0.1, [0.0, 1.0], [1.0])
    with pytest.raises(ValueError, match=r"`v` must be finite"):
        hybrid.find_periodic_orbit(pm, 0.1, [0.0], [np.nan])


def test_a_poincare_map_is_immutable():
    from systems.bouncing_ball import vibrating_table

    pm = hybrid.PoincareMap(vibrating_table(0.5, 1.3), hybrid.ImpactSection(0), rtol=1e-9)
    with pytest.raises(AttributeError, match="a PoincareMap is immutable"):
        pm.iterates = 2
    with pytest.raises(TypeError):
        pm.simulate_options["rtol"] = 1e-3
    assert pm.with_iterates(2).iterates == 2 and pm.with_iterates(2).rtol == 1e-9



def _floor_map(max_time):
    return hybrid.PoincareMap(fixed_floor(1.0), hybrid.ImpactSection(0), max_time=max_time)


def test_max_time_short_of_the_next_impact_is_no_return():
    """On a fixed floor the next impact after a rebound at speed w comes 2w/g later."""
    w = 3.0
    with pytest.raises(hybrid.NoReturnError, match="status COMPLETED"):
        _floor_map(0.99 * 2 * w / 9.81)(0.0, [0.0], [w])


def test_max_time_just_beyond_the_next_impact_returns_it():
    w = 3.0
    assert _floor_map(1.01 * 2 * w / 9.81)(0.0, [0.0], [w]).t == pytest.approx(2 * w / 9.81,
                                                                               rel=1e-12)


def test_jacobian_through_a_grazing_contact_warns():
    """From the floor, the apex touches the ceiling y ≤ 1 at an angle 6e-5 < grazing_rtol:
    the map is not differentiable there and the Jacobian says so."""
    g, h = 9.81, 1.0
    floor = hybrid.Constraint(lambda t, q: q[1], lambda t, q: np.array([0.0, 1.0]),
                              law=hybrid.Newton(1.0), name="floor")
    ceiling = hybrid.Constraint(lambda t, q: h - q[1], lambda t, q: np.array([0.0, -1.0]),
                                law=hybrid.Newton(0.5), name="ceiling")
    system = hybrid.MechanicalSystem(np.eye(2), lambda t, q, v: np.array([0.0, -g]),
                                     [floor, ceiling])
    pm = PoincareMap(system, ImpactSection(0), options=hybrid.EngineOptions(grazing_rtol=1e-3))
    w = np.sqrt(2 * g * h * (1 + 2e-10))
    with pytest.warns(RuntimeWarning, match=r"grazing contact at t=0\.45151\d* on the orbit"):
        pm.jacobian(0.0, [0.0, 0.0], [1.0, w])
# ------------------------------------------------------------ impact sections: post-impact only
def _table_state(gamma, t, dv):
    """A state on the vibrating table at time t, with velocity dv relative to the table."""
    a = gamma * G / OMEGA**2
    return t, [a * np.sin(OMEGA * t)], [a * OMEGA * np.cos(OMEGA * t) + dv]


@pytest.mark.parametrize("dv", [-1.0, -1e-10])
def test_approaching_start_on_an_impact_section_is_rejected(dv):
    pm = PoincareMap(vibrating_table(0.5, 2.0), ImpactSection(0))
    with pytest.raises(ValueError, match="must be a post-impact state.*approaches the surface"):
        pm(*_table_state(2.0, 0.1, dv))


def test_sticking_start_on_an_impact_section_is_rejected():
    pm = PoincareMap(vibrating_table(0.5, 2.0), ImpactSection(0))
    with pytest.raises(ValueError, match="must be a post-impact state.*sticks"):
        pm(*_table_state(2.0, 0.6, 0.0))


def test_leaving_start_on_an_impact_section_returns_after_a_flight():
    # leaving the table with relative speed 1 at t = 0.1: the exact parabola gives the return
    t0, q0, v0 = _table_state(2.0, 0.1, 1.0)
    t_exact = exact_table_impacts(0.5, 2.0, t0, q0[0], v0[0], 1)[0][0]
    ret = PoincareMap(vibrating_table(0.5, 2.0), ImpactSection(0)).run(t0, q0, v0)
    assert ret.t_end == pytest.approx(t_exact, rel=1e-9) and ret.t_end > t0 + 0.1


def test_start_off_the_surface_runs_to_the_first_impact():
    pm = PoincareMap(vibrating_table(0.5, 2.0), ImpactSection(0))
    t_exact = exact_table_impacts(0.5, 2.0, 0.0, 0.5, -1.0, 1)[0][0]
    assert pm.run(0.0, [0.5], [-1.0]).t_end == pytest.approx(t_exact, rel=1e-9)


def test_periodic_orbit_search_from_an_approaching_guess_is_a_clear_error():
    # before: a "stable" fixed point with return time 0 (the ball stuck to the table)
    pm = PoincareMap(vibrating_table(0.5, 2.0), ImpactSection(0))
    with pytest.raises(ValueError, match="must be a post-impact state"):
        hybrid.find_periodic_orbit(pm, *_table_state(2.0, 0.1, -0.5))


def test_periodic_orbit_search_never_converges_to_a_micro_hop():
    pm = PoincareMap(vibrating_table(0.5, 2.0), ImpactSection(0))
    try:
        orbit = hybrid.find_periodic_orbit(pm, *_table_state(2.0, 0.6, 0.01))
    except (hybrid.ConvergenceError, ValueError):
        return
    ret = orbit.trajectory.t[-1] - orbit.trajectory.t[0]
    assert ret > 0.5 * pm.system.period


class _AnyStart(ImpactSection):
    """An impact section that skips the post-impact check (a pluggable section)."""

    def _check_start(self, system, t, q, v):
        return None


def test_return_in_zero_time_is_not_a_return():
    pm = PoincareMap(vibrating_table(0.5, 2.0), _AnyStart(0))
    with pytest.raises(hybrid.NoReturnError, match="a return in zero time"):
        pm(*_table_state(2.0, 0.1, -1.0))


def test_impact_section_index_is_checked_against_the_system():
    with pytest.raises(ValueError, match="`constraint` must index one of the 1 constraints"):
        PoincareMap(vibrating_table(0.5, 2.0), ImpactSection(3))


# ------------------------------------------------------------------ returns through contact
def test_sticking_table_return_map_is_locally_constant_by_both_methods():
    """1 < Γ < Γ₁: the ball lifts off at sin ωt = 1/Γ every period, whatever the state a
    period before: the stroboscopic map is locally constant (zero Jacobian), not NaN."""
    r, gamma = 0.5, 1.02
    system = vibrating_table(r, gamma)
    a = gamma * 9.81 / (2 * np.pi) ** 2
    warm = hybrid.simulate(system, [a], [0.0], (0.25, 3.3))
    q, v = warm(3.3)  # in flight, 4e-4 above the table, after the lift-off at phase 0.218
    # fd: the lift-off is located to ~1e-11 whatever the start, so the difference quotients
    # carry noise ~1e-11 / step: a larger fd_step than the default
    pm = PoincareMap(system, hybrid.StroboscopicSection(1.0, 0.3), fd_step=1e-4)
    point = pm(0.3, q, v)
    np.testing.assert_allclose([point.q[0], point.v[0]], [q[0], v[0]], atol=1e-10)
    J_var = pm.jacobian(0.3, q, v, method="variational")
    J_fd = pm.jacobian(0.3, q, v, method="fd")
    assert np.all(np.isfinite(J_var))
    # the constrained field's derivative is a central difference of a field that holds γ by
    # differences itself: zero to ~1e-8
    np.testing.assert_allclose(J_var, 0.0, atol=2e-8)
    np.testing.assert_allclose(J_fd, 0.0, atol=1e-5)


def test_return_through_a_sliding_contact_has_the_closed_form_jacobian():
    """A ball bouncing (e = 0.5) along a frictionless floor completes its chattering and
    slides; from x = 0 to the section x = 10 the horizontal motion is uniform (vₓ' = vₓ) and
    y', v_y' are locked at 0 by the contact: J = [[0, 0, 0], [0, 1, 0], [0, 0, 0]] in the
    chart (y, vₓ, v_y) of the section."""
    floor = hybrid.Constraint(lambda t, q: q[1], lambda t, q: np.array([0.0, 1.0]),
                              law=hybrid.Newton(0.5))
    system = hybrid.MechanicalSystem(np.eye(2), lambda t, q, v: np.array([0.0, -9.81]), [floor])
    section = hybrid.Section(lambda t, q, v: q[0] - 10.0 * np.round(q[0] / 10.0),
                             hybrid.Direction.RISING)
    pm = PoincareMap(system, section)
    t0, q0, v0 = 0.0, np.array([0.0, 0.3]), np.array([1.0, 0.5])
    ret = pm.run(t0, q0, v0)
    assert ret.trajectory.contacts and ret.t_end == pytest.approx(10.0, rel=1e-12)
    lin_var = pm.linearize(t0, q0, v0, method="variational")
    lin_fd = pm.linearize(t0, q0, v0, method="fd")
    np.testing.assert_allclose(lin_var.jacobian, lin_fd.jacobian, atol=1e-6)
    assert list(lin_var.chart.labels) == ["q[1]", "v[0]", "v[1]"]
    np.testing.assert_allclose(lin_var.jacobian, np.diag([0.0, 1.0, 0.0]), atol=1e-9)


def test_with_tolerances_changes_the_simulation_and_keeps_the_variational_tolerances():
    """A map re-integrated at tight tolerances (near grazing) keeps its variational
    tolerances: the same Jacobian to 1e-9, the same point to the looser tolerance."""
    from systems.bouncing_ball import vibrating_table
    pm = hybrid.PoincareMap(vibrating_table(0.5, 1.3), hybrid.ImpactSection(0))
    tight = pm.with_tolerances(1e-13, 1e-15)
    assert (tight.rtol, tight.atol) == (1e-13, 1e-15)
    assert (tight.jacobian_rtol, tight.jacobian_atol) == (pm.rtol, pm.atol)
    t, q, v = 0.2, [1.3 * 9.81 / (2 * np.pi) ** 2 * np.sin(0.4 * np.pi)], [4.0]
    np.testing.assert_allclose(tight.jacobian(t, q, v), pm.jacobian(t, q, v), atol=1e-9)
    assert tight(t, q, v).v == pytest.approx(pm(t, q, v).v, rel=1e-9)


def test_with_tolerances_refuses_a_user_flow_and_bad_values():
    from systems.bouncing_ball import vibrating_table
    pm = hybrid.PoincareMap(vibrating_table(0.5, 1.3), hybrid.ImpactSection(0))
    with pytest.raises(ValueError, match="`rtol`"):
        pm.with_tolerances(0.0, 1e-12)
    flowed = hybrid.PoincareMap(vibrating_table(0.5, 1.3), hybrid.ImpactSection(0),
                                flow=hybrid.ParabolicFlow(max_step=0.1))
    with pytest.raises(ValueError, match="user `flow`"):
        flowed.with_tolerances(1e-12, 1e-14)


def test_reported_section_time_lies_in_one_period():
    """t mod T rounds to T for t just below a multiple of T (the table's orbit at the phase of
    its fold, 1e-17 before the period): the reported time is then 0, never T."""
    from systems.bouncing_ball import vibrating_table

    sysm = vibrating_table(0.5, 1.3)  # period 1
    sec = ImpactSection(0)
    assert sec.wrap(sysm, -1e-17) == 0.0
    assert sec.wrap(sysm, 3.0) == 0.0 and sec.wrap(sysm, -0.25) == 0.75
    assert 0.0 <= sec.wrap(sysm, -7.8e-15) < 1.0


# ------------------------------------------------- the rimless wheel: returns in the stance
SPOKES, ALPHA = 8, np.pi / 8  # 2α between spokes
#: spoke tip k in the stance is perpendicular to the slope: θ = −2αk (sin 4θ = 0)
MID_STANCE = Section(lambda t, q, v: np.sin(0.5 * SPOKES * q[2]), Direction.EITHER)


def wheel(k=0.1, slope=0.08):
    """The rimless wheel, l = m = 1, I = k m l², on a slope γ: plastic heel strikes whose
    friction holds the new tip (CoulombImpact(10, 0)), a sticking stance (μ = 10)."""
    return rimless_wheel(SPOKES, 1.0, 1.0, k, slope, hybrid.CoulombImpact(10, 0), mu=10.0)


def mid_stance(speed, x=0.0):
    """(t, q, v) at mid-stance on spoke 0, rolling downhill at angular speed `speed`."""
    return 0.0, np.array([x, 1.0, 0.0]), np.array([speed, 0.0, -speed])


def mcgeer(k, slope):
    """McGeer's step map of the rimless wheel at mid-stance, ω² ↦ η² (ω² + c₁) + c₂.

    From mid-stance to the heel strike the hub falls: ω² gains c₁ = 2g (cos γ − cos(α + γ))
    / (l (1 + k)) (energy, I_tip = m l² (1 + k)). The plastic strike on a tip that does not
    slide conserves the angular momentum about it: ω⁺/ω⁻ = η = (cos 2α + k)/(1 + k). From the
    new tip's strike to its mid-stance ω² gains c₂ = 2g (cos(α − γ) − cos γ)/(l (1 + k)) < 0.
    Returns (η, c₁, c₂, ω* of the fixed point); its multiplier in ω is η².
    """
    eta = (np.cos(2 * ALPHA) + k) / (1 + k)
    c1 = 2 * G * (np.cos(slope) - np.cos(ALPHA + slope)) / (1 + k)
    c2 = 2 * G * (np.cos(ALPHA - slope) - np.cos(slope)) / (1 + k)
    return eta, c1, c2, np.sqrt((eta**2 * c1 + c2) / (1 - eta**2))


def test_rimless_wheel_section_point_in_the_stance_is_a_start_of_the_same_map():
    """Issue 20 item 5(b): ``pm(*pm(t, q, v))`` raised "`q0` violates constraint 7 ... gap =
    −1.9e-11 < 0": the map's own point, recorded by the section's event in the stance contact,
    was the raw dense output off the contact (the stance samples are projected onto it). Each
    step's mid-stance speed is McGeer's: ω'² = η² (ω² + c₁) + c₂, and the hub advances by
    the chord 2 l sin α."""
    k, slope = 0.1, 0.08
    eta, c1, c2, _ = mcgeer(k, slope)
    system, pm = wheel(k, slope), PoincareMap(wheel(k, slope), MID_STANCE)
    p, speed = mid_stance(1.5), 1.5
    for step in range(1, 4):
        p = pm(*p)
        speed = np.sqrt(eta**2 * (speed**2 + c1) + c2)
        assert -p.v[2] == pytest.approx(speed, rel=1e-8)
        assert p.q[0] == pytest.approx(2 * step * np.sin(ALPHA), rel=1e-9)
        stance = system.constraints[step % SPOKES]
        assert abs(stance.gap_value(p.t, p.q)) <= 1e-15
        assert abs(stance.normal_speed(p.t, p.q, p.v)) <= 1e-14


@pytest.mark.parametrize("k, slope", [(0.02, 0.08), (0.5, 0.05)])
@pytest.mark.parametrize("method", ["variational", "fd"])
def test_rimless_wheel_multiplier_is_mcgeers_by_both_methods(k, slope, method):
    """Issue 20 item 5(b): at mid-stance the wheel is on its stance tip (gap 0, ḟ = 0, no
    slip), so a start off that manifold is into the floor or off the tip. The Jacobian
    differentiates along it (before: ``method="fd"`` stepped y by −1e-5 into the floor and
    raised "`q0` violates constraint 0"; the variational one differentiated off it): in the
    chart (x, y, ẋ, ẏ, θ̇) its multipliers are 1 (the wheel rolls on along the slope), McGeer's
    η² = ((cos 2α + k)/(1 + k))², and 0 across the constraints."""
    eta, *_, speed = mcgeer(k, slope)
    pm = PoincareMap(wheel(k, slope), MID_STANCE)
    start = mid_stance(speed)
    assert -pm(*start).v[2] == pytest.approx(speed, rel=1e-9)  # McGeer's fixed point
    lin = pm.linearize(*start, method=method)
    assert list(lin.chart.labels) == ["q[0]", "q[1]", "v[0]", "v[1]", "v[2]"]
    mu = np.sort(np.abs(np.linalg.eigvals(lin.jacobian)))[::-1]
    rtol = 1e-7 if method == "variational" else 1e-6
    np.testing.assert_allclose(mu[:2], [1.0, eta**2], rtol=rtol)
    np.testing.assert_allclose(mu[2:], 0.0, atol=1e-7)
    P = lin.constrained
    np.testing.assert_allclose(P @ P, P, atol=1e-9)
    np.testing.assert_allclose(P[:, 1], 0.0, atol=1e-9)  # y: into (or off) the floor
    np.testing.assert_allclose(lin.jacobian[:, 1], 0.0, atol=1e-9)


def test_rimless_wheel_fd_and_variational_jacobians_agree_along_the_stance():
    pm = PoincareMap(wheel(), MID_STANCE)
    start = pm(*mid_stance(1.2))  # the map's own point, in the stance
    J_var = pm.jacobian(*start, method="variational")
    J_fd = pm.jacobian(*start, method="fd")
    np.testing.assert_allclose(J_fd, J_var, atol=1e-6)
