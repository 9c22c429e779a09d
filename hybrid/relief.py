"""Micro-reliefs of rough surfaces: the probability space (G, P) of paper §2.

A relief is the statistics of the micro-relief g of eq. (2.2): a distribution of facet normals
N = n° cos α + l sin α (l a unit vector of the tangent space, A-orthogonal to n°) weighted by
true area (NOTES.md). The constructive impact law (2.8) averages the smooth impact on one facet,
−(1 + e)(N, v) N, over the facets G* = {(N, v) < 0} that the incoming velocity v reaches, with
the weight (N, v) dP of (2.7). :class:`hybrid.RoughImpact` turns a relief into an impact law.

Everything here is expressed in the plane Π(v) of n° and v (paper property 2°). Write
v = |v| (sin β û − cos β n°), β the angle of attack, û = v_l / |v_l|. For each facet the
relief reports its components along n° (``normal = cos α``), along û (``tangent``) and the
squared length of the rest (``perp2``). Then (2.8) reads

    Δv = (1 + e) |v| (a(β) n° + b(β) û),   (a, b) = −S₁ / S₀,
    S₀ = ∫_{G*} (N, v̂) dP,   S₁ = ∫_{G*} (N, v̂)² N dP,   v̂ = v / |v|.

It is evaluated as "all facets minus the facets not reached": S = S_G − S_H, where the integral
over G comes in closed form from the tilt moments of :meth:`Relief.moments` (this is the
unshaded form (2.10), misprint corrected) and H = G ∖ G* is returned by the hook
:meth:`Relief._hidden` as a deterministic quadrature (:class:`Facets`). This keeps the law exact
and smooth near normal incidence (where H is empty or tiny), which the stability analysis of
§4 needs.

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
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from enum import Enum
from functools import cache
from typing import ClassVar

import numpy as np
from scipy.optimize import brentq
from scipy.special import erfc, gammaln

from ._validate import check_int, check_nonnegative, check_positive

__all__ = [
    "ConstantSlope",
    "Facets",
    "Profile",
    "Relief",
    "Sawtooth",
    "SlopeDistribution",
    "SlopeModel",
    "TiltMoments",
]


# ---------------------------------------------------------------------------------------------
# validation helpers and quadrature
# ---------------------------------------------------------------------------------------------

def _check_dim(dim) -> int:
    return check_int(dim, "dim", 2)


def _check_tan_beta(tan_beta) -> np.ndarray:
    t = np.asarray(tan_beta, dtype=float)
    if not np.all(np.isfinite(t)) or np.any(t < 0):
        bad = t[~(np.isfinite(t) & (t >= 0))].flat[0]
        raise ValueError(f"`tan_beta` must be finite and >= 0; got {bad!r}.")
    return t


@cache
def _gauss(m: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss–Legendre nodes and weights on [0, 1]."""
    x, w = np.polynomial.legendre.leggauss(m)
    return 0.5 * (x + 1.0), 0.5 * w


def _gl(a: float, b: float, m: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = _gauss(m)
    return a + (b - a) * x, (b - a) * w


def _gl_sqrt(a: float, b: float, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss–Legendre in u on [0, 1] with x = a + (b − a) u²: exact for series in √(x − a)."""
    u, w = _gauss(m)
    return a + (b - a) * u * u, 2.0 * (b - a) * u * w


def _sphere_weight_norm(n: int) -> float:
    """Z_n = ∫₀^π sin^{n−3} φ dφ (n ≥ 3): the azimuth measure on S^{n−2} reduced to φ."""
    return math.exp(0.5 * math.log(math.pi) + gammaln((n - 2) / 2) - gammaln((n - 1) / 2))


# ---------------------------------------------------------------------------------------------
# data
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Facets:
    """A discrete measure on facet normals, in the frame (n°, û, rest) of the plane Π(v).

    Attributes
    ----------
    normal : ndarray, shape (m,)
        Component of the unit facet normal N along n° (cos α).
    tangent : ndarray, shape (m,)
        Component of N along û = v_l / |v_l| (sin α cos φ, φ the azimuth from û).
    perp2 : ndarray, shape (m,)
        Squared length of the component of N orthogonal to n° and û.
    weight : ndarray, shape (m,)
        P-measure (true-area probability) carried by each node.
    """

    normal: np.ndarray
    tangent: np.ndarray
    perp2: np.ndarray
    weight: np.ndarray

    @classmethod
    def empty(cls) -> Facets:
        """The zero measure: no facets.

        Returns
        -------
        Facets
            All four arrays of shape (0,).
        """
        z = np.zeros(0)
        return cls(z, z, z, z)

    @classmethod
    def concat(cls, parts: Sequence[Facets]) -> Facets:
        """The sum of several discrete measures: their nodes and weights put together.

        Parameters
        ----------
        parts : sequence of Facets
            Measures to join, in order; empty ones are skipped.

        Returns
        -------
        Facets
            Arrays of shape (m,), m the total number of nodes of `parts` (empty when there
            are none).
        """
        parts = [p for p in parts if p.weight.size]
        if not parts:
            return cls.empty()
        return cls(*(np.concatenate([getattr(p, f) for p in parts])
                     for f in ("normal", "tangent", "perp2", "weight")))

    @property
    def size(self) -> int:
        return int(self.weight.size)


@dataclass(frozen=True)
class TiltMoments:
    """True-area moments of the tilt α over all facets G (near-normal incidence, eq. 2.10).

    Attributes
    ----------
    cos : float
        ∫_G cos α dP.
    cos3 : float
        ∫_G cos³ α dP.
    sin2cos : float
        ∫_G sin² α cos α dP.
    sin2cos_l : float
        ∫_G (a, l)² sin² α cos α dP for a unit tangent a; equals ``sin2cos / (n − 1)`` for an
        isotropic relief in n dimensions and ``sin2cos`` for a planar (ridged) one.

    Notes
    -----
    With these, (4.1) gives λ = 2(1 + e) sin2cos_l / cos and (4.2) gives
    1 + κ = (1 + e) cos3 / cos.
    """

    cos: float
    cos3: float
    sin2cos: float
    sin2cos_l: float


# ---------------------------------------------------------------------------------------------
# the relief interface
# ---------------------------------------------------------------------------------------------

class Relief(ABC):
    """Base class of micro-reliefs: a true-area distribution of facet normals (paper §2).

    Subclasses implement two hooks: :meth:`_moments` (tilt moments over all facets G) and
    :meth:`_hidden` (the facets G ∖ G* that an incoming velocity at angle of attack β does not
    reach, as a quadrature). The public template methods validate their arguments and cache.

    Class attributes
    ----------------
    planar : bool
        True for ridged reliefs (a profile along one tangent direction, taken along v_l).
    shading : bool
        True when the reached set depends on the direction of v beyond the sign of (N, v)
        (explicit profiles with shading): the law's Jacobian is then computed by
        differentiation in β instead of the exact Leibniz formula.
    """

    planar: ClassVar[bool] = False
    shading: ClassVar[bool] = False

    # -- public template methods ---------------------------------------------------------------

    def moments(self, dim: int = 2) -> TiltMoments:
        """Tilt moments ∫cos α dP, ∫cos³α dP, ∫sin²α cos α dP over G (true-area weighted).

        Parameters
        ----------
        dim : int
            Number of degrees of freedom n ≥ 2 (the tangent space has n − 1 dimensions).

        Returns
        -------
        TiltMoments
        """
        dim = _check_dim(dim)
        cache = self._cache_dict()
        key = ("moments", dim)
        if key not in cache:
            cache[key] = self._moments(dim)
        return cache[key]

    def tilt_expectation(self, func: Callable[[np.ndarray], np.ndarray], dim: int = 2) -> float:
        """∫_G func(α) dP for a vectorized function of the tilt α (true-area weighted).

        Parameters
        ----------
        func : callable ``func(alpha: ndarray) -> ndarray``
        dim : int

        Returns
        -------
        float
        """
        dim = _check_dim(dim)
        alpha, weight = self._tilt_quadrature(dim)
        return float(np.sum(weight * np.asarray(func(alpha), dtype=float)))

    def hidden_facets(self, tan_beta: float, dim: int = 2) -> Facets:
        """Facets not reached by an incoming velocity with angle of attack β: G ∖ G*.

        Parameters
        ----------
        tan_beta : float
            tan β = |v_l| / |v_n| ≥ 0.
        dim : int

        Returns
        -------
        Facets
            Quadrature nodes and their P-measure (the beam moves along +û).
        """
        t = float(_check_tan_beta(tan_beta))
        dim = _check_dim(dim)
        c = 1.0 / math.hypot(1.0, t)
        return self._hidden(c, t * c, dim)

    def mean_jump(self, tan_beta, dim: int = 2) -> tuple[np.ndarray, np.ndarray]:
        """The average (2.8) of smooth impacts for a unit incoming speed and 1 + e = 1.

        Parameters
        ----------
        tan_beta : array_like, shape (...)
            tan β = |v_l| / |v_n| ≥ 0.
        dim : int

        Returns
        -------
        jump_n, jump_l : ndarray, shape (...)
            Components of −S₁/S₀ along n° and along û, for v̂ = sin β û − cos β n°; the jump
            of (2.8) is Δv = (1 + e) |v| (jump_n n° + jump_l û).
        """
        t = _check_tan_beta(tan_beta)
        dim = _check_dim(dim)
        jn = np.empty(t.shape)
        jl = np.empty(t.shape)
        for idx, ti in np.ndenumerate(t):
            c = 1.0 / math.hypot(1.0, ti)
            a, B = self._plane_jump(c, ti * c, dim)
            jn[idx], jl[idx] = a, B * ti * c
        return jn, jl

    # -- hooks -----------------------------------------------------------------------------------

    @abstractmethod
    def _moments(self, dim: int) -> TiltMoments:
        """Hook: tilt moments over G for dimension `dim`."""

    @abstractmethod
    def _hidden(self, cos_beta: float, sin_beta: float, dim: int) -> Facets:
        """Hook: facets G ∖ G* not reached by v̂ = sin β û − cos β n°, as a quadrature."""

    def _tilt_quadrature(self, dim: int) -> tuple[np.ndarray, np.ndarray]:
        """Hook: nodes α and P-weights of the tilt distribution (default: not available)."""
        raise NotImplementedError(f"{type(self).__name__} has no tilt quadrature.")

    # -- the law's kernel ------------------------------------------------------------------------

    def _cache_dict(self) -> dict:
        try:
            return self.__dict__["_cache"]
        except KeyError:
            cache: dict = {}
            object.__setattr__(self, "_cache", cache)
            return cache

    def _sums(self, c: float, s: float, dim: int):
        """S₀, S₁ (components n, l), S₁_l / sin β and the hidden facets, for v̂ at angle β."""
        m = self.moments(dim)
        H = self._hidden(c, s, dim)
        vn = -c * H.normal + s * H.tangent  # (N, v̂) on the hidden facets (≥ 0)
        wv = H.weight * vn
        S0 = -c * m.cos - np.sum(wv)
        S1n = c * c * m.cos3 + s * s * m.sin2cos_l - np.sum(wv * vn * H.normal)
        if H.size and s > 0.0:
            S1l_over_s = -2.0 * c * m.sin2cos_l - np.sum(wv * vn * H.tangent) / s
        else:
            S1l_over_s = -2.0 * c * m.sin2cos_l
        return S0, S1n, S1l_over_s, H, vn, m

    def _plane_jump(self, c: float, s: float, dim: int) -> tuple[float, float]:
        """(a, B) with −S₁/S₀ = a n° + B sin β û for a unit speed at angle β (cos β = c)."""
        S0, S1n, S1l_s, *_ = self._sums(c, s, dim)
        return -S1n / S0, -S1l_s / S0

    def _plane_jacobian(self, c: float, s: float, dim: int) -> tuple[np.ndarray, float]:
        """In-plane derivative of W = −S₁/S₀ w.r.t. (v_n, |v_l|) at unit speed, and B = W_l/|v_l|.

        For reliefs without shading the derivative is exact (Leibniz: the integrands of S₀ and
        S₁ vanish on the boundary (N, v) = 0 of G*, so only the integrands are differentiated).
        """
        if self.shading:
            return self._plane_jacobian_fd(c, s, dim)
        S0, S1n, S1l_s, H, vn, m = self._sums(c, s, dim)
        S1 = np.array([S1n, S1l_s * s])
        w = H.weight
        dS0 = np.array([m.cos - np.sum(w * H.normal), -np.sum(w * H.tangent)])
        q = m.sin2cos_l
        dS1 = np.array([[-2.0 * c * m.cos3, 2.0 * s * q], [2.0 * s * q, -2.0 * c * q]])
        if H.size:
            wv = 2.0 * w * vn
            dS1 -= np.array([[np.sum(wv * H.normal ** 2), np.sum(wv * H.normal * H.tangent)],
                             [np.sum(wv * H.normal * H.tangent), np.sum(wv * H.tangent ** 2)]])
        J = -dS1 / S0 + np.outer(S1, dS0) / S0 ** 2
        return J, -S1l_s / S0

    def _plane_jacobian_fd(self, c: float, s: float, dim: int) -> tuple[np.ndarray, float]:
        """Same as :meth:`_plane_jacobian` by Richardson-extrapolated central differences in β.

        a(β) and b(β) = B sin β are extended to β < 0 by the mirror symmetry a(−β) = a(β),
        b(−β) = −b(β). With (a, b) accurate to ~1e-12 the derivative is accurate to ~1e-9
        where (a, b) are smooth; at the onset of shading they are only C¹.
        """
        beta = math.atan2(s, c)

        def ab(x):
            sign = 1.0 if x >= 0 else -1.0
            x = abs(x)
            a, B = self._plane_jump(math.cos(x), math.sin(x), dim)
            return np.array([a, sign * B * math.sin(x)])

        h = min(2e-3, 0.5 * (0.5 * math.pi - beta)) if beta < 0.5 * math.pi else 2e-3

        def central(hh):
            return (ab(beta + hh) - ab(beta - hh)) / (2.0 * hh)

        d = (4.0 * central(0.5 * h) - central(h)) / 3.0
        a, B = self._plane_jump(c, s, dim)
        b = B * s
        J = np.array([[-c * a + s * d[0], s * a + c * d[0]],
                      [-c * b + s * d[1], s * b + c * d[1]]])
        return J, B


# ---------------------------------------------------------------------------------------------
# fixed-tilt reliefs
# ---------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Sawtooth(Relief):
    """Piecewise-linear planar profile with |g′| = slope = tan α (the example of paper §2).

    Facets have normals n° cos α ∓ û sin α with equal true area ("lifts" and "drops"). In
    n ≥ 3 the profile runs along the incoming tangential velocity v_l (ridges perpendicular to
    the motion), so the law is the planar one in the plane of v and n°. In n = 2 it coincides
    with :class:`ConstantSlope`.

    Closed forms (NOTES.md; the printed (2.11)–(2.13) carry sign misprints):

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
        phi, w = _gl(0.0, math.acos(cphi), self.nodes)
        w = w * np.sin(phi) ** (dim - 3) / _sphere_weight_norm(dim)
        return _azimuth_facets(ca, sa, phi, w)


def _azimuth_facets(ca, sa, phi, w) -> Facets:
    ca = np.broadcast_to(ca, phi.shape)
    sa = np.broadcast_to(sa, phi.shape)
    return Facets(np.array(ca, dtype=float), sa * np.cos(phi), (sa * np.sin(phi)) ** 2,
                  np.asarray(w, dtype=float))


# ---------------------------------------------------------------------------------------------
# slope distributions (microfacet models)
# ---------------------------------------------------------------------------------------------

class SlopeModel(str, Enum):
    """Families of isotropic slope distributions (microfacet normal distributions)."""

    BECKMANN = "beckmann"
    GGX = "ggx"


@dataclass(frozen=True)
class SlopeDistribution(Relief):
    """Isotropic relief with a random slope vector s = ∇g in the tangent space (d = n − 1).

    The slope density per unit *base* area (what sampling a height field uniformly gives) is

    - Beckmann (Gaussian surface): p(s) ∝ exp(−|s|²/r²), each slope component N(0, r²/2);
    - GGX (Trowbridge–Reitz): p(s) ∝ (1 + |s|²/r²)^{−(d+2)/2} (the d = 2 GGX law; in any d
      the slope along one direction has the same Student-t law with 2 degrees of freedom).

    r = `roughness` follows the microfacet convention (in 3-D, r² = E|s|² for Beckmann). P
    weighs facets by true area: dP ∝ p(s) √(1 + |s|²) ds (NOTES.md), and tan α = |s|.

    The average (2.8) is a double quadrature: Gauss–Legendre panels in α (breakpoints at
    tan α = r/2, r, 2r, 4r, 8r and at α₀ = π/2 − β where facets start to be hidden, with the
    substitution α = α₀ + h u² that makes the √(α − α₀) behaviour smooth) times Gauss–Legendre
    in the hidden azimuths [0, φ*(α)]. Agreement with adaptive quadrature is ~1e-12.

    Smith's masking function (:meth:`smith_g1`) gives the fraction of the reached facets
    that are not shaded in Smith's uncorrelated model; there the masking does not depend on
    the facet, so it cancels in the normalization of (2.7): (2.8) is the average over the
    distribution of visible normals of microfacet theory. Shading correlated with the slope
    (the broken curve of Fig. 1) needs an explicit :class:`Profile`.

    Parameters
    ----------
    model : SlopeModel or {"beckmann", "ggx"}
    roughness : float
        r > 0.
    nodes : int
        Gauss–Legendre nodes per panel (in α and in φ).
    """

    model: SlopeModel
    roughness: float
    nodes: int = 24

    def __post_init__(self):
        try:
            model = SlopeModel(self.model.lower() if isinstance(self.model, str) else self.model)
        except ValueError:
            raise ValueError(f"`model` must be one of {[m.value for m in SlopeModel]}; "
                             f"got {self.model!r}.") from None
        object.__setattr__(self, "model", model)
        object.__setattr__(self, "roughness", check_positive(self.roughness, "roughness"))
        object.__setattr__(self, "nodes", check_int(self.nodes, "nodes", 4))

    @classmethod
    def beckmann(cls, roughness: float, **kwargs) -> SlopeDistribution:
        """Gaussian surface: slope components N(0, roughness²/2).

        Parameters
        ----------
        roughness : float
            r > 0 (dimensionless: a slope scale; in 3-D r² = E|s|²).
        **kwargs
            Further fields, e.g. ``nodes``.

        Returns
        -------
        SlopeDistribution
            With ``model=SlopeModel.BECKMANN``.

        Raises
        ------
        ValueError
            If `roughness` is not positive and finite, or `nodes` is not an int ≥ 4.
        """
        return cls(SlopeModel.BECKMANN, roughness, **kwargs)

    @classmethod
    def ggx(cls, roughness: float, **kwargs) -> SlopeDistribution:
        """GGX / Trowbridge–Reitz slopes.

        Parameters
        ----------
        roughness : float
            r > 0 (dimensionless slope scale).
        **kwargs
            Further fields, e.g. ``nodes``.

        Returns
        -------
        SlopeDistribution
            With ``model=SlopeModel.GGX``.

        Raises
        ------
        ValueError
            If `roughness` is not positive and finite, or `nodes` is not an int ≥ 4.
        """
        return cls(SlopeModel.GGX, roughness, **kwargs)

    # density of the tilt per unit α, true-area weighted, unnormalized
    def _density(self, alpha: np.ndarray, dim: int) -> np.ndarray:
        d = dim - 1
        t = np.tan(alpha)
        x2 = (t / self.roughness) ** 2
        if self.model is SlopeModel.BECKMANN:
            base = np.exp(-x2)
        else:
            base = (1.0 + x2) ** (-(d + 2) / 2.0)
        sec = 1.0 / np.cos(alpha)
        return t ** (d - 1) * base * sec ** 3

    def _breaks(self) -> np.ndarray:
        """Panel ends in α: tan α = r·2^k (k = −6…3) where the slope law changes, and
        π/2 − 2^{−j} so that no panel ends much closer to the pole of sec α at π/2 than its own
        width (Gauss–Legendre then converges at the same rate for any roughness)."""
        r = self.roughness
        scale = np.arctan(r * 2.0 ** np.arange(-6, 4))
        top = scale[-1]
        pole = 0.5 * math.pi - 2.0 ** -np.arange(1, 60, dtype=float)
        return np.unique(np.concatenate((scale, pole[pole < top])))

    def _alpha_panels(self, lo: float, sqrt_first: bool):
        pts = [lo] + [b for b in self._breaks() if b > lo + 1e-14] + [0.5 * math.pi]
        xs, ws = [], []
        for i, (a, b) in enumerate(zip(pts[:-1], pts[1:], strict=True)):
            x, w = (_gl_sqrt if (sqrt_first and i == 0) else _gl)(a, b, self.nodes)
            xs.append(x)
            ws.append(w)
        return np.concatenate(xs), np.concatenate(ws)

    def _norm(self, dim: int) -> float:
        cache = self._cache_dict()
        key = ("norm", dim)
        if key not in cache:
            a, w = self._alpha_panels(0.0, False)
            cache[key] = float(np.sum(w * self._density(a, dim)))
        return cache[key]

    def _tilt_quadrature(self, dim):
        a, w = self._alpha_panels(0.0, False)
        return a, w * self._density(a, dim) / self._norm(dim)

    def _moments(self, dim):
        a, w = self._tilt_quadrature(dim)
        ca, sa = np.cos(a), np.sin(a)
        s2c = float(np.sum(w * sa * sa * ca))
        return TiltMoments(float(np.sum(w * ca)), float(np.sum(w * ca ** 3)), s2c,
                           s2c / (dim - 1))

    def _hidden(self, c, s, dim):
        if s <= 0.0:
            return Facets.empty()
        alpha0 = math.atan2(c, s)  # π/2 − β
        a, wa = self._alpha_panels(alpha0, True)
        wa = wa * self._density(a, dim) / self._norm(dim)
        ca, sa = np.cos(a), np.sin(a)
        keep = (wa > 0) & (sa * s > ca * c)
        a, wa, ca, sa = a[keep], wa[keep], ca[keep], sa[keep]
        if dim == 2:
            return Facets(ca, sa, np.zeros_like(ca), 0.5 * wa)
        cphi = np.minimum(1.0, c * ca / (s * sa))
        u, wu = _gauss(self.nodes)
        phi_star = np.arccos(cphi)
        phis = phi_star[:, None] * u[None, :]
        w = (phi_star * wa)[:, None] * wu[None, :] * np.sin(phis) ** (dim - 3)
        w /= _sphere_weight_norm(dim)
        CA = np.broadcast_to(ca[:, None], phis.shape)
        SA = np.broadcast_to(sa[:, None], phis.shape)
        return Facets(CA.ravel(), (SA * np.cos(phis)).ravel(), ((SA * np.sin(phis)) ** 2).ravel(),
                      w.ravel())

    # -- Smith masking ---------------------------------------------------------------------------

    def smith_lambda(self, tan_beta) -> np.ndarray:
        """Smith's Λ for a direction at angle β from n° (closed form; any dimension).

        Λ(β) = (1/μ) ∫_{q>μ} (q − μ) p₁(q) dq with μ = cot β and p₁ the law of the slope along
        the direction of v: Beckmann Λ = (e^{−a²}/(a√π) − erfc a)/2, a = cot β / r;
        GGX Λ = (√(1 + r² tan²β) − 1)/2.

        Parameters
        ----------
        tan_beta : float or array_like
            tan β ≥ 0, β the angle of attack from the normal n° (0: normal incidence).

        Returns
        -------
        ndarray, same shape as `tan_beta`
            Λ ≥ 0 (0 at normal incidence).

        Raises
        ------
        ValueError
            If an entry of `tan_beta` is negative or not finite.
        """
        t = _check_tan_beta(tan_beta)
        r = self.roughness
        if self.model is SlopeModel.GGX:
            return 0.5 * (np.sqrt(1.0 + (r * t) ** 2) - 1.0)
        with np.errstate(divide="ignore"):
            a = np.where(t > 0, 1.0 / (r * np.where(t > 0, t, 1.0)), np.inf)
        out = np.zeros_like(a)
        fin = a < 26.0  # beyond, Λ < 1e-290
        af = a[fin]
        out[fin] = 0.5 * (np.exp(-af * af) / (af * math.sqrt(math.pi)) - erfc(af))
        return out

    def smith_g1(self, tan_beta) -> np.ndarray:
        """Smith's masking function G₁ = 1 / (1 + Λ): the unshaded fraction of reached facets.

        Parameters
        ----------
        tan_beta : float or array_like
            tan β ≥ 0, β the angle of attack from the normal n°.

        Returns
        -------
        ndarray, same shape as `tan_beta`
            G₁ in (0, 1] (1 at normal incidence).

        Raises
        ------
        ValueError
            If an entry of `tan_beta` is negative or not finite.
        """
        return 1.0 / (1.0 + self.smith_lambda(tan_beta))


# ---------------------------------------------------------------------------------------------
# explicit profiles with exact shading
# ---------------------------------------------------------------------------------------------

def _numeric_derivative(func: Callable, h: float) -> Callable:
    def deriv(x):
        x = np.asarray(x, dtype=float)
        return (-func(x + 2 * h) + 8 * func(x + h) - 8 * func(x - h) + func(x - 2 * h)) / (12 * h)
    return deriv


@dataclass(frozen=True)
class Profile(Relief):
    """An explicit periodic profile x₂ = g(x₁) with exact shading by ray casting.

    The relief is the profile and its mirror image g(−x₁) with probability ½ each (both
    directions of travel along x₁), which makes it isotropic as (2.9) requires; in n ≥ 3 the
    x₁ axis is along v_l (ridged relief). Lengths are in the kinetic metric.

    The law is the impact of a uniform beam of straight trajectories parallel to v, each
    taking the smooth impact on the facet it hits first. With ψ(x) = g(x) + x cot β, the beam
    offset of the point x of the profile is η = sin β ψ(x), and x is hit first iff ψ(x) equals
    its running maximum: the reached set is a finite union of intervals bounded by grazing
    points (g′ = −cot β) and the ends of their shadows. These are located on a grid of
    `resolution` points per period and refined by Brent's method; the beam average is then
    Gauss–Legendre (`nodes` per piece, pieces also split at `breakpoints`) over each piece in
    x with the weight dη ∝ (cos β + g′ sin β) dx. For an analytic profile the error is
    ~1e-12; features narrower than period/resolution may be missed. When nothing is shaded
    this equals (2.8) with true-area weights (NOTES.md).

    Parameters
    ----------
    height : callable ``height(x: ndarray) -> ndarray``
        g(x), vectorized, periodic with period `period`.
    period : float
        Period L > 0.
    slope : callable ``slope(x: ndarray) -> ndarray``, optional
        g′(x). Default: fourth-order central differences of `height` (step L·1e-4).
    breakpoints : sequence of float
        Abscissae in [0, L) where g′ is discontinuous (kinks), e.g. (0, L/2) for a sawtooth.
    resolution : int
        Grid points per period used to locate shadows and the band max |g|.
    nodes : int
        Gauss–Legendre nodes per piece.
    name : str
        Label for legends.
    """

    height: Callable
    period: float
    slope: Callable | None = None
    breakpoints: tuple = ()
    resolution: int = 2048
    nodes: int = 24
    name: str = "profile"
    planar: ClassVar[bool] = True
    shading: ClassVar[bool] = True
    _grid: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        if not callable(self.height):
            raise ValueError("`height` must be callable as height(x); "
                             f"got {type(self.height).__name__}.")
        L = check_positive(self.period, "period")
        object.__setattr__(self, "period", L)
        if self.slope is None:
            object.__setattr__(self, "slope", _numeric_derivative(self.height, 1e-4 * L))
        elif not callable(self.slope):
            raise ValueError("`slope` must be None or callable as slope(x); "
                             f"got {type(self.slope).__name__}.")
        bps = tuple(sorted({float(b) % L for b in self.breakpoints}))
        object.__setattr__(self, "breakpoints", bps)
        object.__setattr__(self, "resolution", check_int(self.resolution, "resolution", 16))
        object.__setattr__(self, "nodes", check_int(self.nodes, "nodes", 2))
        x = np.linspace(0.0, L, int(self.resolution), endpoint=False)
        g = np.asarray(self.height(x), dtype=float)
        gp = np.asarray(self.slope(x), dtype=float)
        if g.shape != x.shape or gp.shape != x.shape:
            raise ValueError("`height` and `slope` must be vectorized: an array of shape "
                             f"{x.shape} in must give the same shape out; got {g.shape}, "
                             f"{gp.shape}.")
        if not (np.all(np.isfinite(g)) and np.all(np.isfinite(gp))):
            raise ValueError("`height` and `slope` must be finite on the period.")
        object.__setattr__(self, "_grid", x)

    # -- constructors ----------------------------------------------------------------------------

    @classmethod
    def sinusoid(cls, max_slope: float, period: float = 1.0, **kwargs) -> Profile:
        """g = (max_slope L / 2π) sin(2πx/L): a C¹ (analytic) profile with max |g′| = max_slope.

        Parameters
        ----------
        max_slope : float
            Largest |g′| ≥ 0 (tan of the largest tilt).
        period : float
            Period L > 0.
        **kwargs
            Further fields (``resolution``, ``nodes``, ``name``).

        Returns
        -------
        Profile
            With exact slope g′ = max_slope cos(2πx/L).

        Raises
        ------
        ValueError
            If `max_slope` is negative or not finite, or `period` is not positive and finite.
        """
        m = check_nonnegative(max_slope, "max_slope")
        L = check_positive(period, "period")
        k = 2.0 * math.pi / L
        kwargs.setdefault("name", f"sinusoid, max slope {m:g}")
        return cls(lambda x: (m / k) * np.sin(k * np.asarray(x, dtype=float)), L,
                   lambda x: m * np.cos(k * np.asarray(x, dtype=float)), **kwargs)

    @classmethod
    def sawtooth(cls, slope: float, period: float = 1.0, **kwargs) -> Profile:
        """Symmetric triangle wave with |g′| = slope (valleys at x = 0, crests at L/2).

        Parameters
        ----------
        slope : float
            |g′| ≥ 0 on every facet (tan α).
        period : float
            Period L > 0.
        **kwargs
            Further fields (``resolution``, ``nodes``, ``name``).

        Returns
        -------
        Profile
            Zero-mean, with kinks at x = 0 and L/2 as `breakpoints`.

        Raises
        ------
        ValueError
            If `slope` is negative or not finite, or `period` is not positive and finite.
        """
        m = check_nonnegative(slope, "slope")
        L = check_positive(period, "period")

        def height(x):
            u = np.mod(np.asarray(x, dtype=float), L)
            return m * (np.minimum(u, L - u) - 0.25 * L)

        def slope_(x):
            u = np.mod(np.asarray(x, dtype=float), L)
            return np.where(u < 0.5 * L, m, -m)

        kwargs.setdefault("name", f"sawtooth, slope {m:g}")
        return cls(height, L, slope_, breakpoints=(0.0, 0.5 * L), **kwargs)

    @classmethod
    def gaussian(cls, rms_slope: float, period: float = 1.0, modes: int = 24,
                 seed: int | None = 0, **kwargs) -> Profile:
        """A random Gaussian periodic profile: a Fourier series with random normal coefficients.

        Mode j has amplitude ∝ j^{−3/2}; the realization is rescaled so that its mean square
        slope over the period is exactly rms_slope².

        Parameters
        ----------
        rms_slope : float
            Root mean square of g′ over the period, > 0.
        period : float
            Period L > 0.
        modes : int
            Number of Fourier modes j = 1 … modes (≥ 1).
        seed : int or None
            Seed of :func:`numpy.random.default_rng` (None: a fresh random realization).
        **kwargs
            Further fields (``resolution``, ``nodes``, ``name``).

        Returns
        -------
        Profile
            Zero-mean, with the exact slope of the series.

        Raises
        ------
        ValueError
            If `rms_slope` or `period` is not positive and finite, or `modes` is not an
            int ≥ 1.
        """
        m = check_positive(rms_slope, "rms_slope")
        L = check_positive(period, "period")
        modes = check_int(modes, "modes", 1)
        rng = np.random.default_rng(seed)
        j = np.arange(1, int(modes) + 1)
        k = 2.0 * math.pi * j / L
        a = rng.standard_normal(j.size) * j ** -1.5
        b = rng.standard_normal(j.size) * j ** -1.5
        ms = 0.5 * np.sum((a * a + b * b) * k * k)
        scale = m / math.sqrt(ms)
        a, b = a * scale, b * scale

        def height(x):
            ph = np.multiply.outer(np.asarray(x, dtype=float), k)
            return np.cos(ph) @ a + np.sin(ph) @ b

        def slope_(x):
            ph = np.multiply.outer(np.asarray(x, dtype=float), k)
            return np.cos(ph) @ (b * k) - np.sin(ph) @ (a * k)

        kwargs.setdefault("name", f"Gaussian profile, rms slope {m:g}")
        return cls(height, L, slope_, **kwargs)

    # -- geometry --------------------------------------------------------------------------------

    def _g(self, x, mirrored: bool):
        x = np.asarray(x, dtype=float)
        return np.asarray(self.height(-x if mirrored else x), dtype=float)

    def _gp(self, x, mirrored: bool):
        x = np.asarray(x, dtype=float)
        return -np.asarray(self.slope(-x), dtype=float) if mirrored else np.asarray(
            self.slope(x), dtype=float)

    def _breaks(self, mirrored: bool) -> tuple:
        L = self.period
        return tuple(sorted({(-b) % L for b in self.breakpoints})) if mirrored \
            else self.breakpoints

    @property
    def amplitude(self) -> float:
        """max |g| over the period (on the grid): the relief band is |x₂| ≤ amplitude."""
        cache = self._cache_dict()
        if "amp" not in cache:
            cache["amp"] = float(np.max(np.abs(self._g(self._grid, False))))
        return cache["amp"]

    def visible_intervals(self, tan_beta: float, mirrored: bool = False) -> list[tuple]:
        """Pieces [a, b] of x₁ (one period) hit first by a beam moving toward +x₁ at angle β.

        Parameters
        ----------
        tan_beta : float
            tan β ≥ 0 (β from the normal −n°).
        mirrored : bool
            Use the mirror image g(−x) (the beam moving toward −x₁ on the original).

        Returns
        -------
        list of (float, float)
            Disjoint pieces, increasing, covering a window [x₀, x₀ + L) modulo L.
        """
        t = float(_check_tan_beta(tan_beta))
        c = 1.0 / math.hypot(1.0, t)
        vis, _ = self._partition(c, t * c, mirrored)
        return vis

    def _partition(self, c: float, s: float, mirrored: bool):
        """(visible, hidden) pieces of one period for the beam at angle β (cos β = c)."""
        L = self.period
        key = ("partition", c, s, mirrored)
        cache = self._cache_dict()
        if key in cache:
            return cache[key]
        x = self._grid
        if s == 0.0 or np.min(c + s * self._gp(x, mirrored)) > 0.0:
            out = ([(0.0, L)], [])
        else:
            out = self._shadows(c / s, mirrored)
        if len(cache) > 512:
            for k_ in [k_ for k_ in cache if k_[0] == "partition"][:256]:
                cache.pop(k_, None)
        cache[key] = out
        return out

    def _shadows(self, cot: float, mirrored: bool):
        L = self.period
        R = int(self.resolution)

        def psi(y):
            return float(self._g(np.array([y]), mirrored)[0]) + y * cot

        def dpsi(y):
            return float(self._gp(np.array([y]), mirrored)[0]) + cot

        def refine(lo, hi):  # local maximum of ψ in [lo, hi] with dψ(lo) > 0 >= dψ(hi)
            if dpsi(lo) > 0.0 >= dpsi(hi):
                return brentq(dpsi, lo, hi, xtol=1e-14 * L, rtol=1e-15)
            return hi

        # the largest local maximum of ψ over one period is a record: start the sweep there
        x = self._grid
        d = self._gp(x, mirrored) + cot
        cells = np.flatnonzero((d > 0.0) & (np.roll(d, -1) <= 0.0))
        cands = [refine(x[i], x[i] + L / R) for i in cells]
        x0 = max(cands, key=psi)
        xs = x0 + L * np.arange(R + 1) / R
        ps = self._g(xs, mirrored) + xs * cot
        ds = self._gp(xs, mirrored) + cot
        visible, hidden = [], []
        cur, top, i = x0, psi(x0), 0
        end = x0 + L
        while True:
            j = i + 1
            while j <= R and ps[j] < top:
                j += 1
            if j > R:  # cannot happen for cot > 0; close the window
                hidden.append((cur, end))
                break
            if j == i + 1:
                a = cur  # a shadow narrower than the grid: ignored
            else:
                a = brentq(lambda y, top=top: psi(y) - top, xs[j - 1], xs[j], xtol=1e-14 * L,
                           rtol=1e-15)
                hidden.append((cur, a))
            k = j - 1
            while k < R - 1 and not (ds[k] > 0.0 >= ds[k + 1] and xs[k + 1] > a):
                k += 1
            if k >= R - 1:
                visible.append((a, end))
                break
            b = max(refine(xs[k], xs[k + 1]), a)
            visible.append((a, b))
            cur, top, i = b, psi(b), k
        return visible, hidden

    def _pieces(self, intervals, mirrored: bool, panels: bool = True
                ) -> tuple[np.ndarray, np.ndarray]:
        """GL nodes and weights over pieces, split at the breakpoints (taken mod L) and, with
        `panels`, into panels no wider than those of :meth:`_whole_period` (a long piece with
        several wiggles of g′ gets as many panels as the moments over the whole period)."""
        L = self.period
        width = L / max(1, int(self.resolution) // (4 * int(self.nodes))) if panels else np.inf
        bps = np.array(self._breaks(mirrored))
        xs, ws = [], []
        for a, b in intervals:
            cuts = [a]
            if bps.size:
                k0 = math.floor(a / L) - 1
                for k in range(k0, k0 + 3):
                    cuts.extend(p for p in bps + k * L if a < p < b)
            cuts = sorted(set(cuts)) + [b]
            for lo, hi in zip(cuts[:-1], cuts[1:], strict=True):
                if hi - lo <= 1e-12 * L:
                    continue
                count = 1 if not np.isfinite(width) else math.ceil((hi - lo) / width - 1e-9)
                edges = np.linspace(lo, hi, max(1, count) + 1)
                for e0, e1 in zip(edges[:-1], edges[1:], strict=True):
                    x, w = _gl(e0, e1, self.nodes)
                    xs.append(x)
                    ws.append(w)
        if not xs:
            return np.zeros(0), np.zeros(0)
        return np.concatenate(xs), np.concatenate(ws)

    def _whole_period(self, mirrored: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Composite GL over one period (panels of `nodes` points, split at breakpoints)."""
        L = self.period
        panels = max(1, int(self.resolution) // (4 * int(self.nodes)))
        edges = np.linspace(0.0, L, panels + 1)
        return self._pieces(list(zip(edges[:-1], edges[1:], strict=True)), mirrored)

    def _length(self) -> float:
        cache = self._cache_dict()
        if "length" not in cache:
            x, w = self._whole_period()
            cache["length"] = float(np.sum(w * np.sqrt(1.0 + self._gp(x, False) ** 2)))
        return cache["length"]

    def _moments(self, dim):
        x, w = self._whole_period()
        gp2 = self._gp(x, False) ** 2
        S = self._length()
        s2c = float(np.sum(w * gp2 / (1.0 + gp2)) / S)
        return TiltMoments(self.period / S, float(np.sum(w / (1.0 + gp2)) / S), s2c, s2c)

    def _tilt_quadrature(self, dim):
        x, w = self._whole_period()
        gp = self._gp(x, False)
        return np.arctan(np.abs(gp)), w * np.sqrt(1.0 + gp * gp) / self._length()

    def _facets_on(self, intervals, mirrored: bool, scale: float) -> Facets:
        x, w = self._pieces(intervals, mirrored)
        gp = self._gp(x, mirrored)
        r = np.sqrt(1.0 + gp * gp)
        return Facets(1.0 / r, -gp / r, np.zeros_like(x), scale * w * r / self._length())

    def _hidden(self, c, s, dim):
        parts = []
        for mirrored in (False, True):
            _, hidden = self._partition(c, s, mirrored)
            if hidden:
                parts.append(self._facets_on(hidden, mirrored, 0.5))
        return Facets.concat(parts)

    def _sums(self, c, s, dim):
        """Under shading, S₀ and S₁ directly over the facets reached (no cancellation).

        "All facets minus hidden facets" loses relative accuracy like 1/cos β at grazing
        incidence, where S₀ ∝ cos β is small; the reached facets carry it without that loss.
        Without shading the exact moments are used (base class).
        """
        reached = []
        for mirrored in (False, True):
            visible, hidden = self._partition(c, s, mirrored)
            if not hidden:
                continue
            reached.append(self._facets_on(visible, mirrored, 0.5))
        if not reached:
            return super()._sums(c, s, dim)
        for mirrored in (False, True):  # a mirror without shadows contributes whole
            if not self._partition(c, s, mirrored)[1]:
                reached.append(self._facets_on([(0.0, self.period)], mirrored, 0.5))
        R = Facets.concat(reached)
        vn = -c * R.normal + s * R.tangent  # (N, v̂) < 0 on reached facets
        wv = R.weight * vn
        S0 = float(np.sum(wv))
        S1n = float(np.sum(wv * vn * R.normal))
        S1l_over_s = float(np.sum(wv * vn * R.tangent)) / s
        return S0, S1n, S1l_over_s, self._hidden(c, s, dim), None, self.moments(dim)

    def hit_points(self, tan_beta: float, mirrored: bool = False, panels: bool = True):
        """Quadrature over the beam: first-hit abscissae x and beam-offset weights (sum 1).

        Parameters
        ----------
        tan_beta : float
        mirrored : bool
        panels : bool
            Split long visible pieces into panels as the law does (default); False keeps one
            `nodes`-point rule per piece between breakpoints (what the costly compliant-contact
            average over the impact point uses).

        Returns
        -------
        x : ndarray, shape (m,)
            Abscissae of first hits (in the window of :meth:`visible_intervals`).
        weight : ndarray, shape (m,)
            Fraction of the beam hitting near each node (dη / (L cos β)).
        """
        t = float(_check_tan_beta(tan_beta))
        c = 1.0 / math.hypot(1.0, t)
        s = t * c
        vis, _ = self._partition(c, s, mirrored)
        x, w = self._pieces(vis, mirrored, panels)
        w = w * (c + s * self._gp(x, mirrored)) / (self.period * c)
        return x, w
