"""Flows between impacts: scipy solvers, solver reuse after a reset, the closed-form parabola."""

import numpy as np
import pytest

from hybrid import Flow, NumericFlow, ParabolicFlow, simulate
from systems import bouncing_ball as bb


class _FreshEveryTime(NumericFlow):
    """NumericFlow without solver reuse: a new scipy solver after every impact."""

    def restart(self, stepper, system, t0, y0, t_bound, first_step=None):
        return Flow.restart(self, stepper, system, t0, y0, t_bound, first_step)


@pytest.mark.parametrize("method", ["DOP853", "RK45", "RK23"])
def test_reusing_the_solver_is_exactly_a_fresh_start(method):
    system = bb.vibrating_table(0.5, 3.2)
    a = simulate(system, [0.05], [3.0], (0.0, 1e3), max_impacts=200,
                 flow=NumericFlow(method))
    b = simulate(system, [0.05], [3.0], (0.0, 1e3), max_impacts=200,
                 flow=_FreshEveryTime(method))
    np.testing.assert_array_equal(a.t, b.t)
    np.testing.assert_array_equal(a.v, b.v)


def test_parabolic_flow_is_exact_in_one_step():
    system = bb.fixed_floor(0.8)
    traj = simulate(system, [1.0], [0.0], (0.0, 3.0), flow=ParabolicFlow())
    expected = bb.floor_impact_times(1.0, 0.8, len(traj.impacts))
    np.testing.assert_allclose(traj.impact_times, expected, rtol=1e-14)
    # one step per flight: the record holds the start, both sides of each impact and the end
    assert len(traj.t) == 2 + 2 * len(traj.impacts)


@pytest.mark.parametrize("kwargs, match", [
    ({"method": "Euler"}, "`method` must be one of"),
    ({"method": 3}, "`method` must be a solve_ivp method name"),
    ({"atol": 0.0}, "`atol` must be a positive finite number"),
    ({"max_step": -1.0}, "`max_step` must be positive"),
])
def test_bad_flow_options_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        NumericFlow(**kwargs)


def test_flow_must_move_forward():
    with pytest.raises(ValueError, match="`t_bound` must exceed t0"):
        NumericFlow().start(bb.fixed_floor(0.5), 1.0, np.array([1.0, 0.0]), 0.5)
