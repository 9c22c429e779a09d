"""simulate_ensemble: the vectorized exact flights against closed forms and the engine.

The tests of the vectorized path run on both of its implementations (the `path` fixtures):
numpy alone, and with the compiled kernel of hybrid._compiled_ensemble (the `fast` extra,
numba) making the plain impacts from the first round on; tests/test_compiled_ensemble.py
tests what is the kernel's own (its hand-backs to numpy, when it compiles).
"""

import contextlib
import math

import numpy as np
import pytest

import hybrid
from hybrid import ParabolicFlow, Status, _compiled, _ensemble
from hybrid.relief import Sawtooth
from systems.bouncing_ball import (
    ensemble_flight_errors,
    exact_table_impacts,
    fixed_floor,
    floor_impact_times,
    vibrating_table,
)
from systems.rigid_body import rod
from systems.vibrating_bowl import RoughBowl

G, OMEGA = 9.81, 2 * np.pi
STOP = hybrid.EngineOptions(contact=hybrid.ContactHandling.STOP)


PATHS = ["numpy", pytest.param("compiled", marks=pytest.mark.skipif(
    not _compiled.available(), reason="the compiled kernel needs numba (`fast` extra)"))]


@contextlib.contextmanager
def vectorized_path(name):
    """The vectorized path in numpy alone, or with the compiled kernel from the first round."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(_ensemble, "COMPILE_AFTER", 0 if name == "compiled" else math.inf)
        if name == "numpy" and _compiled.available():
            from hybrid import _compiled_ensemble
            mp.setattr(_compiled_ensemble, "_WARM", set())  # a warm kernel would run too
        yield


@pytest.fixture(params=PATHS)
def path(request):
    with vectorized_path(request.param):
        yield request.param


def _table_starts(gamma, M, seed=1):
    a = gamma * G / OMEGA**2
    rng = np.random.default_rng(seed)
    return (a + rng.uniform(0.01, 0.5, M))[:, None], rng.uniform(-1.0, 3.0, M)[:, None]


@pytest.fixture(scope="module", params=PATHS)
def period5_window(request):
    """40 members in the period-5 window (r = 0.5, Γ = 3.2), 60 impacts, chattering included."""
    q0, v0 = _table_starts(3.2, 40)
    with vectorized_path(request.param):
        ens = hybrid.simulate_ensemble(vibrating_table(0.5, 3.2), q0, v0, (0.0, 400.0),
                                       max_impacts=60, flow=ParabolicFlow())
    return q0, v0, ens


def test_every_flight_is_the_exact_parabola_to_1e10(period5_window):
    """From each recorded post-impact state the next impact is that of the exact flight
    (exact_table_impacts, root finding on the parabola from the table position) to 1e-10 in
    t, v⁻, v⁺. Flights leaving the table at under 1e-2 are left out: the gap is evaluated to
    ~1e-14 at these times (sin ωt at t ~ 100), which moves the end of a flight by 1e-14/ḟ₊ and
    its velocities by Γg ≈ 31 times that, for any method (the next test bounds the gap)."""
    _, _, ens = period5_window
    worst, checked = ensemble_flight_errors(ens, 0.5, 3.2)
    assert checked > 1000 and worst <= 1e-10


def test_slow_flights_end_within_the_conditioning_of_their_landing(period5_window):
    """The flights the previous test leaves out (leaving the table at under 1e-2: chattering)
    land slowly, so that their end is known only to the gap's round-off over the landing
    speed |ġ₋|: each ends within 1e-15 (1 + ωt)/|ġ₋| of the exact flight (exact_table_impacts),
    a tenth of the gap's evaluation error ~1e-14 (1 + ωt), although the root search stops
    where its steps stall at the gap's noise rather than at a 4-ulp bracket."""
    _, _, ens = period5_window
    a = 3.2 * G / OMEGA**2
    worst, checked = 0.0, 0
    for i in range(len(ens)):
        for k in range(ens.count[i] - 1):
            t, w = ens.t[i, k], ens.v_plus[i, k, 0]
            if not 0 < w - a * OMEGA * np.cos(OMEGA * t) < 1e-2:
                continue
            te, wm, _ = exact_table_impacts(0.5, 3.2, t, a * np.sin(OMEGA * t), w, 1)
            landing = abs(wm[0] - a * OMEGA * np.cos(OMEGA * te[0]))
            bound = 1e-15 * (1 + OMEGA * te[0]) / landing
            worst = max(worst, abs(te[0] - ens.t[i, k + 1]) / bound)
            checked += 1
    # (members end ZENO where simulate(contact=STOP) does, so about 40 such flights remain)
    assert checked > 30 and worst <= 1.0


def test_every_recorded_impact_is_on_the_table_to_round_off(period5_window):
    _, _, ens = period5_window
    a = 3.2 * G / OMEGA**2
    assert np.nanmax(np.abs(ens.q[..., 0] - a * np.sin(OMEGA * ens.t))) <= 1e-12


def test_first_impacts_from_the_starts_are_exact(period5_window):
    q0, v0, ens = period5_window
    for i in range(len(ens)):
        te, wm, wp = exact_table_impacts(0.5, 3.2, 0.0, q0[i, 0], v0[i, 0], 1)
        assert abs(te[0] - ens.t[i, 0]) <= 1e-12 and abs(wp[0] - ens.v_plus[i, 0, 0]) <= 1e-11


def test_stable_orbit_sequence_matches_the_exact_reference(path):
    """On the stable period-1 orbit (r = 0.8, Γ = 0.9) errors do not grow: the whole sequence
    of 40 impacts equals exact_table_impacts' from the same start."""
    q0, v0 = np.array([[0.3], [0.5]]), np.array([[1.0], [0.0]])
    ens = hybrid.simulate_ensemble(vibrating_table(0.8, 0.9), q0, v0, (0.0, 100.0),
                                   max_impacts=40, flow=ParabolicFlow())
    for i in range(2):
        te, wm, wp = exact_table_impacts(0.8, 0.9, 0.0, q0[i, 0], v0[i, 0], 40)
        assert np.max(np.abs(te - ens.t[i])) <= 1e-10
        assert np.max(np.abs(wp - ens.v_plus[i, :, 0])) <= 1e-10


def test_same_impacts_as_the_numeric_engine(period5_window):
    """simulate (DOP853, rtol 1e-10) from the same starts, member by member: the same impacts
    to 1e-7 over the first 20 (the numeric flight errors are amplified by the chaotic map).
    On scipy's solver (compiled=False): once the compiled numeric kernel is warm in a process
    (after other tests), the default flow's records depend on what ran before, within the
    tolerance, which the chaotic map amplifies past 1e-7 (1.2e-7 seen)."""
    q0, v0, ens = period5_window
    system = vibrating_table(0.5, 3.2)
    for i in range(6):
        traj = hybrid.simulate(system, q0[i], v0[i], (0.0, 400.0), max_impacts=20, options=STOP,
                               flow=hybrid.NumericFlow(compiled=False))
        ts = traj.impact_times
        k = min(ts.size, ens.count[i], 20)
        assert k >= 10 and np.max(np.abs(ts[:k] - ens.t[i, :k])) <= 1e-7


def test_floor_impacts_are_the_closed_form_until_zeno(path):
    """A ball dropped on a fixed floor (r = 0.5): impact times of floor_impact_times to 1e-11;
    the impacts accumulate and each member ends with Status.ZENO before max_impacts, at the
    impact where simulate(contact=STOP) ends (its 12th: zeno_impacts = 10 shrinking
    intervals, the speed below 1e-3 of the run's first, one rate 1/2)."""
    h = np.array([0.3, 1.0, 2.0])
    ens = hybrid.simulate_ensemble(fixed_floor(0.5), h[:, None], np.zeros((3, 1)), (0.0, 50.0),
                                   max_impacts=200, flow=ParabolicFlow(max_step=0.05))
    assert all(s is Status.ZENO for s in ens.status) and np.all(ens.count == 12)
    for i in range(3):
        ref = floor_impact_times(h[i], 0.5, ens.count[i])
        assert np.max(np.abs(ref - ens.t[i, :ens.count[i]])) <= 1e-11


def test_records_are_nan_padded_after_each_members_count(period5_window):
    _, _, ens = period5_window
    assert ens.t.shape == (40, 60) and ens.q.shape == ens.v_minus.shape == (40, 60, 1)
    for i in range(len(ens)):
        k = ens.count[i]
        assert np.all(np.isfinite(ens.t[i, :k])) and np.all(np.isnan(ens.t[i, k:]))
        for arr in (ens.q, ens.v_minus, ens.v_plus):
            assert np.all(np.isfinite(arr[i, :k])) and np.all(np.isnan(arr[i, k:]))
        assert np.all(ens.constraint[i, :k] == 0) and np.all(ens.constraint[i, k:] == -1)


def test_status_says_how_each_member_ended(period5_window):
    _, _, ens = period5_window
    full = ens.count == 60
    assert all(s is Status.MAX_IMPACTS for s in ens.status[full])
    assert all(s is Status.ZENO for s in ens.status[~full]) and (~full).any()


def test_members_that_reach_the_end_of_t_span_complete(path):
    q0, v0 = np.array([[0.5], [0.7], [1.0]]), np.zeros((3, 1))  # none of them chatters
    ens = hybrid.simulate_ensemble(vibrating_table(0.8, 0.9), q0, v0, (0.0, 3.0),
                                   max_impacts=500, flow=ParabolicFlow())
    assert all(s is Status.COMPLETED for s in ens.status)
    assert np.nanmax(ens.t) <= 3.0 and np.all(ens.count < 500)


def _sliding_on_the_floor():
    """A point mass in the plane above the floor y ≥ 0 (e = 0.5, vectorized), gravity −y."""
    floor = hybrid.Constraint(_second, _up, vectorized=True, law=hybrid.Newton(0.5),
                              name="floor")
    return hybrid.MechanicalSystem(np.eye(2), _down, [floor])


def _second(t, q):
    return q[1]


def _up(t, q):
    return np.stack([np.zeros_like(q[1]), np.ones_like(q[1])])


def _down(t, q, v):
    return np.array([0.0, -G])


@pytest.mark.parametrize("member", [False, True], ids=["vectorized", "member-by-member"])
def test_a_start_on_the_surface_is_not_an_impact(path, member):
    """Members on the floor with a round-off approach (ḟ = −1e-12, −1e-14 on the table at
    rest): no impact at t = 0 (the law applied to it before: v⁺ = 5e-13), as simulate; the
    member thrown down at 2 m/s still has its impact there (v⁺ = 1)."""
    flow = None if member else ParabolicFlow(max_step=0.05)
    ens = hybrid.simulate_ensemble(_sliding_on_the_floor(), np.zeros((3, 2)),
                                   [[1.0, -1e-12], [0.0, -1e-14], [1.0, -2.0]], (0.0, 1.0),
                                   max_impacts=2, flow=flow)
    assert list(ens.count[:2]) == [0, 0]
    assert all(s in (Status.ZENO, Status.CONTACT) for s in ens.status[:2])
    assert ens.t[2, 0] == 0.0 and np.allclose(ens.v_plus[2, 0], [1.0, 1.0], rtol=1e-12)
    table = vibrating_table(0.5, 0.5)
    w = table.constraints[0].surface_velocity(0.0, np.zeros(1))
    rest = hybrid.simulate_ensemble(table, [[0.0]], [w - 1e-14], (0.0, 0.5), max_impacts=2,
                                    flow=None if member else ParabolicFlow())
    assert rest.count[0] == 0


def _unit_until(t, q):
    return np.ones_like(q) * (t < 0.9)  # ∇f = 0 from t = 0.9 on


def _height(t, q):
    return q[0]


@pytest.mark.filterwarnings("ignore:divide by zero", "ignore:invalid value")
def test_a_zero_gradient_at_an_impact_ends_the_member_failed(path):
    """A floor whose gradient vanishes from t = 0.9 on (after the first impact at 0.45):
    Newton's reset there is not defined; each member ends with Status.FAILED after its
    first impact, keeping it."""
    c = hybrid.Constraint(gap=_height, gradient=_unit_until, vectorized=True, name="floor")
    system = hybrid.MechanicalSystem(np.eye(1), fixed_floor(0.5).force, [c])
    ens = hybrid.simulate_ensemble(system, [[1.0], [1.0]], [[0.0], [0.0]], (0.0, 5.0),
                                   max_impacts=5, flow=ParabolicFlow(max_step=0.05))
    assert all(s is Status.FAILED for s in ens.status) and np.all(ens.count == 1)
    assert np.allclose(ens.t[:, 0], np.sqrt(2 / G), rtol=0, atol=1e-12)


def test_the_result_is_read_only(period5_window):
    with pytest.raises(ValueError, match="read-only"):
        period5_window[2].t[0, 0] = 1.0


def test_two_constraints_of_a_rod_match_the_engine():
    """A tilted rod falling on the floor (2 end constraints, n = 3): the same impacts, ends
    and velocities as simulate with the same ParabolicFlow, member by member."""
    system = rod(1.0, 1.0, 0.7)
    q0 = np.array([[0.0, 0.8, 0.3], [0.0, 1.0, -0.5], [0.0, 0.6, 1.2]])
    v0 = np.array([[0.1, 0.0, 1.0], [0.0, 0.0, 0.0], [0.0, 0.0, -2.0]])
    flow = ParabolicFlow(max_step=0.02)
    ens = hybrid.simulate_ensemble(system, q0, v0, (0.0, 5.0), max_impacts=15, flow=flow)
    for i in range(3):
        traj = hybrid.simulate(system, q0[i], v0[i], (0.0, 5.0), max_impacts=15, flow=flow,
                               options=STOP)
        assert [imp.constraint for imp in traj.impacts] == ens.constraint[i].tolist()
        assert np.max(np.abs(traj.impact_times - ens.t[i])) <= 1e-12
        vp = np.array([imp.v_plus for imp in traj.impacts])
        assert np.max(np.abs(vp - ens.v_plus[i])) <= 1e-9


def test_a_law_other_than_newton_is_applied_member_by_member():
    """The rough bowl (RoughImpact (2.8), 3-D, curved vibrating surface): the same impacts as
    simulate with ParabolicFlow."""
    bowl = RoughBowl(2.0, 1.2, Sawtooth(0.4), 0.8)
    q0 = np.array([[0.05, 0.0, 0.5], [0.0, -0.1, 0.8]])
    v0 = np.array([[0.0, 0.1, 0.0], [0.05, 0.0, 0.5]])
    flow = ParabolicFlow(max_step=bowl.period / 32)
    ens = hybrid.simulate_ensemble(bowl.system, q0, v0, (0.0, 60.0), max_impacts=12, flow=flow)
    for i in range(2):
        traj = hybrid.simulate(bowl.system, q0[i], v0[i], (0.0, 60.0), max_impacts=12,
                               flow=flow, options=STOP)
        k = len(traj.impacts)
        assert k == ens.count[i] == 12
        assert np.max(np.abs(traj.impact_times - ens.t[i])) <= 1e-9
        vp = np.array([imp.v_plus for imp in traj.impacts])
        assert np.max(np.abs(vp - ens.v_plus[i])) <= 1e-8


@pytest.mark.parametrize("workers", [1, 2])
def test_numeric_flows_run_member_by_member_through_simulate(workers):
    """Without ParabolicFlow every member is simulate's run: the same impacts and status."""
    q0, v0 = _table_starts(3.2, 3)
    system = vibrating_table(0.5, 3.2)
    ens = hybrid.simulate_ensemble(system, q0, v0, (0.0, 50.0), max_impacts=8, workers=workers)
    for i in range(3):
        traj = hybrid.simulate(system, q0[i], v0[i], (0.0, 50.0), max_impacts=8, options=STOP)
        assert np.array_equal(traj.impact_times, ens.t[i, :ens.count[i]])
        assert traj.status is ens.status[i]


@pytest.mark.parametrize("q0, v0, match", [
    ([0.5], [[0.0]], r"`q0` must have shape \(M, n\) \(one row per member\); got shape \(1,\)"),
    ([[0.5]], [[0.0], [1.0]], r"`q0` and `v0` must have the same shape"),
    ([[0.5, 0.1]], [[0.0, 0.0]], r"`q0` must have shape \(M, 1\) for this system"),
    ([[0.5], [np.nan]], [[0.0], [0.0]], r"`q0` must be finite; row 1"),
    ([[0.5]], [[np.inf]], r"`v0` must be finite; row 0"),
    ([[0.5], [-0.5]], [[0.0], [0.0]], r"`q0\[1\]` violates constraint 0 \('table'\)"),
    ("ab", [[0.0]], r"`q0` must be an array of shape \(M, n\) of real numbers"),
])
def test_bad_starts_are_rejected_naming_the_argument(q0, v0, match):
    with pytest.raises(ValueError, match=match):
        hybrid.simulate_ensemble(vibrating_table(0.5, 0.0), q0, v0, (0.0, 1.0), max_impacts=3,
                                 flow=ParabolicFlow())


@pytest.mark.parametrize("k", [0, -2, 2.5, True, None])
def test_max_impacts_must_be_a_positive_int(k):
    with pytest.raises(ValueError, match="`max_impacts` must be"):
        hybrid.simulate_ensemble(vibrating_table(0.5, 1.0), [[0.5]], [[0.0]], (0.0, 1.0),
                                 max_impacts=k)


def test_a_closed_form_flow_without_a_time_scale_is_rejected():
    with pytest.raises(ValueError, match=r"give `flow=ParabolicFlow\(max_step=...\)`"):
        hybrid.simulate_ensemble(fixed_floor(0.5), [[1.0]], [[0.0]], (0.0, 1.0), max_impacts=3,
                                 flow=ParabolicFlow())


def test_a_force_that_changes_is_rejected_on_the_closed_form_path(path):
    table = vibrating_table(0.5, 1.0)
    system = hybrid.MechanicalSystem(np.eye(1), lambda t, q, v: np.array([-G - 0.1 * t]),
                                     table.constraints, period=1.0)
    with pytest.raises(ValueError, match="ParabolicFlow needs a constant acceleration"):
        hybrid.simulate_ensemble(system, [[0.5]], [[0.0]], (0.0, 5.0), max_impacts=3,
                                 flow=ParabolicFlow())


def test_system_and_flow_are_checked():
    with pytest.raises(ValueError, match="`system` must be a hybrid.MechanicalSystem"):
        hybrid.simulate_ensemble("table", [[0.5]], [[0.0]], (0.0, 1.0), max_impacts=3)
    with pytest.raises(ValueError, match="`flow` must be a hybrid Flow"):
        hybrid.simulate_ensemble(vibrating_table(0.5, 1.0), [[0.5]], [[0.0]], (0.0, 1.0),
                                 max_impacts=3, flow="parabolic")


def _pulse(t, c=5.025, s=0.03):
    return 1.5 * np.exp(-(((t - c) / s) ** 2))


def test_a_surface_pulse_between_two_samples_is_found_at_its_closed_form_time(path):
    """A ball at rest at q = 1 (no force) and a surface s(t) = 1.5 exp(−((t − c)/σ)²) that
    rises through it between two samples of the grid (h = 0.05, samples at 5.0 and 5.05 where
    the gap is still 0.25): the impact is at s(t) = 1, t = c − σ √(ln 1.5)."""
    surface = hybrid.Constraint(
        gap=lambda t, q: q[0] - _pulse(t),
        gradient=lambda t, q: np.ones_like(q),
        velocity=lambda t, q: np.reshape(-2 * (t - 5.025) / 0.03**2 * _pulse(t), np.shape(q)),
        vectorized=True)
    system = hybrid.MechanicalSystem(np.eye(1), lambda t, q, v: np.zeros(1), [surface])
    ens = hybrid.simulate_ensemble(system, [[1.0]], [[0.0]], (0.0, 10.0), max_impacts=1,
                                   flow=ParabolicFlow(max_step=0.05))
    assert abs(ens.t[0, 0] - (5.025 - 0.03 * np.sqrt(np.log(1.5)))) <= 1e-12


def test_simultaneous_impacts_are_resolved_in_constraint_order_as_the_engine_does():
    """A rod falling flat hits the floor with both ends at once: the impacts at that instant
    (end 0, end 1, end 0) and the flights after them are simulate's (ImpactKind.SIMULTANEOUS)."""
    system = rod(1.0, 1.0, 0.5)
    flow = ParabolicFlow(max_step=0.02)
    ens = hybrid.simulate_ensemble(system, [[0.0, 0.5, 0.0]], [[0.0, 0.0, 0.0]], (0.0, 2.0),
                                   max_impacts=12, flow=flow)
    traj = hybrid.simulate(system, [0.0, 0.5, 0.0], [0.0, 0.0, 0.0], (0.0, 2.0), max_impacts=12,
                           flow=flow, options=STOP)
    assert [imp.kind for imp in traj.impacts[:3]] == [hybrid.ImpactKind.SIMULTANEOUS] * 3
    assert [imp.constraint for imp in traj.impacts] == ens.constraint[0].tolist()
    assert np.max(np.abs(traj.impact_times - ens.t[0])) <= 1e-12
    assert np.max(np.abs(np.array([imp.v_plus for imp in traj.impacts]) - ens.v_plus[0])) <= 1e-9


@pytest.mark.parametrize("quartic, quadratic, z0", [(1.0, 0.2, -1e-3), (1.0, 0.5, -1e-3),
                                                    (20.0, 0.2, -1e-2)])
def test_a_dip_narrower_than_the_samples_is_found_at_its_closed_form_root(path, quartic, quadratic,
                                                                          z0):
    """As tests/test_exact.py: a bump whose gap is negative only on ~0.1 h inside one sample
    interval; each member finds the first root τ = 2.1 − √y of k₄x⁴ + k₂x² = −z0."""
    bump = hybrid.Constraint(
        gap=lambda t, q: q[1] + quartic * q[0] ** 4 + quadratic * q[0] ** 2,
        gradient=lambda t, q: np.array([4 * quartic * q[0] ** 3 + 2 * quadratic * q[0],
                                        np.ones_like(q[0])]), vectorized=True)
    system = hybrid.MechanicalSystem(np.eye(2), lambda t, q, v: np.zeros(2), [bump])
    ens = hybrid.simulate_ensemble(system, [[-2.1, z0], [-2.1, z0]], [[1.0, 0.0], [1.0, 0.0]],
                                   (0.0, 5.0), max_impacts=1, flow=ParabolicFlow(max_step=1.0))
    y = (-quadratic + np.sqrt(quadratic**2 - 4 * quartic * z0)) / (2 * quartic)
    assert np.all(np.abs(ens.t[:, 0] - (2.1 - np.sqrt(y))) <= 1e-12)


@pytest.mark.parametrize(("depth", "accepted"), [(1e-11, True), (1e-9, False)])
def test_member_starts_are_checked_against_the_gaps_round_off_floor(depth, accepted):
    """At t = 4500 the table's gap carries a round-off ε|t||ṡ| ≈ 1e-11 m (its floor is 1e-10
    m there): a member 1e-11 m below the table starts (as in simulate), 1e-9 m below is a
    StartError naming the member (before: 64 ε (1 + |q|) = 2e-14 m, which ignores t)."""
    gamma, t0 = 1.3, 4500.1
    a = gamma * 9.81 / (2 * np.pi) ** 2
    s, ds = a * np.sin(2 * np.pi * t0), 2 * np.pi * a * np.cos(2 * np.pi * t0)
    q0 = np.array([[s + 0.2], [s - depth]])
    v0 = np.array([[0.0], [ds + 1.0]])
    run = lambda: hybrid.simulate_ensemble(  # noqa: E731
        vibrating_table(0.5, gamma), q0, v0, (t0, t0 + 2.0), max_impacts=3,
        flow=ParabolicFlow(max_step=0.01))
    if accepted:
        assert np.all(run().count >= 1)
    else:
        with pytest.raises(hybrid.StartError, match=r"`q0\[1\]` violates constraint 0"):
            run()
