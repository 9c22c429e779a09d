"""The relief interface and the kernel of the constructive law (2.8).

A relief is a true-area distribution of facet normals N = n° cos α + l sin α. :class:`Relief`
turns its two hooks — the tilt moments over all facets and the facets an incoming velocity does
not reach — into the average (2.8) of smooth impacts, in the plane Π(v) of n° and v
(:meth:`Relief.plane_jump`, :meth:`Relief.plane_jacobian`); see the package docstring and
``docs/rough-impact.md``.
"""

from __future__ import annotations

import math
import reprlib
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .._validate import check_int

__all__ = ["Facets", "Relief", "TiltMoments", "check_dim", "check_tan_beta"]


def _check_direction(cos_beta, sin_beta) -> tuple[float, float]:
    try:
        c, s = float(cos_beta), float(sin_beta)
    except (TypeError, ValueError):
        c = s = math.nan
    if not (c > 0.0 and s >= 0.0 and abs(math.hypot(c, s) - 1.0) <= 1e-10):
        raise ValueError("`cos_beta`, `sin_beta` must be the cosine (> 0) and sine (>= 0) of an "
                         f"angle of attack; got {cos_beta!r}, {sin_beta!r}.")
    return c, s


def check_dim(dim) -> int:
    """`dim`, the number of degrees of freedom, as an int >= 2 (else a ValueError)."""
    return check_int(dim, "dim", 2)


def check_tan_beta(tan_beta) -> np.ndarray:
    """The tangent tan β of an angle of attack as a float array, each entry finite, >= 0.

    Parameters
    ----------
    tan_beta : float or array_like, shape (...)
        tan β = |v_l| / |v_n|.

    Returns
    -------
    ndarray, shape (...)

    Raises
    ------
    ValueError
        Naming `tan_beta` and the first bad entry (or its type: strings and booleans are not
        numbers here).
    """
    raw = np.asarray(tan_beta)
    if raw.dtype.kind not in "iuf":
        raise ValueError(f"`tan_beta` must be real numbers >= 0; got "
                         f"{reprlib.repr(tan_beta)} (of dtype {raw.dtype}).")
    t = raw.astype(float)
    if not np.all(np.isfinite(t)) or np.any(t < 0):
        bad = t[~(np.isfinite(t) & (t >= 0))].flat[0]
        raise ValueError(f"`tan_beta` must be finite and >= 0; got {bad!r}.")
    return t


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
        dim = check_dim(dim)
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
        dim = check_dim(dim)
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
        t = float(check_tan_beta(tan_beta))
        dim = check_dim(dim)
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
        t = check_tan_beta(tan_beta)
        dim = check_dim(dim)
        jn = np.empty(t.shape)
        jl = np.empty(t.shape)
        for idx, ti in np.ndenumerate(t):
            c = 1.0 / math.hypot(1.0, ti)
            a, B = self._jump(c, ti * c, dim)
            jn[idx], jl[idx] = a, B * ti * c
        return jn, jl

    def reached_facets(self, cos_beta: float, sin_beta: float, dim: int = 2,
                       azimuths: int = 32) -> Facets:
        """The facets G* that a velocity at angle of attack β reaches, as a signed quadrature.

        Used by :class:`hybrid.RoughImpact` on a physical surface, whose integrands are not
        polynomial in the facet normal. The default is "all facets minus the hidden ones": the
        nodes of :meth:`_all_facets` with their weights, then those of :meth:`_hidden` with
        negated weights (reliefs with shading override :meth:`_reached` with the reached
        facets themselves). Integrals of functions that vanish on the facets facing away are
        then exact up to the quadratures.

        Parameters
        ----------
        cos_beta, sin_beta : float
            cos β > 0 and sin β ≥ 0, with cos²β + sin²β = 1.
        dim : int
            Dimension of the space of facet normals, 2 (a planar contact) or 3 (a spatial one).
        azimuths : int
            Even number M of trapezoid nodes on the full circle of azimuths (isotropic reliefs
            in ``dim = 3``; ignored otherwise). Exact for trigonometric polynomials of degree
            < M, spectrally accurate for smooth integrands.

        Returns
        -------
        Facets
            Nodes in the frame (n°, û, rest) with signed weights; each node with perp2 > 0
            stands for the mirror pair ±√perp2 (half the weight each).

        Raises
        ------
        ValueError
            If (cos β, sin β) is not a direction, `dim` is not 2 or 3, or `azimuths` is not an
            even int ≥ 2.
        NotImplementedError
            If the relief has no tilt quadrature (:meth:`_tilt_quadrature`).
        """
        c, s = _check_direction(cos_beta, sin_beta)
        dim = check_dim(dim)
        if dim > 3:
            raise ValueError(f"`dim` must be 2 or 3 for reached_facets (the facet normals of a "
                             f"contact point); got {dim}.")
        m = check_int(azimuths, "azimuths", 2)
        if m % 2:
            raise ValueError(f"`azimuths` must be even; got {m}.")
        return self._reached(c, s, dim, m)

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

    def _all_facets(self, dim: int, azimuths: int) -> Facets:
        """Hook: a quadrature of all facets G, from :meth:`_tilt_quadrature`.

        Each tilt node α carries the facets n° cos α ± û sin α (planar reliefs, or dim = 2)
        or, in dim = 3, the circle of azimuths φ_j = 2πj/M (trapezoid rule; φ and −φ share a
        node through perp2).
        """
        alpha, w = self._tilt_quadrature(dim)
        ca, sa = np.cos(alpha), np.sin(alpha)
        if self.planar or dim == 2:
            return Facets(np.concatenate([ca, ca]), np.concatenate([sa, -sa]),
                          np.zeros(2 * ca.size), np.concatenate([0.5 * w, 0.5 * w]))
        half = azimuths // 2
        phi = np.pi * np.arange(half + 1) / half
        wphi = np.full(half + 1, 2.0 / azimuths)
        wphi[[0, -1]] = 1.0 / azimuths
        CA, PH = np.meshgrid(ca, phi, indexing="ij")
        SA = np.broadcast_to(sa[:, None], CA.shape)
        W = w[:, None] * wphi[None, :]
        return Facets(CA.ravel(), (SA * np.cos(PH)).ravel(), ((SA * np.sin(PH)) ** 2).ravel(),
                      W.ravel())

    def _reached(self, c: float, s: float, dim: int, azimuths: int) -> Facets:
        """Hook: the reached facets G* as a signed quadrature (all facets minus hidden)."""
        cache = self._cache_dict()
        key = ("all_facets", dim, azimuths)
        if key not in cache:  # the same in every frame (n°, û, rest): computed once
            cache[key] = self._all_facets(dim, azimuths)
        H = self._hidden(c, s, dim)
        if not H.size:
            return cache[key]
        return Facets.concat([cache[key], Facets(H.normal, H.tangent, H.perp2, -H.weight)])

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

    def plane_jump(self, cos_beta: float, sin_beta: float, dim: int = 2
                   ) -> tuple[float, float]:
        """The kernel of (2.8) in the plane Π(v), for a unit speed at angle of attack β.

        With v̂ = sin β û − cos β n°, the average of smooth impacts is −S₁/S₀ = a n° + B sin β û,
        so the jump of (2.8) is Δv = (1 + e)(|v| a n° + B v_l) (:class:`hybrid.RoughImpact`).

        Parameters
        ----------
        cos_beta, sin_beta : float
            cos β > 0 and sin β ≥ 0, with cos²β + sin²β = 1.
        dim : int
            Number of degrees of freedom n ≥ 2.

        Returns
        -------
        a, B : float
            The normal component a and the tangential component divided by sin β.

        Raises
        ------
        ValueError
            If (cos β, sin β) is not a direction with cos β > 0, sin β ≥ 0, or `dim` < 2.
        """
        c, s = _check_direction(cos_beta, sin_beta)
        return self._jump(c, s, check_dim(dim))

    def plane_jacobian(self, cos_beta: float, sin_beta: float, dim: int = 2
                       ) -> tuple[np.ndarray, float]:
        """In-plane derivative of W = −S₁/S₀ with respect to (v_n, |v_l|) at unit speed.

        For reliefs without shading the derivative is exact (Leibniz: the integrands of S₀ and
        S₁ vanish on the boundary (N, v) = 0 of G*, so only the integrands are differentiated);
        with shading (:attr:`shading`) it is a Richardson-extrapolated central difference in β.

        Parameters
        ----------
        cos_beta, sin_beta : float
            cos β > 0 and sin β ≥ 0, with cos²β + sin²β = 1.
        dim : int
            Number of degrees of freedom n ≥ 2.

        Returns
        -------
        J : ndarray, shape (2, 2)
            ∂(W_n, W_l)/∂(v_n, |v_l|), W_l the component along û.
        B : float
            W_l / |v_l| (as returned by :meth:`plane_jump`).

        Raises
        ------
        ValueError
            If (cos β, sin β) is not a direction with cos β > 0, sin β ≥ 0, or `dim` < 2.
        """
        c, s = _check_direction(cos_beta, sin_beta)
        dim = check_dim(dim)
        if self.shading:
            return self._jacobian_fd(c, s, dim)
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

    def _jump(self, c: float, s: float, dim: int) -> tuple[float, float]:
        """:meth:`plane_jump` for validated arguments."""
        S0, S1n, S1l_s, *_ = self._sums(c, s, dim)
        return -S1n / S0, -S1l_s / S0

    def _jacobian_fd(self, c: float, s: float, dim: int) -> tuple[np.ndarray, float]:
        """:meth:`plane_jacobian` by Richardson-extrapolated central differences in β.

        a(β) and b(β) = B sin β are extended to β < 0 by the mirror symmetry a(−β) = a(β),
        b(−β) = −b(β). With (a, b) accurate to ~1e-12 the derivative is accurate to ~1e-9
        where (a, b) are smooth; at the onset of shading they are only C¹.
        """
        beta = math.atan2(s, c)

        def ab(x):
            sign = 1.0 if x >= 0 else -1.0
            x = abs(x)
            a, B = self._jump(math.cos(x), math.sin(x), dim)
            return np.array([a, sign * B * math.sin(x)])

        h = min(2e-3, 0.5 * (0.5 * math.pi - beta)) if beta < 0.5 * math.pi else 2e-3

        def central(hh):
            return (ab(beta + hh) - ab(beta - hh)) / (2.0 * hh)

        d = (4.0 * central(0.5 * h) - central(h)) / 3.0
        a, B = self._jump(c, s, dim)
        b = B * s
        J = np.array([[-c * a + s * d[0], s * a + c * d[0]],
                      [-c * b + s * d[1], s * b + c * d[1]]])
        return J, B
