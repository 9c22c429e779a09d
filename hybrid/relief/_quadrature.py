"""Deterministic quadrature rules shared by the reliefs (Gauss–Legendre on [0, 1] and panels)."""

from __future__ import annotations

import math
from functools import cache

import numpy as np
from scipy.special import gammaln

__all__ = ["gauss", "gl", "gl_sqrt", "sphere_weight_norm"]


@cache
def gauss(m: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss–Legendre nodes and weights on [0, 1]."""
    x, w = np.polynomial.legendre.leggauss(m)
    return 0.5 * (x + 1.0), 0.5 * w


def gl(a: float, b: float, m: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = gauss(m)
    return a + (b - a) * x, (b - a) * w


def gl_sqrt(a: float, b: float, m: int) -> tuple[np.ndarray, np.ndarray]:
    """Gauss–Legendre in u on [0, 1] with x = a + (b − a) u²: exact for series in √(x − a)."""
    u, w = gauss(m)
    return a + (b - a) * u * u, 2.0 * (b - a) * u * w


def sphere_weight_norm(n: int) -> float:
    """Z_n = ∫₀^π sin^{n−3} φ dφ (n ≥ 3): the azimuth measure on S^{n−2} reduced to φ."""
    return math.exp(0.5 * math.log(math.pi) + gammaln((n - 2) / 2) - gammaln((n - 1) / 2))
