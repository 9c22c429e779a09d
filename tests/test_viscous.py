"""ViscousFriction(κ, λ): Newton restitution κ along the normal, Δv_l = −λ v_l (A-metric).

References: the A-orthogonal split built here from the Cholesky factor (in u = Lᵀv the metric is
Euclidean and the normal is L⁻¹∇f), Newton's law (λ = 0), central differences, and the kinetic
energy identity T₊/T₋ = (κ² v_n² + (1 − λ)² |v_l|²)/|v|².
"""

import dataclasses

import numpy as np
import pytest

import hybrid
from hybrid import Newton, ViscousFriction
from systems.vibrating_bowl import law_parameters

RNG = np.random.default_rng(5)


def random_metric(n):
    X = RNG.normal(size=(n, n))
    return X @ X.T + n * np.eye(n)


def split_cholesky(A, grad, v):
    """(v_n, v_l) in Euclidean coordinates u = Lᵀ v, A = L Lᵀ: unit normal L⁻¹∇f/|L⁻¹∇f|."""
    L = np.linalg.cholesky(A)
    nu = np.linalg.solve(L, grad)
    nu /= np.linalg.norm(nu)
    u = L.T @ v
    un = (u @ nu) * nu
    return un, u - un, L


@pytest.mark.parametrize("n", [2, 3, 5])
@pytest.mark.parametrize("kappa, lam", [(0.5, 0.3), (1.0, 0.0), (0.0, 1.0), (0.8, 1.7)])
def test_normal_restitution_and_tangential_loss_in_the_metric(n, kappa, lam):
    law = ViscousFriction(kappa, lam)
    for _ in range(5):
        A = random_metric(n)
        grad = RNG.normal(size=n)
        v = RNG.normal(size=n)
        if grad @ v > 0:
            v = -v
        un, ul, L = split_cholesky(A, grad, v)
        up = L.T @ law(A, grad, v)
        np.testing.assert_allclose(up, -kappa * un + (1 - lam) * ul, atol=1e-12)
        assert grad @ law(A, grad, v) == pytest.approx(-kappa * (grad @ v), abs=1e-12)
        ratio = (up @ up) / (L.T @ v @ (L.T @ v))
        expected = (kappa**2 * un @ un + (1 - lam) ** 2 * ul @ ul) / (un @ un + ul @ ul)
        assert ratio == pytest.approx(expected, rel=1e-12)
        assert ratio <= 1 + 1e-12


def test_lambda_zero_is_newton():
    for n in (2, 4):
        A, grad = random_metric(n), RNG.normal(size=n)
        v = -np.sign(grad @ (w := RNG.normal(size=n))) * w
        np.testing.assert_allclose(ViscousFriction(0.7, 0.0)(A, grad, v), Newton(0.7)(A, grad, v),
                                   atol=1e-13)


def test_separating_velocity_is_unchanged():
    A, grad = random_metric(3), np.array([0.0, 0.0, 1.0])
    v = np.array([0.3, -0.2, 0.5])
    np.testing.assert_array_equal(ViscousFriction(0.5, 0.5)(A, grad, v), v)
    np.testing.assert_array_equal(ViscousFriction(0.5, 0.5).jacobian(A, grad, v), np.eye(3))


@pytest.mark.parametrize("n", [2, 3])
def test_jacobian_is_exact(n):
    law = ViscousFriction(0.6, 0.45)
    A, grad = random_metric(n), RNG.normal(size=n)
    w = RNG.normal(size=n)
    v = -np.sign(grad @ w) * w
    h = 1e-6
    J = np.empty((n, n))
    for j in range(n):
        d = np.zeros(n)
        d[j] = h
        J[:, j] = (law(A, grad, v + d) - law(A, grad, v - d)) / (2 * h)
    np.testing.assert_allclose(law.jacobian(A, grad, v), J, atol=1e-8)


@pytest.mark.parametrize("dim", [2, 3])
def test_linearization_is_lambda_kappa(dim):
    assert law_parameters(ViscousFriction(0.35, 1.2), dim) == pytest.approx((1.2, 0.35))


@pytest.mark.parametrize("kwargs, match", [
    ({"kappa": 1.5}, "`kappa`"), ({"kappa": -0.1}, "`kappa`"),
    ({"lam": -0.1}, "`lam`"), ({"lam": 2.5}, "`lam`"), ({"lam": "x"}, "`lam`"),
])
def test_bad_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ViscousFriction(**kwargs)


def test_frozen_and_exported():
    law = ViscousFriction(0.5, 0.2)
    assert isinstance(law, hybrid.ImpactLaw) and hybrid.ViscousFriction is ViscousFriction
    with pytest.raises(dataclasses.FrozenInstanceError):
        law.kappa = 0.1
