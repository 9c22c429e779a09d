"""Flows between impacts: scipy solvers, solver reuse after a reset, the closed-form parabola."""

import numpy as np
import pytest

import hybrid
from hybrid import Flow, NumericFlow, ParabolicFlow, simulate
from systems import bouncing_ball as bb


class _FreshEveryTime(NumericFlow):
    """NumericFlow without solver reuse: a new scipy solver after every impact."""

    def restart(self, stepper, system, t0, y0, t_bound, first_step=None):
        return Flow.restart(self, stepper, system, t0, y0, t_bound, first_step)


def _recording_reuse(method, record):
    """A NumericFlow that appends to `record`, for every restart, whether it reused the
    previous solver object."""

    class Recording(NumericFlow):
        def restart(self, stepper, system, t0, y0, t_bound, first_step=None):
            new = super().restart(stepper, system, t0, y0, t_bound, first_step)
            record.append(new is stepper)
            return new

    return Recording(method)


@pytest.mark.parametrize("method", ["DOP853", "RK45", "RK23"])
def test_explicit_runge_kutta_solver_is_reused_and_bitwise_a_fresh_start(method):
    """docs/guide/simulate.md: scipy's explicit Runge–Kutta solvers are reused across resets,
    bitwise the same as a fresh start. Both halves are checked: every restart reuses the solver
    object, and the run equals one that starts a new solver after every impact."""
    system = bb.vibrating_table(0.5, 3.2)
    reused = []
    a = simulate(system, [0.05], [3.0], (0.0, 1e3), max_impacts=200,
                 flow=_recording_reuse(method, reused))
    b = simulate(system, [0.05], [3.0], (0.0, 1e3), max_impacts=200,
                 flow=_FreshEveryTime(method))
    assert len(reused) == 199 and all(reused)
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
    ({"atol": 0.0}, "`atol` must be positive"),
    ({"max_step": -1.0}, "`max_step` must be positive"),
])
def test_bad_flow_options_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        NumericFlow(**kwargs)


def test_flow_must_move_forward():
    with pytest.raises(ValueError, match="`t_bound` must exceed t0"):
        NumericFlow().start(bb.fixed_floor(0.5), 1.0, np.array([1.0, 0.0]), 0.5)


def test_parabolic_flow_rejects_a_non_constant_acceleration():
    from hybrid import Constraint, MechanicalSystem, SimulationError
    spring = MechanicalSystem(np.eye(1), lambda t, q, v: np.array([-9.81 - 10.0 * q[0]]),
                              [Constraint(lambda t, q: q[0] + 5.0, lambda t, q: np.ones(1))])
    with pytest.raises(SimulationError, match="ParabolicFlow needs a constant acceleration"):
        simulate(spring, [1.0], [0.0], (0.0, 2.0), flow=ParabolicFlow())
    pend = MechanicalSystem(lambda t, q: np.eye(1), lambda t, q, v: np.array([-1.0]), [])
    # detected when the engine first starts the flow, so it surfaces from inside the run
    with pytest.raises(SimulationError, match="ParabolicFlow needs a constant `mass`") as info:
        simulate(pend, [1.0], [0.0], (0.0, 2.0), flow=ParabolicFlow())
    assert isinstance(info.value.__cause__, ValueError)


class _CosineFlow(Flow):
    """Closed-form harmonic oscillator q̈ = −q: a flow whose dense output is no polynomial."""

    def __init__(self, step):
        self.step = step

    def _start(self, system, t0, y0, t_bound, first_step):
        return _CosineStepper(t0, y0, t_bound, self.step)


class _CosineStepper:
    def __init__(self, t0, y0, t_bound, step):
        self.t0, self.y0, self.t_bound, self.h = t0, y0.copy(), t_bound, step
        self.t, self.t_old, self.y, self.status = t0, None, y0.copy(), "running"

    def _state(self, t):
        tau = np.asarray(t, dtype=float) - self.t0
        q0, v0 = self.y0
        return np.array([q0 * np.cos(tau) + v0 * np.sin(tau), -q0 * np.sin(tau) + v0 * np.cos(tau)])

    def step(self):
        self.t_old, self.t = self.t, min(self.t + self.h, self.t_bound)
        self.y = self._state(self.t)
        self.status = "finished" if self.t >= self.t_bound else "running"

    def dense_output(self):
        return self._state


def test_custom_closed_form_flow_keeps_its_dense_output():
    from hybrid import MechanicalSystem
    osc = MechanicalSystem(np.eye(1), lambda t, q, v: -q, [])
    traj = simulate(osc, [1.0], [0.0], (0.0, 12.0), flow=_CosineFlow(2.0))
    t = np.linspace(0.0, 12.0, 1001)
    np.testing.assert_allclose(traj(t)[0][:, 0], np.cos(t), atol=1e-9)


@pytest.mark.parametrize("method", ["Radau", "BDF"])
def test_implicit_methods_use_the_exact_field_jacobian(method):
    """A damped oscillator q'' = −q − q' bouncing on q ≥ −1 with its exact ∂ẏ/∂y: the implicit
    solvers call it (and not only differences), and the run agrees with one without it.
    (LSODA gets it too, but calls it only once it switches to its stiff method.)"""
    import dataclasses

    from hybrid import Constraint, MechanicalSystem, Newton
    calls = []

    def jac(t, y):
        calls.append(t)
        return np.array([[0.0, 1.0], [-1.0, -1.0]])

    base = MechanicalSystem(np.eye(1), lambda t, q, v: -q - v,
                            [Constraint(lambda t, q: q[0] + 1.0, lambda t, q: np.ones(1),
                                        law=Newton(0.9))])
    exact = dataclasses.replace(base, field_jacobian=jac)
    a = simulate(exact, [0.0], [-3.0], (0.0, 5.0), method=method, rtol=1e-9, atol=1e-12)
    b = simulate(base, [0.0], [-3.0], (0.0, 5.0), method=method, rtol=1e-9, atol=1e-12)
    assert calls and len(a.impacts) == len(b.impacts) == 1
    assert a.impacts[0].t == pytest.approx(b.impacts[0].t, abs=1e-7)


def test_parabolic_flow_continues_in_contact_with_a_numerical_flow():
    """The closed form holds only in free flight: in contact the engine integrates the mode
    with `ParabolicFlow.contact_flow()` (a NumericFlow). The ball dropped from 1 m (e = 0.8)
    chatters to rest at t∞ = √(2/g)(1 + e)/(1 − e) and rests there to the end."""
    e, g = 0.8, 9.81
    traj = simulate(bb.fixed_floor(e), [1.0], [0.0], (0.0, 10.0), flow=ParabolicFlow())
    assert ParabolicFlow(max_step=0.5).contact_flow() == NumericFlow(max_step=0.5)
    assert traj.status is hybrid.Status.COMPLETED
    assert traj.contacts[0].t_start == pytest.approx(np.sqrt(2 / g) * (1 + e) / (1 - e),
                                                     rel=1e-9)
    q, v = traj(9.0)
    assert q[0] == pytest.approx(0.0, abs=1e-12) and v[0] == pytest.approx(0.0, abs=1e-12)


