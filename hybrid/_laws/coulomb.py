r"""Classical rigid-body impact with Coulomb friction (Routh, Darboux–Keller, Stronge).

The contact Jacobian is G = [∇f; T] (rows: the normal, then the k tangent rows of the contact
point, ``Constraint(..., tangent=...)``), the Delassus matrix W = G A⁻¹ Gᵀ, and the contact
velocity u = G v = (u_n, u_t) (u_n = ḟ, u_t the slip velocity of the contact point). An impulse
P = (P_n, P_t) at the contact point changes the generalized velocity by A⁻¹ Gᵀ P and the contact
velocity by W P. Taking the normal impulse p = P_n as the "time" of the impact (Darboux 1880,
Keller 1986), Coulomb's law at every instant of the impact gives

* slip (u_t ≠ 0, ŝ = u_t / |u_t|):  dP_t/dp = −μ ŝ,  du/dp = W (1, −μ ŝ);
* stick (u_t = 0), possible when the impulse that keeps u_t = 0 lies inside the cone,
  |W_tt⁻¹ W_tn| ≤ μ:  dP_t/dp = −W_tt⁻¹ W_tn,  du_t/dp = 0,
  du_n/dp = W_nn − W_nt W_tt⁻¹ W_tn > 0;
* otherwise the slip, once stopped, restarts along the ray ŝ* with
  W_tn − μ W_tt ŝ* = λ ŝ*, λ > 0 (planar: ŝ* = sgn W_tn, the slip reverses).

Compression ends at p_c, where u_n = 0. The impact ends at p_f given by the restitution
hypothesis (:class:`Restitution`):

* ``"newton"`` (kinematic, Newton 1687): u_n(p_f) = −e u_n⁻. Can *create* energy when the slip
  stops or reverses during the impact (Kane & Levinson 1985);
* ``"poisson"`` (kinetic, Poisson 1811 / Routh 1891): p_f = (1 + e) p_c;
* ``"stronge"`` (energetic, Stronge 1990): the work of the normal impulse in restitution is
  −e² times that in compression, ∫_{p_c}^{p_f} u_n dp = −e² ∫_0^{p_c} u_n dp. The kinetic
  energy change is ΔT = ∫ uᵀ dP = ∫ u_n dp − μ ∫ |u_t| dp ≤ 0: never creates energy.

Then v⁺ = v⁻ + A⁻¹ Gᵀ P(p_f). The three coincide when μ = 0 (Newton's law in the metric of A)
and whenever the slip does not change during the impact and W_nt ŝ = 0.

Planar contacts (k = 1), the A-orthogonal default tangent and spatial incidences whose slip
direction is invariant (W_tn − μ W_tt ŝ ∥ ŝ) are piecewise linear in p: solved exactly
(the work is piecewise quadratic). A spatial slip whose direction rotates is integrated with
:func:`scipy.integrate.solve_ivp` (DOP853, rtol 1e-12) up to the slip stop (an event at
|u_t| = 1e-10 |u⁻|, then completed linearly), after which the motion is linear again.

References: E. J. Routh, *Dynamics of a System of Rigid Bodies*, 1891, §§ 180–187;
J. B. Keller, "Impact with friction", J. Appl. Mech. 53 (1986) 1–4; T. R. Kane and
D. A. Levinson, *Dynamics: Theory and Applications*, McGraw-Hill, 1985; W. J. Stronge,
*Impact Mechanics*, Cambridge University Press, 2000 (2nd ed. 2018), ch. 4–5.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from .._metric import ContactFrame
from .._trajectory import ImpactRegime
from .._validate import check_enum, check_nonnegative
from ._base import ImpactLaw, ImpactResult
from .newton import check_restitution

__all__ = ["CoulombImpact", "Restitution"]


class Restitution(enum.Enum):
    """The restitution hypothesis that ends a frictional impact."""

    #: kinematic: u_n⁺ = −e u_n⁻ (Newton)
    NEWTON = "newton"
    #: kinetic: total normal impulse = (1 + e) × compression impulse (Poisson, Routh)
    POISSON = "poisson"
    #: energetic: work of restitution = −e² × work of compression (Stronge)
    STRONGE = "stronge"


def _restitution(value) -> Restitution:
    return check_enum(value, Restitution, "restitution")


_STOP = 1e-10       # slip stop event at |u_t| = _STOP |u⁻|
_STICK_RTOL = 1e-12  # |W_tt⁻¹ W_tn| ≤ μ (1 + _STICK_RTOL): stick
_RAY_RTOL = 1e-13   # W_tn − μ W_tt ŝ ∥ ŝ up to this relative error: an invariant slip direction


class _Path:
    """The impact's state y = (p, u_n, u_t, P_t, w) along the normal impulse p.

    w = ∫ u_n dp is the work of the normal impulse. Segments are linear in p (w quadratic)
    except a rotating spatial slip (solve_ivp).
    """

    def __init__(self, W: np.ndarray, u0: np.ndarray, mu: float):
        self.W, self.mu, self.k = W, mu, u0.shape[0] - 1
        self.scale = float(np.linalg.norm(u0))
        self.y = np.concatenate(([0.0], u0, np.zeros(self.k), [0.0]))
        self.used_ode = False
        self.started_slipping = False
        self.stopped = False
        self.resumed = False
        k = self.k
        self._iu, self._it = 1, slice(2, 2 + k)
        self._ip, self._iw = slice(2 + k, 2 + 2 * k), 2 + 2 * k
        ut = u0[1:]
        if k and np.linalg.norm(ut) > 1e-14 * self.scale:
            self.started_slipping = True
            self.phase = ("slip", ut / np.linalg.norm(ut))
        else:
            if k:
                self.y[self._it] = 0.0
            self.phase = self._after_stop(initial=True)

    # -- phases ------------------------------------------------------------------------------
    def _after_stop(self, initial=False):
        """Stick when the stick impulse is inside the cone, else slip along the ray ŝ*."""
        k, W, mu = self.k, self.W, self.mu
        if k == 0:
            return ("none", None)
        Wtt, Wtn = W[1:, 1:], W[1:, 0]
        c = -np.linalg.solve(Wtt, Wtn)
        if np.linalg.norm(c) <= mu * (1.0 + _STICK_RTOL):
            return ("stick", c)
        if not initial:
            self.resumed = True
        else:
            self.started_slipping = True
        return ("slip", self._ray())

    def _ray(self) -> np.ndarray:
        """The unit ŝ* with W_tn − μ W_tt ŝ* = λ ŝ*, λ > 0 (slip restarting from u_t = 0)."""
        W, mu = self.W, self.mu
        Wtt, Wtn = W[1:, 1:], W[1:, 0]
        if self.k == 1:
            return np.array([math.copysign(1.0, Wtn[0])])
        if self.k != 2:  # W_tn ≠ 0 only with a given tangent, which has k ≤ 2
            raise ValueError("CoulombImpact: a slip restarting in k > 2 tangent directions is "
                             "not supported.")

        def s_of(phi):
            return np.array([math.cos(phi), math.sin(phi)])

        def cross(phi):
            s = s_of(phi)
            r = Wtn - mu * Wtt @ s
            return s[0] * r[1] - s[1] * r[0]

        grid = np.linspace(0.0, 2.0 * math.pi, 721)
        vals = [cross(x) for x in grid]
        best, rate = None, 0.0
        for a, b, fa, fb in zip(grid[:-1], grid[1:], vals[:-1], vals[1:]):
            if fa == 0.0 or fa * fb < 0.0:
                phi = a if fa == 0.0 else brentq(cross, a, b, xtol=1e-15, rtol=1e-15)
                s = s_of(phi)
                lam = float(s @ (Wtn - mu * Wtt @ s))
                if lam > rate:
                    best, rate = s, lam
        if best is None:
            raise ValueError("CoulombImpact: no direction of restarting slip was found (the "
                             "stick impulse lies outside the cone but no ray is invariant).")
        return best

    def _rates(self, y):
        """dy/dp for the current phase at state y (and whether it is linear)."""
        kind, data = self.phase
        W, mu, k = self.W, self.mu, self.k
        if kind == "none":
            dP = np.zeros(0)
        elif kind == "stick":
            dP = data
        else:
            if data is None:
                ut = y[self._it]
                s = ut / np.linalg.norm(ut)
            else:
                s = data
            dP = -mu * s
        du = W[:, 0] + W[:, 1:] @ dP
        if kind == "stick":
            du[1:] = 0.0
        return np.concatenate(([1.0], du, dP, [y[self._iu]])), k

    def _linear_slip(self, s) -> bool:
        W, mu = self.W, self.mu
        r = W[1:, 0] - mu * W[1:, 1:] @ s
        perp = r - (r @ s) * s
        return bool(np.linalg.norm(perp) <= _RAY_RTOL * max(float(np.linalg.norm(r)), 1e-300)
                    or np.linalg.norm(perp) <= _RAY_RTOL * np.abs(W).max())

    # -- advancing to a goal g(y) = a·y + b = 0 ---------------------------------------------
    def advance(self, a: np.ndarray, b: float) -> None:
        """Advance along the path to the first p where a·y + b reaches 0 from below."""
        while True:
            g0 = float(a @ self.y + b)
            if g0 >= 0.0:
                return
            kind, data = self.phase
            if kind == "slip" and data is not None and not self._linear_slip(data):
                self.phase = ("slip", None)  # rotating: integrate
                kind, data = self.phase
            if kind == "slip" and data is None:
                if self._ode(a, b):
                    return
                continue
            dy, _ = self._rates(self.y)
            g1 = float(a @ dy)
            g2 = float(a[self._iw] * dy[self._iu])
            s_goal = _first_root(g0, g1, g2)
            s_stop = math.inf
            if kind == "slip":
                ut = self.y[self._it]
                rad = float(data @ dy[self._it])
                if rad < 0.0:
                    s_stop = float(np.linalg.norm(ut)) / -rad
            if math.isinf(s_goal) and math.isinf(s_stop):
                raise ValueError(_JAM)
            if s_goal <= s_stop:
                self._step(dy, s_goal)
                return
            self._step(dy, s_stop)
            self.y[self._it] = 0.0
            self.stopped = True
            self.phase = self._after_stop()

    def _step(self, dy, s) -> None:
        self.y = self.y + dy * s  # dw/dp = u_n at the start: add the quadratic term
        self.y[self._iw] += 0.5 * dy[self._iu] * s * s

    def _ode(self, a, b) -> bool:
        """Integrate the rotating slip; True if the goal was reached, False at a slip stop."""
        self.used_ode = True
        it, eps = self._it, _STOP * self.scale

        def rhs(p, y):
            return self._rates(y)[0]

        def goal(p, y):
            return float(a @ y + b)

        def stop(p, y):
            return float(np.linalg.norm(y[it])) - eps

        goal.terminal, goal.direction = True, 1.0  # type: ignore[attr-defined]
        stop.terminal, stop.direction = True, -1.0  # type: ignore[attr-defined]
        lam_min = float(np.linalg.eigvalsh(self.W)[0])
        p0 = float(self.y[0])
        p_max = p0 + 1e3 * self.scale / lam_min
        sol = solve_ivp(rhs, (p0, p_max), self.y, method="DOP853", rtol=1e-12,
                        atol=1e-14 * self.scale + 1e-300, events=(goal, stop))
        if sol.status == 1 and sol.t_events[0].size:
            self.y = sol.y_events[0][0].copy()
            return True
        if sol.status == 1 and sol.t_events[1].size:
            self.y = sol.y_events[1][0].copy()
            ut = self.y[it]
            s = ut / np.linalg.norm(ut)
            self.phase = ("slip", s)
            dy, _ = self._rates(self.y)
            rad = float(s @ dy[it])
            if rad < 0.0:
                self._step(dy, float(np.linalg.norm(ut)) / -rad)
            self.y[it] = 0.0
            self.stopped = True
            self.phase = self._after_stop()
            return False
        raise ValueError(_JAM)

    def regime(self) -> ImpactRegime | None:
        if self.k == 0:
            return None
        if self.resumed:
            return ImpactRegime.REVERSAL
        if self.phase[0] == "stick":
            return ImpactRegime.STICK
        return ImpactRegime.SLIP


_JAM = ("CoulombImpact: the normal impulse grows without bound (the contact jams: the normal "
        "velocity never reaches the end of the impact with this μ and contact geometry).")


def _first_root(g0: float, g1: float, g2: float) -> float:
    """Smallest s ≥ 0 with g0 + g1 s + ½ g2 s² = 0 reached from below (g0 < 0), or inf."""
    if g2 == 0.0:
        return -g0 / g1 if g1 > 0.0 else math.inf
    disc = g1 * g1 - 2.0 * g2 * g0
    if disc < 0.0:
        return math.inf
    sq = math.sqrt(disc)
    q = -0.5 * (g1 + math.copysign(sq, g1))  # stable roots of ½g2 s² + g1 s + g0
    roots = [r for r in (2.0 * q / g2, (g0 / q) if q else math.inf)
             if r >= 0.0 and math.isfinite(r)]
    return min(roots) if roots else math.inf


@dataclass(frozen=True)
class CoulombImpact(ImpactLaw):
    r"""Rigid-body impact with Coulomb friction at the contact point (Darboux–Keller).

    With G = [∇f; T], W = G A⁻¹ Gᵀ and u = G v, the contact velocity follows the normal impulse
    p as du/dp = W (1, −μ ŝ) while the contact point slips along ŝ = u_t / |u_t|, stays stuck
    (du_t/dp = 0) when |W_tt⁻¹ W_tn| ≤ μ, and otherwise slips again along the invariant ray ŝ*
    (planar: reversal). Compression ends at u_n = 0 (p = p_c); the impact ends at p_f with

    * ``"newton"``: u_n(p_f) = −e u_n⁻ (can create energy: Kane & Levinson 1985);
    * ``"poisson"``: p_f = (1 + e) p_c;
    * ``"stronge"``: ∫_{p_c}^{p_f} u_n dp = −e² ∫_0^{p_c} u_n dp (never creates energy),

    and v⁺ = v⁻ + A⁻¹ Gᵀ P(p_f). The module docstring gives the equations and references
    (Routh 1891; Keller 1986, J. Appl. Mech. 53; Stronge 2000/2018; Kane & Levinson 1985).

    The tangent rows T are the constraint's ``tangent`` (the contact point's tangential
    displacement; friction then acts at the point). Without it, T is the A-orthogonal
    complement of N = A⁻¹∇f (W = |N|² I; for a point mass the physical tangent plane). A
    velocity that does not approach the surface ((∇f, v) ≥ 0) is returned unchanged.

    :meth:`resolve` reports the regime: :attr:`~hybrid.ImpactRegime.SLIP` (slipping
    throughout), :attr:`~hybrid.ImpactRegime.STICK` (ending stuck) or
    :attr:`~hybrid.ImpactRegime.REVERSAL` (the slip stopped and restarted in another
    direction); None without tangent rows (n = 1).

    Parameters
    ----------
    mu : float
        Coefficient of friction μ ≥ 0 (finite).
    e : float
        Coefficient of restitution in [0, 1] (its meaning depends on `restitution`).
    restitution : {"newton", "poisson", "stronge"} or Restitution
        The hypothesis that ends the impact; default "poisson".

    Raises
    ------
    ValueError
        If `mu` is negative or not finite, `e` lies outside [0, 1], or `restitution` is
        unknown. At an impact: if the normal impulse cannot terminate (a jam).

    Notes
    -----
    The map v⁻ ↦ v⁺ is positively homogeneous of degree one and piecewise smooth: its pieces
    are the regime sequences (slip; slip then stick; slip then reversal; stick; and whether
    the slip stops before or after the end of compression). :meth:`jacobian` is
    I + A⁻¹ Gᵀ (∂P/∂u⁻) G with ∂P/∂u⁻ by central differences of the (k + 1)-dimensional map
    u⁻ ↦ P (step 1e-6 |u⁻|, error ~1e-10, exact for Newton and Poisson on linear pieces;
    fourth-order, step 1e-3 |u⁻|, error ~1e-8 when the slip rotates). At a regime boundary
    (the slip stops exactly at the end of compression or of the impact; normal incidence with
    slip about to start) the map is only Lipschitz, and within a difference step of it the
    Jacobian is the average of the one-sided derivatives, as for the saltation of any
    piecewise smooth reset.
    """

    mu: float
    e: float
    restitution: Restitution | str = Restitution.POISSON

    def __post_init__(self):
        object.__setattr__(self, "mu", check_nonnegative(self.mu, "mu"))
        object.__setattr__(self, "e", check_restitution(self.e))
        object.__setattr__(self, "restitution", _restitution(self.restitution))

    @property
    def zeno_friction(self) -> float:
        """μ: accumulating Coulomb impacts are, in the limit, Coulomb friction with the same μ."""
        return self.mu

    # -- the impulse map u⁻ ↦ P -------------------------------------------------------------
    def _contact(self, frame: ContactFrame):
        G = frame.contact_rows()
        AiG = np.linalg.solve(frame.A, G.T)
        W = G @ AiG
        return G, AiG, 0.5 * (W + W.T)

    def _impulse(self, W, u):
        """(P, regime, whether the slip rotated) for Delassus W and contact velocity u⁻."""
        path = _Path(W, np.asarray(u, dtype=float), self.mu)
        m = path.y.shape[0]
        a = np.zeros(m)
        a[path._iu] = 1.0
        path.advance(a, 0.0)  # compression: u_n = 0
        p_c, w_c = float(path.y[0]), float(path.y[path._iw])
        a = np.zeros(m)
        hyp = self.restitution
        if hyp is Restitution.NEWTON:
            a[path._iu] = 1.0
            b = self.e * float(u[0])
        elif hyp is Restitution.POISSON:
            a[0] = 1.0
            b = -(1.0 + self.e) * p_c
        else:
            a[path._iw] = 1.0
            b = -(1.0 - self.e ** 2) * w_c
        path.advance(a, b)
        P = np.concatenate(([path.y[0]], path.y[path._ip]))
        return P, path.regime(), path.used_ode

    def _resolve(self, frame: ContactFrame, v: np.ndarray) -> ImpactResult:
        if not float(frame.grad @ v) < 0.0:
            return ImpactResult(v.copy(), None)
        G, AiG, W = self._contact(frame)
        P, regime, _ = self._impulse(W, G @ v)
        return ImpactResult(v + AiG @ P, regime)

    def _post_velocity(self, frame: ContactFrame, v: np.ndarray) -> np.ndarray:
        return self._resolve(frame, v).v_plus

    def _jacobian(self, frame: ContactFrame, v: np.ndarray) -> np.ndarray:
        n = v.shape[0]
        if not float(frame.grad @ v) < 0.0:
            return np.eye(n)
        G, AiG, W = self._contact(frame)
        u = G @ v
        _, _, rotating = self._impulse(W, u)
        scale = float(np.linalg.norm(u))
        dP = np.empty((u.shape[0], u.shape[0]))
        for j in range(u.shape[0]):
            def P_at(step, j=j):
                du = np.zeros_like(u)
                du[j] = step
                return self._impulse(W, u + du)[0]
            if rotating:
                h = 1e-3 * scale
                dP[:, j] = (8 * (P_at(h) - P_at(-h)) - (P_at(2 * h) - P_at(-2 * h))) / (12 * h)
            else:
                h = 1e-6 * scale
                dP[:, j] = (P_at(h) - P_at(-h)) / (2 * h)
        return np.eye(n) + AiG @ dP @ G
