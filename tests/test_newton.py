"""Newton's restitution law in the metric of A (paper eq. 2.8 with g ≡ 0)."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from hybrid import Newton


def _spd(seed, n):
    rng = np.random.default_rng(seed)
    M = rng.normal(size=(n, n))
    return M @ M.T + n * np.eye(n)


@pytest.mark.parametrize("e", [0.0, 0.5, 1.0])
def test_normal_velocity_reverses_with_restitution(e):
    A, grad = _spd(0, 3), np.array([0.3, -1.0, 2.0])
    v = np.array([1.0, 2.0, -3.0])
    vp = Newton(e)(A, grad, v)
    assert grad @ vp == pytest.approx(-e * (grad @ v))
    # the A-tangential part is unchanged: (vp - v) is along N = A⁻¹∇f
    dv = vp - v
    N = np.linalg.solve(A, grad)
    assert np.linalg.norm(np.cross(dv, N)) < 1e-12 * np.linalg.norm(dv) * np.linalg.norm(N)


def test_particle_on_plane_is_mirror_reflection():
    """A ∝ I: the textbook rule v₊ = v − (1 + e)(v·n)n."""
    v = np.array([1.0, -2.0])
    np.testing.assert_allclose(Newton(0.5)(3.0 * np.eye(2), [0.0, 2.0], v), [1.0, 1.0])


def test_jump_does_not_depend_on_coordinates():
    """q = T q': A' = TᵀAT, ∇f' = Tᵀ∇f, v = T v' — the physical jump is the same."""
    A, grad, v = _spd(1, 3), np.array([1.0, 0.5, -0.2]), np.array([0.2, -1.0, 0.4])
    T = np.array([[1.0, 0.3, 0.0], [0.0, 2.0, -0.5], [0.4, 0.0, 1.0]])
    law = Newton(0.7)
    vp = law(A, grad, v)
    vp_prime = law(T.T @ A @ T, T.T @ grad, np.linalg.solve(T, v))
    np.testing.assert_allclose(T @ vp_prime, vp, rtol=1e-12, atol=1e-12)


@given(seed=st.integers(0, 10_000), e=st.floats(0.0, 1.0),
       v=arrays(float, 3, elements=st.floats(-5, 5)))
def test_kinetic_energy_never_increases(seed, e, v):
    A = _spd(seed, 3)
    grad = np.random.default_rng(seed + 1).normal(size=3)
    if grad @ v >= 0:
        v = -v
    vp = Newton(e)(A, grad, v)
    assert vp @ A @ vp <= v @ A @ v * (1 + 1e-12) + 1e-14


def test_jacobian_matches_finite_differences():
    A, grad, v = _spd(2, 3), np.array([1.0, 2.0, 0.5]), np.array([0.1, -1.0, 0.3])
    law = Newton(0.6)
    J = law.jacobian(A, grad, v)
    h = 1e-6
    J_fd = np.column_stack([(law(A, grad, v + h * e) - law(A, grad, v - h * e)) / (2 * h)
                            for e in np.eye(3)])
    np.testing.assert_allclose(J, J_fd, atol=1e-8)
    # the impact map of the normal speed: eigenvalue −e along N, 1 on the tangent plane
    assert sorted(np.linalg.eigvals(J).real) == pytest.approx([-0.6, 1.0, 1.0])


@pytest.mark.parametrize("e", [-0.1, 1.3, float("nan")])
def test_restitution_outside_unit_interval_is_rejected(e):
    with pytest.raises(ValueError, match=r"`e` must lie in \[0, 1\]"):
        Newton(e)


def test_bad_law_arguments_are_named():
    with pytest.raises(ValueError, match="`A` must be positive definite"):
        Newton(0.5)(-np.eye(2), [0.0, 1.0], [0.0, -1.0])
    with pytest.raises(ValueError, match=r"`v_rel` must have shape \(2,\)"):
        Newton(0.5)(np.eye(2), [0.0, 1.0], [0.0, -1.0, 1.0])
