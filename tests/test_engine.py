"""The event-driven engine: impact location, re-arming, chattering, bad input."""

import numpy as np
import pytest

import hybrid
from hybrid import (
    Constraint,
    EngineOptions,
    ImpactKind,
    MechanicalSystem,
    Newton,
    NumericFlow,
    ParabolicFlow,
    SimulationError,
    Status,
    simulate,
)
from systems import bouncing_ball as bb
from systems import pendulum

G = 9.81


# ------------------------------------------------------------------ closed-form references
@pytest.mark.parametrize("flow", [NumericFlow("DOP853"), NumericFlow("RK45"),
                                  NumericFlow("Radau"), NumericFlow("LSODA"), ParabolicFlow()],
                         ids=["DOP853", "RK45", "Radau", "LSODA", "parabolic"])
def test_floor_impact_times_match_closed_form(flow):
    r, h0 = 0.9, 1.0
    expected = bb.floor_impact_times(h0, r, 20, G)
    traj = simulate(bb.fixed_floor(r, G), [h0], [0.0], (0.0, expected[-1] + 1e-3), flow=flow)
    assert traj.status is Status.COMPLETED
    assert len(traj.impact_times) == 20
    np.testing.assert_allclose(traj.impact_times, expected, rtol=1e-9)
    # both sides are recorded: the velocity reverses with factor r, the position is on the floor
    for imp in traj.impacts:
        assert imp.v_plus[0] == pytest.approx(-r * imp.v_minus[0], rel=1e-12)
        assert abs(imp.q[0]) < 1e-12


def test_table_stays_on_stable_period_one_orbit():
    r, gamma = 0.5, 1.3  # Γ₁ = π/3 < 1.3 < Γ_pd ≈ 1.53: stable period-1
    orb = bb.period_m_orbit(r, gamma, 1)
    assert orb.stable
    traj = simulate(bb.vibrating_table(r, gamma), [orb.height], [orb.v_plus],
                    (orb.t, orb.t + 30.5))
    times = traj.impact_times
    assert len(times) == 30
    np.testing.assert_allclose(times, orb.t + np.arange(1, 31), atol=1e-8)
    for imp in traj.impacts:
        assert imp.v_plus[0] == pytest.approx(orb.v_plus, rel=1e-8)
        assert imp.v_minus[0] == pytest.approx(orb.v_minus, rel=1e-8)


def _flights_agree_with_parabola(traj, r, gamma):
    """Each recorded flight ends at the exact next impact of its own post-impact state."""
    a = gamma * G / (2 * np.pi) ** 2
    imps = [i for i in traj.impacts if i.kind is not ImpactKind.GRAZING]
    for k in range(len(imps) - 1):
        t_k, w_k = imps[k].t, imps[k].v_plus[0]
        t_exact, _, _ = bb.exact_table_impacts(r, gamma, t_k, a * np.sin(2 * np.pi * t_k), w_k, 1)
        assert t_exact.size == 1
        assert imps[k + 1].t == pytest.approx(t_exact[0], abs=1e-9), f"flight {k}"


@pytest.mark.parametrize("r, gamma, w0, n", [(0.5, 3.2, 3.0, 600), (0.5, 6.0, 2.0, 300),
                                             (0.8, 5.0, 1.0, 400)])
def test_no_missed_impact_and_no_penetration_on_chaotic_table(r, gamma, w0, n):
    system = bb.vibrating_table(r, gamma)
    traj = simulate(system, [0.05], [w0], (0.0, 1e4), max_impacts=n)
    assert traj.status in (Status.MAX_IMPACTS, Status.ZENO)
    _flights_agree_with_parabola(traj, r, gamma)
    # dense output between impacts never penetrates the table
    gap = system.constraints[0].gap
    t = np.linspace(traj.t[0], traj.t[-1], 200_000)
    q, _ = traj(t)
    assert np.min(gap(t, q.T)) > -1e-11


def test_chattering_ends_as_zeno_with_accumulation_time():
    r, gamma = 0.5, 5.0
    traj = simulate(bb.vibrating_table(r, gamma), [0.1], [0.0], (0.0, 500.0))
    assert traj.status is Status.ZENO
    assert "accumulate towards t≈" in traj.message
    t_acc = float(traj.message.split("t≈")[1].split(" ")[0])
    times = traj.impact_times
    dt = np.diff(times)
    # flight times shrink geometrically towards the accumulation point
    assert np.all(dt[-8:] < dt[-9:-1])
    assert times[-1] < t_acc < times[-1] + 2 * dt[-1]
    _flights_agree_with_parabola(traj, r, gamma)


def test_plastic_impact_under_gravity_is_persistent_contact():
    traj = simulate(bb.fixed_floor(0.0), [1.0], [0.0], (0.0, 5.0))
    assert traj.status is Status.CONTACT
    assert len(traj.impact_times) == 1
    assert traj.impact_times[0] == pytest.approx(np.sqrt(2 / G), rel=1e-12)


def test_start_on_surface_moving_in_is_an_impact_at_t0():
    traj = simulate(bb.fixed_floor(0.5), [0.0], [-2.0], (0.0, 0.1))
    assert traj.impacts[0].t == 0.0
    assert traj.impacts[0].v_plus[0] == pytest.approx(1.0)
    assert traj.status is Status.COMPLETED


def test_start_on_surface_moving_out_is_no_impact():
    traj = simulate(bb.fixed_floor(0.5), [0.0], [2.0], (0.0, 0.3))
    assert traj.impacts == []


# ---------------------------------------------------------------------- geometry
def _particle_cartesian(e, theta):
    """Point mass in the plane, gravity −y, floor y ≥ −1 and a wall c·x ≤ 1 tilted by θ."""
    nrm = np.array([np.cos(theta), np.sin(theta)])
    cons = [
        Constraint(lambda t, q: q[1] + 1.0, lambda t, q: np.array([0.0, 1.0]), law=Newton(e),
                   name="floor"),
        Constraint(lambda t, q: 1.0 - nrm @ q, lambda t, q: -nrm, law=Newton(e), name="wall"),
    ]
    return MechanicalSystem(2.0 * np.eye(2), lambda t, q, v: np.array([0.0, -2.0 * G]), cons)


def _particle_polar(e, theta):
    """The same particle in polar coordinates (ρ, φ): A = diag(m, m ρ²), a non-constant A(q)."""
    m = 2.0
    nrm = np.array([np.cos(theta), np.sin(theta)])

    def xy(q):
        return q[0] * np.array([np.cos(q[1]), np.sin(q[1])])

    def jac(q):  # ∂(x, y)/∂(ρ, φ)
        return np.array([[np.cos(q[1]), -q[0] * np.sin(q[1])],
                         [np.sin(q[1]), q[0] * np.cos(q[1])]])

    def force(t, q, v):
        rho, phi = q
        return np.array([m * rho * v[1] ** 2 - m * G * np.sin(phi),
                         -2 * m * rho * v[0] * v[1] - m * G * rho * np.cos(phi)])

    cons = [
        Constraint(lambda t, q: xy(q)[1] + 1.0, lambda t, q: jac(q).T @ np.array([0.0, 1.0]),
                   law=Newton(e), name="floor"),
        Constraint(lambda t, q: 1.0 - nrm @ xy(q), lambda t, q: -jac(q).T @ nrm, law=Newton(e),
                   name="wall"),
    ]
    return MechanicalSystem(lambda t, q: np.diag([m, m * q[0] ** 2]), force, cons), xy, jac


def test_same_physics_in_cartesian_and_polar_coordinates():
    e, theta = 0.8, 0.3
    x0, u0 = np.array([0.2, 0.9]), np.array([1.5, 0.5])
    cart = simulate(_particle_cartesian(e, theta), x0, u0, (0.0, 2.0))
    polar_sys, xy, jac = _particle_polar(e, theta)
    rho, phi = np.hypot(*x0), np.arctan2(x0[1], x0[0])
    qdot = np.linalg.solve(jac([rho, phi]), u0)
    polar = simulate(polar_sys, [rho, phi], qdot, (0.0, 2.0))
    assert len(cart.impacts) >= 4
    assert [i.name for i in cart.impacts] == [i.name for i in polar.impacts]
    np.testing.assert_allclose([i.t for i in polar.impacts], [i.t for i in cart.impacts],
                               rtol=1e-8)
    for ic, ip in zip(cart.impacts, polar.impacts):
        # the physical (Cartesian) post-impact velocity is the same in both coordinates
        np.testing.assert_allclose(jac(ip.q) @ ip.v_plus, ic.v_plus, rtol=1e-7, atol=1e-8)
        np.testing.assert_allclose(xy(ip.q), ic.q, atol=1e-8)


def test_elastic_double_pendulum_conserves_energy_through_impacts():
    system = pendulum.pendulum_wall(1.0, wall=0.5)
    traj = simulate(system, [0.0, 0.2], [1.0, 0.0], (0.0, 20.0))
    assert len(traj.impacts) >= 5
    E = pendulum.energy(traj.q, traj.v)
    assert np.ptp(E) < 1e-8 * abs(E[0]) + 1e-8
    gap = system.constraints[0].gap
    t = np.linspace(0.0, 20.0, 20_001)
    q, _ = traj(t)
    assert min(gap(0.0, qq) for qq in q) > -1e-10


def test_simultaneous_impacts_in_a_corner_are_resolved_sequentially():
    """A particle hitting the corner x ≥ 0, y ≥ 0 exactly: both walls at one instant."""
    cons = [Constraint(lambda t, q: q[0], lambda t, q: np.array([1.0, 0.0]), name="x"),
            Constraint(lambda t, q: q[1], lambda t, q: np.array([0.0, 1.0]), name="y")]
    system = MechanicalSystem(np.eye(2), lambda t, q, v: np.zeros(2), cons)
    traj = simulate(system, [1.0, 1.0], [-1.0, -1.0], (0.0, 2.0))
    kinds = [i.kind for i in traj.impacts]
    assert kinds == [ImpactKind.SIMULTANEOUS, ImpactKind.SIMULTANEOUS]
    assert [i.constraint for i in traj.impacts] == [0, 1]
    np.testing.assert_allclose(traj.impacts[-1].v_plus, [1.0, 1.0])
    assert traj.impacts[0].t == pytest.approx(1.0)


def test_grazing_contact_is_recorded_without_impulse():
    """A particle whose apex reaches a ceiling y ≤ h by 2e-10: ḟ₋ ≈ 6e-5 ≪ |v| = 1."""
    h = 1.0
    ceiling = Constraint(lambda t, q: h - q[1], lambda t, q: np.array([0.0, -1.0]),
                         law=Newton(0.5), name="ceiling")
    system = MechanicalSystem(np.eye(2), lambda t, q, v: np.array([0.0, -G]), [ceiling])
    w = np.sqrt(2 * G * h * (1 + 2e-10))
    span = (0.0, 2 * w / G - 0.01)
    # apex below the ceiling: nothing happens
    below = simulate(system, [0.0, 0.0], [1.0, w * (1 - 1e-9)], span)
    assert below.impacts == []
    # a near-tangential touch: grazing, no impulse (incidence angle 6e-5 rad < 1e-3)
    graze = simulate(system, [0.0, 0.0], [1.0, w], span, options=EngineOptions(grazing_rtol=1e-3))
    assert [i.kind for i in graze.impacts] == [ImpactKind.GRAZING]
    np.testing.assert_array_equal(graze.impacts[0].v_plus, graze.impacts[0].v_minus)
    assert graze.impacts[0].t == pytest.approx(w / G, rel=1e-4)
    # with the default angle tolerance (1e-8 rad) the same touch is a (tiny) impact
    hit = simulate(system, [0.0, 0.0], [1.0, w], span)
    assert [i.kind for i in hit.impacts] == [ImpactKind.IMPACT]
    imp = hit.impacts[0]
    assert imp.v_plus[1] == pytest.approx(-0.5 * imp.v_minus[1], rel=1e-9)
    assert imp.v_minus[1] == pytest.approx(np.sqrt(2 * G * 2e-10 * h), rel=1e-3)


def test_right_limit_at_impact_and_interpolation_between():
    traj = simulate(bb.fixed_floor(0.5), [1.0], [0.0], (0.0, 1.0))
    t1 = traj.impact_times[0]
    q, v = traj(t1)
    assert v[0] == pytest.approx(0.5 * np.sqrt(2 * G), rel=1e-10)
    qs, vs = traj(np.array([0.1, 0.3]))
    np.testing.assert_allclose(qs[:, 0], 1.0 - 0.5 * G * np.array([0.1, 0.3]) ** 2, rtol=1e-12)
    with pytest.raises(ValueError, match="`t` must lie in the simulated span"):
        traj(2.0)


# ---------------------------------------------------------------------- bad input
def _ball():
    return bb.fixed_floor(0.5)


@pytest.mark.parametrize("kwargs, match", [
    ({"q0": [np.nan]}, r"`q0` must be finite; got nan"),
    ({"v0": [np.inf]}, r"`v0` must be finite; got inf"),
    ({"q0": [1.0, 2.0]}, r"`q0` must have shape \(1,\)"),
    ({"q0": [-0.1]}, r"`q0` violates constraint 0 \('floor'\): gap = -0.1 < 0"),
    ({"t_span": (1.0, 0.0)}, r"`t_span` must be increasing"),
    ({"t_span": (0.0, np.inf)}, r"`t_span` must be finite"),
    ({"max_impacts": 0}, r"`max_impacts` must be a positive int or None; got 0"),
    ({"method": "Euler"}, r"`method` must be one of"),
    ({"rtol": -1.0}, r"`rtol` must be a positive finite number"),
])
def test_bad_simulate_input_is_named(kwargs, match):
    args = {"q0": [1.0], "v0": [0.0], "t_span": (0.0, 1.0)}
    args.update(kwargs)
    q0, v0, span = args.pop("q0"), args.pop("v0"), args.pop("t_span")
    with pytest.raises(ValueError, match=match):
        simulate(_ball(), q0, v0, span, **args)


def test_bad_mass_and_force_are_named():
    floor = Constraint(lambda t, q: q[1], lambda t, q: np.array([0.0, 1.0]))
    with pytest.raises(ValueError, match="`mass` must be a square matrix"):
        MechanicalSystem(np.ones((2, 3)), lambda t, q, v: np.zeros(2), [floor])
    with pytest.raises(ValueError, match="`mass` must be symmetric"):
        MechanicalSystem(np.array([[1.0, 1.0], [0.0, 1.0]]), lambda t, q, v: np.zeros(2), [floor])
    with pytest.raises(ValueError, match="`mass` must be positive definite"):
        MechanicalSystem(np.diag([1.0, -1.0]), lambda t, q, v: np.zeros(2), [floor])
    bad_force = MechanicalSystem(np.eye(2), lambda t, q, v: np.zeros(3), [floor])
    with pytest.raises(ValueError, match=r"`force` must return shape \(2,\); got shape \(3,\)"):
        simulate(bad_force, [0.0, 1.0], [0.0, 0.0], (0.0, 1.0))
    bad_mass = MechanicalSystem(lambda t, q: np.diag([1.0, q[1] - 0.5]),
                                lambda t, q, v: np.array([0.0, -1.0]), [floor])
    with pytest.raises(ValueError, match=r"`mass` must be positive definite.*at t=0"):
        simulate(bad_mass, [0.0, 0.2], [0.0, 0.0], (0.0, 1.0))


def test_mid_run_model_failure_keeps_the_record():
    """A(q) stops being positive definite below q₁ = 0.5: the error carries the trajectory."""
    floor = Constraint(lambda t, q: q[1], lambda t, q: np.array([0.0, 1.0]))
    system = MechanicalSystem(lambda t, q: np.diag([1.0, q[1] - 0.5]),
                              lambda t, q, v: np.array([0.0, -(q[1] - 0.5)]), [floor])
    with pytest.raises(SimulationError, match="positive definite") as info:
        simulate(system, [0.0, 2.0], [0.0, -3.0], (0.0, 5.0))
    traj = info.value.trajectory
    assert traj.status is Status.FAILED
    assert traj.t[-1] > 0.0 and np.all(traj.q[:, 1] > 0.5)


def test_mid_run_model_failure_is_not_a_bad_input_error():
    """A model failing in mid-run is a HybridError (not a ValueError), the check chained."""
    floor = Constraint(lambda t, q: q[1], lambda t, q: np.array([0.0, 1.0]))
    system = MechanicalSystem(lambda t, q: np.diag([1.0, q[1] - 0.5]),
                              lambda t, q, v: np.array([0.0, -(q[1] - 0.5)]), [floor])
    with pytest.raises(hybrid.HybridError, match="positive definite") as info:
        simulate(system, [0.0, 2.0], [0.0, -3.0], (0.0, 5.0))
    assert not isinstance(info.value, ValueError)
    assert isinstance(info.value.__cause__, ValueError)


def test_moving_surface_without_velocity_is_rejected():
    """The table written without `velocity`: ∂f/∂t ≠ −∇f·w = 0, the physics would be wrong."""
    a = 0.2
    table = Constraint(lambda t, q: q[0] - a * np.sin(2 * np.pi * t), lambda t, q: np.ones(1),
                       name="table")
    system = MechanicalSystem(np.eye(1), lambda t, q, v: np.array([-G]), [table], period=1.0)
    with pytest.raises(ValueError, match=r"constraint 0 \('table'\): ∂f/∂t = -1\.25664 "
                                         r".*= 0 at t=0; .*needs "
                                         r"`velocity\(t, q\)`"):
        simulate(system, [0.5], [0.0], (0.0, 1.0))


def test_zero_gradient_at_impact_is_a_clear_error_with_the_pre_impact_state():
    floor = Constraint(lambda t, q: q[0], lambda t, q: np.zeros(1), name="flat")
    system = MechanicalSystem(np.eye(1), lambda t, q, v: np.array([-G]), [floor])
    t_hit = np.sqrt(2 / G)
    with pytest.raises(SimulationError, match=r"constraint 0 \('flat'\).*`grad_f` must be "
                                              r"nonzero.*stopped at t=0\.451523") as info:
        simulate(system, [1.0], [0.0], (0.0, 1.0))
    traj = info.value.trajectory
    assert traj.t[-1] == pytest.approx(t_hit, rel=1e-12)
    assert traj.v[-1, 0] == pytest.approx(-G * t_hit, rel=1e-10)


def test_any_callback_error_keeps_the_record():
    def gap(t, q):
        if t > 0.5:
            raise ZeroDivisionError("boom")
        return q[0]

    system = MechanicalSystem(np.eye(1), lambda t, q, v: np.array([-G]),
                              [Constraint(gap, lambda t, q: np.ones(1))])
    with pytest.raises(SimulationError, match="ZeroDivisionError: boom") as info:
        simulate(system, [10.0], [0.0], (0.0, 1.0))
    assert isinstance(info.value.__cause__, ZeroDivisionError)
    assert info.value.trajectory.t[-1] > 0.0


def test_solver_failure_returns_partial_record():
    blowup = MechanicalSystem(np.eye(1), lambda t, q, v: np.array([v[0] ** 3]),
                              [Constraint(lambda t, q: q[0] + 10, lambda t, q: np.ones(1))])
    try:
        traj = simulate(blowup, [0.0], [1.0], (0.0, 10.0))
    except SimulationError as err:  # the non-finite force is caught first on some platforms
        traj = err.trajectory
    assert traj.status is Status.FAILED
    assert traj.t.size >= 2


def test_public_api_is_reexported():
    for name in ["MechanicalSystem", "Constraint", "Newton", "simulate", "Trajectory",
                 "Impact", "Status", "ImpactKind", "Event", "ImpactEvent", "Direction"]:
        assert hasattr(hybrid, name)


def test_restart_from_a_recorded_impact_point_is_allowed():
    """The projection leaves |f| at round-off; a new run may start from a recorded impact."""
    orb = bb.period_m_orbit(0.5, 1.3)
    system = bb.vibrating_table(0.5, 1.3)
    first = simulate(system, [orb.height], [orb.v_plus], (orb.t, orb.t + 1.5)).impacts[0]
    again = simulate(system, first.q, first.v_plus, (first.t, first.t + 1.5))
    assert again.impacts[0].t == pytest.approx(first.t + 1.0, abs=1e-9)


@pytest.mark.parametrize("call, match", [
    (lambda: simulate("x", [1.0], [0.0], (0.0, 1.0)),
     r"`system` must be a hybrid.MechanicalSystem"),
    (lambda: simulate(_ball(), [1.0], [0.0], (0.0, 1.0), events=hybrid.ImpactEvent(0)),
     r"`events` must be a sequence of events; got a single ImpactEvent"),
    (lambda: simulate(_ball(), [1.0], [0.0], (0.0, 1.0), options={}),
     r"`options` must be a hybrid.EngineOptions or None; got dict"),
    (lambda: simulate(_ball(), "ab", [0.0], (0.0, 1.0)), r"`q0` must be an array of real numbers"),
    (lambda: MechanicalSystem(np.eye(1), lambda t, q, v: q, None), r"`constraints` must be a "
                                                                   r"sequence"),
    (lambda: MechanicalSystem("a", lambda t, q, v: q, []), r"`mass` must be a matrix of real"),
    (lambda: MechanicalSystem(np.eye(1), lambda t, q, v: q, [], period="a"),
     r"`period` must be a positive real number; got 'a'"),
    (lambda: EngineOptions(zeno_impacts=1), r"`zeno_impacts` must be an integer >= 2"),
    (lambda: EngineOptions(project="no"), r"`project` must be a bool"),
    (lambda: hybrid.Event(lambda t, q, v: 0.0, terminal=True),
     r"`terminal` must be a positive int"),
])
def test_bad_arguments_are_named(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_engine_options_accept_numpy_integers():
    assert EngineOptions(zeno_impacts=np.int64(5)).zeno_impacts == 5
