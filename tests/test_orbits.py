"""Periodic orbits of the vibrating table against the closed form (derived by hand).

Period-m orbit (one impact every m periods): the flight time is mT, so the rebound velocity is
u = g m T / 2 = π m g / ω, and ḟ₊ = −r ḟ₋ gives (1 + r) aω cos φ = (1 − r) u, i.e.
cos φ* = π m (1 − r)/((1 + r) Γ). Differentiating the impact map by hand at this point gives
J = [[1, (1 + r)/g], [−(1 + r) aω² sin φ, r² − (1 + r)² Γ sin φ]]
with trace 1 + r² − (1 + r)² Γ sin φ and determinant r²: μ² − tr μ + r² = 0.
"""

import numpy as np
import pytest

import hybrid
from hybrid import ImpactSection, PoincareMap, find_periodic_orbit
from systems.bouncing_ball import vibrating_table

G, OMEGA = 9.81, 2 * np.pi


def closed_form(r, gamma, m):
    """(phase φ*, rebound u, multipliers) of the period-m orbit, sin φ* > 0."""
    phi = np.arccos(np.pi * m * (1 - r) / ((1 + r) * gamma))
    tr = 1 + r * r - (1 + r) ** 2 * gamma * np.sin(phi)
    mu = np.roots([1.0, -tr, r * r]).astype(complex)
    return phi, np.pi * m * G / OMEGA, mu[np.argsort(-np.abs(mu))]


@pytest.mark.parametrize("r, gamma, m", [
    (0.5, 1.3, 1),   # stable (Γ₁ = 1.047 < Γ < Γ_pd = 1.527), real multipliers
    (0.8, 0.6, 1),   # stable, complex pair |μ| = r
    (0.5, 2.0, 1),   # unstable after period doubling
    (0.5, 2.3, 2),   # period 2, stable (Γ₂ = 2.094 < Γ < 2.371)
    (0.8, 1.0, 2),   # period 2, stable complex pair
])
def test_period_m_orbit_phase_and_multipliers(r, gamma, m):
    phi, u, mu = closed_form(r, gamma, m)
    a = gamma * G / OMEGA**2
    guess_t = (phi + 0.05) / OMEGA
    pm = PoincareMap(vibrating_table(r, gamma), ImpactSection(0))
    orb = find_periodic_orbit(pm, guess_t, [a * np.sin(OMEGA * guess_t)], [1.04 * u])
    assert OMEGA * orb.t == pytest.approx(phi, abs=1e-9)
    assert orb.v[0] == pytest.approx(u, rel=1e-10)
    assert orb.q[0] == pytest.approx(a * np.sin(phi), abs=1e-10)
    np.testing.assert_allclose(np.sort_complex(orb.multipliers), np.sort_complex(mu),
                               rtol=1e-7, atol=1e-8)
    assert orb.stable == bool(np.all(np.abs(mu) < 1))
    assert np.prod(orb.multipliers).real == pytest.approx(r * r, rel=1e-9)
    assert len(orb.impacts) == 1 and orb.trajectory.t[-1] - orb.trajectory.t[0] == \
        pytest.approx(m * 2 * np.pi / OMEGA, rel=1e-10)
    # eigenvectors: J e = μ e
    for k in range(2):
        e = orb.eigenvectors[:, k]
        np.testing.assert_allclose(orb.jacobian @ e, orb.multipliers[k] * e, atol=1e-9)


def test_fd_newton_finds_the_same_orbit():
    r, gamma = 0.5, 1.3
    phi, u, _ = closed_form(r, gamma, 1)
    pm = PoincareMap(vibrating_table(r, gamma), ImpactSection(0))
    orb = find_periodic_orbit(pm, phi / OMEGA + 0.01, [0.0], [u], method="fd")
    assert OMEGA * orb.t == pytest.approx(phi, abs=1e-8)


def test_no_orbit_raises_convergence_error_with_best_iterate():
    """Below Γ_m = π(1 − r)/(1 + r) there is no period-1 orbit."""
    r, gamma = 0.5, 1.0
    pm = PoincareMap(vibrating_table(r, gamma), ImpactSection(0))
    with pytest.raises(hybrid.ConvergenceError) as info:
        find_periodic_orbit(pm, 0.02, [0.0], [np.pi * G / OMEGA], maxiter=15)
    err = info.value
    assert isinstance(err, hybrid.HybridError) and not isinstance(err, ValueError)
    assert err.residual > 1e-10 and len(err.best) == 3


@pytest.mark.parametrize("kw, name", [({"tol": -1.0}, "`tol`"), ({"maxiter": 0}, "`maxiter`")])
def test_bad_arguments(kw, name):
    pm = PoincareMap(vibrating_table(0.5, 1.3), ImpactSection(0))
    with pytest.raises(ValueError, match=name):
        find_periodic_orbit(pm, 0.1, [0.0], [4.9], **kw)


# ------------------------------------------------------------------ near grazing
# The impact oscillator with its stop a distance ε = (X − d)/X inside the free response
# (systems.impact_oscillator; the closed form of docs/impact-oscillator.md is the reference).
# Near grazing a gap error δ moves the impact velocity by |f̈|δ/v⁻: the map's integration error
# grows like 1/v⁻, and find_periodic_orbit tightens the integration until it is within tol.

def _oscillator_map(eps, **options):
    from systems import impact_oscillator as io
    d = io.free_response().amplitude * (1.0 - eps)
    return PoincareMap(io.impact_oscillator(d), ImpactSection(0), **options), \
        io.period_one_orbit(d)


def _off(orb, ref):
    """(phase error / T, relative rebound-velocity error) of an orbit against the closed form."""
    T = ref.period
    dt = (orb.t - ref.t + T / 2) % T - T / 2
    return abs(dt) / T, abs(orb.v[0] - ref.v_plus) / abs(ref.v_plus)


@pytest.mark.parametrize("eps", [1e-6, 1e-8])
@pytest.mark.parametrize("tol", [1e-10, 1e-8])
def test_near_grazing_orbit_is_the_closed_form_or_raises(eps, tol):
    """At ε = 1e-6 and 1e-8 the orbit found matches the closed form to 1e-5 relative (phase
    over the period, rebound velocity over itself) or Newton raises: never a converged flag
    on a wrong orbit (before, 8e-4 off at 1e-8 with a converged flag)."""
    pm, ref = _oscillator_map(eps)
    try:
        orb = find_periodic_orbit(pm, ref.t + 1e-6, [ref.d], [1.001 * ref.v_plus], tol=tol)
    except hybrid.ConvergenceError as err:
        assert "tol" in str(err)
        return
    dt, dv = _off(orb, ref)
    assert dt <= 1e-5 and dv <= 1e-5


@pytest.mark.parametrize("eps, expected", [(1e-6, 1e-7), (1e-8, 1e-5)])
def test_near_grazing_orbit_converges_after_tightening_the_integration(eps, expected):
    """With a tolerance that double precision can meet (tol = 1e-8 in the chart's scales) the
    orbit is found, on a map re-integrated at tighter tolerances than the default rtol=1e-10
    (which, at ε = 1e-8, sees the impact as a graze), matching the closed form to 1e-7
    (ε = 1e-6, v₊ = 1.5e-4: tol in the chart's velocity scale 3.3e-4 allows 2e-8) and 1e-5
    (ε = 1e-8, v₊ = 1.5e-6)."""
    pm, ref = _oscillator_map(eps)
    orb = find_periodic_orbit(pm, ref.t + 1e-6, [ref.d], [1.001 * ref.v_plus], tol=1e-8)
    dt, dv = _off(orb, ref)
    assert orb.map.rtol < pm.rtol
    assert dt <= expected and dv <= expected


def test_near_grazing_multipliers_are_the_closed_form():
    """At ε = 1e-6 the converged orbit's multipliers (−41.27, −0.0113: the 1/v⁻ term of the
    saltation matrix) are the closed-form ones to 1e-6 of the spectral radius."""
    pm, ref = _oscillator_map(1e-6)
    orb = find_periodic_orbit(pm, ref.t, [ref.d], [ref.v_plus], tol=1e-8)
    np.testing.assert_allclose(orb.multipliers, ref.multipliers, rtol=0,
                               atol=1e-6 * abs(ref.multipliers[0]))


def test_far_from_grazing_the_map_is_not_tightened():
    """The table's period-1 orbit (impact velocity 4.9) is found on the map as given."""
    phi, u, _ = closed_form(0.5, 1.3, 1)
    pm = PoincareMap(vibrating_table(0.5, 1.3), ImpactSection(0))
    orb = find_periodic_orbit(pm, phi / OMEGA + 0.01, [0.0], [u])
    assert orb.map is pm


# ------------------------------------------------------------ trial points off the section
def test_search_from_complete_chattering_ends_in_convergence_error_with_its_best_point():
    """Issue 20 item 5(a). At r = 0.5, Γ = 1.2 the ball dropped from 0.3 above the table's
    top, at rest, chatters to rest on the table once a period (complete chattering): the last
    impact before t = 50 is one of a sequence whose rebound speeds, relative to the table,
    fall geometrically (1.3e-4 here). Newton's trial points from that recorded post-impact
    state step past ḟ₊ = 0 to states approaching the table, which cannot start the map
    (StartError); they are failed trials, and the search ends in a ConvergenceError whose
    `.best` is a post-impact state that starts the map (before: the bare ValueError "must be
    a post-impact state ... Start from a recorded post-impact state" about the trial point)."""
    r, gamma = 0.5, 1.2
    a = gamma * G / OMEGA**2
    system = vibrating_table(r, gamma)
    traj = hybrid.simulate(system, [a + 0.3], [0.0], (0.0, 50.0))
    last = [imp for imp in traj.impacts if imp.t < 50.0][-1]
    table = system.constraints[0]
    assert traj.contacts and 0.0 < table.normal_speed(last.t, last.q, last.v_plus) < 1e-3
    pm = PoincareMap(system, ImpactSection(0))
    # which ConvergenceError depends on round-off (numpy/scipy versions): "did not converge",
    # or "near grazing the fixed point cannot be computed"; both attach the best iterate
    with pytest.raises(hybrid.ConvergenceError, match="did not converge|near grazing") as info:
        find_periodic_orbit(pm, last.t, last.q, last.v_plus)
    best = info.value.best
    assert best is not None and info.value.residual > 1e-10
    assert table.normal_speed(best.t, best.q, best.v) > 0.0
    assert pm(*best).t >= 0.0  # a valid start of the same map


def test_a_trial_point_outside_the_section_halves_the_step():
    """The line search rejects a trial point that cannot start the map (StartError) as it
    rejects one that does not return, and halves the step; a plain ValueError (a bug, not a
    point off the domain) propagates."""
    from hybrid._orbits import _line_search

    def evaluate(z, error):
        if z[0] > 0.75:  # the full step lands beyond the domain
            raise error("a point of ImpactSection(0) on the surface must be a post-impact ...")
        return None, "lin", np.array([0.1 * z[0]])

    z, dz, scale = np.zeros(1), np.ones(1), np.ones(1)
    zt, lin, g, res = _line_search(lambda zz: evaluate(zz, hybrid.StartError), z, dz, 1.0, scale)
    assert zt[0] == 0.5 and res == pytest.approx(0.05)
    with pytest.raises(ValueError, match="must be a post-impact"):
        _line_search(lambda zz: evaluate(zz, ValueError), z, dz, 1.0, scale)
