"""The compiled ensemble kernel (hybrid._compiled_ensemble, the `fast` extra): it makes the
plain impacts, hands every other flight back to numpy before flying it, and compiles only what
it can check. The physics of the vectorized path (exact flights, Zeno, ends, errors) is tested
on both implementations in tests/test_ensemble.py; the whole file needs numba."""

import functools
import math
import threading

import numpy as np
import pytest

import hybrid
from hybrid import ParabolicFlow, Status
from systems.bouncing_ball import (
    ensemble_flight_errors,
    fixed_floor,
    period_m_orbit,
    vibrating_table,
)

pytest.importorskip("numba")
from hybrid import _compiled_ensemble, _ensemble  # noqa: E402 (needs numba)

G, OMEGA = 9.81, 2 * np.pi


@pytest.fixture
def kernel_impacts(monkeypatch):
    """The impacts the kernel made, launch by launch (it compiles from the first round)."""
    monkeypatch.setattr(_ensemble, "COMPILE_AFTER", 0)
    made = []
    run = _compiled_ensemble.members

    def counted(cc, rows, state, *args):
        before = int(state[5][rows].sum())
        handed = run(cc, rows, state, *args)
        made.append(int(state[5][rows].sum()) - before)
        return handed

    monkeypatch.setattr(_compiled_ensemble, "members", counted)
    return made


def _starts(gamma, M, seed=3):
    a = gamma * G / OMEGA**2
    rng = np.random.default_rng(seed)
    return (a + rng.uniform(0.01, 0.5, M))[:, None], rng.uniform(-1.0, 3.0, M)[:, None]


def test_the_kernel_makes_the_plain_impacts_and_every_flight_is_exact(kernel_impacts):
    """r = 0.8, Γ = 1.2, 200 members × 80 impacts: the kernel makes over 95% of the impacts,
    and every flight leaving the table at ≥ 1e-2 is the exact one (exact_table_impacts from
    the recorded post-impact state) to 1e-10 in t, v⁻ and v⁺ (docs/guide/ensembles.md's claim for
    the ensemble: the gap's round-off at t ~ 10³ over the leaving speed, for any method)."""
    q0, v0 = _starts(1.2, 200)
    ens = hybrid.simulate_ensemble(vibrating_table(0.8, 1.2), q0, v0, (0.0, 1e3),
                                   max_impacts=80, flow=ParabolicFlow())
    assert sum(kernel_impacts) >= 0.95 * ens.count.sum()
    worst, checked = ensemble_flight_errors(ens, 0.8, 1.2)
    assert checked > 10_000 and worst <= 1e-10


def test_the_kernel_gives_numpys_impacts_on_the_stable_orbit(kernel_impacts):
    """On the stable period-1 orbit (r = 0.8, Γ = 0.9) differences do not grow: from 20
    starts 1 cm above its impact point, leaving at v⁺ ± 0.3, the kernel's 100 impacts each
    are numpy's to 1e-12 in t (the two refine the same roots to a few ulp, by other steps)
    and Γg times that in v⁺, with the same ends."""
    orbit = period_m_orbit(0.8, 0.9)
    q0 = np.full((20, 1), orbit.height + 0.01)
    v0 = orbit.v_plus + np.linspace(-0.3, 0.3, 20)[:, None]
    system = vibrating_table(0.8, 0.9)
    span = (orbit.t, 200.0)
    fast = hybrid.simulate_ensemble(system, q0, v0, span, max_impacts=100,
                                    flow=ParabolicFlow())
    slow = hybrid.simulate_ensemble(system, q0, v0, span, max_impacts=100,
                                    flow=ParabolicFlow(compiled=False))
    assert sum(kernel_impacts) >= 0.95 * fast.count.sum()
    assert np.all(fast.count == 100) and np.array_equal(fast.count, slow.count)
    assert list(fast.status) == list(slow.status)
    assert np.nanmax(np.abs(fast.t - slow.t)) <= 1e-12
    assert np.nanmax(np.abs(fast.v_plus - slow.v_plus)) <= 1e-11
    assert np.array_equal(fast.constraint, slow.constraint)


# -- the hand-backs, on the kernel itself -------------------------------------------------------

def _bump_gap(t, q, quartic, quadratic):
    return q[1] + quartic * q[0] ** 4 + quadratic * q[0] ** 2


def _bump_gradient(t, q, quartic, quadratic):
    out = np.empty_like(q)
    out[0] = 4 * quartic * q[0] ** 3 + 2 * quadratic * q[0]
    out[1] = 1.0
    return out


def _bump(quartic, quadratic):
    return hybrid.Constraint(gap=functools.partial(_bump_gap, quartic=quartic,
                                                   quadratic=quadratic),
                             gradient=functools.partial(_bump_gradient, quartic=quartic,
                                                        quadratic=quadratic),
                             vectorized=True, name="bump")


def _launch(c, q, v, h, t_end=10.0, K=3, sep=None, a=None, e=1.0):
    """One member through the kernel from a post-impact state: (how it left, count, t)."""
    q, v = np.array([q], dtype=float), np.array([v], dtype=float)
    sep = float(v[0, -1]) if sep is None else sep  # ḟ₊ of a floor-like gap
    a = np.zeros(q.shape[1]) if a is None else a
    cc = _compiled_ensemble.compile_vectorized(c, 0.0, q)
    assert cc is not None
    n = q.shape[1]
    state = (np.zeros(1), q, v, np.array([a], dtype=float), np.array([sep]),
             np.zeros(1, dtype=int))
    out = (np.full((1, K), np.nan), *(np.full((1, K, n), np.nan) for _ in range(3)))
    ended = _compiled_ensemble.members(cc, np.arange(1), state, (np.eye(n), e, h, t_end, K),
                                       out)
    return int(ended[0]), int(state[5][0]), out[0][0]


def test_a_dip_between_samples_is_handed_to_numpy_before_the_flight():
    """The bump of tests/test_ensemble.py (gap < 0 only on ~0.1 h inside one interval,
    h = 1): the kernel does not fly it, it hands the member back with nothing recorded; a
    bump crossed with a sign change at the samples is flown to its closed-form root."""
    ended, count, _ = _launch(_bump(1.0, 0.2), [-2.1, -1e-3], [1.0, 0.0], h=1.0, sep=1.0)
    assert ended == _compiled_ensemble.HANDED and count == 0
    # z0 = -0.5: the gap is negative over a wide interval, a sign change between samples
    ended, count, t = _launch(_bump(1.0, 0.2), [-2.1, -0.5], [1.0, 0.0], h=1.0, K=1,
                              sep=1.0)
    y = (-0.2 + np.sqrt(0.2**2 + 4 * 0.5)) / 2
    assert ended == _compiled_ensemble.MAX_IMPACTS and count == 1
    assert abs(t[0] - (2.1 - np.sqrt(y))) <= 1e-12


def test_a_surface_that_does_not_separate_ends_the_member_as_numpy_does():
    """ḟ₊ below 1000× round-off over h (chattering accumulated), ḟ₊ = 0 or NaN: ZENO, as in
    numpy, nothing recorded; so too a first sample at round-off (a start 1e-13 below the
    floor rising at 1e-10); ḟ₊ < 0 (numpy then samples from 1e-9 h on) goes back to numpy."""
    floor = fixed_floor(0.5).constraints[0]
    for sep in (1e-14, 0.0, math.nan):
        assert _launch(floor, [0.0], [sep], h=0.05, sep=sep, a=(-G,))[:2] == (
            _compiled_ensemble.ZENO, 0)
    assert _launch(floor, [-1e-13], [1e-10], h=0.05, sep=1.0, a=(-G,))[:2] == (
        _compiled_ensemble.ZENO, 0)
    assert _launch(floor, [0.0], [1.0], h=0.05, sep=-1.0, a=(-G,))[:2] == (
        _compiled_ensemble.HANDED, 0)


def test_the_end_of_the_span_completes_the_member():
    """No crossing before t_end (0.1 s of a 0.204 s flight), or a root beyond it (t_end =
    0.2 in the window that holds it): COMPLETED, nothing recorded; before it, the floor's
    closed-form impacts 2v/g, 2v/g + 2ev/g."""
    floor = fixed_floor(0.5).constraints[0]
    for t_end in (0.1, 0.2):
        assert _launch(floor, [0.0], [1.0], h=0.05, sep=1.0, a=(-G,), t_end=t_end)[:2] == (
            _compiled_ensemble.COMPLETED, 0)
    ended, count, t = _launch(floor, [0.0], [1.0], h=0.05, sep=1.0, a=(-G,), t_end=10.0,
                              K=2, e=0.5)
    assert ended == _compiled_ensemble.MAX_IMPACTS and count == 2
    assert np.allclose(t, [2 / G, 2 / G + 1 / G], rtol=0, atol=1e-14)


def test_the_later_windows_hold_every_interval():
    """A flight through three windows (the floor, launched at 1 m/s; h = (2/g)/47.5 and
    (2/g)/71.5): its root between the samples 47h and 48h, or 71h and 72h, is found at the
    closed form 2/g, every interval of the later windows h·(24k … 24k + 24) being tested."""
    floor = fixed_floor(0.5).constraints[0]
    for parts in (47.5, 71.5):
        ended, count, t = _launch(floor, [0.0], [1.0], h=2 / G / parts, sep=1.0, a=(-G,), K=1)
        assert ended == _compiled_ensemble.MAX_IMPACTS and abs(t[0] - 2 / G) <= 1e-14


_NOISE = 64 * np.finfo(float).eps  # the gaps' round-off at |q| ≪ 1


def test_the_zeno_thresholds_are_numpys_on_either_side():
    """No force (the member rises for ever): a separation at 2000 noise/h is flown (to the
    end of the span), at 500 noise/h it is ZENO (numpy: 1000 noise/ḟ₊ ≥ h); a first sample
    at noise/2 above the floor is ZENO, at 2 noise it is flown; a flight shorter than
    numpy's earliest first sample 1e-9 h (a = −1e10) is ZENO."""
    floor = fixed_floor(0.5).constraints[0]
    h = 0.05
    fast, slow = 2e3 * _NOISE / h, 0.5e3 * _NOISE / h
    assert _launch(floor, [0.0], [fast], h=h, sep=fast, t_end=1.0)[0] == \
        _compiled_ensemble.COMPLETED
    assert _launch(floor, [0.0], [slow], h=h, sep=slow, t_end=1.0)[0] == _compiled_ensemble.ZENO
    first = max(1e3 * _NOISE, 1e-9 * h)  # the first sample (ḟ₊ = 1)
    assert _launch(floor, [-first + 0.5 * _NOISE], [1.0], h=h, t_end=1.0)[0] == \
        _compiled_ensemble.ZENO
    assert _launch(floor, [-first + 2 * _NOISE], [1.0], h=h, t_end=1.0)[0] == \
        _compiled_ensemble.COMPLETED
    assert _launch(floor, [0.0], [1.0], h=1.0, a=(-1e10,), K=1)[0] == _compiled_ensemble.ZENO


def test_an_impact_exactly_at_the_end_of_the_span_is_made():
    """numpy keeps a root with t + τ ≤ t_end: q = 1 falling at 1 m/s without force lands at
    exactly t_end = 1."""
    floor = fixed_floor(0.5).constraints[0]
    assert _launch(floor, [1.0], [-1.0], h=0.05, sep=1.0, t_end=1.0, K=1)[:2] == (
        _compiled_ensemble.MAX_IMPACTS, 1)


def test_only_the_first_window_tests_its_first_sample_for_round_off():
    """A flight that grazes the floor noise/2 above it at the 24th sample (a window's end)
    flies on: only the first sample of the first window is tested for round-off."""
    floor = fixed_floor(0.5).constraints[0]
    h, acc = 0.05, 1.0
    t_min = 24 * h
    q0 = 0.5 * _NOISE + 0.5 * acc * t_min**2
    assert _launch(floor, [q0], [-acc * t_min], h=h, sep=1.0, a=(acc,), t_end=3.0)[0] == \
        _compiled_ensemble.COMPLETED


def test_the_floor_sequence_is_numpys_impact_for_impact(kernel_impacts):
    """The fixed floor from 5 heights, 200 impacts each until Zeno: the same counts, ends
    and impact times (to 1e-11) as numpy, nearly all made by the kernel."""
    h = np.array([0.3, 1.0, 2.0, 0.7, 1.3])[:, None]
    flows = (ParabolicFlow(max_step=0.05), ParabolicFlow(max_step=0.05, compiled=False))
    fast, slow = (hybrid.simulate_ensemble(fixed_floor(0.5), h, np.zeros((5, 1)), (0.0, 50.0),
                                           max_impacts=200, flow=flow) for flow in flows)
    assert sum(kernel_impacts) >= 0.9 * fast.count.sum()
    assert np.array_equal(fast.count, slow.count) and list(fast.status) == list(slow.status)
    assert np.nanmax(np.abs(fast.t - slow.t)) <= 1e-11


def _contiguous_gap(t, q):
    return q.reshape(q.shape)[0]  # numba: reshape() supports contiguous arrays only


def test_callables_get_contiguous_windows():
    """A gap that numba compiles only for contiguous arrays runs in the kernel: its windows
    are contiguous work arrays, as in the check of compile_vectorized."""
    floor = fixed_floor(0.5).constraints[0]
    c = hybrid.Constraint(gap=_contiguous_gap, gradient=floor.gradient, law=floor.law,
                          vectorized=True)
    assert _compiled_ensemble.compile_vectorized(c, 0.0, np.array([[1.0], [2.0]])) is not None
    assert _launch(c, [0.0], [1.0], h=0.05, a=(-G,), K=2, e=0.5)[:2] == (
        _compiled_ensemble.MAX_IMPACTS, 2)


def _nan_after(t, q, a, omega, t_nan):
    return q[0] - a * np.sin(omega * t) + 0.0 * np.log(t_nan - t)


@pytest.mark.filterwarnings("ignore:invalid value encountered in log")
def test_a_callable_that_turns_non_finite_raises_numpys_error():
    """The gap turns NaN at t = 5: the kernel hands the member back and numpy raises its
    error naming the callable, as without the kernel."""
    table = vibrating_table(0.8, 0.9)
    c = table.constraints[0]
    a = 0.9 * G / OMEGA**2
    bad = hybrid.Constraint(gap=functools.partial(_nan_after, a=a, omega=OMEGA, t_nan=5.0),
                            gradient=c.gradient, velocity=c.velocity, law=c.law,
                            vectorized=True, name="table")
    system = hybrid.MechanicalSystem(table.mass, table.force, [bad], period=1.0)
    messages = []
    for flow in (ParabolicFlow(), ParabolicFlow(compiled=False)):
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr(_ensemble, "COMPILE_AFTER", 0)
            with pytest.raises(ValueError, match="gap") as err:
                hybrid.simulate_ensemble(system, [[0.3], [0.5]], [[0.0], [0.0]], (0.0, 50.0),
                                         max_impacts=100, flow=flow)
        messages.append(str(err.value).split(" of shape ")[0])
    # (the shapes and values sampled differ: other members are in numpy's round)
    assert messages[0] == messages[1] and "must return finite values" in messages[0]


# -- when it compiles ---------------------------------------------------------------------------

def test_the_kernel_compiles_once_the_callables_have_made_compile_after_impacts(monkeypatch):
    """Ensembles of these callables in numpy until those made and the next one's possible
    impacts (members × max_impacts) reach COMPILE_AFTER (compiling takes seconds): then the
    kernel, and from then on at any size; never with ParabolicFlow(compiled=False)."""
    launches = []
    run = _compiled_ensemble.members
    monkeypatch.setattr(_compiled_ensemble, "members",
                        lambda *args: launches.append(1) or run(*args))
    monkeypatch.setattr(_compiled_ensemble, "_WARM", set())
    monkeypatch.setattr(_ensemble, "_MADE", {})
    monkeypatch.setattr(_ensemble, "COMPILE_AFTER", 60)
    system = vibrating_table(0.8, 0.9)

    def ensemble(compiled=True):
        return hybrid.simulate_ensemble(system, [[0.3]], [[1.0]], (0.0, 50.0),
                                        max_impacts=20, flow=ParabolicFlow(compiled=compiled))

    first = ensemble()
    assert not launches and first.count[0] == 20  # 0 + 20 < 60
    ensemble()
    assert not launches  # 20 made + 20 possible < 60
    ensemble()
    assert launches  # 40 made + 20 possible
    monkeypatch.setattr(_ensemble, "COMPILE_AFTER", math.inf)
    launches.clear()
    again = ensemble()
    assert launches  # warm now
    assert np.nanmax(np.abs(again.t - first.t)) <= 1e-12
    launches.clear()
    ensemble(compiled=False)
    assert not launches


def test_every_table_of_a_sweep_reuses_the_compiled_kernel(kernel_impacts):
    """The table's Γ is a parameter (an argument of the compiled callables): ensembles at
    another Γ and another r run the kernel compiled for the first, with no new signature."""
    def ensemble(r, gamma):
        return hybrid.simulate_ensemble(vibrating_table(r, gamma), [[0.3], [0.5]],
                                        [[1.0], [0.0]], (0.0, 50.0), max_impacts=20,
                                        flow=ParabolicFlow())

    ensemble(0.8, 0.9)
    signatures = len(_compiled_ensemble._KERNEL[0].signatures)
    kernel_impacts.clear()
    ensemble(0.8, 1.2)
    ensemble(0.5, 3.2)
    assert sum(kernel_impacts) > 40
    assert len(_compiled_ensemble._KERNEL[0].signatures) == signatures


def _python_only(t):
    return 0.0 * t


def _calls_python(t, q):
    return q[0] - _python_only(t)


def _shifted(t, q, *, shift):
    return q[0] - shift


@pytest.mark.parametrize("gap", [_calls_python, functools.partial(_shifted, shift=0.0)])
def test_callables_the_kernel_cannot_run_leave_numpy_alone(gap):
    """A gap calling plain Python (numba cannot compile it) or a partial binding a
    keyword-only parameter (the kernel passes parameters by position): no kernel, numpy's
    impacts."""
    floor = fixed_floor(0.5).constraints[0]
    c = hybrid.Constraint(gap=gap, gradient=floor.gradient, law=floor.law, vectorized=True)
    Q = np.array([[1.0], [2.0]])
    assert _compiled_ensemble.compile_vectorized(c, 0.0, Q) is None
    system = hybrid.MechanicalSystem(np.eye(1), fixed_floor(0.5).force, [c])
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(_ensemble, "COMPILE_AFTER", 0)
        ens = hybrid.simulate_ensemble(system, Q, np.zeros((2, 1)), (0.0, 50.0),
                                       max_impacts=30, flow=ParabolicFlow(max_step=0.05))
    assert ens.t[0, 0] == pytest.approx(math.sqrt(2 / G), abs=1e-12)
    assert all(s is Status.ZENO for s in ens.status)


def test_ensembles_in_two_threads_launch_the_kernel_one_at_a_time(kernel_impacts):
    """numba's default threading layer aborts on two launches at once: the launches are
    serialized, and each thread gets the ensemble it gets alone."""
    q0, v0 = _starts(1.2, 50)
    system = vibrating_table(0.8, 1.2)

    def run():
        return hybrid.simulate_ensemble(system, q0, v0, (0.0, 100.0), max_impacts=40,
                                        flow=ParabolicFlow())

    alone = run()
    results = [None, None]

    def worker(j):
        results[j] = run()

    threads = [threading.Thread(target=worker, args=(j,)) for j in range(2)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    for res in results:
        assert np.array_equal(res.t, alone.t, equal_nan=True)
