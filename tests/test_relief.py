"""Reliefs: moments, hidden facets, shading, against quadrature, closed forms and Monte Carlo."""

from __future__ import annotations

import math

import numpy as np
import pytest
from independent import azimuth_mean_cos2, tilt_mean
from scipy import integrate

from hybrid.relief import (
    ConstantSlope,
    Profile,
    Sawtooth,
    SlopeDistribution,
    SlopeModel,
)

# -- validation ------------------------------------------------------------------------------


def test_bad_parameters_get_clear_errors():
    with pytest.raises(ValueError, match=r"`slope` must be >= 0; got -1.0."):
        Sawtooth(-1.0)
    with pytest.raises(ValueError, match=r"`slope` must be >= 0; got -0.5."):
        ConstantSlope(-0.5)
    with pytest.raises(ValueError, match="`slope` must be finite; got nan."):
        Sawtooth(float("nan"))
    with pytest.raises(ValueError, match=r"`period` must be positive; got 0.0."):
        Profile(np.sin, 0.0)
    with pytest.raises(ValueError, match=r"`period` must be positive; got -2.0."):
        Profile.sinusoid(1.0, period=-2.0)
    with pytest.raises(ValueError, match="`height` must be callable"):
        Profile(3.0, 1.0)
    with pytest.raises(ValueError, match="`model` must be one of"):
        SlopeDistribution("gauss", 0.3)
    with pytest.raises(ValueError, match=r"`roughness` must be positive; got 0.0."):
        SlopeDistribution.ggx(0.0)
    with pytest.raises(ValueError, match=r"`tan_beta` must be finite and >= 0"):
        Sawtooth(1.0).mean_jump(-1.0)
    with pytest.raises(ValueError, match=r"`dim` must be an integer >= 2; got 1."):
        ConstantSlope(1.0).moments(1)


@pytest.mark.parametrize("kwargs, match", [
    ({"height": math.sin}, r"^`height` is not vectorized: calling it on arrays raised TypeError: "
                           r"only .* can be converted to Python scalars\. It must accept an array "
                           r"x and return an array of the same shape: use numpy's functions "
                           r"\(numpy.sin, not math.sin\), or wrap it with numpy.vectorize\.$"),
    ({"height": np.sin, "slope": math.cos}, r"^`slope` is not vectorized: calling it on arrays"),
    ({"height": lambda x: 1.0 if x > 0.5 else 0.0},
     r"^`height` is not vectorized: calling it on arrays raised ValueError: The truth value"),
], ids=["math-sin", "math-cos-slope", "if-on-arrays"])
def test_profile_of_a_scalar_function_says_it_is_not_vectorized(kwargs, match):
    """A raw "only 0-dimensional arrays can be converted to Python scalars" before."""
    with pytest.raises(ValueError, match=match) as info:
        Profile(period=2 * math.pi, **kwargs)
    assert isinstance(info.value.__cause__, (TypeError, ValueError))


def test_profile_of_a_vectorized_scalar_function_is_the_numpy_one():
    wrapped = Profile(np.vectorize(math.sin), 2 * math.pi)
    numpy = Profile(np.sin, 2 * math.pi)
    x = np.linspace(0.0, 2 * math.pi, 7)
    np.testing.assert_allclose(wrapped.slope_at(x), numpy.slope_at(x), rtol=0, atol=1e-12)


@pytest.mark.parametrize("kwargs, match", [
    ({"height": lambda x: np.sin(x) + 0j}, r"^`height` returned complex values .*real floats"),
    ({"height": lambda: 0.0}, r"^`height` must have the signature height\(x\); got a callable "
                              r"taking 0 arguments \(\)\.$"),
    ({"height": np.sin, "slope": lambda x, y: x},
     r"^`slope` must have the signature slope\(x\); got a callable taking 2 arguments"),
], ids=["complex", "no-argument", "two-argument-slope"])
def test_profile_callables_are_checked(kwargs, match):
    with pytest.raises(ValueError, match=match):
        Profile(period=2 * math.pi, **kwargs)


def test_model_accepts_enum_and_string():
    assert SlopeDistribution("GGX", 0.2).model is SlopeModel.GGX
    assert SlopeDistribution.beckmann(0.2) == SlopeDistribution(SlopeModel.BECKMANN, 0.2)


# -- slope distributions ---------------------------------------------------------------------

def base_density(model, r, d):
    """Radial density of t = tan α per unit base area (independent form, in t)."""
    if model == "beckmann":
        return lambda t: t ** (d - 1) * np.exp(-(t / r) ** 2)
    return lambda t: t ** (d - 1) * (1 + (t / r) ** 2) ** (-(d + 2) / 2)


@pytest.mark.parametrize("model", ["beckmann", "ggx"])
@pytest.mark.parametrize("r", [0.15, 0.7, 2.0])
@pytest.mark.parametrize("dim", [2, 3, 4])
def test_moments_match_adaptive_quadrature(model, r, dim):
    rel = SlopeDistribution(model, r)
    p = base_density(model, r, dim - 1)

    def E(fn):  # true-area weights √(1 + t²)
        num = integrate.quad(lambda t: p(t) * math.sqrt(1 + t * t) * fn(t), 0, np.inf,
                             epsabs=0, epsrel=1e-13, limit=400)[0]
        den = integrate.quad(lambda t: p(t) * math.sqrt(1 + t * t), 0, np.inf, epsabs=0,
                             epsrel=1e-13, limit=400)[0]
        return num / den

    m = rel.moments(dim)
    assert m.cos == pytest.approx(E(lambda t: (1 + t * t) ** -0.5), rel=1e-11)
    assert m.cos3 == pytest.approx(E(lambda t: (1 + t * t) ** -1.5), rel=1e-11)
    assert m.sin2cos == pytest.approx(E(lambda t: t * t * (1 + t * t) ** -1.5), rel=1e-10)
    assert m.sin2cos_l == pytest.approx(m.sin2cos / (dim - 1), rel=1e-14)


@pytest.mark.parametrize("rel", [SlopeDistribution.beckmann(0.4), SlopeDistribution.ggx(0.4),
                                 SlopeDistribution.beckmann(1.5), SlopeDistribution.ggx(0.1)],
                         ids=["beckmann-0.4", "ggx-0.4", "beckmann-1.5", "ggx-0.1"])
@pytest.mark.parametrize("dim", [2, 3, 5])
@pytest.mark.parametrize("tb", [0.05, 0.5, 2.0, 8.0, 100.0])
def test_reached_projected_area_matches_smith_lambda(rel, dim, tb):
    """∫_{G*} −(N, v̂) D dm = cos β (1 + Λ(β)): an exact identity of microfacet theory.

    Λ is Smith's closed form; the left side is S₀ from the hidden-facet quadrature of (2.8),
    so this checks the G* restriction independently.
    """
    c = 1 / math.hypot(1, tb)
    S0 = rel._sums(c, tb * c, dim)[0]
    per_base_area = 1.0 / rel.moments(dim).cos  # ∫ D dm = E_base[sec α] = 1 / E_true[cos α]
    lhs = -S0 * per_base_area / c
    assert lhs == pytest.approx(1 + float(rel.smith_lambda(tb)), rel=1e-11)
    assert float(rel.smith_g1(tb)) == pytest.approx(1 / lhs, rel=1e-11)


@pytest.mark.parametrize("tb", [0.0, 0.6, 2.0, 6.0])
def test_beckmann_matches_monte_carlo_over_a_random_gaussian_profile(tb):
    """Slopes of generated Gaussian profiles (uniform in x₁) weighted by true area."""
    r, e = 0.5, 1.0
    sigma = r / math.sqrt(2)
    rng = np.random.default_rng(3)
    L, modes, npts, reals = 1.0, 64, 512, 400
    j = np.arange(1, modes + 1)
    k = 2 * math.pi * j / L
    amp = j ** -1.0
    amp *= sigma / math.sqrt(np.sum((amp * k) ** 2))  # slope variance σ² over realizations
    x = rng.uniform(0, L, npts)
    v = np.array([tb, -1.0]) / math.hypot(tb, 1.0)
    num = np.zeros((reals, 2))
    den = np.zeros(reals)
    for i in range(reals):
        a = rng.standard_normal(modes) * amp
        b = rng.standard_normal(modes) * amp
        gp = np.cos(np.outer(x, k)) @ (b * k) - np.sin(np.outer(x, k)) @ (a * k)
        ds = np.sqrt(1 + gp * gp)
        N = np.stack([-gp, np.ones_like(gp)], axis=1) / ds[:, None]
        vn = N @ v
        w = np.where(vn < 0, ds, 0.0)
        num[i] = (w * vn * vn) @ N / npts
        den[i] = (w * vn).sum() / npts
    est = -(1 + e) * num.mean(0) / den.mean()
    # realizations are independent: delta-method standard error over realizations
    resid = -(1 + e) * (num + (est / (1 + e))[None, :] * den[:, None]) / den.mean()
    se = resid.std(0, ddof=1) / math.sqrt(reals)
    jn, jl = SlopeDistribution.beckmann(r).mean_jump(tb, 2)
    got = (1 + e) * np.array([jl, jn])
    assert np.all(np.abs(got - est) <= 4 * se + 1e-12), (got, est, se)


def test_mean_jump_is_vectorized():
    rel = SlopeDistribution.ggx(0.3)
    tb = np.array([[0.0, 0.5], [1.0, 4.0]])
    jn, jl = rel.mean_jump(tb, 3)
    assert jn.shape == (2, 2) and jl.shape == (2, 2)
    assert jn[1, 0] == pytest.approx(rel.mean_jump(1.0, 3)[0], rel=1e-15)


# -- fixed tilt ------------------------------------------------------------------------------

@pytest.mark.parametrize("tb", [0.0, 0.4, 1.0, 1.7, 20.0])
def test_constant_slope_in_2d_is_the_sawtooth(tb):
    a = np.array(ConstantSlope(0.6).mean_jump(tb, 2))
    b = np.array(Sawtooth(0.6).mean_jump(tb, 2))
    np.testing.assert_allclose(a, b, rtol=1e-15, atol=1e-16)


@pytest.mark.parametrize("dim", [3, 4, 6])
def test_constant_slope_hidden_azimuths_against_adaptive_quadrature(dim):
    """S₀ and S₁ of (2.8) by adaptive quadrature over φ with the density sin^{n−3} φ."""
    ta, tb = 2.0, 1.5
    a, b = math.atan(ta), math.atan(tb)
    vhat = np.array([-math.cos(b), math.sin(b)])  # (n°, û)

    def N(phi):
        return np.array([math.cos(a), math.sin(a) * math.cos(phi)])

    cstar = 1 / (ta * tb)
    phistar = math.acos(cstar)
    Z = integrate.quad(lambda p: math.sin(p) ** (dim - 3), 0, math.pi)[0]

    def integral(fn):
        return integrate.quad(lambda p: fn(p) * math.sin(p) ** (dim - 3) / Z, phistar, math.pi,
                              epsabs=1e-15, epsrel=1e-13)[0]

    S0 = integral(lambda p: N(p) @ vhat)
    S1 = np.array([integral(lambda p, i=i: (N(p) @ vhat) ** 2 * N(p)[i]) for i in range(2)])
    jn, jl = ConstantSlope(ta).mean_jump(tb, dim)
    np.testing.assert_allclose([jn, jl], -S1 / S0, rtol=1e-12)


@pytest.mark.parametrize("relief", [ConstantSlope(0.75), SlopeDistribution.beckmann(0.4),
                                    SlopeDistribution.ggx(0.3)],
                         ids=["constant-slope", "beckmann", "ggx"])
@pytest.mark.parametrize("dim", [3, 4, 6])
def test_isotropic_tangential_moment_is_the_azimuth_average(relief, dim):
    """∫(a, l)² sin²α cos α dP with l uniform on the sphere of the tangent space: the azimuth
    average E[(a, l)²] by quadrature over the density sin^(n−3) φ (= 1/(n − 1))."""
    s2c = tilt_mean(relief, lambda a: math.sin(a) ** 2 * math.cos(a), dim)
    assert relief.moments(dim).sin2cos_l == pytest.approx(s2c * azimuth_mean_cos2(dim),
                                                          rel=1e-12)


@pytest.mark.parametrize("relief", [Sawtooth(0.75), Profile.sinusoid(1.3)],
                         ids=["sawtooth", "sinusoid"])
@pytest.mark.parametrize("dim", [2, 3, 5])
def test_ridged_relief_tilts_only_along_the_motion(relief, dim):
    """A ridged relief tilts along v_l: (a, l)² = 1 for a = û, in any dimension."""
    s2c = tilt_mean(relief, lambda a: math.sin(a) ** 2 * math.cos(a), dim)
    assert relief.moments(dim).sin2cos_l == pytest.approx(s2c, rel=1e-12)


_KINK = pytest.mark.xfail(strict=True, reason=(
    "Profile's tilt quadrature has no panel ends where g' = 0, where func(arctan|g'|) has a "
    "kink for a func odd in α: error ~1e-5 (docs/guide/laws.md claims ~1e-12)"))
_EXPECTATION_CASES = [
    pytest.param(relief, func, id=f"{rid}-{fid}",
                 marks=[_KINK] if (rid == "sinusoid" and fid == "sin") else [])
    for rid, relief in [("beckmann", SlopeDistribution.beckmann(0.3)),
                        ("ggx", SlopeDistribution.ggx(0.5)), ("sinusoid", Profile.sinusoid(0.9)),
                        ("sawtooth-profile", Profile.sawtooth(0.6))]
    for fid, func in [("sin", np.sin), ("alpha^2", lambda a: a * a),
                      ("cos^5", lambda a: np.cos(a) ** 5)]
]


@pytest.mark.parametrize("relief, func", _EXPECTATION_CASES)
@pytest.mark.parametrize("dim", [2, 3])
def test_tilt_expectation_matches_adaptive_quadrature_of_the_definition(relief, func, dim):
    assert relief.tilt_expectation(func, dim) == pytest.approx(tilt_mean(relief, func, dim),
                                                               rel=1e-12)


# -- explicit profiles -----------------------------------------------------------------------

@pytest.mark.parametrize("ta", [0.4, 1.0, 3.0])
@pytest.mark.parametrize("tb", [0.0, 0.3, 0.99, 1.0 / 0.4 + 0.1, 5.0, 50.0])
def test_profile_sawtooth_ray_casting_equals_2_8(ta, tb):
    """No facet of the sawtooth family hit is shaded in a way that changes (2.8).

    See docs/rough-impact.md.
    """
    a = np.array(Profile.sawtooth(ta, period=0.7).mean_jump(tb))
    b = np.array(Sawtooth(ta).mean_jump(tb))
    np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-13)


def brute_force_beam(profile, tb, rays, rng, e=1.0):
    """Monte Carlo over the beam offset with first hits found by marching (independent)."""
    L = profile.period
    amp = profile.amplitude
    d = np.array([math.sin(math.atan(tb)), -math.cos(math.atan(tb))])
    out = np.empty((rays, 2))
    for i in range(rays):
        mirrored = i % 2 == 1
        x0 = rng.uniform(0, L)
        p = np.array([x0, amp * 1.01])
        ds = 1e-3 * L
        s = np.arange(0, 2.05 * amp / -d[1] + 2 * ds, ds)[:, None]
        pts = p + s * d
        gfun = (lambda x: profile.height(-x)) if mirrored else profile.height
        h = pts[:, 1] - gfun(pts[:, 0])
        j = int(np.argmax(h < 0))
        lo, hi = s[j - 1, 0], s[j, 0]
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            q = p + mid * d
            if q[1] - gfun(np.array([q[0]]))[0] < 0:
                hi = mid
            else:
                lo = mid
        x = (p + hi * d)[0]
        gp = -profile.slope(np.array([-x]))[0] if mirrored else profile.slope(np.array([x]))[0]
        N = np.array([-gp, 1.0]) / math.hypot(1, gp)
        out[i] = -(1 + e) * (N @ d) * N
    return out


@pytest.mark.parametrize("tb", [0.5, 3.0, 12.0])
def test_sinusoid_shading_agrees_with_brute_force_ray_casting(tb):
    prof = Profile.sinusoid(1.0)
    rng = np.random.default_rng(5)
    jumps = brute_force_beam(prof, tb, 1500, rng)
    mean, se = jumps.mean(0), jumps.std(0, ddof=1) / math.sqrt(len(jumps))
    jn, jl = prof.mean_jump(tb)
    got = 2.0 * np.array([jl, jn])
    assert np.all(np.abs(got - mean) <= 4 * se + 1e-12), (got, mean, se)


def test_unshaded_profile_equals_true_area_weighted_2_8():
    """No shading (tan β < 1/max|g′|): beam average = (2.8) with weights √(1 + g′²) dx."""
    prof = Profile.gaussian(0.3, seed=4)
    tb = 0.4
    x = np.linspace(0, 1, 20000, endpoint=False)
    gp = prof.slope(x)
    assert np.max(np.abs(gp)) * tb < 1
    ds = np.sqrt(1 + gp ** 2)
    v = np.array([-1.0, tb]) / math.hypot(1, tb)
    S0, S1 = 0.0, np.zeros(2)
    for sign in (1, -1):  # the relief is the profile and its mirror image, ½ each
        N = np.stack([1 / ds, -sign * gp / ds], axis=1)  # (n°, û)
        vn = N @ v
        S0 += 0.5 * np.mean(ds * vn)
        S1 += 0.5 * (ds * vn * vn) @ N / x.size
    np.testing.assert_allclose(prof.mean_jump(tb), -S1 / S0, rtol=1e-12)


def test_visible_intervals_end_at_grazing_points_and_shadow_ends():
    prof = Profile.sinusoid(1.5)
    tb = 4.0
    cot = 1 / tb
    vis = prof.visible_intervals(tb)
    assert len(vis) == 1
    a, b = vis[0]
    psi = lambda x: prof.height(np.array([x]))[0] + x * cot  # noqa: E731
    assert prof.slope(np.array([b]))[0] == pytest.approx(-cot, abs=1e-12)
    assert psi(a) == pytest.approx(psi(b - 1.0), abs=1e-12)  # shadow of the previous crest
    assert b - a < 0.5  # grazing beams reach only part of the period


def test_gaussian_profile_has_requested_rms_slope():
    prof = Profile.gaussian(0.37, period=2.0, seed=1)
    x = np.linspace(0, 2.0, 4096, endpoint=False)
    assert math.sqrt(np.mean(prof.slope(x) ** 2)) == pytest.approx(0.37, rel=1e-12)
    # default slope = numerical derivative of the height
    p2 = Profile(prof.height, 2.0)
    np.testing.assert_allclose(p2.slope(x), prof.slope(x), atol=1e-7)


def test_profile_moments_against_direct_integration():
    prof = Profile.sinusoid(1.0)
    x = np.linspace(0, 1, 4096, endpoint=False)  # periodic trapezoid: spectral
    gp = np.cos(2 * math.pi * x)
    ds = np.sqrt(1 + gp * gp)
    m = prof.moments(2)
    assert m.cos == pytest.approx(1 / ds.mean(), rel=1e-13)
    assert m.cos3 == pytest.approx(np.mean(ds ** -2) / ds.mean(), rel=1e-13)
    assert m.sin2cos == pytest.approx(np.mean(gp ** 2 / ds ** 2) / ds.mean(), rel=1e-13)


def _ray_marched_jump(profile, tan_beta, rays=400, steps=3000):
    """Independent reference: a beam of straight rays, each taking the smooth impact
    −(N, d) N (e = 0) on the first facet it meets, found by marching and bisection; the
    relief is the profile and its mirror image, ½ each. Returns (jump_n, jump_l)."""
    L, amp = profile.period, profile.amplitude
    b = math.atan(tan_beta)
    out = np.zeros(2)
    for sgn in (1.0, -1.0):
        d = np.array([sgn * math.sin(b), -math.cos(b)])
        x0 = (np.arange(rays) + 0.5) / rays * L
        y0 = amp * 1.001
        t = np.linspace(0.0, 2.01 * amp / math.cos(b), steps)
        X = x0[:, None] + t[None, :] * d[0]
        H = (y0 + t[None, :] * d[1]) - profile.height(X.ravel()).reshape(X.shape)
        j = np.argmax(H < 0, axis=1)
        lo, hi = t[j - 1], t[j]
        for _ in range(50):
            mid = 0.5 * (lo + hi)
            above = (y0 + mid * d[1]) - profile.height(x0 + mid * d[0]) > 0
            lo, hi = np.where(above, mid, lo), np.where(above, hi, mid)
        s = profile.slope(x0 + hi * d[0])
        N = np.stack([-s, np.ones_like(s)], 1) / np.sqrt(1 + s * s)[:, None]
        dv = (-(N @ d)[:, None] * N).mean(0)
        dv[0] *= sgn
        out += 0.5 * dv
    return out[1], out[0]


@pytest.mark.parametrize("tan_beta", [0.5, 2.0, 5.0])
def test_shaded_random_profile_matches_ray_marching(tan_beta):
    """A random Gaussian profile at oblique incidence: long hidden pieces with many wiggles."""
    p = Profile.gaussian(1.0)
    jn, jl = p.mean_jump(tan_beta)
    rn, rl = _ray_marched_jump(p, tan_beta)
    # the tolerance is the reference's: 400 rays marched in 3000 steps agree to 2.2e-4 here,
    # and 1600 rays move the reference by as much (2.5e-4), not towards a tighter value
    assert float(jn) == pytest.approx(rn, abs=5e-4)
    assert float(jl) == pytest.approx(rl, abs=5e-4)


@pytest.mark.parametrize("profile", [Profile.sinusoid(10.0), Profile.gaussian(1.0)],
                         ids=["steep sinusoid", "gaussian"])
@pytest.mark.parametrize("tan_beta", [10.0, 100.0, 1e4, 1e8])
def test_grazing_incidence_on_a_steep_profile_does_not_create_energy(profile, tan_beta):
    from hybrid import RoughImpact

    law = RoughImpact(profile, 1.0)
    v = np.array([tan_beta, -1.0]) / math.hypot(tan_beta, 1.0)
    vp = law(np.eye(2), [0.0, 1.0], v)
    assert vp @ vp <= v @ v * (1 + 1e-9)


@pytest.mark.parametrize("r", [1.0, 30.0, 300.0, 1000.0])
def test_beckmann_normal_incidence_closed_form_at_any_roughness(r):
    """n = 2, v_l = 0: −Δv_n/((1+e)|v|) = ∫cos³α dP/∫cos α dP = √π e^{1/r²} erfc(1/r)/r."""
    from scipy.special import erfcx

    exact = math.sqrt(math.pi) * erfcx(1.0 / r) / r
    assert float(SlopeDistribution.beckmann(r).mean_jump(0.0, 2)[0]) == pytest.approx(
        exact, rel=1e-12)


@pytest.mark.parametrize("make, match", [
    (lambda: ConstantSlope(0.5, nodes="x"), r"`nodes` must be an integer >= 2; got 'x'"),
    (lambda: SlopeDistribution.beckmann(0.5, nodes=None), r"`nodes` must be an integer >= 4"),
    (lambda: Profile.sinusoid(0.5, resolution="a"), r"`resolution` must be an integer >= 16"),
    (lambda: Profile.gaussian(1.0, modes=0), r"`modes` must be an integer >= 1; got 0"),
])
def test_bad_quadrature_options_are_named(make, match):
    with pytest.raises(ValueError, match=match):
        make()


# -- the public kernel of (2.8) ----------------------------------------------------------------

@pytest.mark.parametrize("alpha, beta", [(0.3, 0.2), (0.6, 0.9), (0.6, 1.2), (1.0, 0.4)])
def test_plane_jump_of_a_sawtooth_is_the_corrected_closed_form(alpha, beta):
    """Corrected (2.12) for β < π/2 − α and (2.13) for β ≥ π/2 − α, at unit speed and
    1 + e = 1: v = sin β û − cos β n°, jump = a n° + B sin β û."""
    sa, ca, sb, cb = math.sin(alpha), math.cos(alpha), math.sin(beta), math.cos(beta)
    if beta < math.pi / 2 - alpha:
        a, b = sb * sb * sa * sa / cb + cb * ca * ca, -2 * sb * sa * sa
    else:
        k = sb * sa + cb * ca
        a, b = k * ca, -k * sa
    got_a, got_B = Sawtooth(math.tan(alpha)).plane_jump(cb, sb, 2)
    assert got_a == pytest.approx(a, rel=1e-14)
    assert got_B * sb == pytest.approx(b, rel=1e-14)


@pytest.mark.parametrize("c, s", [(0.0, 1.0), (-0.6, 0.8), (0.6, -0.8), (0.6, 0.6), ("x", 1)])
def test_plane_jump_rejects_a_non_direction(c, s):
    with pytest.raises(ValueError, match="`cos_beta`, `sin_beta` must be"):
        Sawtooth(1.0).plane_jump(c, s)
    with pytest.raises(ValueError, match="`cos_beta`, `sin_beta` must be"):
        Sawtooth(1.0).plane_jacobian(c, s)


def test_profile_height_and_slope_of_the_mirror_image():
    """The mirror image of g is x ↦ g(−x), with slope −g′(−x)."""
    prof = Profile.sinusoid(0.7, period=2.0)
    x = np.array([0.1, 0.4, 1.3])
    k = math.pi  # 2π / L
    g, gp = (0.7 / k) * np.sin(k * x), 0.7 * np.cos(k * x)
    np.testing.assert_allclose(prof.height_at(x), g, rtol=1e-15)
    np.testing.assert_allclose(prof.height_at(x, mirrored=True), -g, rtol=1e-15)
    np.testing.assert_allclose(prof.slope_at(x), gp, rtol=1e-15)
    np.testing.assert_allclose(prof.slope_at(x, mirrored=True), -gp, rtol=1e-15)


# -- reached facets (the measure RoughImpact integrates on a physical surface) ---------------

@pytest.mark.parametrize("tan_beta", [0.2, 1.0, 3.0, 10.0])
def test_reached_azimuths_of_a_constant_slope_in_3d(tan_beta):
    """ConstantSlope in 3-D: a facet is reached iff cos φ < cot α cot β, so the reached
    fraction of azimuths is 1 − φ*/π with cos φ* = min(1, cot α cot β) (0 when none hidden)."""
    relief = ConstantSlope(0.8)
    c = 1.0 / math.hypot(1.0, tan_beta)
    F = relief.reached_facets(c, tan_beta * c, 3)
    cot = 1.0 / (0.8 * tan_beta)
    expected = 1.0 if cot >= 1.0 else 1.0 - math.acos(cot) / math.pi
    assert float(np.sum(F.weight)) == pytest.approx(expected, rel=1e-13)


@pytest.mark.parametrize("tan_beta", [0.5, 3.0])
def test_reached_facets_of_a_sawtooth_are_the_facets_facing_the_beam(tan_beta):
    """Sawtooth (slope 0.5): both facets (½ each) below β = π/2 − α (tan β = 2), only the one
    facing the motion (tangent component −sin α) above."""
    c = 1.0 / math.hypot(1.0, tan_beta)
    F = Sawtooth(0.5).reached_facets(c, tan_beta * c, 2)
    sa = math.sin(math.atan(0.5))
    net = {round(t, 12): float(np.sum(F.weight[np.isclose(F.tangent, t)])) for t in (sa, -sa)}
    assert net == ({round(sa, 12): 0.5, round(-sa, 12): 0.5} if tan_beta < 2.0
                   else {round(sa, 12): 0.0, round(-sa, 12): 0.5})


def test_reached_facets_of_a_shaded_profile_lie_in_front_of_the_beam():
    """Profile under shading returns the reached facets themselves: every node faces the
    incoming velocity, (N, v̂) = −cos β N_n + sin β N_l < 0, with positive weights."""
    c = 1.0 / math.hypot(1.0, 3.0)
    F = Profile.sinusoid(1.2).reached_facets(c, 3.0 * c, 2)
    assert np.all(F.weight > 0) and np.all(-c * F.normal + 3.0 * c * F.tangent < 1e-12)


def test_reached_facets_bad_arguments_get_clear_errors():
    relief = ConstantSlope(0.5)
    with pytest.raises(ValueError, match=r"`dim` must be 2 or 3 for reached_facets"):
        relief.reached_facets(1.0, 0.0, 4)
    with pytest.raises(ValueError, match=r"`azimuths` must be even; got 33."):
        relief.reached_facets(1.0, 0.0, 3, 33)
    with pytest.raises(ValueError, match=r"`cos_beta`, `sin_beta` must be"):
        relief.reached_facets(0.0, 1.0, 3)
