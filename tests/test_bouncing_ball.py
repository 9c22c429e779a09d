"""The bouncing ball: analytic orbit data and the exact parabolic reference."""

import numpy as np
import pytest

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
