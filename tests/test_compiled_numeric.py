"""The compiled numeric flights (hybrid._compiled_numeric, the `fast` extra): scipy's
Runge–Kutta methods step for step, the engine's impacts and records, exact flights to the
engine's accuracy, and the hand-back to the engine wherever a flight is not plain. The whole
file needs numba; without it (the oldest-dependencies job) the engine runs everywhere."""

import math

import numpy as np
import pytest
from scipy.integrate import DOP853, RK45

import hybrid
from hybrid import NumericFlow, Status
from systems.bouncing_ball import fixed_floor, flight_errors, vibrating_table
from systems.impact_oscillator import impact_oscillator

pytest.importorskip("numba")
from hybrid import _compiled_numeric, _numeric_run, _rk_tableaus  # noqa: E402 (needs numba)

G, OMEGA = 9.81, 2 * np.pi
METHODS = ["DOP853", "RK45"]


@pytest.fixture(autouse=True)
def kernel_never_breaks():
    """No test may leave callables marked as not compilable (the engine alone from then on)."""
    before = set(_numeric_run._BROKEN)
    yield
    assert _numeric_run._BROKEN == before


@pytest.fixture
def compile_at_once(monkeypatch):
    """Compile at the first plain impact (not after COMPILE_AFTER impacts in the engine)."""
    monkeypatch.setattr(_numeric_run, "COMPILE_AFTER", 0)


@pytest.fixture
def kernel_impacts(monkeypatch):
    """The impacts each launch of the kernel made."""
    made = []
    run = _compiled_numeric.flights

    def counted(*args):
        out = run(*args)
        made.append(out[1])
        return out

    monkeypatch.setattr(_compiled_numeric, "flights", counted)
    return made


def _both(system, q0, v0, span, method="DOP853", **kw):
    fast = hybrid.simulate(system, q0, v0, span, flow=NumericFlow(method), **kw)
    slow = hybrid.simulate(system, q0, v0, span, flow=NumericFlow(method, compiled=False), **kw)
    return fast, slow


# -- the method: scipy's ----------------------------------------------------------------------

def test_the_tableaus_are_scipys():
    for name in ("A", "B", "C", "E3", "E5", "A_EXTRA", "C_EXTRA", "D"):
        assert np.array_equal(getattr(_rk_tableaus, f"DOP853_{name}"), getattr(DOP853, name))
    for name in ("A", "B", "C", "E", "P"):
        assert np.array_equal(getattr(_rk_tableaus, f"RK45_{name}"), getattr(RK45, name))


def _pendulum(t, q, v, k):
    return np.array([-k * np.sin(q[0]) - 0.1 * v[0] + 0.3 * np.cos(t)])


@pytest.mark.parametrize("method", METHODS)
def test_a_step_and_its_dense_output_are_scipys(method):
    """A forced damped pendulum, from the same state and step size: the kernel's step (its
    stages and error norm) and dense output equal scipy's solver's to round-off over 30 steps
    of scipy's own sequence, and scipy's next size is the controller's formula
    h·min(10, 0.9 err^(−1/(p̂+1))) of that norm (the kernel's controller: the next tests)."""
    k = 4.0
    force = _compiled_numeric._compiled._jit(_pendulum)
    tab = _compiled_numeric.tableau(method)
    mid, TA, TB, TC, TE, TE3, TAX, TCX, TD, exponent = tab
    Ainv = np.eye(1)
    solver = (DOP853 if method == "DOP853" else RK45)(
        lambda t, y: [y[1], -k * np.sin(y[0]) - 0.1 * y[1] + 0.3 * np.cos(t)],
        0.0, [1.0, 0.0], 50.0, rtol=1e-8, atol=1e-10, first_step=0.3)
    stages = TB.shape[0] + 1 + (3 if method == "DOP853" else 0)
    K = np.empty((stages, 2))
    y_new, work, F = np.empty(2), np.empty(2), np.empty((7, 2))
    for _ in range(30):
        t, y, h = solver.t, solver.y.copy(), solver.h_abs
        f = np.array([y[1], -k * np.sin(y[0]) - 0.1 * y[1] + 0.3 * np.cos(t)])
        solver.step()
        h_taken = solver.t - t
        err = _compiled_numeric._rk_step(force, (k,), Ainv, mid, TA, TB, TC, TE, TE3, t, y, f,
                                         h_taken, K, y_new, 1e-8, 1e-10, work)
        assert err < 1.0 and np.allclose(y_new, solver.y, rtol=1e-14, atol=1e-15)
        if h_taken == h:  # accepted at the first try: the next size is the controller's
            # (the error estimate is a difference of the stages: rounded to ~ε|K|/err)
            factor = 10.0 if err == 0 else min(10.0, 0.9 * err**exponent)
            assert math.isclose(h * factor, solver.h_abs, rel_tol=1e-8)
        _compiled_numeric._dense(force, (k,), Ainv, mid, TAX, TCX, TD, t, y, y_new,
                                 K[TB.shape[0]].copy(), h_taken, K, F, work)
        sol = solver.dense_output()
        out = np.empty(2)
        for x in (0.1, 0.37, 0.5, 0.9):
            _compiled_numeric._dense_eval(mid, x, y, h_taken, F, out, 2)
            assert np.allclose(out, sol(t + x * h_taken), rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("method", METHODS)
def test_the_flights_take_the_engines_steps(compile_at_once, kernel_impacts, method):
    """The impact oscillator (x″ + 2ζx′ + x = cos ωt, a stop at d = 0.3), 300 impacts nearly
    all made by the kernel: as many steps as the engine on scipy's solver (same method,
    controller and restart step), their ends within 1e-5 (the error estimates, differences
    of the stages, round differently and move the steps a little), the impacts to 1e-10."""
    fast, slow = _both(impact_oscillator(0.3), [0.0], [0.0], (0.0, 2000.0), method,
                       max_impacts=300)
    assert sum(kernel_impacts) >= 295
    assert fast.t.shape == slow.t.shape
    assert np.max(np.abs(fast.t - slow.t)) <= 1e-5
    assert np.max(np.abs(fast.impact_times - slow.impact_times)) <= 1e-10


def test_on_a_constant_force_the_steps_are_the_error_estimates_noise(compile_at_once,
                                                                    kernel_impacts):
    """On the table (constant gravity) DOP853's error estimate is round-off: the step sizes
    its controller takes from it differ between two summation orders (the step counts by up
    to 20%), while the impacts agree to 1e-9."""
    fast, slow = _both(vibrating_table(0.8, 1.2), [0.05], [4.905], (0.0, 1e4), "DOP853",
                       max_impacts=200)
    assert sum(kernel_impacts) >= 190
    assert abs(fast.t.size - slow.t.size) <= 0.2 * slow.t.size
    assert np.max(np.abs(fast.impact_times - slow.impact_times)) <= 1e-9


# -- the impacts -------------------------------------------------------------------------------

@pytest.mark.parametrize("method", METHODS)
def test_every_flight_is_the_exact_parabola_to_the_engines_accuracy(compile_at_once,
                                                                     kernel_impacts, method):
    """The period-5 window (r = 0.5, Γ = 3.2), 2000 impacts nearly all made by the kernel:
    each flight against exact_table_impacts from its recorded post-impact state, to 2e-12 in
    t and 1e-11 in v (relative to |v| + aω), as the engine (rtol 1e-10: 6.8e-13 / 2.9e-12;
    the root on the dense output alone, without its correction: 4e-12), and the same impacts
    as the engine to 1e-9 (the period-5 orbit is stable)."""
    fast, slow = _both(vibrating_table(0.5, 3.2), [0.05], [3.0], (0.0, 1e4), method,
                       max_impacts=2000)
    assert sum(kernel_impacts) >= 1990
    worst_t, worst_v, checked = flight_errors(fast, 0.5, 3.2)
    assert checked >= 1990 and worst_t <= 2e-12 and worst_v <= 1e-11
    assert fast.status is slow.status is Status.MAX_IMPACTS
    assert np.max(np.abs(fast.impact_times - slow.impact_times)) <= 1e-9


def test_the_floor_until_zeno_then_contact_as_the_engine(compile_at_once, kernel_impacts):
    """A ball dropped on a fixed floor (r = 0.5, h = 1): the closed-form impact times to 1e-9
    while the kernel makes them, then the engine completes the accumulation and rests: the
    same contact start as the engine's to 1e-9."""
    system = fixed_floor(0.5)
    flow = NumericFlow(max_step=0.05)
    fast = hybrid.simulate(system, [1.0], [0.0], (0.0, 3.0), flow=flow)
    slow = hybrid.simulate(system, [1.0], [0.0], (0.0, 3.0),
                           flow=NumericFlow(max_step=0.05, compiled=False))
    assert sum(kernel_impacts) >= 5
    t_drop = math.sqrt(2 / G)
    times = t_drop + 2 * t_drop * np.cumsum(0.5 ** np.arange(1, 8))
    assert np.max(np.abs(fast.impact_times[1:8] - times)) <= 1e-9
    assert len(fast.contacts) == len(slow.contacts) == 1
    assert abs(fast.contacts[0].t_start - slow.contacts[0].t_start) <= 1e-9
    assert fast.status is Status.COMPLETED


def test_chattering_and_contact_go_to_the_engine(compile_at_once, kernel_impacts):
    """Strong forcing (r = 0.5, Γ = 6): accumulations, sticking phases and lift-offs are the
    engine's; every free flight is still the exact parabola to 1e-10, and the contact phases
    are there as in the engine's run."""
    fast, slow = _both(vibrating_table(0.5, 6.0), [0.05], [2.0], (0.0, 1e4),
                       max_impacts=300)
    assert 0 < sum(kernel_impacts) < 300
    assert len(fast.contacts) > 0 and len(slow.contacts) > 0
    worst_t, _, checked = flight_errors(fast, 0.5, 6.0)
    assert checked > 200 and worst_t <= 1e-10


@pytest.mark.parametrize("dense", [True, False])
def test_records_and_dense_output_are_the_engines(compile_at_once, kernel_impacts, dense):
    """The impact oscillator: the records (step ends, both sides of each impact; with
    dense=False the transitions only) and the dense output between them are the engine's:
    the same rows, values to 1e-5 (the steps' ends move a little, above), the trajectory
    at 2001 times (but at the impacts) to 1e-9 (either dense output is the solution to the
    tolerance)."""
    fast, slow = _both(impact_oscillator(0.3), [0.0], [0.0], (0.0, 2000.0), max_impacts=100,
                       dense=dense)
    assert sum(kernel_impacts) >= 95
    assert fast.t.shape == slow.t.shape and fast.has_dense is slow.has_dense is dense
    assert np.max(np.abs(fast.t - slow.t)) <= 1e-5
    if not dense:
        assert fast.t.size == 2 * 100 + 1  # the start, both sides of each impact
        assert np.max(np.abs(fast.q - slow.q)) <= 1e-9
        assert np.max(np.abs(fast.v - slow.v)) <= 1e-9
        return
    ts = np.linspace(0.0, min(fast.t[-1], slow.t[-1]), 2001)
    # (not within 1e-8 of an impact, where one is before it and the other after)
    ts = ts[np.min(np.abs(ts[:, None] - slow.impact_times[None]), axis=1) > 1e-8]
    for t in ts:
        assert np.allclose(np.concatenate(fast(t)), np.concatenate(slow(t)), rtol=0, atol=1e-9)


def test_max_impacts_is_exact_across_the_kernels_chunks(compile_at_once, kernel_impacts):
    """2500 impacts: three launches of at most 1024, the run stops at exactly 2500."""
    traj = hybrid.simulate(vibrating_table(0.8, 1.2), [0.05], [4.905], (0.0, 1e4),
                           max_impacts=2500)
    assert len(traj.impacts) == 2500 and traj.status is Status.MAX_IMPACTS
    assert len(kernel_impacts) >= 3


@pytest.mark.parametrize("t_end", [300.5, 1.4])
def test_a_span_ending_in_flight_ends_as_the_engine(compile_at_once, kernel_impacts, t_end):
    """The impact oscillator to t₁ = 300.5 (the kernel's stretch, then the last flight in
    the engine from the engine's restart step) and 1.4 (no impact after the first leg's):
    the engine's rows, impacts to 1e-10 and end state to 1e-9, t[-1] = t₁ exactly, no impact
    after t₁."""
    fast, slow = _both(impact_oscillator(0.3), [0.0], [0.0], (0.0, t_end))
    assert fast.status is slow.status is Status.COMPLETED
    assert fast.t[-1] == slow.t[-1] == t_end and fast.t.shape == slow.t.shape
    assert len(fast.impacts) == len(slow.impacts)
    if fast.impacts:
        assert fast.impact_times.max() <= t_end
        assert np.max(np.abs(fast.impact_times - slow.impact_times)) <= 1e-10
    assert np.allclose(fast.q[-1], slow.q[-1], rtol=0, atol=1e-9)
    assert np.allclose(fast.v[-1], slow.v[-1], rtol=0, atol=1e-9)


def test_the_dense_output_ends_on_each_recorded_impact(compile_at_once, kernel_impacts):
    """Each compiled flight's last piece is the method's step to the impact: the dense output
    1e-9 before an impact is the recorded pre-impact state carried back, to 1e-12."""
    traj = hybrid.simulate(impact_oscillator(0.3), [0.0], [0.0], (0.0, 2000.0),
                           max_impacts=100)
    assert sum(kernel_impacts) >= 95
    d = 1e-9
    for imp in traj.impacts[1:]:
        q, v = traj(imp.t - d)
        assert abs(q[0] - (imp.q[0] - d * imp.v_minus[0])) <= 1e-12
        assert abs(v[0] - imp.v_minus[0]) <= 1e-8  # (|q̈| d)


def _coupled(t, q, v, w):
    return np.array([3.0 * np.cos(w * t) - 2.0 * q[0] + q[1] - 0.1 * v[0],
                     q[0] - 1.5 * q[1] - 0.1 * v[1]])


def _stop_gap(t, q, d):
    return d - q[0]


def _stop_gradient(t, q):
    return np.array([-1.0, 0.0])


def test_a_coupled_system_with_a_full_mass_matrix_is_the_engines(compile_at_once,
                                                                 kernel_impacts):
    """Two coupled oscillators, A = [[2, .5], [.5, 1]], forced, one stop (e = 0.7): A⁻¹F in
    the flights and the reset in the metric of A; the kernel makes 95% of the impacts to t = 600,
    the engine's to 1e-9 in t and 1e-8 in v⁺."""
    import functools

    stop = hybrid.Constraint(functools.partial(_stop_gap, d=0.1), _stop_gradient,
                             law=hybrid.Newton(0.7), name="stop")
    system = hybrid.MechanicalSystem(np.array([[2.0, 0.5], [0.5, 1.0]]),
                                     functools.partial(_coupled, w=1.3), [stop],
                                     period=2 * np.pi / 1.3)
    fast, slow = _both(system, [0.0, 0.0], [0.0, 0.0], (0.0, 600.0), max_impacts=150)
    assert len(fast.impacts) == len(slow.impacts) > 120
    assert sum(kernel_impacts) >= 0.95 * len(fast.impacts)
    assert np.max(np.abs(fast.impact_times - slow.impact_times)) <= 1e-9
    vp = np.array([i.v_plus for i in fast.impacts]) - np.array([i.v_plus for i in slow.impacts])
    assert np.max(np.abs(vp)) <= 1e-8


def test_the_restart_step_is_the_engines_with_the_surfaces_gamma():
    """After impacts on the vibrating table (γ = aω² sin ωt ≠ 0): the kernel's first step,
    min(h, ḟ₊/(4|∇f·a + γ|)), with γ by differences, is the engine's (its exact γ) to
    1e-9 relative, where the bound is active."""
    system = vibrating_table(0.5, 3.2)
    c = system.constraints[0]
    traj = hybrid.simulate(system, [0.05], [3.0], (0.0, 1e4), max_impacts=60,
                           flow=NumericFlow(compiled=False))
    force = _compiled_numeric.compile_force(system, 0.0, np.array([0.05]), np.array([3.0]))
    cc = _compiled_numeric._compiled.compile_constraint(c, 0.0, np.array([0.05]))
    active = 0
    for imp in traj.impacts:
        t, q, v = imp.t, imp.q, imp.v_plus
        sep = c.normal_speed(t, q, v)
        a_n = float(c.gradient_value(t, q) @ system.acceleration(t, q, v)) + c.gamma_value(
            t, q, v, 1 / OMEGA)
        y, f = np.concatenate((q, v)), np.concatenate((v, system.acceleration(t, q, v)))
        h = _compiled_numeric._restart_step(cc.grad, cc.pgr, cc.vel, cc.pv, t, y, f, sep, 1.0,
                                            1 / OMEGA, np.empty(1))
        if sep > 0 and a_n < 0 and 0.25 * sep / -a_n < 1.0:
            active += 1
            assert math.isclose(h, 0.25 * sep / -a_n, rel_tol=1e-9)
    assert active >= 30 and force is not None


def _weaker(t, q, v, value):
    return value * 0.999


def test_a_compiled_force_that_differs_from_the_systems_fails_the_run(compile_at_once,
                                                                     monkeypatch):
    """A compiled force that is not the system's (as when a global it reads changed after
    compiling) is caught at the end of the stretch: SimulationError naming it."""
    real = _compiled_numeric.compile_force

    def wrong(system, t, q, v):
        fn, params = real(system, t, q, v)
        return _compiled_numeric._compiled._jit(_weaker), params

    monkeypatch.setattr(_compiled_numeric, "compile_force", wrong)
    with pytest.raises(hybrid.SimulationError, match="compiled force differs"):
        hybrid.simulate(vibrating_table(0.8, 1.2), [0.05], [4.905], (0.0, 1e3),
                        max_impacts=100)


def _lifting(t, q, v, value):
    return value


def test_a_plastic_impact_lifting_off_goes_to_the_engine_and_the_kernel_goes_on(
        compile_at_once, kernel_impacts):
    """e = 0 on the floor under an upward force: the impact leaves ḟ₊ = 0 and the force lifts
    the ball off; the kernel hands that flight back (no division by ḟ₊ = 0) and remains
    usable: a later run with the same callables makes its impacts in it."""
    import functools

    floor = fixed_floor(0.0)
    system = hybrid.MechanicalSystem(np.eye(1), functools.partial(_lifting,
                                                                  value=np.array([9.81])),
                                     floor.constraints)
    slow = hybrid.simulate(system, [1.0], [-10.0], (0.0, 3.0),
                           flow=NumericFlow(max_step=0.05, compiled=False))
    fast = hybrid.simulate(system, [1.0], [-10.0], (0.0, 3.0), flow=NumericFlow(max_step=0.05))
    assert len(fast.impacts) == len(slow.impacts) and fast.status is slow.status
    kernel_impacts.clear()
    hybrid.simulate(fixed_floor(0.5), [1.0], [0.0], (0.0, 3.0), flow=NumericFlow(max_step=0.05))
    assert sum(kernel_impacts) >= 5


class _Counting(NumericFlow):
    """A NumericFlow that counts its restarts (a subclass may step as it likes)."""

    restarts = 0

    def restart(self, stepper, system, t0, y0, t_bound, first_step=None):
        _Counting.restarts += 1
        return super().restart(stepper, system, t0, y0, t_bound, first_step)


def test_a_numeric_flow_subclass_runs_in_the_engine(compile_at_once, kernel_impacts):
    """Even with the kernel warm for these callables, a subclass of NumericFlow is stepped by
    the engine through its own methods."""
    system = vibrating_table(0.8, 1.2)
    hybrid.simulate(system, [0.05], [4.905], (0.0, 1e3), max_impacts=50)  # warm
    kernel_impacts.clear()
    _Counting.restarts = 0
    hybrid.simulate(system, [0.05], [4.905], (0.0, 1e3), max_impacts=50, flow=_Counting())
    assert not kernel_impacts and _Counting.restarts >= 40


# -- what it takes ------------------------------------------------------------------------------

def test_a_short_run_is_the_engines_record_for_record(kernel_impacts):
    """Fewer impacts than COMPILE_AFTER and no kernel compiled for these callables: the
    engine's run itself (bitwise)."""
    system = vibrating_table(0.8, 0.9)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(_numeric_run, "_WARM", set())
        fast, slow = _both(system, [0.3], [1.0], (0.0, 20.0))
    assert not kernel_impacts
    assert np.array_equal(fast.t, slow.t) and np.array_equal(fast.v, slow.v)


@pytest.mark.parametrize("flow, events", [
    (NumericFlow("Radau"), ()),
    (NumericFlow(options={"first_step": 1e-3}), ()),
    (NumericFlow(compiled=False), ()),
    (NumericFlow(), (hybrid.ImpactEvent(0, 3),)),
])
def test_other_methods_options_and_events_run_in_the_engine(compile_at_once, kernel_impacts,
                                                            flow, events):
    hybrid.simulate(vibrating_table(0.8, 1.2), [0.05], [4.905], (0.0, 10.0), flow=flow,
                    events=events)
    assert not kernel_impacts


def _python_only(t):
    return -G + 0.0 * t


def _calls_python(t, q, v):
    return np.array([_python_only(t)])


def test_a_force_that_does_not_compile_runs_in_the_engine(compile_at_once, kernel_impacts):
    table = vibrating_table(0.8, 1.2)
    system = hybrid.MechanicalSystem(table.mass, _calls_python, table.constraints,
                                     period=1.0)
    traj = hybrid.simulate(system, [0.05], [4.905], (0.0, 1e4), max_impacts=50)
    assert not kernel_impacts and len(traj.impacts) == 50


def _nan_after(t, q, v, t_nan):
    return np.array([-G + 0.0 * np.log(t_nan - t)])


@pytest.mark.filterwarnings("ignore:invalid value encountered", "ignore:divide by zero")
def test_a_force_that_turns_non_finite_raises_the_engines_error(compile_at_once, kernel_impacts):
    """The force turns NaN at t = 30: the kernel hands the flight back, the engine raises its
    SimulationError with the record so far (every impact before t = 30)."""
    import functools

    table = vibrating_table(0.8, 1.2)
    system = hybrid.MechanicalSystem(table.mass, functools.partial(_nan_after, t_nan=30.0),
                                     table.constraints, period=1.0)
    with pytest.raises(hybrid.SimulationError, match="force") as err:
        hybrid.simulate(system, [0.05], [4.905], (0.0, 1e4), max_impacts=100)
    assert sum(kernel_impacts) > 10
    times = err.value.trajectory.impact_times
    assert times.size >= 25 and times[-1] < 30.0


def test_numeric_flow_compiled_must_be_a_bool():
    with pytest.raises(ValueError, match="`compiled` must be"):
        NumericFlow(compiled="yes")


def _far_floor(t, q, d):
    return q[0] + d


def _unit(t, q):
    return np.ones_like(q)


def _oscillator(t, q, v, zeta, omega):
    return np.array([np.cos(omega * t) - q[0] - 2.0 * zeta * v[0]])


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("h0", [5.0, 1e-6])
def test_the_kernels_controller_takes_scipys_steps(method, h0):
    """The forced oscillator leaving a far floor (f = x + 100, never reached) at ẋ = 20, from
    a first step of 5 (rejected down by the factor bound 0.2: 10 periods/2π) or 1e-6 (grown by
    the bound 10): the kernel's step ends are scipy's solver's from the same first step, to
    1e-7 relative over 15 steps (measured: 7e-9; each error estimate, a difference of the
    stages, rounds to ~1e-9 of itself), and from 1e-6 over the first 2, where the bound holds
    (the next sizes come from error estimates at round-off, which differ between orders)."""
    import functools

    c = hybrid.Constraint(functools.partial(_far_floor, d=100.0), _unit, name="floor")
    system = hybrid.MechanicalSystem(np.eye(1), functools.partial(_oscillator, zeta=0.05,
                                                                  omega=2.0), [c],
                                     period=np.pi)
    q, v = np.array([0.0]), np.array([20.0])
    force = _compiled_numeric.compile_force(system, 0.0, q, v)
    cc = _compiled_numeric._compiled.compile_constraint(c, 0.0, q)
    n, cap = 1, 4096
    out = (np.empty(4), *(np.empty((4, n)) for _ in range(3)), *(np.empty(4) for _ in range(3)),
           np.empty(4, dtype=np.int64))
    steps = (np.empty(cap), np.empty(cap), np.empty(cap), np.empty((cap, 2)), np.empty((cap, 2)),
             np.empty((cap, 7, 2)), np.empty(1))
    settings = (np.eye(1), np.eye(1), 1.0, 1e-10, 1e-12, np.inf, np.pi / 16, 20.0, 4, 0.5,
                1e-6, 10, 1e-3)
    zeno = np.array([np.nan, np.nan, 0.0, 0.0])
    code, k, _ = _compiled_numeric.flights(*force, cc, method, (0.0, q, v, h0, 20.0, 1e-14),
                                           settings, zeno, out, steps)
    assert code == _compiled_numeric.END and k == 0  # no impact before t = 20
    first = min(h0, 0.25 * 20.0 / 1.0)  # the restart step: ∇f·a = 1 − 2ζ·20 = −1
    solver = (DOP853 if method == "DOP853" else RK45)(
        lambda t, y: [y[1], np.cos(2.0 * t) - y[0] - 0.1 * y[1]], 0.0, [0.0, 20.0], 20.0,
        rtol=1e-10, atol=1e-12, first_step=first)
    m = 15 if h0 > 1 else 2
    ends = []
    for _ in range(m):
        solver.step()
        ends.append(solver.t)
    assert np.allclose(steps[2][:m], ends, rtol=1e-7, atol=0)
