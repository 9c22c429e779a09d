"""lagrangian_system: a MechanicalSystem from L(t, q, q̇), derived exactly (docs/symbolic.md).

With p = ∂L/∂q̇, Lagrange's equations d/dt p − ∂L/∂q = Q read A q̈ = F with

    A(t, q) = ∂²L/∂q̇²,    F = ∂L/∂q − (∂p/∂q) q̇ − ∂p/∂t + Q,

which holds exactly when L is quadratic in q̇ (L = ½q̇ᵀAq̇ + bᵀq̇ + c: A independent of q̇;
the gyroscopic terms are the (∂p/∂q)q̇ − ∂L/∂q part, the ∂p/∂t term that of a moving frame or
a time-dependent metric). The exact Jacobian of the first-order field ẏ = (v, a), a = A⁻¹F,
is ∂a/∂q_k = A⁻¹(∂F/∂q_k − (∂A/∂q_k) a), ∂a/∂v = A⁻¹ ∂F/∂v.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import partial

import numpy as np
import sympy as sp

from .._system import Constraint, MechanicalSystem
from . import _geometry
from ._codegen import compile_function
from ._gap import Gap, _expression

__all__ = ["lagrangian_system"]


class _Symbols:
    """The user's q(t), q̇(t), t and params replaced by internal symbols ``_t``, ``_q0``, ..."""

    def __init__(self, q, t, params):
        if not isinstance(t, sp.Symbol):
            raise ValueError(f"`t` must be a sympy Symbol (the time); got {t!r}.")
        if isinstance(q, sp.Basic) or not hasattr(q, "__len__") or len(q) == 0:
            raise ValueError("`q` must be a non-empty sequence of dynamicsymbols (functions "
                             f"of `t`); got {q!r}.")
        for i, qi in enumerate(q):
            if not (isinstance(qi, sp.core.function.AppliedUndef) and qi.args == (t,)):
                raise ValueError(f"`q[{i}]` must be a function of `t` alone "
                                 f"(sympy.physics.mechanics.dynamicsymbols); got {qi!r}.")
        if len(set(q)) != len(q):
            raise ValueError(f"`q` must not repeat a coordinate; got {list(q)!r}.")
        self.n = len(q)
        self.t = sp.Symbol("_t", real=True)
        self.q = [sp.Symbol(f"_q{i}", real=True) for i in range(self.n)]
        self.u = [sp.Symbol(f"_u{i}", real=True) for i in range(self.n)]
        self._user_q, self._user_t = list(q), t
        self._derivatives = {sp.Derivative(qi, t): ui for qi, ui in zip(q, self.u)}
        self._coordinates = {qi: si for qi, si in zip(q, self.q)}
        self._params = self._check_params(params)

    def _check_params(self, params) -> dict:
        if params is None:
            return {}
        if not isinstance(params, Mapping):
            raise ValueError("`params` must be a mapping {sympy symbol: number}; got "
                             f"{type(params).__name__}.")
        values = {}
        for k, val in params.items():
            if not isinstance(k, sp.Symbol):
                raise ValueError(f"`params` keys must be sympy Symbols; got {k!r}.")
            try:
                x = float(val)
            except (TypeError, ValueError):
                raise ValueError(f"`params[{k}]` must be a real number; got {val!r}.") from None
            if not np.isfinite(x):
                raise ValueError(f"`params[{k}]` must be finite; got {val!r}.")
            values[k] = sp.Float(x)
        return values

    def internal(self, expr, name: str, *, velocities: bool = True) -> sp.Expr:
        """`expr` in the internal symbols (ValueError naming `name` for what is left over)."""
        e = _expression(expr, name)
        second = [d for d in e.atoms(sp.Derivative) if d not in self._derivatives]
        if second:
            raise ValueError(f"`{name}` may contain q and q̇ only, not {second[0]}.")
        e = e.subs(self._derivatives).subs(self._coordinates).subs({self._user_t: self.t})
        e = e.xreplace(self._params)
        left = e.free_symbols - {self.t, *self.q, *self.u}
        funcs = e.atoms(sp.core.function.AppliedUndef)
        if funcs:
            raise ValueError(f"`{name}` contains {sorted(map(str, funcs))}, not among `q`.")
        if left:
            names = ", ".join(sorted(map(str, left)))
            raise ValueError(f"`{name}` contains the symbol(s) {names} without a value; give "
                             "them in `params` (a mapping {symbol: number}).")
        if not velocities and e.free_symbols & set(self.u):
            raise ValueError(f"`{name}` must not depend on the velocities q̇; got {expr}.")
        return e

    def args(self, *which: str):
        table = {"t": ("t", [self.t]), "q": ("q", self.q), "v": ("v", self.u)}
        return [table[w] for w in which]


def _quadratic_metric(L: sp.Expr, s: _Symbols) -> sp.Matrix:
    """A = ∂²L/∂q̇², checked independent of q̇ (ValueError naming `L`)."""
    A = sp.hessian(L, s.u)
    for i in range(s.n):
        for j in range(i, s.n):
            if A[i, j].free_symbols & set(s.u) and sp.simplify(A[i, j]).free_symbols & set(s.u):
                raise ValueError(
                    f"`L` must be quadratic in the velocities q̇ (kinetic energy ½q̇ᵀA(q)q̇ plus "
                    f"terms linear in q̇): ∂²L/∂q̇{i}∂q̇{j} = {A[i, j]} depends on q̇.")
    return A


def _check_positive_definite(mass, s: _Symbols) -> None:
    """A at a few random states must be positive definite (ValueError naming `L`)."""
    rng = np.random.default_rng(12345)
    worst = None
    for _ in range(4):
        t, q = rng.uniform(0.1, 1.0), rng.uniform(-1.0, 1.0, s.n)
        try:
            A = np.asarray(mass(t, q), dtype=float)
        except (ValueError, ZeroDivisionError, OverflowError):
            continue
        if not np.all(np.isfinite(A)):
            continue
        eig = np.linalg.eigvalsh(0.5 * (A + A.T))
        if eig[0] > 1e-12 * max(abs(eig[-1]), 1e-300):
            return
        worst = eig
    if worst is not None:
        kind = "singular" if worst[0] > -1e-12 * abs(worst[-1]) else "not positive definite"
        raise ValueError(
            f"`L`: the mass matrix A = ∂²L/∂q̇² is {kind} (eigenvalues {worst} at random "
            "states): every coordinate needs kinetic energy, and L = T − V (not V − T).")


def lagrangian_system(L, q, t, *, constraints=(), forces=None, params=None, period=None
                      ) -> MechanicalSystem:
    """A :class:`~hybrid.MechanicalSystem` derived exactly from its Lagrangian.

    Lagrange's equations d/dt ∂L/∂q̇ − ∂L/∂q = Q give A(t, q) q̈ = F(t, q, q̇) with
    A = ∂²L/∂q̇² and F = ∂L/∂q − (∂²L/∂q̇∂q) q̇ − ∂²L/∂q̇∂t + Q (the gyroscopic and
    Coriolis terms, and those of an explicit time dependence). The expressions are compiled
    (common subexpressions, straight-line float code) into `mass`, `force`, the exact
    `field_jacobian` and, for each :class:`Gap`, a :class:`~hybrid.Constraint` with its exact
    gradient, surface velocity, γ and tangent.

    Parameters
    ----------
    L : sympy expression
        The Lagrangian T − V in `q`, their time derivatives and `t`; quadratic in q̇.
    q : sequence of n sympy functions of `t`
        The generalized coordinates (``sympy.physics.mechanics.dynamicsymbols``).
    t : sympy Symbol
        The time (``sympy.physics.mechanics.dynamicsymbols._t``, or any symbol the q's are
        functions of).
    constraints : sequence of Gap
        The unilateral constraints f(t, q) ≥ 0.
    forces : sequence of n sympy expressions, optional
        Generalized non-conservative forces Q(t, q, q̇) (damping, forcing).
    params : mapping {sympy Symbol: float}, optional
        Values of the other symbols in `L`, `forces` and the gaps.
    period : float, optional
        Period of the explicit time dependence (as ``MechanicalSystem(period=...)``).

    Returns
    -------
    MechanicalSystem
        An ordinary system: ``simulate``, ``PoincareMap``, ``find_periodic_orbit`` and
        ``continue_orbit`` take it as any other. ``mass`` is a constant array when A does not
        depend on (t, q).

    Raises
    ------
    ValueError
        Naming the argument: `L` not quadratic in q̇, or A singular or not positive definite;
        a symbol left without a value in `params`; `q` not functions of `t`; `forces` of the
        wrong length; a gap depending on q̇; an entry of `constraints` that is not a Gap.
    """
    s = _Symbols(q, t, params)
    Lx = s.internal(L, "L")
    A = _quadratic_metric(Lx, s)
    Q = _forces(forces, s)
    p = [sp.diff(Lx, u) for u in s.u]
    F = [sp.diff(Lx, qk) - sum(sp.diff(p[k], qj) * uj for qj, uj in zip(s.q, s.u))
         - sp.diff(p[k], s.t) + Q[k] for k, qk in enumerate(s.q)]
    mass_fun = compile_function("mass", s.args("t", "q"), [A])
    _check_positive_definite(mass_fun, s)
    constant = not (set().union(*(a.free_symbols for a in A)) & {s.t, *s.q})
    force = compile_function("force", s.args("t", "q", "v"), [sp.Array(F)])
    Fq = sp.Matrix(F).jacobian(s.q)
    Fv = sp.Matrix(F).jacobian(s.u)
    dA = sp.Array([A.diff(qk).tolist() for qk in s.q])
    parts = compile_function("field_parts", s.args("t", "q", "v"), [A, sp.Array(F), Fq, Fv, dA])
    n = s.n
    field_jacobian = partial(_field_jacobian, parts, n)

    if isinstance(constraints, Gap) or not hasattr(constraints, "__iter__"):
        constraints = [constraints]
    cons = [_constraint(g, i, s, A) for i, g in enumerate(constraints)]
    mass = np.asarray(mass_fun(0.0, np.zeros(n))) if constant else mass_fun
    return MechanicalSystem(mass, force, cons, period=period, field_jacobian=field_jacobian)


def _field_jacobian(parts, n, t, y):
    """∂ẏ/∂y: ∂q̈/∂q = A⁻¹(∂F/∂q − (∂A/∂q)q̈), ∂q̈/∂q̇ = A⁻¹∂F/∂q̇ (module level: picklable)."""
    A_, F_, Fq_, Fv_, dA_ = parts(t, y[:n], y[n:])
    a = np.linalg.solve(A_, F_)
    D = np.zeros((2 * n, 2 * n))
    D[:n, n:] = np.eye(n)
    D[n:] = np.linalg.solve(A_, np.hstack((Fq_ - (dA_ @ a).T, Fv_)))
    return D


def _forces(forces, s: _Symbols) -> list:
    if forces is None:
        return [sp.Integer(0)] * s.n
    if isinstance(forces, (str, sp.Basic)) or not hasattr(forces, "__len__"):
        raise ValueError(f"`forces` must be a sequence of {s.n} expressions (one per "
                         f"coordinate); got {forces!r}.")
    if len(forces) != s.n:
        raise ValueError(f"`forces` must have one expression per coordinate, {s.n}; got "
                         f"{len(forces)}.")
    return [s.internal(f, f"forces[{i}]") for i, f in enumerate(forces)]


def _constraint(gap, i: int, s: _Symbols, A: sp.Matrix) -> Constraint:
    """The Constraint of one Gap: exact gradient, surface velocity, γ, tangent."""
    if not isinstance(gap, Gap):
        raise ValueError(f"`constraints[{i}]` must be a hybrid.symbolic.Gap; got "
                         f"{type(gap).__name__}.")
    where = f"constraints[{i}]"
    f = s.internal(gap.expr, f"{where}.expr", velocities=False)
    grad = [sp.diff(f, qk) for qk in s.q]
    ft = sp.diff(f, s.t)
    u = sp.Matrix(s.u)
    gamma = (sp.diff(ft, s.t) + 2 * sum(sp.diff(ft, qk) * uk for qk, uk in zip(s.q, s.u))
             + (u.T * sp.hessian(f, s.q) * u)[0, 0])
    tq = s.args("t", "q")
    gap_fun = compile_function("gap", tq, [f], vectorized=True)
    grad_fun = compile_function("gradient", tq, [sp.Array(grad)], vectorized=True)
    gamma_fun = compile_function("gamma", s.args("t", "q", "v"), [gamma])
    tangent = None
    point_parts = None
    if gap.contact_point is not None:
        p = [s.internal(x, f"{where}.contact_point[{k}]", velocities=False)
             for k, x in enumerate(gap.contact_point)]
        if len(p) - 1 > max(s.n - 1, 1):
            raise ValueError(
                f"`{where}.contact_point` in {len(p)}-D has {len(p) - 1} tangent directions, "
                f"more than the {s.n} coordinates can slip along besides the normal; leave "
                "`contact_point` out (for a point mass the default tangent is the surface's).")
        J = sp.Matrix(p).jacobian(s.q)
        point_parts = compile_function("contact_parts", tq, [sp.Array(grad), J],
                                       vectorized=True)
        tangent = _tangent_callable(point_parts, gap.name)
        tangent(0.3, np.linspace(-0.7, 0.9, s.n))  # checks f = φ(t, p) at one state
    velocity = _velocity_callable(gap, where, s, f, ft, grad, A, point_parts)
    return Constraint(gap_fun, grad_fun, velocity=velocity, law=gap.law, name=gap.name,
                      vectorized=True, friction=gap.friction, tangent=tangent, gamma=gamma_fun)


def _tangent_callable(point_parts, name):
    return partial(_tangent, point_parts, name)


def _tangent(point_parts, name, t, q):
    """The contact point's tangent rows T = t̂ᵀ ∂p/∂q (module level: picklable)."""
    g, J = point_parts(t, q)
    T = _geometry.tangent_rows(J[None], _geometry.world_normal(J[None], g[None], name))[0]
    return T[0] if T.shape[0] == 1 else T


def _batched(x: np.ndarray, core: int) -> np.ndarray:
    """Move a trailing batch axis (vectorized evaluation) to the front; add one if absent."""
    if x.ndim == core:
        return x[None]
    return np.moveaxis(x, -1, 0)


def _velocity_callable(gap: Gap, where: str, s: _Symbols, f, ft, grad, A, point_parts):
    """w(t, q): given by the user, or the A-smallest w with ∇f·w = −∂f/∂t (and T w = 0)."""
    tq = s.args("t", "q")
    if gap.velocity is not None:
        if len(gap.velocity) != s.n:
            raise ValueError(f"`{where}.velocity` must have {s.n} components; got "
                             f"{len(gap.velocity)}.")
        w = [s.internal(x, f"{where}.velocity[{k}]", velocities=False)
             for k, x in enumerate(gap.velocity)]
        return compile_function("velocity", tq, [sp.Array(w)], vectorized=True)
    if ft == 0:
        return None
    parts = compile_function("velocity_parts", tq, [A, sp.Array(grad), -ft], vectorized=True)
    return partial(_velocity, parts, point_parts, gap.name)


def _velocity(parts, point_parts, name, t, q):
    """The A-smallest w with ∇f·w = −∂f/∂t (and T w = 0 with a contact point); picklable."""
    A_, g, rhs = parts(t, q)
    single = np.ndim(q) == 1
    A_, g, rhs = _batched(A_, 2), _batched(g, 1), np.reshape(rhs, (-1, 1))
    C = g[:, None, :]
    if point_parts is not None:
        _, J = point_parts(t, q)
        J = _batched(J, 2)
        T = _geometry.tangent_rows(J, _geometry.world_normal(J, g, name))
        C = np.concatenate((C, T), axis=1)
        rhs = np.concatenate((rhs, np.zeros((rhs.shape[0], T.shape[1]))), axis=1)
    w = _geometry.surface_velocity(A_, C, rhs)
    return w[0] if single else w.T
