"""The particle on a vibrating rough surface of revolution (paper §4, eqs. 4.1–4.3).

Independent references used here (none computed by the code under test):

* (λ, κ) by finite differences of the rough law itself at tiny v_l, and hand-derived values for
  constant-tilt reliefs (every facet tilted by α): 1 + κ = (1 + e) cos²α, and λ = 2(1 + e) sin²α
  for a ridged profile, (1 + e) sin²α for an isotropic relief in 3-D ((a, l)² averages to 1/2).
* The vertical motion: the bouncing ball on the table with restitution κ, both through
  ``systems.bouncing_ball.period_m_orbit`` and through the impact map differentiated by hand:
  with U = πmg/ω, T = 2πm/ω, ṡ* = U(1 − κ)/(1 + κ), s̈* = −Γ g sin φ*, the map
  (t, v)₊ ↦ (t, v)₊ has J = [[1, (1 + κ)/g], [(1 + κ) s̈*, κ² + (1 + κ)² s̈*/g]]:
  det J = κ², tr J = 1 + κ² − (1 + κ)² Γ sin φ*.
* The transverse motion: the linear map built in this file (`transverse_map_fd`) from the
  geometry — free flight x ← x + T v_x, then the law Δv_l = −λ v_l, Δv_n = −(1 + κ) v_n about
  the exact local normal ∝ (−x/ρ, 1) of the paraboloid, relative to the surface moving at ṡ* —
  differentiated by central differences. Its flip tr = −(1 + det) is (4.3).
* A direct simulation of the perturbed motion (the engine only, no variational equations).
"""

import dataclasses
import math

import independent
import numpy as np
import pytest

import hybrid
from hybrid import RoughImpact, ViscousFriction, simulate
from hybrid.relief import ConstantSlope, Profile, Sawtooth, SlopeDistribution
from systems.bouncing_ball import period_m_orbit
from systems.vibrating_bowl import (
    AxialOrbit,
    MultiplierKind,
    Paraboloid,
    RoughBowl,
    SphericalCap,
    VibratingBowl,
    centered_gamma,
    critical_curvature,
    impact_parameters,
    law_parameters,
    stability_bound,
    transverse_matrix,
    vertical_matrix,
)

RELIEFS = {
    "sawtooth": lambda: Sawtooth(0.3),
    "constant": lambda: ConstantSlope(0.3),
    "beckmann": lambda: SlopeDistribution.beckmann(0.3),
    "ggx": lambda: SlopeDistribution.ggx(0.2),
    "sinusoid": lambda: Profile.sinusoid(0.4),
}


def fd_lambda_kappa(relief, e, dim, h=1e-5):
    """(λ, κ) from the law at v = (h, [0,] −1) and v = (0, [0,] −1): no moments, no jacobian."""
    law = RoughImpact(relief, e)
    A, grad = np.eye(dim), np.zeros(dim)
    grad[-1] = 1.0
    v0 = np.zeros(dim)
    v0[-1] = -1.0
    kappa = law(A, grad, v0)[-1]
    vp, vm = v0.copy(), v0.copy()
    vp[0], vm[0] = h, -h
    dvx = (law(A, grad, vp)[0] - h) - (law(A, grad, vm)[0] + h)
    return -dvx / (2 * h), kappa


def transverse_map_fd(lam, kappa, m, inv_rho, g=1.0, omega=1.0, h=1e-7):
    """The transverse return map of the axial orbit, built from the geometry, linearized by FD.

    State (x, v_x) just after an impact. Flight T = 2πm/ω: x ← x + T v_x, v_x unchanged, the
    particle arrives with v_z = −U (U = πmg/ω) on the surface moving up at ṡ* = U(1−κ)/(1+κ).
    Impact at x on z = x²/(2ρ): unit normal n ∝ (−x/ρ, 1); relative velocity u = (v_x, −U − ṡ*)
    split into (u·n) n + u_l; after: −κ(u·n) n + (1 − λ) u_l; absolute v_x₊ = u₊_x.
    """
    T, U = 2 * np.pi * m / omega, np.pi * m * g / omega
    sdot = U * (1 - kappa) / (1 + kappa)

    def step(s):
        x, vx = s
        x = x + T * vx
        n = np.array([-x * inv_rho, 1.0])
        n /= np.linalg.norm(n)
        u = np.array([vx, -U - sdot])
        un = u @ n
        up = -kappa * un * n + (1 - lam) * (u - un * n)
        return np.array([x, up[0]])

    M = np.empty((2, 2))
    for j in range(2):
        d = np.zeros(2)
        d[j] = h
        M[:, j] = (step(d) - step(-d)) / (2 * h)
    return M


def assert_same_spectrum(got, expected, atol):
    """Each expected multiplier is matched by a distinct computed one within atol·max(1, |μ|)."""
    got = list(np.asarray(got, dtype=complex))
    assert len(got) == len(expected)
    for mu in expected:
        k = int(np.argmin([abs(g - mu) for g in got]))
        assert abs(got[k] - mu) < atol * max(1.0, abs(mu)), (mu, got)
        got.pop(k)


def bowl_at(relief, e, dim, m, frac):
    """A rough bowl with 1/ρ = frac · B and Γ in the middle of the vertical stable band."""
    lam, kappa = impact_parameters(relief, e, dim)
    B = stability_bound(lam, kappa, m)
    return RoughBowl(1.0 / (frac * abs(B)), centered_gamma(kappa, m), relief, e, dim=dim), lam, \
        kappa


# ---------------------------------------------------------------------------------------------
# (4.1)–(4.2): the linearized law
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", list(RELIEFS))
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("e", [0.5, 0.9])
def test_impact_parameters_are_the_linearized_rough_law(name, dim, e):
    relief = RELIEFS[name]()
    lam, kappa = impact_parameters(relief, e, dim)
    lam_fd, kappa_fd = fd_lambda_kappa(relief, e, dim)
    assert kappa == pytest.approx(kappa_fd, rel=1e-10, abs=1e-12)
    assert lam == pytest.approx(lam_fd, rel=1e-6)



@pytest.mark.parametrize("name", list(RELIEFS))
@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("e", [0.5, 0.9])
def test_impact_parameters_match_the_moments_by_adaptive_quadrature(name, dim, e):
    """(4.1)–(4.2) from moments integrated independently of the relief's own quadrature."""
    relief = RELIEFS[name]()
    assert impact_parameters(relief, e, dim) == pytest.approx(
        independent.lambda_kappa(relief, e, dim), rel=1e-12)


@pytest.mark.parametrize("name", list(RELIEFS))
@pytest.mark.parametrize("dim", [2, 3])
def test_law_jacobian_at_normal_incidence_gives_lambda_kappa(name, dim):
    """The law's own Jacobian at v_l = 0 (what the saltation matrices use)."""
    relief = RELIEFS[name]()
    lam, kappa = independent.lambda_kappa(relief, 0.9, dim)
    assert law_parameters(RoughImpact(relief, 0.9), dim) == pytest.approx((lam, kappa),
                                                                          rel=1e-7)


@pytest.mark.parametrize("tan_alpha", [0.2, 0.5, 0.8])
@pytest.mark.parametrize("e", [0.6, 1.0])
def test_constant_tilt_closed_forms(tan_alpha, e):
    c2 = 1.0 / (1.0 + tan_alpha**2)
    s2 = 1.0 - c2
    # ridged sawtooth, 2-D and 3-D: λ = 2(1 + e) sin²α, 1 + κ = (1 + e) cos²α
    for dim in (2, 3):
        lam, kappa = impact_parameters(Sawtooth(tan_alpha), e, dim)
        assert lam == pytest.approx(2 * (1 + e) * s2, rel=1e-12)
        assert 1 + kappa == pytest.approx((1 + e) * c2, rel=1e-12)
    # isotropic constant tilt in 3-D: the azimuth average of (a, l)² is 1/2
    lam, kappa = impact_parameters(ConstantSlope(tan_alpha), e, 3)
    assert lam == pytest.approx((1 + e) * s2, rel=1e-10)
    assert 1 + kappa == pytest.approx((1 + e) * c2, rel=1e-10)


@pytest.mark.parametrize("relief", [ConstantSlope(0.9), ConstantSlope(0.97),
                                    SlopeDistribution.beckmann(0.6),
                                    SlopeDistribution.ggx(0.8)])
def test_isotropic_3d_relief_cannot_reach_the_no_stable_region(relief):
    """For an isotropic relief in 3-D, κ > 0 implies λ < 1 + κ (whatever e ≤ 1).

    λ = (1+e) S/C, 1 + κ = (1+e) C₃/C with S = ∫sin²α cos α, C₃ = ∫cos³α, C = S + C₃; κ > 0 ⟺
    (1+e) C₃ > S + C₃ ⟹ C₃ > S ⟺ λ < 1 + κ. The regime 1 + κ < λ needs a ridged relief or 2-D.
    """
    for e in np.linspace(0.0, 1.0, 11):
        lam, kappa = impact_parameters(relief, e, 3)
        if kappa > 0:
            assert lam < 1 + kappa


# ---------------------------------------------------------------------------------------------
# (4.3)
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("lam, kappa, m", [(0.3, 0.6, 1), (0.0, 0.5, 2), (1.2, 0.4, 1),
                                           (1.6, 0.2, 3)])
def test_stability_bound_is_the_flip_of_the_geometric_map(lam, kappa, m):
    B = stability_bound(lam, kappa, m)
    if lam > 1 + kappa:
        assert B < 0
    M = transverse_map_fd(lam, kappa, m, B)
    assert np.linalg.det(M) == pytest.approx(1 - lam, abs=1e-7)
    assert np.trace(M) == pytest.approx(-(2 - lam), abs=1e-6)  # multiplier −1
    assert np.min(np.abs(np.linalg.eigvals(M) + 1)) < 1e-5
    np.testing.assert_allclose(transverse_matrix(lam, kappa, m, B), M, rtol=1e-7, atol=1e-7)


def test_stability_bound_limits():
    assert stability_bound(0.0, 0.5, 1) == pytest.approx(1 / np.pi**2)  # smooth: (2·1.5)/(2π²·1.5)
    assert stability_bound(2.0, 0.5, 1) == 0.0
    assert stability_bound(1.5, 0.5, 1) == math.inf
    assert stability_bound(0.5, 0.5, 2) == pytest.approx(stability_bound(0.5, 0.5, 1) / 4)


# ---------------------------------------------------------------------------------------------
# the axial orbit: vertical and transverse multipliers
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name, dim, e, m", [("sawtooth", 2, 0.8, 1), ("constant", 3, 0.8, 2),
                                             ("beckmann", 3, 0.9, 1)])
def test_axial_orbit_is_the_bouncing_ball_with_restitution_kappa(name, dim, e, m):
    relief = RELIEFS[name]()
    lam, kappa = impact_parameters(relief, e, dim)
    gamma = centered_gamma(kappa, m) * 1.1
    bowl = RoughBowl(4.0, gamma, relief, e, dim=dim)
    t0, q0, v0 = bowl.axial_guess(m)
    q0, v0 = q0.copy(), v0.copy()
    v0[-1] *= 1.03  # Newton must do the work
    ax = bowl.axial_orbit(m, start=(t0 + 0.05, q0, v0))
    assert ax.orbit.iterations >= 2
    ref = period_m_orbit(kappa, gamma, m, omega=1.0, g=1.0)
    assert ax.orbit.t == pytest.approx(ref.phase, abs=1e-9)
    assert ax.orbit.v[-1] == pytest.approx(ref.v_plus, rel=1e-10)
    assert ax.orbit.q[-1] == pytest.approx(ref.height, abs=1e-10)
    np.testing.assert_allclose(ax.orbit.q[:-1], 0, atol=1e-14)
    np.testing.assert_allclose(ax.orbit.v[:-1], 0, atol=1e-14)
    # vertical block: hand-derived trace and determinant
    sin_phi = math.sin(ref.phase)
    mu = ax.vertical_multipliers
    assert np.prod(mu).real == pytest.approx(kappa**2, rel=1e-8)
    assert np.sum(mu).real == pytest.approx(1 + kappa**2 - (1 + kappa) ** 2 * gamma * sin_phi,
                                            abs=1e-8)
    np.testing.assert_allclose(ax.vertical_block, vertical_matrix(kappa, gamma, m), atol=1e-8)
    kinds = ax.kinds
    assert sum(k is MultiplierKind.VERTICAL for k in kinds) == 2
    assert sum(k is MultiplierKind.TRANSVERSE for k in kinds) == 2 * (dim - 1)
    assert ax.coupling < 1e-8


@pytest.mark.parametrize("name, dim, e, m, frac", [
    ("sawtooth", 2, 0.8, 1, 0.5),    # stable, complex pair |μ| = √(1 − λ)
    ("sawtooth", 2, 0.8, 2, 1.3),    # unstable (past the flip)
    ("constant", 3, 0.8, 1, 0.95),   # stable, just below the flip
    ("beckmann", 3, 0.9, 2, 2.0),    # unstable
    ("sinusoid", 2, 0.9, 1, 0.8),    # shaded C¹ profile
])
def test_transverse_multipliers_match_the_closed_form(name, dim, e, m, frac):
    """The strongest check: the full numerical monodromy against the geometric linear map."""
    relief = RELIEFS[name]()
    bowl, lam, kappa = bowl_at(relief, e, dim, m, frac)
    ax = bowl.axial_orbit(m)
    M = transverse_map_fd(lam, kappa, m, 1.0 / bowl.rho)
    np.testing.assert_allclose(ax.transverse_block, M, rtol=1e-6, atol=1e-7)
    assert_same_spectrum(ax.transverse_multipliers,
                         np.repeat(np.linalg.eigvals(M), dim - 1), atol=1e-6)
    assert ax.transverse_radius < 1 if frac < 1 else ax.transverse_radius > 1
    assert ax.vertical_radius < 1
    # it is a PeriodicOrbit: a point on the section, multipliers, stability
    assert isinstance(ax, hybrid.PeriodicOrbit)
    assert ax.stable == (frac < 1)
    assert ax.q.shape == ax.v.shape == (dim,) and ax.multipliers.shape == (2 * dim,)


@pytest.mark.parametrize("name, dim, e, m", [
    ("sawtooth", 2, 0.8, 1),
    ("sawtooth", 2, 0.5, 2),
    ("constant", 3, 0.8, 1),
    ("beckmann", 3, 0.9, 2),
    ("ggx", 3, 0.7, 1),
    ("sinusoid", 2, 0.9, 1),
    ("sawtooth", 3, 0.9, 2),   # ridged relief in 3-D
])
def test_critical_rho_from_the_monodromy_is_one_over_B(name, dim, e, m):
    relief = RELIEFS[name]()
    lam, kappa = impact_parameters(relief, e, dim)
    bowl = RoughBowl(1.0, centered_gamma(kappa, m), relief, e, dim=dim)
    inv_rho, _ = critical_curvature(bowl, m)
    assert inv_rho == pytest.approx(stability_bound(lam, kappa, m), rel=1e-6)


@pytest.mark.parametrize("dim", [2, 3])
def test_every_convex_surface_is_unstable_when_lambda_exceeds_1_plus_kappa(dim):
    relief, e, m = Sawtooth(0.8), 0.95, 1   # ridged: λ = 1.522 > 1 + κ = 1.189
    lam, kappa = impact_parameters(relief, e, dim)
    assert 0 < kappa and 1 + kappa < lam <= 2
    gamma = centered_gamma(kappa, m)
    ref = None
    for inv_rho in [1e-3, 1e-2, 0.1, 1.0, 10.0]:
        ax = RoughBowl(1 / inv_rho, gamma, relief, e, dim=dim).axial_orbit(m, start=ref)
        ref = ax
        assert ax.vertical_radius < 1
        assert ax.transverse_radius > 1
        assert_same_spectrum(ax.transverse_multipliers,
                             np.repeat(np.linalg.eigvals(transverse_map_fd(lam, kappa, m,
                                                                           inv_rho)), dim - 1),
                             atol=1e-6)
    with pytest.raises(ValueError, match="every surface is unstable"):
        critical_curvature(RoughBowl(1.0, gamma, relief, e, dim=dim), m)


def test_direct_simulation_follows_the_transverse_map():
    """Engine only: a small deviation from the axis evolves as M^k (no variational equations)."""
    relief, e, m, dim = ConstantSlope(0.3), 0.8, 1, 3
    lam, kappa = impact_parameters(relief, e, dim)
    for frac in (0.7, 1.2):
        bowl, _, _ = bowl_at(relief, e, dim, m, frac)
        t0, q0, v0 = bowl.axial_guess(m)
        d = 1e-6
        q0 = q0 + np.array([d, 0.0, 0.0])
        q0[-1] = bowl.amplitude * math.sin(bowl.omega * t0) + bowl.shape.height(d) + 1e-13
        v0 = v0 + np.array([0.0, d, 0.0])
        traj = simulate(bowl.system, q0, v0, (t0, t0 + 6 * m * bowl.period + 1.0),
                        flow=hybrid.ParabolicFlow(max_step=bowl.period / 16))
        M = transverse_map_fd(lam, kappa, m, 1.0 / bowl.rho)
        sx, sy = np.array([d, 0.0]), np.array([0.0, d])
        assert len(traj.impacts) == 6
        for imp in traj.impacts:
            sx, sy = M @ sx, M @ sy
            np.testing.assert_allclose([imp.q[0], imp.v_plus[0]], sx, rtol=2e-4,
                                       atol=2e-4 * np.max(np.abs(sx)))
            np.testing.assert_allclose([imp.q[1], imp.v_plus[1]], sy, rtol=2e-4,
                                       atol=2e-4 * np.max(np.abs(sy)))


def test_spherical_cap_has_the_same_boundary_as_the_paraboloid():
    """Only the apex curvature enters the linearization."""
    relief, e, m, dim = Sawtooth(0.3), 0.8, 1, 2
    lam, kappa = impact_parameters(relief, e, dim)
    bowl = RoughBowl(1.0, centered_gamma(kappa, m), relief, e, dim=dim, shape=SphericalCap)
    assert isinstance(bowl.shape, SphericalCap)
    inv_rho, _ = critical_curvature(bowl, m)
    assert inv_rho == pytest.approx(stability_bound(lam, kappa, m), rel=1e-6)


def test_surface_geometry():
    cap = SphericalCap(2.0)
    r = np.array([0.0, 0.5, 1.5])
    np.testing.assert_allclose(cap.height(r), 2.0 - np.sqrt(4.0 - r**2))
    np.testing.assert_allclose(cap.slope(r), r / np.sqrt(4.0 - r**2))
    assert cap.slope_over_r(0.0) == pytest.approx(0.5)
    par = Paraboloid(2.0)
    np.testing.assert_allclose(par.height(r), r**2 / 4)
    np.testing.assert_allclose(par.slope(r), r / 2)
    with pytest.raises(ValueError, match="r < rho"):
        cap.height(2.5)
    bowl = RoughBowl(2.0, 1.5, Sawtooth(0.3), 0.8, dim=3)
    c = bowl.system.constraints[0]
    t, q = 0.7, np.array([0.3, -0.4, 2.0])
    assert c.gap(t, q) == pytest.approx(2.0 - 1.5 * math.sin(0.7) - 0.25 / 4)
    np.testing.assert_allclose(c.gradient(t, q), [-0.15, 0.2, 1.0])
    np.testing.assert_allclose(c.surface_velocity(t, q), [0, 0, 1.5 * math.cos(0.7)])
    # vectorized calls agree with pointwise ones
    T = np.array([0.1, 0.7])
    Q = np.array([[0.3, -0.1], [-0.4, 0.2], [2.0, 1.0]])
    np.testing.assert_allclose(c.gap(T, Q), [c.gap(T[k], Q[:, k]) for k in range(2)])
    np.testing.assert_allclose(c.gradient(T, Q),
                               np.array([c.gradient(T[k], Q[:, k]) for k in range(2)]).T)
    np.testing.assert_allclose(c.velocity(T, Q),
                               np.array([c.velocity(T[k], Q[:, k]) for k in range(2)]).T)
    assert bowl.system.period == pytest.approx(2 * np.pi)


def test_viscous_bowl_boundary():
    """The viscous law of /6/ with the same (κ, λ): the same boundary (4.3)."""
    law = ViscousFriction(0.6, 0.7)
    bowl = VibratingBowl(1.0, centered_gamma(0.6, 1), law, dim=3)
    inv_rho, _ = critical_curvature(bowl, 1)
    assert inv_rho == pytest.approx(stability_bound(0.7, 0.6, 1), rel=1e-6)


# ---------------------------------------------------------------------------------------------
# errors
# ---------------------------------------------------------------------------------------------

@pytest.mark.parametrize("kwargs, match", [
    ({"rho": -1.0}, "`rho` must be positive"),
    ({"rho": math.inf}, "`rho` must be positive"),
    ({"gamma": -0.1}, "`gamma`"),
    ({"e": 1.5}, "`e`"),
    ({"dim": 4}, "`dim`"),
    ({"relief": 0.3}, "`relief`"),
    ({"shape": "sphere"}, "`shape`"),
    ({"g": 0.0}, "`g`"),
])
def test_bad_input(kwargs, match):
    args = {"rho": 2.0, "gamma": 1.5, "relief": Sawtooth(0.3), "e": 0.8}
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        RoughBowl(args.pop("rho"), args.pop("gamma"), args.pop("relief"), args.pop("e"), **args)


def test_dataclasses_replace_rebuilds_the_bowl():
    """replace() validates and rebuilds: the shape family follows the new ρ, the law (e)."""
    bowl = RoughBowl(2.0, 1.5, Sawtooth(0.3), 0.8, dim=2, shape=SphericalCap)
    wider = dataclasses.replace(bowl, rho=3.0)
    assert wider == RoughBowl(3.0, 1.5, Sawtooth(0.3), 0.8, dim=2, shape=SphericalCap)
    assert wider.shape == SphericalCap(3.0)
    assert wider.system.constraints[0].gap(0.0, np.array([1.0, 0.0])) == pytest.approx(
        -(3.0 - math.sqrt(8.0)), rel=1e-14)  # z − h(r) at r = 1 on the sphere of radius 3
    assert dataclasses.replace(bowl, e=0.5).law == RoughImpact(Sawtooth(0.3), 0.5)
    newton = VibratingBowl(2.0, 1.5, hybrid.Newton(0.5), dim=2)
    assert dataclasses.replace(newton, rho=3.0).shape == Paraboloid(3.0)
    with pytest.raises(ValueError, match="`rho` must be positive"):
        dataclasses.replace(bowl, rho=-1.0)


def test_a_shape_instance_takes_the_bowls_rho():
    bowl = RoughBowl(2.0, 1.5, Sawtooth(0.3), 0.8, dim=2, shape=SphericalCap(3.0))
    assert bowl.shape == SphericalCap(2.0)


def test_no_axial_orbit_errors():
    bowl = RoughBowl(2.0, 0.5, Sawtooth(0.3), 0.8, dim=2)   # Γ < Γ_1 = π(1 − κ)/(1 + κ)
    with pytest.raises(ValueError, match="`gamma`.*must exceed"):
        bowl.axial_orbit(1)
    flat = RoughBowl(2.0, 3.0, Sawtooth(1.0), 0.5, dim=2)   # κ = 1.5/2 − 1 < 0
    with pytest.raises(ValueError, match="κ = .* ≤ 0"):
        flat.axial_orbit(1)
    with pytest.raises(ValueError, match="`m`"):
        bowl.axial_orbit(0)
    with pytest.raises(ValueError, match="`lam`"):
        stability_bound(2.5, 0.5, 1)
    with pytest.raises(ValueError, match="`kappa`"):
        stability_bound(0.5, 0.0, 1)


def test_axial_orbit_wrapper_and_frozen():
    bowl = RoughBowl(2.0, 1.5, Sawtooth(0.3), 0.8, dim=2)
    ax = bowl.axial_orbit(1)
    assert isinstance(ax, AxialOrbit) and isinstance(ax.orbit, hybrid.PeriodicOrbit)
    assert [ax.orbit.chart.labels[i] for i in ax.vertical_indices] == ["t mod T", "v[1]"]
    assert [ax.orbit.chart.labels[i] for i in ax.transverse_indices] == ["q[0]", "v[0]"]
    with pytest.raises(AttributeError):
        bowl.rho = 3.0
    assert bowl.with_rho(3.0).rho == 3.0 and bowl.with_rho(3.0).relief == bowl.relief


def test_stability_bound_names_non_numeric_arguments():
    with pytest.raises(ValueError, match=r"`lam` must be a real number in \[0, 2\]; got 'a'"):
        stability_bound("a", 0.5, 1)
