"""A spherical pendulum whose bob strikes an upright cone: built from its Lagrangian.

Coordinates q = (θ, φ): the polar angle of the rod from the downward vertical and its azimuth.
The bob (a point mass m on a massless rod of length l, pivot at the origin, z up) is at

    p = l (sin θ cos φ, sin θ sin φ, −cos θ),

with L = ½ m |ṗ|² − m g p_z. The obstacle is a solid cone with apex c, vertical axis, opening
downwards with half-angle α; outside it, near its lateral surface, the distance to the surface is

    f = ρ cos α + (p_z − c_z) sin α,    ρ = √((p_x − c_x)² + (p_y − c_y)²),

the constraint f ≥ 0. A(q) = m l² diag(1, sin²θ) and the Coriolis/centrifugal terms of F, the
gradient of f through the square root, its γ and the surface geometry are all derived by
:mod:`hybrid.symbolic` (nobody's favourite hand derivation); the tests check energy
conservation at e = 1 against :func:`energy` (computed from p and ṗ directly) and the planar
special case φ ≡ 0 against quadrature of the simple pendulum. The chart is singular at θ = 0
(the rod hanging straight down): start with θ away from 0 (a swing with angular momentum
about the vertical keeps it away).
"""

from __future__ import annotations

import numpy as np

from hybrid import MechanicalSystem, check_positive, check_restitution, check_vector

__all__ = ["bob_position", "cone_pendulum", "energy"]


def cone_pendulum(restitution=1.0, *, length=1.0, mass=1.0, g=9.81, apex=(0.45, 0.0, -0.55),
                  half_angle=np.pi / 4, law=None) -> MechanicalSystem:
    """The spherical pendulum against the cone (needs sympy: ``pip install "hybrid[symbolic]"``).

    Parameters
    ----------
    restitution : float
        Newton's coefficient in [0, 1] (ignored when `law` is given).
    length, mass, g : float
        Rod length l, bob mass m, gravity g (all > 0).
    apex : array_like, shape (3,)
        The cone's apex c.
    half_angle : float
        The cone's half-angle α in (0, π/2).
    law : ImpactLaw, optional
        Impact law (default ``Newton(restitution)``).

    Returns
    -------
    MechanicalSystem
        q = (θ, φ), A(q) = m l² diag(1, sin²θ); one constraint "cone" (frictionless; for a
        point mass the engine's default tangent is the surface's).

    Raises
    ------
    ValueError
        If a parameter is out of range.
    ImportError
        If sympy (the ``symbolic`` extra) is not installed.
    """
    import sympy as sp
    from sympy.physics.mechanics import dynamicsymbols

    from hybrid import Newton
    from hybrid.symbolic import Gap, lagrangian_system

    e = check_restitution(restitution, "restitution")
    length, mass, g = (check_positive(x, name) for x, name in
                       ((length, "length"), (mass, "mass"), (g, "g")))
    c = check_vector(apex, "apex", 3)
    if not 0.0 < half_angle < np.pi / 2:
        raise ValueError(f"`half_angle` must lie in (0, π/2); got {half_angle!r}.")
    t = dynamicsymbols._t
    theta, phi = dynamicsymbols("theta phi")
    p = length * sp.Matrix([sp.sin(theta) * sp.cos(phi), sp.sin(theta) * sp.sin(phi),
                            -sp.cos(theta)])
    pdot = p.diff(t)
    L = mass * pdot.dot(pdot) / 2 - mass * g * p[2]
    rho = sp.sqrt((p[0] - c[0]) ** 2 + (p[1] - c[1]) ** 2)
    f = rho * np.cos(half_angle) + (p[2] - c[2]) * np.sin(half_angle)
    cone = Gap(f, Newton(e) if law is None else law, "cone")
    return lagrangian_system(L, [theta, phi], t, constraints=[cone])


def bob_position(q, length=1.0) -> np.ndarray:
    """Bob position p, shape (..., 3), for q = (θ, φ) of shape (..., 2).

    Parameters
    ----------
    q : array_like, shape (..., 2)
    length : float

    Returns
    -------
    ndarray, shape (..., 3)
    """
    q = np.asarray(q, dtype=float)
    th, ph = q[..., 0], q[..., 1]
    return length * np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), -np.cos(th)],
                             axis=-1)


def energy(q, v, length=1.0, mass=1.0, g=9.81):
    """T + V from the bob's Cartesian velocity ṗ = (∂p/∂q) q̇ (numpy; independent of sympy).

    Parameters
    ----------
    q, v : array_like, shape (..., 2)
        (θ, φ) and (θ̇, φ̇).
    length, mass, g : float

    Returns
    -------
    float or ndarray, shape (...)
    """
    q, v = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
    th, ph, dth, dph = q[..., 0], q[..., 1], v[..., 0], v[..., 1]
    pdot = length * np.stack([np.cos(th) * np.cos(ph) * dth - np.sin(th) * np.sin(ph) * dph,
                              np.cos(th) * np.sin(ph) * dth + np.sin(th) * np.cos(ph) * dph,
                              np.sin(th) * dth], axis=-1)
    return 0.5 * mass * np.sum(pdot**2, axis=-1) - mass * g * length * np.cos(th)
