"""Zeno sequences: when an accumulation is completed, and what moves over [t_k, t∞].

Issue 20 (items 1 and 2): a slowing but non-accumulating sequence on the vibrating table was
completed (a false Zeno: the exact flights go on and the chaotic run diverges), and the
motion between the last impact t_k and the accumulation time t∞ was given the contact's
Coulomb friction although the impacts are frictionless. Every reference here is independent
of the engine: the exact parabolic flights of the table, and the closed form of a ball
dropped on an incline.
"""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

import hybrid
from hybrid import ContactStart, Coulomb, CoulombImpact, Newton, NumericFlow, ParabolicFlow
from hybrid._engine._zeno import RATE_TOLERANCE, ZenoMonitor
from systems.bouncing_ball import exact_table_impacts, flight_errors, vibrating_table

G = 9.81
OMEGA = 2 * np.pi

#: the paths of simulate: scipy's steppers (two methods), the closed-form flights
PATHS = {
    "DOP853": {},
    "RK45": {"method": "RK45"},
    "parabolic": {"flow": ParabolicFlow()},
}


def _table_state(gamma, t, z_rel, w):
    """(q0, v0) of the table at t with the ball z_rel above it moving at absolute speed w."""
    a = gamma * G / OMEGA**2
    return [a * np.sin(OMEGA * t) + z_rel], [w]


# ------------------------------------------------------------- the monitor's rate test
def test_a_geometric_sequence_is_a_candidate_at_its_exact_accumulation_time():
    """A ball dropped on a fixed floor: intervals Δt_k = Δt_0 eᵏ, t∞ exact."""
    e, dt0 = 0.8, 1.0
    monitor = ZenoMonitor(impacts=10, speed_ratio=1e-3)
    t, found = 0.0, None
    for k in range(60):
        found = monitor.update(t, e**k, 0.0)
        if found is not None:
            break
        t += dt0 * e**k
    assert found is not None
    # the series from the last impact at t: Σ_{j>k} Δt_j = Δt_{k} e/(1 − e)
    assert found == pytest.approx(dt0 / (1 - e), rel=1e-12)


#: impact times 8932–8945 of the r = 0.9, Γ = 5 table run of issue 20 (separation speeds
#: 0.200 → 0.034 m/s): the intervals shrink ever more slowly (ratios 0.94 → 0.99) as the
#: table's relative deceleration weakens towards lift-off
_SLOWING_TIMES = [53508.894102632396, 53508.90430643897, 53508.91390896331, 53508.92296541268,
                  53508.931525915505, 53508.9396366152, 53508.94734063665, 53508.954678999646,
                  53508.96169156426, 53508.968418111515, 53508.97489971739, 53508.98118069712,
                  53508.98731164462, 53508.993354680235]


def test_a_slowing_sequence_whose_ratios_drift_towards_one_is_not_a_candidate():
    """The run of shrinking intervals began at a separation speed of 39.1 m/s, so the
    speeds have fallen below 1e-3 of it; but the last ratios range over 0.94 … 0.99, so the
    remainder ρ/(1 − ρ) ranges over 16 … 70 intervals: no accumulation is predicted."""
    monitor = ZenoMonitor(impacts=10, speed_ratio=1e-3)
    monitor.update(_SLOWING_TIMES[0] - 1.0, 39.09)  # the big impact that starts the run
    monitor.last_dt = 2.0  # (a long flight before it)
    for k, t in enumerate(_SLOWING_TIMES):
        assert monitor.update(t, 0.2 * 0.87**k) is None
    assert monitor.run >= 10 and 0.2 * 0.87**13 < 1e-3 * 39.09
    assert not monitor.geometric()
    # the same speeds with intervals of one rate are a candidate
    steady = ZenoMonitor(impacts=10, speed_ratio=1e-3)
    steady.update(-1.0, 39.09)
    steady.last_dt = 2.0
    hits = [steady.update(sum(0.9**j for j in range(k + 1)) * 1e-2, 0.2 * 0.87**k)
            for k in range(14)]
    assert hits[-1] is not None


def test_the_rate_tolerance_is_a_fraction_of_the_distance_to_one():
    monitor = ZenoMonitor(impacts=3, speed_ratio=1.0)
    mean = 0.9
    monitor.ratios.extend([mean - 0.9 * RATE_TOLERANCE * 0.1, mean,
                           mean + 0.9 * RATE_TOLERANCE * 0.1])
    assert monitor.geometric()
    monitor.ratios.clear()
    monitor.ratios.extend([mean - 1.1 * RATE_TOLERANCE * 0.1, mean,
                           mean + 1.1 * RATE_TOLERANCE * 0.1])
    assert not monitor.geometric()


def test_peek_leaves_the_monitor_unchanged():
    monitor = ZenoMonitor(impacts=2, speed_ratio=1.0)
    for k in range(4):
        monitor.update(sum(0.5**j for j in range(k)), 0.5**k)
    before = (monitor.last_t, monitor.last_dt, monitor.run, list(monitor.ratios))
    assert monitor.peek(monitor.last_t + 0.5 * monitor.last_dt, 0.01) is not None
    assert (monitor.last_t, monitor.last_dt, monitor.run, list(monitor.ratios)) == before


# ------------------------------------------------- item 1: the false completion on the table
def _slowing_start():
    """The post-impact state of impact 8911 of simulate(vibrating_table(0.9, 5.0), [a + 0.3],
    [0], (0, 1e7), max_impacts=10000) on the main of issue 20: t, q, v (leaving the table at
    38.05 m/s). The next impact (t = 53488.0126, leaving at 39.09 m/s) starts a run of 33
    shrinking intervals whose end slows (10.9 → 6.0 ms, speed ×0.15) without accumulating:
    the table lifts the ball off near sin ωt = 1/Γ, and the exact flights go on with five
    more small impacts and then large ones."""
    t = 53480.70780554089
    a = 5.0 * G / OMEGA**2
    return t, [a * np.sin(OMEGA * t)], [38.05298535447185 + a * OMEGA * np.cos(OMEGA * t)]


def _exact_accumulates(r, gamma, t, z, w, t_acc, floor):
    """Does the exact flight sequence from the post-impact state (t, z, w) accumulate before
    t∞ = `t_acc` (+ 10 % of t∞ − t)? False when a flight starting before then rises above
    10³ × the gap's round-off floor after the sequence has begun to grow again."""
    a = gamma * G / OMEGA**2
    hop_prev = math.inf
    horizon = t_acc + 0.1 * (t_acc - t) + 1e-9
    for _ in range(2000):
        w_rel = w - a * OMEGA * np.cos(OMEGA * t)
        acc = G + a * OMEGA**2 * np.sin(OMEGA * t)  # −f̈ of the free flight at t
        hop = w_rel * w_rel / (2 * max(acc, 1e-300)) if acc > 0 else math.inf
        if hop <= 1e3 * floor:
            return True
        if hop > 1.5 * hop_prev:
            return False
        hop_prev = hop
        te, _, wp = exact_table_impacts(r, gamma, t, z, w, 1)
        if not te.size or te[0] > horizon:
            return False
        t, z, w = float(te[0]), a * np.sin(OMEGA * te[0]), float(wp[0])
    return True


def false_completions(traj, r, gamma):
    """The Zeno completions of a table run that the exact flights contradict, or whose
    contact lasts less than the last interval before it (a completion followed at once by a
    lift-off: the accumulation test must rule it out beforehand)."""
    a = gamma * G / OMEGA**2
    bad = []
    imps = [i for i in traj.impacts if i.kind.name != "GRAZING"]
    times = np.array([i.t for i in imps])
    for c in traj.contacts:
        if c.entered_by is not ContactStart.ZENO:
            continue
        k = int(np.searchsorted(times, c.t_start, side="right")) - 1
        last = imps[k]
        if k >= 1 and c.t_end < traj.t[-1] and c.t_end - c.t_start < last.t - imps[k - 1].t:
            bad.append((last.t, c.t_start))
            continue
        floor = 64 * np.finfo(float).eps * (1 + abs(last.q[0]) + abs(last.t) * a * OMEGA)
        if not _exact_accumulates(r, gamma, last.t, a * np.sin(OMEGA * last.t),
                                  last.v_plus[0], c.t_start, floor):
            bad.append((last.t, c.t_start))
    return bad


@pytest.mark.parametrize("path", list(PATHS))
def test_a_slowing_sequence_on_the_table_is_not_completed(path):
    """Issue 20, item 1: from impact 8911 of the r = 0.9, Γ = 5 run, the next 38 impacts
    and the large ones that follow the lift-off, against the exact flights."""
    t0, q0, v0 = _slowing_start()
    traj = hybrid.simulate(vibrating_table(0.9, 5.0), q0, v0, (t0, t0 + 37.0), **PATHS[path])
    assert not traj.contacts
    te, _, _ = exact_table_impacts(0.9, 5.0, t0, q0[0], v0[0], 40)
    got = np.array([i.t for i in traj.impacts])
    assert np.sum(np.diff(te) > 1.0) >= 3  # the large flights after the lift-off included
    # the same impacts up to the first large flight after the lift-off (none missed, none
    # invented), then each flight against the exact one from its recorded start (at t ≈ 5e4
    # the gap's round-off ε|t||ṡ| ≈ 6e-9 m is ~1e-7 s over landing speeds of a few cm/s, and
    # the chaotic sequence amplifies it from impact to impact)
    lift = 53510.5
    assert np.sum(got < lift) == np.sum(te < lift) == 39
    dt, _, checked = flight_errors(traj, 0.9, 5.0, leaving=1e-3)
    assert checked >= 39
    assert dt < 1e-6


@pytest.mark.slow
def test_the_chaotic_table_run_of_issue_20_has_no_false_completion():
    """Issue 20, item 1, as reported: 10⁴ impacts of r = 0.9, Γ = 5 from a + 0.3 at rest;
    every flight against the exact parabola from its recorded start (0 missed) and every
    Zeno completion against the exact flights (0 false)."""
    r, gamma = 0.9, 5.0
    a = gamma * G / OMEGA**2
    traj = hybrid.simulate(vibrating_table(r, gamma), [a + 0.3], [0.0], (0, 1e7),
                           max_impacts=10_000)
    assert false_completions(traj, r, gamma) == []
    dt, _, checked = flight_errors(traj, r, gamma)
    assert checked > 9000
    assert dt < 1e-8


# chaotic runs of 10⁵ impacts (make test-nightly): 0 missed, 0 false completions
_NIGHTLY = pytest.mark.skipif(os.environ.get("HYPOTHESIS_PROFILE") != "nightly",
                              reason="10⁵-impact runs: make test-nightly")


@_NIGHTLY
@pytest.mark.parametrize(("r", "gamma"), [(0.9, 5.0), (0.5, 3.2), (0.8, 6.0), (0.7, 2.4)])
def test_long_chaotic_table_runs_have_no_false_completion_and_miss_no_impact(r, gamma):
    a = gamma * G / OMEGA**2
    traj = hybrid.simulate(vibrating_table(r, gamma), [a + 0.3], [0.0], (0, 1e8),
                           max_impacts=100_000)
    assert traj.status is hybrid.Status.MAX_IMPACTS
    assert false_completions(traj, r, gamma) == []
    dt, _, checked = flight_errors(traj, r, gamma)
    assert checked > 50_000
    # a missed impact moves the next one by a whole flight (≥ 2e-3 s for the flights compared,
    # leaving at ≥ 1e-2 m/s); late in a 10⁵-impact run (t ~ 10⁵–10⁶ s) the gap's round-off
    # ε|t||ṡ| bounds the impact times to a few 1e-8 s (measured: 2.5e-8 at r, Γ = 0.8, 6)
    assert dt < 1e-6


def test_a_true_accumulation_on_the_table_is_still_completed():
    """Below Γ₁ the ball chatters and sticks every period: the completion stays, and the
    exact flights agree that the sequence accumulates there."""
    r, gamma = 0.5, 1.02
    a = gamma * G / OMEGA**2
    phase = math.asin(1 / gamma)
    traj = hybrid.simulate(vibrating_table(r, gamma), [a * np.sin(phase)],
                           [a * OMEGA * np.cos(phase)], (0.0, 3.5))
    zeno = [c for c in traj.contacts if c.entered_by is ContactStart.ZENO]
    assert len(zeno) == 3
    assert false_completions(traj, r, gamma) == []


# --------------------------------------------- item 2: no friction in the Zeno limit
def _incline(tan_theta, e, mu_contact, law=None):
    """A point mass above the plane −x sin θ + y cos θ ≥ 0 under gravity (0, −g)."""
    th = math.atan(tan_theta)
    n = np.array([-math.sin(th), math.cos(th)])
    plane = hybrid.Constraint(gap=lambda t, q: float(n @ q), gradient=lambda t, q: n,
                              law=Newton(e) if law is None else law,
                              friction=Coulomb(mu_contact), name="incline")
    return hybrid.MechanicalSystem(np.eye(2), lambda t, q, v: np.array([0.0, -G]), [plane]), th


def _incline_closed_form(th, e, mu, h, T):
    """Downhill distance s(T) of the mass dropped from rest at height h above the incline:
    frictionless Newton impacts (the normal motion is a ball on a fixed floor under g cos θ,
    the tangential one free under g sin θ) up to t∞ = t₁(1 + e)/(1 − e), t₁ = √(2h/(g cos θ));
    then Coulomb sliding, or sliding to rest and sticking (tan θ < μ)."""
    gn, gt = G * math.cos(th), G * math.sin(th)
    t_inf = math.sqrt(2 * h / gn) * (1 + e) / (1 - e)
    s, u, tau = 0.5 * gt * t_inf**2, gt * t_inf, T - t_inf
    acc = gt - mu * gn
    if acc >= 0:
        return s + u * tau + 0.5 * acc * tau**2, t_inf, u
    stop = u / -acc
    tau = min(tau, stop)
    return s + u * tau + 0.5 * acc * tau**2, t_inf, u


@pytest.mark.parametrize("path", ["DOP853", "RK45", "parabolic"])
@pytest.mark.parametrize("tan_theta", [0.7, 0.3])
def test_friction_starts_at_the_accumulation_time_not_at_the_last_impact(tan_theta, path):
    """Issue 20, item 2: the position at T = 3 to 1e-8 (relative) for both slopes; the
    tangential speed at t∞ is g sin θ t∞ (the impacts are frictionless)."""
    e, mu, h, T = 0.5, 0.5, 1.0, 3.0
    system, th = _incline(tan_theta, e, mu)
    q0 = h * np.array([-math.sin(th), math.cos(th)])
    traj = hybrid.simulate(system, q0, [0.0, 0.0], (0.0, T), **PATHS[path])
    s_exact, t_inf, u_inf = _incline_closed_form(th, e, mu, h, T)
    downhill = -np.array([math.cos(th), math.sin(th)])
    q_T, _ = traj(T)
    assert traj.contacts[0].entered_by is ContactStart.ZENO
    assert traj.contacts[0].t_start == pytest.approx(t_inf, rel=1e-9)
    np.testing.assert_allclose(q_T, s_exact * downhill, rtol=1e-8, atol=1e-8 * abs(s_exact))
    _, v_inf = traj(traj.contacts[0].t_start)
    assert float(-downhill @ v_inf) == pytest.approx(-u_inf, rel=1e-8)


def test_a_coulomb_impact_law_has_its_own_friction_in_the_zeno_limit():
    """CoulombImpact(μᵢ = 0.2) at the impacts, Coulomb(0.4) in contact, tan θ = 0.7: every
    impact slides, so the tangential speed at t∞ is g sin θ t∞ − μᵢ Σ Pₙ with the total
    normal impulse Σ Pₙ = v₁ + g cos θ (t∞ − t₁) (normal momentum from −v₁ at t₁ to 0 at t∞).
    The completion at t_k removes the last separation speed u_k without friction: the error
    is at most μᵢ u_k, where the contact's μ over [t_k, t∞] would be off by
    (0.4 − 0.2) g cos θ (t∞ − t_k)."""
    e, mu_i, mu_c, h = 0.5, 0.2, 0.4, 1.0
    system, th = _incline(0.7, e, mu_c, law=CoulombImpact(mu_i, e))
    q0 = h * np.array([-math.sin(th), math.cos(th)])
    traj = hybrid.simulate(system, q0, [0.0, 0.0], (0.0, 2.0))
    gn, gt = G * math.cos(th), G * math.sin(th)
    t1 = math.sqrt(2 * h / gn)
    t_inf = t1 * (1 + e) / (1 - e)
    contact = traj.contacts[0]
    assert contact.entered_by is ContactStart.ZENO
    assert contact.t_start == pytest.approx(t_inf, rel=1e-9)
    uphill = np.array([math.cos(th), math.sin(th)])
    normal = np.array([-math.sin(th), math.cos(th)])
    last = [i for i in traj.impacts if i.t < contact.t_start][-1]
    u_k = float(normal @ last.v_plus)
    _, v_inf = traj(t_inf)
    exact = gt * t_inf - mu_i * (gn * t1 + gn * (t_inf - t1))
    wrong = (mu_c - mu_i) * gn * (t_inf - last.t)
    assert 1.01 * mu_i * u_k < 0.5 * wrong  # the test tells the two frictions apart
    assert abs(float(-uphill @ v_inf) - exact) <= 1.01 * mu_i * u_k + 1e-9


def test_without_a_change_of_friction_the_completion_is_one_phase():
    """Frictionless contact and Newton impacts: nothing starts at t∞, no extra phase."""
    system, th = _incline(0.7, 0.5, 0.5)
    frictionless = hybrid.MechanicalSystem(
        np.eye(2), system.force, [hybrid.Constraint(
            gap=system.constraints[0].gap, gradient=system.constraints[0].gradient,
            law=Newton(0.5), name="incline")])
    q0 = np.array([-math.sin(th), math.cos(th)])
    traj = hybrid.simulate(frictionless, q0, [0.0, 0.0], (0.0, 3.0), flow=NumericFlow())
    s_exact, _, _ = _incline_closed_form(th, 0.5, 0.0, 1.0, 3.0)
    q_T, _ = traj(3.0)
    np.testing.assert_allclose(q_T, -s_exact * np.array([math.cos(th), math.sin(th)]),
                               rtol=1e-8)
    assert traj.contacts[0].slip == ()


def _viscous_incline_reference(th, kappa, lam, mu, h, T):
    """Downhill distance at T of the mass dropped on the incline with ViscousFriction impacts,
    by the exact impact sequence (normal: a ball on a floor under g cos θ with restitution κ;
    tangential: u⁺ = (1 − λ) u⁻ at each impact, free flights under g sin θ) summed to its
    accumulation t∞, where no tangential speed is left; then Coulomb sliding from rest."""
    gn, gt = G * math.cos(th), G * math.sin(th)
    t1 = math.sqrt(2 * h / gn)
    s, u, dt = 0.5 * gt * t1**2, gt * t1, 2 * kappa * gn * t1 / gn
    while dt > 1e-300:
        u *= 1 - lam
        s += u * dt + 0.5 * gt * dt**2
        u += gt * dt
        dt *= kappa
    t_inf = t1 * (1 + kappa) / (1 - kappa)
    acc = max(gt - mu * gn, 0.0)
    return s + 0.5 * acc * (T - t_inf) ** 2, t_inf


@pytest.mark.parametrize("tan_theta", [0.7, 0.3])
def test_viscous_impacts_stick_in_the_zeno_limit(tan_theta):
    """ViscousFriction(κ = 0.5, λ = 0.3): each impact keeps 1 − λ of the tangential speed, so
    infinitely many leave none at t∞ (the limit sticks from t_k); then Coulomb(0.5) decides:
    it slides from rest (tan θ = 0.7) or stays (0.3). The completion holds the position of
    t_k: its error is at most the remaining flights' displacement, |u_k|(t∞ − t_k) +
    g sin θ (t∞ − t_k)²/2, where the frictionless limit would slide on at several m/s."""
    from hybrid import ViscousFriction

    kappa, lam, mu, h, T = 0.5, 0.3, 0.5, 1.0, 3.0
    system, th = _incline(tan_theta, kappa, mu, law=ViscousFriction(kappa, lam))
    q0 = h * np.array([-math.sin(th), math.cos(th)])
    traj = hybrid.simulate(system, q0, [0.0, 0.0], (0.0, T))
    s_ref, t_inf = _viscous_incline_reference(th, kappa, lam, mu, h, T)
    contact = traj.contacts[0]
    assert contact.entered_by is ContactStart.ZENO
    assert contact.t_start == pytest.approx(t_inf, rel=1e-9)
    downhill = -np.array([math.cos(th), math.sin(th)])
    _, v_inf = traj(t_inf)
    assert abs(float(downhill @ v_inf)) < 1e-9
    last = [i for i in traj.impacts if i.t < contact.t_start][-1]
    span = t_inf - last.t
    bound = abs(float(downhill @ last.v_plus)) * span + 0.5 * G * math.sin(th) * span**2
    q_T, _ = traj(T)
    assert abs(float(downhill @ q_T) - s_ref) <= bound
    assert bound < 1e-3 * abs(s_ref)
