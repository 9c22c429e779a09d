"""What the world is: a Lagrangian system with unilateral constraints.

A :class:`MechanicalSystem` has generalized coordinates q ∈ Rⁿ, kinetic energy ½ q̇ᵀA(q)q̇,
generalized forces F(t, q, q̇) with A(q) q̈ = F between impacts, and unilateral constraints
f(t, q) ≥ 0 (:class:`Constraint`), each with its impact law.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, NoReturn, cast

import numpy as np
import numpy.typing as npt
from scipy.linalg.lapack import dposv, dpotrs

from ._errors import StartError
from ._friction import Coulomb
from ._laws import ImpactLaw, Newton
from ._metric import check_mass_matrix
from ._validate import (
    _FLOAT,
    all_finite,
    check_bool,
    check_callable,
    check_positive,
    check_real,
    check_vector,
    not_vectorized,
    real_values,
    reraise_call_error,
)

__all__ = ["Constraint", "MechanicalSystem", "gap_floor"]

_EPS = float(np.finfo(float).eps)


def gap_floor(f: float, grad, w, t: float, q) -> float:
    """Round-off floor of a gap near (t, q): 64 ε (|f| + |∇f| (1 + |q| + |t| |w|)).

    The one definition of "f = 0 up to round-off": the engine's touching test and its guards,
    the exact flights, and the admissible start (:meth:`MechanicalSystem.validate_state`). The
    last term is the round-off of a moving surface's gap carried by t itself: f(t, q)
    evaluates the surface at a rounded t (e.g. sin ωt with ωt rounded to ε ω |t|), so its
    error grows like ε |t| |∂f/∂t|.

    Parameters
    ----------
    f : float
        The gap f(t, q).
    grad, w : ndarray, shape (n,)
        Its gradient ∇f and the surface velocity w at (t, q).
    t : float
    q : ndarray, shape (n,)

    Returns
    -------
    float
    """
    return 64 * _EPS * (abs(f) + math.sqrt(float(grad @ grad)) * (
        1.0 + math.sqrt(float(q @ q)) + abs(t) * math.sqrt(float(w @ w))))


def _fmt(x) -> str:
    return np.array2string(np.asarray(x), precision=6, separator=", ")


#: how the library calls each callable of a Constraint (the optional ones may be None)
_SIGNATURES = {"gap": "gap(t, q)", "gradient": "gradient(t, q)", "velocity": "velocity(t, q)",
               "tangent": "tangent(t, q)", "gamma": "gamma(t, q, v)"}


@dataclass(frozen=True)
class Constraint:
    """A unilateral constraint f(t, q) ≥ 0 and the law of its impacts.

    Parameters
    ----------
    gap : callable ``gap(t, q) -> float``
        The constraint function f; admissible configurations have f ≥ 0.
    gradient : callable ``gradient(t, q) -> ndarray, shape (n,)``
        ∇f = ∂f/∂q.
    velocity : callable ``velocity(t, q) -> ndarray, shape (n,)``, optional
        Generalized velocity w of the constraint surface, so that ∂f/∂t = −∇f·w and the
        relative normal velocity is ḟ = ∇f·(q̇ − w). Default: the surface is at rest.
    law : ImpactLaw
        Impact law, applied to the velocity relative to the surface, q̇ − w.
        Default: elastic Newton impact ``Newton(1.0)``.
    name : str
        Label used in the impact record and in messages.
    vectorized : bool
        Whether `gap`, `gradient` and `velocity` also accept arrays, t of shape (m,) and q of
        shape (n, m), returning shapes (m,), (n, m) and (n, m) (as ``solve_ivp``'s
        `vectorized`). The engine then samples the guard in one call per step.
    friction : Coulomb, optional
        Friction in sustained contact (``hybrid.Coulomb(mu)``); None: frictionless contact.
        Impacts are governed by `law` alone.
    tangent : callable ``tangent(t, q) -> ndarray, shape (n,) or (k, n)``, optional
        Contact geometry: the Jacobian of the contact point's tangential displacement (its
        rows are the tangent directions of the surface at the contact point, k = 1 for a
        planar contact, 2 for a spatial one), scaled like `gradient` (when f is a distance,
        each row maps q̇ to a tangential speed). The slip velocity is c_t = T (q̇ − w) and a
        friction force acts as Tᵀλ_t. Default (None): the tangent space is the A-orthogonal
        complement of N = A⁻¹∇f, which is the contact's tangent plane for a point mass in any
        coordinates; give `tangent` for a rigid body (otherwise sticking would also stop its
        rotation).
    gamma : callable ``gamma(t, q, v) -> float``, optional
        The terms of the gap's second derivative that do not involve q̈:
        f̈ = ∇f·q̈ + γ(t, q, v), with γ = (d∇f/dt)·(q̇ − w) − ∇f·(dw/dt) (surface curvature,
        surface acceleration). The contact mode needs it to hold f = 0. Default: derived
        from `gradient` and `velocity` by fourth-order central differences along (1, q̇)
        (relative error ~1e-12 for smooth callables).
    """

    gap: Callable[..., Any]
    gradient: Callable[..., Any]
    velocity: Callable[..., Any] | None = None
    law: ImpactLaw = field(default_factory=lambda: Newton(1.0))
    name: str = ""
    vectorized: bool = False
    friction: Coulomb | None = None
    tangent: Callable[..., Any] | None = None
    gamma: Callable[..., Any] | None = None

    def __post_init__(self):
        for arg in ("gap", "gradient", "velocity"):
            check_callable(getattr(self, arg), arg, _SIGNATURES[arg], optional=arg == "velocity")
        if not isinstance(self.law, ImpactLaw):
            raise ValueError("`law` must be an ImpactLaw (e.g. hybrid.Newton(0.8)); "
                             f"got {type(self.law).__name__}.")
        if not isinstance(self.name, str):
            raise ValueError(f"`name` must be a str; got {type(self.name).__name__}.")
        object.__setattr__(self, "vectorized", check_bool(self.vectorized, "vectorized"))
        if self.friction is not None and not isinstance(self.friction, Coulomb):
            raise ValueError("`friction` must be None or a hybrid.Coulomb (e.g. "
                             f"hybrid.Coulomb(0.3)); got {type(self.friction).__name__}.")
        for arg in ("tangent", "gamma"):
            check_callable(getattr(self, arg), arg, _SIGNATURES[arg], optional=True)

    def _label(self) -> str:
        return f" of constraint {self.name!r}" if self.name else ""

    def _reraise(self, err: TypeError, what: str, t) -> NoReturn:
        """:func:`reraise_call_error` of the callable `what`."""
        reraise_call_error(err, getattr(self, what), what, _SIGNATURES[what], t, self._label)

    def _vectorized_call(self, what: str, t: np.ndarray, Q: np.ndarray) -> np.ndarray:
        """`what`(t, Qᵀ) of a vectorized constraint as a float array (shape not checked)."""
        try:
            raw = getattr(self, what)(t, Q.T)
        except (TypeError, ValueError) as err:
            shape = "(m,)" if what == "gap" else "(n, m)"
            raise not_vectorized(
                f"`{what}`{self._label()}", err, "accept arrays (t of shape (m,), q of shape "
                f"(n, m)) and return an array of shape {shape}, as vectorized=True says",
                "pass vectorized=False") from err
        if type(raw) is np.ndarray and raw.dtype is _FLOAT:  # the hot path checks the dtype
            return raw
        return real_values(raw, f"`{what}`", t, self._label)

    def _bad(self, what: str, expected: str, got, t) -> ValueError:
        return ValueError(f"`{what}`{self._label()} must return {expected}; got {got} at "
                          f"t={np.min(t):.17g}.")

    def gap_value(self, t: float, q: np.ndarray) -> float:
        """f(t, q) as a finite float (validated).

        Parameters
        ----------
        t : float
            Time.
        q : ndarray, shape (n,)
            Configuration.

        Returns
        -------
        float
            The gap f(t, q); f ≥ 0 on the admissible side.

        Raises
        ------
        ValueError
            If `gap` does not return a scalar, or returns a non-finite value.
        """
        try:
            raw = self.gap(t, q)
        except TypeError as err:
            self._reraise(err, "gap", t)
        if isinstance(raw, float) and math.isfinite(raw):  # a float or numpy float64
            return float(raw)
        f = np.asarray(raw)
        if f.dtype is not _FLOAT:  # the hot path checks the dtype only
            f = real_values(raw, "`gap`", t, self._label)
        if f.size != 1:
            raise self._bad("gap", "a scalar", f"shape {f.shape}", t)
        value = float(f.reshape(()))
        if not math.isfinite(value):
            raise self._bad("gap", "a finite value", value, t)
        return value

    def surface_velocity(self, t: float, q: np.ndarray) -> np.ndarray:
        """Generalized velocity w(t, q) of the surface, shape (n,) (zeros when at rest).

        Parameters
        ----------
        t : float
            Time.
        q : ndarray, shape (n,)
            Configuration.

        Returns
        -------
        ndarray, shape (n,)
            w(t, q), with ∂f/∂t = −∇f·w; zeros when `velocity` is None.

        Raises
        ------
        ValueError
            If `velocity` returns an array whose shape differs from that of `q`.
        """
        if self.velocity is None:
            return np.zeros_like(q)
        return self._vector_value(self.velocity, "velocity", t, q)

    def gradient_value(self, t: float, q: np.ndarray) -> np.ndarray:
        """∇f(t, q), shape (n,) (shape validated).

        Parameters
        ----------
        t : float
            Time.
        q : ndarray, shape (n,)
            Configuration.

        Returns
        -------
        ndarray, shape (n,)
            The gradient ∂f/∂q at (t, q).

        Raises
        ------
        ValueError
            If `gradient` returns an array whose shape differs from that of `q`.
        """
        return self._vector_value(self.gradient, "gradient", t, q)

    def _vector_value(self, fn, what: str, t: float, q: np.ndarray) -> np.ndarray:
        """`fn`(t, q) of shape (n,) as q, real (the hot path checks the dtype only)."""
        try:
            raw = fn(t, q)
        except TypeError as err:
            self._reraise(err, what, t)
        out = np.asarray(raw)
        if out.dtype is not _FLOAT:
            out = real_values(raw, f"`{what}`", t, self._label)
        if out.shape != q.shape:
            raise self._bad(what, f"shape {q.shape}", f"shape {out.shape}", t)
        return out

    def normal_speed(self, t: float, q: np.ndarray, v: np.ndarray) -> float:
        """Relative normal velocity ḟ = ∇f·(q̇ − w) = ∂f/∂t + ∇f·q̇ (validated finite).

        Parameters
        ----------
        t : float
            Time.
        q : ndarray, shape (n,)
            Configuration.
        v : ndarray, shape (n,)
            Generalized velocity q̇.

        Returns
        -------
        float
            ḟ; negative when approaching the surface f = 0, positive when leaving it.

        Raises
        ------
        ValueError
            If the gradient or the surface velocity has the wrong shape, or ḟ is not finite.
        """
        grad = self.gradient_value(t, q)
        value = float(grad.dot(v) if self.velocity is None
                      else grad.dot(v - self.surface_velocity(t, q)))
        if not math.isfinite(value):
            raise self._bad("gradient` or `velocity", "finite values", f"ḟ = {value}", t)
        return value

    def tangent_value(self, t: float, q: np.ndarray) -> np.ndarray | None:
        """The tangent Jacobian T(t, q), shape (k, n), validated; None without `tangent`.

        Parameters
        ----------
        t : float
            Time.
        q : ndarray, shape (n,)
            Configuration.

        Returns
        -------
        ndarray, shape (k, n), or None
            Rows: tangent directions at the contact point (k = 1 or 2).

        Raises
        ------
        ValueError
            If `tangent` does not return a finite array of shape (n,) or (k, n), k ≤ n − 1.
        """
        if self.tangent is None:
            return None
        try:
            raw = self.tangent(t, q)
        except TypeError as err:
            self._reraise(err, "tangent", t)
        T = np.asarray(raw)
        if T.dtype is not _FLOAT:  # the hot path checks the dtype only
            T = real_values(raw, "`tangent`", t, self._label)
        if T.ndim == 1:
            T = T[None, :]
        n = q.shape[0]
        if T.ndim != 2 or T.shape[1] != n or not 1 <= T.shape[0] <= max(n - 1, 1):
            raise self._bad("tangent", f"shape ({n},) or (k, {n}) with 1 <= k <= {n - 1}",
                            f"shape {np.shape(self.tangent(t, q))}", t)
        if not np.all(np.isfinite(T)):
            raise self._bad("tangent", "finite values", T, t)
        return T

    def gamma_value(self, t: float, q: np.ndarray, v: np.ndarray, time_scale: float = 1.0
                    ) -> float:
        """γ(t, q, v) = f̈ − ∇f·q̈: from `gamma`, or by differences of `gradient`/`velocity`.

        Parameters
        ----------
        t : float
            Time.
        q, v : ndarray, shape (n,)
            Configuration and velocity q̇.
        time_scale : float
            Scale of the step of the central differences (the step is ε^(1/5)·time_scale).

        Returns
        -------
        float
            γ, so that f̈ = ∇f·q̈ + γ along the motion.

        Raises
        ------
        ValueError
            If `gamma` (or a callable it is derived from) returns a non-finite value.
        """
        if self.gamma is not None:
            try:
                raw = self.gamma(t, q, v)
            except TypeError as err:
                self._reraise(err, "gamma", t)
            value = np.asarray(raw)
            if value.dtype is not _FLOAT:  # the hot path checks the dtype only
                value = real_values(raw, "`gamma`", t, self._label)
            if value.size != 1 or not math.isfinite(float(value.reshape(()))):
                raise self._bad("gamma", "a finite scalar", value, t)
            return float(value.reshape(()))
        return float(directional_rate(self, t, q, v, time_scale))

    def check_consistency(self, t: float, q: np.ndarray, time_scale: float, *,
                          index: int | None = None) -> None:
        """Check `gradient` and `velocity` against finite differences of `gap` near (t, q).

        Two checks, each a ValueError naming the constraint when it fails:

        * ∇f against central differences of f along each coordinate axis, step
          hⱼ = 1e-6·max(1, |qⱼ|) (a wrong sign or a wrong component of the gradient lets the
          motion pass through the surface unseen);
        * ∂f/∂t (central differences in t, step 1e-6·`time_scale`) against −∇f·w at t,
          t + `time_scale`/8 and t + `time_scale`/4, so that a moving surface without
          `velocity` is caught even when it happens to be at rest at t (for a harmonic
          motion of period `time_scale`, its velocity vanishes at no two of these times).

        It costs 2n + 6 evaluations of `gap`, and is meant for the start of a run.

        Parameters
        ----------
        t : float
            Time.
        q : ndarray, shape (n,)
            Configuration.
        time_scale : float
            Time scale of the surface motion: the system's period when it has one.
        index : int, optional
            Position of the constraint in its system, for the message.

        Raises
        ------
        ValueError
            If ∇f or ∂f/∂t = −∇f·w disagrees with the finite differences of f, or if a
            callable returns a wrong shape or a non-finite value at (t, q).
        """
        label = f" {index}" if index is not None else ""
        label += f" ({self.name!r})" if self.name else ""
        self._check_gradient(t, q, self.gradient_value(t, q), label)
        for k, shift in enumerate((0.0, time_scale / 8, time_scale / 4)):
            self._check_time_derivative(t + shift, q, time_scale, label, required=k == 0)

    def _check_gradient(self, t, q, grad, label):
        """∇f against central differences of f along the coordinate axes."""
        n = q.shape[0]
        fd, noise = np.empty(n), np.empty(n)
        for j in range(n):
            h = 1e-6 * max(1.0, abs(q[j]))
            qp, qm = q.copy(), q.copy()
            qp[j] += h
            qm[j] -= h
            fp, fm = self.gap_value(t, qp), self.gap_value(t, qm)
            fd[j] = (fp - fm) / (qp[j] - qm[j])
            # round-off of the two gaps (the truncation error h²·f‴/6 is far below the bound)
            noise[j] = 16 * np.finfo(float).eps * max(abs(fp), abs(fm)) / (qp[j] - qm[j])
        scale = max(np.max(np.abs(fd)), np.max(np.abs(grad)))
        if np.any(np.abs(fd - grad) > 1e-4 * scale + noise):
            raise ValueError(
                f"`gradient` of constraint{label} disagrees with the finite differences of "
                f"`gap` at t={t:.17g}, q={_fmt(q)}: gradient = {_fmt(grad)}, differences = "
                f"{_fmt(fd)}; `gradient(t, q)` must return ∂f/∂q (check its sign).")

    def _check_time_derivative(self, t, q, time_scale, label, *, required):
        """∂f/∂t (central difference) must equal −∇f·w: a moving surface needs `velocity`.

        Away from the start time (not `required`) a non-finite gap skips the check.
        """
        tp, tm = t + 1e-6 * time_scale, t - 1e-6 * time_scale
        try:
            fp, fm = self.gap_value(tp, q), self.gap_value(tm, q)
            grad, w = self.gradient_value(t, q), self.surface_velocity(t, q)
        except ValueError:
            if required:
                raise
            return
        dt = tp - tm
        if abs(dt - 2e-6 * time_scale) > 2e-9 * time_scale:  # |t| too large to resolve the step
            return
        dfdt = (fp - fm) / dt
        claimed = -float(grad @ w) + 0.0  # no −0
        noise = 16 * np.finfo(float).eps * max(abs(fp), abs(fm)) / dt  # round-off of the gaps
        if abs(dfdt - claimed) > 1e-5 * (abs(dfdt) + abs(claimed)) + 1e-8 * (
                1.0 + np.linalg.norm(grad)) + noise:
            raise ValueError(
                f"constraint{label}: ∂f/∂t = {dfdt:.6g} (by finite differences) but "
                f"−∇f·velocity = {claimed:.6g} at t={t:.17g}; a moving surface needs "
                "`velocity(t, q)`, its generalized velocity w with ∂f/∂t = −∇f·w.")

    def sample(self, t: np.ndarray, Q: np.ndarray, V: np.ndarray | None = None):
        """Gap (and relative normal speed when V is given) at m sample points, validated.

        Parameters
        ----------
        t : ndarray, shape (m,)
        Q, V : ndarray, shape (m, n)

        Returns
        -------
        f : ndarray, shape (m,)
        fdot : ndarray, shape (m,), only when V is given
        """
        if not self.vectorized:
            f = np.array([self.gap_value(tj, qj) for tj, qj in zip(t, Q)])
            if V is None:
                return f
            return f, np.array([self.normal_speed(tj, qj, vj) for tj, qj, vj in zip(t, Q, V)])
        f = self._vectorized_call("gap", t, Q)
        if f.shape != t.shape or not math.isfinite(np.add.reduce(f)):
            raise self._bad("gap", f"finite values of shape {t.shape} (vectorized)",
                            f"{f!r}", t)
        if V is None:
            return f
        shape = Q.T.shape
        G = self._vectorized_call("gradient", t, Q)
        W = None if self.velocity is None else self._vectorized_call("velocity", t, Q)
        for what, arr in (("gradient", G), ("velocity", W)):
            if arr is not None and arr.ndim and arr.shape != shape:
                raise self._bad(what, f"shape {shape} (vectorized)", f"shape {arr.shape}", t)
        terms = G * (V.T if W is None else V.T - W)
        fdot = terms[0] if shape[0] == 1 else np.add.reduce(terms, axis=0)
        if not math.isfinite(np.add.reduce(fdot)):
            raise self._bad("gradient` or `velocity", f"finite arrays of shape {Q.T.shape} "
                            "(vectorized)", f"ḟ = {fdot!r}", t)
        return f, fdot


_H5 = np.finfo(float).eps ** 0.2


def directional_rate(c: Constraint, t: float, q: np.ndarray, v: np.ndarray, time_scale: float,
                     rows=None):
    """d/ds J(t+s, q+sv)(v − w(t+s, q+sv)) at s = 0, v held fixed (4th-order differences).

    J is the gradient (the default) or the given `rows(t, q)`, shape (k, n). For J = ∇f this
    is γ of ``f̈ = ∇f·q̈ + γ``; for tangent rows it is the same term of the slip acceleration.
    """
    h = _H5 * time_scale
    J = c.gradient_value if rows is None else rows

    def phi(s):
        ts, qs = t + s, q + s * v
        return J(ts, qs) @ (v - c.surface_velocity(ts, qs))
    return (8.0 * (phi(h) - phi(-h)) - (phi(2 * h) - phi(-2 * h))) / (12.0 * h)


@dataclass(frozen=True)
class MechanicalSystem:
    """A mechanical system A(q) q̈ = F(t, q, q̇) with unilateral constraints.

    Parameters
    ----------
    mass : array_like, shape (n, n), or callable ``mass(t, q) -> ndarray, shape (n, n)``
        Mass matrix A (symmetric positive definite). A callable is validated in full
        (finite, shape (n, n), symmetric, positive definite) at the start of a run, at
        impacts and wherever the library needs A itself; between them, on the hot path of
        :meth:`acceleration`, only its dtype, shape and Cholesky factorization are checked
        (a loss of positive definiteness, or a non-finite value, then raises the full
        check's error). With one degree of freedom (n = 1) a positive scalar, or a callable
        returning one, stands for the 1×1 matrix.
    force : callable ``force(t, q, v) -> ndarray, shape (n,)``
        Generalized force F, gyroscopic (Christoffel) terms included by the user.
    constraints : sequence of Constraint
        Unilateral constraints f_i(t, q) ≥ 0.
    period : float, optional
        Period of the explicit time dependence (forcing, moving surfaces); used by return
        maps (stroboscopic sections, phases modulo the period).
    field_jacobian : callable ``field_jacobian(t, y) -> ndarray, shape (2n, 2n)``, optional
        The exact Jacobian ∂ẏ/∂y of :meth:`vector_field` (y = (q, v), ẏ = (v, A⁻¹F)), with
        solve_ivp's `jac` signature. The variational equations of return maps use it instead
        of central differences of the acceleration in (q, v) (the ∂/∂t column stays a central
        difference). Default (None): differences. :func:`hybrid.symbolic.lagrangian_system`
        fills it.
    """

    mass: npt.ArrayLike | Callable[[float, np.ndarray], npt.ArrayLike]
    force: Callable[[float, np.ndarray, np.ndarray], npt.ArrayLike]
    constraints: Sequence[Constraint] = ()
    period: float | None = None
    field_jacobian: Callable[[float, np.ndarray], npt.ArrayLike] | None = None
    #: Cholesky factor and inverse of a constant `mass` (None when `mass` is a callable)
    _L: np.ndarray | None = field(init=False, repr=False, compare=False)
    _Ainv: np.ndarray | None = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        if callable(self.mass):
            check_callable(self.mass, "mass", "mass(t, q)")
            object.__setattr__(self, "_L", None)
            object.__setattr__(self, "_Ainv", None)
        else:
            mass = self.mass
            if np.ndim(mass) == 0:  # one degree of freedom: the 1×1 matrix
                check_real(mass, "mass", "a matrix of real numbers (or, for one degree of "
                           "freedom, a positive number)")
                mass = [[check_positive(mass, "mass")]]
            A = real_values(mass, "`mass`", returned=False)
            L = check_mass_matrix(A)
            A = np.asarray(A, dtype=float)
            object.__setattr__(self, "mass", A)
            object.__setattr__(self, "_L", L)
            object.__setattr__(self, "_Ainv", np.linalg.inv(A))
        check_callable(self.force, "force", "force(t, q, v)")
        if isinstance(self.constraints, Constraint):
            object.__setattr__(self, "constraints", (self.constraints,))
        try:
            cons = tuple(self.constraints)
        except TypeError:
            raise ValueError("`constraints` must be a sequence of hybrid.Constraint; "
                             f"got {self.constraints!r}.") from None
        for i, c in enumerate(cons):
            if not isinstance(c, Constraint):
                raise ValueError(f"`constraints[{i}]` must be a hybrid.Constraint; "
                                 f"got {type(c).__name__}.")
        object.__setattr__(self, "constraints", cons)
        if self.period is not None:
            object.__setattr__(self, "period", check_positive(self.period, "period"))
        check_callable(self.field_jacobian, "field_jacobian", "field_jacobian(t, y)",
                       optional=True)

    @property
    def dim(self) -> int | None:
        """Number of degrees of freedom n, or None when `mass` is a callable."""
        return None if self._L is None else self._L.shape[0]

    def mass_matrix(self, t: float, q: np.ndarray) -> np.ndarray:
        """A(t, q), validated: shape (n, n), symmetric, positive definite.

        Parameters
        ----------
        t : float
            Time.
        q : ndarray, shape (n,)
            Configuration.

        Returns
        -------
        ndarray, shape (n, n)
            The mass matrix (the constant matrix itself when `mass` is not a callable).

        Raises
        ------
        ValueError
            If a callable `mass` returns a matrix that is not finite, of shape (n, n),
            symmetric and positive definite.
        """
        if self._L is not None:
            return cast(np.ndarray, self.mass)  # a float array after __post_init__
        return self._evaluate_mass(t, q)[0]

    def cholesky(self, t: float, q: np.ndarray) -> np.ndarray:
        """Lower Cholesky factor of A(t, q) (validated).

        Parameters
        ----------
        t : float
            Time.
        q : ndarray, shape (n,)
            Configuration.

        Returns
        -------
        L : ndarray, shape (n, n)
            Lower-triangular factor with ``A(t, q) = L Lᵀ`` (cached when `mass` is constant).

        Raises
        ------
        ValueError
            If a callable `mass` returns a matrix that is not finite, of shape (n, n),
            symmetric and positive definite.
        """
        return self._L if self._L is not None else self._evaluate_mass(t, q)[1]

    def _call_mass(self, t: float, q: np.ndarray):
        """What a callable `mass` returns at (t, q), its errors re-raised naming it."""
        # _L is None; the type as a string: evaluating Callable[...] costs a µs per call
        mass = cast("Callable[[float, np.ndarray], npt.ArrayLike]", self.mass)
        try:
            return mass(t, q)
        except (TypeError, ValueError) as err:
            # a signature that cannot be inspected is checked here too: the message says how
            raise ValueError(f"`mass` raised {type(err).__name__} when called as mass(t, q) at "
                             f"t={t:.17g}: {err}") from err

    def _evaluate_mass(self, t: float, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(A, L) of a callable `mass` at (t, q), validated (a scalar is 1×1 when n = 1)."""
        A = real_values(self._call_mass(t, q), "`mass`", t)
        if A.ndim == 0 and q.shape == (1,):  # one degree of freedom: the 1×1 matrix
            A = A.reshape(1, 1)
        return A, check_mass_matrix(A, q.shape[0], where=lambda: f" at t={t:.17g}, q={_fmt(q)}")

    def generalized_force(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """F(t, q, v), validated: shape (n,), finite.

        Parameters
        ----------
        t : float
            Time.
        q : ndarray, shape (n,)
            Configuration.
        v : ndarray, shape (n,)
            Generalized velocity q̇.

        Returns
        -------
        F : ndarray, shape (n,)
            The generalized force.

        Raises
        ------
        ValueError
            If `force` returns an array whose shape differs from that of `q`, complex or
            non-finite values.
        """
        try:
            raw = self.force(t, q, v)
        except TypeError as err:
            reraise_call_error(err, self.force, "force", "force(t, q, v)", t)
        return self._checked_force(raw, t, q, v)

    def _checked_force(self, raw, t, q, v) -> np.ndarray:
        """What `force` returned at (t, q, v), validated: a finite float array of shape (n,)."""
        F = real_values(raw, "`force`", t)
        if F.shape != q.shape:
            raise ValueError(f"`force` must return shape {q.shape}; got shape {F.shape} "
                             f"at t={t:.17g}.")
        if not np.all(np.isfinite(F)):
            raise ValueError(f"`force` returned a non-finite value at t={t:.17g}, "
                             f"q={_fmt(q)}, v={_fmt(v)}.")
        return F

    def acceleration(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """q̈ = A(q)⁻¹ F(t, q, v), shape (n,).

        Parameters
        ----------
        t : float
            Time.
        q : ndarray, shape (n,)
            Configuration.
        v : ndarray, shape (n,)
            Generalized velocity q̇.

        Returns
        -------
        ndarray, shape (n,)
            The free-flight acceleration q̈.

        Raises
        ------
        ValueError
            If the force (or a callable mass matrix) fails validation, see
            :meth:`generalized_force` and :meth:`cholesky`.
        """
        F = np.asarray(self.force(t, q, v))
        if F.dtype is _FLOAT and F.shape == q.shape:
            if self._Ainv is None:
                acc = self._solve_mass(t, q, F)
                if acc is not None:
                    return acc
            else:
                acc = self._Ainv.dot(F)
                # finite exactly when F is (an overflow aside, which the full check passes)
                if math.isfinite(acc.dot(acc)):
                    return acc
        # a cheap check failed: the full checks, in their order, raise the detailed error
        F = self._checked_force(F, t, q, v)
        if self._Ainv is not None:
            return self._Ainv.dot(F)
        return dpotrs(self.cholesky(t, q), F, lower=1)[0]

    def _solve_mass(self, t: float, q: np.ndarray, F: np.ndarray) -> np.ndarray | None:
        """A(t, q)⁻¹F for a callable `mass` by one Cholesky factorization, checked cheaply.

        The hot path of :meth:`acceleration`: A must be a float array of shape (n, n) (or a
        float scalar when n = 1) whose lower triangle LAPACK's ``posv`` factors, A = LLᵀ,
        and solves with (a matrix that is not positive definite fails there); every entry of
        A, and the solution (so F), must be finite. Returns None when a check fails (an
        overflow too, which the full checks pass): :meth:`acceleration` then runs the full
        checks, which raise the detailed error; the symmetry of A is theirs alone, at the
        start of a run and at impacts (:meth:`cholesky`).
        """
        A = np.asarray(self._call_mass(t, q))
        n = q.shape[0]
        if A.dtype is not _FLOAT:
            return None
        if A.shape != (n, n):
            if A.ndim or n != 1:
                return None
            A = A.reshape(1, 1)  # one degree of freedom: the 1×1 matrix
        if not all_finite(A):
            return None
        x, info = dposv(A, F, lower=1)[1:]
        return None if info or not math.isfinite(x.dot(x)) else x

    def vector_field(self, t: float, y: np.ndarray) -> np.ndarray:
        """First-order form ẏ = (v, A⁻¹F) for y = (q, v), shape (2n,).

        Parameters
        ----------
        t : float
            Time.
        y : ndarray, shape (2n,)
            State, configuration q followed by velocity v.

        Returns
        -------
        ndarray, shape (2n,)
            ẏ = (v, q̈).

        Raises
        ------
        ValueError
            As :meth:`acceleration`.
        """
        n = y.shape[0] // 2
        q, v = y[:n], y[n:]
        if self._Ainv is None:
            return np.concatenate((v, self.acceleration(t, q, v)))
        # constant mass (the fast path of every solver stage): acceleration() inlined
        F = np.asarray(self.force(t, q, v))
        if F.dtype is _FLOAT and F.shape == q.shape:
            acc = self._Ainv.dot(F)
            if math.isfinite(acc.dot(acc)):  # finite when F is (an overflow: checked below)
                return np.concatenate((v, acc))
        return np.concatenate((v, self._Ainv.dot(self._checked_force(F, t, q, v))))

    def field_jacobian_value(self, t: float, y: np.ndarray) -> np.ndarray | None:
        """∂ẏ/∂y from `field_jacobian`, validated: shape (2n, 2n), finite; None without it.

        Parameters
        ----------
        t : float
            Time.
        y : ndarray, shape (2n,)
            State, configuration q followed by velocity v.

        Returns
        -------
        ndarray, shape (2n, 2n), or None
            The Jacobian of :meth:`vector_field` at (t, y); None when `field_jacobian` is None.

        Raises
        ------
        ValueError
            If `field_jacobian` returns a wrong shape or a non-finite value.
        """
        if self.field_jacobian is None:
            return None
        try:
            raw = self.field_jacobian(t, y)
        except TypeError as err:
            reraise_call_error(err, self.field_jacobian, "field_jacobian",
                               "field_jacobian(t, y)", t)
        D = real_values(raw, "`field_jacobian`", t)
        m = y.shape[0]
        if D.shape != (m, m):
            raise ValueError(f"`field_jacobian` must return shape ({m}, {m}); got shape "
                             f"{D.shape} at t={t:.17g}.")
        if not math.isfinite(D.sum()):
            raise ValueError(f"`field_jacobian` returned a non-finite value at t={t:.17g}, "
                             f"y={_fmt(y)}.")
        return D

    def kinetic_energy(self, t: float, q, v) -> float:
        """T = ½ vᵀ A(q) v.

        Parameters
        ----------
        t : float
            Time.
        q : array_like, shape (n,)
            Configuration.
        v : array_like, shape (n,)
            Generalized velocity q̇.

        Returns
        -------
        float
            The kinetic energy T ≥ 0.

        Raises
        ------
        ValueError
            If a callable `mass` fails validation, see :meth:`mass_matrix`.
        """
        v = np.asarray(v, dtype=float)
        return 0.5 * float(v @ self.mass_matrix(t, np.asarray(q, dtype=float)) @ v)

    def validate_state(self, t: float, q, v) -> tuple[np.ndarray, np.ndarray]:
        """Check a state (q, v) against the model: shapes, finiteness, A, F, constraints.

        Parameters
        ----------
        t : float
            Time of the state.
        q : array_like, shape (n,)
            Configuration; must satisfy every constraint, f_i(t, q) ≥ 0 up to round-off:
            f_i ≥ −:func:`gap_floor`.
        v : array_like, shape (n,)
            Generalized velocity q̇.

        Returns
        -------
        q, v : ndarray, shape (n,)
            The state as finite float arrays.

        Raises
        ------
        ValueError
            If `q` or `v` has the wrong shape or is not finite; if the mass matrix or the
            force fails validation at (t, q, v); or if a constraint's `gradient` or
            ∂f/∂t = −∇f·w disagrees with the finite differences of its `gap` (see
            :meth:`Constraint.check_consistency`).
        StartError
            If `q` violates a constraint beyond its round-off floor (a ValueError too).
        """
        q = check_vector(q, "q0", self.dim)
        n = q.shape[0]
        v = check_vector(v, "v0", n)
        self.cholesky(t, q)
        self.generalized_force(t, q, v)
        time_scale = self.period if self.period is not None else max(1.0, abs(t))
        for i, c in enumerate(self.constraints):
            gap = c.gap_value(t, q)
            # a start on the surface up to round-off (e.g. a recorded impact point) is allowed
            floor = gap_floor(gap, c.gradient_value(t, q), c.surface_velocity(t, q), t, q)
            if gap < -floor:
                label = f"{i} ({c.name!r})" if c.name else f"{i}"
                raise StartError(f"`q0` violates constraint {label}: gap = {gap:.6g} < 0 at "
                                 f"t={t:.17g}, beyond its round-off floor {floor:.3g}; start "
                                 "on the admissible side (gap >= 0).")
            c.check_consistency(t, q, time_scale, index=i)
        return q, v
