"""The closed-form flow of a linear system with harmonic forcing: :class:`LinearFlow`.

A q̈ + C q̇ + K q = F₀ + Σₖ (aₖ cos ωₖt + bₖ sin ωₖt), A constant (the system's mass matrix):
in first-order form y = (q, q̇), ẏ = M y + g(t) with M = [[0, I], [−A⁻¹K, −A⁻¹C]], and the
flight from y(t₀) is, exactly,

    y(t₀ + τ) = y_p(t₀ + τ) + V e^{Λτ} V⁻¹ (y(t₀) − y_p(t₀)),

M = V Λ V⁻¹ its eigendecomposition, y_p the periodic particular solution: −M⁻¹ g₀ for the
constant term, Re[(iωₖ − M)⁻¹ ĝₖ e^{iωₖt}] for each harmonic (ĝₖ = (0, A⁻¹(aₖ − i bₖ))). It
needs K invertible when F₀ ≠ 0, no forcing frequency at an undamped natural frequency
(resonance), and a diagonalizable M (not exactly critically damped); each is checked, with an
error naming the argument. :func:`~hybrid.simulate` finds the crossings of these flights
itself (:mod:`hybrid._exact`), as for :class:`~hybrid.ParabolicFlow`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm

from ._dense import lobatto_nodes, samples_to_coefficients
from ._errors import FlowModelError
from ._flow import ClosedFormFlow
from ._validate import check_positive

__all__ = ["LinearFlight", "LinearFlow"]

#: Chebyshev–Lobatto samples per dense piece, and the longest piece in units of the fastest
#: time scale 1/max(|λ|, ω) (a degree-23 interpolant of e^{iνt} over ν L ≤ 4 is exact to
#: round-off)
_NODES = 24
_PIECE = 4.0
#: the largest condition number of the eigenvectors for the modal form (which loses about
#: cond·ε); beyond it, the matrix exponential (near or exactly critical damping)
_COND = 1e4


def _matrix(x, name, n):
    arr = np.array(x, dtype=float)
    if arr.shape != (n, n) or not np.all(np.isfinite(arr)):
        raise ValueError(f"`{name}` must be a finite array of shape ({n}, {n}); got "
                         f"{np.shape(x)}.")
    return arr


def _vector(x, name, n):
    arr = np.array(x, dtype=float)
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise ValueError(f"`{name}` must be a finite array of shape ({n},); got "
                         f"{np.shape(x)}.")
    return arr


@dataclass(frozen=True, eq=False)
class LinearFlow(ClosedFormFlow):
    """Closed-form flow of A q̈ + C q̇ + K q = F₀ + Σₖ (aₖ cos ωₖt + bₖ sin ωₖt).

    The system's force must be this one, F = F₀ + Σₖ(...) − K q − C q̇ (checked at the end of
    every flight), and its mass matrix constant. Between impacts the motion is the exact
    solution (module docstring); the engine steps it every `max_step` when it has the run
    (engine legs), and contact phases go to a :class:`NumericFlow`.

    Parameters
    ----------
    stiffness : array_like, shape (n, n)
        K.
    damping : array_like, shape (n, n)
        C.
    constant : array_like, shape (n,), optional
        F₀ (default 0).
    harmonics : sequence of (float, array_like (n,), array_like (n,)), optional
        The forcing terms (ωₖ > 0, aₖ, bₖ): aₖ cos ωₖt + bₖ sin ωₖt.
    max_step : float
        Longest time between two samples of a flight (at most period/16 is taken for a
        forced system).

    Raises
    ------
    ValueError
        Shapes, non-finite values, ωₖ ≤ 0.
    """

    stiffness: np.ndarray
    damping: np.ndarray
    constant: np.ndarray | None = None
    harmonics: tuple = ()
    max_step: float = np.inf
    samples = 16
    _models: dict = field(default_factory=dict, init=False, repr=False)

    def __post_init__(self):
        K = np.array(self.stiffness, dtype=float)
        n = K.shape[0] if K.ndim == 2 else 0
        object.__setattr__(self, "stiffness", _matrix(self.stiffness, "stiffness", n))
        object.__setattr__(self, "damping", _matrix(self.damping, "damping", n))
        F0 = np.zeros(n) if self.constant is None else _vector(self.constant, "constant", n)
        object.__setattr__(self, "constant", F0)
        terms = []
        for k, term in enumerate(tuple(self.harmonics)):
            try:
                w, a, b = term
            except (TypeError, ValueError):
                raise ValueError(f"`harmonics[{k}]` must be (omega, a, b); got {term!r}."
                                 ) from None
            w = check_positive(w, f"harmonics[{k}] omega")
            terms.append((w, _vector(a, f"harmonics[{k}] a", n), _vector(b, f"harmonics[{k}] b",
                                                                        n)))
        object.__setattr__(self, "harmonics", tuple(terms))
        object.__setattr__(self, "max_step",
                           check_positive(self.max_step, "max_step", allow_inf=True))

    @property
    def dim(self) -> int:
        """The number of degrees of freedom n."""
        return self.stiffness.shape[0]

    def forcing(self, t: float) -> np.ndarray:
        """F₀ + Σₖ (aₖ cos ωₖt + bₖ sin ωₖt), shape (n,)."""
        out = np.array(self.constant, dtype=float)
        for w, a, b in self.harmonics:
            out += a * math.cos(w * t) + b * math.sin(w * t)
        return out

    def model(self, system) -> _LinearModel:
        """The eigendecomposition and particular solution for `system`'s mass matrix."""
        if system.dim is None:
            raise ValueError("LinearFlow needs a constant `mass` matrix; got a callable (use "
                             "NumericFlow).")
        if system.dim != self.dim:
            raise ValueError(f"LinearFlow has n = {self.dim} degrees of freedom but the "
                             f"system has {system.dim}.")
        A = np.asarray(system.mass, dtype=float)
        key = A.tobytes()
        if key not in self._models:
            self._models[key] = _LinearModel(self, A)
        return self._models[key]

    def sample_step(self, system) -> float:
        """The flow's own sampling step (:func:`hybrid._exact.sampling_step` takes it).

        16 samples per period of the fastest oscillation of the system (natural or forced),
        else π/8 of its slowest time scale.

        Parameters
        ----------
        system : MechanicalSystem

        Returns
        -------
        float
        """
        return self.model(system).step

    def exact_flight(self, system, t, q, v) -> LinearFlight:
        """The exact flight from (t, q, v) (module docstring).

        Returns
        -------
        LinearFlight
        """
        return LinearFlight(self.model(system), t, q, v)

    def _start(self, system, t0, y0, t_bound, first_step):
        return _LinearStepper(self, system, t0, y0, t_bound)


class _LinearModel:
    """The first-order system of a LinearFlow for one mass matrix (module docstring).

    *Modal* (eigenvectors with condition number ≤ 1e4 and, with a constant force, K
    invertible): y = y_p + V e^{Λτ} V⁻¹ (y₀ − y_p). Otherwise (near or exactly critical damping,
    a free mass, a singular K under a constant force) the homogeneous and constant parts come
    from the matrix exponential of the augmented system [[M, g₀], [0, 0]] at each time (exact to
    round-off whatever the conditioning; slower), the harmonics from their particular solution.
    """

    def __init__(self, flow: LinearFlow, A):
        n = flow.dim
        self.flow, self.n = flow, n
        Ainv = np.linalg.inv(A)
        self.Ainv = Ainv
        M = np.zeros((2 * n, 2 * n))
        M[:n, n:] = np.eye(n)
        M[n:, :n] = -Ainv @ flow.stiffness
        M[n:, n:] = -Ainv @ flow.damping
        lam, V = np.linalg.eig(M)
        self.lam = lam
        g0 = np.concatenate((np.zeros(n), Ainv @ flow.constant))
        singular = np.min(np.abs(lam)) <= 1e-12 * max(1.0, np.max(np.abs(lam)))
        cond = np.linalg.cond(V)
        self.modal = bool(np.isfinite(cond) and cond <= _COND and not (singular and np.any(g0)))
        if self.modal:
            self.V, self.Vinv = V, np.linalg.inv(V)
            self.y0 = -np.linalg.solve(M, g0) if np.any(g0) else np.zeros(2 * n)
        else:
            self.aug = np.zeros((2 * n + 1, 2 * n + 1))
            self.aug[:2 * n, :2 * n], self.aug[:2 * n, 2 * n] = M, g0
            self.y0 = np.zeros(2 * n)  # the constant part is in the augmented exponential
        self.terms = []
        for k, (w, a, b) in enumerate(flow.harmonics):
            if np.min(np.abs(lam - 1j * w)) <= 1e-10 * max(1.0, w):
                raise ValueError(f"`harmonics[{k}]` forces at ω = {w!r}, a natural frequency "
                                 "of the undamped system (resonance: no periodic solution).")
            g = np.concatenate((np.zeros(n), Ainv @ (a - 1j * b)))
            self.terms.append((w, np.linalg.solve(1j * w * np.eye(2 * n) - M, g)))
        self.omegas = [w for w, _ in self.terms]
        nu = max([float(np.max(np.abs(lam)))] + self.omegas)
        self.piece = _PIECE / max(nu, 1e-300)
        osc = max([float(np.max(np.abs(lam.imag)))] + self.omegas)
        slowest = np.abs(lam)[np.abs(lam) > 0]
        #: the sampling step that resolves the flow's own time scale: 16 samples per period of
        #: its fastest oscillation (natural or forced), else π/8 of its slowest time scale
        self.step = (np.pi / 8 / osc if osc > 0 else
                     np.pi / 8 / float(np.min(slowest)) if slowest.size else np.inf)

    def particular(self, t):
        """y_p at the times `t` (shape (S,)): shape (S, 2n)."""
        out = np.broadcast_to(self.y0, (t.shape[0], 2 * self.n)).copy()
        for w, Y in self.terms:
            out += np.real(np.exp(1j * w * t)[:, None] * Y)
        return out

    def coefficients(self, t0, y0):
        """The modal coefficients c = V⁻¹(y₀ − y_p(t₀)) of a flight (None: not modal)."""
        if not self.modal:
            return None
        return self.Vinv @ (y0 - self.particular(np.array([t0]))[0])

    def states(self, t0, y0, tau, c=None):
        """y(t₀ + τ) for the flight from y(t₀) = y0, at the flight times `tau` (S,): (S, 2n)."""
        if self.modal:
            c = self.coefficients(t0, y0) if c is None else c
            hom = np.real((np.exp(np.outer(tau, self.lam)) * c) @ self.V.T)
        else:
            u0 = np.append(y0 - self.particular(np.array([t0]))[0], 1.0)
            hom = np.array([expm(self.aug * s) @ u0 for s in tau])[:, :2 * self.n]
        return self.particular(t0 + tau) + hom

    def piece_length(self, c, tau) -> float:
        """The longest dense piece from the flight time `tau` on.

        4 over the fastest rate still present (a mode whose term |cⱼ Vⱼ| e^{Re λⱼ τ} has
        decayed below 1e-17 of the largest no longer counts), so that the pieces lengthen once
        the fast modes have died out.
        """
        if c is None:
            return self.piece
        size = np.abs(c) * np.linalg.norm(self.V, axis=0) * np.exp(self.lam.real * tau)
        alive = size >= 1e-17 * max(float(size.max()), 1e-300)
        nu = max([float(np.max(np.abs(self.lam[alive])))] + self.omegas)
        return _PIECE / max(nu, 1e-300)


class LinearFlight:
    """The exact flight of a :class:`LinearFlow` from (t, q, v).

    Parameters
    ----------
    model : _LinearModel
    t : float
    q, v : ndarray, shape (n,)
    """

    __slots__ = ("model", "t", "q", "v", "y0", "c")

    def __init__(self, model, t, q, v):
        self.model, self.t, self.q, self.v = model, t, q, v
        self.y0 = np.concatenate((q, v))
        self.c = model.coefficients(t, self.y0)

    def at(self, tau: np.ndarray):
        """Times (S,), configurations and velocities (S, n) at the flight times `tau` (S,)."""
        Y = self.model.states(self.t, self.y0, tau, self.c)
        n = self.model.n
        return self.t + tau, Y[:, :n], Y[:, n:]

    def state(self, tau: float):
        """(q, v), shapes (n,), at the flight time `tau`."""
        Y = self.model.states(self.t, self.y0, np.array([tau]), self.c)[0]
        return Y[: self.model.n], Y[self.model.n:]

    def position(self, tau: float) -> np.ndarray:
        """q, shape (n,), at the flight time `tau`."""
        return self.state(tau)[0]

    def pieces(self, tau: float):
        """Dense pieces (a, b, Chebyshev coefficients (m, 2n)) covering [t, t + tau] exactly.

        24 Lobatto samples each, at most 4 of the fastest rates still present long
        (:meth:`_LinearModel.piece_length`): exact to round-off for the exponentials and
        harmonics of the flight; the last piece ends at t + tau itself.
        """
        out: list[tuple[float, float, np.ndarray]] = []
        s = 0.0
        while s < tau:
            e = min(s + self.model.piece_length(self.c, s), tau)
            if tau - e < 1e-3 * (e - s):  # no sliver at the end
                e = tau
            nodes = s + (e - s) * lobatto_nodes(_NODES)
            Y = self.model.states(self.t, self.y0, nodes, self.c)
            out.append((self.t + s, self.t + e, samples_to_coefficients(Y)))
            s = e
        return out

    def check(self, system, t, q, v) -> np.ndarray:
        """The system's A⁻¹F at (t, q, v), which must be the flow's model.

        Raises
        ------
        FlowModelError
            When A⁻¹(F₀ + Σ harmonics − Kq − Cq̇) differs from it (relative 1e-10).
        """
        acc = system.acceleration(t, q, v)
        flow = self.model.flow
        model = self.model.Ainv @ (flow.forcing(t) - flow.stiffness @ q - flow.damping @ v)
        if not np.allclose(acc, model, rtol=1e-10, atol=1e-12 * (1.0 + np.abs(model).max())):
            raise FlowModelError(
                f"LinearFlow's model A⁻¹(F₀ + Σ harmonics − Kq − Cq̇) = {model} differs from "
                f"the system's A⁻¹F = {acc} at t={t:.17g}: the flow must describe the system's "
                "force (or use NumericFlow).")
        return acc


class _LinearStepper:
    """OdeSolver-like stepper of :class:`LinearFlow` (for the engine's legs)."""

    def __init__(self, flow, system, t0, y0, t_bound):
        n = y0.shape[0] // 2
        self.system = system
        self.flight = flow.exact_flight(system, t0, y0[:n].copy(), y0[n:].copy())
        self.n = n
        self.t_old, self.t, self.y = None, t0, y0.copy()
        self.t_bound = t_bound
        self.max_step = min(flow.max_step, flow.sample_step(system))
        if system.period is not None:
            self.max_step = min(self.max_step, system.period / 16)
        self.status = "running"

    def step(self):
        self.t_old = self.t
        self.t = min(self.t + self.max_step, self.t_bound)
        q, v = self.flight.state(self.t - self.flight.t)
        self.y = np.concatenate((q, v))
        self.flight.check(self.system, self.t, q, v)
        if self.t >= self.t_bound:
            self.status = "finished"
        return None

    def dense_output(self):
        flight = self.flight

        def sol(t):
            tt = np.atleast_1d(np.asarray(t, dtype=float))
            _, Q, V = flight.at(tt - flight.t)
            Y = np.concatenate((Q, V), axis=1).T
            return Y[:, 0] if np.ndim(t) == 0 else Y
        return sol
