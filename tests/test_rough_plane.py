"""systems.rough_plane: μ (3.1) and κ of the constructive law on a horizontal plane."""

from __future__ import annotations

import math

import independent
import numpy as np
import pytest

from hybrid import Newton, RoughImpact
from hybrid.relief import ConstantSlope, Profile, Sawtooth, SlopeDistribution
from systems.rough_plane import impact_coefficients


def mu_closed_form(ta, tb):
    """(3.1) for the sawtooth, as printed (correct, docs/rough-impact.md)."""
    tb = np.asarray(tb, dtype=float)
    return np.where(tb < 1 / ta, 2 * ta ** 2 * tb / (ta ** 2 * tb ** 2 + 1), ta)


def kappa_closed_form(ta, tb, e):
    """κ = −v_n₊/v_n₋ from the corrected (2.12)/(2.13)."""
    a = math.atan(ta)
    ca, sa = math.cos(a), math.sin(a)
    tb = np.asarray(tb, dtype=float)
    return np.where(tb < 1 / ta, (1 + e) * (ca ** 2 + tb ** 2 * sa ** 2) - 1,
                    (1 + e) * (ca ** 2 + tb * sa * ca) - 1)


@pytest.mark.parametrize("ta", [0.25, 1.0, 2.0])
@pytest.mark.parametrize("dim", [2, 3])
def test_sawtooth_mu_and_kappa_in_both_regimes(ta, dim):
    tb = np.array([0.0, 0.1, 0.5, 0.9 / ta, 1.1 / ta, 3.0 / ta, 40.0])
    mu, kappa = impact_coefficients(RoughImpact(Sawtooth(ta), 0.6), tb, dim)
    assert mu.shape == tb.shape
    np.testing.assert_allclose(mu, mu_closed_form(ta, tb), rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(kappa, kappa_closed_form(ta, tb, 0.6), rtol=1e-12, atol=1e-14)


def test_mu_continuous_at_regime_boundary():
    ta = 0.7
    tb0 = math.tan(math.pi / 2 - math.atan(ta))
    law = RoughImpact(Sawtooth(ta), 0.5)
    lo = impact_coefficients(law, tb0 * (1 - 1e-10))[0]
    hi = impact_coefficients(law, tb0 * (1 + 1e-10))[0]
    assert lo == pytest.approx(ta, abs=1e-8) and hi == pytest.approx(ta, abs=1e-8)


def test_scalar_in_float_out_and_newton_has_no_friction():
    mu, kappa = impact_coefficients(Newton(0.8), 1.3)
    assert isinstance(mu, float) and isinstance(kappa, float)
    assert mu == 0.0 and kappa == pytest.approx(0.8, rel=1e-15)


RELIEFS = [Sawtooth(0.8), ConstantSlope(0.8), SlopeDistribution.beckmann(0.5),
           SlopeDistribution.ggx(0.3), Profile.sinusoid(0.8)]


@pytest.mark.parametrize("relief", RELIEFS, ids=lambda r: type(r).__name__)
def test_direct_impact_kappa_is_newtonian(relief):
    """3°: for v_l = 0, κ does not depend on |v_n| and equals (1+e)∫cos³α/∫cos α − 1 (4.2),
    the moments by adaptive quadrature of the relief's definition."""
    law = RoughImpact(relief, 0.7)
    kappa = independent.lambda_kappa(relief, 0.7, 3)[1]
    for vn in (1e-3, 1.0, 250.0):
        v = np.array([0.0, 0.0, -vn])
        vp = law(np.eye(3), [0, 0, 1], v)
        assert -vp[2] / v[2] == pytest.approx(kappa, rel=1e-12)
        assert np.all(vp[:2] == 0)


def test_kappa_equals_e_for_zero_tilt_and_falls_with_tilt():
    ks = [impact_coefficients(RoughImpact(ConstantSlope(t), 0.8), 0.0, 3)[1]
          for t in (0.0, 0.2, 0.5, 1.0)]
    assert ks[0] == pytest.approx(0.8, rel=1e-15)
    assert np.all(np.diff(ks) < 0)


@pytest.mark.parametrize("relief", RELIEFS, ids=lambda r: type(r).__name__)
def test_kappa_grows_with_tangential_speed_and_can_exceed_one(relief):
    """4°: with |v_n| fixed κ increases with |v_l| and, at large β, exceeds 1 (e = 1)."""
    tb = np.linspace(0.0, 3.0, 13)
    _, kappa = impact_coefficients(RoughImpact(relief, 1.0), tb, 3)
    assert np.all(np.diff(kappa) > 0)
    assert kappa[-1] > 1.0


def test_sinusoid_friction_rises_peaks_and_falls():
    """Shading on a C¹ profile: μ(tan β) is not monotone (the broken curve of Fig. 1)."""
    tb = np.array([0.2, 1.0, 3.0, 10.0, 40.0])
    mu, _ = impact_coefficients(RoughImpact(Profile.sinusoid(1.0), 0.5), tb)
    assert mu[0] < mu[1] < mu[2]
    assert mu[2] > mu[3] > mu[4]
    assert np.all(mu < 1.0)  # never above the sawtooth's tan α = 1


def test_bad_input():
    with pytest.raises(ValueError, match="`law` must be an ImpactLaw"):
        impact_coefficients("newton", 1.0)
    with pytest.raises(ValueError, match="`tan_beta` must be finite"):
        impact_coefficients(Newton(0.5), np.inf)
    with pytest.raises(ValueError, match="`dim` must be an integer >= 2"):
        impact_coefficients(Newton(0.5), 1.0, dim=1)
