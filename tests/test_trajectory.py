"""The trajectory record: both sides of impacts, right limits, contact records and forces.

Saving and loading are in tests/test_io.py.
"""

import numpy as np
import pytest

import hybrid
from hybrid import ImpactEvent, ImpactKind, Status, Trajectory, simulate
from hybrid._dense import PiecewiseChebyshev, lobatto_nodes
from systems import bouncing_ball as bb

G = 9.81


def test_both_sides_of_each_impact_are_recorded():
    traj = simulate(bb.fixed_floor(0.7), [1.0], [0.0], (0.0, 2.0))
    for imp in traj.impacts:
        k = np.flatnonzero(traj.t == imp.t)
        assert k.size == 2
        np.testing.assert_array_equal(traj.v[k[0]], imp.v_minus)
        np.testing.assert_array_equal(traj.v[k[1]], imp.v_plus)
        np.testing.assert_array_equal(traj.q[k[0]], traj.q[k[1]])
        assert imp.kind is ImpactKind.IMPACT and imp.name == "floor" and imp.constraint == 0


# ------------------------------------------------------------------ right limit at the end
def _drop(**kwargs):
    """A ball dropped from height 1 on the floor with r = 0.5."""
    return simulate(bb.fixed_floor(0.5), [1.0], [0.0], (0.0, 10.0), **kwargs)


#: after two impacts from a drop at height 1 with r = 0.5: v = r² √(2g)
V_AFTER_TWO = 0.25 * np.sqrt(2 * G)


def test_state_at_a_final_impact_after_max_impacts_is_the_post_impact_state():
    traj = _drop(max_impacts=2)
    assert traj.status is Status.MAX_IMPACTS
    q, v = traj(traj.t[-1])
    assert v[0] == pytest.approx(V_AFTER_TWO, rel=1e-9)
    assert q[0] == pytest.approx(0.0, abs=1e-12)


def test_state_at_a_final_impact_after_an_impact_event_is_the_post_impact_state():
    traj = _drop(events=[ImpactEvent(0, terminal=2)])
    assert traj.status is Status.EVENT
    assert traj(traj.t[-1])[1][0] == pytest.approx(V_AFTER_TWO, rel=1e-9)


def test_state_at_a_final_impact_is_the_post_impact_state_in_an_array_too():
    traj = _drop(max_impacts=2)
    _, v = traj(np.array([traj.t[-1] - 1e-3, traj.t[-1]]))
    assert v[0, 0] == pytest.approx(-2 * V_AFTER_TWO + G * 1e-3, rel=1e-9)  # still falling
    assert v[1, 0] == pytest.approx(V_AFTER_TWO, rel=1e-9)


def test_state_at_an_impact_inside_the_run_is_the_right_limit():
    traj = _drop(max_impacts=3)
    t2 = traj.impacts[1].t
    assert traj(t2)[1][0] == pytest.approx(V_AFTER_TWO, rel=1e-9)


def test_time_outside_the_span_is_named():
    traj = _drop(max_impacts=1)
    with pytest.raises(ValueError, match="`t` must lie in the simulated span"):
        traj(traj.t[-1] + 1e-9)


# ------------------------------------------------------------------ contacts and forces
def _piece(a, b, fun, m):
    """Samples of `fun(t) -> (m,)` at the Lobatto points of [a, b] (a polynomial of low
    degree is represented exactly)."""
    t = a + (b - a) * lobatto_nodes(9)
    return np.array([fun(x) for x in t]).reshape(9, m)


def _with_contacts(traj, pieces, m, contacts=()):
    force = PiecewiseChebyshev(m)
    for a, b, fun in pieces:
        force.append(a, b, _piece(a, b, fun, m))
    return Trajectory(traj.t, traj.q, traj.v, traj.impacts, traj.status, traj.message,
                      traj._dense, traj.events, contacts=contacts, contact_force=force)


@pytest.fixture(scope="module")
def flight():
    return simulate(bb.fixed_floor(0.5), [1.0], [0.0], (0.0, 1.0))


def test_contact_force_is_the_piece_inside_a_contact_phase(flight):
    traj = _with_contacts(flight, [(0.5, 0.7, lambda t: [2.0 + t, 0.0])], 2)
    np.testing.assert_allclose(traj.contact_force(0.6), [2.6, 0.0], rtol=1e-14)


def test_contact_force_is_zero_in_flight(flight):
    traj = _with_contacts(flight, [(0.5, 0.7, lambda t: [2.0 + t, 1.0])], 2)
    np.testing.assert_array_equal(traj.contact_force(np.array([0.0, 0.3, 0.8, 1.0])),
                                  np.zeros((4, 2)))


def test_contact_force_shapes_follow_t(flight):
    traj = _with_contacts(flight, [(0.5, 0.7, lambda t: [1.0, 2.0, 3.0])], 3)
    assert traj.contact_force(0.6).shape == (3,)
    assert traj.contact_force(np.linspace(0, 1, 5)).shape == (5, 3)
    assert traj.n_constraints == 3


def test_contact_force_at_the_start_of_a_phase_is_its_first_value(flight):
    traj = _with_contacts(flight, [(0.5, 0.7, lambda t: [2.0 + t])], 1)
    assert traj.contact_force(0.5)[0] == pytest.approx(2.5, rel=1e-14)


def test_contact_force_at_the_end_of_a_phase_is_the_right_limit_zero(flight):
    traj = _with_contacts(flight, [(0.5, 0.7, lambda t: [2.0 + t])], 1)
    assert traj.contact_force(0.7)[0] == 0.0


def test_contact_force_at_a_shared_break_point_is_the_later_piece(flight):
    traj = _with_contacts(flight, [(0.5, 0.6, lambda t: [1.0]), (0.6, 0.7, lambda t: [3.0])], 1)
    assert traj.contact_force(0.6)[0] == pytest.approx(3.0, rel=1e-14)


def test_contact_force_at_the_final_time_of_a_run_ending_in_contact_is_its_last_value(flight):
    traj = _with_contacts(flight, [(0.5, 1.0, lambda t: [2.0 + t])], 1)
    assert traj.contact_force(1.0)[0] == pytest.approx(3.0, rel=1e-14)


def test_contact_force_outside_the_span_is_named(flight):
    traj = _with_contacts(flight, [], 1)
    with pytest.raises(ValueError, match="`t` must lie in the simulated span"):
        traj.contact_force(1.5)


def test_contact_force_of_a_run_without_contact_is_zero(flight):
    np.testing.assert_array_equal(flight.contact_force(0.5), [0.0])


def test_contact_force_dimension_must_match_n_constraints(flight):
    with pytest.raises(ValueError, match="`contact_force` has dimension 2 but `n_constraints`"):
        Trajectory(flight.t, flight.q, flight.v, [], Status.COMPLETED, "", flight._dense,
                   contact_force=PiecewiseChebyshev(2), n_constraints=3)


def _contact(**kwargs):
    args = {"constraint": 0, "name": "floor", "t_start": 0.2, "t_end": 0.8,
            "ended_by": hybrid.ContactEnd.LIFT_OFF, "entered_by": hybrid.ContactStart.ZENO}
    args.update(kwargs)
    return hybrid.Contact(**args)


def test_contact_record_keeps_its_slip_intervals_in_order():
    slip = (hybrid.SlipInterval(0.2, 0.5, hybrid.SlipState.SLIP),
            hybrid.SlipInterval(0.5, 0.8, hybrid.SlipState.STICK))
    c = _contact(slip=list(slip))
    assert c.slip == slip and c.duration == pytest.approx(0.6)


def test_contact_index_beyond_the_constraints_is_named(flight):
    with pytest.raises(ValueError, match=r"`contacts\[0\].constraint` must index one of the 1"):
        _with_contacts(flight, [], 1, contacts=[_contact(constraint=1)])


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"ended_by": "lift_off"}, "`ended_by` must be a hybrid.ContactEnd"),
    ({"entered_by": hybrid.ContactEnd.LIFT_OFF}, "`entered_by` must be a hybrid.ContactStart"),
    ({"t_end": 0.1}, "a contact must end after it starts"),
    ({"t_start": np.nan}, "`t_start` must be finite"),
    ({"constraint": True}, "`constraint` must be a non-negative int"),
    ({"name": None}, "`name` must be a str"),
    ({"slip": (hybrid.SlipInterval(0.1, 0.5, hybrid.SlipState.SLIP),)},
     r"`slip\[0\]` = \[0.1, 0.5\] must lie inside the contact"),
    ({"slip": ("slip",)}, r"`slip\[0\]` must be a hybrid.SlipInterval"),
])
def test_bad_contact_record_is_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        _contact(**kwargs)


def test_bad_slip_state_is_named():
    with pytest.raises(ValueError, match="`state` must be a hybrid.SlipState"):
        hybrid.SlipInterval(0.0, 1.0, "stick")
