"""Kelvin–Voigt contact: closed forms (2.5), the Newton limit, and (2.8) as its average."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hybrid import KelvinVoigt, Newton, RoughImpact, kelvin_voigt_restitution
from hybrid.laws.kelvin_voigt import kelvin_voigt_damping
from hybrid.relief import Profile, Sawtooth


def test_restitution_closed_form_and_inverse():
    assert kelvin_voigt_restitution(0.0) == 1.0
    assert kelvin_voigt_restitution(1.0) == 0.0
    for k in (0.05, 0.3, 0.9):
        e = kelvin_voigt_restitution(k)
        assert e == pytest.approx(math.exp(-k * math.pi / math.sqrt(1 - k * k)), rel=1e-15)
        assert kelvin_voigt_damping(e) == pytest.approx(k, rel=1e-13)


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
