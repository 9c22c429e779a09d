"""Continuation of the vibrating table's period-1 orbit and a grazing oscillator.

References: Γ_pd = √(Γ_m² + (2(1 + r²)/(1 + r)²)²) and the fold Γ_m = π(1 − r)/(1 + r), both
from the hand-derived trace 1 + r² − (1 + r)² Γ sin φ (multiplier −1: trace = −(1 + r²);
multiplier +1: sin φ = 0); grazing of a forced linear oscillator at F = d |k − ω² + icω|.
"""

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
    # README: "to 2e-11" (measured 2.03e-11; 3.0e-11 for r = 0.8)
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
    # README: "the fold with Γ₁ to 2e-10" (measured 1.26e-10)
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
    assert branch.bifurcations[0].parameter == pytest.approx(F_graz, abs=1e-6)
    assert "grazing" in branch.message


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
def test_a_users_error_in_make_map_reaches_the_user_chained():
    """Only the corrector's own failures are retried: a bug in `make_map` stops the run."""
    import hybrid

    bug = ValueError("user bug")

    def make(g):
        if g > 1.32:
            raise bug
        return PoincareMap(vibrating_table(0.5, g), ImpactSection(0))

    with pytest.raises(hybrid.ContinuationError, match=r"p=1\.32.*ValueError: user bug") as info:
        continue_orbit(make, (1.3, 1.4), table_orbit(0.5, 1.3))
    assert info.value.__cause__ is bug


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
