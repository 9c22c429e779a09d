"""The bouncing ball: analytic orbit data and the exact parabolic reference."""

import dataclasses

import numpy as np
import pytest

import hybrid
from systems import bouncing_ball as bb


def test_period_m_orbit_closes_on_itself():
    """Independent check: the flight of the analytic orbit returns to the table after m T."""
    r, gamma, g, omega = 0.6, 2.5, 9.81, 2 * np.pi
    for m in (1, 2, 3):
        orb = bb.period_m_orbit(r, gamma, m)
        T = m * 2 * np.pi / omega
        z_end = orb.height + orb.v_plus * T - 0.5 * g * T * T
        assert z_end == pytest.approx(orb.height, abs=1e-12)
        a = gamma * g / omega**2
        s_dot = a * omega * np.cos(orb.phase)
        # Newton's law relative to the table: v₊ − ṡ = −r (v₋ − ṡ)
        assert orb.v_plus - s_dot == pytest.approx(-r * (orb.v_minus - s_dot), rel=1e-12)
        assert np.sin(orb.phase) > 0


def _exact_map_multipliers(r, gamma, g=9.81, omega=2 * np.pi):
    """Multipliers of the period-1 orbit from central differences of the exact impact map
    (t, w₊) ↦ (t′, w₊′) of `exact_table_impacts` (root finding on the parabola)."""
    orb = bb.period_m_orbit(r, gamma)
    a = gamma * g / omega**2

    def impact_map(x):
        t, _, w_plus = bb.exact_table_impacts(r, gamma, x[0], a * np.sin(omega * x[0]), x[1], 1)
        return np.array([t[0], w_plus[0]])

    x0, h = np.array([orb.t, orb.v_plus]), np.array([1e-6, 1e-5])
    J = np.column_stack([(impact_map(x0 + h[j] * np.eye(2)[j])
                          - impact_map(x0 - h[j] * np.eye(2)[j])) / (2 * h[j]) for j in range(2)])
    return np.linalg.eigvals(J)


@pytest.mark.parametrize("r", [0.5, 0.8])
def test_period_doubling_threshold_has_a_multiplier_minus_one(r):
    _, gpd = bb.period_m_stability_interval(r, 1)
    mu = np.sort(np.real(_exact_map_multipliers(r, gpd)))
    np.testing.assert_allclose(mu, [-1.0, -r * r], atol=1e-8)


@pytest.mark.parametrize("r", [0.5, 0.8])
def test_existence_threshold_has_a_multiplier_one(r):
    """Just above Γ_m the impact phase φ* → 0 and a multiplier → 1 like √(2(Γ − Γ_m)/Γ_m)."""
    gm, _ = bb.period_m_stability_interval(r, 1)
    mu = np.sort(np.real(_exact_map_multipliers(r, gm * (1 + 1e-10))))
    np.testing.assert_allclose(mu, [r * r, 1.0], atol=1e-4)


@pytest.mark.parametrize("r, gamma", [(0.5, 1.3), (0.5, 2.0), (0.8, 0.5), (0.8, 1.2)])
def test_stable_flag_agrees_with_the_exact_map_multipliers(r, gamma):
    stable = bool(np.all(np.abs(_exact_map_multipliers(r, gamma)) < 1.0))
    assert bb.period_m_orbit(r, gamma).stable is stable


def test_exact_reference_on_fixed_table_matches_floor_closed_form():
    t, wm, wp = bb.exact_table_impacts(0.8, 0.0, 0.0, 1.0, 0.0, 10)
    np.testing.assert_allclose(t, bb.floor_impact_times(1.0, 0.8, 10), rtol=1e-13)
    np.testing.assert_allclose(wp, -0.8 * wm, rtol=1e-13)


def test_exact_reference_finds_a_hop_shorter_than_its_grid():
    """A tiny hop after an impact (flight 2 w/g ≈ 2e-6) is found from the geometric grid."""
    t, _, _ = bb.exact_table_impacts(0.5, 0.0, 0.0, 0.0, 1e-5, 1)
    assert t[0] == pytest.approx(2e-5 / 9.81, rel=1e-9)


@pytest.mark.parametrize("kwargs, match", [
    ({"restitution": 1.5, "gamma": 1.0}, r"`restitution` must lie in \[0, 1\]"),
    ({"restitution": 0.5, "gamma": -1.0}, r"`gamma` must be >= 0"),
    ({"restitution": 0.5, "gamma": 1.0, "omega": 0.0}, r"`omega` must be positive"),
])
def test_bad_table_parameters_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        bb.vibrating_table(**kwargs)


def test_no_orbit_below_threshold():
    with pytest.raises(ValueError, match="`gamma` must exceed Γ_m"):
        bb.period_m_orbit(0.5, 0.5, 1)


# ------------------------------------------------------------------ the table's contact term γ
@pytest.mark.parametrize("gamma, t", [(1.3, 0.1), (4.0, 0.37), (0.5, 0.8)])
def test_table_gamma_is_the_second_derivative_of_the_gap_at_rest(gamma, t):
    """For q̈ = 0 (a ball held still), f̈ = γ: the second difference of f = q − a sin ωt."""
    table = bb.vibrating_table(0.5, gamma).constraints[0]
    q, v, h = np.array([2.0]), np.array([0.0]), 1e-4
    f = [table.gap_value(t + k * h, q) for k in (-1, 0, 1)]
    assert table.gamma_value(t, q, v) == pytest.approx((f[0] - 2 * f[1] + f[2]) / h**2,
                                                       rel=1e-6)


@pytest.mark.parametrize("gamma, t", [(1.3, 0.1), (4.0, 0.37)])
def test_table_gamma_derived_from_the_surface_velocity_agrees(gamma, t):
    """Without the exact γ the engine differentiates `velocity`: the same aω² sin ωt."""
    table = bb.vibrating_table(0.5, gamma).constraints[0]
    derived = dataclasses.replace(table, gamma=None)
    q, v = np.array([0.3]), np.array([1.7])
    a = gamma * 9.81 / (2 * np.pi) ** 2
    assert derived.gamma_value(t, q, v) == pytest.approx(
        a * (2 * np.pi) ** 2 * np.sin(2 * np.pi * t), rel=1e-9)


@pytest.mark.parametrize("gamma", [1.4, 2.6])
def test_flight_after_a_lift_off_is_the_exact_parabola(gamma):
    """The sticking orbits of Fig. 8: after the ball lifts off the table at sin ωt = 1/Γ
    (on the table, with its velocity), the next impacts of the engine's run are those of the
    exact parabolic flight (an independent root finder, :func:`exact_table_impacts`)."""
    omega, g = 2 * np.pi, 9.81
    a = gamma * g / omega**2
    traj = hybrid.simulate(bb.vibrating_table(0.5, gamma), [a + 0.25], [0.0], (0.0, 40.0),
                           max_impacts=160)
    t0 = [c.t_end for c in traj.contacts if c.ended_by is hybrid.ContactEnd.LIFT_OFF][0]
    assert np.sin(omega * t0) == pytest.approx(1 / gamma, rel=1e-9)
    exact, _, _ = bb.exact_table_impacts(0.5, gamma, t0, a * np.sin(omega * t0),
                                         a * omega * np.cos(omega * t0), 6)
    np.testing.assert_allclose(traj.impact_times[traj.impact_times > t0][:6], exact,
                               rtol=0, atol=1e-9)
