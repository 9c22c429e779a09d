"""A planar rigid body on a horizontal floor: a rod (two end points) or a block (four corners).

Coordinates q = (x, y, θ): the centre of mass and the angle of the body from the horizontal,
A = diag(m, m, I). A point of the body at (a, b) in the body frame is in the world at

    x_p = x + a cos θ − b sin θ,    y_p = y + a sin θ + b cos θ.

Each point is a constraint f = y_p ≥ 0 (the floor y = 0, at rest), with the exact gradient
∇f = (0, 1, a cos θ − b sin θ), the exact γ of f̈ = ∇f·q̈ + γ, γ = −(a sin θ + b cos θ) θ̇², and
the contact point's tangent row T = ∂x_p/∂q = (1, 0, −a sin θ − b cos θ), so that friction acts
at the point (slip velocity ẋ_p) and not on the centre. Gravity −m g acts on y; an optional
`load` adds a generalized force (F_x, F_y, torque about the centre).
"""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

import numpy as np

from hybrid import (
    Constraint,
    Coulomb,
    MechanicalSystem,
    Newton,
    check_positive,
    check_restitution,
    check_vector,
)

__all__ = ["block", "body", "rod"]


def _point_constraint(a: float, b: float, law: Newton, friction: Coulomb | None,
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


def _constant(t, q, v, *, value):
    return value


def _force(t, q, v, *, weight, extra):
    return weight + extra(t, q, v)


def _load(load) -> Callable:
    """`load` as a callable (t, q, v) → shape (3,) (None: zero; an array: constant)."""
    if load is None:
        return partial(_constant, value=0.0)
    if callable(load):
        return load
    return partial(_constant, value=check_vector(load, "load", 3))


def body(points, mass, inertia, e, mu=None, *, g=9.81, load=None, names=None):
    """A planar rigid body whose body points `points` cannot go below the floor y = 0.

    Parameters
    ----------
    points : array_like, shape (k, 2)
        The contact points (a, b) in the body frame, relative to the centre of mass; k ≥ 1.
    mass : float
        Mass m > 0.
    inertia : float
        Moment of inertia I > 0 about the centre of mass.
    e : float
        Newton's restitution coefficient in [0, 1] of every point's impacts.
    mu : float, optional
        Coulomb friction coefficient μ ≥ 0 of sustained contact (``hybrid.Coulomb(mu)``),
        acting at the point; None (default): frictionless floor.
    g : float
        Gravity, > 0.
    load : array_like, shape (3,), or callable ``load(t, q, v) -> ndarray, shape (3,)``, optional
        Generalized force (F_x, F_y, torque about the centre) added to gravity.
    names : sequence of str, optional
        The constraints' names (default ``"point 0"``, ``"point 1"``, ...).

    Returns
    -------
    MechanicalSystem
        n = 3, q = (x, y, θ), A = diag(m, m, I), one constraint per point, in the order of
        `points`.

    Raises
    ------
    ValueError
        If `points` is not a finite array of shape (k, 2), `mass`, `inertia` or `g` is not
        positive, `e` is not in [0, 1], `mu` is negative or not finite, `load` is neither
        callable nor a finite array of shape (3,), or `names` does not hold k strings.
    """
    pts = np.asarray(points, dtype=float) if not isinstance(points, (str, bytes)) else None
    if pts is None or pts.ndim != 2 or pts.shape[0] < 1 or pts.shape[1] != 2:
        raise ValueError("`points` must be an array of shape (k, 2), k >= 1 (the body-frame "
                         f"points (a, b)); got {points!r}.")
    if not np.all(np.isfinite(pts)):
        raise ValueError(f"`points` must be finite; got {points!r}.")
    m = check_positive(mass, "mass")
    inertia = check_positive(inertia, "inertia")
    law = Newton(check_restitution(e, "e"))
    friction = None if mu is None else Coulomb(mu)
    g = check_positive(g, "g")
    names = [f"point {i}" for i in range(len(pts))] if names is None else list(names)
    if len(names) != len(pts) or not all(isinstance(s, str) for s in names):
        raise ValueError(f"`names` must hold {len(pts)} strings; got {names!r}.")
    force = partial(_force, weight=np.array([0.0, -m * g, 0.0]), extra=_load(load))
    constraints = [_point_constraint(a, b, law, friction, name)
                   for (a, b), name in zip(pts, names)]
    return MechanicalSystem(np.diag([m, m, inertia]), force, constraints)


def rod(length, mass, e, mu=None, *, g=9.81, load=None):
    """A thin uniform rod whose two ends cannot go below the floor y = 0.

    Parameters
    ----------
    length : float
        Length L > 0; the ends are at (±L/2, 0) in the body frame, I = m L²/12.
    mass : float
        Mass m > 0.
    e : float
        Newton's restitution coefficient in [0, 1] of the ends' impacts.
    mu : float, optional
        Coulomb friction coefficient μ ≥ 0 at the ends; None (default): frictionless.
    g : float
        Gravity, > 0.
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
        If `length`, `mass` or `g` is not positive, `e` is not in [0, 1], `mu` is negative,
        or `load` is malformed.
    """
    L = check_positive(length, "length")
    m = check_positive(mass, "mass")
    return body([[-L / 2, 0.0], [L / 2, 0.0]], m, m * L * L / 12, e, mu, g=g, load=load,
                names=["left end", "right end"])


def block(half_width, half_height, mass, e, mu=None, *, g=9.81, load=None):
    """A uniform rectangular block whose four corners cannot go below the floor y = 0.

    Parameters
    ----------
    half_width, half_height : float
        Half-sides w, h > 0; corners at (±w, ±h) in the body frame, I = m (w² + h²)/3.
    mass : float
        Mass m > 0.
    e : float
        Newton's restitution coefficient in [0, 1] of the corners' impacts.
    mu : float, optional
        Coulomb friction coefficient μ ≥ 0 at the corners; None (default): frictionless.
    g : float
        Gravity, > 0.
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
        If `half_width`, `half_height`, `mass` or `g` is not positive, `e` is not in [0, 1],
        `mu` is negative, or `load` is malformed.
    """
    w = check_positive(half_width, "half_width")
    h = check_positive(half_height, "half_height")
    m = check_positive(mass, "mass")
    corners = [[-w, -h], [w, -h], [w, h], [-w, h]]
    return body(corners, m, m * (w * w + h * h) / 3, e, mu, g=g, load=load,
                names=["lower left", "lower right", "upper right", "upper left"])
