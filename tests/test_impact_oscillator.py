"""The impact oscillator x'' + 2ζx' + x = cos ωt with a stop at x = d: its closed forms
(docs/impact-oscillator.md) against the engine, the return maps and the limits."""

import pickle

import numpy as np
import pytest

import hybrid
from systems import impact_oscillator as io

X = io.free_response().amplitude
TIGHT = {"rtol": 1e-13, "atol": 1e-15}


def _stop(eps):
    return X * (1.0 - eps)


def test_free_response_solves_the_forced_equation():
    """ẍ + 2ζẋ + x = cos ωt holds along X cos(ωt − φ) (the amplitude and phase of the
    forced response), for several (ζ, ω) on both sides of resonance."""
    t = np.linspace(0.0, 10.0, 101)
    for zeta, omega in [(0.05, 2.0), (0.2, 0.5), (0.0, 3.0), (0.5, 1.0)]:
        x, xd, xdd = io.free_response(zeta, omega)(t)
        np.testing.assert_allclose(xdd + 2 * zeta * xd + x, np.cos(omega * t), atol=1e-13)


def test_free_response_is_the_simulated_steady_state():
    """Far from the stop (d = 2X) the motion started on the free response stays on it."""
    free = io.free_response()
    x0, v0, _ = free(0.0)
    traj = hybrid.simulate(io.impact_oscillator(2 * X), [x0], [v0], (0.0, 20.0), **TIGHT)
    t = np.linspace(0.0, 20.0, 201)
    q, _ = traj(t)
    assert not traj.impacts
    np.testing.assert_allclose(q[:, 0], free(t)[0], atol=1e-11)


@pytest.mark.parametrize("eps", [1e-1, 1e-2, 1e-3])
def test_period_one_orbit_returns_to_itself(eps):
    """Started just after the closed-form impact, the simulated motion is back at the stop
    one forcing period later with the closed-form impact velocity, to 1e-10."""
    orb = io.period_one_orbit(_stop(eps))
    traj = hybrid.simulate(io.impact_oscillator(orb.d), [orb.d], [orb.v_plus],
                           (orb.t, orb.t + 1.5 * orb.period), max_impacts=1, **TIGHT)
    imp = traj.impacts[0]
    assert imp.kind is hybrid.ImpactKind.IMPACT
    assert abs(imp.t - (orb.t + orb.period)) <= 1e-10 * orb.period
    assert abs(imp.v_minus[0] - orb.v_minus) <= 1e-10 * max(orb.v_minus, 1e-3)


def test_period_one_flight_is_the_simulated_motion():
    """The closed-form flight x(t) (free response plus homogeneous motion) is the simulated
    one at every time of the period, to 1e-11."""
    orb = io.period_one_orbit(_stop(1e-2))
    traj = hybrid.simulate(io.impact_oscillator(orb.d), [orb.d], [orb.v_plus],
                           (orb.t, orb.t + 0.999 * orb.period), **TIGHT)
    t = np.linspace(orb.t, orb.t + 0.999 * orb.period, 301)
    q, v = traj(t)
    x, xd = orb(t)
    np.testing.assert_allclose(q[:, 0], x, atol=1e-11)
    np.testing.assert_allclose(v[:, 0], xd, atol=1e-11)


@pytest.mark.parametrize("eps, options", [(1e-1, {}), (1e-2, {}), (1e-3, {}), (1e-4, {}),
                                          (1e-6, TIGHT)])
def test_multipliers_match_the_return_map_jacobian(eps, options):
    """The closed-form multipliers (eigenvalues of Φ(T)·S) are the eigenvalues of the impact
    map's variational Jacobian at the closed-form orbit, from a complex pair far from
    grazing to the real pair (−41, −0.011) near it, to 1e-6 of the spectral radius (the
    eigenvalues' condition: their errors scale with ‖J‖)."""
    orb = io.period_one_orbit(_stop(eps))
    pm = hybrid.PoincareMap(io.impact_oscillator(orb.d), hybrid.ImpactSection(0), **options)
    mu = np.linalg.eigvals(pm.jacobian(orb.t, [orb.d], [orb.v_plus]))
    mu = mu[np.argsort(-np.abs(mu), kind="stable")]
    if np.iscomplexobj(mu) and np.any(mu.imag != 0):
        mu = np.sort_complex(mu)
        ref = np.sort_complex(orb.multipliers)
    else:
        ref = orb.multipliers
    np.testing.assert_allclose(mu, ref, rtol=0, atol=1e-6 * abs(ref[0]))


def test_multiplier_diverges_like_the_inverse_distance_to_grazing():
    """Within the closed form, as ε = (X − d)/X → 0 the impact velocity becomes linear in ε
    and the leading multiplier diverges like ε⁻¹ (the 1/v⁻ of the saltation matrix): the
    log–log slopes between ε = 1e-10 and 1e-9 are 1 and −1 to 1e-4 (the O(1) part of μ₁,
    the flow's trace, is 3e-5 of it at 1e-9)."""
    lo, hi = io.period_one_orbit(_stop(1e-10)), io.period_one_orbit(_stop(1e-9))
    assert np.log10(hi.v_minus / lo.v_minus) == pytest.approx(1.0, abs=1e-4)
    mu_lo, mu_hi = abs(lo.multipliers[0]), abs(hi.multipliers[0])
    assert np.log10(mu_hi / mu_lo) == pytest.approx(-1.0, abs=1e-4)


def test_multiplier_times_impact_velocity_tends_to_the_saltation_limit():
    """μ₁ v⁻ → Φ₁₂(T)(1 + r)ẍ_g with ẍ_g = −ω²X the acceleration at the grazing point and
    Φ₁₂(T) = e^{−ζT} sin(ω_d T)/ω_d (the flow's position response to a velocity kick): the
    product of the only unbounded entry of S and the flow, to 1e-6 at ε = 1e-11 (the
    correction is O(v⁻), 3e-7 there)."""
    zeta, omega, r = 0.05, 2.0, 0.8
    T, wd = 2 * np.pi / omega, np.sqrt(1 - zeta**2)
    phi12 = np.exp(-zeta * T) * np.sin(wd * T) / wd
    orb = io.period_one_orbit(_stop(1e-11))
    limit = phi12 * (1 + r) * (-omega**2 * X)
    assert orb.multipliers[0].real * orb.v_minus == pytest.approx(limit, rel=1e-6)


def test_impact_velocity_grows_like_the_square_root_far_from_grazing():
    """Beyond the crossover ε_c = (αω)²/2 ≈ 2e-4 the phase term dominates and v⁻ ∝ √ε: the
    log–log slope of v⁻ between ε = 0.03 and 0.1 is 1/2 within 0.03."""
    a, b = io.period_one_orbit(_stop(0.03)), io.period_one_orbit(_stop(0.1))
    slope = np.log(b.v_minus / a.v_minus) / np.log(0.1 / 0.03)
    assert slope == pytest.approx(0.5, abs=0.03)


def test_period_doubling_distance_is_where_the_return_map_has_multiplier_minus_one():
    """At the closed-form ε_pd (1.5291e-5 for ζ = 0.05, ω = 2, r = 0.8) the variational
    Jacobian of the impact map at the closed-form orbit has a multiplier −1 to 1e-6."""
    eps = io.period_doubling_distance()
    assert eps == pytest.approx(1.5291e-5, rel=1e-4)
    orb = io.period_one_orbit(_stop(eps))
    pm = hybrid.PoincareMap(io.impact_oscillator(orb.d), hybrid.ImpactSection(0), **TIGHT)
    mu = np.linalg.eigvals(pm.jacobian(orb.t, [orb.d], [orb.v_plus]))
    assert np.min(np.abs(mu + 1.0)) <= 1e-6


def test_system_pickles():
    """Module-level callables: the system survives pickling with the same force and gap."""
    sysm = io.impact_oscillator(0.3, r=0.7, zeta=0.1, omega=1.5)
    back = pickle.loads(pickle.dumps(sysm))
    q, v = np.array([0.1]), np.array([0.2])
    np.testing.assert_array_equal(back.generalized_force(0.7, q, v),
                                  sysm.generalized_force(0.7, q, v))
    assert back.constraints[0].gap(0.0, q) == pytest.approx(0.2, abs=1e-15)


def test_no_impacting_orbit_beyond_grazing():
    with pytest.raises(ValueError, match="`d`.*no impacting period-1 orbit"):
        io.period_one_orbit(X * (1 + 1e-6))


@pytest.mark.parametrize("kwargs, match", [
    ({"d": np.nan}, "`d`"), ({"d": 0.3, "r": 1.3}, "`r`"),
    ({"d": 0.3, "zeta": 1.0}, "`zeta`"), ({"d": 0.3, "omega": 0.0}, "`omega`"),
])
def test_bad_parameters_name_the_argument(kwargs, match):
    with pytest.raises(ValueError, match=match):
        io.impact_oscillator(**kwargs)


def test_mid_flight_grazing_is_where_the_flight_starts_to_cross_the_stop():
    """Undamped, ω = 1.5: the period-1 orbit's flight rises back to the stop between impacts
    and touches it at d_g (flight_grazing_stop); just above d_g the orbit is admissible, just
    below its flight crosses the stop (the check of period_one_orbit on 4001 points), and the
    flight simulated from the orbit's impact state 1e-9 above d_g peaks in mid-flight where
    flight_peak says, to 1e-11, below the stop."""
    d_g = io.flight_grazing_stop(0.8, 0.0, 1.5, bracket=(-0.26, -0.27))
    assert io.flight_peak(d_g, 0.8, 0.0, 1.5) == pytest.approx(d_g, abs=1e-13)
    io.period_one_orbit(d_g + 1e-6, 0.8, 0.0, 1.5)
    with pytest.raises(ValueError, match="the period-1 solution's flight crosses the stop"):
        io.period_one_orbit(d_g - 1e-6, 0.8, 0.0, 1.5)
    orb = io.period_one_orbit(d_g + 1e-9, 0.8, 0.0, 1.5)
    traj = hybrid.simulate(io.impact_oscillator(d_g + 1e-9, zeta=0.0, omega=1.5),
                           [d_g + 1e-9], [orb.v_plus], (orb.t, orb.t + 0.9 * orb.period),
                           rtol=1e-12, atol=1e-14)
    from scipy.optimize import minimize_scalar
    ts = orb.t + np.linspace(0.2, 0.8, 2001) * orb.period  # the interior of the flight
    k = int(np.argmax(traj(ts)[0][:, 0]))
    peak = minimize_scalar(lambda s: -traj(s)[0][0], bounds=(ts[k - 1], ts[k + 1]),
                           method="bounded", options={"xatol": 1e-12})
    assert -peak.fun == pytest.approx(io.flight_peak(d_g + 1e-9, 0.8, 0.0, 1.5), abs=1e-11)
    assert -peak.fun < d_g + 1e-9  # clear of the stop, by about 3e-9
    with pytest.raises(ValueError, match="does not contain a grazing in mid-flight"):
        io.flight_grazing_stop(0.8, 0.0, 1.5, bracket=(-0.2, -0.25))
