"""The closed-form flow of a linear system with harmonic forcing: :class:`LinearFlow`.

A q̈ + C q̇ + K q = F₀ + Σₖ (aₖ cos ωₖt + bₖ sin ωₖt), A constant (the system's mass matrix):
in first-order form y = (q, q̇), ẏ = M y + g(t) with M = [[0, I], [−A⁻¹K, −A⁻¹C]] and
g(t) = (0, A⁻¹F(t)) = Σ_ν ĝ_ν e^{νt} (ν = 0 for F₀, ±iωₖ for each harmonic). With M = V Λ V⁻¹
and z = V⁻¹y each mode is, exactly (variation of constants),

    zⱼ(t₀ + τ) = e^{λⱼτ} zⱼ(t₀) + Σ_ν (V⁻¹ĝ_ν)ⱼ e^{νt₀} ∫₀^τ e^{λⱼ(τ−s)} e^{νs} ds,

the integral (e^{ντ} − e^{λⱼτ})/(ν − λⱼ) evaluated without cancellation (φ₁ = expm1(z)/z near
ν = λⱼ): exact at resonance (secular growth) and for a singular K under a constant force
(a drift). Near or at critical damping (eigenvectors with condition number above 1e3, where the
modal form would lose cond·ε) the flow takes the matrix exponential of the system augmented
with its forcing as states instead. :func:`~hybrid.simulate` finds the crossings of these
flights itself (:mod:`hybrid._exact`), as for :class:`~hybrid.ParabolicFlow`.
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
_COND = 1e3


def _finite(x, name, shape):
    """`x` as a float array of `shape`, finite; a ValueError naming `name` and the fault."""
    arr = np.array(x, dtype=float)
    if arr.shape != shape:
        raise ValueError(f"`{name}` must be a finite array of shape {shape}; got shape "
                         f"{arr.shape}.")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"`{name}` must be a finite array of shape {shape}; got non-finite "
                         f"values {arr!r}.")
    return arr


def _matrix(x, name, n):
    return _finite(x, name, (n, n))


def _vector(x, name, n):
    return _finite(x, name, (n,))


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
        if K.ndim != 2 or K.shape[0] != K.shape[1] or not K.size:
            raise ValueError(f"`stiffness` must be a square 2-D array (n, n), n ≥ 1; got shape "
                             f"{K.shape}.")
        n = K.shape[0]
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
        """The modal (or augmented) form of the flow for `system`'s mass matrix."""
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

        π/8 over the system's fastest rate, the largest |λ| of its modes or a forcing
        frequency: 16 samples per 2π of it.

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


def _duhamel(mu, nu, tau):
    """∫₀^τ e^{μ(τ−s)} e^{νs} ds = (e^{ντ} − e^{μτ})/(ν − μ), stable for all μ, ν, τ.

    Arrays broadcast: `mu` (m,) the modes, `nu` a scalar, `tau` (S, 1); e^{μτ} τ φ₁((ν − μ)τ)
    with φ₁(z) = expm1(z)/z where |(ν − μ)τ| < 1 (no cancellation near ν = μ: resonance, or
    a zero mode under a constant force), the difference quotient elsewhere.
    """
    d = (nu - mu) * tau
    near = np.abs(d) < 1.0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        phi = np.where(d == 0, 1.0, np.expm1(d) / np.where(d == 0, 1.0, d))
        close = np.exp(mu * tau) * tau * phi
        far = (np.exp(nu * tau) - np.exp(mu * tau)) / np.where(near, 1.0, nu - mu)
    return np.where(near, close, far)


class _LinearModel:
    """The first-order system of a LinearFlow for one mass matrix (module docstring).

    *Modal* (eigenvectors with condition number ≤ 1e3): in z = V⁻¹y, each mode is
    zⱼ(τ) = e^{λⱼτ} zⱼ(0) + Σ (forcing terms) ∫₀^τ e^{λⱼ(τ−s)} e^{ν(t₀+s)} ds
    (:func:`_duhamel`: ν = 0 for the constant force, ±iωₖ for the harmonics), exact to
    round-off at resonance and for a singular K too (no particular solution to cancel).
    Otherwise (near or at critical damping) the matrix exponential of the system augmented with
    the forcing as states, (y, 1, cos ωₖt, sin ωₖt), at each time (exact whatever the
    conditioning; slower).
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
        self.omegas = [w for w, _, _ in flow.harmonics]
        g0 = np.concatenate((np.zeros(n), Ainv @ flow.constant))
        # the forcing as (frequency ν, vector): the constant, and e^{±iωt} of each harmonic
        terms = [(0.0, g0.astype(complex))]
        for w, a, b in flow.harmonics:
            h = np.concatenate((np.zeros(n), Ainv @ (a - 1j * b) / 2))
            terms += [(1j * w, h), (-1j * w, np.conj(h))]
        cond = np.linalg.cond(V)
        self.modal = bool(np.isfinite(cond) and cond <= _COND)
        if self.modal:
            self.V, self.Vinv = V, np.linalg.inv(V)
            self.terms = [(nu, self.Vinv @ h) for nu, h in terms if np.any(h)]
        else:
            k = len(flow.harmonics)
            aug = np.zeros((2 * n + 1 + 2 * k, 2 * n + 1 + 2 * k))
            aug[:2 * n, :2 * n], aug[:2 * n, 2 * n] = M, g0
            for j, (w, a, b) in enumerate(flow.harmonics):
                c, sn = 2 * n + 1 + 2 * j, 2 * n + 2 + 2 * j
                aug[n:2 * n, c], aug[n:2 * n, sn] = Ainv @ a, Ainv @ b
                aug[c, sn], aug[sn, c] = -w, w
            self.aug = aug
        nu = max([float(np.max(np.abs(lam)))] + self.omegas)
        self.piece = _PIECE / max(nu, 1e-300)
        #: the sampling step that resolves the flow's own time scales: 16 samples per 2π over
        #: the fastest rate of the system, |λ| of its modes or a forcing frequency
        self.step = np.pi / 8 / nu if nu > 0 else np.inf

    def coefficients(self, t0, y0):
        """The modal coordinates z₀ = V⁻¹y₀ of a flight's start (None: not modal)."""
        return self.Vinv @ y0 if self.modal else None

    def transients(self, t0, z0):
        """The amplitudes of the free (e^{λⱼτ}) part of each mode of a flight from z₀.

        zⱼ(t₀ + τ) = (z₀ⱼ − Σ_ν γ_νⱼ e^{νt₀}/(ν − λⱼ)) e^{λⱼτ} + forced terms at the frequencies
        ν; a mode forced at its own rate (resonance) grows secularly and counts as infinite.
        """
        out = z0.astype(complex)
        for nu, gam in self.terms:
            diff = nu - self.lam
            with np.errstate(divide="ignore", invalid="ignore"):
                part = np.where(diff == 0, np.inf, gam * np.exp(nu * t0) / diff)
            out = out - np.where(gam == 0, 0.0, part)
        return out

    def states(self, t0, y0, tau, z0):
        """y(t₀ + τ) for the flight from y(t₀) = y0, at the flight times `tau` (S,): (S, 2n).

        `z0` is the flight's modal start :meth:`coefficients` (None off the modal form).
        """
        if self.modal:
            tt = tau[:, None]
            Z = np.exp(tt * self.lam) * z0
            for nu, gam in self.terms:
                Z = Z + np.exp(nu * t0) * gam * _duhamel(self.lam, nu, tt)
            return np.real(Z @ self.V.T)
        k = len(self.omegas)
        phases = [f(w * t0) for w in self.omegas for f in (math.cos, math.sin)]
        u0 = np.concatenate((y0, [1.0], phases)) if k else np.append(y0, 1.0)
        return np.array([expm(self.aug * s) @ u0 for s in tau])[:, :2 * self.n]

    def piece_length(self, c, tau) -> float:
        """The longest dense piece from the flight time `tau` on.

        4 over the fastest rate still present: a decaying mode whose term |zⱼVⱼ| e^{Re λⱼ τ}
        has fallen below 1e-17 of the largest no longer counts (a growing one always does), so
        the pieces lengthen once the fast modes have died out; the forcing frequencies count.
        """
        if c is None:
            return self.piece
        with np.errstate(invalid="ignore"):
            size = np.abs(c) * np.linalg.norm(self.V, axis=0) * np.exp(self.lam.real * tau)
        alive = (size >= 1e-17 * max(float(np.nanmax(size)), 1e-300)) | (self.lam.real > 0)
        nu = max([float(x) for x in np.abs(self.lam[alive])] + self.omegas + [1e-300])
        return _PIECE / nu


class LinearFlight:
    """The exact flight of a :class:`LinearFlow` from (t, q, v).

    Parameters
    ----------
    model : _LinearModel
    t : float
    q, v : ndarray, shape (n,)
    """

    __slots__ = ("model", "t", "q", "v", "y0", "c", "free")

    def __init__(self, model, t, q, v):
        self.model, self.t, self.q, self.v = model, t, q, v
        self.y0 = np.concatenate((q, v))
        self.c = model.coefficients(t, self.y0)
        self.free = None if self.c is None else model.transients(t, self.c)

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
            e = min(s + self.model.piece_length(self.free, s), tau)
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
