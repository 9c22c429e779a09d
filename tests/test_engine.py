"""The event-driven engine: impact location, re-arming, chattering, bad input."""

import dataclasses
import time
import tracemalloc

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

import hybrid
from hybrid import (
    Constraint,
    ContactStart,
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
    """Each recorded flight ends at the exact next impact of its own post-impact state, to
    1e-9 s or, for a slow landing, to the gap's resolution over the landing speed |ḟ₋|: the
    engine's round-off floor 64ε(1 + |q|) of the gap plus the table's own a·ulp(ωt) ≈ aωtε.
    (Issue 9 item 1 lands at 3e-6 m/s at t = 19 s: found to 9.8e-10 s; a micro-flight
    whose apex, 1e-14 m, is below that floor ends 5e-8 s late, at 2e-7 m/s.)"""
    a, omega = gamma * G / (2 * np.pi) ** 2, 2 * np.pi
    for k, (first, second) in enumerate(_free_flights(traj)):
        t_k, w_k = first.t, first.v_plus[0]
        t_exact, w_minus, _ = bb.exact_table_impacts(r, gamma, t_k, a * np.sin(omega * t_k),
                                                     w_k, 1)
        assert t_exact.size == 1
        t_e = t_exact[0]
        landing = abs(w_minus[0] - a * omega * np.cos(omega * t_e))
        resolution = 64 * np.finfo(float).eps * (1 + abs(a * np.sin(omega * t_e))
                                                 + a * omega * abs(t_e))
        tol = max(1e-9, resolution / landing)
        assert second.t == pytest.approx(t_e, abs=tol), f"flight {k}"


def _free_flights(traj):
    """Pairs of consecutive impacts with no contact phase between them."""
    imps = [i for i in traj.impacts if i.kind is not ImpactKind.GRAZING]
    for a, b in zip(imps, imps[1:]):
        if not any(a.t <= c.t_end and c.t_start <= b.t for c in traj.contacts):
            yield a, b


_CHAOTIC = [(0.5, 3.2, 3.0, 600), (0.5, 6.0, 2.0, 300), (0.8, 5.0, 1.0, 400)]


# The meaning of Status.ZENO and Status.CONTACT changed with the contact mode: they end a
# run only with EngineOptions(contact=ContactHandling.STOP), the behaviour before it; the
# tests of that ending pass _STOP, the default (FOLLOW) is tested in tests/test_contact.py.
_STOP = EngineOptions(contact=hybrid.ContactHandling.STOP)


# (0.8, 5.0) is left out: whether that chaotic run meets a chattering sequence within 400
# impacts changes with perturbations of 1e-12 (each flight is checked exactly below)
@pytest.mark.parametrize("r, gamma, w0, n, status", [
    (0.5, 3.2, 3.0, 600, Status.MAX_IMPACTS),
    (0.5, 6.0, 2.0, 300, Status.ZENO),  # chattering after 16 impacts (docs/benchmarks.md)
])
def test_chaotic_table_run_ends_as_its_dynamics_dictate(r, gamma, w0, n, status):
    traj = simulate(bb.vibrating_table(r, gamma), [0.05], [w0], (0.0, 1e4), max_impacts=n,
                    options=_STOP)
    assert traj.status is status


def test_chattering_table_goes_on_through_contact_phases_by_default():
    traj = simulate(bb.vibrating_table(0.5, 6.0), [0.05], [2.0], (0.0, 1e4), max_impacts=300)
    assert traj.status is Status.MAX_IMPACTS and len(traj.contacts) >= 1
    assert all(c.ended_by is hybrid.ContactEnd.LIFT_OFF for c in traj.contacts)


@pytest.mark.parametrize("r, gamma, w0, n", _CHAOTIC)
def test_no_missed_impact_and_no_penetration_on_chaotic_table(r, gamma, w0, n):
    system = bb.vibrating_table(r, gamma)
    traj = simulate(system, [0.05], [w0], (0.0, 1e4), max_impacts=n)
    _flights_agree_with_parabola(traj, r, gamma)
    # dense output between impacts never penetrates the table
    gap = system.constraints[0].gap
    t = np.linspace(traj.t[0], traj.t[-1], 200_000)
    q, _ = traj(t)
    assert np.min(gap(t, q.T)) > -1e-11


def test_chattering_ends_as_zeno_with_accumulation_time():
    r, gamma = 0.5, 5.0
    traj = simulate(bb.vibrating_table(r, gamma), [0.1], [0.0], (0.0, 500.0), options=_STOP)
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
    traj = simulate(bb.fixed_floor(0.0), [1.0], [0.0], (0.0, 5.0), options=_STOP)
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


# A start on a surface is not an impact (issue 20 item 6): every path of simulate starts on
# the engine's start transition (the exact and compiled runs through their engine legs).
_START_FLOWS = [pytest.param(None, id="default"), pytest.param(ParabolicFlow(), id="parabolic"),
                pytest.param(NumericFlow("RK45"), id="RK45")]
_START_OPTIONS = [pytest.param(None, id="follow"), pytest.param(_STOP, id="stop")]


def _plane():
    """A point mass in the plane above the floor y ≥ 0 (e = 0.5), gravity −y."""
    floor = Constraint(lambda t, q: q[1], lambda t, q: np.array([0.0, 1.0]), law=Newton(0.5),
                       name="floor")
    return MechanicalSystem(np.eye(2), lambda t, q, v: np.array([0.0, -G]), [floor])


def _pushed_up():
    """A ball on the floor q ≥ 0 under an upward force 1 (it leaves the floor by itself)."""
    floor = Constraint(lambda t, q: q[0], lambda t, q: np.ones(1), law=Newton(0.5),
                       name="floor")
    return MechanicalSystem(np.eye(1), lambda t, q, v: np.array([1.0]), [floor])


@pytest.mark.parametrize("options", _START_OPTIONS)
@pytest.mark.parametrize("flow", _START_FLOWS)
@pytest.mark.parametrize("make, q0, v0", [
    pytest.param(_plane, [0.0, 0.0], [1.0, -1e-12], id="sliding-with-a-round-off-approach"),
    pytest.param(lambda: bb.fixed_floor(0.5), [0.0], [-1e-14], id="resting-round-off-approach"),
    pytest.param(lambda: bb.fixed_floor(0.5), [0.0], [0.0], id="resting"),
])
def test_a_start_resting_on_a_surface_is_not_an_impact(make, q0, v0, flow, options):
    """On the floor with |ḟ| at round-off: no impact record at t = 0 (a GRAZING record, or an
    IMPACT of −1e-14 m/s in one dimension, before); the contact begins DIRECT and holds the
    motion on the floor (frictionless: x = x₀ + vₓt)."""
    traj = simulate(make(), q0, v0, (0.0, 1.0), flow=flow, options=options)
    assert traj.impacts == []
    if options is _STOP:  # where a contact would begin
        assert traj.status is Status.CONTACT
        return
    assert traj.status is Status.COMPLETED
    assert [(c.t_start, c.entered_by) for c in traj.contacts] == [(0.0, ContactStart.DIRECT)]
    q, v = traj(1.0)
    np.testing.assert_allclose(q, np.array(q0) + [v0[0], 0.0][:len(q0)], rtol=0, atol=1e-9)
    assert abs(v[-1]) <= 1e-9


@pytest.mark.parametrize("flow", _START_FLOWS)
def test_a_start_on_a_surface_grazing_away_is_not_an_impact(flow):
    """Pushed up off the floor, started on it with ḟ = −1e-7: the free motion turns back by
    itself (a graze, recorded as GRAZING at t = 0 before); it stays the free parabola
    q = v₀t + t²/2."""
    v0 = -1e-7
    traj = simulate(_pushed_up(), [0.0], [v0], (0.0, 1.0), flow=flow)
    assert traj.impacts == [] and not traj.contacts
    q, v = traj(1.0)
    assert abs(q[0] - (v0 + 0.5)) <= 1e-9 and abs(v[0] - (v0 + 1.0)) <= 1e-9


@pytest.mark.parametrize("flow", _START_FLOWS)
def test_a_start_on_a_surface_moving_out_lands_at_the_closed_form_time(flow):
    """Thrown up from the floor at 2 m/s: no record at t = 0, the first impact at 2v₀/g."""
    traj = simulate(bb.fixed_floor(0.5), [0.0], [2.0], (0.0, 1.0), flow=flow, max_impacts=1)
    assert len(traj.impacts) == 1 and traj.impacts[0].kind is ImpactKind.IMPACT
    assert abs(traj.impacts[0].t - 2 * 2.0 / G) <= 1e-9


@pytest.mark.parametrize("flow", _START_FLOWS)
def test_a_start_on_a_surface_moving_in_is_still_an_impact_at_t0(flow):
    """Thrown down onto the floor at 2 m/s (and sliding in the plane): the law at t = 0."""
    traj = simulate(_plane(), [0.0, 0.0], [1.0, -2.0], (0.0, 0.1), flow=flow)
    first = traj.impacts[0]
    assert (first.t, first.kind) == (0.0, ImpactKind.IMPACT)
    np.testing.assert_allclose(first.v_plus, [1.0, 1.0], rtol=1e-12)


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
    ({"rtol": -1.0}, r"`rtol` must be positive"),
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


def _gravity_defined_above(level):
    def force(t, q, v):
        if q[0] < level:
            raise ValueError(f"no force model below q = {level}")
        return np.array([-G])
    return force


def _floor_and_ceiling(force, e=0.8):
    """Floor q = 0 (index 0) and a ceiling q = 2 (index 1) that a drop from 1 never reaches."""
    cons = [Constraint(lambda t, q: q[0], lambda t, q: np.ones(1), law=Newton(e)),
            Constraint(lambda t, q: 2.0 - q[0], lambda t, q: -np.ones(1))]
    return MechanicalSystem(np.eye(1), force, cons)


@pytest.mark.parametrize("e", [0.5, 0.8])
def test_force_undefined_below_the_floor_still_gives_the_closed_form_impact(e):
    """The force raises for q < 0, so every step reaching past the floor fails: it is retried
    shorter until it ends at the surface, where the impact is taken from the admissible side,
    at t = √(2h/g) with v₊ = −e v₋ (Newton), on the floor alone."""
    system = _floor_and_ceiling(_gravity_defined_above(0.0), e)
    traj = simulate(system, [1.0], [0.0], (0.0, 0.5))
    (imp,) = traj.impacts
    assert imp.constraint == 0
    assert (imp.kind, imp.t) == (ImpactKind.IMPACT, pytest.approx(np.sqrt(2 / G), rel=1e-12))
    np.testing.assert_allclose([imp.v_minus[0], imp.v_plus[0]], [-np.sqrt(2 * G),
                                                                 e * np.sqrt(2 * G)], rtol=1e-12)


def test_force_failing_away_from_any_surface_is_an_error_not_an_impact():
    """The force is undefined below q = 0.5, half-way to the floor: no surface is near where
    the steps fail, so the run stops with the model's error and no impact."""
    system = _floor_and_ceiling(_gravity_defined_above(0.5))
    with pytest.raises(SimulationError, match="no force model below q = 0.5") as info:
        simulate(system, [1.0], [0.0], (0.0, 0.5))
    assert info.value.trajectory.impacts == []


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
    # right at the start (where it is checked against the gap), zero below q = 1/2
    floor = Constraint(lambda t, q: q[0], lambda t, q: np.array([float(q[0] > 0.5)]),
                       name="flat")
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


def test_callback_error_after_a_recorded_impact_ends_the_record_at_the_post_impact_state():
    """Plastic floor whose `gamma` raises: the impact (v₊ = 0) is resolved and recorded, then
    choosing the contact mode evaluates γ and fails; the record must end at v₊."""
    def gamma(t, q, v):
        raise RuntimeError("no curvature model")
    floor = Constraint(lambda t, q: q[0], lambda t, q: np.ones(1), law=Newton(0.0), gamma=gamma)
    system = MechanicalSystem(np.eye(1), lambda t, q, v: np.array([-G]), [floor])
    with pytest.raises(SimulationError, match="no curvature model") as info:
        simulate(system, [1.0], [0.0], (0.0, 1.0))
    traj = info.value.trajectory
    assert traj.v[-1, 0] == traj.impacts[-1].v_plus[0] == 0.0


class _FailingFlow(hybrid.Flow):
    """A flow whose stepper takes `ok` steps of 0.1 and then reports a solver failure."""

    def __init__(self, ok):
        self.ok = ok

    def _start(self, system, t0, y0, t_bound, first_step):
        return _FailingStepper(t0, y0, self.ok)


class _FailingStepper:
    def __init__(self, t0, y0, ok):
        self.t, self.t_old, self.y, self.status, self.left = t0, None, y0.copy(), "running", ok

    def step(self):
        if self.left == 0:
            self.status = "failed"
            return "step size too small"
        self.left -= 1
        self.t_old, self.t = self.t, self.t + 0.1
        return None

    def dense_output(self):
        y = self.y.copy()
        return lambda t: np.multiply.outer(y, np.ones_like(np.asarray(t, dtype=float)))


def test_solver_failure_returns_the_partial_record_with_status_failed():
    """A particle at rest above a floor; the solver fails after three steps of 0.1."""
    traj = simulate(_ball(), [1.0], [0.0], (0.0, 1.0), flow=_FailingFlow(3))
    assert traj.status is Status.FAILED
    assert "solver failed at t=0.30000000000000004: step size too small" in traj.message
    np.testing.assert_allclose(traj.t, [0.0, 0.1, 0.2, 0.3])


def test_readme_quickstart_runs_and_prints_what_it_says(tmp_path, monkeypatch, capsys):
    """The README's first example, through the public API only, prints its own comments."""
    import pathlib
    import re

    readme = (pathlib.Path(__file__).parents[1] / "README.md").read_text(encoding="utf-8")
    code = re.search(r"```python\n(.*?)```", readme, re.S).group(1)
    monkeypatch.chdir(tmp_path)
    exec(compile(code, "README.md", "exec"), {})
    printed = capsys.readouterr().out.splitlines()
    assert printed[0] == "Trajectory(t=[0, 10], dim=2, impacts=33, contacts=1, status=COMPLETED)"
    t = float(printed[1].split(" ", 1)[0])
    v_minus, v_plus = re.findall(r"\[[^]]*\]", printed[1])
    assert t == pytest.approx(np.sqrt(2 / G), rel=1e-12)  # the drop from y = 1
    np.testing.assert_allclose(np.array(v_minus[1:-1].split(), dtype=float),
                               [1.0, -np.sqrt(2 * G)], rtol=1e-8)  # printed to 8 decimals
    np.testing.assert_allclose(np.array(v_plus[1:-1].split(), dtype=float),
                               [1.0, 0.8 * np.sqrt(2 * G)], rtol=1e-8)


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
    (lambda: EngineOptions(max_samples=16), r"`max_samples` must be an integer >= 17"),
    (lambda: EngineOptions(project="no"), r"`project` must be a bool"),
    (lambda: hybrid.Event(lambda t, q, v: 0.0, terminal=True),
     r"`terminal` must be a positive int"),
])
def test_bad_arguments_are_named(call, match):
    with pytest.raises(ValueError, match=match):
        call()


def test_engine_options_accept_numpy_integers():
    assert EngineOptions(zeno_impacts=np.int64(5)).zeno_impacts == 5


# ------------------------------------------------------------------ Zeno accumulation
def _zeno_time(traj):
    """The accumulation time of a Zeno completion: the start of the first contact."""
    assert traj.contacts and traj.contacts[0].entered_by is hybrid.ContactStart.ZENO
    return traj.contacts[0].t_start


def _floor_accumulation_time(h, e, g=G):
    """t∞ = t₁ + 2e v₁ / (g (1 − e)) for a drop from rest at height h, t₁ = √(2h/g), v₁ = g t₁."""
    t1 = np.sqrt(2 * h / g)
    return t1 + 2 * e * g * t1 / (g * (1 - e))


@pytest.mark.parametrize("e", [0.5, 0.7, 0.9])
@pytest.mark.parametrize("h", [1.0, 0.3])
def test_zeno_accumulation_time_of_a_dropped_ball_matches_closed_form(e, h):
    """Flight times shrink by exactly e on a fixed floor, so the geometric-series estimate
    is exact up to the impact-time errors (~1e-12) and the 12 digits of the message."""
    traj = simulate(bb.fixed_floor(e, G), [h], [0.0], (0.0, 100.0))
    assert _zeno_time(traj) == pytest.approx(_floor_accumulation_time(h, e), rel=1e-11)


@pytest.mark.parametrize("e, ratio", [(0.5, 1e-3), (0.8, 1e-3), (0.9, 1e-3), (0.8, 1e-2),
                                      (0.8, 1e-5), (0.9, 0.3)])
def test_zeno_is_declared_once_the_separation_speed_has_fallen_by_the_ratio(e, ratio):
    """The run of shrinking intervals starts at impact 2 (speed s₂); impact k is the
    (k − 2)-th shrinking one with speed e^(k−2) s₂: Zeno at the first k with k − 2 ≥
    zeno_impacts and e^(k−2) ≤ zeno_speed_ratio."""
    options = (_STOP if ratio == 1e-3 else
               EngineOptions(zeno_speed_ratio=ratio, contact=hybrid.ContactHandling.STOP))
    traj = simulate(bb.fixed_floor(e, G), [1.0], [0.0], (0.0, 1e3), options=options)
    assert traj.status is Status.ZENO
    k = 2 + max(options.zeno_impacts, int(np.ceil(np.log(ratio) / np.log(e))))
    assert len(traj.impacts) == k


@pytest.mark.parametrize("count", [3, 20])
def test_zeno_needs_zeno_impacts_shrinking_intervals(count):
    """zeno_speed_ratio = 0.9 > e: passed at the first shrinking interval, so the count
    alone decides."""
    traj = simulate(bb.fixed_floor(0.5, G), [1.0], [0.0], (0.0, 10.0),
                    options=EngineOptions(zeno_impacts=count, zeno_speed_ratio=0.9,
                                          contact=hybrid.ContactHandling.STOP))
    assert traj.status is Status.ZENO
    assert len(traj.impacts) == count + 2


# ------------------------------------------------------------------ guard sampling in time
def _piston(c, w, H, period):
    """A particle at rest at q = 1 above a piston that rises once, s(t) = H (1 − x²)⁴ for
    |x| = |t − c|/w < 1 (zero elsewhere): no force, so the solver takes huge steps and only
    the guard samples can see the bump."""
    def s(t):
        x = (t - c) / w
        return H * np.where(np.abs(x) < 1, (1 - x * x) ** 4, 0.0)

    def ds(t):
        x = (t - c) / w
        return H * np.where(np.abs(x) < 1, -8 * x * (1 - x * x) ** 3 / w, 0.0)

    con = Constraint(lambda t, q: q[0] - s(t), lambda t, q: np.ones(1),
                     velocity=lambda t, q: np.full(1, ds(t)), law=Newton(0.5), name="piston")
    return MechanicalSystem(np.eye(1), lambda t, q, v: np.zeros(1), [con], period=period)


_BUMP_W, _BUMP_H = 0.12, 4.0


def _piston_hit_time(c):
    """s(t) = 1 first at t = c − w √(1 − (1/H)^(1/4))."""
    return c - _BUMP_W * np.sqrt(1 - (1 / _BUMP_H) ** 0.25)


@pytest.mark.parametrize("flow", [None, ParabolicFlow()], ids=["DOP853", "parabolic"])
@pytest.mark.parametrize("c", np.round(np.arange(4.6, 5.45, 0.1), 2))
def test_forced_system_guard_samples_resolve_a_fraction_of_the_period(flow, c):
    """The bump (support 0.24, above q = 1 for 0.13) is shorter than period/2 = 0.5 but
    longer than the default sample spacing for a forced system (period/8): it must be hit,
    on a step spanning the whole run."""
    kwargs = {} if flow is None else {"flow": flow}
    traj = simulate(_piston(c, _BUMP_W, _BUMP_H, 1.0), [1.0], [0.0], (0.0, 10.0),
                    max_impacts=1, **kwargs)
    assert len(traj.impacts) == 1
    assert traj.impacts[0].t == pytest.approx(_piston_hit_time(c), abs=1e-12)


@pytest.mark.parametrize("flow", [None, ParabolicFlow()], ids=["DOP853", "parabolic"])
@pytest.mark.parametrize("c", [4.8, 5.0, 5.2])
def test_sample_spacing_resolves_a_moving_surface_of_an_unforced_system(flow, c):
    """Without a period only the solver's own samples are taken (the bump can be missed);
    `sample_spacing` = 1/8 resolves it."""
    kwargs = {} if flow is None else {"flow": flow}
    traj = simulate(_piston(c, _BUMP_W, _BUMP_H, None), [1.0], [0.0], (0.0, 10.0),
                    max_impacts=1, options=EngineOptions(sample_spacing=0.125), **kwargs)
    assert len(traj.impacts) == 1
    assert traj.impacts[0].t == pytest.approx(_piston_hit_time(c), abs=1e-12)


# ------------------------------------------------------------------ projection on f = 0
def _disc_billiard(e=1.0):
    """A particle under gravity inside the unit circle |q| ≤ 1: a curved constraint."""
    circle = Constraint(lambda t, q: 1.0 - np.hypot(q[0], q[1]),
                        lambda t, q: -q / np.hypot(q[0], q[1]), law=Newton(e), name="circle")
    return MechanicalSystem(np.eye(2), lambda t, q, v: np.array([0.0, -G]), [circle])


def test_impact_configurations_lie_on_a_curved_surface_to_round_off():
    """Located to ~2 ulp of t, the crossing is off the circle by |ḟ| δt ~ 1e-14 after 50 time
    units; the Newton step along N puts every impact point on |q| = 1 to 2 eps."""
    traj = simulate(_disc_billiard(), [0.1, 0.2], [3.0, 1.0], (0.0, 50.0))
    assert len(traj.impacts) > 100
    off = [abs(1.0 - np.hypot(*imp.q)) for imp in traj.impacts]
    assert max(off) <= 2 * np.finfo(float).eps


# ------------------------------------------------------------------ simultaneous impacts
def _wedge(phi, e=1.0):
    """The wedge 0 ≤ θ ≤ φ at the origin: walls y ≥ 0 (index 0) and sin φ x − cos φ y ≥ 0."""
    n1 = np.array([np.sin(phi), -np.cos(phi)])
    cons = [Constraint(lambda t, q: q[1], lambda t, q: np.array([0.0, 1.0]), law=Newton(e),
                       name="floor"),
            Constraint(lambda t, q: n1 @ q, lambda t, q: n1, law=Newton(e), name="roof")]
    return MechanicalSystem(np.eye(2), lambda t, q, v: np.zeros(2), cons)


def test_particle_into_an_acute_corner_is_swept_until_it_leaves_both_walls():
    """Wedge of angle π/5, incidence along the bisector θ = π/10, elastic. A reflection in the
    wall at angle α maps the direction ψ to 2α − ψ; from ψ = 1.1π the sweep in constraint order
    reflects in the walls 0, 1, 0, 1, 0 (ψ = 0.9π, 1.5π, 0.5π, 1.9π, 0.1π), after which neither
    approaches: the particle leaves back along the bisector, v₊ = −v₋."""
    phi, theta = np.pi / 5, np.pi / 10
    d = np.array([np.cos(theta), np.sin(theta)])
    traj = simulate(_wedge(phi), d, -d, (0.0, 1.5))
    assert [imp.constraint for imp in traj.impacts] == [0, 1, 0, 1, 0]
    assert all(imp.kind is ImpactKind.SIMULTANEOUS for imp in traj.impacts)
    psi = np.array([0.9, 1.5, 0.5, 1.9, 0.1]) * np.pi
    np.testing.assert_allclose([imp.v_plus for imp in traj.impacts],
                               np.column_stack((np.cos(psi), np.sin(psi))), atol=1e-14)


def test_velocity_after_a_corner_sweep_leaves_both_walls():
    phi = np.pi / 5
    d = np.array([np.cos(0.07), np.sin(0.07)])
    system = _wedge(phi, e=0.8)
    traj = simulate(system, d, -d, (0.0, 1.5))
    v = traj.impacts[-1].v_plus
    assert all(c.gradient(0.0, traj.impacts[-1].q) @ v >= 0.0 for c in system.constraints)
    assert traj.status is Status.COMPLETED
    q_end, _ = traj(1.5)
    assert min(c.gap(1.5, q_end) for c in system.constraints) > 0.0


def _corner(delta):
    """Walls x ≥ 0 and y ≥ 0; the particle reaches x = 0 at t = 1 and y = 0 at t = 1 + δ."""
    cons = [Constraint(lambda t, q: q[0], lambda t, q: np.array([1.0, 0.0]), name="x"),
            Constraint(lambda t, q: q[1], lambda t, q: np.array([0.0, 1.0]), name="y")]
    system = MechanicalSystem(np.eye(2), lambda t, q, v: np.zeros(2), cons)
    return system, [1.0, 1.0 + delta], [-1.0, -1.0]


@pytest.mark.parametrize("delta, rtol, kind", [
    (4e-13, None, ImpactKind.SIMULTANEOUS),
    (4e-12, None, ImpactKind.IMPACT),
    (4e-12, 1e-11, ImpactKind.SIMULTANEOUS),
    (4e-13, 1e-13, ImpactKind.IMPACT),
])
def test_crossings_within_simultaneity_rtol_are_one_simultaneous_impact(delta, rtol, kind):
    system, q0, v0 = _corner(delta)
    options = None if rtol is None else EngineOptions(simultaneity_rtol=rtol)
    traj = simulate(system, q0, v0, (0.0, 2.0), options=options)
    assert [imp.kind for imp in traj.impacts] == [kind, kind]
    assert [imp.constraint for imp in traj.impacts] == [0, 1]


# ------------------------------------------------------------------ grazing threshold
@pytest.mark.parametrize("angle, rtol, kind", [
    (3e-9, None, ImpactKind.GRAZING),
    (3e-8, None, ImpactKind.IMPACT),
    (3e-7, 1e-6, ImpactKind.GRAZING),
    (3e-6, 1e-6, ImpactKind.IMPACT),
])
def test_incidence_below_grazing_rtol_is_grazing(angle, rtol, kind):
    """A free particle reaching the floor y ≥ 0 at t = 1 at the incidence angle `angle`
    (|v| = 1, unit mass: the angle in the metric is ḟ₋ / |v|)."""
    floor = Constraint(lambda t, q: q[1], lambda t, q: np.array([0.0, 1.0]), law=Newton(0.5),
                       name="floor")
    system = MechanicalSystem(np.eye(2), lambda t, q, v: np.zeros(2), [floor])
    v0 = np.array([np.cos(angle), -np.sin(angle)])
    options = None if rtol is None else EngineOptions(grazing_rtol=rtol)
    traj = simulate(system, [0.0, np.sin(angle)], v0, (0.0, 1.5), options=options)
    # the instant of contact; a sub-grazing approach is captured later, when the particle
    # sinks below the round-off floor (the contact mode holds it on the floor)
    assert traj.impacts[0].kind is kind and traj.impacts[0].t == pytest.approx(1.0, rel=1e-9)


# ------------------------------------------------------------------ implicit methods
def test_bdf_run_matches_the_closed_form_floor_impacts():
    r, h0 = 0.9, 1.0
    expected = bb.floor_impact_times(h0, r, 10, G)
    traj = simulate(bb.fixed_floor(r, G), [h0], [0.0], (0.0, expected[-1] + 1e-3),
                    method="BDF")
    np.testing.assert_allclose(traj.impact_times, expected, rtol=1e-9)


@pytest.mark.parametrize("method", ["DOP853", "RK45", "RK23", "Radau", "BDF", "LSODA"])
def test_stored_dense_output_is_the_solvers_own(method):
    """docs/guide/simulate.md: dense output is stored exactly for scipy's methods. Without
    impacts the engine drives the solver through the same steps as solve_ivp, so traj(t) must
    equal solve_ivp's dense output (a storage of too low a degree would be off by ~1e-6)."""
    from scipy.integrate import solve_ivp

    far = Constraint(lambda t, q: q[0] + 10.0, lambda t, q: np.array([1.0]), name="far")
    system = MechanicalSystem(np.eye(1), lambda t, q, v: -q, [far])
    traj = simulate(system, [1.0], [0.0], (0.0, 10.0), method=method)
    ref = solve_ivp(system.vector_field, (0.0, 10.0), [1.0, 0.0], method=method, rtol=1e-10,
                    atol=1e-12, dense_output=True)
    t = np.linspace(0.0, 10.0, 1001)
    q, v = traj(t)
    np.testing.assert_allclose(np.column_stack((q, v)), ref.sol(t).T, rtol=0, atol=1e-13)


# ------------------------------------------------------------------ records and counters
@pytest.mark.parametrize("kwargs, match", [
    ({"sample_spacing": 0.0}, r"`sample_spacing` must be positive; got 0\.0\."),
    ({"grazing_rtol": 1.0}, r"`grazing_rtol` must lie in \[0, 1\); got 1\.0\."),
    ({"simultaneity_rtol": 1.5}, r"`simultaneity_rtol` must lie in \[0, 1\); got 1\.5\."),
    ({"zeno_speed_ratio": np.inf}, r"`zeno_speed_ratio` must lie in \[0, 1\); got inf\."),
    ({"zeno_speed_ratio": -0.1}, r"`zeno_speed_ratio` must lie in \[0, 1\); got -0\.1\."),
])
def test_bad_engine_options_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        EngineOptions(**kwargs)


@pytest.mark.parametrize("name", ["grazing_rtol", "simultaneity_rtol", "zeno_speed_ratio"])
def test_zero_tolerances_are_allowed(name):
    assert getattr(EngineOptions(**{name: 0.0}), name) == 0.0


def test_shortest_allowed_guard_pieces_still_give_the_closed_form_impact_times():
    """max_samples = 17, the least allowed, is a valid setting with the same impacts."""
    r, h0 = 0.9, 1.0
    expected = bb.floor_impact_times(h0, r, 10, G)
    traj = simulate(bb.fixed_floor(r, G), [h0], [0.0], (0.0, expected[-1] + 1e-3),
                    options=EngineOptions(max_samples=17))
    np.testing.assert_allclose(traj.impact_times, expected, rtol=1e-9)


def test_max_impacts_stops_after_exactly_that_many():
    traj = simulate(bb.fixed_floor(0.9, G), [1.0], [0.0], (0.0, 10.0), max_impacts=5)
    assert traj.status is Status.MAX_IMPACTS
    assert traj.message == "stopped after max_impacts=5 impacts."
    np.testing.assert_allclose(traj.impact_times, bb.floor_impact_times(1.0, 0.9, 5, G),
                               rtol=1e-10)


def test_both_sides_of_each_impact_are_in_the_record():
    """docs/guide/simulate.md: traj.t holds each impact time twice, v₋ then v₊ at the same q."""
    traj = simulate(bb.fixed_floor(0.5, G), [1.0], [0.0], (0.0, 1.0))
    assert len(traj.impacts) == 2
    for imp in traj.impacts:
        k = np.flatnonzero(traj.t == imp.t)
        assert k.size == 2 and k[1] == k[0] + 1
        np.testing.assert_array_equal(traj.q[k[0]], imp.q)
        np.testing.assert_array_equal(traj.q[k[1]], imp.q)
        np.testing.assert_array_equal(traj.v[k[0]], imp.v_minus)
        np.testing.assert_array_equal(traj.v[k[1]], imp.v_plus)


def test_impact_event_records_the_impact_and_names_itself():
    traj = simulate(bb.fixed_floor(0.9, G), [1.0], [0.0], (0.0, 10.0),
                    events=[hybrid.ImpactEvent(0, 3, name="hits")])
    assert traj.message == "event 0 ('hits'): 3 impact(s) on constraint 0."
    last = traj.events[-1]
    assert (last.name, last.event, last.t) == ("hits", 0, traj.impacts[-1].t)
    np.testing.assert_array_equal(last.q, traj.impacts[-1].q)


def test_receding_wall_of_a_simultaneous_set_is_not_recorded():
    """Obtuse wedge φ = 2π/3, incidence θ = 0.4π into the corner: the reflection in the floor
    (ψ = 1.4π → 0.6π) already leaves the roof (sin(φ − ψ) > 0): one impact, nothing else."""
    phi, theta = 2 * np.pi / 3, 0.4 * np.pi
    d = np.array([np.cos(theta), np.sin(theta)])
    traj = simulate(_wedge(phi), d, -d, (0.0, 1.5))
    assert [(imp.constraint, imp.name, imp.kind) for imp in traj.impacts] == [
        (0, "floor", ImpactKind.SIMULTANEOUS)]
    np.testing.assert_allclose(traj.impacts[0].v_plus, [np.cos(0.6 * np.pi),
                                                        np.sin(0.6 * np.pi)], atol=1e-14)


def _grazed_corner():
    """Walls x ≥ 0 (0) and y ≥ 0 (1), both reached at t = 1: x at the angle 1e-9 (grazing),
    y head-on."""
    system, _, _ = _corner(0.0)
    return system, [1e-9, 1.0], [-1e-9, -1.0]


def test_grazing_partner_of_a_simultaneous_impact_is_recorded_with_its_constraint():
    system, q0, v0 = _grazed_corner()
    traj = simulate(system, q0, v0, (0.0, 1.5))
    # what follows the instant (the sub-grazing approach of x is captured when the particle
    # sinks into it later) is tested in tests/test_contact.py
    graze, hit = traj.impacts[:2]
    assert (graze.kind, graze.constraint, graze.name) == (ImpactKind.GRAZING, 0, "x")
    assert (hit.kind, hit.constraint, hit.name) == (ImpactKind.SIMULTANEOUS, 1, "y")
    np.testing.assert_array_equal(graze.q, hit.q)
    np.testing.assert_allclose(hit.v_plus, [-1e-9, 1.0], rtol=1e-12)


def test_grazing_partner_does_not_hide_the_impact_from_the_event_counters():
    system, q0, v0 = _grazed_corner()
    traj = simulate(system, q0, v0, (0.0, 1.5), events=[hybrid.ImpactEvent(1)])
    assert traj.status is Status.EVENT


@pytest.mark.xfail(strict=True, reason="the sweep stops after 10·len(hit) passes without "
                   "error, leaving a velocity that still approaches (the run then ends as "
                   "CONTACT)")
def test_sweep_in_a_narrow_wedge_runs_until_the_particle_leaves():
    """Wedge π/41 along its bisector, elastic: 41 reflections and v₊ = −v₋."""
    phi = np.pi / 41
    d = np.array([np.cos(phi / 2), np.sin(phi / 2)])
    traj = simulate(_wedge(phi), d, -d, (0.0, 1.5))
    assert len(traj.impacts) == 41
    np.testing.assert_allclose(traj.impacts[-1].v_plus, d, atol=1e-12)


# ------------------------------------------------------------------ issue 9 reproducers
# The minimal cases of issue 9 items 1–3, each against a reference computed without the engine.
_CHATTER = (0.24129589050267924, 2.8455185427628944)  # (r, Γ) found by a property test
_CHATTER_START = (0.051081219356087684, 0.35827706213125066, 0.0)  # (t0, z0, v0)


def _min_gap_of_dense_output(traj, gap, t_end=None):
    """Smallest f over the dense output up to `t_end` (default: the end of the run), sampled
    uniformly and, in each interval between impacts and contact ends, at 64 even and 64
    geometric points from its start (1e-9 of its length on), where a flight leaves."""
    t_end = traj.t[-1] if t_end is None else t_end
    ends = [c.t_end for c in traj.contacts] + list(traj.impact_times)
    edges = np.unique(np.clip([traj.t[0], *ends, t_end], traj.t[0], t_end))
    grids = [np.linspace(traj.t[0], t_end, 20_000)]
    for a, b in zip(edges, edges[1:]):
        grids += [np.linspace(a, b, 64), a + np.geomspace(1e-9, 1.0, 64) * (b - a)]
    t = np.concatenate(grids)
    q, _ = traj(t)
    return float(np.min(gap(t, q.T)))


@pytest.fixture(scope="module", params=["follow", "stop"])
def chatter_run(request):
    """Issue 9 item 1: after impact 27 (relative speed 1.45e-5) the ball lands again 2.58e-4 s
    later and chatters; the engine once went 2.9e-8 deep into the table for 2 ms instead."""
    options = None if request.param == "follow" else _STOP
    t0, z0, v0 = _CHATTER_START
    system = bb.vibrating_table(*_CHATTER)
    return system, simulate(system, [z0], [v0], (t0, 1e3), max_impacts=150, options=options)


def test_chattering_reproducer_flights_are_the_exact_parabolas(chatter_run):
    _, traj = chatter_run
    r, gamma = _CHATTER
    t0, z0, v0 = _CHATTER_START
    first, _, _ = bb.exact_table_impacts(r, gamma, t0, z0, v0, 1)
    assert traj.impacts[0].t == pytest.approx(first[0], abs=1e-9)
    assert len(list(_free_flights(traj))) >= 25  # most of the record is checked
    _flights_agree_with_parabola(traj, r, gamma)


def test_chattering_reproducer_dense_output_does_not_penetrate(chatter_run):
    system, traj = chatter_run
    assert _min_gap_of_dense_output(traj, system.constraints[0].gap) > -1e-11


@pytest.mark.slow
@given(r=st.floats(0.1, 0.95), gamma=st.floats(0.5, 8.0), phase=st.floats(0.0, 1.0),
       height=st.floats(0.0, 1.0), w0=st.floats(-3.0, 3.0))
def test_random_tables_fly_exact_parabolas_and_never_penetrate(r, gamma, phase, height, w0):
    """Issue 9's property test (its budget from the hypothesis profile: a few examples in CI,
    many with HYPOTHESIS_PROFILE=nightly): every free flight of a random table run against
    the exact parabola, every sample of its dense output against penetration — up to its
    first contact phase: a lift-off inside a step starts off the surface (the strict xfail
    below); once fixed, check the whole run."""
    system = bb.vibrating_table(r, gamma)
    z0 = gamma * G / (2 * np.pi) ** 2 * np.sin(2 * np.pi * phase) + height
    traj = simulate(system, [z0], [w0], (phase, phase + 10.0), max_impacts=60)
    _flights_agree_with_parabola(traj, r, gamma)
    t_end = traj.contacts[0].t_start if traj.contacts else None
    assert _min_gap_of_dense_output(traj, system.constraints[0].gap, t_end) > -1e-11


def test_flight_after_a_lift_off_starts_on_the_surface():
    """Found by the property test: r = 1/4, Γ = 2 started on the table at rest chatters,
    sticks, lifts off at sin ωt = 1/Γ; the flight after the third lift-off dipped to −3.8e-11."""
    system = bb.vibrating_table(0.25, 2.0)
    traj = simulate(system, [0.0], [0.0], (0.0, 10.0), max_impacts=60)
    assert len(traj.contacts) >= 3
    assert _min_gap_of_dense_output(traj, system.constraints[0].gap) > -1e-11


_LOG_C, _LOG_D, _LOG_E = 0.01, 0.1, 0.5  # F = −g − c log(y + d) for y ≥ 0; restitution


def _log_force(t, q, v):
    """Finite on the whole admissible side y ≥ 0, NaN inside the floor (y < 0)."""
    if q[0] < 0.0:
        return np.array([np.nan])
    return np.array([-G - _LOG_C * np.log(q[0] + _LOG_D)])


def _log_force_impacts(h0, t_end):
    """Impact times and pre-impact speeds by solve_ivp with a terminal event, from each
    post-impact state; the force continued analytically below y = 0 (valid down to −d, the
    step kept below 0.01 s so that no stage gets there)."""
    def rhs(t, y):
        return [y[1], -G - _LOG_C * np.log(y[0] + _LOG_D)]

    def floor(t, y):
        return y[0]
    floor.terminal, floor.direction = True, -1
    times, speeds, t, y = [], [], 0.0, [h0, 0.0]
    while True:
        sol = solve_ivp(rhs, (t, t + 10.0), y, method="DOP853", rtol=1e-13, atol=1e-15,
                        events=floor, max_step=0.01)
        t, w = sol.t_events[0][0], sol.y_events[0][0][1]
        if t > t_end:
            return np.array(times), np.array(speeds)
        times.append(t)
        speeds.append(w)
        y = [0.0, -_LOG_E * w]


def test_force_defined_only_on_the_admissible_side_is_never_needed_inside():
    """Issue 9 item 2: Runge–Kutta stages beyond the floor get NaN forces; the failing steps
    are retried shorter and every impact is found. (−0.01 log y itself, as in the issue, is
    infinite on the floor, where every post-impact state lies: no integrator starts there.)"""
    floor = Constraint(lambda t, q: q[0], lambda t, q: np.ones(1), law=Newton(_LOG_E))
    system = MechanicalSystem(np.eye(1), _log_force, [floor])
    traj = simulate(system, [1.0], [0.0], (0.0, 1.3))
    times, speeds = _log_force_impacts(1.0, 1.3)
    assert traj.status is Status.COMPLETED and len(times) == 5
    np.testing.assert_allclose(traj.impact_times, times, rtol=0, atol=1e-9)
    np.testing.assert_allclose([i.v_minus[0] for i in traj.impacts], speeds, rtol=1e-8)


def test_force_infinite_on_the_surface_stops_at_the_impact_with_the_record():
    """The limit of item 2: −0.01 log y is +inf at y = 0, the post-impact state, where no
    integrator can start; the run stops there with a SimulationError naming `force`."""
    def force(t, q, v):
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.array([-G - _LOG_C * np.log(q[0])])

    floor = Constraint(lambda t, q: q[0], lambda t, q: np.ones(1), law=Newton(_LOG_E))
    with pytest.raises(SimulationError, match=r"`force` returned a non-finite value at "
                                              r"t=0\.45157.*q=\[0\.\]") as info:
        simulate(MechanicalSystem(np.eye(1), force, [floor]), [1.0], [0.0], (0.0, 1.3))
    assert len(info.value.trajectory.impacts) == 1


@pytest.mark.parametrize("system", [bb.fixed_floor(0.5), bb.vibrating_table(0.5, 0.0)],
                         ids=["fixed-floor", "table-at-rest-period-1"])
def test_very_fast_launch_has_its_two_impacts_in_bounded_memory(system, record_property):
    """Issue 9 item 3: 2000 m/s upward, flights 2v/g and 2ev/g (408 s and 204 s: solver steps
    of hundreds of periods T/8 of guard spacing for the table at rest); once 1.08 GB."""
    v, e = 2000.0, 0.5
    t1, t2 = 2 * v / G, 2 * v / G * (1 + e)
    tracemalloc.start()
    start = time.perf_counter()
    try:
        traj = simulate(system, [0.0], [v], (0.0, t2 + e * e * v / G))
    finally:
        peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    record_property("seconds", time.perf_counter() - start)  # measured, never asserted
    record_property("peak_bytes", peak)
    assert traj.status is Status.COMPLETED
    np.testing.assert_allclose(traj.impact_times, [t1, t2], rtol=1e-13)
    assert peak < 50e6


def _counting_table(r, gamma):
    """The vibrating table whose gap counts its evaluations (in `calls`)."""
    system = bb.vibrating_table(r, gamma)
    table = system.constraints[0]
    calls = [0]

    def gap(t, q):
        calls[0] += 1
        return table.gap(t, q)

    return dataclasses.replace(system, constraints=(dataclasses.replace(table, gap=gap),)), calls


def test_guard_work_does_not_grow_with_the_time_origin():
    """The same sticking motion (r = 0.5, Γ = 1.02: lift-off, chatter, contact every period)
    started at t = 0 and 300 periods later costs the same gap evaluations: the gap's round-off
    grows like ε |t| |∂f/∂t|, and a round-off floor without that term refined the gap after
    each lift-off down to the deepest level (10× the work at t = 300)."""
    counts = []
    for t0 in (0.0, 300.0):
        system, calls = _counting_table(0.5, 1.02)
        a = 1.02 * 9.81 / (2 * np.pi) ** 2
        phase = 2 * np.pi * t0
        traj = simulate(system, [a * np.sin(phase)], [a * 2 * np.pi * np.cos(phase)],
                        (t0, t0 + 3.0))
        assert traj.status is Status.COMPLETED and len(traj.contacts) == 4
        counts.append(calls[0])
    assert counts[1] < 1.3 * counts[0]


def _sticking_table_run(t0, span=3.0):
    a = 1.02 * 9.81 / (2 * np.pi) ** 2
    phase = 2 * np.pi * t0
    return simulate(bb.vibrating_table(0.5, 1.02), [a * np.sin(phase)],
                    [a * 2 * np.pi * np.cos(phase)], (t0, t0 + span))


@pytest.mark.parametrize("t0", [4500.0, 20000.0])
def test_chattering_late_in_a_long_run_ends_as_early_in_it(t0):
    """The table's sticking motion (r = 0.5, Γ = 1.02) started 4500 or 20000 periods later:
    at large t the table's gap carries a round-off ε |t| |∂f/∂t| (1e-11 m at t = 4500), the
    hops of the chattering sequence fall below it after about 11 impacts, and without
    ending the sequence there the ball went on hopping at noise level (55 more impacts per
    period at t = 4500). The sequence ends when its hop is below the gap's round-off floor:
    no more impacts than at t = 0, the same contact phases (lift-offs to 1e-11 s, the
    accumulation times to 1e-6 s: the last flights are below the gap's resolution)."""
    early, late = _sticking_table_run(0.0), _sticking_table_run(t0)
    assert len(late.impacts) <= len(early.impacts)
    spans = [np.array([(c.t_start - s, c.t_end - s) for c in traj.contacts])
             for traj, s in ((early, 0.0), (late, t0))]
    assert spans[0].shape == spans[1].shape == (4, 2)
    np.testing.assert_allclose(spans[1][:, 1], spans[0][:, 1], atol=1e-11)
    np.testing.assert_allclose(spans[1][:, 0], spans[0][:, 0], atol=1e-6)


# ------------------------------------------------------------------ grazing (issue 13)
_ZETA, _OMEGA_F = 0.05, 2.0


def _oscillator_with_stop(d, e=0.8):
    """x'' + 2ζx' + x = cos ωt with a rigid stop at x = d (f = d − x ≥ 0)."""
    return hybrid.MechanicalSystem(
        np.eye(1), lambda t, q, v: np.array([np.cos(_OMEGA_F * t) - q[0] - 2 * _ZETA * v[0]]),
        [hybrid.Constraint(lambda t, q: d - q[0], lambda t, q: -np.ones(1), law=Newton(e),
                           name="stop")], period=2 * np.pi / _OMEGA_F)


def _free_response(t):
    """The non-impacting periodic response X cos(ωt − φ) and its velocity (closed form)."""
    re, im = 1.0 - _OMEGA_F**2, 2 * _ZETA * _OMEGA_F
    amplitude, phase = 1.0 / np.hypot(re, im), np.arctan2(im, re)
    return (amplitude * np.cos(_OMEGA_F * t - phase),
            -amplitude * _OMEGA_F * np.sin(_OMEGA_F * t - phase), amplitude)


def test_exact_grazing_stays_on_the_free_response():
    """At d = X (the stop exactly at the amplitude of the free response), started on that
    response, the motion touches the stop once a period with ḟ = 0 up to round-off: each
    touch is a GRAZING record (no impulse) and the motion stays on the closed-form response
    to 1e-7 over 40 periods (before, a round-off impact with v₋ ≈ 4e-6 and a velocity jump
    0.12 threw it 6e-2 off)."""
    x0, v0, amplitude = _free_response(0.0)
    period = 2 * np.pi / _OMEGA_F
    traj = simulate(_oscillator_with_stop(amplitude), [x0], [v0], (0.0, 40 * period))
    assert traj.status is Status.COMPLETED
    assert {imp.kind for imp in traj.impacts} <= {ImpactKind.GRAZING}
    jumps = [abs(imp.v_plus[0] - imp.v_minus[0]) for imp in traj.impacts]
    assert max(jumps, default=0.0) <= 1e-6
    t = np.linspace(0.0, 40 * period, 2001)
    q, v = traj(t)
    x, xdot, _ = _free_response(t)
    assert np.max(np.abs(q[:, 0] - x)) <= 1e-7 and np.max(np.abs(v[:, 0] - xdot)) <= 1e-7


def test_a_landing_is_not_a_graze():
    """A slow landing that gravity presses on (f̈ < 0) stays an impact, however slow: the ball
    dropped from 1e-12 m lands at 4.4e-6 m/s and bounces with e v."""
    traj = simulate(bb.fixed_floor(0.5), [1e-12], [0.0], (0.0, 1e-5), max_impacts=1)
    assert traj.impacts[0].kind is ImpactKind.IMPACT
    assert traj.impacts[0].v_plus[0] == pytest.approx(-0.5 * traj.impacts[0].v_minus[0],
                                                      rel=1e-12)


# ------------------------------------------------------------------ dense=False
def _dense_pair(name):
    """The same run with dense=True and dense=False (impacts, contacts, a stop at the end)."""
    from systems import rigid_body as rb

    runs = {
        "table-period-5": lambda d: simulate(bb.vibrating_table(0.5, 3.2), [0.05], [3.0],
                                             (0.0, 1e4), max_impacts=300, dense=d),
        "table-chattering": lambda d: simulate(bb.vibrating_table(0.5, 6.0), [0.05], [2.0],
                                               (0.0, 1e4), max_impacts=300, dense=d),
        "table-RK45-to-end": lambda d: simulate(bb.vibrating_table(0.8, 1.2), [0.05], [4.905],
                                                (0.0, 30.0), method="RK45", dense=d),
        "double-pendulum": lambda d: simulate(pendulum.pendulum_wall(0.9), [0.3, 0.2],
                                              [-1.0, 0.5], (0.0, 10.0), max_impacts=50,
                                              dense=d),
        "rod-on-floor": lambda d: simulate(rb.rod(1.0, 1.0, 0.7), [0.0, 0.8, 0.3],
                                           [0.0, 0.0, 0.0], (0.0, 3.0), dense=d),
    }
    return runs[name](True), runs[name](False)


_DENSE_CASES = ["table-period-5", "table-chattering", "table-RK45-to-end", "double-pendulum",
                "rod-on-floor"]


@pytest.mark.parametrize("name", _DENSE_CASES)
def test_dense_false_gives_the_same_impacts(name):
    full, sparse = _dense_pair(name)
    assert [(i.t, i.constraint, i.kind) for i in sparse.impacts] == [
        (i.t, i.constraint, i.kind) for i in full.impacts]
    np.testing.assert_array_equal([i.v_plus for i in sparse.impacts],
                                  [i.v_plus for i in full.impacts])


@pytest.mark.parametrize("name", _DENSE_CASES)
def test_dense_false_gives_the_same_contacts_and_ending(name):
    full, sparse = _dense_pair(name)
    assert (sparse.contacts, sparse.status, sparse.message) == (
        full.contacts, full.status, full.message)


@pytest.mark.parametrize("name", _DENSE_CASES)
def test_dense_false_keeps_the_transition_records_only(name):
    """Its records are those of the dense run at the start, the impacts and the end."""
    full, sparse = _dense_pair(name)
    rows = {(t, *q, *v) for t, q, v in zip(full.t, full.q, full.v)}
    assert all((t, *q, *v) in rows for t, q, v in zip(sparse.t, sparse.q, sparse.v))
    expected = {full.t[0], full.t[-1]} | {i.t for i in full.impacts}
    # a Zeno entry starts at the accumulation time, after the last impact it completes
    expected |= {c.t_start for c in full.contacts if c.entered_by is not ContactStart.ZENO}
    expected |= {c.t_end for c in full.contacts}
    expected |= {t for c in full.contacts for iv in c.slip for t in (iv.t_start, iv.t_end)}
    assert set(sparse.t) == expected


def test_dense_false_trajectory_cannot_be_evaluated():
    _, sparse = _dense_pair("table-period-5")
    with pytest.raises(ValueError, match=r"simulated with dense=False.*traj\(t\)"):
        sparse(sparse.t[1])


def test_dense_false_trajectory_has_no_contact_forces():
    _, sparse = _dense_pair("table-chattering")
    with pytest.raises(ValueError, match="simulated with dense=False.*contact_force"):
        sparse.contact_force(sparse.t[1])
