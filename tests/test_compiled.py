"""The compiled exact flights (hybrid._compiled, the `fast` extra): the same impacts as the
exact flights in Python, exact per flight, and the hand-back to Python wherever a flight is not
plain. The whole file needs numba; without it (the oldest-dependencies job) the Python path
runs everywhere, and test_exact.py covers it."""

import functools

import numpy as np
import pytest

import hybrid
import hybrid._exact as exact
from hybrid import ParabolicFlow, Status
from systems.bouncing_ball import (
    fixed_floor,
    flight_errors,
    period_m_orbit,
    vibrating_table,
)

pytest.importorskip("numba")
from hybrid import _compiled  # noqa: E402 (needs numba)

G, OMEGA = 9.81, 2 * np.pi


@pytest.fixture
def compile_at_once(monkeypatch):
    """Compile at the first impact (not after COMPILE_AFTER impacts made in Python)."""
    monkeypatch.setattr(exact, "COMPILE_AFTER", 0)


@pytest.fixture
def kernel_calls(monkeypatch):
    """The number of impacts each call of the kernel made."""
    calls = []
    run = _compiled.plain_flights

    def counted(*args):
        k = run(*args)
        calls.append(k)
        return k

    monkeypatch.setattr(_compiled, "plain_flights", counted)
    return calls


def _both(system, q0, v0, span, **kw):
    fast = hybrid.simulate(system, q0, v0, span, flow=ParabolicFlow(), **kw)
    slow = hybrid.simulate(system, q0, v0, span, flow=ParabolicFlow(compiled=False), **kw)
    return fast, slow


def test_compiled_flights_give_the_python_impacts(compile_at_once, kernel_calls):
    """The stable period-1 orbit (r = 0.8, Γ = 1.2): 2000 impacts, compiled and in Python,
    nearly all made by the kernel, equal to the round-off of the gap over the landing speed:
    64 ε (1 + ωt)(a + |q|)/|ḟ₋| in t (the phase ωt of the table is rounded to ε ωt), twice
    that with the difference of the previous state carried along the stable orbit, and Γg
    times that in v⁺."""
    fast, slow = _both(vibrating_table(0.8, 1.2), [0.05], [4.905], (0.0, 1e4), max_impacts=2000)
    assert sum(kernel_calls) >= 1990
    assert fast.status is slow.status is Status.MAX_IMPACTS and len(fast.impacts) == 2000
    a = 1.2 * G / OMEGA**2
    for x, y in zip(fast.impacts, slow.impacts):
        landing = abs(y.v_minus[0] - a * OMEGA * np.cos(OMEGA * y.t))
        bound = 128 * np.finfo(float).eps * (1 + OMEGA * y.t) * (a + abs(y.q[0])) / landing
        assert abs(x.t - y.t) <= bound and abs(x.v_plus[0] - y.v_plus[0]) <= 1.2 * G * bound


def test_every_compiled_flight_is_the_exact_parabola(compile_at_once, kernel_calls):
    """The period-5 window (r = 0.5, Γ = 3.2), 3000 impacts: each flight against
    exact_table_impacts from its recorded post-impact state, 1e-11 in t and in v relative to
    |v| + aω (flights leaving the table at ≥ 1e-2)."""
    traj = hybrid.simulate(vibrating_table(0.5, 3.2), [0.05], [3.0], (0.0, 1e4),
                           max_impacts=3000, flow=ParabolicFlow())
    assert sum(kernel_calls) >= 2900
    worst_t, worst_v, checked = flight_errors(traj, 0.5, 3.2)
    assert checked >= 2900 and worst_t <= 1e-11 and worst_v <= 1e-11


def test_records_of_compiled_flights(compile_at_once):
    """Both sides of each impact, its impulse A Δv and P_n, and the dense output is the exact
    parabola between impacts."""
    traj = hybrid.simulate(vibrating_table(0.8, 1.2), [0.05], [4.905], (0.0, 1e3),
                           max_impacts=300, flow=ParabolicFlow())
    assert traj.t.size == 601 and len(traj.impacts) == 300
    for k in (5, 150, 298):
        prev, nxt = traj.impacts[k], traj.impacts[k + 1]
        assert traj.t[2 * k + 1] == traj.t[2 * k + 2] == prev.t
        assert traj.v[2 * k + 2, 0] == prev.v_plus[0]
        dv = prev.v_plus - prev.v_minus
        assert prev.impulse[0] == pytest.approx(dv[0], rel=1e-15)
        assert prev.impulse_normal == pytest.approx(dv[0], rel=1e-14)
        tau = 0.37 * (nxt.t - prev.t)
        q, v = traj(prev.t + tau)
        assert abs(q[0] - (prev.q[0] + prev.v_plus[0] * tau - 0.5 * G * tau**2)) <= 1e-12
        assert abs(v[0] - (prev.v_plus[0] - G * tau)) <= 1e-12


def test_chattering_and_contact_go_back_to_python_and_the_engine(compile_at_once):
    """r = 0.5, Γ = 1.02: the kernel stops before each accumulating sequence; the contacts,
    their entries and lift-offs are those of the Python path."""
    fast, slow = _both(vibrating_table(0.5, 1.02), [0.3], [0.0], (0.0, 8.0))
    assert len(fast.contacts) == len(slow.contacts) >= 6
    for a, b in zip(fast.contacts, slow.contacts):
        assert a.entered_by is b.entered_by and a.ended_by is b.ended_by
        assert abs(a.t_start - b.t_start) <= 1e-9 and abs(a.t_end - b.t_end) <= 1e-9
    assert len(fast.impacts) == len(slow.impacts)


def test_a_floor_zeno_sequence_ends_where_python_ends_it(compile_at_once):
    """A ball dropped on a fixed floor with contact STOP: the kernel counts the shrinking
    intervals as the engine's ZenoMonitor does and hands the last ones back: same ZENO
    ending, same impacts."""
    stop = hybrid.EngineOptions(contact=hybrid.ContactHandling.STOP)
    fast, slow = _both(fixed_floor(0.8), [1.0], [0.0], (0.0, 20.0), options=stop)
    assert fast.status is slow.status is Status.ZENO and fast.message == slow.message
    assert len(fast.impacts) == len(slow.impacts)
    assert np.max(np.abs(fast.impact_times - slow.impact_times)) <= 1e-12


def test_max_impacts_is_exact_across_kernel_chunks(compile_at_once):
    traj = hybrid.simulate(vibrating_table(0.8, 1.2), [0.05], [4.905], (0.0, 1e5),
                           max_impacts=2500, flow=ParabolicFlow())
    assert len(traj.impacts) == 2500 and traj.status is Status.MAX_IMPACTS


def test_a_force_that_changes_is_located_by_the_python_flights(compile_at_once):
    """A force that changes at t = 500: the kernel's stretch across it fails the end check
    and is redone in Python, which raises at the first impact after it (the record so far
    kept), as without the kernel."""
    table = vibrating_table(0.8, 1.2)
    system = hybrid.MechanicalSystem(np.eye(1), functools.partial(_drifting, after=500.0),
                                     table.constraints, period=1.0)
    with pytest.raises(hybrid.SimulationError,
                       match="ParabolicFlow needs a constant acceleration") as err:
        hybrid.simulate(system, [0.05], [4.905], (0.0, 1e4), flow=ParabolicFlow())
    with pytest.raises(hybrid.SimulationError) as ref:
        hybrid.simulate(system, [0.05], [4.905], (0.0, 1e4), flow=ParabolicFlow(compiled=False))
    assert len(err.value.trajectory.impacts) == len(ref.value.trajectory.impacts) >= 400


def _drifting(t, q, v, after):
    return np.array([-G * (1.0 + 1e-6 * (t > after))])


def test_a_partial_with_keyword_only_parameters_is_not_compiled():
    def gap(t, q, *, a):
        return q[0] - a

    c = hybrid.Constraint(functools.partial(gap, a=0.0), lambda t, q: np.ones_like(q))
    assert _compiled.compile_constraint(c, 0.0, np.array([1.0])) is None


@pytest.mark.parametrize("fn", [functools.partial(lambda t, q, a: q[0] - a, 0.0),  # positional
                                functools.partial(lambda t, q, a: q[0] - a, a=True),  # a bool
                                len])  # not a Python function
def test_only_plain_functions_with_number_parameters_are_split(fn):
    assert _compiled._split(fn, 2) is None


def test_uncompilable_callables_run_in_python(compile_at_once, kernel_calls):
    """A gap numba does not compile (it calls a Python object): the Python flights, unchanged."""
    table = vibrating_table(0.8, 1.2)
    c = table.constraints[0]
    opaque = hybrid.Constraint(lambda t, q: float(np.asarray(c.gap(t, q))) + 0 * len([1]),
                               c.gradient, velocity=c.velocity, law=c.law, name="table")
    system = hybrid.MechanicalSystem(np.eye(1), table.force, [opaque], period=1.0)
    traj = hybrid.simulate(system, [0.05], [4.905], (0.0, 100.0), max_impacts=50,
                           flow=ParabolicFlow())
    assert not kernel_calls and len(traj.impacts) == 50


def test_without_numba_the_flights_run_in_python(compile_at_once, kernel_calls, monkeypatch):
    monkeypatch.setattr(_compiled, "numba", None)
    traj = hybrid.simulate(vibrating_table(0.8, 1.2), [0.05], [4.905], (0.0, 100.0),
                           max_impacts=50, flow=ParabolicFlow())
    assert not kernel_calls and len(traj.impacts) == 50


def test_compiled_must_be_a_bool():
    with pytest.raises(ValueError, match="`compiled` must be"):
        ParabolicFlow(compiled="yes")


def test_a_force_that_changes_between_checks_of_a_chunk_is_not_accepted(compile_at_once):
    """1.5 g on t ∈ [30, 32] only: every compiled impact is checked, so the stretch stops
    before the first impact in the window and Python raises there, as without the kernel."""
    base = vibrating_table(0.5, 3.2)

    def force(t, q, v):
        return np.array([-G * (1.5 if 30.0 <= t <= 32.0 else 1.0)])

    system = hybrid.MechanicalSystem(np.eye(1), force, base.constraints, period=base.period)
    for compiled in (True, False):
        with pytest.raises(hybrid.SimulationError, match="needs a constant acceleration"):
            hybrid.simulate(system, [0.05], [3.0], (0.0, 100.0),
                            flow=ParabolicFlow(compiled=compiled))


def test_a_periodic_orbit_runs_in_the_kernel(compile_at_once, kernel_calls):
    """The stable period-1 orbit (r = 0.5, Γ = 1.4): equal intervals count as shrinking for
    the Zeno monitor, whose speed test does not fire; the kernel runs on (before, it stopped
    at every impact and Python redid each flight)."""
    orbit = period_m_orbit(0.5, 1.4, 1)
    assert orbit.stable
    traj = hybrid.simulate(vibrating_table(0.5, 1.4), [orbit.height], [orbit.v_plus],
                           (orbit.t, orbit.t + 1e4), max_impacts=3000, flow=ParabolicFlow())
    assert len(traj.impacts) == 3000 and sum(kernel_calls) >= 2990 and len(kernel_calls) <= 20
