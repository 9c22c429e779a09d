"""Reliefs with one fixed tilt α: :class:`Sawtooth` (planar) and :class:`ConstantSlope`."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .._validate import check_int, check_nonnegative
from ._base import Facets, Relief, TiltMoments
from ._quadrature import gl, sphere_weight_norm

__all__ = ["ConstantSlope", "Sawtooth", "azimuth_facets"]


@dataclass(frozen=True)
class Sawtooth(Relief):
    """Piecewise-linear planar profile with |g′| = slope = tan α (the example of paper §2).

    Facets have normals n° cos α ∓ û sin α with equal true area ("lifts" and "drops"). In
    n ≥ 3 the profile runs along the incoming tangential velocity v_l (ridges perpendicular to
    the motion), so the law is the planar one in the plane of v and n°. In n = 2 it coincides
    with :class:`ConstantSlope`.

    Closed forms (derived in docs/rough-impact.md; the printed (2.11)–(2.13) carry misprints):

    - β < π/2 − α (all facets reached, corrected 2.12):
      Δv = (1 + e)[n° (v_l²/|v_n| sin²α + |v_n| cos²α) − 2 v_l sin²α];
    - β ≥ π/2 − α (only the facets facing the motion, corrected 2.13):
      Δv = (1 + e)(|v_l| sin α + |v_n| cos α)(−sin α sgn v_l, cos α);
    - μ = 2 tan²α tan β / (tan²α tan²β + 1), resp. tan α (3.1), continuous at β = π/2 − α.

    Parameters
    ----------
    slope : float
        tan α ≥ 0.
    """

    slope: float
    planar: ClassVar[bool] = True

    def __post_init__(self):
        object.__setattr__(self, "slope", check_nonnegative(self.slope, "slope"))

    @property
    def alpha(self) -> float:
        """Tilt α = arctan(slope)."""
        return math.atan(self.slope)

    def _moments(self, dim):
        ca, sa = math.cos(self.alpha), math.sin(self.alpha)
        return TiltMoments(ca, ca ** 3, sa * sa * ca, sa * sa * ca)

    def _tilt_quadrature(self, dim):
        return np.array([self.alpha]), np.array([1.0])

    def _hidden(self, c, s, dim):
        ca, sa = math.cos(self.alpha), math.sin(self.alpha)
        # the facet n° cos α + û sin α faces away iff (N, v̂) = −c cos α + s sin α ≥ 0
        if s * sa - c * ca >= 0.0 and sa > 0.0:
            return Facets(np.array([ca]), np.array([sa]), np.zeros(1), np.array([0.5]))
        return Facets.empty()


@dataclass(frozen=True)
class ConstantSlope(Relief):
    """Isotropic relief with a fixed tilt α = arctan(slope) and uniform azimuth (any n ≥ 2).

    The direction l of the facet tilt is uniform on the unit sphere S^{n−2} of the tangent
    space. By symmetry only the angle φ between l and v_l matters, with density ∝ sin^{n−3} φ
    on [0, π]. A facet is reached iff cos φ < cot α cot β, so for β > π/2 − α the azimuths
    [0, φ*], cos φ* = cot α cot β, are hidden; they are integrated by Gauss–Legendre on [0, φ*]
    where the integrand is smooth (error ~1e-15 with the default 32 nodes). In n = 2 this is
    :class:`Sawtooth`.

    Parameters
    ----------
    slope : float
        tan α ≥ 0.
    nodes : int
        Gauss–Legendre nodes for the hidden azimuths.
    """

    slope: float
    nodes: int = 32

    def __post_init__(self):
        object.__setattr__(self, "slope", check_nonnegative(self.slope, "slope"))
        object.__setattr__(self, "nodes", check_int(self.nodes, "nodes", 2))

    @property
    def alpha(self) -> float:
        """Tilt α = arctan(slope)."""
        return math.atan(self.slope)

    def _moments(self, dim):
        ca, sa = math.cos(self.alpha), math.sin(self.alpha)
        return TiltMoments(ca, ca ** 3, sa * sa * ca, sa * sa * ca / (dim - 1))

    def _tilt_quadrature(self, dim):
        return np.array([self.alpha]), np.array([1.0])

    def _hidden(self, c, s, dim):
        ca, sa = math.cos(self.alpha), math.sin(self.alpha)
        if not (s * sa - c * ca > 0.0):
            return Facets.empty()
        if dim == 2:
            return Facets(np.array([ca]), np.array([sa]), np.zeros(1), np.array([0.5]))
        cphi = min(1.0, c * ca / (s * sa))
        phi, w = gl(0.0, math.acos(cphi), self.nodes)
        w = w * np.sin(phi) ** (dim - 3) / sphere_weight_norm(dim)
        return azimuth_facets(ca, sa, phi, w)


def azimuth_facets(ca, sa, phi, w) -> Facets:
    ca = np.broadcast_to(ca, phi.shape)
    sa = np.broadcast_to(sa, phi.shape)
    return Facets(np.array(ca, dtype=float), sa * np.cos(phi), (sa * np.sin(phi)) ** 2,
                  np.asarray(w, dtype=float))
