"""How time passes between impacts: the flow interface.

A :class:`Flow` starts a *stepper* on the smooth dynamics ẏ = (v, A⁻¹F) from a state y = (q, v).
A stepper follows scipy's :class:`~scipy.integrate.OdeSolver` protocol: attributes ``t``,
``t_old``, ``y``, ``status`` ("running", "finished", "failed"), and methods ``step()`` (returns
None or a failure message) and ``dense_output()`` (a callable ``sol(t)``, vectorized over t,
returning shape (2n,) or (2n, k)). The engine needs nothing else, so a closed-form flow (a
parabola, a linear oscillator) plugs in by returning its own stepper.
"""

from __future__ import annotations

import weakref
from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.integrate import BDF, DOP853, LSODA, RK23, RK45, OdeSolver, Radau

from ._errors import FlowModelError
from ._validate import check_bool, check_positive

try:  # the classes of scipy's explicit Runge–Kutta dense outputs (see step_interpolant)
    from scipy.integrate._ivp.rk import Dop853DenseOutput, RkDenseOutput
except ImportError:  # pragma: no cover - another scipy layout: its own interpolants are used
    Dop853DenseOutput = RkDenseOutput = None

__all__ = ["Flow", "NumericFlow", "ParabolicFlow", "step_interpolant"]

# Degree of each scipy method's dense-output polynomial (exactly representable by the
# engine's piecewise Chebyshev storage with degree + 1 samples).
_DENSE_DEGREE = {"RK23": 3, "RK45": 4, "DOP853": 7, "Radau": 3, "BDF": 5, "LSODA": 12}
_MIN_SAMPLES = 8
#: the vector field each scipy solver started by a NumericFlow integrates (scipy wraps the
#: function it is given, so the solver's own attributes cannot tell which field it runs)
_FIELD_OF: weakref.WeakKeyDictionary[OdeSolver, Any] = weakref.WeakKeyDictionary()
#: the solve_ivp methods by name (scipy's public solver classes)
METHODS: dict[str, type[OdeSolver]] = {"RK23": RK23, "RK45": RK45, "DOP853": DOP853,
                                       "Radau": Radau, "BDF": BDF, "LSODA": LSODA}


class Flow(ABC):
    """Base class of flows between impacts (template :meth:`start`, hook :meth:`_start`)."""

    #: samples per step for the guard check and dense storage (Chebyshev–Lobatto points)
    samples: int = _MIN_SAMPLES
    #: degree of the stepper's dense output when it is a polynomial in t (then only that
    #: many + 1 Chebyshev coefficients are stored per step); None: not a polynomial
    dense_degree: int | None = None

    def start(self, system, t0: float, y0: np.ndarray, t_bound: float,
              first_step: float | None = None):
        """Start a stepper at (t0, y0) that stops at `t_bound`.

        Parameters
        ----------
        system : MechanicalSystem
        t0 : float
        y0 : ndarray, shape (2n,)
            State (q, v).
        t_bound : float
            Final time, > t0.
        first_step : float, optional
            A step-size hint (the engine passes the last step before a restart); clipped to
            ``t_bound - t0`` and ignored when not positive.

        Returns
        -------
        stepper
            An object following scipy's :class:`~scipy.integrate.OdeSolver` protocol (see
            the module docstring), positioned at t0.

        Raises
        ------
        ValueError
            If `t_bound` does not exceed `t0`.
        """
        if not t_bound > t0:
            raise ValueError(f"`t_bound` must exceed t0={t0!r}; got {t_bound!r}.")
        if first_step is not None:
            first_step = min(float(first_step), t_bound - t0)
            if not first_step > 0:
                first_step = None
        return self._start(system, float(t0), np.asarray(y0, dtype=float), float(t_bound),
                           first_step)

    def restart(self, stepper, system, t0: float, y0: np.ndarray, t_bound: float,
                first_step: float | None = None):
        """A stepper from (t0, y0) after a reset; `stepper` is the one that ran before.

        The default starts a new one; flows may reuse `stepper` when that is exactly
        equivalent and cheaper.

        Parameters
        ----------
        stepper : OdeSolver-like
            The stepper of the flight that ended at the reset.
        system : MechanicalSystem
        t0 : float
            Time of the reset.
        y0 : ndarray, shape (2n,)
            Post-reset state (q, v).
        t_bound : float
            Final time, > t0.
        first_step : float, optional
            A step-size hint (the engine passes the last step before the reset).

        Returns
        -------
        stepper
            An OdeSolver-like stepper positioned at (t0, y0).

        Raises
        ------
        ValueError
            If `t_bound` does not exceed `t0`.
        """
        return self.start(system, t0, y0, t_bound, first_step)

    def exact_flight(self, system, t: float, q: np.ndarray, v: np.ndarray):
        """The free flight from (t, q, v) in closed form, or None (the default: numerical).

        A flow that knows its solution returns an object with ``t``, ``q`` and the methods
        ``at(tau)`` (times (S,), configurations and velocities (S, n) at the flight times
        `tau`, shape (S,)), ``state(tau)`` ((q, v) at one flight time), ``position(tau)`` (q
        there), ``pieces(tau)`` (dense pieces (a, b, Chebyshev coefficients of (q, v))
        covering [t, t + tau]) and ``check(system, t, q, v)`` (the system's A⁻¹F there,
        a ValueError when it is not the flow's model);
        :func:`~hybrid.simulate` then finds the crossings of such flights itself instead of
        stepping them (:mod:`hybrid._exact`).

        Parameters
        ----------
        system : MechanicalSystem
        t : float
        q, v : ndarray, shape (n,)

        Returns
        -------
        object or None
        """
        return None

    def sample_step(self, system) -> float:
        """The longest time between two samples of a flight that resolves the flow's own time.

        inf (the default): none beyond `max_step` and the system's period.

        Parameters
        ----------
        system : MechanicalSystem

        Returns
        -------
        float
        """
        return np.inf

    def contact_flow(self) -> Flow:
        """The flow that integrates the phases in contact (the mode's constrained field).

        The default is this flow itself; a closed-form flow whose solution holds only for
        the free motion returns a numerical one.

        Returns
        -------
        Flow
        """
        return self

    @abstractmethod
    def _start(self, system, t0: float, y0: np.ndarray, t_bound: float,
               first_step: float | None):
        """Hook: return an OdeSolver-like stepper."""


@dataclass(frozen=True)
class NumericFlow(Flow):
    """Numerical flow with any scipy ``solve_ivp`` method.

    Parameters
    ----------
    method : str or OdeSolver subclass
        "DOP853" (default), "RK45", "RK23", "Radau", "BDF", "LSODA" or a custom OdeSolver.
    rtol, atol : float
        Tolerances passed to the solver.
    max_step : float
        Largest step (default: unbounded).
    options : dict
        Further keyword arguments for the solver.
    compiled : bool
        With method "DOP853" or "RK45", no `options`, the ``fast`` extra (numba) installed
        and a system with a constant mass matrix and one Newton constraint whose callables
        and force numba compiles, :func:`~hybrid.simulate` runs the plain stretches of a long
        run in the compiled kernel of :mod:`hybrid._compiled_numeric` (the same method, step
        control and tolerances); False: always the engine on scipy's solver.

    Notes
    -----
    The implicit methods (Radau, BDF, LSODA) get the system's exact ``field_jacobian`` (when
    it has one, e.g. from :mod:`hybrid.symbolic`) as their ``jac``, unless `options` gives one;
    without it they difference the vector field.
    """

    method: str | type[OdeSolver] = "DOP853"
    rtol: float = 1e-10
    atol: float = 1e-12
    max_step: float = np.inf
    options: dict[str, Any] = field(default_factory=dict, hash=False)
    compiled: bool = True

    def __post_init__(self):
        object.__setattr__(self, "compiled", check_bool(self.compiled, "compiled"))
        m = self.method
        if isinstance(m, str):
            if m not in METHODS:
                raise ValueError(f"`method` must be one of {sorted(METHODS)} or an OdeSolver "
                                 f"subclass; got {m!r}.")
        elif not (isinstance(m, type) and issubclass(m, OdeSolver)):
            raise ValueError(f"`method` must be a solve_ivp method name or an OdeSolver "
                             f"subclass; got {m!r}.")
        for name in ("rtol", "atol"):
            object.__setattr__(self, name, check_positive(getattr(self, name), name))
        object.__setattr__(self, "max_step",
                           check_positive(self.max_step, "max_step", allow_inf=True))

    @property
    def dense_degree(self) -> int | None:  # type: ignore[override]
        name = self.method if isinstance(self.method, str) else self.method.__name__
        return _DENSE_DEGREE.get(name)

    @property
    def samples(self) -> int:  # type: ignore[override]
        return max(_MIN_SAMPLES, (self.dense_degree or 7) + 1)

    def restart(self, stepper, system, t0, y0, t_bound, first_step=None):
        """Reuse a scipy explicit Runge–Kutta solver: its whole state is (t, y, f, h) and
        resetting it is what constructing it with `first_step` does, without the overhead
        (about 10% of the cost of an impact on the vibrating table).

        Other steppers, or a call without `first_step` or with a different `t_bound` or
        system, start a new solver as :meth:`Flow.start`.

        Parameters
        ----------
        stepper : OdeSolver-like
            The stepper of the flight that ended at the reset; modified in place and
            returned when it is reused.
        system : MechanicalSystem
        t0 : float
            Time of the reset.
        y0 : ndarray, shape (2n,)
            Post-reset state (q, v); copied.
        t_bound : float
            Final time, > t0.
        first_step : float, optional
            First step size, clipped to ``t_bound - t0`` and `max_step`.

        Returns
        -------
        OdeSolver
            A running scipy solver positioned at (t0, y0).

        Raises
        ------
        ValueError
            If a new solver is started and `t_bound` does not exceed `t0`.
        """
        if (type(stepper) in (RK23, RK45, DOP853) and first_step is not None
                and stepper.t_bound == t_bound and _FIELD_OF.get(stepper) == system.vector_field
                and t_bound > t0):
            y0 = np.array(y0, dtype=float)
            stepper.t, stepper.y, stepper.t_old, stepper.y_old = float(t0), y0, None, None
            stepper.f = stepper.fun(stepper.t, y0)
            stepper.h_abs = min(float(first_step), t_bound - t0, stepper.max_step)
            stepper.h_previous = None
            stepper.status = "running"
            return stepper
        return self.start(system, t0, y0, t_bound, first_step)

    def _start(self, system, t0, y0, t_bound, first_step):
        solver = METHODS[self.method] if isinstance(self.method, str) else self.method
        options = dict(self.options)
        lsoda = solver is METHODS["LSODA"]
        if first_step is not None and "first_step" not in options and not lsoda:
            options["first_step"] = min(first_step, self.max_step)
        if (solver in (Radau, BDF, LSODA) and "jac" not in options
                and getattr(system, "field_jacobian", None) is not None):
            options["jac"] = system.field_jacobian_value  # the exact ∂ẏ/∂y (implicit methods)
        stepper = solver(system.vector_field, t0, y0, t_bound, rtol=self.rtol, atol=self.atol,
                         max_step=self.max_step, vectorized=False, **options)
        _FIELD_OF[stepper] = system.vector_field
        return stepper


class _StepPolynomial:
    """The dense output of one explicit Runge–Kutta step, y(t) = y_old + Σₖ cₖ bₖ(x).

    x = (t − t_old)/h and bₖ(x) = Πⱼ≤ₖ pⱼ(x) with pⱼ = x, or 1 − x at the odd j when
    `alternating` (DOP853's basis x, x(1−x), x²(1−x), ...; RK23/RK45's is x, x², x³, ...).
    Evaluating it costs one matrix product (scipy's own evaluation, a Horner-like loop of
    array operations, costs about ten times more at the 15 samples of a guard piece); the
    values agree with scipy's to round-off.
    """

    __slots__ = ("t_old", "t", "h", "y_old", "coef", "alternating")

    def __init__(self, t_old, t, y_old, coef, alternating):
        self.t_old, self.t, self.h = t_old, t, t - t_old
        self.y_old, self.coef, self.alternating = y_old, coef, alternating

    def __call__(self, t):
        """The state at `t`: shape (d,) for a scalar `t`, (d, k) for an array of k times."""
        t = np.asarray(t, dtype=float)
        if t.ndim == 0:
            x = (float(t) - self.t_old) / self.h
            basis, p = [], 1.0
            for k in range(self.coef.shape[0]):
                p *= 1.0 - x if self.alternating and k % 2 else x
                basis.append(p)
            return np.dot(basis, self.coef) + self.y_old
        x = (t - self.t_old) / self.h
        factors = np.empty((x.shape[0], self.coef.shape[0]))
        factors[:] = x[:, None]
        if self.alternating:
            factors[:, 1::2] = 1.0 - x[:, None]
        return (factors.cumprod(axis=1) @ self.coef + self.y_old).T


def step_interpolant(sol):
    """The interpolant of one solver step, `sol` itself or an equivalent faster one.

    scipy's dense outputs of DOP853, RK45 and RK23 become a :class:`_StepPolynomial` with
    their coefficients (the same polynomial, evaluated to round-off alike); any other
    interpolant (other methods, closed-form flows) is returned as it is.

    Parameters
    ----------
    sol : callable
        ``stepper.dense_output()``.

    Returns
    -------
    callable
        ``sol(t)``, shape (d,) for a scalar t and (d, k) for k times.
    """
    kind = type(sol)
    if kind is Dop853DenseOutput:  # y_old + F₀x + F₁x(1−x) + F₂x²(1−x) + ... (7 terms)
        return _StepPolynomial(sol.t_old, sol.t, sol.y_old, sol.F, True)
    if kind is RkDenseOutput:  # y_old + h Σₖ Qₖ xᵏ⁺¹
        return _StepPolynomial(sol.t_old, sol.t, sol.y_old, sol.h * sol.Q.T, False)
    return sol


class ClosedFormFlow(Flow):
    """A flow whose free flights are known in closed form (:meth:`Flow.exact_flight`).

    Its phases in contact, a constrained motion it does not describe, go to a
    :class:`NumericFlow` with the same `max_step`.
    """

    max_step: float

    def contact_flow(self) -> Flow:
        """`NumericFlow` with the same `max_step`: a constrained motion is another system.

        Returns
        -------
        NumericFlow
        """
        return NumericFlow(max_step=self.max_step)


@dataclass(frozen=True)
class ParabolicFlow(ClosedFormFlow):
    """Closed-form flow for a constant acceleration (e.g. a particle under gravity).

    Between impacts q(t) = q₀ + v₀ τ + a τ²/2 exactly, with a = A⁻¹F evaluated once at the start
    of each flight; valid when A is constant and F does not depend on (t, q, v) during a flight.
    :func:`~hybrid.simulate` finds the crossings of these flights itself (:meth:`exact_flight`,
    :mod:`hybrid._exact`), sampling them every `max_step` (or period/16 of a forced system):
    take max_step ≲ period/16 of a vibrating surface, or the time scale of the constraints.

    Parameters
    ----------
    max_step : float
        Longest time between two samples of a flight (a step when the engine steps it).
    compiled : bool
        Run the plain stretches of a run (one constraint with a Newton law, callables that
        numba compiles) in the compiled kernel of :mod:`hybrid._compiled` when the ``fast``
        extra (numba) is installed; False: always in Python. Same impacts either way, to
        round-off.
    """

    max_step: float = np.inf
    compiled: bool = True
    dense_degree = 2

    def __post_init__(self):
        object.__setattr__(self, "max_step",
                           check_positive(self.max_step, "max_step", allow_inf=True))
        object.__setattr__(self, "compiled", check_bool(self.compiled, "compiled"))


    def exact_flight(self, system, t, q, v):
        """The parabola q + vτ + aτ²/2 from (t, q, v), a = A⁻¹F(t, q, v).

        Returns
        -------
        Parabola or None
            None for a callable mass matrix (the engine then raises the stepper's error).
        """
        if system.dim is None:
            return None
        from ._exact import Parabola

        return Parabola(t, q, v, system.acceleration(t, q, v))

    def _start(self, system, t0, y0, t_bound, first_step):
        if system.dim is None:
            raise ValueError("ParabolicFlow needs a constant `mass` matrix; got a callable "
                             "(use NumericFlow).")
        n = y0.shape[0] // 2
        acc = system.acceleration(t0, y0[:n], y0[n:])
        return _ParabolicStepper(system, t0, y0, acc, t_bound, self.max_step)


def check_constant_acceleration(a, acc, t0: float, t: float) -> None:
    """ParabolicFlow's condition: A⁻¹F at t (`acc`) is the flight's `a` to 1e-12 (relative).

    Raises
    ------
    FlowModelError
        When it is not, naming both values and the flight's interval [t0, t].
    """
    if (acc == a).all() or float(np.max(np.abs(acc - a) - 1e-12 * np.abs(a))) <= (
            1e-12 * float(np.max(np.abs(a)))):
        return
    raise FlowModelError(f"ParabolicFlow needs a constant acceleration A⁻¹F; it changed from "
                         f"{a} to {acc} over [{t0:.17g}, {t:.17g}] (use NumericFlow).")


class _ParabolicStepper:
    """OdeSolver-like stepper of :class:`ParabolicFlow`."""

    def __init__(self, system, t0, y0, acc, t_bound, max_step):
        self.system = system
        self.t0, self.y0, self.acc = t0, y0.copy(), acc
        self.n = acc.shape[0]
        self.t_old, self.t, self.y = None, t0, y0.copy()
        self.t_bound, self.max_step = t_bound, max_step
        self.status = "running"

    def _state(self, t):
        tau = np.asarray(t, dtype=float) - self.t0
        q0, v0 = self.y0[: self.n], self.y0[self.n:]
        tt = tau[..., None] if tau.ndim else tau
        q = q0 + v0 * tt + 0.5 * self.acc * tt * tt
        v = v0 + self.acc * tt
        return np.concatenate((q, v), axis=-1)

    def step(self):
        self.t_old = self.t
        self.t = min(self.t + self.max_step, self.t_bound)
        self.y = self._state(self.t)
        acc = self.system.acceleration(self.t, self.y[: self.n], self.y[self.n:])
        check_constant_acceleration(self.acc, acc, self.t_old, self.t)
        if self.t >= self.t_bound:
            self.status = "finished"
        return None

    def dense_output(self):
        def sol(t):
            return self._state(t).T
        return sol
