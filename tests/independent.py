"""Independent references for the relief tests: adaptive quadrature of each relief's definition.

Nothing here calls the library's quadratures: the tilt distribution of each relief is written
out from its definition (fixed tilt; Beckmann/GGX slope densities per unit base area weighted
by true area √(1 + |s|²); an explicit profile weighted by arc length) and integrated by
scipy's adaptive `quad`.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import integrate

from hybrid.relief import ConstantSlope, Profile, Sawtooth, SlopeDistribution

_QUAD = {"epsabs": 0.0, "epsrel": 1e-13, "limit": 400}


def _slope_density(relief: SlopeDistribution, dim: int):
    """Unnormalized density of the tilt α per unit α (true-area weighted)."""
    d, r = dim - 1, relief.roughness

    def rho(alpha):
        t = math.tan(alpha)
        if relief.model.value == "beckmann":
            base = math.exp(-(t / r) ** 2)
        else:
            base = (1.0 + (t / r) ** 2) ** (-(d + 2) / 2.0)
        # |s|^(d−1) d|s| · √(1 + |s|²), with |s| = tan α, d|s| = sec²α dα
        return t ** (d - 1) * base / math.cos(alpha) ** 3
    return rho


def tilt_mean(relief, func, dim: int) -> float:
    """∫_G func(α) dP by adaptive quadrature of the relief's definition."""
    if isinstance(relief, (Sawtooth, ConstantSlope)):
        return float(func(math.atan(relief.slope)))
    if isinstance(relief, SlopeDistribution):
        rho = _slope_density(relief, dim)
        # the density lives on tan α ~ r: split there so that quad sees its scale
        pts = [math.atan(relief.roughness * k) for k in (0.5, 1.0, 2.0, 4.0, 8.0)]
        num = integrate.quad(lambda a: func(a) * rho(a), 0.0, 0.5 * math.pi, points=pts,
                             **_QUAD)[0]
        den = integrate.quad(rho, 0.0, 0.5 * math.pi, points=pts, **_QUAD)[0]
        return num / den
    if isinstance(relief, Profile):
        L = relief.period
        pts = [b for b in relief.breakpoints if 0.0 < b < L] or None

        def arc(x):
            return math.sqrt(1.0 + float(relief.slope(np.array([x]))[0]) ** 2)

        def weighted(x):
            gp = float(relief.slope(np.array([x]))[0])
            return func(math.atan(abs(gp))) * math.sqrt(1.0 + gp * gp)
        return (integrate.quad(weighted, 0.0, L, points=pts, **_QUAD)[0]
                / integrate.quad(arc, 0.0, L, points=pts, **_QUAD)[0])
    raise TypeError(f"no independent reference for {type(relief).__name__}")


def azimuth_mean_cos2(dim: int) -> float:
    """E[(a, l)²] for l uniform on the unit sphere of the (n − 1)-dim tangent space."""
    if dim == 2:
        return 1.0
    w = lambda p: math.sin(p) ** (dim - 3)  # noqa: E731
    return (integrate.quad(lambda p: math.cos(p) ** 2 * w(p), 0.0, math.pi, **_QUAD)[0]
            / integrate.quad(w, 0.0, math.pi, **_QUAD)[0])


def moments(relief, dim: int) -> tuple[float, float, float, float]:
    """(∫cos α, ∫cos³α, ∫sin²α cos α, ∫(a, l)² sin²α cos α) dP, independently."""
    c = tilt_mean(relief, math.cos, dim)
    c3 = tilt_mean(relief, lambda a: math.cos(a) ** 3, dim)
    s2c = tilt_mean(relief, lambda a: math.sin(a) ** 2 * math.cos(a), dim)
    ridged = isinstance(relief, (Sawtooth, Profile))
    return c, c3, s2c, s2c * (1.0 if ridged else azimuth_mean_cos2(dim))


def lambda_kappa(relief, e: float, dim: int) -> tuple[float, float]:
    """(4.1)–(4.2): λ = 2(1 + e) ∫(a, l)² sin²α cos α / ∫cos α, 1 + κ = (1 + e) ∫cos³α / ∫cos α."""
    c, c3, _, s2cl = moments(relief, dim)
    return 2 * (1 + e) * s2cl / c, (1 + e) * c3 / c - 1
