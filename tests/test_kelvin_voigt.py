"""Kelvin–Voigt contact: closed forms (2.5), the Newton limit, and (2.8) as its average."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hybrid import (
    KelvinVoigt,
    Newton,
    RoughImpact,
    kelvin_voigt_damping,
    kelvin_voigt_restitution,
)
from hybrid.relief import Profile, Sawtooth


def _oscillator_rebound(k, M=3.0):
    """Integrate f̈ = −(M² f + 2kM ḟ) from f = 0, ḟ = −1 until f returns to 0 (an independent
    solve_ivp run, not the law's): returns (ḟ₊, duration)."""
    from scipy.integrate import solve_ivp

    def back(t, y):
        return y[0]
    back.terminal, back.direction = True, 1
    sol = solve_ivp(lambda t, y: [y[1], -(M * M * y[0] + 2 * k * M * y[1])], (0.0, 100.0),
                    [0.0, -1.0], method="DOP853", rtol=1e-13, atol=1e-15, events=back,
                    first_step=1e-6)
    return sol.y_events[0][0][1], sol.t_events[0][0]


@pytest.mark.parametrize("k", [0.0, 0.05, 0.3, 0.9])
def test_restitution_is_the_rebound_of_the_damped_oscillator(k):
    assert kelvin_voigt_restitution(k) == pytest.approx(_oscillator_rebound(k)[0], rel=1e-10,
                                                        abs=1e-15)


@pytest.mark.parametrize("e", [0.02, 0.4, 0.95])
def test_damping_gives_back_the_requested_rebound(e):
    assert _oscillator_rebound(kelvin_voigt_damping(e))[0] == pytest.approx(e, rel=1e-10)


def test_critical_damping_never_returns():
    """k = 1: f̈ + 2Mḟ + M²f = 0 from (0, −1) is −t e^(−Mt) < 0 for all t > 0."""
    assert kelvin_voigt_restitution(1.0) == 0.0
    assert kelvin_voigt_damping(0.0) == 1.0


@pytest.mark.parametrize("M", [10.0, 1e3, 1e5])
@pytest.mark.parametrize("k", [0.0, 0.2, 0.7])
def test_smooth_compliant_impact_is_newton_with_e_of_k(M, k):
    """(2.5): duration τ = π/(M√(1−k²)) and ḟ₊ = −e(k) ḟ₋, in the A-metric, any M."""
    rng = np.random.default_rng(int(M) + int(10 * k))
    n = 3
    X = rng.standard_normal((n, n))
    A = X @ X.T + np.eye(n)
    grad = rng.standard_normal(n)
    v = rng.standard_normal(n)
    if grad @ v > 0:
        v = -v
    law = KelvinVoigt(k, M)
    res = law.contact(A, grad, v)
    assert res.duration == pytest.approx(math.pi / (M * math.sqrt(1 - k * k)), rel=1e-9)
    np.testing.assert_allclose(res.v_plus, Newton(kelvin_voigt_restitution(k))(A, grad, v),
                               rtol=1e-8, atol=1e-9 * np.abs(v).max())


@pytest.mark.parametrize("ta,tb", [(0.3, 0.0), (0.2, 0.5), (0.3, 0.3)])
def test_rigid_limit_on_sawtooth_is_2_8_when_micro_impacts_are_single(ta, tb):
    e = 0.7
    law = KelvinVoigt(kelvin_voigt_damping(e), math.inf, Profile.sawtooth(ta))
    v = np.array([tb, -1.0])
    res = law.contact(np.eye(2), [0.0, 1.0], v)
    assert res.multi_impact_fraction == 0.0
    np.testing.assert_allclose(res.v_plus, RoughImpact(Sawtooth(ta), e)(np.eye(2), [0, 1], v),
                               rtol=1e-11, atol=1e-12)


def test_compliant_sawtooth_impacts_average_to_2_8():
    """On straight facets each compliant micro-impact is Newton's with e(k), lasting τ."""
    ta, tb, e = 0.3, 0.2, 0.7
    v = np.array([tb, -1.0])
    ref = RoughImpact(Sawtooth(ta), e)(np.eye(2), [0, 1], v)
    for M in (3e2, 3e3):
        law = KelvinVoigt(kelvin_voigt_damping(e), M, Profile.sawtooth(ta, nodes=6), rtol=1e-8)
        res = law.contact(np.eye(2), [0.0, 1.0], v)
        assert np.all(res.micro_impacts == 1)
        assert res.duration == pytest.approx(law.duration, rel=1e-6)
        np.testing.assert_allclose(res.v_plus, ref, atol=1e-7)


def test_compliant_impacts_on_a_curved_profile_converge_to_the_rigid_limit_and_2_8():
    """Sinusoid: curvature matters at finite M; as M → ∞ the average → (2.8) (Profile)."""
    e, v = 0.7, np.array([0.3, -1.0])
    prof = Profile.sinusoid(0.5, nodes=8)
    k = kelvin_voigt_damping(e)
    rigid = KelvinVoigt(k, math.inf, prof).contact(np.eye(2), [0, 1], v)
    assert rigid.multi_impact_fraction == 0.0
    errs = [np.max(np.abs(KelvinVoigt(k, M, prof, rtol=1e-9)(np.eye(2), [0, 1], v)
                          - rigid.v_plus)) for M in (1e2, 1e3, 1e4)]
    assert errs[0] > 10 * errs[1] > 100 * errs[2]
    assert errs[2] < 1e-6
    exact = RoughImpact(Profile.sinusoid(0.5), e)(np.eye(2), [0, 1], v)
    fine = KelvinVoigt(k, math.inf, Profile.sinusoid(0.5, nodes=48))(np.eye(2), [0, 1], v)
    np.testing.assert_allclose(fine, exact, atol=1e-11)


def test_right_angle_groove_retroreflects_with_two_micro_impacts():
    """tan α = 1, v_l = 0: every trajectory hits both faces of the 90° groove, v₊ = −e v.

    The single-impact average (2.8) instead gives κ = (1+e)cos²α − 1 < 0: here they part.
    """
    e = 0.6
    v = np.array([0.0, -1.0])
    rigid = KelvinVoigt(kelvin_voigt_damping(e), math.inf, Profile.sawtooth(1.0))
    res = rigid.contact(np.eye(2), [0.0, 1.0], v)
    assert res.multi_impact_fraction == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(res.v_plus, -e * v, atol=1e-12)
    compliant = KelvinVoigt(kelvin_voigt_damping(e), 3e3, Profile.sawtooth(1.0, nodes=4),
                            rtol=1e-8)
    np.testing.assert_allclose(compliant(np.eye(2), [0.0, 1.0], v), -e * v, atol=5e-3)
    single = RoughImpact(Sawtooth(1.0), e)(np.eye(2), [0, 1], v)
    assert single[1] == pytest.approx((1 + e) * 0.5 - 1, rel=1e-12)


def test_bad_arguments():
    with pytest.raises(ValueError, match=r"`k` must lie in \[0, 1\); got 1.0."):
        KelvinVoigt(1.0, 10.0)
    with pytest.raises(ValueError, match=r"`k` must lie in \[0, 1\]; got 1.5."):
        kelvin_voigt_restitution(1.5)
    with pytest.raises(ValueError, match="`stiffness` must be positive"):
        KelvinVoigt(0.1, 0.0)
    with pytest.raises(ValueError, match="`relief` must be None"):
        KelvinVoigt(0.1, 10.0, relief=Sawtooth(1.0))
    with pytest.raises(ValueError, match=r"`e` must lie in \[0, 1\]; got 2."):
        kelvin_voigt_damping(2)


@pytest.mark.parametrize("kwargs, match", [
    ({"rtol": "a"}, r"`rtol` must be a real number in \(0, 0.01\); got 'a'"),
    ({"max_micro_impacts": "a"}, r"`max_micro_impacts` must be an integer >= 1"),
])
def test_bad_contact_options_are_named(kwargs, match):
    with pytest.raises(ValueError, match=match):
        KelvinVoigt(0.3, 1e3, **kwargs)


@pytest.mark.parametrize("k", [0.9, 0.99])
def test_heavily_damped_contact_ends_at_its_closed_form_duration(k):
    """As k → 1 the rebound speed e(k)|v_n| is exponentially small; the end of the contact
    (f back to 0) must still be found at τ = π/(M√(1 − k²))."""
    M = 10.0
    res = KelvinVoigt(k, M).contact(np.eye(2), [0.0, 1.0], np.array([0.3, -1.0]))
    assert res.duration == pytest.approx(math.pi / (M * math.sqrt(1 - k * k)), rel=1e-8)
    assert res.v_plus[1] == pytest.approx(kelvin_voigt_restitution(k), rel=1e-6)


# ---------------------------------------------------------------------- inside the engine
def test_compliant_floor_in_simulate_bounces_like_newton_with_e_of_k():
    """A ball dropped on a Kelvin–Voigt floor: impact times of Newton with e(k) (closed form)."""
    from hybrid import Constraint, MechanicalSystem, simulate
    from systems.bouncing_ball import floor_impact_times

    k = 0.3
    floor = Constraint(lambda t, q: q[0], lambda t, q: np.ones(1), law=KelvinVoigt(k, 500.0),
                       name="floor")
    ball = MechanicalSystem(np.eye(1), lambda t, q, v: np.array([-9.81]), [floor])
    e = kelvin_voigt_restitution(k)
    expected = floor_impact_times(1.0, e, 8)
    traj = simulate(ball, [1.0], [0.0], (0.0, 5.0), max_impacts=8)
    np.testing.assert_allclose(traj.impact_times, expected, rtol=1e-9)


def _compliant_table_orbit(e=0.5, gamma=1.3, M=200.0):
    from hybrid import ImpactSection, PoincareMap, find_periodic_orbit, kelvin_voigt_damping
    from systems.bouncing_ball import period_m_orbit, vibrating_table

    law = KelvinVoigt(kelvin_voigt_damping(e), M)
    pm = PoincareMap(vibrating_table(e, gamma, law=law), ImpactSection(0))
    o = period_m_orbit(e, gamma)
    return pm, find_periodic_orbit(pm, o.t, [o.height], [o.v_plus])


def test_compliant_table_monodromy_has_det_e_squared():
    """Through the saltation matrix with the law's (finite-difference) Jacobian: det J = e²
    at a fixed point of the table (free flight conserves volume, the reset scales it by e²)."""
    pm, orb = _compliant_table_orbit()
    J = pm.jacobian(orb.t, orb.q, orb.v, method="variational")
    assert np.linalg.det(J) == pytest.approx(0.25, rel=1e-8)


def test_compliant_table_variational_jacobian_matches_finite_differences():
    pm, orb = _compliant_table_orbit()
    Jv = pm.jacobian(orb.t, orb.q, orb.v, method="variational")
    Jf = pm.jacobian(orb.t, orb.q, orb.v, method="fd")
    np.testing.assert_allclose(Jv, Jf, rtol=0, atol=5e-8 * np.abs(Jf).max())  # measured 7e-9


@pytest.mark.xfail(strict=True, raises=RuntimeError, reason=(
    "rigid limit on a sawtooth at tan β = 1/tan α exactly (the trajectory parallel to the "
    "down-facet): the micro-impact loop reports a trapped particle"))
def test_rigid_limit_is_continuous_at_an_incidence_parallel_to_a_facet():
    law = KelvinVoigt(kelvin_voigt_damping(0.8), math.inf, Profile.sawtooth(0.5))
    grad = np.array([0.0, 1.0])
    near = [law(np.eye(2), grad, np.array([tb, -1.0])) for tb in (2.0 - 1e-6, 2.0 + 1e-6)]
    np.testing.assert_allclose(law(np.eye(2), grad, np.array([2.0, -1.0])),
                               0.5 * (near[0] + near[1]), atol=1e-5)
