"""The trajectory record: both sides of impacts, persistence."""

import numpy as np
import pytest

from hybrid import Direction, Event, ImpactKind, Status, Trajectory, simulate
from systems import bouncing_ball as bb


def test_both_sides_of_each_impact_are_recorded():
    traj = simulate(bb.fixed_floor(0.7), [1.0], [0.0], (0.0, 2.0))
    for imp in traj.impacts:
        k = np.flatnonzero(traj.t == imp.t)
        assert k.size == 2
        np.testing.assert_array_equal(traj.v[k[0]], imp.v_minus)
        np.testing.assert_array_equal(traj.v[k[1]], imp.v_plus)
        np.testing.assert_array_equal(traj.q[k[0]], traj.q[k[1]])
        assert imp.kind is ImpactKind.IMPACT and imp.name == "floor" and imp.constraint == 0


def test_npz_round_trip(tmp_path):
    apex = Event(lambda t, q, v: v[0], Direction.FALLING, name="apex")
    orb = bb.period_m_orbit(0.5, 1.3)
    traj = simulate(bb.vibrating_table(0.5, 1.3), [orb.height], [orb.v_plus], (orb.t, 6.0),
                    events=[apex])
    path = traj.save(tmp_path / "run.npz")
    back = Trajectory.load(path)
    np.testing.assert_array_equal(back.t, traj.t)
    np.testing.assert_array_equal(back.q, traj.q)
    np.testing.assert_array_equal(back.v, traj.v)
    assert back.status is traj.status is Status.COMPLETED
    assert back.message == traj.message
    assert len(back.impacts) == len(traj.impacts)
    for a, b in zip(back.impacts, traj.impacts):
        assert (a.t, a.constraint, a.name, a.kind) == (b.t, b.constraint, b.name, b.kind)
        np.testing.assert_array_equal(a.v_plus, b.v_plus)
    t = np.linspace(orb.t, 6.0, 101)
    np.testing.assert_array_equal(back(t)[0], traj(t)[0])
    np.testing.assert_array_equal(back(t)[1], traj(t)[1])
    assert repr(back) == repr(traj)
    assert len(back.events) == len(traj.events) >= 5
    for a, b in zip(back.events, traj.events):
        assert (a.t, a.event, a.name) == (b.t, b.event, b.name)
        np.testing.assert_array_equal(a.q, b.q)


def test_empty_impact_list_round_trip(tmp_path):
    traj = simulate(bb.fixed_floor(0.7), [1.0], [0.0], (0.0, 0.1))
    back = Trajectory.load(traj.save(tmp_path / "x.npz"))
    assert back.impacts == [] and back.dim == 1
    assert back.success and traj.success
    assert back(0.05)[0][0] == pytest.approx(1.0 - 0.5 * 9.81 * 0.05**2)


def test_loading_something_else_is_a_clear_error(tmp_path):
    other = tmp_path / "other.npz"
    np.savez(other, x=np.arange(3))
    with pytest.raises(ValueError, match="`path` must be a .npz file written by Trajectory.save"):
        Trajectory.load(other)
    text = tmp_path / "notes.txt"
    text.write_text("hello")
    with pytest.raises(ValueError, match="`path` must be a .npz file written by Trajectory.save"):
        Trajectory.load(text)
