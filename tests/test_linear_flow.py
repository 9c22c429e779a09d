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
    (dict(stiffness=[[1.0, 0.0]], damping=[[0.1]]), r"`stiffness` must be a square 2-D array"),
    (dict(stiffness=[1.0], damping=[[0.1]]), r"`stiffness` must be a square 2-D array \(n, n\)"
     r", n ≥ 1; got shape \(1,\)"),
    (dict(stiffness=[[1.0]], damping=[[0.1, 0.0]]), r"`damping` must be a finite array"),
    (dict(stiffness=[[1.0]], damping=[[0.1]], constant=[1.0, 2.0]), r"`constant` must be"),
    (dict(stiffness=[[1.0]], damping=[[0.1]], harmonics=[(0.0, [1.0], [0.0])]),
     r"`harmonics\[0\] omega` must be"),
    (dict(stiffness=[[1.0]], damping=[[0.1]], harmonics=[(1.0, [1.0])]),
     r"`harmonics\[0\]` must be \(omega, a, b\)"),
    (dict(stiffness=[[np.nan]], damping=[[0.1]]), r"`stiffness` must be a finite array of "
     r"shape \(1, 1\); got non-finite values"),
])
def test_bad_parameters_are_rejected_naming_the_argument(kwargs, match):
    with pytest.raises(ValueError, match=match):
        LinearFlow(**kwargs)


@pytest.mark.parametrize("flow, match", [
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


def _free_system(force, stop=-10.0):
    """One mass under `force`(t, q, v) with a far stop x ≥ `stop` (no impact)."""
    wall = hybrid.Constraint(lambda t, q: q[0] - stop, lambda t, q: np.ones_like(q))
    return hybrid.MechanicalSystem(np.eye(1), force, [wall])


def _damped_closed_form(zeta, x0, v0, t):
    """x(τ) = e^{−ζτ}(x₀ cosh wτ + (v₀ + ζx₀) sinh(wτ)/w), w = √(ζ² − 1), in 40 digits."""
    mpmath = pytest.importorskip("mpmath")
    mpmath.mp.dps = 40
    z = mpmath.mpf(zeta)
    w = mpmath.sqrt(mpmath.mpc(z * z - 1))
    out = []
    for tau in t:
        tau = mpmath.mpf(float(tau))
        sh = tau if w == 0 else mpmath.sinh(w * tau) / w
        out.append(float(mpmath.re(mpmath.exp(-z * tau) * (x0 * mpmath.cosh(w * tau)
                                                             + (v0 + z * x0) * sh))))
    return np.array(out)


@pytest.mark.parametrize("zeta", [1.0, 1.0 + 1e-12, 1.0 - 1e-12, 1.0 + 1e-8])
def test_critical_damping_is_the_closed_form_to_round_off(zeta):
    """x'' + 2ζx' + x = 0 at and near critical damping (eigenvectors (nearly) dependent: the
    matrix exponential, not the modal form): the closed form, evaluated in 40 digits, to 1e-13
    (the modal form lost cond(V)·ε, 4e-11 at ζ = 1 + 1e-12)."""
    system = _free_system(lambda t, q, v: np.array([-q[0] - 2 * zeta * v[0]]))
    traj = hybrid.simulate(system, [1.0], [0.5], (0.0, 8.0),
                           flow=LinearFlow([[1.0]], [[2 * zeta]], max_step=0.5))
    t = np.linspace(0.0, 8.0, 81)
    q, _ = traj(t)
    assert np.max(np.abs(q[:, 0] - _damped_closed_form(zeta, 1.0, 0.5, t))) <= 1e-13


def test_a_free_damped_mass_under_a_constant_force_drifts_as_the_closed_form():
    """K = 0, C = 0.5, F₀ = 1 (no periodic solution: a terminal velocity F₀/C): x = x₀ +
    (F₀/C)τ + (v₀ − F₀/C)(1 − e^{−Cτ})/C, to 1e-12 over 20 s."""
    system = _free_system(lambda t, q, v: np.array([1.0 - 0.5 * v[0]]))
    traj = hybrid.simulate(system, [0.0], [-1.0], (0.0, 20.0),
                           flow=LinearFlow([[0.0]], [[0.5]], constant=[1.0], max_step=0.5))
    t = np.linspace(0.0, 20.0, 101)
    q, _ = traj(t)
    assert np.max(np.abs(q[:, 0] - (2 * t + (-3.0) * (1 - np.exp(-0.5 * t)) / 0.5))) <= 1e-12


def test_a_fast_oscillation_is_sampled_at_its_own_time_scale():
    """x'' + 2x' + 10⁴x = 0.1 cos t with a stop at x ≥ −0.5 and period 2π: the natural period
    0.063 is far below period/16; the flow's own sampling step resolves it, and the impacts are
    DOP853's (rtol 1e-12) to 1e-8, the record never below the stop."""
    def force(t, q, v):
        return np.array([0.1 * np.cos(t) - 1e4 * q[0] - 2.0 * v[0]])

    stop = hybrid.Constraint(lambda t, q: q[0] + 0.5, lambda t, q: np.array([1.0]),
                             law=hybrid.Newton(0.9))
    system = hybrid.MechanicalSystem(np.eye(1), force, [stop], period=2 * np.pi)
    flow = LinearFlow([[1e4]], [[2.0]], harmonics=[(1.0, [0.1], [0.0])])
    exact = hybrid.simulate(system, [1.0], [0.0], (0.0, 3.0), flow=flow)
    num = hybrid.simulate(system, [1.0], [0.0], (0.0, 3.0), rtol=1e-12, atol=1e-14)
    assert len(exact.impacts) == len(num.impacts) >= 5
    assert np.max(np.abs(exact.impact_times - num.impact_times)) <= 1e-8
    q, _ = exact(np.linspace(0.0, 3.0, 30001))
    assert np.min(q[:, 0] + 0.5) >= -1e-12


def test_dense_pieces_lengthen_once_a_fast_mode_has_decayed():
    """x'' + 10⁴x' + x = 0 (modes −10⁴ and −10⁻⁴) over 50 s without impact: a few pieces while
    the fast mode lives, then long ones (not 4·10⁻⁴ s all along: 125,000 pieces)."""
    system = _free_system(lambda t, q, v: np.array([-q[0] - 1e4 * v[0]]))
    traj = hybrid.simulate(system, [1.0], [0.0], (0.0, 50.0),
                           flow=LinearFlow([[1.0]], [[1e4]], max_step=1.0))
    assert len(traj._dense) <= 100
    t = np.linspace(0.0, 50.0, 11)
    num = hybrid.simulate(system, [1.0], [0.0], (0.0, 50.0), method="Radau", rtol=1e-12,
                          atol=1e-14)
    assert np.max(np.abs(traj(t)[0] - num(t)[0])) <= 1e-9


def test_dense_pieces_of_long_flights_join_exactly_at_the_impacts():
    """ω = 0.37, ε = 0.7, 300 impacts (flights of several pieces): the pieces tile the span
    without overlap (a piece ending 1 ulp past its impact made the record invalid)."""
    d = 0.3 * free_response(ZETA, 0.37).amplitude
    traj = hybrid.simulate(impact_oscillator(d, R, ZETA, 0.37), [0.0], [0.3], (0.0, 3000.0),
                           flow=_flow(omega=0.37), max_impacts=300)
    arrays = traj._dense.to_arrays()
    assert len(traj.impacts) == 300 and np.all(arrays["dense_a"][1:] >= arrays["dense_end"][:-1])


def test_forcing_at_resonance_grows_as_the_closed_form():
    """x'' + x = cos t from rest (undamped, forced at its natural frequency): x = t sin(t)/2,
    a secular growth, to 1e-13 (|x| ≤ 5) over 10 s."""
    system = _free_system(lambda t, q, v: np.array([np.cos(t) - q[0]]), stop=-100.0)
    traj = hybrid.simulate(system, [0.0], [0.0], (0.0, 10.0),
                           flow=LinearFlow([[1.0]], [[0.0]], harmonics=[(1.0, [1.0], [0.0])]))
    t = np.linspace(0.0, 10.0, 101)
    q, _ = traj(t)
    assert np.max(np.abs(q[:, 0] - t * np.sin(t) / 2)) <= 1e-13


@pytest.mark.parametrize("stiffness", [1e-6, 1e-10])
def test_a_soft_spring_under_a_constant_force_keeps_its_accuracy(stiffness):
    """x'' + x' + k x = −9.81, k → 0 (the static offset −9.81/k is huge): the motion from rest
    against DOP853 at rtol 1e-13 to 1e-9 over 5 s (the particular-solution form lost 1.3e-5 at
    k = 1e-10)."""
    def force(t, q, v):
        return np.array([-9.81 - stiffness * q[0] - v[0]])

    system = _free_system(force, stop=-1e6)
    flow = LinearFlow([[stiffness]], [[1.0]], constant=[-9.81], max_step=0.5)
    exact = hybrid.simulate(system, [0.0], [0.0], (0.0, 5.0), flow=flow)
    num = hybrid.simulate(system, [0.0], [0.0], (0.0, 5.0), rtol=1e-13, atol=1e-14)
    t = np.linspace(0.0, 5.0, 11)
    assert np.max(np.abs(exact(t)[0] - num(t)[0])) <= 1e-9
