"""Continuation of the vibrating table's period-1 orbit and a grazing oscillator.

References: Γ_pd = √(Γ_m² + (2(1 + r²)/(1 + r)²)²) and the fold Γ_m = π(1 − r)/(1 + r), both
from the hand-derived trace 1 + r² − (1 + r)² Γ sin φ (multiplier −1: trace = −(1 + r²);
multiplier +1: sin φ = 0); grazing of a forced linear oscillator at F = d |k − ω² + icω|.
"""

import re

import numpy as np
import pytest

from hybrid import (
    BifurcationKind,
    Constraint,
    ContinuationError,
    ImpactSection,
    MechanicalSystem,
    Newton,
    PoincareMap,
    StroboscopicSection,
    continue_orbit,
    find_periodic_orbit,
    switch_period_doubling,
)
from systems.bouncing_ball import vibrating_table

G, OMEGA = 9.81, 2 * np.pi


def table_orbit(r, gamma):
    phi = np.arccos(np.pi * (1 - r) / ((1 + r) * gamma))
    a = gamma * G / OMEGA**2
    pm = PoincareMap(vibrating_table(r, gamma), ImpactSection(0))
    return find_periodic_orbit(pm, phi / OMEGA, [a * np.sin(phi)], [np.pi * G / OMEGA])


@pytest.fixture(scope="module")
def pd_branch():
    r = 0.5
    orb = table_orbit(r, 1.3)
    branch = continue_orbit(lambda g: PoincareMap(vibrating_table(r, g), ImpactSection(0)),
                            (1.3, 1.7), orb, switch_branches=True)
    return r, branch


def test_period_doubling_threshold_matches_closed_form(pd_branch):
    r, branch = pd_branch
    gm = np.pi * (1 - r) / (1 + r)
    gpd = np.hypot(gm, 2 * (1 + r * r) / (1 + r) ** 2)
    pds = [b for b in branch.bifurcations if b.kind is BifurcationKind.PERIOD_DOUBLING]
    assert len(pds) == 1
    # docs/guide/maps-and-orbits.md: "to 2e-11" (measured 2.03e-11; 3.0e-11 for r = 0.8)
    assert pds[0].parameter == pytest.approx(gpd, abs=5e-11)
    assert np.min(np.abs(pds[0].orbit.multipliers + 1)) < 1e-10  # measured 1.0e-12
    # stability flips there: stable before, unstable after
    P = branch.parameters
    assert np.all(branch.stable[P < gpd - 1e-6]) and not np.any(branch.stable[P > gpd + 1e-6])
    # along the branch the phase follows cos φ = Γ_m / Γ
    np.testing.assert_allclose(OMEGA * branch.points[:, 0], np.arccos(gm / P), atol=1e-8)


def test_branch_switching_gives_the_doubled_orbit(pd_branch):
    r, branch = pd_branch
    gpd = branch.bifurcations[0].parameter
    assert len(branch.children) == 1
    child = branch.children[0]
    assert child.iterates == 2
    # supercritical: the doubled orbits exist beyond Γ_pd, with two distinct impact phases
    assert np.all(child.parameters > gpd - 1e-9)
    far = child.orbits[-1]
    pm1 = PoincareMap(vibrating_table(r, child.parameters[-1]), ImpactSection(0))
    first = pm1(far.t, far.q, far.v)
    assert abs(first.t - far.t) > 1e-3  # not a period-1 orbit
    second = pm1(*first)
    assert second.t == pytest.approx(far.t, abs=1e-9)
    # near the bifurcation P² has multipliers (−1)² = 1 and r⁴ / 1
    mu0 = child.multipliers[0]
    assert np.sort(np.abs(mu0)) == pytest.approx([r**4, 1.0], abs=1e-2)
    np.testing.assert_allclose(np.prod(child.multipliers, axis=1).real, r**4, rtol=1e-7)


def test_fold_at_the_existence_threshold():
    r = 0.5
    orb = table_orbit(r, 1.2)
    branch = continue_orbit(lambda g: PoincareMap(vibrating_table(r, g), ImpactSection(0)),
                            (1.2, 1.0), orb, detect=[BifurcationKind.FOLD])
    folds = [b for b in branch.bifurcations if b.kind is BifurcationKind.FOLD]
    assert len(folds) == 1
    # docs/guide/maps-and-orbits.md: "the fold with Γ₁ to 2e-10" (measured 1.26e-10)
    assert folds[0].parameter == pytest.approx(np.pi * (1 - r) / (1 + r), abs=2e-10)
    # beyond the fold the branch returns along the sin φ < 0 orbits, which are unstable
    assert branch.points[-1, 0] < 0 and not branch.stable[-1]


def forced_oscillator(F, k=1.0, c=0.1, w=1.2, d=1.5):
    """ẍ + cẋ + kx = F cos ωt with a wall x ≤ d (never touched while |X| < d)."""
    wall = Constraint(lambda t, q: d - q[0], lambda t, q: np.array([-1.0]), law=Newton(0.8),
                      name="wall")
    sysm = MechanicalSystem(np.eye(1), lambda t, q, v: np.array(
        [F * np.cos(w * t) - k * q[0] - c * v[0]]), [wall], period=2 * np.pi / w)
    return PoincareMap(sysm, StroboscopicSection(2 * np.pi / w))


def test_grazing_of_a_forced_oscillator():
    k, c, w, d = 1.0, 0.1, 1.2, 1.5
    D = abs(k - w * w + 1j * c * w)
    F_graz = d * D
    F0 = 0.8 * F_graz
    X = F0 / (k - w * w + 1j * c * w)  # steady state x = Re(X e^{iωt})
    orb = find_periodic_orbit(forced_oscillator(F0), 0.0, [X.real], [-w * X.imag])
    branch = continue_orbit(forced_oscillator, (F0, 1.2 * F_graz), orb,
                            detect=[BifurcationKind.GRAZING])
    assert [b.kind for b in branch.bifurcations] == [BifurcationKind.GRAZING]
    # located by the quadratic in the flight's gap minimum (measured 4e-11; before, by
    # bisection to a relative gap of 1e-6, this asserted 1e-6)
    assert branch.bifurcations[0].parameter == pytest.approx(F_graz, abs=1e-9)
    assert "grazing" in branch.message and "the flight touches 'wall'" in branch.message


def test_bad_arguments():
    orb = table_orbit(0.5, 1.3)
    mk = lambda g: PoincareMap(vibrating_table(0.5, g), ImpactSection(0))  # noqa: E731
    with pytest.raises(ValueError, match="`parameter_range`"):
        continue_orbit(mk, (1.3, 1.3), orb)
    with pytest.raises(ValueError, match="`tol`"):
        continue_orbit(mk, (1.3, 1.4), orb, tol=0)
    with pytest.raises(ValueError, match="`detect`"):
        continue_orbit(mk, (1.3, 1.4), orb, detect=["saddle"])


def test_bad_continuation_arguments_are_named():
    import hybrid
    from systems.bouncing_ball import period_m_orbit, vibrating_table

    def make(G):
        return hybrid.PoincareMap(vibrating_table(0.5, G), hybrid.ImpactSection(0))

    o = period_m_orbit(0.5, 1.3)
    orb = hybrid.find_periodic_orbit(make(1.3), o.t, [o.height], [o.v_plus])
    with pytest.raises(ValueError, match=r"`method` must be 'variational' or 'fd' .*; got 'foo'"):
        hybrid.continue_orbit(make, (1.3, 1.4), orb, method="foo")
    with pytest.raises(ValueError, match=r"`make_map` must be callable"):
        hybrid.continue_orbit(3, (1.3, 1.4), orb)
    with pytest.raises(ValueError, match=r"`direction` must be \+1, -1 or None; got 5"):
        hybrid.continue_orbit(make, (1.3, 1.4), orb, direction=5)
    with pytest.raises(ValueError, match=r"`fd_parameter_step` must be positive"):
        hybrid.continue_orbit(make, (1.3, 1.4), orb, fd_parameter_step=0.0)
    with pytest.raises(ValueError, match=r"unknown simulate option\(s\) \['foo'\]"):
        hybrid.PoincareMap(vibrating_table(0.5, 1.3), hybrid.ImpactSection(0), foo=1)
    with pytest.raises(ValueError, match=r"`system` must be a hybrid.MechanicalSystem"):
        hybrid.PoincareMap("x", hybrid.ImpactSection(0))
    branch = hybrid.continue_orbit(make, (1.3, 1.35), orb, detect=["period_doubling"])
    assert branch.bifurcations == []


@pytest.mark.parametrize("theta", [0.3, 1.2, 2.9])
def test_neimark_sacker_test_function_changes_sign_when_a_complex_pair_crosses_the_circle(theta):
    """ψ_NS = Π_{i<j}(μᵢμⱼ − 1): zero when |μ| = 1 for a complex pair (μ μ̄ = |μ|²), of one
    sign inside and the other outside; a third real multiplier does not change that."""
    from hybrid._continuation import _psi_ns

    def psi(r):
        return _psi_ns(np.array([r * np.exp(1j * theta), r * np.exp(-1j * theta), 0.3]))

    assert psi(0.99) * psi(1.01) < 0
    assert abs(psi(1.0)) < 1e-14
    # a period doubling (real μ through −1) or a fold does not trip it
    for m in (-0.99, -1.01, 0.99, 1.01):
        assert _psi_ns(np.array([m, 0.5])) < 0


# ------------------------------------------------------------- Neimark–Sacker and neutral saddles
def _antidamped_table(r, gamma):
    """The table with a linear force −c v in flight: det J = r² e^(−c T) at a period-1 orbit
    (Liouville over one period T = 1, the impact contributes r²), so det J = 1 at c = 2 ln r."""
    table = vibrating_table(r, gamma).constraints

    def make(c):
        system = MechanicalSystem(np.eye(1), lambda t, q, v: np.array([-G - c * v[0]]), table,
                                  period=1.0)
        return PoincareMap(system, ImpactSection(0))
    return make


def _table_orbit_at_phase(make, r, gamma, sign):
    """The period-1 orbit at c = 0 with impact phase ±arccos(Γ₁/Γ) (+: stable, −: saddle)."""
    phi = sign * np.arccos(np.pi * (1 - r) / ((1 + r) * gamma))
    a = gamma * G / OMEGA**2
    return find_periodic_orbit(make(0.0), (phi / OMEGA) % 1.0, [a * np.sin(phi)],
                               [np.pi * G / OMEGA])


def test_neimark_sacker_of_the_antidamped_table_at_det_one():
    """Complex multipliers (stable branch) reach |μ| = 1 when det J = r² e^(−c) = 1."""
    r, gamma = 0.9, 0.5
    make = _antidamped_table(r, gamma)
    orb = _table_orbit_at_phase(make, r, gamma, +1)
    branch = continue_orbit(make, (0.0, -0.4), orb)
    kinds = [b.kind for b in branch.bifurcations]
    assert kinds == [BifurcationKind.NEIMARK_SACKER]
    assert branch.bifurcations[0].parameter == pytest.approx(2 * np.log(r), abs=1e-8)


def test_neutral_saddle_is_not_a_neimark_sacker_point():
    """On the saddle branch the multipliers stay real (μ₁ > 1 > μ₂); μ₁μ₂ − 1 = det J − 1
    changes sign at c = 2 ln r all the same, and must not be reported."""
    r, gamma = 0.9, 0.5
    make = _antidamped_table(r, gamma)
    orb = _table_orbit_at_phase(make, r, gamma, -1)
    branch = continue_orbit(make, (0.0, -0.4), orb)
    det = np.prod(branch.multipliers, axis=1).real
    assert det[0] < 1.0 < det[-1]
    assert np.all(np.abs(branch.multipliers.imag) == 0.0)
    assert branch.bifurcations == []


# ------------------------------------------------------------- branch switching, failures
def _table_maps(r):
    return lambda g: PoincareMap(vibrating_table(r, g), ImpactSection(0))


@pytest.fixture(scope="module")
def doubled(pd_branch):
    r, branch = pd_branch
    pd = branch.bifurcations[0]
    return r, pd, switch_period_doubling(_table_maps(r), pd, (1.3, 1.7), max_points=4)


def test_switching_at_a_period_doubling_starts_orbits_of_the_doubled_map(doubled):
    """The first orbit of the switched branch is a fixed point of P² (checked with two map
    evaluations) that is not a fixed point of P, beyond Γ_pd (supercritical)."""
    r, pd, child = doubled
    assert child.iterates == 2
    orb, p = child.orbits[0], child.parameters[0]
    pm = _table_maps(r)(p)
    first = pm(orb.t, orb.q, orb.v)
    assert abs(first.t - orb.t) > 1e-4
    assert pm(*first).t == pytest.approx(orb.t, abs=1e-10)
    assert p > pd.parameter


def test_doubled_map_contracts_volume_by_r_to_the_fourth(doubled):
    """Two impacts per period: det DP² = r⁴ at each of its fixed points (Liouville, r² each)."""
    r, _, child = doubled
    np.testing.assert_allclose(np.prod(child.multipliers, axis=1).real, r**4, rtol=1e-8)


def test_switching_needs_a_period_doubling():
    r = 0.5
    fold = continue_orbit(_table_maps(r), (1.2, 1.0), table_orbit(r, 1.2),
                          detect=[BifurcationKind.FOLD]).bifurcations[0]
    with pytest.raises(ValueError, match="`bifurcation` must be a period doubling; got "
                                         "BifurcationKind.FOLD"):
        switch_period_doubling(_table_maps(r), fold, (1.0, 1.2))


def test_no_step_at_all_is_a_continuation_error():
    """Away from p = 1.3 the map gets max_time = 0.5 < the return time 1: every corrector
    fails, and min_step = half the first step stops the halving at once."""
    r = 0.5

    def make(g):
        return PoincareMap(vibrating_table(r, g), ImpactSection(0),
                           max_time=1.5 if abs(g - 1.3) < 1e-5 else 0.5)
    with pytest.raises(ContinuationError, match=r"no continuation step succeeded from "
                                                r"p=1\.3: the step fell below min_step"):
        continue_orbit(make, (1.3, 1.7), table_orbit(r, 1.3), step=0.01, min_step=0.005)


def test_a_users_error_in_make_map_reaches_the_user_chained_with_the_branch_so_far():
    """Only the corrector's own failures are retried: a bug in `make_map` stops the run. The
    error names the parameter where it surfaced (in the range, past Γ = 1.32) and keeps the
    period-1 orbits computed before it as `.branch` (before: only `.failures`; the test matched
    "p=1.32", the parameter of the old default steps of 1 % of the range)."""
    import hybrid

    bug = ValueError("user bug")

    def make(g):
        if g > 1.32:
            raise bug
        return PoincareMap(vibrating_table(0.5, g), ImpactSection(0))

    with pytest.raises(hybrid.ContinuationError, match=r"stopped at p=1\.3\d*: ValueError: "
                                                       r"user bug \(the branch so far, ") as info:
        continue_orbit(make, (1.3, 1.4), table_orbit(0.5, 1.3))
    assert info.value.__cause__ is bug
    named = float(re.search(r"stopped at p=([0-9.]+)", str(info.value)).group(1))
    assert 1.32 < named <= 1.4
    branch = info.value.branch
    assert isinstance(branch, hybrid.Branch) and len(branch) >= 2
    assert branch.parameters[0] == 1.3 and branch.parameters.max() <= 1.32
    assert "ValueError: user bug" in branch.message
    # the points kept are the table's period-1 orbits: cos φ = Γ_m / Γ
    gm = np.pi * (1 - 0.5) / (1 + 0.5)
    np.testing.assert_allclose(OMEGA * branch.points[:, 0], np.arccos(gm / branch.parameters),
                               atol=1e-8)


def test_a_model_defined_only_on_the_range_is_never_called_outside_it():
    """A table whose model refuses Γ > 1.4 (as a restitution refuses r > 1), continued to
    Γ = 1.4: every call of `make_map` lies in [1.3, 1.4] (one-sided differences in p at the
    end, a corrector leaving the range lands on its end), and the last point is exactly at 1.4
    (before: the branch left the range, and make_map(p > 1.4) raised a ContinuationError)."""
    calls = []

    def make(g):
        calls.append(g)
        if not 1.3 <= g <= 1.4:
            raise ValueError(f"Γ = {g!r} outside the model's range")
        return PoincareMap(vibrating_table(0.5, g), ImpactSection(0))

    branch = continue_orbit(make, (1.3, 1.4), table_orbit(0.5, 1.3))
    assert min(calls) >= 1.3 and max(calls) <= 1.4
    assert branch.parameters[-1] == 1.4 and branch.message.startswith("reached the end")
    orb = branch.orbits[-1]
    gm = np.pi * (1 - 0.5) / (1 + 0.5)
    assert OMEGA * orb.t == pytest.approx(np.arccos(gm / 1.4), abs=1e-9)


def test_no_return_beyond_a_parameter_is_recorded_on_the_branch():
    """Beyond Γ = 1.32 the map gives up before the first return (max_time): each failed trial
    point is a NoReturnError on `branch.failures`, and the branch ends before 1.32 (trial
    points just below it fail through the central difference in p, step 1e-6·p)."""
    import hybrid

    def make(g):
        short = {"max_time": 1e-3} if g > 1.32 else {}
        return PoincareMap(vibrating_table(0.5, g), ImpactSection(0), **short)

    branch = continue_orbit(make, (1.3, 1.4), table_orbit(0.5, 1.3), max_points=50)
    assert "min_step" in branch.message
    assert branch.parameters.max() <= 1.32
    assert branch.failures
    assert all(isinstance(err, hybrid.NoReturnError) for _, err in branch.failures)
    assert all(p > 1.32 - 2e-6 for p, _ in branch.failures)


# ------------------------------------------------------------------ up to grazing
# The impact oscillator x'' + 2ζx' + x = cos ωt with a stop at x = d, continued in d from
# ε = (X − d)/X = 1e-3 towards the grazing d = X (systems.impact_oscillator; the closed form
# of docs/impact-oscillator.md is the reference). Near grazing the orbit's impact velocity is
# linear in ε and its leading multiplier ∝ 1/ε: the period doubling sits at ε = 1.5291e-5.

def _oscillator_branch(end, **options):
    """The period-1 branch from ε = 1e-3 to d = X·`end` (continue_orbit with `options`)."""
    from systems import impact_oscillator as io
    X = io.free_response().amplitude
    d0 = X * (1 - 1e-3)
    ref = io.period_one_orbit(d0)

    def make(d):
        return PoincareMap(io.impact_oscillator(d), ImpactSection(0))

    orb = find_periodic_orbit(make(d0), ref.t, [d0], [ref.v_plus])
    return continue_orbit(make, (d0, X * end), orb, **options), X, io


@pytest.fixture(scope="module")
def grazing_branch():
    return _oscillator_branch(1 + 1e-4, step=0.02, max_step=0.2, locate_tol=1e-11)


@pytest.mark.slow
def test_impacting_branch_ends_at_grazing_at_the_free_amplitude(grazing_branch):
    """The branch reports GRAZING (the impact velocity vanishing) at d = X, the amplitude of
    the free response, to 1e-8 relative (before: "the step fell below min_step" well before
    grazing, no GRAZING)."""
    branch, X, _ = grazing_branch
    last = branch.bifurcations[-1]
    assert last.kind is BifurcationKind.GRAZING and "grazing" in branch.message
    assert abs(last.parameter - X) / X < 1e-8


@pytest.mark.slow
def test_period_doubling_near_grazing_at_the_closed_form_distance(grazing_branch):
    """The period doubling is located at the closed-form ε_pd = 1.5291e-5 (where the
    monodromy Φ(T)S has the multiplier −1) to 1e-5 relative in ε."""
    branch, X, io = grazing_branch
    pds = [b for b in branch.bifurcations if b.kind is BifurcationKind.PERIOD_DOUBLING]
    assert len(pds) == 1
    eps = (X - pds[0].parameter) / X
    assert abs(eps - io.period_doubling_distance()) / io.period_doubling_distance() < 1e-5


@pytest.mark.slow
def test_branch_points_are_the_closed_form_orbits(grazing_branch):
    """Every point of the branch, down to ε ≈ 5e-7 (where the grazing is located; before, the
    points went on to ε ≈ 1e-8), is the closed-form orbit at its d to 1e-9 in the chart's
    scales (phase over T, v₊ over its scale), and its multipliers the closed form's to 1e-5 of
    the spectral radius for ε ≥ 1e-7, to 1e-2 below (the saltation's 1/v⁻ takes v⁻ from the
    run, which carries the map's error)."""
    branch, X, io = grazing_branch
    w = branch.chart.scales()
    for p, z, mu in zip(branch.parameters, branch.points, branch.multipliers):
        ref = io.period_one_orbit(p)
        assert abs(z[0] - ref.t) / w[0] <= 1e-9 and abs(z[1] - ref.v_plus) / w[1] <= 1e-9
        err = np.max(np.abs(np.sort_complex(mu) - np.sort_complex(ref.multipliers)))
        bound = 1e-5 if (X - p) / X >= 1e-7 else 1e-2
        assert err <= bound * abs(ref.multipliers[0])


# ------------------------------------------------------------------ up to grazing, by default
# The same family with every setting of continue_orbit at its default, to ε = −1e-3. Before:
# first steps of 1 % of the range (2e-5 in scaled arclength, 3e-8 in ε as the tangent lies along
# v₊), and GRAZING reported at d = X(1 + 4.1e-4) after 3 points, where two linear
# extrapolations of v⁻(d) in the square-root regime (v⁻ ∝ √ε) agreed to locate_tol; no period
# doubling.

@pytest.fixture(scope="module")
def default_grazing_branch():
    return _oscillator_branch(1 + 1e-3)


@pytest.mark.slow
def test_default_continuation_ends_at_grazing_at_the_free_amplitude(default_grazing_branch):
    """GRAZING (the impact velocity vanishing) at d = X to 1e-8 relative, bracketed by the last
    impacting orbit before X and a trial beyond X where the orbit does not continue."""
    branch, X, _ = default_grazing_branch
    kinds = [b.kind for b in branch.bifurcations]
    assert kinds == [BifurcationKind.PERIOD_DOUBLING, BifurcationKind.GRAZING]
    graze = branch.bifurcations[-1]
    assert abs(graze.parameter - X) / X < 1e-8  # measured 2e-14
    assert branch.message.startswith(f"stopped at a grazing at p={graze.parameter:.12g}: the "
                                     "normal velocity of the impact on 'stop' vanishes")
    assert graze.bracket[0] == branch.parameters[-1] < X < graze.bracket[1]
    assert np.all(branch.parameters < X)


@pytest.mark.slow
def test_default_continuation_locates_the_period_doubling_near_grazing(default_grazing_branch):
    """The period doubling at the closed-form ε_pd = 1.5291e-5 to 1e-3 of its distance from
    grazing (measured 2e-8), bracketed by a sign change of det(J + I) between the branch
    points around it and located to the default locate_tol = 1e-9 of the parameter's scale."""
    branch, X, io = default_grazing_branch
    pd = branch.bifurcations[0]
    eps = (X - pd.parameter) / X
    assert abs(eps - io.period_doubling_distance()) <= 1e-3 * io.period_doubling_distance()
    psi = np.real(np.prod(branch.multipliers + 1.0, axis=1))
    assert psi[pd.index] * psi[pd.index + 1] < 0
    lo, hi = sorted(pd.bracket)
    assert lo <= pd.parameter <= hi and hi - lo <= 1e-9 * X * (1 + 1e-3)
    assert np.min(np.abs(pd.orbit.multipliers + 1)) < 1e-6


@pytest.mark.slow
def test_default_continuation_follows_the_closed_form_orbits(default_grazing_branch):
    """Every point down to the last (ε ≈ 4e-7) is the closed-form orbit at its d to 1e-9 in the
    chart's scales; the orbits' times lie in [0, T) and the phases are continuous."""
    branch, X, io = default_grazing_branch
    w = branch.chart.scales()
    T = 2 * np.pi / 2.0
    for p, z, orb in zip(branch.parameters, branch.points, branch.orbits):
        ref = io.period_one_orbit(p)
        assert abs(z[0] - ref.t) / w[0] <= 1e-9 and abs(z[1] - ref.v_plus) / w[1] <= 1e-9
        assert 0.0 <= orb.t < T
    assert (X - branch.parameters[-1]) / X < 1e-6
    assert 10 <= len(branch) <= 40


def test_period_doubling_is_bracketed_by_a_sign_change(pd_branch):
    """The table's period doubling lies between branch points where det(J + I) changes sign,
    and its bracket in Γ is within locate_tol (1e-9 × 1.7 by default)."""
    _, branch = pd_branch
    pd = branch.bifurcations[0]
    psi = np.real(np.prod(branch.multipliers + 1.0, axis=1))
    assert psi[pd.index] * psi[pd.index + 1] < 0
    lo, hi = sorted(pd.bracket)
    assert branch.parameters[pd.index] < lo <= pd.parameter <= hi < branch.parameters[pd.index + 1]
    assert hi - lo <= 1.7e-9


def test_a_branch_turned_back_by_the_fold_ends_exactly_on_the_start_of_the_range():
    """From Γ = 1.2 towards 1.0 the branch folds at Γ₁ = 1.047 and comes back along the unstable
    orbits; it ends exactly on Γ = 1.2 (before: beyond it, where a step left the range)."""
    r = 0.5
    branch = continue_orbit(_table_maps(r), (1.2, 1.0), table_orbit(r, 1.2),
                            detect=[BifurcationKind.FOLD])
    assert branch.parameters[-1] == 1.2 and not branch.stable[-1]
    assert np.all((branch.parameters >= 1.0) & (branch.parameters <= 1.2))
    assert "reached the end of the parameter range, p=1.2." == branch.message
