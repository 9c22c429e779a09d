"""Planar rigid bodies on a horizontal floor: rods, blocks, bodies with corners, discs.

A rod has two end points, a block four corners, `body` any set of points; `disc` is a disc or
sphere with spin. Bodies with corners: q = (x, y, θ), the centre of mass and the angle of the
body from the horizontal (counterclockwise), A = diag(m, m, I). A point of the body at (a, b)
in the body frame is in the world at

    x_p = x + a cos θ − b sin θ,    y_p = y + a sin θ + b cos θ.

Each point is a constraint f = y_p ≥ 0 (the floor y = 0, at rest), with the exact gradient
∇f = (0, 1, a cos θ − b sin θ), the exact γ of f̈ = ∇f·q̈ + γ, γ = −(a sin θ + b cos θ) θ̇², and
the contact point's tangent row T = ∂x_p/∂q = (1, 0, −a sin θ − b cos θ), so that friction acts
at the point (slip velocity ẋ_p) and not on the centre. Gravity −m g acts on y; an optional
`load` adds a generalized force (F_x, F_y, torque about the centre). The corners' impacts
follow any impact law (`law=`, e.g. ``hybrid.CoulombImpact(mu, e)``, which acts at the corner
through its tangent row) or Newton's law with restitution `e` (frictionless impacts).

The rimless wheel (:func:`rimless_wheel`) is a body whose points are the tips of its spokes, on a
slope: the floor y = 0 is the slope, x points downhill and gravity is tilted by the slope angle.

The disc: q = (x, y, θ) with θ the rolling angle, counted *clockwise* (the way a disc rolling
towards +x turns), A = diag(m, m, I). The contact point's slip velocity is ẋ − R θ̇, so rolling
is ẋ = R ω with ω = θ̇ (clockwise spin); the floor gap is y − R.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import numpy as np

from hybrid import (
    Constraint,
    Coulomb,
    ImpactLaw,
    MechanicalSystem,
    Newton,
    check_int,
    check_interval,
    check_nonnegative,
    check_positive,
    check_restitution,
    check_vector,
)

__all__ = ["block", "body", "disc", "rimless_wheel", "rod"]


def _point_constraint(a: float, b: float, law: ImpactLaw, friction: Coulomb | None,
                      name: str) -> Constraint:
    """The floor constraint y_p ≥ 0 of the body point (a, b), with its tangent row and γ."""
    return Constraint(partial(_gap, a=a, b=b), partial(_gradient, a=a, b=b), law=law, name=name,
                      vectorized=True, friction=friction, tangent=partial(_tangent, a=a, b=b),
                      gamma=partial(_gamma, a=a, b=b))


# module-level callables bound with functools.partial: the systems pickle (hybrid.sweep)

def _gap(t, q, *, a, b):
    return q[1] + a * np.sin(q[2]) + b * np.cos(q[2])


def _gradient(t, q, *, a, b):  # shapes (3,) or, vectorized, (3, m)
    c = a * np.cos(q[2]) - b * np.sin(q[2])
    return np.stack([np.zeros_like(c), np.ones_like(c), c])


def _tangent(t, q, *, a, b):
    return np.array([1.0, 0.0, -a * np.sin(q[2]) - b * np.cos(q[2])])


def _gamma(t, q, v, *, a, b):
    return -(a * np.sin(q[2]) + b * np.cos(q[2])) * v[2] ** 2


def _constant(*args, value):
    """`value`, whatever the arguments (a constant force, load, tangent row or γ)."""
    return value


def _force(t, q, v, *, weight, extra):
    return weight + extra(t, q, v)


def _impact_law(e, law) -> ImpactLaw:
    """The corners' impact law: exactly one of `e` (Newton's restitution) and `law`."""
    if (e is None) == (law is None):
        raise ValueError("give exactly one of `e` (Newton's restitution, frictionless impacts) "
                         f"and `law` (any hybrid.ImpactLaw); got e={e!r}, law={law!r}.")
    return Newton(check_restitution(e, "e")) if law is None else _check_law(law)


def _check_law(law) -> ImpactLaw:
    if not isinstance(law, ImpactLaw):
        raise ValueError("`law` must be a hybrid.ImpactLaw (e.g. hybrid.CoulombImpact(0.5, "
                         f"0.8)); got {type(law).__name__}.")
    return law


def _load(load) -> Callable:
    """`load` as a callable (t, q, v) → shape (3,) (None: zero; an array: constant)."""
    if load is None:
        return partial(_constant, value=0.0)
    if callable(load):
        return load
    return partial(_constant, value=check_vector(load, "load", 3))


def body(points, mass, inertia, e=None, mu=None, *, law=None, g=9.81, load=None, names=None):
    """A planar rigid body whose body points `points` cannot go below the floor y = 0.

    Parameters
    ----------
    points : array_like, shape (k, 2)
        The contact points (a, b) in the body frame, relative to the centre of mass; k ≥ 1.
    mass : float
        Mass m > 0.
    inertia : float
        Moment of inertia I > 0 about the centre of mass.
    e : float, optional
        Newton's restitution coefficient in [0, 1] of every point's impacts (``hybrid.Newton(e)``,
        frictionless impacts). Give exactly one of `e` and `law`.
    mu : float, optional
        Coulomb friction coefficient μ ≥ 0 of sustained contact (``hybrid.Coulomb(mu)``),
        acting at the point; None (default): frictionless floor.
    law : hybrid.ImpactLaw, optional
        The impact law of every point (e.g. ``hybrid.CoulombImpact(mu, e)``; it receives the
        point's tangent row, so a frictional law acts at the point). Give exactly one of `e`
        and `law`.
    g : float
        Gravity, >= 0 (0: no weight).
    load : array_like, shape (3,), or callable ``load(t, q, v) -> ndarray, shape (3,)``, optional
        Generalized force (F_x, F_y, torque about the centre) added to gravity.
    names : sequence of str, optional
        The constraints' names (default ``"point 0"``, ``"point 1"``, ...).

    Returns
    -------
    MechanicalSystem
        n = 3, q = (x, y, θ), A = diag(m, m, I), one constraint per point, in the order of
        `points`, each with its point's tangent row T = ∂x_p/∂q and exact γ.

    Raises
    ------
    ValueError
        If `points` is not a finite array of shape (k, 2), `mass` or `inertia` is not
        positive, `g` is negative, not both or neither of `e` and `law` is given, `e` is not
        in [0, 1], `law` is not an ImpactLaw, `mu` is negative or not finite, `load` is
        neither callable nor a finite array of shape (3,), or `names` does not hold k strings.
    """
    pts = np.asarray(points, dtype=float) if not isinstance(points, (str, bytes)) else None
    if pts is None or pts.ndim != 2 or pts.shape[0] < 1 or pts.shape[1] != 2:
        raise ValueError("`points` must be an array of shape (k, 2), k >= 1 (the body-frame "
                         f"points (a, b)); got {points!r}.")
    if not np.all(np.isfinite(pts)):
        raise ValueError(f"`points` must be finite; got {points!r}.")
    m = check_positive(mass, "mass")
    inertia = check_positive(inertia, "inertia")
    impact = _impact_law(e, law)
    friction = None if mu is None else Coulomb(mu)
    g = check_nonnegative(g, "g")
    names = [f"point {i}" for i in range(len(pts))] if names is None else list(names)
    if len(names) != len(pts) or not all(isinstance(s, str) for s in names):
        raise ValueError(f"`names` must hold {len(pts)} strings; got {names!r}.")
    force = partial(_force, weight=np.array([0.0, -m * g, 0.0]), extra=_load(load))
    constraints = [_point_constraint(a, b, impact, friction, name)
                   for (a, b), name in zip(pts, names)]
    return MechanicalSystem(np.diag([m, m, inertia]), force, constraints)


def rod(length, mass, e=None, mu=None, *, law=None, g=9.81, load=None):
    """A thin uniform rod whose two ends cannot go below the floor y = 0.

    Parameters
    ----------
    length : float
        Length L > 0; the ends are at (±L/2, 0) in the body frame, I = m L²/12.
    mass : float
        Mass m > 0.
    e : float, optional
        Newton's restitution coefficient in [0, 1] of every end's impacts (``hybrid.Newton(e)``,
        frictionless impacts). Give exactly one of `e` and `law`.
    mu : float, optional
        Coulomb friction coefficient μ ≥ 0 at the ends; None (default): frictionless.
    law : hybrid.ImpactLaw, optional
        The impact law of every end (e.g. ``hybrid.CoulombImpact(mu, e)``; it receives the
        end's tangent row, so a frictional law acts at the end). Give exactly one of `e`
        and `law`.
    g : float
        Gravity, >= 0 (0: no weight).
    load : array_like, shape (3,), or callable ``load(t, q, v) -> ndarray, shape (3,)``, optional
        Generalized force (F_x, F_y, torque) added to gravity.

    Returns
    -------
    MechanicalSystem
        q = (x, y, θ); constraints "left end" (body point (−L/2, 0)) and "right end"
        ((L/2, 0)), so at θ = 0 both ends touch when y = 0.

    Raises
    ------
    ValueError
        As :func:`body`, and if `length` is not positive.
    """
    L = check_positive(length, "length")
    m = check_positive(mass, "mass")
    return body([[-L / 2, 0.0], [L / 2, 0.0]], m, m * L * L / 12, e, mu, law=law, g=g,
                load=load, names=["left end", "right end"])


def block(half_width, half_height, mass, e=None, mu=None, *, law=None, g=9.81, load=None):
    """A uniform rectangular block whose four corners cannot go below the floor y = 0.

    Parameters
    ----------
    half_width, half_height : float
        Half-sides w, h > 0; corners at (±w, ±h) in the body frame, I = m (w² + h²)/3.
    mass : float
        Mass m > 0.
    e : float, optional
        Newton's restitution coefficient in [0, 1] of every corner's impacts (``hybrid.Newton(e)``,
        frictionless impacts). Give exactly one of `e` and `law`.
    mu : float, optional
        Coulomb friction coefficient μ ≥ 0 at the corners; None (default): frictionless.
    law : hybrid.ImpactLaw, optional
        The impact law of every corner (e.g. ``hybrid.CoulombImpact(mu, e)``; it receives the
        corner's tangent row, so a frictional law acts at the corner). Give exactly one of `e`
        and `law`.
    g : float
        Gravity, >= 0 (0: no weight).
    load : array_like, shape (3,), or callable ``load(t, q, v) -> ndarray, shape (3,)``, optional
        Generalized force (F_x, F_y, torque) added to gravity.

    Returns
    -------
    MechanicalSystem
        q = (x, y, θ); constraints "lower left" (−w, −h), "lower right" (w, −h),
        "upper right" (w, h), "upper left" (−w, h): resting flat, q = (x, h, 0), on the
        first two.

    Raises
    ------
    ValueError
        As :func:`body`, and if `half_width` or `half_height` is not positive.
    """
    w = check_positive(half_width, "half_width")
    h = check_positive(half_height, "half_height")
    m = check_positive(mass, "mass")
    corners = [[-w, -h], [w, -h], [w, h], [-w, h]]
    return body(corners, m, m * (w * w + h * h) / 3, e, mu, law=law, g=g, load=load,
                names=["lower left", "lower right", "upper right", "upper left"])


def rimless_wheel(spokes, length, mass, inertia, slope, law, *, mu=None, g=9.81):
    """A rimless wheel on a slope: a hub with `spokes` massless spokes of length l.

    The floor y = 0 is the slope, x points downhill, and gravity is tilted by the slope angle
    γ: the force is (m g sin γ, −m g cos γ, 0). Spoke k ends at the body point
    l (cos φₖ, sin φₖ), φₖ = −π/2 + 2πk/N, so at θ = 0 spoke 0 stands perpendicular to the
    slope (mid-stance) and, rolling downhill (θ decreasing), the wheel strikes with spoke 1,
    then 2, ...; 2α = 2π/N is the angle between spokes.

    Parameters
    ----------
    spokes : int
        Number N ≥ 3 of spokes.
    length : float
        Spoke length l > 0.
    mass : float
        Mass m > 0 (at the hub).
    inertia : float
        Moment of inertia I > 0 about the hub (k = I/(m l²)).
    slope : float
        Slope angle γ in [0, π/2).
    law : hybrid.ImpactLaw
        The impact law of every tip (e.g. ``hybrid.CoulombImpact(10, 0)``: plastic heel
        strikes whose friction holds the new tip).
    mu : float, optional
        Coulomb friction coefficient μ ≥ 0 of the stance contact; None: frictionless.
    g : float
        Gravity, >= 0.

    Returns
    -------
    MechanicalSystem
        As :func:`body`, q = (x, y, θ), constraints "spoke 0", ..., "spoke N−1".

    Raises
    ------
    ValueError
        If `spokes` is not an int ≥ 3, `slope` is not in [0, π/2), `law` is not an
        ImpactLaw, or as :func:`body`.
    """
    n = check_int(spokes, "spokes", 3)
    l = check_positive(length, "length")
    m = check_positive(mass, "mass")
    gamma = check_interval(slope, "slope", 0.0, np.pi / 2, open_hi=True)
    g = check_nonnegative(g, "g")
    law = _check_law(law)
    phi = -np.pi / 2 + 2 * np.pi * np.arange(n) / n
    tips = l * np.column_stack([np.cos(phi), np.sin(phi)])
    return body(tips, m, inertia, mu=mu, law=law, g=g * np.cos(gamma),
                load=np.array([m * g * np.sin(gamma), 0.0, 0.0]),
                names=[f"spoke {k}" for k in range(n)])


def disc(radius, mass, law, *, inertia=None, mu=None, g=9.81):
    """A disc (or a sphere moving in a vertical plane) on the floor y = 0, with spin.

    q = (x, y, θ): the centre and the rolling angle θ, counted clockwise (the way the disc
    turns when it rolls towards +x), A = diag(m, m, I). The constraint is the gap
    f = y − R, ∇f = (0, 1, 0), γ = 0, with the contact point's tangent row T = (1, 0, −R):
    the slip velocity of the contact point is ẋ − R θ̇, so rolling is ẋ = R ω with the
    clockwise spin ω = θ̇.

    Parameters
    ----------
    radius : float
        R > 0.
    mass : float
        m > 0.
    law : hybrid.ImpactLaw
        The impact law at the contact point (e.g. ``hybrid.CoulombImpact(mu, e)``).
    inertia : float, optional
        Moment of inertia I > 0 about the centre; default the solid disc, m R²/2 (a solid
        sphere: ``inertia=0.4 * m * R**2``; a thin ring: m R²).
    mu : float, optional
        Coulomb friction coefficient μ ≥ 0 of sustained contact (rolling and sliding on the
        floor); None (default): frictionless floor.
    g : float
        Gravity, >= 0.

    Returns
    -------
    MechanicalSystem
        n = 3, one constraint named "floor".

    Raises
    ------
    ValueError
        If `radius`, `mass` or `inertia` is not positive, `g` or `mu` is negative, or `law`
        is not an ImpactLaw.
    """
    R = check_positive(radius, "radius")
    m = check_positive(mass, "mass")
    impact = _check_law(law)
    inertia = 0.5 * m * R * R if inertia is None else check_positive(inertia, "inertia")
    friction = None if mu is None else Coulomb(mu)
    weight = np.array([0.0, -m * check_nonnegative(g, "g"), 0.0])
    floor = Constraint(partial(_disc_gap, R=R), _disc_gradient, law=impact, name="floor",
                       vectorized=True, friction=friction,
                       tangent=partial(_constant, value=np.array([1.0, 0.0, -R])),
                       gamma=partial(_constant, value=0.0))
    return MechanicalSystem(np.diag([m, m, inertia]), partial(_constant, value=weight), [floor])


def _disc_gap(t, q, *, R):
    return q[1] - R


def _disc_gradient(t, q):  # shapes (3,) or, vectorized, (3, m)
    y = np.asarray(q[1], dtype=float)
    return np.stack([np.zeros_like(y), np.ones_like(y), np.zeros_like(y)])
