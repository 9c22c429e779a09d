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


def test_stability_interval_closed_form():
    gm, gpd = bb.period_m_stability_interval(0.5, 1)
    assert gm == pytest.approx(np.pi / 3)
    assert gpd == pytest.approx(np.hypot(np.pi / 3, 2 * 1.25 / 2.25))
    assert bb.period_m_orbit(0.5, 1.3).stable and not bb.period_m_orbit(0.5, 2.0).stable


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
    ({"restitution": 0.5, "gamma": -1.0}, r"`gamma` must be a finite number >= 0"),
    ({"restitution": 0.5, "gamma": 1.0, "omega": 0.0}, r"`omega` must be positive"),
])
def test_bad_table_parameters_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        bb.vibrating_table(**kwargs)


def test_no_orbit_below_threshold():
    with pytest.raises(ValueError, match="`gamma` must exceed Γ_m"):
        bb.period_m_orbit(0.5, 0.5, 1)
