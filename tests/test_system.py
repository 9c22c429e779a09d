"""MechanicalSystem and Constraint: validation at every evaluation, vectorized sampling."""

import numpy as np
import pytest

from hybrid import Constraint, MechanicalSystem
from systems import bouncing_ball as bb
from systems import pendulum


def test_callable_mass_is_validated_at_every_evaluation():
    system = MechanicalSystem(lambda t, q: np.diag([1.0, q[1]]), lambda t, q, v: np.zeros(2), [])
    np.testing.assert_allclose(system.acceleration(0.0, np.array([0.0, 2.0]),
                                                   np.zeros(2)), [0.0, 0.0])
    with pytest.raises(ValueError, match=r"`mass` must be positive definite; got smallest "
                                         r"eigenvalue -1 at t=0.5, q=\[ 0., -1.\]"):
        system.acceleration(0.5, np.array([0.0, -1.0]), np.zeros(2))


def test_acceleration_solves_the_mass_matrix():
    """Double pendulum: A q̈ = F with the Cartesian energy's A (independent)."""
    system = pendulum.pendulum_wall(1.0)
    q, v = np.array([0.3, -0.2]), np.array([0.5, 1.0])
    a = system.acceleration(0.0, q, v)
    np.testing.assert_allclose(system.mass_matrix(0.0, q) @ a, system.force(0.0, q, v),
                               rtol=1e-13)
    # energy conservation along the flow: dE/dt = vᵀ(A a + ½ Ȧ v) + ∂V/∂q·v = 0
    h = 1e-6
    E = [pendulum.energy(q + s * h * v + 0.5 * (s * h) ** 2 * a, v + s * h * a)
         for s in (-1, 1)]
    assert abs(E[1] - E[0]) / (2 * h) < 1e-6


def test_vectorized_and_scalar_sampling_agree():
    table = bb.vibrating_table(0.5, 2.0).constraints[0]
    scalar = Constraint(lambda t, q: table.gap(t, q), lambda t, q: table.gradient(t, q),
                        lambda t, q: table.velocity(t, q))
    t = np.linspace(0.0, 1.0, 9)
    Q = np.linspace(0.0, 0.5, 9)[:, None]
    V = np.linspace(-1.0, 1.0, 9)[:, None]
    f1, d1 = table.sample(t, Q, V)
    f2, d2 = scalar.sample(t, Q, V)
    np.testing.assert_allclose(f1, f2, rtol=1e-15)
    np.testing.assert_allclose(d1, d2, rtol=1e-15)


def test_normal_speed_is_relative_to_the_moving_surface():
    """ḟ = ∂f/∂t + ∇f·q̇ with ∂f/∂t = −∇f·w, checked against a finite difference in time."""
    table = bb.vibrating_table(0.5, 2.0).constraints[0]
    t, q, v = 0.3, np.array([0.7]), np.array([-1.2])
    h = 1e-6
    fd = (table.gap(t + h, q + h * v) - table.gap(t - h, q - h * v)) / (2 * h)
    assert table.normal_speed(t, q, v) == pytest.approx(fd, rel=1e-8)


@pytest.mark.parametrize("make, match", [
    (lambda: Constraint(1.0, lambda t, q: q), r"`gap` must be callable as gap\(t, q\)"),
    (lambda: Constraint(lambda t, q: q[0], lambda t, q: q, law="newton"),
     r"`law` must be an ImpactLaw"),
    (lambda: MechanicalSystem(np.eye(2), 3.0, []), r"`force` must be callable"),
    (lambda: MechanicalSystem(np.eye(2), lambda t, q, v: q, [3]),
     r"`constraints\[0\]` must be a hybrid.Constraint"),
    (lambda: MechanicalSystem(np.eye(2), lambda t, q, v: q, [], period=-1.0),
     r"`period` must be positive; got -1.0"),
])
def test_bad_model_definitions_are_named(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_wrong_gradient_shape_is_named():
    c = Constraint(lambda t, q: q[0], lambda t, q: np.ones(3), name="wall")
    with pytest.raises(ValueError, match=r"`gradient` of constraint 'wall' must return shape "
                                         r"\(2,\); got shape \(3,\)"):
        c.normal_speed(0.0, np.zeros(2), np.zeros(2))


def test_pendulum_helpers_name_bad_shapes():
    with pytest.raises(ValueError, match=r"`q` must have shape \(\.\.\., 2\)"):
        pendulum.tip_position([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match=r"`lengths` must be two positive numbers"):
        pendulum.tip_position([1.0, 2.0], lengths=(1.0,))
    with pytest.raises(ValueError, match=r"`v` must have shape"):
        pendulum.energy([1.0, 2.0], [1.0])
