"""LinearFlow: the exact flights of A q̈ + C q̇ + K q = F₀ + Σ harmonics, against closed forms
(the impact oscillator's free response, homogeneous motion and period-1 orbit) and the
numeric engine."""

import numpy as np
import pytest

import hybrid
from hybrid import ImpactKind, LinearFlow, Status
from systems.impact_oscillator import (
    _flow_matrix,
    free_response,
    impact_oscillator,
    period_one_orbit,
)

ZETA, OMEGA, R = 0.05, 2.0, 0.8
T = 2 * np.pi / OMEGA


def _flow(zeta=ZETA, omega=OMEGA, **kw):
    """The flow of the impact oscillator x'' + 2ζx' + x = cos ωt."""
    return LinearFlow(stiffness=[[1.0]], damping=[[2 * zeta]], harmonics=[(omega, [1.0], [0.0])],
                      **kw)


def test_free_motion_is_the_free_response_plus_the_homogeneous_closed_form():
    """No impact (the stop at 10): x(t₀ + τ) = P(t₀ + τ) + Φ(τ)(y₀ − P(t₀)), P the free
    response, Φ the flow matrix of h'' + 2ζh' + h = 0, at 200 times of the dense output, to
    1e-13."""
    free = free_response(ZETA, OMEGA)
    traj = hybrid.simulate(impact_oscillator(10.0, R, ZETA, OMEGA), [0.3], [-0.7], (0.5, 20.0),
                           flow=_flow())
    assert not traj.impacts and traj.status is Status.COMPLETED
    p0 = np.array(free(0.5)[:2])
    for t in np.linspace(0.5, 20.0, 200):
        x, xdot, _ = free(t)
        ref = np.array([x, xdot]) + _flow_matrix(ZETA, t - 0.5) @ (np.array([0.3, -0.7]) - p0)
        q, v = traj(t)
        assert abs(q[0] - ref[0]) <= 1e-13 and abs(v[0] - ref[1]) <= 1e-13


def test_the_period_one_orbit_is_followed_to_round_off():
    """Started just after an impact of the closed-form period-1 orbit (ε = 0.1): impacts at
    t₀ + kT and ẋ⁻ = V to 1e-12 over 40 periods."""
    d = 0.9 * free_response(ZETA, OMEGA).amplitude
    orbit = period_one_orbit(d, R, ZETA, OMEGA)
    traj = hybrid.simulate(impact_oscillator(d, R, ZETA, OMEGA), [d], [orbit.v_plus],
                           (orbit.t, orbit.t + 40.5 * T), flow=_flow())
    assert len(traj.impacts) == 40
    assert np.max(np.abs(traj.impact_times - (orbit.t + T * np.arange(1, 41)))) <= 1e-12
    assert max(abs(i.v_minus[0] - orbit.v_minus) for i in traj.impacts) <= 1e-12


def test_same_impacts_as_the_numeric_engine():
    """From a generic start (ε = 0.2): the first 25 impacts of DOP853 at rtol 1e-12, to 1e-8."""
    d = 0.8 * free_response(ZETA, OMEGA).amplitude
    system = impact_oscillator(d, R, ZETA, OMEGA)
    exact = hybrid.simulate(system, [0.0], [0.0], (0.0, 200.0), max_impacts=25, flow=_flow())
    num = hybrid.simulate(system, [0.0], [0.0], (0.0, 200.0), max_impacts=25, rtol=1e-12,
                          atol=1e-14)
    assert len(exact.impacts) == len(num.impacts) == 25
    assert np.max(np.abs(exact.impact_times - num.impact_times)) <= 1e-8


def test_two_coupled_masses_match_the_numeric_engine():
    """Two masses (1, 2) coupled by springs, damped, forced on the first, a stop on the
    second at 0.05: complex modes of the 4×4 first-order matrix; 20 impacts as DOP853's at
    rtol 1e-12, to 1e-8."""
    A = np.diag([1.0, 2.0])
    K = np.array([[2.0, -1.0], [-1.0, 1.5]])
    C = 0.02 * K + 0.01 * A
    a = np.array([0.3, 0.0])

    def force(t, q, v):
        return a * np.cos(1.3 * t) - K @ q - C @ v

    stop = hybrid.Constraint(lambda t, q: 0.05 - q[1], lambda t, q: np.array([0.0, -1.0]),
                             law=hybrid.Newton(0.7))
    system = hybrid.MechanicalSystem(A, force, [stop], period=2 * np.pi / 1.3)
    flow = LinearFlow(stiffness=K, damping=C, harmonics=[(1.3, a, [0.0, 0.0])])
    exact = hybrid.simulate(system, [0.2, 0.0], [0.0, 0.0], (0.0, 400.0), max_impacts=20,
                            flow=flow)
    num = hybrid.simulate(system, [0.2, 0.0], [0.0, 0.0], (0.0, 400.0), max_impacts=20,
                          rtol=1e-12, atol=1e-14)
    assert len(exact.impacts) == len(num.impacts) == 20
    assert np.max(np.abs(exact.impact_times - num.impact_times)) <= 1e-8


def test_exact_grazing_stays_on_the_free_response():
    """d = X, started on the free response: each touch is handed to the engine, which records
    it as GRAZING (no impulse); the motion stays on the response to 1e-9 over 40 periods."""
    free = free_response(ZETA, OMEGA)
    x0, v0, _ = free(0.0)
    traj = hybrid.simulate(impact_oscillator(free.amplitude, R, ZETA, OMEGA), [x0], [v0],
                           (0.0, 40 * T), flow=_flow())
    assert traj.status is Status.COMPLETED
    assert {imp.kind for imp in traj.impacts} <= {ImpactKind.GRAZING}
    t = np.linspace(0.0, 40 * T, 2001)
    q, v = traj(t)
    x, xdot, _ = free(t)
    assert np.max(np.abs(q[:, 0] - x)) <= 1e-9 and np.max(np.abs(v[:, 0] - xdot)) <= 1e-9


def test_a_model_that_is_not_the_systems_force_is_rejected():
    """A LinearFlow with the wrong damping: the first flight's end check fails, naming both."""
    system = impact_oscillator(0.5, R, ZETA, OMEGA)
    with pytest.raises(hybrid.SimulationError, match="LinearFlow's model") as err:
        hybrid.simulate(system, [0.0], [0.0], (0.0, 20.0), flow=_flow(zeta=0.1))
    assert err.value.trajectory.status is Status.FAILED


@pytest.mark.parametrize("kwargs, match", [
    (dict(stiffness=[[1.0, 0.0]], damping=[[0.1]]), r"`stiffness` must be a finite array"),
    (dict(stiffness=[[1.0]], damping=[[0.1, 0.0]]), r"`damping` must be a finite array"),
    (dict(stiffness=[[1.0]], damping=[[0.1]], constant=[1.0, 2.0]), r"`constant` must be"),
    (dict(stiffness=[[1.0]], damping=[[0.1]], harmonics=[(0.0, [1.0], [0.0])]),
     r"`harmonics\[0\] omega` must be"),
    (dict(stiffness=[[1.0]], damping=[[0.1]], harmonics=[(1.0, [1.0])]),
     r"`harmonics\[0\]` must be \(omega, a, b\)"),
    (dict(stiffness=[[np.nan]], damping=[[0.1]]), r"`stiffness` must be a finite array"),
])
def test_bad_parameters_are_rejected_naming_the_argument(kwargs, match):
    with pytest.raises(ValueError, match=match):
        LinearFlow(**kwargs)


@pytest.mark.parametrize("flow, match", [
    (LinearFlow([[1.0]], [[0.0]], harmonics=[(1.0, [1.0], [0.0])]), "resonance"),
    (LinearFlow([[1.0]], [[2.0]], harmonics=[(2.0, [1.0], [0.0])]), "diagonalizable"),
    (LinearFlow([[0.0]], [[0.1]], constant=[1.0]), "`stiffness` must be invertible"),
    (LinearFlow(np.eye(2), 0.1 * np.eye(2)), "n = 2 degrees of freedom"),
])
def test_systems_the_flow_cannot_solve_are_rejected(flow, match):
    with pytest.raises(ValueError, match=match):
        hybrid.simulate(impact_oscillator(0.5), [0.0], [0.0], (0.0, 1.0), flow=flow)


def test_the_flow_pickles_with_its_system_for_a_sweep():
    """A LinearFlow (with its cached eigendecomposition) survives pickling: same impacts."""
    import pickle

    flow = _flow()
    system = impact_oscillator(0.25, R, ZETA, OMEGA)
    first = hybrid.simulate(system, [0.0], [0.0], (0.0, 30.0), max_impacts=5, flow=flow)
    again = hybrid.simulate(*pickle.loads(pickle.dumps((system, [0.0], [0.0], (0.0, 30.0)))),
                            max_impacts=5, flow=pickle.loads(pickle.dumps(flow)))
    assert len(first.impacts) == 5 and np.array_equal(first.impact_times, again.impact_times)


def test_the_engine_steps_the_flow_with_user_events():
    """With events the engine steps the flow (its samples carry the events): the same impacts
    as the exact flights to 1e-12, and the event crossings recorded."""
    system = impact_oscillator(0.25, R, ZETA, OMEGA)
    event = hybrid.Event(lambda t, q, v: v[0], hybrid.Direction.RISING)
    stepped = hybrid.simulate(system, [0.0], [0.0], (0.0, 30.0), max_impacts=6, flow=_flow(),
                              events=[event])
    exact = hybrid.simulate(system, [0.0], [0.0], (0.0, 30.0), max_impacts=6, flow=_flow())
    assert len(exact.impacts) == 6 and stepped.events
    assert np.max(np.abs(stepped.impact_times - exact.impact_times)) <= 1e-12
