"""Isotropic random slopes (microfacet models).

:class:`SlopeDistribution` with Beckmann or GGX slope laws and Smith's masking in closed form.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
from scipy.special import erfc

from .._validate import check_int, check_positive
from ._base import Facets, Relief, TiltMoments, check_tan_beta
from ._quadrature import gauss, gl, gl_sqrt, sphere_weight_norm

__all__ = ["SlopeDistribution", "SlopeModel"]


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
    weighs facets by true area: dP ∝ p(s) √(1 + |s|²) ds (docs/rough-impact.md), and tan α = |s|.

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
        """Panel ends in α.

        At tan α = r·2^k (k = −6…3) where the slope law changes, and at π/2 − 2^{−j} so that
        no panel ends much closer to the pole of sec α at π/2 than its own width
        (Gauss–Legendre then converges at the same rate for any roughness).
        """
        r = self.roughness
        scale = np.arctan(r * 2.0 ** np.arange(-6, 4))
        top = scale[-1]
        pole = 0.5 * math.pi - 2.0 ** -np.arange(1, 60, dtype=float)
        return np.unique(np.concatenate((scale, pole[pole < top])))

    def _alpha_panels(self, lo: float, sqrt_first: bool):
        pts = [lo] + [b for b in self._breaks() if b > lo + 1e-14] + [0.5 * math.pi]
        xs, ws = [], []
        for i, (a, b) in enumerate(zip(pts[:-1], pts[1:], strict=True)):
            x, w = (gl_sqrt if (sqrt_first and i == 0) else gl)(a, b, self.nodes)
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
        u, wu = gauss(self.nodes)
        phi_star = np.arccos(cphi)
        phis = phi_star[:, None] * u[None, :]
        w = (phi_star * wa)[:, None] * wu[None, :] * np.sin(phis) ** (dim - 3)
        w /= sphere_weight_norm(dim)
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
        t = check_tan_beta(tan_beta)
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
