"""A particle bouncing on a vibrating rough surface of revolution (paper §4).

The particle (unit mass, A = I) has q = (x, y, z) (``dim=3``) or q = (x, z) (``dim=2``) and falls
under gravity −g onto the surface

    z = s(t) + h(r),   s(t) = a sin ωt,   Γ = a ω² / g,   r = |(x, y)|,

with h(0) = 0, h′(0) = 0, h″(0) = 1/ρ (by default the paraboloid h = r²/(2ρ)). The constraint is
f = z − s(t) − h(r) ≥ 0 with ∇f = (−k(r) x, −k(r) y, 1), k(r) = h′(r)/r (smooth at r = 0,
k(0) = 1/ρ), and surface velocity w = (0, 0, ṡ), so each impact acts on v − w about the local
normal of the macro-surface. The impact law is the rough law (2.8) ``RoughImpact(relief, e)``
(:class:`RoughBowl`) or any other law (:class:`VibratingBowl`).

Along the axis (x = y = 0) the impacts are direct, so the vertical motion is the bouncing ball on
a vibrating table with the restitution κ of (4.2). Its period-m orbit (one impact every m periods
of s) is, with U = π m g / ω (NOTES.md),

    cos φ* = π m (1 − κ) / ((1 + κ) Γ),   v_z₊ = U,   v_z₋ = −U,   ṡ(φ*) = U (1 − κ)/(1 + κ),

and the linearized impact law gives Δv_l = −λ v_l (4.1). The transverse return map
(:func:`transverse_matrix`, derived there) gives the stability condition (4.3):

    0 < 1/ρ < B,   B = (2 − λ)(1 + κ) / (2 π² m² (1 + κ − λ))   (ρ in units of g/ω²).
"""

from __future__ import annotations

import enum
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, field, fields

import numpy as np
from scipy.optimize import brentq

from hybrid import (
    Constraint,
    ImpactSection,
    MechanicalSystem,
    ParabolicFlow,
    PeriodicOrbit,
    PoincareMap,
    RoughImpact,
    find_periodic_orbit,
)
from hybrid._validate import (
    check_int,
    check_interval,
    check_nonnegative,
    check_positive,
    check_real,
)
from hybrid.laws import ImpactLaw
from hybrid.laws.newton import check_restitution
from hybrid.relief import Relief
from systems.bouncing_ball import period_m_stability_interval

__all__ = [
    "AxialOrbit",
    "MultiplierKind",
    "Paraboloid",
    "RoughBowl",
    "Shape",
    "SphericalCap",
    "VibratingBowl",
    "centered_gamma",
    "critical_curvature",
    "impact_parameters",
    "law_parameters",
    "stability_bound",
    "transverse_matrix",
    "vertical_band",
    "vertical_matrix",
]


# ---------------------------------------------------------------------------------------------
# validation
# ---------------------------------------------------------------------------------------------

def _dim(dim) -> int:
    if isinstance(dim, bool) or not isinstance(dim, (int, np.integer)) or dim not in (2, 3):
        raise ValueError(f"`dim` must be 2 (q = (x, z)) or 3 (q = (x, y, z)); got {dim!r}.")
    return int(dim)


def _period(m) -> int:
    return check_int(m, "m", 1)


# ---------------------------------------------------------------------------------------------
# surfaces of revolution
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Shape(ABC):
    """A smooth surface of revolution z = h(r) with h(0) = h′(0) = 0 and h″(0) = 1/ρ.

    Subclasses implement :meth:`height` and :meth:`slope_over_r`; all methods accept arrays.

    Parameters
    ----------
    rho : float
        Radius of curvature at the apex, ρ > 0.
    """

    rho: float

    def __post_init__(self):
        object.__setattr__(self, "rho", check_positive(self.rho, "rho"))

    @abstractmethod
    def height(self, r):
        """h(r), same shape as r.

        Parameters
        ----------
        r : float or array_like
            Distance r ≥ 0 from the axis (same length unit as ρ).

        Returns
        -------
        ndarray, same shape as `r`
            Height of the surface above its apex, h(r) ≥ 0 for a convex bowl.
        """

    @abstractmethod
    def slope_over_r(self, r):
        """k(r) = h′(r)/r (smooth at r = 0, k(0) = 1/ρ), same shape as r.

        Parameters
        ----------
        r : float or array_like
            Distance r ≥ 0 from the axis.

        Returns
        -------
        ndarray, same shape as `r`
            k(r), in units of 1/length; ∇f = (−k x, [−k y,] 1).
        """

    def slope(self, r):
        """h′(r), same shape as r.

        Parameters
        ----------
        r : float or array_like
            Distance r ≥ 0 from the axis.

        Returns
        -------
        ndarray, same shape as `r`
            Slope h′(r) = r k(r) (dimensionless; tan of the tilt of the surface).

        Raises
        ------
        ValueError
            Where :meth:`slope_over_r` raises (e.g. off a :class:`SphericalCap`).
        """
        r = np.asarray(r, dtype=float)
        return r * self.slope_over_r(r)


@dataclass(frozen=True)
class Paraboloid(Shape):
    """h(r) = r²/(2ρ): the surface of (4.3), curvature 1/ρ at the apex.

    Parameters
    ----------
    rho : float
        Radius of curvature at the apex, ρ > 0.
    """

    def height(self, r):
        """h(r) = r²/(2ρ).

        Parameters
        ----------
        r : float or array_like
            Distance from the axis.

        Returns
        -------
        ndarray, same shape as `r`
        """
        r = np.asarray(r, dtype=float)
        return 0.5 * r * r / self.rho

    def slope_over_r(self, r):
        """k(r) = 1/ρ for every r.

        Parameters
        ----------
        r : float or array_like
            Distance from the axis.

        Returns
        -------
        ndarray, same shape as `r`
            Constant 1/ρ.
        """
        return np.full(np.shape(r), 1.0 / self.rho)


@dataclass(frozen=True)
class SphericalCap(Shape):
    """The lower cap of the sphere of radius ρ: h(r) = ρ − √(ρ² − r²), for r < ρ.

    Raises ValueError when evaluated at r ≥ ρ (the particle has left the cap).

    Parameters
    ----------
    rho : float
        Radius ρ > 0 of the sphere (= radius of curvature at the apex).
    """

    def _root(self, r):
        r = np.asarray(r, dtype=float)
        d = self.rho * self.rho - r * r
        if np.any(d <= 0.0):
            raise ValueError(f"the spherical cap of radius rho={self.rho:g} is defined for "
                             f"r < rho; got r = {float(np.max(r)):g}.")
        return np.sqrt(d)

    def height(self, r):
        """h(r) = ρ − √(ρ² − r²).

        Parameters
        ----------
        r : float or array_like
            Distance from the axis, |r| < ρ.

        Returns
        -------
        ndarray, same shape as `r`

        Raises
        ------
        ValueError
            If some |r| ≥ ρ.
        """
        return self.rho - self._root(r)

    def slope_over_r(self, r):
        """k(r) = 1/√(ρ² − r²).

        Parameters
        ----------
        r : float or array_like
            Distance from the axis, |r| < ρ.

        Returns
        -------
        ndarray, same shape as `r`

        Raises
        ------
        ValueError
            If some |r| ≥ ρ.
        """
        return 1.0 / self._root(r)


# ---------------------------------------------------------------------------------------------
# linearized impact parameters and the closed forms of §4
# ---------------------------------------------------------------------------------------------

def impact_parameters(relief: Relief, e: float, dim: int = 3) -> tuple[float, float]:
    """λ of (4.1) and κ of (4.2) for the rough law (2.8) with micro-relief `relief`.

    λ = 2(1 + e) ∫(a, l)² sin²α cos α dP / ∫cos α dP,   1 + κ = (1 + e) ∫cos³α dP / ∫cos α dP,

    from the true-area tilt moments of the relief (:meth:`hybrid.relief.Relief.moments`); a is
    any unit tangent ((a, l)² averages to 1/(dim − 1) for an isotropic relief and is 1 for a
    ridged one, whose ridges are perpendicular to v_l).

    Parameters
    ----------
    relief : hybrid.relief.Relief
    e : float
        Restitution of a smooth micro-impact, in [0, 1].
    dim : int
        2 or 3 degrees of freedom.

    Returns
    -------
    lam, kappa : float
    """
    if not isinstance(relief, Relief):
        raise ValueError(f"`relief` must be a hybrid.relief.Relief; got {type(relief).__name__}.")
    e = check_restitution(e, "e")
    mo = relief.moments(_dim(dim))
    lam = 2.0 * (1.0 + e) * mo.sin2cos_l / mo.cos
    kappa = (1.0 + e) * mo.cos3 / mo.cos - 1.0
    return float(lam), float(kappa)


def law_parameters(law: ImpactLaw, dim: int = 3) -> tuple[float, float]:
    """(λ, κ) of any impact law from its linearization at normal incidence on a plane.

    With A = I, ∇f = e_z and v = −e_z: κ = v_z₊ and λ = 1 − ∂v_l₊/∂v_l from ``law.jacobian``.

    Parameters
    ----------
    law : ImpactLaw
    dim : int

    Returns
    -------
    lam, kappa : float

    Raises
    ------
    ValueError
        When the linearization is not of the form (4.1)–(4.2): the tangential block is not
        (1 − λ) I or couples to the normal velocity, or the post-impact velocity at normal
        incidence has a tangential part.
    """
    if not isinstance(law, ImpactLaw):
        raise ValueError(f"`law` must be an ImpactLaw; got {type(law).__name__}.")
    dim = _dim(dim)
    A, grad, v = np.eye(dim), np.zeros(dim), np.zeros(dim)
    grad[-1], v[-1] = 1.0, -1.0
    vp = law(A, grad, v)
    J = law.jacobian(A, grad, v)
    lam = 1.0 - float(np.mean(np.diag(J)[:-1]))
    off = J.copy()
    off[np.arange(dim - 1), np.arange(dim - 1)] -= 1.0 - lam
    off[-1, -1] = 0.0
    if np.max(np.abs(off)) > 1e-8 or np.max(np.abs(vp[:-1])) > 1e-12:
        raise ValueError(f"`law` {law!r} is not isotropic at normal incidence (its linearization "
                         "is not v_l₊ = (1 − λ) v_l, v_n₊ = −κ v_n).")
    return lam, float(vp[-1])


def stability_bound(lam: float, kappa: float, m: int) -> float:
    """B of (4.3): the axial period-m orbit is transversally stable iff 0 < 1/ρ < B.

    B = (2 − λ)(1 + κ) / (2 π² m² (1 + κ − λ)), 1/ρ in units of ω²/g (ρ in units of g/ω²).
    B ≤ 0 (no stable convex surface) when 1 + κ < λ ≤ 2; B = ±inf at λ = 1 + κ.

    Parameters
    ----------
    lam : float
        Tangential loss λ of (4.1), in [0, 2].
    kappa : float
        Restitution κ of (4.2), in (0, 1].
    m : int
        Impacts every m periods of the surface.

    Returns
    -------
    float
    """
    lam = check_interval(lam, "lam", 0.0, 2.0)
    kappa = check_interval(kappa, "kappa", 0.0, 1.0)
    m = _period(m)
    if not 0.0 < kappa <= 1.0:
        raise ValueError(f"`kappa` must lie in (0, 1]; got {kappa!r}.")
    den = 1.0 + kappa - lam
    num = (2.0 - lam) * (1.0 + kappa)
    if den == 0.0:
        return math.copysign(math.inf, num) if num else math.nan
    return num / (2.0 * math.pi**2 * m * m * den)


def transverse_matrix(lam, kappa, m, inv_rho, *, g=1.0, omega=1.0) -> np.ndarray:
    """The linear transverse return map of the axial period-m orbit, (x, v_x)₊ ↦ (x, v_x)₊.

    Free flight for T = 2πm/ω: x ← x + T v_x. At the impact the local normal is tilted by −x/ρ,
    n ≈ (−x/ρ, 1), l ≈ (1, x/ρ), and the relative approach velocity is u_z = −2U/(1 + κ),
    U = πmg/ω; the tangential part v_x + (x/ρ) u_z is multiplied by 1 − λ, the normal part
    u_z by −κ, so v_x₊ = (1 − λ) v_x − (1 + κ − λ) (2U/(1 + κ)) x/ρ. Hence

        M = [[1, T], [−c, 1 − λ − cT]],   c = 2U(1 + κ − λ) / ((1 + κ) ρ),

    det M = 1 − λ, tr M = 2 − λ − cT; the flip tr M = −(1 + det M) is 1/ρ = B of (4.3).

    Parameters
    ----------
    lam : float
        Tangential loss λ of (4.1), in [0, 2].
    kappa : float
        Restitution κ of (4.2), in [0, 1].
    m : int
        Impacts every m periods of the surface, ≥ 1.
    inv_rho : float
        Apex curvature 1/ρ, in 1/length (in units of ω²/g with the defaults g = ω = 1).
    g : float
        Gravity.
    omega : float
        Angular frequency ω of the surface.

    Returns
    -------
    ndarray, shape (2, 2)
        M acting on (x, v_x) just after an impact.

    Raises
    ------
    ValueError
        If `m` is not an int ≥ 1.
    """
    m = _period(m)
    lam = check_interval(lam, "lam", 0.0, 2.0)
    kappa = check_interval(kappa, "kappa", 0.0, 1.0)
    inv_rho = check_real(inv_rho, "inv_rho")
    T = 2.0 * math.pi * m / omega
    U = math.pi * m * g / omega
    c = 2.0 * U * (1.0 + kappa - lam) / (1.0 + kappa) * inv_rho
    return np.array([[1.0, T], [-c, 1.0 - lam - c * T]])


def vertical_matrix(kappa, gamma, m, *, g=1.0, omega=1.0) -> np.ndarray:
    """The linear vertical return map of the axial period-m orbit, (t, v_z)₊ ↦ (t, v_z)₊.

    The bouncing ball on the table s = a sin ωt with restitution κ (derivation in the tests):
    J = [[1, (1 + κ)/g], [(1 + κ) s̈*, κ² + (1 + κ)² s̈*/g]], s̈* = −Γ g sin φ*, so det J = κ²
    and tr J = 1 + κ² − (1 + κ)² Γ sin φ*.

    Parameters
    ----------
    kappa : float
        Restitution κ of (4.2), in [0, 1].
    gamma : float
        Γ = a ω² / g; must exceed Γ_m.
    m : int
        Impacts every m periods of the surface, ≥ 1.
    g : float
        Gravity.
    omega : float
        Angular frequency ω of the surface (J does not depend on it).

    Returns
    -------
    ndarray, shape (2, 2)
        J acting on (t, v_z) just after an impact.

    Raises
    ------
    ValueError
        If `kappa` is not in [0, 1], `m` is not an int ≥ 1, or Γ ≤ Γ_m (no orbit).
    """
    m = _period(m)
    gm = period_m_stability_interval(kappa, m)[0]
    if not gamma > gm:
        raise ValueError(f"`gamma` must exceed Γ_m = {gm:.6g}; got {gamma!r}.")
    sdd = -g * math.sqrt(gamma * gamma - gm * gm)
    return np.array([[1.0, (1.0 + kappa) / g],
                     [(1.0 + kappa) * sdd, kappa**2 + (1.0 + kappa) ** 2 * sdd / g]])


def vertical_band(kappa: float, m: int) -> tuple[float, float]:
    """(Γ_m, Γ_pd): the vertical period-m orbit exists for Γ > Γ_m, is stable up to Γ_pd
    (the bouncing ball with restitution κ: ``bouncing_ball.period_m_stability_interval``).

    Parameters
    ----------
    kappa : float
        Restitution κ of (4.2), in [0, 1].
    m : int
        Impacts every m periods of the surface, ≥ 1.

    Returns
    -------
    gamma_m, gamma_pd : float
        Existence and period-doubling thresholds of Γ = a ω² / g.

    Raises
    ------
    ValueError
        If `kappa` is not in [0, 1] or `m` is not an int ≥ 1.
    """
    return period_m_stability_interval(kappa, _period(m))


def centered_gamma(kappa: float, m: int) -> float:
    """The Γ in the middle of the stable band where tr J_vertical = 0 (multipliers ±iκ):
    Γ sin φ* = (1 + κ²)/(1 + κ)², i.e. Γ = √(Γ_m² + ((1 + κ²)/(1 + κ)²)²).

    Parameters
    ----------
    kappa : float
        Restitution κ of (4.2), in [0, 1].
    m : int
        Impacts every m periods of the surface, ≥ 1.

    Returns
    -------
    float
        Γ, in (Γ_m, Γ_pd).

    Raises
    ------
    ValueError
        If `kappa` is not in [0, 1] or `m` is not an int ≥ 1.
    """
    kappa = check_restitution(kappa, "kappa")
    gm = period_m_stability_interval(kappa, _period(m))[0]
    return math.hypot(gm, (1.0 + kappa**2) / (1.0 + kappa) ** 2)


# ---------------------------------------------------------------------------------------------
# the system
# ---------------------------------------------------------------------------------------------

class MultiplierKind(enum.Enum):
    """Which motion a Floquet multiplier of the axial orbit belongs to."""

    #: eigenvector in (phase, v_z): the bouncing ball along the axis
    VERTICAL = "vertical"
    #: eigenvector in (x, [y], v_x, [v_y]): deviation from the axis
    TRANSVERSE = "transverse"


@dataclass(frozen=True)
class VibratingBowl:
    """A particle on the vibrating surface of revolution z = a sin ωt + h(r), any impact law.

    Parameters
    ----------
    rho : float
        Apex radius of curvature ρ > 0.
    gamma : float
        Γ = a ω² / g ≥ 0.
    law : ImpactLaw
        Law of the impacts, applied to v − w about the local normal of the surface.
    dim : {2, 3}
        q = (x, z) or q = (x, y, z).
    g, omega : float
        Gravity and angular frequency of the surface.
    shape : Shape, or a Shape subclass, optional
        The surface h(r) (default :class:`Paraboloid`); a class is called with `rho`, an
        instance must have ``shape.rho == rho``.

    Attributes
    ----------
    system : MechanicalSystem
        Unit mass, force (0, [0,] −g), one constraint "surface", period 2π/ω.
    amplitude : float
        a = Γ g / ω².
    """

    rho: float
    gamma: float
    law: ImpactLaw
    dim: int = 3
    g: float = 1.0
    omega: float = 1.0
    shape: Shape | type | None = None
    system: MechanicalSystem = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "rho", check_positive(self.rho, "rho"))
        object.__setattr__(self, "gamma", check_nonnegative(self.gamma, "gamma"))
        if not isinstance(self.law, ImpactLaw):
            raise ValueError(f"`law` must be an ImpactLaw; got {type(self.law).__name__}.")
        object.__setattr__(self, "dim", _dim(self.dim))
        object.__setattr__(self, "g", check_positive(self.g, "g"))
        object.__setattr__(self, "omega", check_positive(self.omega, "omega"))
        shape = self.shape
        if shape is None:
            shape = Paraboloid(self.rho)
        elif isinstance(shape, type) and issubclass(shape, Shape):
            shape = shape(self.rho)
        elif not isinstance(shape, Shape):
            raise ValueError("`shape` must be a Shape (e.g. SphericalCap(rho)) or a Shape "
                             f"subclass; got {type(shape).__name__}.")
        if abs(shape.rho - self.rho) > 1e-12 * self.rho:
            raise ValueError(f"`shape` has apex radius {shape.rho!r}, but `rho` is {self.rho!r}.")
        object.__setattr__(self, "shape", shape)
        object.__setattr__(self, "system", self._build())

    @property
    def amplitude(self) -> float:
        return self.gamma * self.g / self.omega**2

    @property
    def period(self) -> float:
        """2π/ω."""
        return 2.0 * math.pi / self.omega

    def with_rho(self, rho: float) -> VibratingBowl:
        """The same bowl with apex radius `rho` (the shape family is kept).

        Parameters
        ----------
        rho : float
            New apex radius of curvature ρ > 0.

        Returns
        -------
        VibratingBowl
            Of the same class (a :class:`RoughBowl` stays one), with every other parameter
            unchanged and a shape ``type(self.shape)(rho)``.

        Raises
        ------
        ValueError
            If `rho` is not positive and finite.
        """
        return _replace_rho(self, rho)

    def _build(self) -> MechanicalSystem:
        a, om, shape, n = self.amplitude, self.omega, self.shape, self.dim

        def gap(t, q):
            q = np.asarray(q, dtype=float)
            r = np.sqrt(np.sum(q[:-1] ** 2, axis=0))
            return q[-1] - a * np.sin(om * t) - shape.height(r)

        def gradient(t, q):
            q = np.asarray(q, dtype=float)
            r = np.sqrt(np.sum(q[:-1] ** 2, axis=0))
            out = np.empty_like(q)
            out[:-1] = -shape.slope_over_r(r) * q[:-1]
            out[-1] = 1.0
            return out

        def velocity(t, q):
            out = np.zeros(np.shape(q))
            out[-1] = a * om * np.cos(om * t)
            return out

        surface = Constraint(gap, gradient, velocity, law=self.law, name="surface",
                             vectorized=True)
        force = np.zeros(n)
        force[-1] = -self.g

        def gravity(t, q, v):
            return force

        return MechanicalSystem(np.eye(n), gravity, [surface], period=2.0 * math.pi / om)

    # -- the axial orbit --------------------------------------------------------------------

    @property
    def linearized_law(self) -> tuple[float, float]:
        """(λ, κ) of the law at normal incidence (:func:`law_parameters`)."""
        return law_parameters(self.law, self.dim)

    def poincare_map(self, **simulate_options) -> PoincareMap:
        """The return map to the surface (state just after each impact), one impact per map.

        The flow between impacts is the exact parabola (:class:`hybrid.ParabolicFlow`, steps
        ≤ T/16 so that the guard samples resolve the moving surface).

        Parameters
        ----------
        **simulate_options
            Passed to :class:`hybrid.PoincareMap` (e.g. ``iterates``, ``max_time``, ``flow``,
            ``rtol``, ``atol``); they override the defaults ``flow=ParabolicFlow(max_step=T/16)``,
            ``rtol=1e-10``, ``atol=1e-12``.

        Returns
        -------
        PoincareMap
            On ``ImpactSection(0)`` of :attr:`system`.

        Raises
        ------
        ValueError
            For an option :class:`hybrid.PoincareMap` does not accept.
        """
        opts = {"flow": ParabolicFlow(max_step=self.period / 16), "rtol": 1e-10, "atol": 1e-12}
        opts.update(simulate_options)
        return PoincareMap(self.system, ImpactSection(0), **opts)

    def axial_guess(self, m: int):
        """The analytic axial period-m orbit (t*, q*, v*) just after an impact.

        The bouncing ball with restitution κ of the law: cos φ* = πm(1 − κ)/((1 + κ)Γ),
        sin φ* > 0, v_z₊ = πmg/ω, z* = a sin φ*.

        Parameters
        ----------
        m : int
            One impact every m periods of the surface, ≥ 1.

        Returns
        -------
        t : float
            Impact time φ*/ω, in (0, T/4].
        q : ndarray, shape (dim,)
            (0, [0,] a sin φ*): on the axis, on the surface.
        v : ndarray, shape (dim,)
            (0, [0,] πmg/ω): the post-impact velocity.

        Raises
        ------
        ValueError
            When `m` is not an int ≥ 1, κ ≤ 0 (the particle does not rebound) or Γ ≤ Γ_m (no
            such orbit); also when the law is not isotropic at normal incidence
            (:func:`law_parameters`).
        """
        m = _period(m)
        _, kappa = self.linearized_law
        if not kappa > 0.0:
            raise ValueError(f"the normal restitution at normal incidence is κ = {kappa:.6g} "
                             "≤ 0: the particle does not rebound, there is no axial orbit.")
        gm = period_m_stability_interval(kappa, m)[0]
        if not self.gamma > gm:
            raise ValueError(f"`gamma` = {self.gamma!r} must exceed Γ_m = πm(1 − κ)/(1 + κ) = "
                             f"{gm:.6g} (κ = {kappa:.6g}, m = {m}) for an axial period-{m} "
                             "orbit.")
        phi = math.acos(gm / self.gamma)
        t = phi / self.omega
        q = np.zeros(self.dim)
        q[-1] = self.amplitude * math.sin(phi)
        v = np.zeros(self.dim)
        v[-1] = math.pi * m * self.g / self.omega
        return t, q, v

    def axial_orbit(self, m: int, *, start=None, tol: float = 1e-10, **simulate_options):
        """The axial period-m orbit, refined on the full system, with classified multipliers.

        Parameters
        ----------
        m : int
            One impact every m periods of the surface.
        start : AxialOrbit or (t, q, v), optional
            Initial guess (default :meth:`axial_guess`). The axial orbit does not depend on ρ,
            so an orbit of another ρ is an exact start: Newton then stops after the single
            linearization that gives the multipliers.
        tol : float
            Newton tolerance of :func:`hybrid.find_periodic_orbit`.
        **simulate_options
            Passed to :meth:`poincare_map`.

        Returns
        -------
        AxialOrbit

        Raises
        ------
        ValueError
            κ ≤ 0 or Γ ≤ Γ_m (no vertical orbit).
        hybrid.ConvergenceError
            Newton's method failed.
        """
        m = _period(m)
        if start is None:
            t, q, v = self.axial_guess(m)
        elif isinstance(start, AxialOrbit):
            t, q, v = start.orbit.t, start.orbit.q, start.orbit.v
        else:
            t, q, v = start
        orbit = find_periodic_orbit(self.poincare_map(**simulate_options), t, q, v, tol=tol)
        if len(orbit.impacts) != 1 or not math.isclose(
                orbit.trajectory.t[-1] - orbit.trajectory.t[0], m * self.period, rel_tol=1e-6):
            raise ValueError(f"Newton converged to an orbit with {len(orbit.impacts)} impacts "
                             f"over {orbit.trajectory.t[-1] - orbit.trajectory.t[0]:.6g}, not "
                             f"the axial period-{m} orbit.")
        return AxialOrbit.from_orbit(orbit, m, self.dim)


def _replace_rho(bowl: VibratingBowl, rho: float) -> VibratingBowl:
    shape = type(bowl.shape)
    if isinstance(bowl, RoughBowl):
        return RoughBowl(rho, bowl.gamma, bowl.relief, bowl.e, dim=bowl.dim, g=bowl.g,
                         omega=bowl.omega, shape=shape)
    return VibratingBowl(rho, bowl.gamma, bowl.law, dim=bowl.dim, g=bowl.g, omega=bowl.omega,
                         shape=shape)


@dataclass(frozen=True, init=False)
class RoughBowl(VibratingBowl):
    """A particle on a vibrating rough surface of revolution: the system of §4.

    ``RoughBowl(rho, gamma, relief, e, *, dim=3, g=1.0, omega=1.0, shape=None)``: a
    :class:`VibratingBowl` with the rough impact law ``RoughImpact(relief, e)`` (2.8).

    Parameters
    ----------
    rho, gamma : float
        Apex radius ρ > 0 and Γ = aω²/g ≥ 0.
    relief : hybrid.relief.Relief
        Micro-relief of the surface.
    e : float
        Restitution of a smooth micro-impact, in [0, 1].
    dim : {2, 3}
        q = (x, z) or q = (x, y, z); keyword-only, default 3.
    g : float
        Gravity, > 0; keyword-only, default 1.0.
    omega : float
        Angular frequency ω of the surface, > 0; keyword-only, default 1.0.
    shape : Shape, or a Shape subclass, optional
        The surface h(r) (default :class:`Paraboloid`); a class is called with `rho`, an
        instance must have ``shape.rho == rho``.

    Attributes
    ----------
    lam, kappa : float
        λ (4.1) and κ (4.2) from the relief's moments (:func:`impact_parameters`).
    system : MechanicalSystem
    """

    relief: Relief = None
    e: float = 1.0

    def __init__(self, rho, gamma, relief, e, dim=3, g=1.0, omega=1.0, *, shape=None):
        if not isinstance(relief, Relief):
            raise ValueError("`relief` must be a hybrid.relief.Relief (e.g. "
                             f"hybrid.relief.Sawtooth(0.5)); got {type(relief).__name__}.")
        e = check_restitution(e, "e")
        for name, val in (("relief", relief), ("e", e), ("rho", rho), ("gamma", gamma),
                          ("law", RoughImpact(relief, e)), ("dim", dim), ("g", g),
                          ("omega", omega), ("shape", shape)):
            object.__setattr__(self, name, val)
        self.__post_init__()

    @property
    def lam(self) -> float:
        return impact_parameters(self.relief, self.e, self.dim)[0]

    @property
    def kappa(self) -> float:
        return impact_parameters(self.relief, self.e, self.dim)[1]

    @property
    def linearized_law(self) -> tuple[float, float]:
        """(λ, κ) from (4.1)–(4.2) (:func:`impact_parameters`)."""
        return impact_parameters(self.relief, self.e, self.dim)


@dataclass(frozen=True)
class AxialOrbit(PeriodicOrbit):
    """The axial period-m orbit (a :class:`hybrid.PeriodicOrbit`) with its multipliers split
    into vertical and transverse.

    The reduced coordinates of the impact section are (t mod T, x, [y], v_x, [v_y], v_z) (z is
    solved from f = 0). A multiplier is VERTICAL when its eigenvector lies in (phase, v_z) and
    TRANSVERSE when it lies in (x, [y], v_x, [v_y]); the reflection x ↦ −x maps the orbit to
    itself, so the Jacobian is block diagonal and every eigenvector is one or the other (when a
    vertical and a transverse multiplier coincide the blocks' spectra are used instead).

    Attributes
    ----------
    m : int
        Impacts every m periods of the surface.
    dim : int
        2 (x, z) or 3 (x, y, z).

    All attributes of :class:`hybrid.PeriodicOrbit` (``t, q, v, multipliers, eigenvectors,
    jacobian, stable, trajectory, impacts, chart, ...``) are there too.
    """

    m: int = 1
    dim: int = 3

    @classmethod
    def from_orbit(cls, orbit: PeriodicOrbit, m: int, dim: int) -> AxialOrbit:
        """The classification of an axial `orbit` found by :func:`hybrid.find_periodic_orbit`."""
        return cls(**{f.name: getattr(orbit, f.name) for f in fields(PeriodicOrbit)},
                   m=m, dim=dim)

    @property
    def orbit(self) -> PeriodicOrbit:
        """The orbit itself (an AxialOrbit is a PeriodicOrbit)."""
        return self

    def _indices(self):
        labels = list(self.orbit.chart.labels)
        n = self.dim
        vert = [labels.index("t mod T"), labels.index(f"v[{n - 1}]")]
        trans = [i for i in range(len(labels)) if i not in vert]
        return vert, trans

    @property
    def vertical_indices(self) -> list[int]:
        """Indices of (phase, v_z) in the reduced coordinates."""
        return self._indices()[0]

    @property
    def transverse_indices(self) -> list[int]:
        """Indices of (x, [y], v_x, [v_y]) in the reduced coordinates."""
        return self._indices()[1]


    @property
    def kinds(self) -> tuple:
        """MultiplierKind of each multiplier, from the weight of its eigenvector."""
        V = self.orbit.eigenvectors
        vert = self.vertical_indices
        w = np.sum(np.abs(V[vert]) ** 2, axis=0) / np.sum(np.abs(V) ** 2, axis=0)
        return tuple(MultiplierKind.VERTICAL if wk > 0.5 else MultiplierKind.TRANSVERSE
                     for wk in w)

    @property
    def coupling(self) -> float:
        """Largest entry of the off-diagonal blocks of the Jacobian (0 in exact arithmetic)."""
        J = self.orbit.jacobian
        v, t = self._indices()
        return float(max(np.max(np.abs(J[np.ix_(v, t)])), np.max(np.abs(J[np.ix_(t, v)]))))

    def _select(self, kind: MultiplierKind) -> np.ndarray:
        kinds = self.kinds
        nv = sum(k is MultiplierKind.VERTICAL for k in kinds)
        if nv == 2:
            return self.multipliers[[k is kind for k in kinds]]
        v, t = self._indices()  # degenerate eigenspaces mix: use the blocks' spectra
        idx = v if kind is MultiplierKind.VERTICAL else t
        mu = np.linalg.eigvals(self.orbit.jacobian[np.ix_(idx, idx)]).astype(complex)
        return mu[np.argsort(-np.abs(mu), kind="stable")]

    @property
    def vertical_multipliers(self) -> np.ndarray:
        """The two multipliers of the motion along the axis, shape (2,)."""
        return self._select(MultiplierKind.VERTICAL)

    @property
    def transverse_multipliers(self) -> np.ndarray:
        """The 2(dim − 1) multipliers of deviations from the axis (each twice in 3-D)."""
        return self._select(MultiplierKind.TRANSVERSE)

    @property
    def transverse_radius(self) -> float:
        """Spectral radius of the transverse multipliers."""
        return float(np.max(np.abs(self.transverse_multipliers)))

    @property
    def vertical_radius(self) -> float:
        return float(np.max(np.abs(self.vertical_multipliers)))

    @property
    def transverse_block(self) -> np.ndarray:
        """The (x, v_x) block of the Jacobian, shape (2, 2) (compare :func:`transverse_matrix`)."""
        labels = list(self.orbit.chart.labels)
        i, j = labels.index("q[0]"), labels.index("v[0]")
        return self.orbit.jacobian[np.ix_([i, j], [i, j])]

    @property
    def vertical_block(self) -> np.ndarray:
        """The (phase, v_z) block of the Jacobian, shape (2, 2) (see :func:`vertical_matrix`)."""
        v = self.vertical_indices
        return self.orbit.jacobian[np.ix_(v, v)]


def critical_curvature(bowl: VibratingBowl, m: int, *, start: float = 0.02,
                       xtol: float = 1e-12, orbit: AxialOrbit | None = None,
                       **simulate_options) -> tuple[float, int]:
    """The 1/ρ at which a transverse multiplier of the axial orbit leaves the unit circle.

    Root of (transverse spectral radius − 1) in 1/ρ (units ω²/g), from the full numerical
    monodromy of the axial period-m orbit of ``bowl.with_rho(1/x)``. The bracket comes from a
    scan from `start` (doubling while stable, halving while unstable); the axial orbit is
    found once and reused (it does not depend on ρ).

    Parameters
    ----------
    bowl : VibratingBowl
        Everything but ρ.
    m : int
    start : float
        First 1/ρ of the scan, in units of ω²/g.
    xtol : float
        Absolute tolerance on 1/ρ (units ω²/g) of Brent's method (relative tolerance 1e-10).
    orbit : AxialOrbit, optional
        An axial orbit of the same bowl at any ρ.
    **simulate_options
        Passed to :meth:`VibratingBowl.poincare_map`.

    Returns
    -------
    inv_rho : float
        The critical 1/ρ in units of ω²/g.
    evaluations : int
        Monodromy evaluations used.

    Raises
    ------
    ValueError
        If no stable 1/ρ is found down to 2⁻¹⁶·`start` (e.g. for 1 + κ < λ, where (4.3) has
        B < 0), or no unstable one up to 2²⁰·`start`.
    """
    m = _period(m)
    start = check_positive(start, "start")
    unit = bowl.omega**2 / bowl.g
    ref = bowl.axial_orbit(m, **simulate_options) if orbit is None else orbit
    count = [0]

    def excess(x):
        count[0] += 1
        ax = bowl.with_rho(1.0 / (x * unit)).axial_orbit(m, start=ref, **simulate_options)
        return ax.transverse_radius - 1.0

    x = start
    if excess(x) < 0:
        for _ in range(20):
            if excess(2.0 * x) > 0:
                lo, hi = x, 2.0 * x
                break
            x *= 2.0
        else:
            raise ValueError(f"no transversally unstable 1/ρ found up to {2 * x:g} ω²/g.")
    else:
        for _ in range(16):
            if excess(0.5 * x) < 0:
                lo, hi = 0.5 * x, x
                break
            x *= 0.5
        else:
            raise ValueError("no transversally stable 1/ρ found down to "
                             f"{0.5 * x:.3g} ω²/g: every surface is unstable.")
    root = brentq(excess, lo, hi, xtol=xtol, rtol=1e-10)
    return float(root), count[0]
