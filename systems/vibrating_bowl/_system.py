"""The system of §4: :class:`VibratingBowl` (any impact law) and :class:`RoughBowl` (2.8)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from functools import partial

import numpy as np

from hybrid import (
    Constraint,
    ImpactLaw,
    ImpactSection,
    MechanicalSystem,
    ParabolicFlow,
    PoincareMap,
    RoughImpact,
    check_nonnegative,
    check_positive,
    check_restitution,
    find_periodic_orbit,
)
from hybrid.relief import Relief
from systems.bouncing_ball import period_m_stability_interval

from ._axial import AxialOrbit
from ._shapes import Paraboloid, Shape
from ._theory import check_dim, check_m, impact_parameters, law_parameters

__all__ = ["RoughBowl", "VibratingBowl"]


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
        The surface h(r) (default :class:`Paraboloid`). A class is called with `rho`; an
        instance is the family and its other parameters: `rho` rules, so an instance of another
        apex radius is remade as ``dataclasses.replace(shape, rho=rho)`` (this is what makes
        ``dataclasses.replace(bowl, rho=3.0)`` work). ``bowl.shape`` is always the instance.

    Attributes
    ----------
    system : MechanicalSystem
        Unit mass, force (0, [0,] −g), one constraint "surface", period 2π/ω.
    amplitude : float
        a = Γ g / ω².

    Notes
    -----
    A frozen dataclass: ``dataclasses.replace(bowl, gamma=2.0)`` builds a new, validated bowl.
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
        object.__setattr__(self, "dim", check_dim(self.dim))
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
        elif shape.rho != self.rho:
            shape = dataclasses.replace(shape, rho=self.rho)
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
        return dataclasses.replace(self, rho=rho)

    def _build(self) -> MechanicalSystem:
        a, om, n = self.amplitude, self.omega, self.dim
        surface = Constraint(partial(_gap, a=a, om=om, shape=self.shape),
                             partial(_gradient, shape=self.shape),
                             partial(_velocity, a=a, om=om), law=self.law, name="surface",
                             vectorized=True)
        force = np.zeros(n)
        force[-1] = -self.g
        return MechanicalSystem(np.eye(n), partial(_gravity, force=force), [surface],
                                period=2.0 * math.pi / om)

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
        m = check_m(m)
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
        m = check_m(m)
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


# The callables of the surface are module-level functions bound with functools.partial, so
# that a bowl and its system pickle (hybrid.sweep).

def _gap(t, q, *, a, om, shape):
    q = np.asarray(q, dtype=float)
    r = np.sqrt(np.sum(q[:-1] ** 2, axis=0))
    return q[-1] - a * np.sin(om * t) - shape.height(r)


def _gradient(t, q, *, shape):
    q = np.asarray(q, dtype=float)
    r = np.sqrt(np.sum(q[:-1] ** 2, axis=0))
    out = np.empty_like(q)
    out[:-1] = -shape.slope_over_r(r) * q[:-1]
    out[-1] = 1.0
    return out


def _velocity(t, q, *, a, om):
    out = np.zeros(np.shape(q))
    out[-1] = a * om * np.cos(om * t)
    return out


def _gravity(t, q, v, *, force):
    return force


@dataclass(frozen=True, init=False)
class RoughBowl(VibratingBowl):
    """A particle on a vibrating rough surface of revolution: the system of §4.

    ``RoughBowl(rho, gamma, relief, e, dim=3, g=1.0, omega=1.0, *, shape=None)``: a
    :class:`VibratingBowl` with the rough impact law ``RoughImpact(relief, e)`` (2.8), which
    follows `relief` and `e` (``dataclasses.replace(bowl, e=0.5)`` changes the law too).

    Parameters
    ----------
    rho, gamma : float
        Apex radius ρ > 0 and Γ = aω²/g ≥ 0.
    relief : hybrid.relief.Relief
        Micro-relief of the surface.
    e : float
        Restitution of a smooth micro-impact, in [0, 1].
    dim : {2, 3}
        q = (x, z) or q = (x, y, z); default 3.
    g : float
        Gravity, > 0; default 1.0.
    omega : float
        Angular frequency ω of the surface, > 0; default 1.0.
    shape : Shape, or a Shape subclass, optional
        The surface h(r) (default :class:`Paraboloid`; see :class:`VibratingBowl`).

    Attributes
    ----------
    law : RoughImpact
        ``RoughImpact(relief, e)``.
    lam, kappa : float
        λ (4.1) and κ (4.2) from the relief's moments (:func:`impact_parameters`).
    system : MechanicalSystem
    """

    # the law is derived from (relief, e), so it is not an argument (dataclasses.replace)
    law: ImpactLaw = field(init=False, default=None)  # type: ignore[assignment]
    relief: Relief = None  # type: ignore[assignment]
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
        """λ of (4.1) (:func:`impact_parameters`)."""
        return impact_parameters(self.relief, self.e, self.dim)[0]

    @property
    def kappa(self) -> float:
        """κ of (4.2) (:func:`impact_parameters`)."""
        return impact_parameters(self.relief, self.e, self.dim)[1]

    @property
    def linearized_law(self) -> tuple[float, float]:
        """(λ, κ) from (4.1)–(4.2) (:func:`impact_parameters`)."""
        return impact_parameters(self.relief, self.e, self.dim)
