"""An explicit periodic profile x₂ = g(x₁) with exact shading by ray casting: :class:`Profile`."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import ClassVar, cast

import numpy as np
from scipy.optimize import brentq

from .._validate import (
    check_callable,
    check_int,
    check_nonnegative,
    check_positive,
    not_vectorized,
    real_values,
)
from ._base import Facets, Relief, TiltMoments, check_tan_beta
from ._quadrature import gl

__all__ = ["Profile"]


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
    this equals (2.8) with true-area weights (docs/rough-impact.md).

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
        check_callable(self.height, "height", "height(x)")
        L = check_positive(self.period, "period")
        object.__setattr__(self, "period", L)
        if check_callable(self.slope, "slope", "slope(x)", optional=True) is None:
            object.__setattr__(self, "slope", _numeric_derivative(self.height, 1e-4 * L))
        bps = tuple(sorted({float(b) % L for b in self.breakpoints}))
        object.__setattr__(self, "breakpoints", bps)
        object.__setattr__(self, "resolution", check_int(self.resolution, "resolution", 16))
        object.__setattr__(self, "nodes", check_int(self.nodes, "nodes", 2))
        x = np.linspace(0.0, L, int(self.resolution), endpoint=False)
        g = self._on_grid("height", x)
        gp = self._on_grid("slope", x)
        if g.shape != x.shape or gp.shape != x.shape:
            raise ValueError("`height` and `slope` must be vectorized: an array of shape "
                             f"{x.shape} in must give the same shape out; got {g.shape}, "
                             f"{gp.shape}.")
        if not (np.all(np.isfinite(g)) and np.all(np.isfinite(gp))):
            raise ValueError("`height` and `slope` must be finite on the period.")
        object.__setattr__(self, "_grid", x)

    def _on_grid(self, what: str, x: np.ndarray) -> np.ndarray:
        """The user's `what` (height or slope) on the grid `x`, a float array."""
        try:
            raw = getattr(self, what)(x)
        except (TypeError, ValueError) as err:
            raise not_vectorized(f"`{what}`", err, "accept an array x and return an array of "
                                 "the same shape", "wrap it with numpy.vectorize") from err
        return real_values(raw, f"`{what}`")

    # -- constructors ----------------------------------------------------------------------------

    @classmethod
    def sinusoid(cls, max_slope: float, period: float = 1.0, **kwargs) -> Profile:
        """The sinusoid g = (max_slope L / 2π) sin(2πx/L), with max |g′| = max_slope.

        A C¹ (analytic) profile.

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

    def height_at(self, x, mirrored: bool = False) -> np.ndarray:
        """The profile g(x), or its mirror image g(−x).

        Parameters
        ----------
        x : float or array_like, shape (...)
            Abscissae x₁ (any real numbers; the profile is periodic).
        mirrored : bool
            Evaluate the mirror image g(−x) (the beam moving toward −x₁ on the original).

        Returns
        -------
        ndarray, shape (...)
        """
        x = np.asarray(x, dtype=float)
        return np.asarray(self.height(-x if mirrored else x), dtype=float)

    def slope_at(self, x, mirrored: bool = False) -> np.ndarray:
        """The slope g′(x), or that of the mirror image, −g′(−x).

        Parameters
        ----------
        x : float or array_like, shape (...)
            Abscissae x₁.
        mirrored : bool
            Differentiate the mirror image g(−x).

        Returns
        -------
        ndarray, shape (...)
        """
        x = np.asarray(x, dtype=float)
        slope = cast(Callable, self.slope)  # never None after __post_init__
        if mirrored:
            return -np.asarray(slope(-x), dtype=float)
        return np.asarray(slope(x), dtype=float)

    def _breaks(self, mirrored: bool) -> tuple:
        L = self.period
        return tuple(sorted({(-b) % L for b in self.breakpoints})) if mirrored \
            else self.breakpoints

    @property
    def amplitude(self) -> float:
        """The largest |g| over the period (on the grid): the relief band is |x₂| ≤ amplitude."""
        cache = self._cache_dict()
        if "amp" not in cache:
            cache["amp"] = float(np.max(np.abs(self.height_at(self._grid, False))))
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
        t = float(check_tan_beta(tan_beta))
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
        out: tuple[list, list]
        if s == 0.0 or np.min(c + s * self.slope_at(x, mirrored)) > 0.0:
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
            return float(self.height_at(np.array([y]), mirrored)[0]) + y * cot

        def dpsi(y):
            return float(self.slope_at(np.array([y]), mirrored)[0]) + cot

        def refine(lo, hi):  # local maximum of ψ in [lo, hi] with dψ(lo) > 0 >= dψ(hi)
            if dpsi(lo) > 0.0 >= dpsi(hi):
                return brentq(dpsi, lo, hi, xtol=1e-14 * L, rtol=1e-15)
            return hi

        # the largest local maximum of ψ over one period is a record: start the sweep there
        x = self._grid
        d = self.slope_at(x, mirrored) + cot
        cells = np.flatnonzero((d > 0.0) & (np.roll(d, -1) <= 0.0))
        cands = [refine(x[i], x[i] + L / R) for i in cells]
        x0 = max(cands, key=psi)
        xs = x0 + L * np.arange(R + 1) / R
        ps = self.height_at(xs, mirrored) + xs * cot
        ds = self.slope_at(xs, mirrored) + cot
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
        """Gauss–Legendre nodes and weights over pieces.

        The pieces are split at the breakpoints (taken mod L) and, with `panels`, into panels
        no wider than those of :meth:`_whole_period` (a long piece with several wiggles of g′
        gets as many panels as the moments over the whole period).
        """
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
                    x, w = gl(e0, e1, self.nodes)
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
            cache["length"] = float(np.sum(w * np.sqrt(1.0 + self.slope_at(x, False) ** 2)))
        return cache["length"]

    def _moments(self, dim):
        x, w = self._whole_period()
        gp2 = self.slope_at(x, False) ** 2
        S = self._length()
        s2c = float(np.sum(w * gp2 / (1.0 + gp2)) / S)
        return TiltMoments(self.period / S, float(np.sum(w / (1.0 + gp2)) / S), s2c, s2c)

    def _tilt_quadrature(self, dim):
        x, w = self._whole_period()
        gp = self.slope_at(x, False)
        return np.arctan(np.abs(gp)), w * np.sqrt(1.0 + gp * gp) / self._length()

    def _facets_on(self, intervals, mirrored: bool, scale: float) -> Facets:
        x, w = self._pieces(intervals, mirrored)
        gp = self.slope_at(x, mirrored)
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

    def _reached(self, c, s, dim, azimuths):
        """The reached facets themselves, each mirror of the profile with half the weight.

        Where a mirror casts no shadow its whole period is reached; the integrand stays a
        smooth function of x₁ (no |g′|), so no accuracy is lost at g′ = 0.
        """
        parts = []
        for mirrored in (False, True):
            visible, hidden = self._partition(c, s, mirrored)
            parts.append(self._facets_on(visible if hidden else [(0.0, self.period)],
                                         mirrored, 0.5))
        return Facets.concat(parts)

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
        t = float(check_tan_beta(tan_beta))
        c = 1.0 / math.hypot(1.0, t)
        s = t * c
        vis, _ = self._partition(c, s, mirrored)
        x, w = self._pieces(vis, mirrored, panels)
        w = w * (c + s * self.slope_at(x, mirrored)) / (self.period * c)
        return x, w
