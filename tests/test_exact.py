"""simulate with a closed-form flow (hybrid._exact): exact flights against closed forms, against
the engine stepping the same flow, and its hand-over to the engine."""

import numpy as np
import pytest

import hybrid
from hybrid import ImpactKind, ParabolicFlow, Status
from hybrid._engine._run import Run
from systems.bouncing_ball import (
    exact_table_impacts,
    fixed_floor,
    flight_errors,
    vibrating_table,
)
from systems.rigid_body import rod

G, OMEGA = 9.81, 2 * np.pi
STOP = hybrid.EngineOptions(contact=hybrid.ContactHandling.STOP)


def _engine(system, q0, v0, t_span, max_impacts=None, flow=None, options=None):
    """The same run through the engine's stepping loop (what simulate did before the exact
    path), from a validated start."""
    q, v = system.validate_state(t_span[0], q0, v0)
    return Run(system, flow or ParabolicFlow(), options or hybrid.EngineOptions(),
               max_impacts).run(*t_span, q, v)


@pytest.fixture(scope="module")
def period5():
    """The period-5 window (r = 0.5, Γ = 3.2): 1500 impacts of a chaotic transient and orbit."""
    return hybrid.simulate(vibrating_table(0.5, 3.2), [0.05], [3.0], (0.0, 1e4),
                           max_impacts=1500, flow=ParabolicFlow())


def test_every_flight_is_the_exact_parabola_to_1e11(period5):
    """From each recorded post-impact state the next impact is that of the exact flight
    (exact_table_impacts, root finding on the parabola from the table position) to 1e-11 in
    t, and v⁻, v⁺ to 1e-11 of the speed scale |v| + aω; flights leaving the table slower than
    1e-2 are left out (their end is conditioned by the gap's round-off over ḟ₊, for any
    method). The gap is evaluated to ~ε ωt a at t ~ 10³ (the phase of sin ωt), which moves an
    impact time by that over the landing speed and the velocities by Γg times more: 1e-11 is
    10× that in t."""
    worst_t, worst_v, checked = flight_errors(period5, 0.5, 3.2)
    assert checked >= 1400 and worst_t <= 1e-11 and worst_v <= 1e-11


def test_no_flight_ends_early_or_late(period5):
    """None missed, none spurious: each recorded flight ends at the exact next impact to 1e-9
    (the flight check of bench_engine, over all flights)."""
    a = 3.2 * G / OMEGA**2
    imps = period5.impacts
    for prev, nxt in zip(imps, imps[1:]):
        te, _, _ = exact_table_impacts(0.5, 3.2, prev.t, a * np.sin(OMEGA * prev.t),
                                       prev.v_plus[0], 1)
        assert te.size and abs(te[0] - nxt.t) <= 1e-9


def test_the_run_stops_after_max_impacts(period5):
    assert period5.status is Status.MAX_IMPACTS and len(period5.impacts) == 1500
    assert period5.message == "stopped after max_impacts=1500 impacts."


def test_dense_output_is_the_exact_parabola_between_impacts(period5):
    """traj(t) at times inside flights: z + w τ − g τ²/2 from the previous impact, to 1e-12."""
    imps = period5.impacts[:200]
    rng = np.random.default_rng(3)
    for prev, nxt in zip(imps, imps[1:]):
        tau = rng.uniform(0.0, nxt.t - prev.t)
        q, v = period5(prev.t + tau)
        assert abs(q[0] - (prev.q[0] + prev.v_plus[0] * tau - 0.5 * G * tau**2)) <= 1e-12
        assert abs(v[0] - (prev.v_plus[0] - G * tau)) <= 1e-12


def test_the_record_holds_both_sides_of_each_impact(period5):
    k = 10
    assert period5.t.shape == (2 * 1500 + 1,)
    imp = period5.impacts[k]
    assert period5.t[2 * k + 1] == period5.t[2 * k + 2] == imp.t
    assert period5.v[2 * k + 1, 0] == imp.v_minus[0] and period5.v[2 * k + 2, 0] == imp.v_plus[0]


def test_impulse_is_the_velocity_jump_in_the_metric(period5):
    """A Newton impact on the table: impulse = A(v⁺ − v⁻) and P_n = ∇f·Δv/|N|² (A = 1)."""
    for imp in period5.impacts[:50]:
        dv = imp.v_plus - imp.v_minus
        assert imp.kind is ImpactKind.IMPACT and np.allclose(imp.impulse, dv, rtol=1e-15)
        assert imp.impulse_normal == pytest.approx(dv[0], rel=1e-15)


def test_same_impacts_as_the_engine_stepping_the_same_flow():
    """On the stable period-1 orbit (r = 0.8, Γ = 1.2) the engine stepping ParabolicFlow (the
    earlier path) and the exact path give the same 300 impacts to 1e-10."""
    system = vibrating_table(0.8, 1.2)
    fast = hybrid.simulate(system, [0.05], [4.905], (0.0, 1e3), max_impacts=300,
                           flow=ParabolicFlow())
    ref = _engine(system, [0.05], [4.905], (0.0, 1e3), 300)
    assert len(fast.impacts) == len(ref.impacts) == 300
    assert np.max(np.abs(fast.impact_times - ref.impact_times)) <= 1e-10
    assert max(abs(a.v_plus[0] - b.v_plus[0]) for a, b in zip(fast.impacts, ref.impacts)) <= 1e-9


def test_same_impacts_as_the_numeric_engine():
    """DOP853 at rtol 1e-12 from the same start: the first 30 impacts of the period-5 window to
    1e-7 (the numeric flight errors are amplified by the chaotic map)."""
    system = vibrating_table(0.5, 3.2)
    fast = hybrid.simulate(system, [0.05], [3.0], (0.0, 100.0), max_impacts=30,
                           flow=ParabolicFlow())
    num = hybrid.simulate(system, [0.05], [3.0], (0.0, 100.0), max_impacts=30, rtol=1e-12,
                          atol=1e-14)
    assert np.max(np.abs(fast.impact_times - num.impact_times)) <= 1e-7


def test_memory_grows_with_the_impacts_not_with_t_span():
    """10⁴ impacts over t_span = (0, 1e5) (the acceptance run): one stored point per side of
    each impact and one exact piece of dense output per flight, whatever the span."""
    traj = hybrid.simulate(vibrating_table(0.8, 1.2), [0.05], [4.905], (0.0, 1e5),
                           max_impacts=10_000, flow=ParabolicFlow())
    assert len(traj.impacts) == 10_000
    assert traj.t.size == 2 * 10_000 + 1 and len(traj._dense) == 10_000


def test_a_run_that_reaches_the_end_of_t_span_completes_on_the_parabola():
    traj = hybrid.simulate(fixed_floor(0.9), [1.0], [0.0], (0.0, 0.3),
                           flow=ParabolicFlow(max_step=0.05))
    assert traj.status is Status.COMPLETED and not traj.impacts
    assert traj.t[-1] == 0.3 and abs(traj.q[-1, 0] - (1.0 - 0.5 * G * 0.09)) <= 1e-15


def test_floor_impacts_are_the_closed_form():
    """A ball dropped from 1 m on a fixed floor (r = 0.9): t_k = t₁ (1 + 2 Σ r^j)."""
    traj = hybrid.simulate(fixed_floor(0.9), [1.0], [0.0], (0.0, 5.0), max_impacts=8,
                           flow=ParabolicFlow(max_step=0.05))
    t1 = np.sqrt(2.0 / G)
    ref = t1 * (1 + 2 * np.cumsum(np.r_[0.0, 0.9 ** np.arange(1, 8)]))
    assert np.max(np.abs(traj.impact_times - ref)) <= 1e-13


def test_a_double_crossing_between_two_samples_is_found():
    """No force, a particle at height −0.001 over the dome f = z + 10 x² ≥ 0 (gap 0.899),
    moving at 0.5 m/s in x from x = −0.3: g(τ) = 2.5 τ² − 3 τ + 0.899 dips below zero
    between its roots 0.6 ∓ 0.02, both inside one sample interval (h = 1), where g > 0 at
    both ends: the dip test finds the impact at the first root of the quadratic."""
    dome = hybrid.Constraint(gap=lambda t, q: q[1] + 10 * q[0] ** 2,
                             gradient=lambda t, q: np.array([20 * q[0], np.ones_like(q[0])]),
                             vectorized=True)
    system = hybrid.MechanicalSystem(np.eye(2), lambda t, q, v: np.zeros(2), [dome])
    traj = hybrid.simulate(system, [-0.3, -0.001], [0.5, 0.0], (0.0, 3.0), max_impacts=1,
                           flow=ParabolicFlow(max_step=1.0))
    first = (3 - np.sqrt(9 - 10 * 0.899)) / 5
    assert len(traj.impacts) == 1 and abs(traj.impacts[0].t - first) <= 1e-14


def test_chattering_is_handed_to_the_engine_and_enters_contact():
    """r = 0.5, Γ = 1.02 (a sticking phase every period): the exact path hands each chattering
    sequence to the engine, which completes it, sticks and lifts off at arcsin(1/Γ)."""
    traj = hybrid.simulate(vibrating_table(0.5, 1.02), [0.3], [0.0], (0.0, 6.0),
                           flow=ParabolicFlow())
    ref = _engine(vibrating_table(0.5, 1.02), [0.3], [0.0], (0.0, 6.0))
    lift = np.arcsin(1 / 1.02) / OMEGA
    assert len(traj.contacts) >= 4 and len(traj.contacts) == len(ref.contacts)
    for c in traj.contacts[:-1]:
        assert c.ended_by is hybrid.ContactEnd.LIFT_OFF
        assert abs((c.t_end - lift) % 1.0) <= 1e-9 or abs((c.t_end - lift) % 1.0 - 1) <= 1e-9


def test_chattering_with_contact_stop_ends_zeno_as_the_engine():
    system = fixed_floor(0.5)
    traj = hybrid.simulate(system, [1.0], [0.0], (0.0, 10.0), flow=ParabolicFlow(max_step=0.05),
                           options=STOP)
    ref = _engine(system, [1.0], [0.0], (0.0, 10.0), flow=ParabolicFlow(max_step=0.05),
                  options=STOP)
    assert traj.status is ref.status is Status.ZENO
    assert len(traj.impacts) == len(ref.impacts)
    assert np.max(np.abs(traj.impact_times - ref.impact_times)) <= 1e-12


def test_a_start_on_the_surface_is_the_engines():
    """Resting on the table at t = 0 (Γ = 0.5 < 1): the engine's contact from the start."""
    system = vibrating_table(0.5, 0.5)
    traj = hybrid.simulate(system, [0.0], [0.5 * G / OMEGA], (0.0, 2.0), flow=ParabolicFlow())
    assert len(traj.contacts) == 1 and traj.contacts[0].entered_by is hybrid.ContactStart.DIRECT
    assert traj.status is Status.COMPLETED


def test_simultaneous_impacts_are_the_engines():
    """A rod falling flat hits the floor with both ends at once: SIMULTANEOUS records and the
    flights after them as the engine's."""
    system = rod(1.0, 1.0, 0.5)
    flow = ParabolicFlow(max_step=0.02)
    fast = hybrid.simulate(system, [0.0, 0.5, 0.0], [0.0, 0.0, 0.0], (0.0, 2.0), max_impacts=12,
                           flow=flow, options=STOP)
    ref = _engine(system, [0.0, 0.5, 0.0], [0.0, 0.0, 0.0], (0.0, 2.0), 12, flow, STOP)
    assert [i.kind for i in fast.impacts] == [i.kind for i in ref.impacts]
    assert [imp.kind for imp in fast.impacts[:3]] == [ImpactKind.SIMULTANEOUS] * 3
    assert np.max(np.abs(fast.impact_times - ref.impact_times)) <= 1e-12


def test_a_force_that_changes_fails_with_the_record_so_far():
    table = vibrating_table(0.5, 1.0)
    system = hybrid.MechanicalSystem(np.eye(1), lambda t, q, v: np.array([-G - 0.1 * t]),
                                     table.constraints, period=1.0)
    with pytest.raises(hybrid.SimulationError,
                       match="ParabolicFlow needs a constant acceleration") as err:
        hybrid.simulate(system, [0.5], [0.0], (0.0, 5.0), flow=ParabolicFlow())
    assert err.value.trajectory.status is Status.FAILED and err.value.trajectory.t[0] == 0.0


def test_a_gap_that_turns_nan_mid_run_fails_with_the_record_so_far():
    def gap(t, q):
        return q[0] - (np.nan if np.any(np.asarray(t) > 3.0) else 0.0) * np.ones_like(t)

    floor = hybrid.Constraint(gap=gap, gradient=lambda t, q: np.ones_like(q), vectorized=True)
    system = hybrid.MechanicalSystem(np.eye(1), lambda t, q, v: np.array([-G]), [floor])
    with pytest.raises(hybrid.SimulationError, match="must return finite values") as err:
        hybrid.simulate(system, [1.0], [0.0], (0.0, 5.0), flow=ParabolicFlow(max_step=0.05))
    traj = err.value.trajectory
    assert traj.status is Status.FAILED and len(traj.impacts) >= 1 and traj.t[-1] < 3.0
    assert traj.impacts[0].t == pytest.approx(np.sqrt(2 / G), abs=1e-14)


def test_without_dense_output_the_impacts_are_the_same():
    """dense=False: the same impacts and status, the record holds the start, both sides of
    each impact and the end, and traj(t) says why it cannot be evaluated."""
    system = vibrating_table(0.5, 3.2)
    kw = dict(max_impacts=200, flow=ParabolicFlow())
    full = hybrid.simulate(system, [0.05], [3.0], (0.0, 1e3), **kw)
    lean = hybrid.simulate(system, [0.05], [3.0], (0.0, 1e3), dense=False, **kw)
    assert np.array_equal(full.impact_times, lean.impact_times) and not lean.has_dense
    assert lean.status is full.status and lean.t.size == 2 * 200 + 1
    with pytest.raises(ValueError, match="simulated with dense=False"):
        lean(1.0)


def test_engine_legs_hand_back_after_each_contact(engine_legs):
    """r = 0.5, Γ = 1.02: each chattering sequence, sticking phase and lift-off is one engine
    leg, which hands back at the first plain impact after the lift-off: as many legs as
    contacts, each holding one contact, and exact flights in between."""
    legs = engine_legs
    traj = hybrid.simulate(vibrating_table(0.5, 1.02), [0.3], [0.0], (0.0, 6.0),
                           flow=ParabolicFlow())
    assert len(legs) == len(traj.contacts) >= 4
    assert all(len(leg.contacts) == 1 for leg in legs)
    exact_flights = len(traj.impacts) - sum(len(leg.impacts) for leg in legs)
    assert exact_flights >= 2 * len(legs)


# -- the crossing detector, on gaps with closed-form extrema and roots -----------------------

def _samples(g, dg, taus):
    """Samples (G, D) of a gap g(τ) with rate dg(τ) at the times `taus`."""
    return g(taus), dg(taus), taus


def test_interval_events_find_the_dip_of_a_quadratic_between_samples():
    """g = 2.5 τ² − 3 τ + 0.899 sampled at τ = 0, 1, 2 (the dome of the test above): the first
    interval holds two roots and no sign change; its Hermite interpolant is g itself, whose
    minimum is at τ = 0.6 (in u = τ on a unit interval). The others have no dip, the last
    (g ≥ 2.9 > 2.5/2, above any cubic with these slopes) is not even a candidate: u is NaN
    there; the end slopes are ġ Δ."""
    G, D, taus = _samples(lambda t: 2.5 * t**2 - 3 * t + 0.899, lambda t: 5 * t - 3,
                          np.array([0.0, 1.0, 2.0, 3.0]))
    ev = hybrid._exact.interval_events(G, D, taus)
    assert ev.cross.tolist() == [False] * 3 and ev.dip.tolist() == [True, False, False]
    assert ev.u[0] == pytest.approx(0.6, rel=1e-14) and np.isnan(ev.u[2])
    assert ev.a1.tolist() == [-3.0, 2.0, 7.0] and ev.b1.tolist() == [2.0, 7.0, 12.0]


def test_interval_events_locate_the_minimum_of_a_cubic_gap():
    """A cubic gap g = 1 − 3τ + 3.6τ² − τ³ on [0, 1] (positive ends, an interior minimum
    below half of them): its Hermite interpolant is g, whose minimum is the root of
    g′ = −3 + 7.2τ − 3τ² = 0 below 1, τ = (7.2 − √(7.2² − 36))/6; a batch of two members
    (the leading axis of simulate_ensemble) gives it twice."""
    taus = np.tile([0.0, 1.0], (2, 1))
    G = 1 - 3 * taus + 3.6 * taus**2 - taus**3
    D = -3 + 7.2 * taus - 3 * taus**2
    ev = hybrid._exact.interval_events(G, D, taus)
    u = (7.2 - np.sqrt(7.2**2 - 36)) / 6
    assert ev.dip.tolist() == [[True], [True]]
    assert np.allclose(ev.u, u, rtol=1e-14, atol=0)


def test_hermite_root_of_a_triple_root_stays_at_it():
    """P(u) = (1 − 2u)³ (g_l = 1, g_r = −1, slopes −6): the secant point 1/2 is the triple
    root, where Newton's step is 0/0; the root stays 1/2."""
    assert hybrid._exact.hermite_root(np.array([1.0]), np.array([-1.0]), np.array([-6.0]),
                                      np.array([-6.0])).tolist() == [0.5]


def test_hermite_root_of_a_quadratic_is_its_root():
    """g(u) = 1 − 3u + u² on [0, 1]: the interpolant is g; three Newton steps from the
    secant point 1/3 (0.049 from the root (3 − √5)/2, an error squared at each step times
    |g″/2g′| ≈ 0.45) reach it to 2e-10: the start of the secant search on the true gap."""
    u = hybrid._exact.hermite_root(np.array([1.0]), np.array([-1.0]), np.array([-3.0]),
                                   np.array([-1.0]))
    assert abs(u[0] - (3 - np.sqrt(5)) / 2) <= 1e-9


def test_speed_scale_is_the_closed_form():
    """A = diag(4, 1), ∇f = (1, 1): |N|² = ∇f·A⁻¹∇f = 5/4; v_rel = (1, 0), w = (0, 2) have
    A-norms 2 and 2; ∇f·q̈ = −3 over T = 0.5: √(5/4)(2 + 2) + 1.5."""
    from hybrid._metric import ContactFrame

    A = np.diag([4.0, 1.0])
    frame = ContactFrame.from_cholesky(A, np.linalg.cholesky(A), np.array([1.0, 1.0]), None)
    got = hybrid._exact.speed_scale(frame, np.array([1.0, 0.0]), np.array([0.0, 2.0]), -3.0, 0.5)
    assert got == pytest.approx(np.sqrt(1.25) * 4 + 1.5, rel=1e-15)


# -- which flights are exact, which the engine's ---------------------------------------------

@pytest.fixture
def engine_legs(monkeypatch):
    """The engine legs of the runs in a test (their trajectories)."""
    import hybrid._exact as exact

    legs = []
    run = exact._EngineLeg.run

    def counted(self, *args):
        out = run(self, *args)
        legs.append(out)
        return out

    monkeypatch.setattr(exact._EngineLeg, "run", counted)
    return legs


def test_plain_flights_are_never_the_engines(engine_legs):
    """The stable period-1 orbit (r = 0.8, Γ = 1.2): every flight is a plain flight to a
    clean impact, none goes to the engine."""
    traj = hybrid.simulate(vibrating_table(0.8, 1.2), [0.05], [4.905], (0.0, 1e3),
                           max_impacts=100, flow=ParabolicFlow())
    assert len(traj.impacts) == 100 and engine_legs == []


@pytest.mark.parametrize(("speed", "legs"), [(0.015, 0), (0.005, 1)])
def test_the_graze_speed_is_1e3_of_the_speed_scale(engine_legs, speed, legs):
    """A ball landing on a fixed floor at `speed`: a graze (the engine's) below 10⁻³ of the
    speed scale |v| + g T with T = 1 for an unforced system (9.8e-3 here), an exact impact
    above it, at the closed-form time √(2z₀/g) in both cases."""
    z0 = speed**2 / (2 * G)
    traj = hybrid.simulate(fixed_floor(0.9), [z0], [0.0], (0.0, 1.0), max_impacts=1,
                           flow=ParabolicFlow(max_step=0.05))
    assert len(engine_legs) == legs
    assert traj.impacts[0].t == pytest.approx(np.sqrt(2 * z0 / G), rel=1e-12)


def test_a_landing_early_in_a_later_window_is_exact(engine_legs):
    """Elastic bounces of period 2t₁ = 48.5 h: each flight from the floor lands in the first
    interval of the second window of samples (48 h, 49 h); exact flights find every impact
    at t₁(1 + 2k), none goes to the engine."""
    t1 = np.sqrt(2.0 / G)
    traj = hybrid.simulate(fixed_floor(1.0), [1.0], [0.0], (0.0, 10.0), max_impacts=6,
                           flow=ParabolicFlow(max_step=2 * t1 / 48.5))
    assert np.max(np.abs(traj.impact_times - t1 * (1 + 2 * np.arange(6)))) <= 1e-13
    assert engine_legs == []


def test_a_start_just_above_the_surface_is_an_exact_flight(engine_legs):
    """1e-8 above a fixed floor (far above the gap's round-off), going up at 1 m/s: an exact
    flight to the landing at (1 + √(1 + 2g·1e-8))/g."""
    traj = hybrid.simulate(fixed_floor(0.9), [1e-8], [1.0], (0.0, 1.0), max_impacts=1,
                           flow=ParabolicFlow(max_step=0.05))
    assert traj.impacts[0].t == pytest.approx((1 + np.sqrt(1 + 2 * G * 1e-8)) / G, rel=1e-14)
    assert engine_legs == []


def test_a_dip_whose_interpolant_misses_the_surface_is_found():
    """No force, a particle at height −0.01 moving at 1 m/s in x over the bump
    f = z + 2x⁴ + x² from x = −2.15 (h = 1): g(τ) dips below zero between the samples τ = 2
    and 3 only, and its Hermite interpolant has its minimum (τ ≈ 2.30) where g > 0; the
    search for the true minimum finds the impact at the first root of 2y² + y − 0.01 = 0,
    y = x²."""
    bump = hybrid.Constraint(gap=lambda t, q: q[1] + 2 * q[0] ** 4 + q[0] ** 2,
                             gradient=lambda t, q: np.array([8 * q[0] ** 3 + 2 * q[0],
                                                             np.ones_like(q[0])]),
                             vectorized=True)
    system = hybrid.MechanicalSystem(np.eye(2), lambda t, q, v: np.zeros(2), [bump])
    traj = hybrid.simulate(system, [-2.15, -0.01], [1.0, 0.0], (0.0, 5.0), max_impacts=1,
                           flow=ParabolicFlow(max_step=1.0))
    first = 2.15 - np.sqrt((np.sqrt(1.08) - 1) / 4)
    assert len(traj.impacts) == 1 and abs(traj.impacts[0].t - first) <= 1e-13


def test_an_acceleration_constant_to_round_off_is_a_parabola():
    """A⁻¹F = −g(1 + 10⁻¹⁴ sin t) is constant to round-off (ParabolicFlow's condition holds):
    the floor impacts of a ball dropped from 1 m (r = 0.9), t_k = t₁(1 + 2 Σ r^j), to 1e-12."""
    system = hybrid.MechanicalSystem(np.eye(1), lambda t, q, v: np.array([-G * (1 + 1e-14
                                                                               * np.sin(t))]),
                                     fixed_floor(0.9).constraints)
    traj = hybrid.simulate(system, [1.0], [0.0], (0.0, 5.0), max_impacts=4,
                           flow=ParabolicFlow(max_step=0.05))
    t1 = np.sqrt(2.0 / G)
    ref = t1 * (1 + 2 * np.cumsum(np.r_[0.0, 0.9 ** np.arange(1, 4)]))
    assert traj.status is Status.MAX_IMPACTS and np.max(np.abs(traj.impact_times - ref)) <= 1e-12


def test_a_plastic_impact_rests_on_the_surface_as_in_the_engine():
    """r = 0 on a fixed floor: the impact leaves the ball resting (the engine's), a contact
    from the landing at √(2/g) to the end of the run, as the engine stepping the same flow."""
    system = fixed_floor(0.0)
    traj = hybrid.simulate(system, [1.0], [0.0], (0.0, 1.0), flow=ParabolicFlow(max_step=0.05))
    ref = _engine(system, [1.0], [0.0], (0.0, 1.0), flow=ParabolicFlow(max_step=0.05))
    assert [(c.entered_by, c.ended_by) for c in traj.contacts] == [
        (c.entered_by, c.ended_by) for c in ref.contacts] and len(traj.contacts) == 1
    assert traj.contacts[0].t_start == pytest.approx(np.sqrt(2 / G), rel=1e-13)


def test_the_impact_regime_is_the_laws():
    """A rod with Coulomb friction at its ends (μ = 0.3, e = 0.5) falling tilted and sliding:
    each recorded impact has the tangential regime of the law, as the engine stepping the
    same flow records."""
    system = rod(1.0, 1.0, law=hybrid.CoulombImpact(0.3, 0.5))
    q0, v0 = [0.0, 1.0, 0.4], [2.0, 0.0, 0.0]
    flow = ParabolicFlow(max_step=0.02)
    fast = hybrid.simulate(system, q0, v0, (0.0, 2.0), max_impacts=2, flow=flow, options=STOP)
    ref = _engine(system, q0, v0, (0.0, 2.0), 2, flow, STOP)
    assert [i.regime for i in fast.impacts] == [i.regime for i in ref.impacts]
    assert fast.impacts[0].regime is not None


def test_contact_forces_are_zero_in_flight_for_every_constraint():
    """A run without contact records the contact force of each of its constraints: λ = 0."""
    system = rod(1.0, 1.0, 0.5)
    traj = hybrid.simulate(system, [0.0, 1.0, 0.4], [0.0, 0.0, 0.0], (0.0, 0.3),
                           flow=ParabolicFlow(max_step=0.02))
    assert traj.contact_force(0.1).tolist() == [0.0, 0.0]



@pytest.mark.parametrize(("delay", "kind"), [(1.0e-10, ImpactKind.SIMULTANEOUS),
                                             (1.01e-10, ImpactKind.IMPACT)])
def test_crossings_within_the_simultaneity_window_are_simultaneous(delay, kind):
    """A point dropped from 1 m at t = 100 moving at 1 m/s towards a wall it reaches `delay`
    after it lands on the floor (t ≈ 100.45): simultaneous (the engine's) within
    simultaneity_rtol · |t| = 1.0045e-10 of each other, a single floor impact beyond."""
    t1 = np.sqrt(2.0 / G)
    wall = hybrid.Constraint(gap=lambda t, q: t1 + delay - q[0],
                             gradient=lambda t, q: np.array([-1.0, 0.0]))
    floor = hybrid.Constraint(gap=lambda t, q: q[1], gradient=lambda t, q: np.array([0.0, 1.0]))
    system = hybrid.MechanicalSystem(np.eye(2), lambda t, q, v: np.array([0.0, -G]),
                                     [wall, floor])
    traj = hybrid.simulate(system, [0.0, 1.0], [1.0, 0.0], (100.0, 101.0), max_impacts=1,
                           flow=ParabolicFlow(max_step=0.05))
    assert traj.impacts[0].kind is kind

# -- interrupts ------------------------------------------------------------------------------

def _interrupting(after):
    """Gravity on a ball that interrupts (KeyboardInterrupt) the run after t = `after`."""
    def force(t, q, v):
        if t > after:
            raise KeyboardInterrupt
        return np.array([-G])

    return hybrid.MechanicalSystem(np.eye(1), force, fixed_floor(0.5).constraints)


def test_an_interrupt_in_a_flight_is_reported_as_by_the_engine():
    """Interrupted after the first impact: FAILED, with the engine's own message."""
    with pytest.raises(KeyboardInterrupt) as ref:
        _engine(_interrupting(0.5), [1.0], [0.0], (0.0, 5.0), flow=ParabolicFlow(max_step=0.05))
    with pytest.raises(KeyboardInterrupt) as err:
        hybrid.simulate(_interrupting(0.5), [1.0], [0.0], (0.0, 5.0),
                        flow=ParabolicFlow(max_step=0.05))
    got, want = err.value.trajectory, ref.value.trajectory
    assert (got.status, got.message) == (want.status, want.message) == (
        Status.FAILED, "interrupted (KeyboardInterrupt)")


def test_an_interrupt_in_an_engine_leg_keeps_the_legs_record():
    """r = 0.5 from 1 m: the bounces accumulate at t∞ = 3 t₁ and the ball rests (an engine
    leg); interrupted at t = 2 in that contact, the record reaches past t∞."""
    with pytest.raises(KeyboardInterrupt) as err:
        hybrid.simulate(_interrupting(2.0), [1.0], [0.0], (0.0, 5.0),
                        flow=ParabolicFlow(max_step=0.05))
    assert err.value.trajectory.t[-1] > 3 * np.sqrt(2 / G)


# -- the compiled kernel (the `fast` extra) as seen from the exact run -----------------------

@pytest.fixture
def kernel_calls(monkeypatch):
    """The number of impacts each call of the compiled kernel made (needs numba)."""
    pytest.importorskip("numba")
    from hybrid import _compiled

    calls = []
    run = _compiled.plain_flights

    def counted(*args):
        calls.append(run(*args))
        return calls[-1]

    monkeypatch.setattr(_compiled, "plain_flights", counted)
    return calls


def test_compiled_impacts_are_recorded_as_impacts_in_python(kernel_calls, monkeypatch):
    """The period-1 orbit with the kernel compiled at the first impact: its records are those
    of the Python flights (ParabolicFlow(compiled=False)): kind, constraint, name, regime."""
    import hybrid._exact as exact

    monkeypatch.setattr(exact, "COMPILE_AFTER", 0)
    args = (vibrating_table(0.8, 1.2), [0.05], [4.905], (0.0, 1e3))
    fast = hybrid.simulate(*args, max_impacts=50, flow=ParabolicFlow())
    slow = hybrid.simulate(*args, max_impacts=50, flow=ParabolicFlow(compiled=False))
    assert sum(kernel_calls) >= 45
    assert [(i.kind, i.constraint, i.name, i.regime) for i in fast.impacts] == [
        (i.kind, i.constraint, i.name, i.regime) for i in slow.impacts]


def test_a_warm_kernel_serves_a_short_run_at_once(kernel_calls, monkeypatch):
    """Once the kernel is compiled for a constraint's callables (a first run compiling at
    once), a run of 50 impacts, far fewer than COMPILE_AFTER, uses it from its first impact."""
    import hybrid._exact as exact

    args = (vibrating_table(0.8, 1.2), [0.05], [4.905], (0.0, 1e3))
    with monkeypatch.context() as m:
        m.setattr(exact, "COMPILE_AFTER", 0)
        hybrid.simulate(*args, max_impacts=5, flow=ParabolicFlow())
    kernel_calls.clear()
    hybrid.simulate(*args, max_impacts=50, flow=ParabolicFlow())
    assert sum(kernel_calls) >= 45


def test_compiled_dense_output_is_the_exact_parabola(kernel_calls, monkeypatch):
    """The kernel compiled at the first impact: traj(t) inside its flights is
    z + w τ − g τ²/2 from the previous impact, to 1e-12."""
    import hybrid._exact as exact

    monkeypatch.setattr(exact, "COMPILE_AFTER", 0)
    traj = hybrid.simulate(vibrating_table(0.8, 1.2), [0.05], [4.905], (0.0, 1e3),
                           max_impacts=50, flow=ParabolicFlow())
    assert sum(kernel_calls) >= 45
    for prev, nxt in zip(traj.impacts[5:], traj.impacts[6:]):
        tau = 0.37 * (nxt.t - prev.t)
        q, _ = traj(prev.t + tau)
        assert abs(q[0] - (prev.q[0] + prev.v_plus[0] * tau - 0.5 * G * tau**2)) <= 1e-12


def _bump(quartic, quadratic):
    """f = z + k₄ x⁴ + k₂ x² ≥ 0 (vectorized), a bump the particle flies into from below."""
    return hybrid.Constraint(
        gap=lambda t, q: q[1] + quartic * q[0] ** 4 + quadratic * q[0] ** 2,
        gradient=lambda t, q: np.array([4 * quartic * q[0] ** 3 + 2 * quadratic * q[0],
                                        np.ones_like(q[0])]), vectorized=True)


@pytest.mark.parametrize("quartic, quadratic, z0", [(1.0, 0.2, -1e-3), (1.0, 0.5, -1e-3),
                                                    (20.0, 0.2, -1e-2)])
def test_a_dip_narrower_than_the_samples_is_found_at_its_closed_form_root(quartic, quadratic,
                                                                          z0):
    """No force, from x = −2.1 at 1 m/s under the bump at height z0 < 0, h = 1: the gap
    z0 + k₄x⁴ + k₂x² is negative only on a window ~0.1 h wide around x = 0 inside one sample
    interval, and the interpolant's curvature is far from the gap's there; the first root is
    where k₄x⁴ + k₂x² = −z0, x = −√y, y = (−k₂ + √(k₂² − 4k₄z0))/(2k₄), τ = 2.1 − √y."""
    system = hybrid.MechanicalSystem(np.eye(2), lambda t, q, v: np.zeros(2),
                                     [_bump(quartic, quadratic)])
    traj = hybrid.simulate(system, [-2.1, z0], [1.0, 0.0], (0.0, 5.0), max_impacts=1,
                           flow=ParabolicFlow(max_step=1.0))
    y = (-quadratic + np.sqrt(quadratic**2 - 4 * quartic * z0)) / (2 * quartic)
    assert len(traj.impacts) == 1 and abs(traj.impacts[0].t - (2.1 - np.sqrt(y))) <= 1e-12


def test_grazing_records_do_not_count_towards_max_impacts():
    """The impact oscillator on its free response with the stop at its amplitude (3 grazing
    touches), then a stop that moves in: max_impacts=3 stops after 3 impacts, as the engine
    (grazing records are not impacts)."""
    from systems.impact_oscillator import free_response, impact_oscillator

    free = free_response(0.05, 2.0)
    x0, v0, _ = free(0.0)
    base = impact_oscillator(free.amplitude, 0.8, 0.05, 2.0)
    start = 5.5 * np.pi

    def gap(t, q):
        return free.amplitude - 0.001 * max(0.0, t - start) ** 3 - q[0]

    stop = hybrid.Constraint(gap, lambda t, q: np.array([-1.0]),
                             velocity=lambda t, q: np.array([-0.003 * max(0.0, t - start) ** 2]),
                             law=hybrid.Newton(0.8), name="stop")
    system = hybrid.MechanicalSystem(base.mass, base.force, [stop], period=base.period)
    flow = hybrid.LinearFlow([[1.0]], [[0.1]], harmonics=[(2.0, [1.0], [0.0])])
    traj = hybrid.simulate(system, [x0], [v0], (0.0, 40 * np.pi), flow=flow, max_impacts=3)
    ref = _engine(system, [x0], [v0], (0.0, 40 * np.pi), 3, flow)
    kinds = [i.kind for i in traj.impacts]
    assert kinds.count(ImpactKind.IMPACT) == 3 and ImpactKind.GRAZING in kinds
    assert kinds == [i.kind for i in ref.impacts] and traj.status is Status.MAX_IMPACTS


def test_a_failed_reset_keeps_the_pre_impact_state_and_names_the_constraint():
    """A gradient that vanishes at the floor: the reset fails; the record holds the flight and
    the pre-impact state at the closed-form landing time √(2/g), and the message names the
    constraint and that time, as the engine's."""
    floor = hybrid.Constraint(lambda t, q: q[0], lambda t, q: np.array([float(q[0] > 1e-6)]),
                              law=hybrid.Newton(0.8), name="floor")
    system = hybrid.MechanicalSystem(np.eye(1), lambda t, q, v: np.array([-G]), [floor])
    with pytest.raises(hybrid.SimulationError, match=r"constraint 0 \('floor'\) at t=0\.4515"
                       ) as err:
        hybrid.simulate(system, [1.0], [0.0], (0.0, 3.0), flow=ParabolicFlow(max_step=0.05))
    traj = err.value.trajectory
    assert traj.t[-1] == pytest.approx(np.sqrt(2 / G), abs=1e-14)
    assert traj.v[-1, 0] == pytest.approx(-np.sqrt(2 * G), rel=1e-13)


def test_guide_exact_flights_example_prints_what_it_says(capsys):
    """The example of docs/guide/fast-paths.md's "Exact flights" section prints its comments."""
    import pathlib
    import re

    page = pathlib.Path(__file__).parents[1] / "docs" / "guide" / "fast-paths.md"
    text = page.read_text(encoding="utf-8")
    section = text[text.index("## Exact flights"):]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    exec(compile(code, str(page), "exec"), {})
    printed = capsys.readouterr().out.splitlines()
    claimed = [line.split("# ")[1] for line in code.splitlines() if line.startswith("print(")]
    assert printed == claimed == ["5000 MAX_IMPACTS", "32 COMPLETED"]
