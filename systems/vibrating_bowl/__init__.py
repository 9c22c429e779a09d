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
of s) is, with U = π m g / ω (docs/vibrating-bowl.md),

    cos φ* = π m (1 − κ) / ((1 + κ) Γ),   v_z₊ = U,   v_z₋ = −U,   ṡ(φ*) = U (1 − κ)/(1 + κ),

and the linearized impact law gives Δv_l = −λ v_l (4.1). The transverse return map
(:func:`transverse_matrix`, derived there) gives the stability condition (4.3):

    0 < 1/ρ < B,   B = (2 − λ)(1 + κ) / (2 π² m² (1 + κ − λ))   (ρ in units of g/ω²).

Layout: ``_shapes`` (surfaces of revolution), ``_theory`` (the closed forms of §4 and the linear
maps that check them), ``_system`` (:class:`VibratingBowl`, :class:`RoughBowl`), ``_axial``
(:class:`AxialOrbit`, :func:`critical_curvature`); the public names are re-exported here.
"""

from ._axial import AxialOrbit as AxialOrbit
from ._axial import MultiplierKind as MultiplierKind
from ._axial import critical_curvature as critical_curvature
from ._shapes import Paraboloid as Paraboloid
from ._shapes import Shape as Shape
from ._shapes import SphericalCap as SphericalCap
from ._system import RoughBowl as RoughBowl
from ._system import VibratingBowl as VibratingBowl
from ._theory import centered_gamma as centered_gamma
from ._theory import impact_parameters as impact_parameters
from ._theory import law_parameters as law_parameters
from ._theory import stability_bound as stability_bound
from ._theory import transverse_matrix as transverse_matrix
from ._theory import vertical_band as vertical_band
from ._theory import vertical_matrix as vertical_matrix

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
