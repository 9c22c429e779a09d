"""The forced linear oscillator with a rigid stop: the test bed of grazing.

x'' + 2ζx' + x = cos ωt with a stop at x = d: the constraint f = d − x ≥ 0 with Newton's law
ẋ⁺ = −r ẋ⁻ at the stop. Without the stop the motion settles on the free response
x = X cos(ωt − φ); with d < X that response would cross the stop and the motion impacts; at
d = X it grazes the stop. Everything here is closed form (derived in
``docs/impact-oscillator.md``), used by the tests as the independent reference:

* :func:`free_response` — X = 1/√((1 − ω²)² + (2ζω)²), φ = atan2(2ζω, 1 − ω²);
* :func:`period_one_orbit` — the impacting period-1 orbit (one impact per forcing period):
  its impact phase, impact velocity, monodromy matrix (flow matrix × saltation at the stop)
  and multipliers;
* :func:`period_doubling_distance` — the ε = (X − d)/X at which its multiplier reaches −1;
* :func:`flight_grazing_stop` — the d at which its flight touches the stop between impacts
  (:func:`flight_peak`: the flight's interior maximum of x).

Near grazing the impact velocity is linear in ε (v⁻ ≈ κ ε, κ = −βX/α of the derivation) and the
saltation matrix carries a 1/v⁻ term, so the leading multiplier diverges like 1/ε as ε → 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from hybrid import (
    Constraint,
    MechanicalSystem,
    Newton,
    check_interval,
    check_positive,
    check_real,
    check_restitution,
)

__all__ = ["FreeResponse", "ImpactingOrbit", "flight_grazing_stop", "flight_peak",
           "free_response", "grazing_distance", "impact_oscillator", "period_doubling_distance",
           "period_one_orbit"]


# ------------------------------------------------------------------ the system (picklable)
# (module-level callables bound by keyword: numba compiles them, hybrid._compiled_numeric)
def _force(t, q, v, zeta, omega):
    return np.array([np.cos(omega * t) - q[0] - 2.0 * zeta * v[0]])


def _field_jacobian(zeta, t, y):
    return np.array([[0.0, 1.0], [-1.0, -2.0 * zeta]])


def _gap(t, q, d):
    return d - q[0]


def _gradient(t, q):
    return -np.ones_like(q)


def _check(r, zeta, omega):
    r = check_restitution(r, "r")
    zeta = check_interval(zeta, "zeta", 0.0, 1.0, open_hi=True)
    omega = check_positive(omega, "omega")
    return r, zeta, omega


def impact_oscillator(d, r=0.8, zeta=0.05, omega=2.0) -> MechanicalSystem:
    """The oscillator x'' + 2ζx' + x = cos ωt with a rigid stop at x = d.

    Parameters
    ----------
    d : float
        Position of the stop; admissible motions have x ≤ d.
    r : float
        Newton's restitution at the stop, in [0, 1].
    zeta : float
        Damping ratio ζ in [0, 1) (underdamped).
    omega : float
        Forcing frequency ω > 0 (the natural frequency is 1).

    Returns
    -------
    MechanicalSystem
        q = [x], A = [[1]], F = cos ωt − x − 2ζẋ, one constraint "stop" f = d − x ≥ 0 with
        ``Newton(r)``, ``period = 2π/ω`` and the exact ``field_jacobian``. Built from
        module-level callables, so it pickles.
    """
    d = check_real(d, "d")
    r, zeta, omega = _check(r, zeta, omega)
    stop = Constraint(partial(_gap, d=d), _gradient, law=Newton(r), name="stop",
                      vectorized=True)
    return MechanicalSystem(np.eye(1), partial(_force, zeta=zeta, omega=omega), [stop],
                            period=2 * np.pi / omega,
                            field_jacobian=partial(_field_jacobian, zeta))


# ------------------------------------------------------------------ closed forms
@dataclass(frozen=True)
class FreeResponse:
    """The non-impacting periodic response x = X cos(ωt − φ).

    Attributes
    ----------
    amplitude : float
        X = 1/√((1 − ω²)² + (2ζω)²).
    phase : float
        φ = atan2(2ζω, 1 − ω²) ∈ [0, π].
    omega : float
        ω.
    """

    amplitude: float
    phase: float
    omega: float

    def __call__(self, t):
        """(x, ẋ, ẍ) at t (array_like, any shape)."""
        th = self.omega * np.asarray(t, dtype=float) - self.phase
        X, w = self.amplitude, self.omega
        return X * np.cos(th), -X * w * np.sin(th), -X * w * w * np.cos(th)


def free_response(zeta=0.05, omega=2.0) -> FreeResponse:
    """The free (non-impacting) periodic response of x'' + 2ζx' + x = cos ωt.

    Parameters
    ----------
    zeta : float
        Damping ratio in [0, 1).
    omega : float
        Forcing frequency > 0.

    Returns
    -------
    FreeResponse
    """
    _, zeta, omega = _check(0.0, zeta, omega)
    re, im = 1.0 - omega**2, 2.0 * zeta * omega
    return FreeResponse(1.0 / np.hypot(re, im), float(np.arctan2(im, re)), omega)


def grazing_distance(d, zeta=0.05, omega=2.0) -> float:
    """ε = (X − d)/X: the stop's distance inside the free response (> 0: it impacts).

    Parameters
    ----------
    d : float
    zeta, omega : float
        As in :func:`impact_oscillator`.

    Returns
    -------
    float
    """
    X = free_response(zeta, omega).amplitude
    return (X - check_real(d, "d")) / X


def _flow_matrix(zeta, s):
    """Φ(s) of the homogeneous motion h'' + 2ζh' + h = 0 in (h, ḣ), shape (2, 2)."""
    wd = np.sqrt(1.0 - zeta**2)
    c, sn, e = np.cos(wd * s), np.sin(wd * s), np.exp(-zeta * s)
    return e * np.array([[c + zeta / wd * sn, sn / wd], [-sn / wd, c - zeta / wd * sn]])


def _coefficients(r, zeta, omega):
    """(α, β, Φ(T)): h₀ = α c, V = β c with c = −P'(t₀) (docs/impact-oscillator.md, (5))."""
    Phi = _flow_matrix(zeta, 2 * np.pi / omega)
    K = np.array([[Phi[0, 0] - 1.0, -r * Phi[0, 1]], [Phi[1, 0], -(r * Phi[1, 1] + 1.0)]])
    alpha, beta = np.linalg.solve(K, -np.array([Phi[0, 1], Phi[1, 1] - 1.0]))
    return float(alpha), float(beta), Phi


@dataclass(frozen=True)
class ImpactingOrbit:
    """The period-1 impacting orbit of :func:`period_one_orbit`.

    Attributes
    ----------
    t : float
        Impact time t₀ ∈ [0, T) (phase of the forcing cos ωt₀).
    v_minus : float
        Impact velocity V = ẋ⁻ > 0 (towards the stop).
    v_plus : float
        −rV.
    d, r, zeta, omega : float
        The parameters.
    monodromy : ndarray, shape (2, 2)
        M = Φ(T) S in (x, ẋ) just before the impact: the saltation matrix S at the stop,
        then one period of the flow.
    multipliers : ndarray, shape (2,), complex
        Eigenvalues of `monodromy`, by decreasing modulus.
    """

    t: float
    v_minus: float
    v_plus: float
    d: float
    r: float
    zeta: float
    omega: float
    monodromy: np.ndarray
    multipliers: np.ndarray

    @property
    def period(self) -> float:
        """The forcing period T = 2π/ω (one flight)."""
        return 2 * np.pi / self.omega

    def __call__(self, t):
        """(x, ẋ) on the orbit at t (array_like, any shape).

        The flight after the latest impact t₀ + kT ≤ t.
        """
        t = np.asarray(t, dtype=float)
        free = free_response(self.zeta, self.omega)
        s = np.mod(t - self.t, self.period)
        p0, dp0, _ = free(self.t)
        h0 = np.array([self.d - p0, self.v_plus - dp0])
        Phi = _flow_matrix(self.zeta, s)  # shape (2, 2, ...)
        h = np.einsum("ij...,j->i...", Phi, h0)
        p, dp, _ = free(t)
        return p + h[0], dp + h[1]


def _orbit_theta(eps, alpha, omega):
    """θ = ωt₀ − φ < 0 of the physical root of cos θ + αω sin θ = 1 − ε, or None.

    With τ = tan(θ/2) the condition is (2 − ε)τ² − 2kτ − ε = 0, k = αω; the root with θ < 0
    (ẋ⁻ > 0) is τ = −ε/(k + √(k² + ε(2 − ε))), free of cancellation as ε → 0
    (docs/impact-oscillator.md, (7)).
    """
    k = alpha * omega
    disc = k * k + eps * (2.0 - eps)
    if not (disc >= 0.0 and eps > 0.0 and k + np.sqrt(disc) > 0.0):
        return None
    return 2.0 * np.arctan(-eps / (k + np.sqrt(disc)))


def period_one_orbit(d, r=0.8, zeta=0.05, omega=2.0) -> ImpactingOrbit:
    """The closed-form period-1 impacting orbit (one impact per forcing period).

    Derivation: ``docs/impact-oscillator.md``. Between impacts x = P + h, P the free response
    and h the homogeneous motion; periodicity of P reduces the conditions x(t₀) = x(t₀ + T) = d,
    ẋ(t₀⁺) = −rV, ẋ(t₀ + T⁻) = V to a linear system for (h₀, V) proportional to
    c = −P'(t₀): h₀ = αc, V = βc; then d = P(t₀) + αc fixes the phase. The multipliers are the
    eigenvalues of Φ(T) S, S = [[−r, 0], [(ẍ⁺ + rẍ⁻)/V, −r]] the saltation matrix at the stop.

    Parameters
    ----------
    d : float
        The stop; the branch that grows from grazing exists for d < X (ε > 0).
    r, zeta, omega : float
        As in :func:`impact_oscillator`.

    Returns
    -------
    ImpactingOrbit

    Raises
    ------
    ValueError
        When no impacting period-1 orbit with ẋ⁻ > 0 exists at these parameters (d ≥ X), or
        its flight would cross the stop (checked on 4001 points of the flight).
    """
    d = check_real(d, "d")
    r, zeta, omega = _check(r, zeta, omega)
    orbit = _period_one_solution(d, r, zeta, omega)
    ts = orbit.t + np.linspace(0.0, orbit.period, 4001)[1:-1]
    x, _ = orbit(ts)
    if np.max(x) > d:
        raise ValueError(f"`d` = {d!r}: the period-1 solution's flight crosses the stop "
                         f"(x reaches {np.max(x):.6g} > d): not an admissible orbit.")
    return orbit


def _period_one_solution(d, r, zeta, omega) -> ImpactingOrbit:
    """:func:`period_one_orbit` without the check that its flight stays at x ≤ d."""
    free = free_response(zeta, omega)
    X = free.amplitude
    alpha, beta, Phi = _coefficients(r, zeta, omega)
    theta = _orbit_theta((X - d) / X, alpha, omega)
    c = None if theta is None else X * omega * np.sin(theta)
    if c is None or not beta * c > 0.0:
        raise ValueError(f"`d` = {d!r}: no impacting period-1 orbit (it needs d < X = {X:.12g} "
                         "near grazing).")
    V = beta * c
    T = 2 * np.pi / omega
    t0 = float(np.mod((theta + free.phase) / omega, T))
    acc = np.cos(omega * t0) - d  # ẍ at the stop without the damping term
    S = np.array([[-r, 0.0], [(acc + 2 * zeta * r * V + r * (acc - 2 * zeta * V)) / V, -r]])
    M = Phi @ S
    mu = np.linalg.eigvals(M).astype(complex)
    mu = mu[np.argsort(-np.abs(mu), kind="stable")]
    return ImpactingOrbit(t0, float(V), float(-r * V), d, r, zeta, omega, M, mu)


def flight_peak(d, r=0.8, zeta=0.05, omega=2.0) -> float:
    """The largest interior local maximum of x over the period-1 solution's flight.

    Of the solution of :func:`period_one_orbit` at `d` whether or not its flight stays at
    x ≤ d (-inf when the flight has no interior maximum): bracketed on 4001 points of the
    flight and refined by bounded Brent to 1e-14 in time.

    Parameters
    ----------
    d : float
    r, zeta, omega : float
        As in :func:`impact_oscillator`.

    Returns
    -------
    float

    Raises
    ------
    ValueError
        When there is no period-1 solution with ẋ⁻ > 0 at `d`.
    """
    d = check_real(d, "d")
    r, zeta, omega = _check(r, zeta, omega)
    orbit = _period_one_solution(d, r, zeta, omega)
    ts = orbit.t + np.linspace(0.0, orbit.period, 4001)[1:-1]
    x, _ = orbit(ts)
    peaks = np.flatnonzero((x[1:-1] > x[:-2]) & (x[1:-1] >= x[2:])) + 1
    best = -np.inf
    for i in peaks:
        res = minimize_scalar(lambda s: -float(orbit(s)[0]), bounds=(ts[i - 1], ts[i + 1]),
                              method="bounded", options={"xatol": 1e-14})
        best = max(best, -float(res.fun))
    return best


def flight_grazing_stop(r=0.8, zeta=0.05, omega=2.0, *, bracket) -> float:
    """The stop d at which the period-1 orbit's flight touches the stop between impacts.

    The root of :func:`flight_peak` (d) = d by Brent's method on `bracket`: beyond it the
    period-1 solution's flight crosses the stop (a grazing in mid-flight, not at the impact).

    Parameters
    ----------
    r, zeta, omega : float
        As in :func:`impact_oscillator`.
    bracket : (float, float)
        A d interval with exactly one such grazing.

    Returns
    -------
    float

    Raises
    ------
    ValueError
        If the bracket does not contain a sign change of x_peak − d.
    """
    def clearance(d):
        return flight_peak(d, r, zeta, omega) - d

    return _bracketed_root(clearance, bracket, "a grazing in mid-flight", xtol=1e-15)


def period_doubling_distance(r=0.8, zeta=0.05, omega=2.0, *, bracket=(1e-9, 1e-2)) -> float:
    """ε = (X − d)/X where the period-1 orbit's multiplier passes through −1.

    The root of 1 + tr M + det M = 0 (the characteristic polynomial of the closed-form
    monodromy at μ = −1) in ε, by Brent's method on `bracket`.

    Parameters
    ----------
    r, zeta, omega : float
        As in :func:`impact_oscillator`.
    bracket : (float, float)
        An ε interval with exactly one period doubling.

    Returns
    -------
    float

    Raises
    ------
    ValueError
        If the bracket does not contain a sign change.
    """
    X = free_response(zeta, omega).amplitude

    def psi(eps):
        M = period_one_orbit(X * (1.0 - eps), r, zeta, omega).monodromy
        return 1.0 + np.trace(M) + np.linalg.det(M)

    return _bracketed_root(psi, bracket, "a period doubling", xtol=1e-300)


def _bracketed_root(fn, bracket, what, *, xtol):
    """The root of `fn` in `bracket` by Brent's method to 4 ulp.

    A ValueError naming `what` when the bracket holds no sign change.
    """
    lo, hi = bracket
    if not fn(lo) * fn(hi) < 0:
        raise ValueError(f"`bracket` = {bracket!r} does not contain {what}.")
    return float(brentq(fn, lo, hi, xtol=xtol, rtol=4 * np.finfo(float).eps))
