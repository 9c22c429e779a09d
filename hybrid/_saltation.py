"""Linearization of a hybrid flow: variational equations and saltation matrices.

The extended state is x = (t, q, v) ∈ R^{2n+1} with ẋ = F(x) = (1, v, a(t, q, v)),
a = A(q)⁻¹ F(t, q, v). Along a flow segment δx obeys δẋ = DF(x) δx. DF is built from central
differences of :meth:`MechanicalSystem.acceleration` in (t, q, v) with steps
h = ε^(1/3)·max(1, |xᵢ|) (relative error ~1e-10); the rows of ṫ and q̇ are exact. No user
derivative is needed, and complex steps (unsafe for arbitrary user code) are not used. A system
with an exact ``field_jacobian`` (∂ẏ/∂y; e.g. from :mod:`hybrid.symbolic`) gives the (q, v)
columns exactly; the t column stays a central difference.

At an impact on f(t, q) = 0 (guard h(x) = f, ∇h = (∂f/∂t, ∇f, 0), ∂f/∂t = −∇f·w) the reset is
R(t, q, v) = (t, q, w + L(A(q), ∇f(t, q), v − w)), w = w(t, q) the surface velocity, L the
impact law. The linearization jumps by the saltation matrix

    S = ∂R/∂x + (ẋ⁺ − ∂R/∂x ẋ⁻) ∇hᵀ / (∇h·ẋ⁻),      ∇h·ẋ⁻ = ḟ₋ < 0.

∂R/∂v = (∂L/∂v_rel) from ``law.jacobian`` (exact for Newton); ∂R/∂(t, q) by fourth-order
central differences of R at fixed v, steps ε^(1/5)·max(1, |xᵢ|) (error ~1e-12 relative for
smooth A(q), ∇f(t, q), w(t, q)).
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp

__all__ = ["extended_field", "extended_field_jacobian", "flow_jacobian", "guard_saltation",
           "reset", "saltation_matrix", "section_projection"]

_H = np.finfo(float).eps ** (1 / 3)
_H4 = np.finfo(float).eps ** (1 / 5)


def _step(x: float) -> float:
    return _H * max(1.0, abs(x))


def extended_field(system, t, q, v) -> np.ndarray:
    """ẋ = (1, v, a(t, q, v)), shape (2n+1,)."""
    return np.concatenate(([1.0], v, system.acceleration(t, q, v)))


def extended_field_jacobian(system, t, q, v) -> np.ndarray:
    """DF(x) for x = (t, q, v), shape (2n+1, 2n+1), by central differences of the acceleration.

    Parameters
    ----------
    system : MechanicalSystem
    t : float
    q, v : ndarray, shape (n,)
    """
    n = q.shape[0]
    D = np.zeros((2 * n + 1, 2 * n + 1))
    exact = getattr(system, "field_jacobian_value", None)
    exact = None if exact is None else exact(t, np.concatenate((q, v)))
    if exact is not None:  # the system's exact ∂ẏ/∂y; only ∂a/∂t by a difference
        D[1:, 1:] = exact
        h = _step(t)
        D[n + 1:, 0] = (system.acceleration(t + h, q, v)
                        - system.acceleration(t - h, q, v)) / (2 * h)
        return D
    D[1:n + 1, n + 1:] = np.eye(n)
    x = np.concatenate(([t], q, v))
    for i in range(n + 1):  # t and q: A(t, q) changes too
        h = _step(x[i])
        xp, xm = x.copy(), x.copy()
        xp[i] += h
        xm[i] -= h
        ap = system.acceleration(xp[0], xp[1:n + 1], xp[n + 1:])
        am = system.acceleration(xm[0], xm[1:n + 1], xm[n + 1:])
        D[n + 1:, i] = (ap - am) / (2 * h)
    # v: A does not depend on v, so ∂a/∂v = A⁻¹ ∂F/∂v with one factorization of A
    dF = np.empty((n, n))
    for j in range(n):
        h = _step(v[j])
        vp, vm = v.copy(), v.copy()
        vp[j] += h
        vm[j] -= h
        dF[:, j] = (system.generalized_force(t, q, vp)
                    - system.generalized_force(t, q, vm)) / (2 * h)
    L = system.cholesky(t, q)
    D[n + 1:, n + 1:] = np.linalg.solve(L.T, np.linalg.solve(L, dF))
    return D


def flow_jacobian(system, t0, q0, v0, t1, *, rtol=1e-10, atol=1e-12, method="DOP853"):
    """State transition matrix Φ = ∂x(t1)/∂x(t0) of one smooth flow segment.

    The state and Φ are integrated together (``solve_ivp``), Φ(t0) = I.

    Returns
    -------
    Phi : ndarray, shape (2n+1, 2n+1)
    nfev : int
        Right-hand-side evaluations of the combined system.
    """
    q0, v0 = np.asarray(q0, float), np.asarray(v0, float)
    n = q0.shape[0]
    m = 2 * n + 1
    if t1 <= t0:
        return np.eye(m), 0

    def rhs(t, Y):
        q, v = Y[:n], Y[n:2 * n]
        Phi = Y[2 * n:].reshape(m, m)
        D = extended_field_jacobian(system, t, q, v)
        return np.concatenate((v, system.acceleration(t, q, v), (D @ Phi).ravel()))

    Y0 = np.concatenate((q0, v0, np.eye(m).ravel()))
    sol = solve_ivp(rhs, (t0, t1), Y0, method=method, rtol=rtol, atol=atol)
    if sol.status != 0:
        raise RuntimeError(f"variational equations failed on [{t0:.17g}, {t1:.17g}]: "
                           f"{sol.message}")
    return sol.y[2 * n:, -1].reshape(m, m), int(sol.nfev)


def reset(system, constraint, t, q, v, law=None) -> np.ndarray:
    """R's velocity part: w + L(A(q), ∇f(t, q), v − w), shape (n,).

    Parameters
    ----------
    system : MechanicalSystem
    constraint : int
    t : float
    q, v : ndarray, shape (n,)
        Impact configuration and pre-impact velocity.
    law : ImpactLaw, optional
        Default: the constraint's law.
    """
    c = system.constraints[constraint]
    w = c.surface_velocity(t, q)
    law = c.law if law is None else law
    return w + law(system.mass_matrix(t, q), c.gradient(t, q), v - w, c.tangent_value(t, q))


def guard_saltation(field_minus, field_plus, t, q, v, guard) -> np.ndarray:
    """S = I + (ẋ⁺ − ẋ⁻)∇hᵀ/(∇h·ẋ⁻) of a switch of vector field without reset.

    Parameters
    ----------
    field_minus, field_plus : object with ``acceleration(t, q, v)``
        The vector fields before and after the switch.
    t : float
    q, v : ndarray, shape (n,)
        The state at the switch (continuous).
    guard : callable ``guard(t, q, v) -> float``
        The switching function h (its gradient is taken by central differences).

    Returns
    -------
    ndarray, shape (2n+1, 2n+1)
    """
    n = q.shape[0]
    x = np.concatenate(([t], q, v))
    gh = np.empty(2 * n + 1)
    for i in range(2 * n + 1):
        h = _step(x[i])
        xp, xm = x.copy(), x.copy()
        xp[i] += h
        xm[i] -= h
        gh[i] = (guard(xp[0], xp[1:n + 1], xp[n + 1:])
                 - guard(xm[0], xm[1:n + 1], xm[n + 1:])) / (2 * h)
    xd_minus = extended_field(field_minus, t, q, v)
    xd_plus = extended_field(field_plus, t, q, v)
    den = float(gh @ xd_minus)
    if den == 0.0:
        raise ValueError(f"the flow is tangent to the switching surface at t={t:.17g}.")
    return np.eye(2 * n + 1) + np.outer(xd_plus - xd_minus, gh) / den


def saltation_matrix(system, constraint, t, q, v_minus, v_plus=None, *, law=None,
                     field_minus=None, field_plus=None) -> np.ndarray:
    """The saltation matrix S of an impact on `constraint` at (t, q, v₋), shape (2n+1, 2n+1).

    Parameters
    ----------
    system : MechanicalSystem
    constraint : int
    t : float
    q, v_minus : ndarray, shape (n,)
    v_plus : ndarray, shape (n,), optional
        The recorded post-impact velocity (default: the reset of v₋).
    law : ImpactLaw, optional
        The reset's law (default: the constraint's); e.g. a plastic capture or a Zeno
        completion composed with the law.
    field_minus, field_plus : object with ``acceleration(t, q, v)``, optional
        The vector fields before and after the reset (default: the free flow of `system`;
        a contact mode's constrained flow when the impact leaves or enters contact).

    Raises
    ------
    ValueError
        At a grazing impact (ḟ₋ = 0), where the return map is not differentiable.
    """
    q, vm = np.asarray(q, float), np.asarray(v_minus, float)
    n = q.shape[0]
    m = 2 * n + 1
    c = system.constraints[constraint]
    law = c.law if law is None else law
    vp = (reset(system, constraint, t, q, vm, law) if v_plus is None
          else np.asarray(v_plus, float))
    grad = np.asarray(c.gradient(t, q), dtype=float)
    w = c.surface_velocity(t, q)
    gh = np.concatenate(([-float(grad @ w)], grad, np.zeros(n)))
    xd_minus = extended_field(system if field_minus is None else field_minus, t, q, vm)
    xd_plus = extended_field(system if field_plus is None else field_plus, t, q, vp)
    fdot = float(gh @ xd_minus)
    if not fdot < 0.0:
        raise ValueError(f"grazing impact on constraint {constraint} at t={t:.17g} "
                         f"(ḟ₋ = {fdot:.3g}): the return map is not differentiable there.")
    DR = np.eye(m)
    A = system.mass_matrix(t, q)
    DR[n + 1:, n + 1:] = law.jacobian(A, grad, vm - w, c.tangent_value(t, q))
    x = np.concatenate(([t], q))
    for i in range(n + 1):  # ∂R_v/∂(t, q): fourth-order central differences
        h = _H4 * max(1.0, abs(x[i]))

        def r_at(k, i=i, h=h):
            xk = x.copy()
            xk[i] += k * h
            return reset(system, constraint, xk[0], xk[1:], vm, law)

        DR[n + 1:, i] = (8 * (r_at(1) - r_at(-1)) - (r_at(2) - r_at(-2))) / (12 * h)
    return DR + np.outer(xd_plus - DR @ xd_minus, gh) / fdot


def section_projection(xdot, grad_s) -> np.ndarray:
    """P = I − ẋ ∇sᵀ / (∇s·ẋ): the correction for the time to reach s = 0, shape (m, m).

    Raises
    ------
    ValueError
        When the flow is tangent to the section (∇s·ẋ = 0).
    """
    xdot, grad_s = np.asarray(xdot, float), np.asarray(grad_s, float)
    den = float(grad_s @ xdot)
    if den == 0.0:
        raise ValueError("the flow is tangent to the section at the crossing (∇s·ẋ = 0).")
    return np.eye(xdot.shape[0]) - np.outer(xdot, grad_s) / den
