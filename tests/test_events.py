"""Guard scanning: the half-open trigger, re-arming, and two crossings inside one step."""

import numpy as np
import pytest
from scipy.optimize import brentq

from hybrid import (
    Constraint,
    Direction,
    Event,
    ImpactEvent,
    MechanicalSystem,
    ParabolicFlow,
    SimulationError,
    Status,
    simulate,
)
from hybrid._dense import lobatto_nodes
from hybrid._engine._guards import scan_guards
from systems import bouncing_ball as bb

G = 9.81


def _scan(height, armed, m=15):
    """Scan the constraint q ≥ 0 along q(t) = height(t) sampled on [0, 1]."""
    c = Constraint(lambda t, q: q[0], lambda t, q: np.array([1.0]))
    eps = 1e-7

    def sol(t):
        t = np.asarray(t, dtype=float)
        return np.array([height(t), (height(t + eps) - height(t - eps)) / (2 * eps)])

    nodes = lobatto_nodes(m).copy()
    Y = sol(nodes).T
    return scan_guards([c], [armed], nodes, Y, sol, 1)


def test_dip_between_two_samples_is_found():
    """q = (t − ½)² − 10⁻⁴ is positive at every sample but dips below 0 around t = ½."""
    scan = _scan(lambda t: (t - 0.5) ** 2 - 1e-4, armed=True)
    assert len(scan.crossings) == 1
    assert scan.crossings[0][0] == pytest.approx(0.49, abs=1e-12)


def test_shallow_minimum_above_zero_is_no_crossing():
    scan = _scan(lambda t: (t - 0.5) ** 2 + 1e-6, armed=True)
    assert scan.crossings == []


def test_flight_between_restart_and_first_sample_is_found():
    """Disarmed at t = 0 (just after an impact): q rises and falls back before sample 1."""
    scan = _scan(lambda t: t * (0.03 - t), armed=False)
    assert len(scan.crossings) == 1
    assert scan.crossings[0][0] == pytest.approx(0.03, abs=1e-12)


def test_round_off_below_zero_after_reset_is_not_an_impact():
    """Disarmed at f = −1e-16 and separating: no second impact, re-armed on separation."""
    scan = _scan(lambda t: -1e-16 + 0.5 * t, armed=False)
    assert scan.crossings == [] and scan.contact is None
    assert scan.armed_at[0] == pytest.approx(lobatto_nodes(15)[1])


def test_sinking_without_separating_is_persistent_contact():
    scan = _scan(lambda t: -1e-3 * t * t, armed=False)
    assert scan.contact is not None and scan.contact[1] == 0


def test_events_record_flow_crossings_not_impact_jumps():
    """Apex events of a bouncing ball (v = 0 falling) and impact counts."""
    r = 0.8
    apex = Event(lambda t, q, v: v[0], Direction.FALLING, name="apex")
    floor_hits = ImpactEvent(0, terminal=None, name="hits")
    traj = simulate(bb.fixed_floor(r), [1.0], [0.0], (0.0, 3.0), events=[apex, floor_hits])
    t_all = bb.floor_impact_times(1.0, r, 20)
    t_imp = t_all[t_all < 3.0]
    apexes = [e.t for e in traj.events if e.event == 0]
    hits = [e.t for e in traj.events if e.event == 1]
    np.testing.assert_allclose(hits, t_imp, rtol=1e-10)
    # each apex lies halfway between two impacts; the velocity jump at impact is not counted
    expected = 0.5 * (t_all[:-1] + t_all[1:])
    expected = expected[expected < 3.0]
    np.testing.assert_allclose(apexes, expected, rtol=1e-9)


def test_terminal_event_stops_the_run():
    up = Event(lambda t, q, v: q[0] - 0.5, Direction.RISING, terminal=2)
    traj = simulate(bb.fixed_floor(1.0), [1.0], [0.0], (0.0, 10.0), events=[up])
    assert traj.status is Status.EVENT
    assert len(traj.events) == 2
    assert traj.t[-1] == traj.events[-1].t
    assert traj.q[-1, 0] == pytest.approx(0.5, abs=1e-12)


def test_impact_event_stops_after_count():
    traj = simulate(bb.fixed_floor(0.9), [1.0], [0.0], (0.0, 10.0), events=[ImpactEvent(0, 3)])
    assert traj.status is Status.EVENT and len(traj.impacts) == 3
    np.testing.assert_allclose(traj.events[-1].v, traj.impacts[-1].v_plus)


@pytest.mark.parametrize("kwargs, match", [
    ({"function": 3.0}, "`function` must be callable"),
    ({"function": lambda t, q, v: 0.0, "direction": 1}, "`direction` must be a hybrid.Direction"),
    ({"function": lambda t, q, v: 0.0, "terminal": 0}, "`terminal` must be a positive int"),
])
def test_bad_event_is_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Event(**kwargs)


def test_impact_event_on_missing_constraint_is_named():
    system = MechanicalSystem(np.eye(1), lambda t, q, v: np.zeros(1), [])
    with pytest.raises(ValueError, match=r"`events\[0\].constraint` must index one of the 0"):
        simulate(system, [0.0], [0.0], (0.0, 1.0), events=[ImpactEvent(0)])


def _corrugated(A, k):
    """A particle under gravity above the fixed corrugated floor y ≥ A sin(kx)."""
    floor = Constraint(lambda t, q: q[1] - A * np.sin(k * q[0]),
                       lambda t, q: np.array([-A * k * np.cos(k * q[0]), 1.0]),
                       name="corrugated")
    return MechanicalSystem(np.eye(2), lambda t, q, v: np.array([0.0, -G]), [floor])


@pytest.mark.parametrize("flow", [None, ParabolicFlow()], ids=["DOP853", "parabolic"])
@pytest.mark.parametrize("A, k, y0, vx", [(0.05, 100, 10.0, 20.0), (0.1, 50, 2.0, 30.0),
                                          (0.2, 40, 1.0, 50.0)])
def test_unresolved_fine_relief_is_refined_not_tunnelled(flow, A, k, y0, vx):
    """The flight is a parabola, so the solver takes huge steps over hundreds of corrugations:
    the resolution check must refine them and find the first crest that is hit."""
    system = _corrugated(A, k)
    kwargs = {} if flow is None else {"flow": flow}
    traj = simulate(system, [0.0, y0], [vx, 0.0], (0.0, 5.0), max_impacts=1, **kwargs)
    # independent reference: the first sign change of y(t) − A sin(k x(t)) on a fine grid,
    # polished by Brent on the exact gap (measured: within 7 ulp, 1.6e-15)
    def h(t):
        return y0 - 0.5 * G * t**2 - A * np.sin(k * vx * t)

    t = np.linspace(0.0, 5.0, 2_000_001)
    j = np.flatnonzero(h(t) <= 0)[0]
    t_hit = brentq(h, t[j - 1], t[j], xtol=1e-16, rtol=8.9e-16)
    assert traj.impacts[0].t == pytest.approx(t_hit, abs=1e-14)


@pytest.mark.filterwarnings("ignore:invalid value encountered in sqrt")
def test_gap_turning_nan_mid_run_is_an_error_with_the_record():
    floor = Constraint(lambda t, q: np.sqrt(q[0] + 1.0) - 1.0,
                       lambda t, q: 0.5 / np.sqrt(q[:1] + 1.0), name="floor")
    system = MechanicalSystem(np.eye(1), lambda t, q, v: np.array([-G]), [floor])
    with pytest.raises(SimulationError, match=r"`gap` of constraint 'floor' must return a "
                                              r"finite value; got nan") as info:
        simulate(system, [100.0], [-100.0], (0.0, 3.0))
    assert info.value.trajectory.t[-1] > 0.0


def test_gap_returning_an_array_is_named():
    floor = Constraint(lambda t, q: q, lambda t, q: np.array([1.0]), name="floor")
    system = MechanicalSystem(np.eye(2), lambda t, q, v: np.array([0.0, -G]), [floor])
    with pytest.raises(ValueError, match=r"`gap` of constraint 'floor' must return a scalar"):
        simulate(system, [1.0, 1.0], [0.0, 0.0], (0.0, 1.0))


def _height_crossings(r, level, t_end):
    """Exact times at which a ball dropped from rest at 1 crosses `level`, rising and falling."""
    t_imp = bb.floor_impact_times(1.0, r, 40)
    w = r * G * np.sqrt(2 / G) * r ** np.arange(40)  # rebound speeds after each impact
    rising, falling = [], [np.sqrt(2 * (1 - level) / G)]
    for tk, wk in zip(t_imp, w):
        disc = wk * wk - 2 * G * level
        if disc <= 0:
            break
        rising.append(tk + (wk - np.sqrt(disc)) / G)
        falling.append(tk + (wk + np.sqrt(disc)) / G)
    return (np.array([t for t in rising if t < t_end]),
            np.array([t for t in falling if t < t_end]))


@pytest.mark.parametrize("direction", list(Direction))
def test_event_direction_selects_rising_falling_or_both_crossings(direction):
    """s = q − 0.2 along a bouncing ball: RISING counts the way up, FALLING the way down."""
    r, level, t_end = 0.9, 0.2, 4.0
    rising, falling = _height_crossings(r, level, t_end)
    expected = {Direction.RISING: rising, Direction.FALLING: falling,
                Direction.EITHER: np.sort(np.concatenate((rising, falling)))}[direction]
    ev = Event(lambda t, q, v: q[0] - level, direction)
    traj = simulate(bb.fixed_floor(r, G), [1.0], [0.0], (0.0, t_end), events=[ev])
    assert len(expected) >= 4
    np.testing.assert_allclose([e.t for e in traj.events], expected, rtol=1e-10)


def test_whole_flight_between_restart_and_first_sample_is_found():
    """Disarmed at t = 0: q = t (0.005 − t) rises and is back below 0 before the first sample
    (0.0126): only ḟ changing sign from > 0 to < 0 with a positive maximum reveals it."""
    scan = _scan(lambda t: t * (0.005 - t), armed=False)
    assert scan.contact is None
    assert len(scan.crossings) == 1
    assert scan.crossings[0][0] == pytest.approx(0.005, abs=1e-15)
    assert scan.armed_at[0] == pytest.approx(0.0025, abs=1e-9)


def test_emerging_without_having_separated_is_not_contact():
    """Disarmed below the surface but moving out (ḟ = 0.5 > 0): no contact, re-armed once
    f > 0 (at the first sample after t = 0.02)."""
    scan = _scan(lambda t: -1e-2 + 0.5 * t, armed=False)
    assert scan.contact is None and scan.crossings == []
    nodes = lobatto_nodes(15)
    assert scan.armed_at[0] == nodes[np.flatnonzero(nodes > 0.02)[0]]


def test_event_crossing_is_located_to_round_off_on_an_exact_flight():
    """On the parabola (exact dense output) the height 0.5 is crossed at t = √(2·0.5/g)."""
    ev = Event(lambda t, q, v: q[0] - 0.5, Direction.FALLING)
    traj = simulate(bb.fixed_floor(0.5), [1.0], [0.0], (0.0, 0.4), events=[ev],
                    flow=ParabolicFlow())
    assert traj.events[0].t == pytest.approx(np.sqrt(1.0 / G), abs=4e-16)


def test_time_dependent_event_in_the_first_sample_interval_is_found():
    """A clock s = t − 0.005 inside the first interval of a single parabolic step."""
    ev = Event(lambda t, q, v: t - 0.005, Direction.RISING, name="clock")
    traj = simulate(bb.fixed_floor(0.5), [10.0], [0.0], (0.0, 1.0), events=[ev],
                    flow=ParabolicFlow())
    assert [e.t for e in traj.events] == [pytest.approx(0.005, abs=1e-17)]


def test_event_record_holds_the_state_at_the_crossing_and_the_stop_message():
    """Ball dropped from 1 (e = 1): q = 0.5 rising at t = (2√2 − 1)/√g with v = +√g."""
    up = Event(lambda t, q, v: q[0] - 0.5, Direction.RISING, terminal=1, name="up")
    traj = simulate(bb.fixed_floor(1.0), [1.0], [0.0], (0.0, 10.0), events=[up])
    rec = traj.events[0]
    assert traj.message == "event 0 ('up') reached 1 crossing(s)."
    assert (rec.event, rec.name) == (0, "up")
    assert rec.t == pytest.approx((2 * np.sqrt(2) - 1) / np.sqrt(G), rel=1e-11)
    np.testing.assert_allclose([rec.q[0], rec.v[0]], [0.5, np.sqrt(G)], rtol=1e-10)


@pytest.mark.parametrize("kwargs, match", [
    ({"constraint": -1}, r"`constraint` must be a non-negative int; got -1\."),
    ({"constraint": 1.0}, r"`constraint` must be a non-negative int; got 1\.0\."),
    ({"constraint": 0, "terminal": 0}, r"`terminal` must be a positive int or None; got 0\."),
])
def test_bad_impact_event_is_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ImpactEvent(**kwargs)


def test_non_callable_event_function_is_named_with_its_type():
    with pytest.raises(ValueError, match=r"`function` must be callable as function\(t, q, v\); "
                                         r"got float\."):
        Event(3.0)


def test_whole_flight_between_two_samples_is_found_in_several_dimensions():
    """The same hop as above for the second coordinate of a planar point, f = (0, 1)·q."""
    c = Constraint(lambda t, q: np.array([0.0, 1.0]) @ q, lambda t, q: np.array([0.0, 1.0]))

    def sol(t):
        t = np.asarray(t, dtype=float)
        return np.array([0 * t, t * (0.005 - t), 0 * t + 1.0, 0.005 - 2 * t])

    nodes = lobatto_nodes(15).copy()
    scan = scan_guards([c], [False], nodes, sol(nodes).T, sol, 2)
    assert scan.crossings == [(pytest.approx(0.005, abs=1e-15), 0)]
