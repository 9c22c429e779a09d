"""MechanicalSystem and Constraint: validation of every evaluation (the mass matrix in full at
the start, at impacts and where its factorization fails), vectorized sampling, the consistency
of `gradient` and `velocity` with `gap` checked at the start."""

import functools
import math

import numpy as np
import pytest

import hybrid
from hybrid import Constraint, MechanicalSystem
from systems import bouncing_ball as bb
from systems import pendulum
from systems import vibrating_bowl as vb


def test_callable_mass_losing_positive_definiteness_is_named_where_it_does():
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
    (lambda: MechanicalSystem(np.eye(2), lambda t, q, v: q, [], field_jacobian=np.eye(4)),
     r"`field_jacobian` must be None or callable as field_jacobian\(t, y\); got ndarray"),
])
def test_bad_model_definitions_are_named(make, match):
    with pytest.raises(ValueError, match=match):
        make()


@pytest.mark.parametrize("jac, match", [
    (lambda t, y: np.eye(3), r"`field_jacobian` must return shape \(4, 4\); got shape \(3, 3\)"),
    (lambda t, y: np.full((4, 4), np.nan), r"`field_jacobian` returned a non-finite value"),
])
def test_bad_field_jacobian_is_named(jac, match):
    system = MechanicalSystem(np.eye(2), lambda t, q, v: -q, [], field_jacobian=jac)
    with pytest.raises(ValueError, match=match):
        system.field_jacobian_value(0.0, np.zeros(4))


@pytest.mark.parametrize("factor", [1.0, 2.0], ids=["exact", "deliberately-wrong"])
def test_field_jacobian_replaces_the_differences_of_the_field(factor):
    """q̈ = −k q: the stroboscopic Jacobian is the flow of ÿ = −factor·k y, the linear system
    that `field_jacobian` states (a deliberately wrong one shows that the hook is used)."""
    k, T = 3.0, 0.7
    D = np.array([[0.0, 1.0], [-factor * k, 0.0]])
    wall = Constraint(lambda t, q: 5.0 - q[0], lambda t, q: -np.ones(1))
    system = MechanicalSystem(np.eye(1), lambda t, q, v: -k * q, [wall],
                              field_jacobian=lambda t, y: D)
    J = hybrid.PoincareMap(system, hybrid.StroboscopicSection(T)).jacobian(0.0, [0.1], [0.0])
    w = np.sqrt(factor * k)
    exact = np.array([[np.cos(w * T), np.sin(w * T) / w], [-w * np.sin(w * T), np.cos(w * T)]])
    np.testing.assert_allclose(J, exact, atol=1e-8)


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


# --------------------------------------------------------------------------- consistency checks
G = 9.81


def _ball(constraint, period=None, dim=1):
    force = np.zeros(dim)
    force[-1] = -G
    return MechanicalSystem(np.eye(dim), lambda t, q, v: force, [constraint], period=period)


def test_wrong_sign_gradient_is_rejected_at_the_start():
    """∇f = −1 for f = y: the ball would fall through the floor unseen (issue 9 item 5)."""
    floor = Constraint(lambda t, q: q[0], lambda t, q: -np.ones(1), name="floor")
    with pytest.raises(ValueError, match=r"`gradient` of constraint 0 \('floor'\) disagrees "
                                         r"with the finite differences of `gap` at t=0, "
                                         r"q=\[1\.\]: gradient = \[-1\.\], differences = \[1\.\]"):
        hybrid.simulate(_ball(floor), [1.0], [0.0], (0.0, 3.0))


def test_gradient_with_one_wrong_component_is_rejected():
    """A tilted floor f = y − x/2 whose gradient forgets the x term."""
    floor = Constraint(lambda t, q: q[1] - 0.5 * q[0], lambda t, q: np.array([0.0, 1.0]))
    with pytest.raises(ValueError, match=r"`gradient` of constraint 0 disagrees .*"
                                         r"differences = \[-0\.5,  1\. \]"):
        _ball(floor, dim=2).validate_state(0.0, [0.3, 2.0], [0.0, 0.0])


@pytest.mark.parametrize("t0", [0.25, 0.75], ids=["top", "bottom"])
def test_table_without_velocity_started_at_rest_is_rejected(t0):
    """s = a sin 2πt has ṡ = 0 at t0 = 1/4, 3/4: ∂f/∂t is also checked a quarter period on."""
    table = Constraint(lambda t, q: q[0] - 0.2 * np.sin(2 * np.pi * t), lambda t, q: np.ones(1),
                       name="table")
    with pytest.raises(ValueError, match=r"constraint 0 \('table'\): ∂f/∂t = .* \(by finite "
                                         r"differences\) but −∇f·velocity = 0 at t=.*needs "
                                         r"`velocity\(t, q\)`"):
        hybrid.simulate(_ball(table, period=1.0), [0.5], [0.0], (t0, t0 + 1.0))


def test_second_harmonic_without_velocity_started_at_rest_is_rejected():
    """s = a sin 4πt is at rest at t = 1/8 and at 3/8 = t + T/4: the point t + T/8 catches it."""
    table = Constraint(lambda t, q: q[0] - 0.2 * np.sin(4 * np.pi * t), lambda t, q: np.ones(1))
    with pytest.raises(ValueError, match=r"∂f/∂t = .* but −∇f·velocity = 0 at t=0\.25"):
        _ball(table, period=1.0).validate_state(0.125, [0.5], [0.0])


def _far_floor():
    """A floor at height 1e6, the ball 1 above it (round-off of f = y − 1e6 is ~1e-10)."""
    return _ball(Constraint(lambda t, q: q[0] - 1e6, lambda t, q: np.ones(1))), [1e6 + 1.0]


def _curved_wall():
    """The circle |q| ≤ 1 seen from inside, f = 1 − |q|, near its edge."""
    wall = Constraint(lambda t, q: 1.0 - np.hypot(q[0], q[1]),
                      lambda t, q: -np.asarray(q) / np.hypot(q[0], q[1]))
    return _ball(wall, dim=2), [0.6, 0.79]


def _table_at_rest():
    return bb.vibrating_table(0.5, 2.0), [0.5]  # started at t = 1/4 below


@pytest.mark.parametrize("make, t0", [
    (lambda: (bb.fixed_floor(0.5), [1.0]), 0.0),
    (_table_at_rest, 0.25),
    (lambda: (pendulum.pendulum_wall(0.8), [0.2, -0.1]), 0.0),
    (lambda: (vb.VibratingBowl(2.0, 1.5, hybrid.Newton(0.5), dim=3).system,
              [0.05, -0.02, 0.4]), 0.1),
    (_far_floor, 0.0),
    (_curved_wall, 0.0),
], ids=["floor", "table-at-rest", "pendulum-wall", "bowl-3d", "far-floor", "curved-wall"])
def test_consistent_constraints_are_accepted(make, t0):
    system, q0 = make()
    q, v = system.validate_state(t0, q0, np.zeros(len(q0)))
    np.testing.assert_array_equal(q, q0)


# ------------------------------------------------------------ complex outputs (issue 20 item 6)
_G = 9.81


def _drop(force=lambda t, q, v: np.array([-_G]), mass=None, **callables):
    """A ball 1 above the floor f = q ≥ 0; any of its callables replaced by `callables`."""
    floor = Constraint(callables.get("gap", lambda t, q: q[0]),
                       callables.get("gradient", lambda t, q: np.ones(1)),
                       velocity=callables.get("velocity"), name="floor",
                       law=hybrid.Newton(0.5))
    return MechanicalSystem(np.eye(1) if mass is None else mass, force, [floor])


@pytest.mark.parametrize("make, match", [
    (lambda: _drop(force=lambda t, q, v: np.array([-_G + 1e-3j])),
     r"`force` returned complex values at t=0 \(e.g. .*-9.81\+0.001j.*\); it must return real "
     r"floats: take the real part \(numpy.real\)"),
    (lambda: _drop(gap=lambda t, q: q[0] + 0j),
     r"`gap` of constraint 'floor' returned complex values at t=0 .*real floats"),
    (lambda: _drop(gradient=lambda t, q: np.ones(1) * (1 + 1e-9j)),
     r"`gradient` of constraint 'floor' returned complex values at t=0 .*real floats"),
    (lambda: _drop(velocity=lambda t, q: np.zeros(1, dtype=complex)),
     r"`velocity` of constraint 'floor' returned complex values at t=0 .*real floats"),
    (lambda: _drop(mass=lambda t, q: np.eye(1) + 0.5j),
     r"`mass` returned complex values at t=0 .*real floats"),
], ids=["force", "gap", "gradient", "velocity", "mass"])
def test_complex_outputs_are_refused_not_truncated(make, match):
    """numpy drops the imaginary part when it casts to float (a ComplexWarning at most): the
    run used to complete on the real parts."""
    with pytest.raises(ValueError, match=match):
        hybrid.simulate(make(), [1.0], [0.0], (0.0, 1.0))


def test_complex_force_in_mid_run_stops_the_run_with_the_message():
    """Complex from t = 0.1 on: the fast path of the field checks the dtype, not only the
    shape and finiteness."""
    system = _drop(force=lambda t, q, v: np.array([-_G + (1e-12j if t > 0.1 else 0.0)]))
    with pytest.raises(hybrid.SimulationError, match=r"`force` returned complex values at "
                                                     r"t=0\.1.*real floats"):
        hybrid.simulate(system, [1.0], [0.0], (0.0, 1.0))


def test_constant_complex_mass_is_refused():
    with pytest.raises(ValueError, match=r"`mass` must be real; got complex values \(e.g. "
                                         r".*2j.*\): take the real part"):
        MechanicalSystem(np.array([[1.0, 2j], [-2j, 5.0]]), lambda t, q, v: q)


def test_integer_force_is_still_converted():
    """The dtype check of the fast path only routes other dtypes through the full check."""
    system = _drop(force=lambda t, q, v: np.array([-10]))
    traj = hybrid.simulate(system, [1.0], [0.0], (0.0, 1.0), max_impacts=1)
    assert abs(traj.impacts[0].t - np.sqrt(2 / 10)) <= 1e-9


# ------------------------------------------------------------ signatures (issue 20 item 6)
@pytest.mark.parametrize("make, match", [
    (lambda: _drop(force=lambda t, q: np.array([-_G])),
     r"`force` must have the signature force\(t, q, v\); got a callable taking 2 arguments "
     r"\(t, q\)\.$"),
    (lambda: _drop(gap=lambda q: q[0]),
     r"`gap` must have the signature gap\(t, q\); got a callable taking 1 argument \(q\)\.$"),
    (lambda: _drop(gradient=lambda t, q, v: np.ones(1)),
     r"`gradient` must have the signature gradient\(t, q\); got a callable taking 3 "
     r"arguments \(t, q, v\)\.$"),
    (lambda: _drop(velocity=lambda t: np.zeros(1)),
     r"`velocity` must have the signature velocity\(t, q\); got a callable taking 1 argument "
     r"\(t\)\.$"),
    (lambda: _drop(mass=lambda q: np.eye(1)),
     r"`mass` must have the signature mass\(t, q\); got a callable taking 1 argument \(q\)\.$"),
    (lambda: MechanicalSystem(np.eye(1), lambda t, q, v: q, field_jacobian=lambda y: y),
     r"`field_jacobian` must have the signature field_jacobian\(t, y\); got a callable taking "
     r"1 argument \(y\)\.$"),
    (lambda: Constraint(lambda t, q: q[0], lambda t, q: q, gamma=lambda t, q: 0.0),
     r"`gamma` must have the signature gamma\(t, q, v\); got a callable taking 2 arguments"),
    (lambda: Constraint(lambda t, q: q[0], lambda t, q: q, tangent=lambda t, q, v, w: q),
     r"`tangent` must have the signature tangent\(t, q\); got a callable taking 4 arguments"),
    (lambda: _drop(gap=lambda t, q, scale=1.0, *, unit: q[0]),
     r"`gap` must have the signature gap\(t, q\); got a callable taking 2 to 3 arguments "
     r"\(t, q, scale=1.0, \*, unit\)"),
    (lambda: hybrid.Event(lambda t, q: q[0]),
     r"`function` must have the signature function\(t, q, v\); got a callable taking 2"),
], ids=["force", "gap", "gradient", "velocity", "mass", "field-jacobian", "gamma", "tangent",
        "keyword-only", "event"])
def test_callable_with_the_wrong_signature_is_named_up_front(make, match):
    """Checked when the model is built (a raw "<lambda>() takes 2 positional arguments but 3
    were given" from inside the engine before)."""
    with pytest.raises(ValueError, match=match):
        make()


@pytest.mark.parametrize("fn", [
    lambda t, q, v, extra=0.0: np.array([-_G]),
    lambda *args: np.array([-_G]),
    functools.partial(lambda g, t, q, v: np.array([-g]), _G),
], ids=["default", "varargs", "partial"])
def test_callables_that_can_take_the_arguments_are_accepted(fn):
    traj = hybrid.simulate(_drop(force=fn), [1.0], [0.0], (0.0, 1.0), max_impacts=1)
    assert abs(traj.impacts[0].t - np.sqrt(2 / _G)) <= 1e-9


class _Opaque:
    """A callable whose signature cannot be inspected (as some builtins and extension
    functions): its `__signature__` is not a Signature."""

    __signature__ = "opaque"

    def __call__(self, t, q):  # called as force(t, q, v): a TypeError at the first call
        return np.array([-_G])


def test_wrong_signature_that_cannot_be_inspected_is_named_at_the_first_call():
    system = _drop(force=_Opaque())
    with pytest.raises(ValueError, match=r"`force` must have the signature force\(t, q, v\); "
                                         r"calling it so at t=0 raised TypeError: .*takes 3 "
                                         r"positional arguments but 4 were given") as info:
        hybrid.simulate(system, [1.0], [0.0], (0.0, 1.0))
    assert isinstance(info.value.__cause__, TypeError)


def test_type_error_inside_an_inspected_callable_is_not_a_signature_error():
    """A bug inside the user's gap stays the user's TypeError (its signature was checked)."""
    system = _drop(gap=lambda t, q: float(q[0]) + "1")
    with pytest.raises(TypeError, match="unsupported operand"):
        hybrid.simulate(system, [1.0], [0.0], (0.0, 1.0))


# ------------------------------------------------------------ vectorized (issue 20 item 6)
def _scalar_only_floor():
    """The floor f = sin q ≥ 0 near q = 1 written with math.sin: scalars only."""
    return Constraint(lambda t, q: math.sin(q[0]), lambda t, q: np.cos(q), vectorized=True,
                      name="floor")


_NOT_VECTORIZED = (r"`gap` of constraint 'floor' is not vectorized: calling it on arrays raised "
                   r"TypeError: only .* can be converted to Python scalars\. It must accept "
                   r"arrays \(t of shape \(m,\), q of shape \(n, m\)\) and return an array of "
                   r"shape \(m,\), as vectorized=True says: use numpy's functions \(numpy.sin, "
                   r"not math.sin\), or pass vectorized=False\.")


def test_scalar_only_gap_declared_vectorized_is_named():
    system = MechanicalSystem(np.eye(1), lambda t, q, v: np.array([-_G]), [_scalar_only_floor()])
    with pytest.raises(hybrid.SimulationError, match=_NOT_VECTORIZED) as info:
        hybrid.simulate(system, [1.0], [0.0], (0.0, 1.0))
    assert isinstance(info.value.__cause__.__cause__, TypeError)


def test_scalar_only_gap_declared_vectorized_is_named_by_the_ensemble():
    system = MechanicalSystem(np.eye(1), lambda t, q, v: np.array([-_G]), [_scalar_only_floor()])
    with pytest.raises(ValueError, match=_NOT_VECTORIZED):
        hybrid.simulate_ensemble(system, [[1.0], [1.2]], [[0.0], [0.0]], (0.0, 1.0),
                                 max_impacts=2, flow=hybrid.ParabolicFlow(max_step=0.1))


def test_scalar_only_gap_runs_when_not_declared_vectorized():
    floor = Constraint(lambda t, q: math.sin(q[0]), lambda t, q: np.cos(q))
    system = MechanicalSystem(np.eye(1), lambda t, q, v: np.array([-_G]), [floor])
    traj = hybrid.simulate(system, [1.0], [0.0], (0.0, 1.0), max_impacts=1)
    assert abs(traj.impacts[0].t - np.sqrt(2 / _G)) <= 1e-9


# ------------------------------------------------------------ one degree of freedom, scalar mass
@pytest.mark.parametrize("mass", [2.0, 2, np.float64(2.0), np.array(2.0), [[2.0]],
                                  lambda t, q: 2.0, lambda t, q: np.array([[2.0]])],
                         ids=["float", "int", "numpy-scalar", "0-d", "1x1", "callable-scalar",
                              "callable-1x1"])
def test_scalar_mass_of_one_degree_of_freedom_is_the_1x1_matrix(mass):
    """m ẍ = −m g: a ball dropped from h lands at √(2h/g) whatever m, and leaves at e·√(2gh)."""
    h, e, m = 1.5, 0.5, 2.0
    floor = Constraint(lambda t, q: q[0], lambda t, q: np.ones(1), law=hybrid.Newton(e))
    system = MechanicalSystem(mass, lambda t, q, v: np.array([-m * _G]), [floor])
    assert system.dim in (1, None)
    np.testing.assert_array_equal(system.mass_matrix(0.0, np.ones(1)), [[m]])
    traj = hybrid.simulate(system, [h], [0.0], (0.0, 1.0), max_impacts=1)
    first = traj.impacts[0]
    assert abs(first.t - math.sqrt(2 * h / _G)) <= 1e-9
    assert abs(first.v_minus[0] + math.sqrt(2 * _G * h)) <= 1e-8
    assert abs(first.v_plus[0] - e * math.sqrt(2 * _G * h)) <= 1e-8


@pytest.mark.parametrize("mass, match", [
    (0.0, r"`mass` must be positive; got 0\.0\."),
    (-2.0, r"`mass` must be positive; got -2\.0\."),
    (True, r"`mass` must be a matrix of real numbers \(or, for one degree of freedom, a "
           r"positive number\); got True\."),
    ("heavy", r"`mass` must be a matrix of real numbers \(or, for one degree of freedom, a "
              r"positive number\); got 'heavy'\."),
    (math.nan, r"`mass` must be finite; got nan\."),
])
def test_bad_scalar_mass_is_named(mass, match):
    with pytest.raises(ValueError, match=match):
        MechanicalSystem(mass, lambda t, q, v: q)


def test_scalar_mass_is_one_degree_of_freedom():
    system = MechanicalSystem(2.0, lambda t, q, v: np.zeros_like(q))
    assert system.dim == 1
    with pytest.raises(ValueError, match=r"`q0` must have shape \(1,\); got shape \(2,\)"):
        hybrid.simulate(system, [1.0, 2.0], [0.0, 0.0], (0.0, 1.0))


# ------------------------------------------------- a start on a surface, up to round-off
def _table_start_below(t0, depth):
    """The vibrating table (Γ = 1.3) and a ball `depth` below its surface at t0, at rest
    relative to it (a recorded contact or impact point carries such round-off)."""
    system = bb.vibrating_table(0.5, 1.3)
    a = 1.3 * G / (2 * np.pi) ** 2
    s, ds = a * np.sin(2 * np.pi * t0), 2 * np.pi * a * np.cos(2 * np.pi * t0)
    return system, [s - depth], [ds + 1.0]


def test_start_within_the_gap_floor_of_a_moving_surface_at_large_t_is_projected_onto_it():
    """At t = 4500 the table's gap carries the round-off ε |t| |∂f/∂t| ≈ 1e-11 m of sin ωt at
    a rounded ωt: the gap's floor (the engine's, hybrid._system.gap_floor) is 1e-10 m there,
    so a start 1e-11 m below the table is on it (before: rejected against 64 ε (1 + |q|) =
    2e-14 m, which ignores t) and the run starts from it moved onto the surface."""
    t0 = 4500.0 + 0.1
    system, q0, v0 = _table_start_below(t0, 1e-11)
    c = system.constraints[0]
    floor = hybrid._system.gap_floor(c.gap_value(t0, np.array(q0)), np.ones(1),
                                     c.surface_velocity(t0, np.array(q0)), t0, np.array(q0))
    assert 1e-10 < floor < 2e-10
    traj = hybrid.simulate(system, q0, v0, (t0, t0 + 0.05))
    assert traj.q[0, 0] == pytest.approx(q0[0] + 1e-11, abs=1e-15)
    assert abs(c.gap_value(t0, traj.q[0])) <= 1e-15 < 1e-11


def test_start_below_the_gap_floor_is_a_start_error_naming_the_floor():
    t0 = 4500.0 + 0.1
    system, q0, v0 = _table_start_below(t0, 1e-9)
    with pytest.raises(hybrid.StartError, match=r"`q0` violates constraint 0 \('table'\): gap "
                                                r"= -1e-09 < 0 at t=4500\.1.* beyond its "
                                                r"round-off floor 1\.\d+e-10"):
        hybrid.simulate(system, q0, v0, (t0, t0 + 0.05))
    assert issubclass(hybrid.StartError, ValueError)
    assert not issubclass(hybrid.StartError, hybrid.HybridError)


# ------------------------------------------- the mass matrix on the hot path (issue 21, item 4)
def _falling(mass):
    """A point mass in the plane falling from (0, 2) onto the floor q₁ ≥ 0, A = mass(t, q)."""
    floor = Constraint(lambda t, q: q[1], lambda t, q: np.array([0.0, 1.0]), name="floor")
    return MechanicalSystem(mass, lambda t, q, v: np.array([0.0, -_G]), [floor])


def test_callable_mass_is_solved_through_its_cholesky_factor():
    """The hot path (one LAPACK posv) gives A⁻¹F as a general solve does, to round-off."""
    rng = np.random.default_rng(3)
    B = rng.normal(size=(4, 4))

    def mass(t, q):
        return B @ B.T + np.diag(2.0 + np.sin(q))
    system = MechanicalSystem(mass, lambda t, q, v: np.cos(q) - v)
    for _ in range(5):
        q, v = rng.normal(size=4), rng.normal(size=4)
        np.testing.assert_allclose(system.acceleration(0.0, q, v),
                                   np.linalg.solve(mass(0.0, q), np.cos(q) - v), rtol=1e-12)


@pytest.mark.parametrize("entry, match", [
    (math.nan, r"`mass` must be finite; got non-finite entries at t=0\.[0-9]+, q="),
    (math.inf, r"`mass` must be finite; got non-finite entries at t=0\.[0-9]+, q="),
    (-1.0, r"`mass` must be positive definite; got smallest eigenvalue -1 at t=0\.[0-9]+"),
], ids=["nan", "inf", "indefinite"])
def test_callable_mass_failing_in_mid_flight_stops_the_run_naming_it(entry, match):
    """A(q) valid above q₁ = 1 only: the cheap checks of the hot path catch what the full
    check of the start cannot see, and the full check names it."""
    system = _falling(lambda t, q: np.diag([1.0, 1.0 if q[1] > 1.0 else entry]))
    with pytest.raises(hybrid.SimulationError, match=match) as info:
        hybrid.simulate(system, [0.0, 2.0], [0.0, 0.0], (0.0, 2.0))
    assert np.all(info.value.trajectory.q[:, 1] > 1.0)


def test_callable_mass_turning_complex_in_mid_flight_is_named():
    system = _falling(lambda t, q: np.eye(2) * (1.0 + (1e-9j if t > 0.1 else 0.0)))
    with pytest.raises(hybrid.SimulationError, match=r"`mass` returned complex values at "
                                                     r"t=0\.1.*real floats"):
        hybrid.simulate(system, [0.0, 2.0], [0.0, 0.0], (0.0, 2.0))


def test_asymmetric_callable_mass_is_named_at_the_start():
    system = _falling(lambda t, q: np.array([[1.0, 0.5], [0.0, 1.0]]))
    with pytest.raises(ValueError, match=r"`mass` must be symmetric; got \|A - Aᵀ\| = 0\.5 at "
                                         r"t=0, q="):
        hybrid.simulate(system, [0.0, 2.0], [0.0, 0.0], (0.0, 2.0))


def test_callable_mass_asymmetric_in_flight_is_named_at_the_impact():
    """Symmetry is checked at the start and at impacts, not at every evaluation: A(q) turns
    asymmetric below q₁ = 1 (its lower triangle stays the identity's), and the impact on the
    floor at t = √(4/g) names it."""
    system = _falling(lambda t, q: np.array([[1.0, 0.0 if q[1] > 1.0 else 0.5], [0.0, 1.0]]))
    with pytest.raises(hybrid.SimulationError, match=r"constraint 0 \('floor'\) at t=0\.63.*"
                                                     r"`mass` must be symmetric") as info:
        hybrid.simulate(system, [0.0, 2.0], [0.0, 0.0], (0.0, 2.0))
    assert abs(info.value.trajectory.t[-1] - math.sqrt(4 / _G)) < 1e-9
