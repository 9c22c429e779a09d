"""simulate with a closed-form flow (hybrid._exact): exact flights against closed forms, against
the engine stepping the same flow, and its hand-over to the engine."""

import numpy as np
import pytest

import hybrid
from hybrid import ImpactKind, ParabolicFlow, Status
from hybrid._engine._run import Run
from systems.bouncing_ball import exact_table_impacts, fixed_floor, vibrating_table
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
    a = 3.2 * G / OMEGA**2
    imps = period5.impacts
    worst_t, worst_v, checked = 0.0, 0.0, 0
    for prev, nxt in zip(imps, imps[1:]):
        w = prev.v_plus[0]
        if w - a * OMEGA * np.cos(OMEGA * prev.t) < 1e-2:
            continue
        te, wm, wp = exact_table_impacts(0.5, 3.2, prev.t, a * np.sin(OMEGA * prev.t), w, 1)
        worst_t = max(worst_t, abs(te[0] - nxt.t))
        worst_v = max(worst_v, abs(wm[0] - nxt.v_minus[0]) / (abs(wm[0]) + a * OMEGA),
                      abs(wp[0] - nxt.v_plus[0]) / (abs(wp[0]) + a * OMEGA))
        checked += 1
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


def test_engine_legs_hand_back_after_each_contact(monkeypatch):
    """r = 0.5, Γ = 1.02: each chattering sequence, sticking phase and lift-off is one engine
    leg, which hands back at the first plain impact after the lift-off: as many legs as
    contacts, each holding one contact, and exact flights in between."""
    import hybrid._exact as exact

    legs = []
    run = exact._EngineLeg.run

    def counted(self, *args):
        out = run(self, *args)
        legs.append(out)
        return out

    monkeypatch.setattr(exact._EngineLeg, "run", counted)
    traj = hybrid.simulate(vibrating_table(0.5, 1.02), [0.3], [0.0], (0.0, 6.0),
                           flow=ParabolicFlow())
    assert len(legs) == len(traj.contacts) >= 4
    assert all(len(leg.contacts) == 1 for leg in legs)
    exact_flights = len(traj.impacts) - sum(len(leg.impacts) for leg in legs)
    assert exact_flights >= 2 * len(legs)
