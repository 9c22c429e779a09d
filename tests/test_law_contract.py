"""The contract every impact law honours, run for each law (a new law gets it for free).

For a law v₊ = law(A, ∇f, v₋) (velocities relative to the surface):

* shapes: (n,) in, (n,) out, finite; a receding velocity (ḟ ≥ 0) is unchanged;
* coordinate invariance: with q = P q′ the same physical jump comes out for A′ = PᵀAP,
  ∇f′ = Pᵀ∇f, v′ = P⁻¹v, i.e. P v′₊ = v₊;
* energy: the relative kinetic energy ½ vᵀAv never increases (e ≤ 1);
* separation: ḟ₊ ≥ 0 where the law promises it (not for (2.8), whose κ may be < 0);
* the Jacobian ``law.jacobian`` against central differences of the law, away from regime
  boundaries; ``law.post_velocity(ContactFrame.from_metric(A, ∇f), v)`` equals ``law(A, ∇f, v)``;
* contact geometry: the laws that work in the metric of A ignore a given ``tangent``; the
  laws that use it (CoulombImpact, RoughImpact) see it through the frame (``law.resolve`` on a
  frame with the tangent equals ``law(A, ∇f, v, tangent=T)``). Cases with ``tangent=True`` run
  every check above with random tangent rows T (k = 1 in 2-D, k = 2 in 3-D; T′ = T P under
  q = P q′).

Add a law to LAWS to run it through all of them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from hybrid import ContactFrame, CoulombImpact, KelvinVoigt, Newton, RoughImpact, ViscousFriction
from hybrid.relief import ConstantSlope, Profile, Sawtooth, SlopeDistribution


@dataclass(frozen=True)
class Case:
    """A law, whether it promises ḟ₊ ≥ 0, the tolerance of its Jacobian check, the
    dimensions it runs in and the largest tan β it is checked at."""

    law: object
    separates: bool
    jacobian_rtol: float
    dims: tuple = (2, 3)
    max_tan_beta: float = math.inf
    uses_tangent: bool = False
    tangent: bool = False


LAWS = {
    "newton-0.7": Case(Newton(0.7), True, 1e-10),
    "newton-elastic": Case(Newton(1.0), True, 1e-10),
    "viscous": Case(ViscousFriction(0.6, 1.3), True, 1e-10),
    "rough-sawtooth": Case(RoughImpact(Sawtooth(0.5), 0.8), False, 1e-10, uses_tangent=True),
    "rough-constant-slope": Case(RoughImpact(ConstantSlope(0.4), 0.6), False, 1e-10,
                                 uses_tangent=True),
    "rough-beckmann": Case(RoughImpact(SlopeDistribution.beckmann(0.4), 0.7), False, 1e-10,
                           uses_tangent=True),
    "rough-ggx": Case(RoughImpact(SlopeDistribution.ggx(0.3), 1.0), False, 1e-10,
                      uses_tangent=True),
    "rough-sinusoid": Case(RoughImpact(Profile.sinusoid(0.6), 0.5), False, 1e-9,
                           uses_tangent=True),
    # the relief on the physical surface (a random contact point: tangent rows T)
    "rough-sawtooth-surface": Case(RoughImpact(Sawtooth(0.5), 0.8), False, 1e-10,
                                   uses_tangent=True, tangent=True),
    "rough-constant-slope-surface": Case(RoughImpact(ConstantSlope(0.4), 0.6), False, 1e-10,
                                         uses_tangent=True, tangent=True),
    "rough-beckmann-surface": Case(RoughImpact(SlopeDistribution.beckmann(0.4), 0.7), False,
                                   1e-10, uses_tangent=True, tangent=True),
    "rough-sinusoid-surface": Case(RoughImpact(Profile.sinusoid(0.6), 0.5), False, 1e-9,
                                   uses_tangent=True, tangent=True),
    "kelvin-voigt-smooth": Case(KelvinVoigt(0.2, 50.0), True, 3e-9),
    # at tan β = 2 the particle skims from crest to crest: RuntimeError (trapped) after 50
    "kelvin-voigt-sinusoid": Case(KelvinVoigt(0.2, math.inf, Profile.sinusoid(0.3)), True, 1e-9,
                                  dims=(2,), max_tan_beta=1.0),
    # without `tangent` the Coulomb laws act in the A-orthogonal complement of N (W = |N|² I):
    # at tan β = 0.6 the slip continues (μ(1 + e) = 0.51) or stops (0.8, 0.75) in mid-impact
    "coulomb-poisson-slip": Case(CoulombImpact(0.3, 0.7), True, 1e-9, uses_tangent=True),
    "coulomb-newton-stick": Case(CoulombImpact(0.5, 0.6, "newton"), True, 1e-9,
                                 uses_tangent=True),
    "coulomb-stronge-stick": Case(CoulombImpact(0.5, 0.5, "stronge"), True, 1e-9,
                                  uses_tangent=True),
}

CASES = [pytest.param(name, dim, id=f"{name}-{dim}d")
         for name, case in LAWS.items() for dim in case.dims]

_NEWTON_RECEDING = pytest.mark.xfail(strict=True, reason=(
    "Newton reflects a receding velocity (ḟ ≥ 0) instead of leaving it unchanged, unlike the "
    "other laws; the engine never calls it so, but the contract is not uniform"))
RECEDING_CASES = [pytest.param(*c.values, id=c.id,
                               marks=[_NEWTON_RECEDING] if c.values[0].startswith("newton")
                               else []) for c in CASES]


def _beta_cases(tan_betas, separating_only=False):
    return [pytest.param(*c.values, tb, id=f"{c.id}-tanb{tb}") for c in CASES for tb in tan_betas
            if tb <= LAWS[c.values[0]].max_tan_beta
            and (LAWS[c.values[0]].separates or not separating_only)]


def _contact(dim, seed, tan_beta=0.6, tangent=False):
    """A random SPD A, ∇f, tangent rows T (None unless `tangent`) and an approaching v at
    angle of attack β (tan β = `tan_beta`, away from the regime boundaries of the reliefs
    above): in the metric of A without T; for the contact point's velocity u = [∇f; T] v
    (tan β = |u_t| / |u_n|) with T."""
    rng = np.random.default_rng(seed)
    X = rng.standard_normal((dim, dim))
    A = X @ X.T + 0.5 * np.eye(dim)
    grad = rng.standard_normal(dim)
    if tangent:
        T = rng.standard_normal((dim - 1, dim))
        G = np.vstack([grad, T])
        d = rng.standard_normal(dim - 1)
        u = 2.0 * np.concatenate([[-1.0], tan_beta * d / np.linalg.norm(d)])
        return A, grad, np.linalg.solve(G, u), T
    frame = ContactFrame.from_metric(A, grad)
    n = frame.n
    t = rng.standard_normal(dim)
    t -= frame.dot(t, n) * n  # A-orthogonal to n
    t /= math.sqrt(frame.dot(t, t))
    v = 2.0 * (-n + tan_beta * t)
    return A, grad, v, None


def _energy(A, v):
    return 0.5 * float(v @ A @ v)


def _case_contact(name, dim, seed, tan_beta=0.6):
    return _contact(dim, seed, tan_beta, LAWS[name].tangent)


@pytest.mark.parametrize("name, dim", CASES)
def test_output_is_a_finite_velocity_of_the_same_shape(name, dim):
    A, grad, v, T = _case_contact(name, dim, 1)
    out = LAWS[name].law(A, grad, v, tangent=T)
    assert out.shape == (dim,) and np.all(np.isfinite(out))


@pytest.mark.parametrize("name, dim", CASES)
def test_template_on_a_prebuilt_frame_equals_the_call(name, dim):
    A, grad, v, T = _case_contact(name, dim, 2)
    law = LAWS[name].law
    np.testing.assert_array_equal(law.post_velocity(ContactFrame.from_metric(A, grad, T), v),
                                  law(A, grad, v, tangent=T))


@pytest.mark.parametrize("name, dim", RECEDING_CASES)
def test_receding_velocity_is_unchanged(name, dim):
    A, grad, v, T = _case_contact(name, dim, 3)
    np.testing.assert_array_equal(LAWS[name].law(A, grad, -v, tangent=T), -v)


@pytest.mark.parametrize("name, dim", CASES)
def test_same_physical_jump_in_linearly_changed_coordinates(name, dim):
    A, grad, v, T = _case_contact(name, dim, 4)
    P = np.random.default_rng(40).standard_normal((dim, dim)) + 2.0 * np.eye(dim)
    law = LAWS[name].law
    v_plus = law(A, grad, v, tangent=T)
    v_plus_prime = law(P.T @ A @ P, P.T @ grad, np.linalg.solve(P, v),
                       tangent=None if T is None else T @ P)
    np.testing.assert_allclose(P @ v_plus_prime, v_plus, rtol=1e-9,
                               atol=1e-9 * np.abs(v).max())


@pytest.mark.parametrize("name, dim, tan_beta", _beta_cases([0.0, 0.3, 2.0, 8.0]))
def test_kinetic_energy_never_increases(name, dim, tan_beta):
    A, grad, v, T = _case_contact(name, dim, 5, tan_beta)
    assert _energy(A, LAWS[name].law(A, grad, v, tangent=T)) <= _energy(A, v) * (1 + 1e-12)


@pytest.mark.parametrize("name, dim, tan_beta", _beta_cases([0.0, 0.3, 2.0], True))
def test_normal_speed_after_impact_is_separating(name, dim, tan_beta):
    A, grad, v, T = _case_contact(name, dim, 6, tan_beta)
    assert grad @ LAWS[name].law(A, grad, v, tangent=T) >= 0.0


@pytest.mark.parametrize("name, dim", CASES)
def test_jacobian_matches_central_differences(name, dim):
    """Fourth-order central differences of the law itself, step 1e-4 |v| (error ~1e-12;
    measured: exact laws ≤ 6e-12 relative, Kelvin–Voigt ≤ 3e-10: its contact is integrated
    to rtol 1e-10)."""
    A, grad, v, T = _case_contact(name, dim, 7)
    law = LAWS[name].law

    def f(x):
        return law(A, grad, x, tangent=T)

    J = law.jacobian(A, grad, v, tangent=T)
    h = 1e-4 * np.linalg.norm(v)
    E = np.eye(dim)
    Jfd = np.column_stack([(-f(v + 2 * h * E[j]) + 8 * f(v + h * E[j])
                            - 8 * f(v - h * E[j]) + f(v - 2 * h * E[j]))
                           / (12 * h) for j in range(dim)])
    assert J.shape == (dim, dim)
    np.testing.assert_allclose(J, Jfd, rtol=0, atol=LAWS[name].jacobian_rtol * np.abs(Jfd).max())


def _tangent_row(A, grad, seed):
    """A random tangent row (not parallel to ∇f in the metric of A⁻¹)."""
    return np.random.default_rng(seed).standard_normal(grad.shape[0]) + 0.5 * grad[::-1]


@pytest.mark.parametrize("name, dim", [c for c in CASES if not LAWS[c.values[0]].uses_tangent])
def test_metric_laws_ignore_a_given_tangent(name, dim):
    A, grad, v, _ = _contact(dim, 8)
    law = LAWS[name].law
    T = _tangent_row(A, grad, 80)
    np.testing.assert_array_equal(law(A, grad, v, tangent=T), law(A, grad, v))
    np.testing.assert_array_equal(law.jacobian(A, grad, v, tangent=T), law.jacobian(A, grad, v))


@pytest.mark.parametrize("name, dim", [c for c in CASES if LAWS[c.values[0]].uses_tangent
                                       and not LAWS[c.values[0]].tangent])
def test_tangent_reaches_the_law_through_the_frame(name, dim):
    A, grad, v, _ = _contact(dim, 9)
    law = LAWS[name].law
    T = _tangent_row(A, grad, 90)
    frame = ContactFrame.from_metric(A, grad, T)
    np.testing.assert_array_equal(law.resolve(frame, v).v_plus, law(A, grad, v, tangent=T))
