"""Micro-reliefs of rough surfaces: the probability space (G, P) of paper §2.

A relief is the statistics of the micro-relief g of eq. (2.2): a distribution of facet normals
N = n° cos α + l sin α (l a unit vector of the tangent space, A-orthogonal to n°) weighted by
true area. The constructive impact law (2.8) averages the smooth impact on one facet,
−(1 + e)(N, v) N, over the facets G* = {(N, v) < 0} that the incoming velocity v reaches, with
the weight (N, v) dP of (2.7) (derivation: docs/rough-impact.md). :class:`hybrid.RoughImpact`
turns a relief into an impact law.

Everything here is expressed in the plane Π(v) of n° and v (paper property 2°). Write
v = |v| (sin β û − cos β n°), β the angle of attack, û = v_l / |v_l|. For each facet the
relief reports its components along n° (``normal = cos α``), along û (``tangent``) and the
squared length of the rest (``perp2``). Then (2.8) reads

    Δv = (1 + e) |v| (a(β) n° + b(β) û),   (a, b) = −S₁ / S₀,
    S₀ = ∫_{G*} (N, v̂) dP,   S₁ = ∫_{G*} (N, v̂)² N dP,   v̂ = v / |v|.

It is evaluated as "all facets minus the facets not reached": S = S_G − S_H, where the integral
over G comes in closed form from the tilt moments of :meth:`Relief.moments` (this is the
unshaded form (2.10), misprint corrected) and H = G ∖ G* is returned by the hook
:meth:`Relief._hidden` as a deterministic quadrature (:class:`Facets`). This keeps the law
exact and smooth near normal incidence (where H is empty or tiny), which the stability analysis
of §4 needs. The kernel is the public :meth:`Relief.plane_jump`, with its derivative
:meth:`Relief.plane_jacobian`.

On a physical surface (a constraint with ``tangent``) the law's integrands carry the factor
1/(νᵀWν) of each facet's micro-impact and are no longer polynomial in N: it integrates them on
:meth:`Relief.reached_facets`, a signed quadrature of G* (all facets from the tilt quadrature,
times trapezoid azimuths in 3-D, minus the hidden facets; explicit profiles give the reached
facets themselves), in the contact space of dimension 2 or 3.

Reliefs
-------
:class:`Sawtooth`
    Planar piecewise-linear profile, |g′| = tan α (the example of §2).
:class:`ConstantSlope`
    Isotropic, fixed tilt α, azimuth uniform in the tangent space (any n ≥ 2).
:class:`SlopeDistribution`
    Isotropic with Beckmann (Gaussian) or GGX (Trowbridge–Reitz) slopes; Smith's masking.
:class:`Profile`
    An explicit periodic profile x₂ = g(x₁) with exact shading by ray casting.

Planar reliefs (Sawtooth, Profile) are ridged: in n ≥ 3 their x₁ axis is taken along the
incoming tangential velocity v_l (the ridges are perpendicular to the motion), so the law is the
planar one in Π(v) and is equivariant under rotations about n°.

Layout: ``_base`` (the interface, :class:`Facets`, :class:`TiltMoments` and the kernel),
``_quadrature`` (Gauss–Legendre rules), ``_tilts`` (fixed tilts), ``_microfacet`` (random
slopes), ``_profile`` (explicit profiles); the public names are re-exported here.
"""

from ._base import Facets as Facets
from ._base import Relief as Relief
from ._base import TiltMoments as TiltMoments
from ._base import check_tan_beta as check_tan_beta
from ._microfacet import SlopeDistribution as SlopeDistribution
from ._microfacet import SlopeModel as SlopeModel
from ._profile import Profile as Profile
from ._tilts import ConstantSlope as ConstantSlope
from ._tilts import Sawtooth as Sawtooth

__all__ = [
    "ConstantSlope",
    "Facets",
    "Profile",
    "Relief",
    "Sawtooth",
    "SlopeDistribution",
    "SlopeModel",
    "TiltMoments",
    "check_tan_beta",
]
