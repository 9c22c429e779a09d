"""A double pendulum whose tip strikes a vertical wall: a configuration-dependent A(q).

Coordinates q = (θ₁, θ₂), the angles of the two links from the downward vertical. The tip is at
x = l₁ sin θ₁ + l₂ sin θ₂, y = −l₁ cos θ₁ − l₂ cos θ₂, and the wall x ≤ d gives the constraint
f(q) = d − x ≥ 0. With point masses m₁, m₂ at the ends of the links,

    A(q) = [[(m₁ + m₂) l₁²,          m₂ l₁ l₂ cos(θ₁ − θ₂)],
            [m₂ l₁ l₂ cos(θ₁ − θ₂),  m₂ l₂²               ]],

and F holds gravity and the gyroscopic terms:
F₁ = −m₂ l₁ l₂ sin(θ₁ − θ₂) θ̇₂² − (m₁ + m₂) g l₁ sin θ₁,
F₂ = +m₂ l₁ l₂ sin(θ₁ − θ₂) θ̇₁² − m₂ g l₂ sin θ₂.
"""

from __future__ import annotations

from functools import partial

import numpy as np

from hybrid import (
    Constraint,
    MechanicalSystem,
    Newton,
    check_positive,
    check_real,
    check_restitution,
)

__all__ = ["energy", "pendulum_wall", "tip_position"]


def _positive_pair(x, name):
    x = np.asarray(x, dtype=float)
    if x.shape != (2,) or not np.all(np.isfinite(x)) or np.any(x <= 0):
        raise ValueError(f"`{name}` must be two positive numbers; got {x!r}.")
    return x


def _angles(q, name):
    q = np.asarray(q, dtype=float)
    if q.ndim == 0 or q.shape[-1] != 2:
        raise ValueError(f"`{name}` must have shape (..., 2) (the two link angles); "
                         f"got shape {q.shape}.")
    return q


def pendulum_wall(restitution=1.0, wall=0.5, lengths=(1.0, 1.0), masses=(1.0, 1.0), g=9.81,
                  law=None):
    """A double pendulum whose tip hits the wall x = `wall`.

    Parameters
    ----------
    restitution : float
        Newton coefficient in [0, 1] (ignored when `law` is given).
    wall : float
        Horizontal position d of the wall (the tip stays at x ≤ d).
    lengths, masses : (float, float)
        l₁, l₂ and m₁, m₂.
    g : float
        Gravity.
    law : ImpactLaw, optional

    Returns
    -------
    MechanicalSystem
        n = 2, one constraint named "wall" (vectorized: its gap and gradient accept q of
        shape (2, m)).
    """
    r = check_restitution(restitution, "restitution")
    l1, l2 = _positive_pair(lengths, "lengths")
    m1, m2 = _positive_pair(masses, "masses")
    d = check_real(wall, "wall")
    if not np.isfinite(d):
        raise ValueError(f"`wall` must be finite; got {wall!r}.")
    g = check_positive(g, "g")
    law = Newton(r) if law is None else law
    # the gap and its gradient take q of shape (2, m) too: the guard samples in one call
    wall_c = Constraint(gap=partial(_wall_gap, d=d, l1=l1, l2=l2),
                        gradient=partial(_wall_gradient, l1=l1, l2=l2), law=law, name="wall",
                        vectorized=True)
    return MechanicalSystem(partial(_mass, m1=m1, m2=m2, l1=l1, l2=l2),
                            partial(_force, m1=m1, m2=m2, l1=l1, l2=l2, g=g), [wall_c])


# module-level callables bound with functools.partial: the system pickles (hybrid.sweep)

def _mass(t, q, *, m1, m2, l1, l2):
    c = m2 * l1 * l2 * np.cos(q[0] - q[1])
    return np.array([[(m1 + m2) * l1 * l1, c], [c, m2 * l2 * l2]])


def _force(t, q, v, *, m1, m2, l1, l2, g):
    s = m2 * l1 * l2 * np.sin(q[0] - q[1])
    return np.array([-s * v[1] ** 2 - (m1 + m2) * g * l1 * np.sin(q[0]),
                     s * v[0] ** 2 - m2 * g * l2 * np.sin(q[1])])


def _wall_gap(t, q, *, d, l1, l2):
    return d - l1 * np.sin(q[0]) - l2 * np.sin(q[1])


def _wall_gradient(t, q, *, l1, l2):
    return np.array([-l1 * np.cos(q[0]), -l2 * np.cos(q[1])])


def tip_position(q, lengths=(1.0, 1.0)):
    """Cartesian tip position (x, y), shape (..., 2), for q of shape (..., 2).

    Parameters
    ----------
    q : array_like, shape (..., 2)
        Link angles (θ₁, θ₂) in radians from the downward vertical.
    lengths : (float, float)
        Link lengths l₁, l₂.

    Returns
    -------
    ndarray, shape (..., 2)
        x = l₁ sin θ₁ + l₂ sin θ₂ and y = −l₁ cos θ₁ − l₂ cos θ₂ (y up, pivot at the origin).
    """
    q = _angles(q, "q")
    l1, l2 = _positive_pair(lengths, "lengths")
    return np.stack([l1 * np.sin(q[..., 0]) + l2 * np.sin(q[..., 1]),
                     -l1 * np.cos(q[..., 0]) - l2 * np.cos(q[..., 1])], axis=-1)


def energy(q, v, lengths=(1.0, 1.0), masses=(1.0, 1.0), g=9.81):
    """Total mechanical energy T + V, computed from Cartesian point-mass positions.

    Parameters
    ----------
    q : array_like, shape (..., 2)
        Link angles (θ₁, θ₂) in radians from the downward vertical.
    v : array_like, shape (..., 2)
        Angular velocities (θ̇₁, θ̇₂).
    lengths, masses : (float, float)
        l₁, l₂ and m₁, m₂, as in :func:`pendulum_wall`.
    g : float
        Gravity.

    Returns
    -------
    float or ndarray, shape (...)
        T + V, with potential energy V = g Σ mᵢ yᵢ measured from the pivot height.
    """
    q, v = _angles(q, "q"), _angles(v, "v")
    if q.shape != v.shape:
        raise ValueError(f"`q` and `v` must have the same shape; got {q.shape} and {v.shape}.")
    l1, l2 = _positive_pair(lengths, "lengths")
    m1, m2 = _positive_pair(masses, "masses")
    g = check_positive(g, "g")
    x1v = l1 * np.cos(q[..., 0]) * v[..., 0]
    y1v = l1 * np.sin(q[..., 0]) * v[..., 0]
    x2v = x1v + l2 * np.cos(q[..., 1]) * v[..., 1]
    y2v = y1v + l2 * np.sin(q[..., 1]) * v[..., 1]
    y1 = -l1 * np.cos(q[..., 0])
    y2 = y1 - l2 * np.cos(q[..., 1])
    return (0.5 * m1 * (x1v**2 + y1v**2) + 0.5 * m2 * (x2v**2 + y2v**2)
            + m1 * g * y1 + m2 * g * y2)
