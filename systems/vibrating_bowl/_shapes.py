"""Smooth surfaces of revolution z = h(r) for the vibrating bowl: :class:`Shape` and two shapes."""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from hybrid import check_positive

__all__ = ["Paraboloid", "Shape", "SphericalCap"]


@dataclass(frozen=True)
class Shape(ABC):
    """A smooth surface of revolution z = h(r) with h(0) = h′(0) = 0 and h″(0) = 1/ρ.

    Subclasses implement :meth:`height` and :meth:`slope_over_r`; all methods accept arrays.

    Parameters
    ----------
    rho : float
        Radius of curvature at the apex, ρ > 0.
    """

    rho: float

    def __post_init__(self):
        object.__setattr__(self, "rho", check_positive(self.rho, "rho"))

    @abstractmethod
    def height(self, r):
        """h(r), same shape as r.

        Parameters
        ----------
        r : float or array_like
            Distance r ≥ 0 from the axis (same length unit as ρ).

        Returns
        -------
        ndarray, same shape as `r`
            Height of the surface above its apex, h(r) ≥ 0 for a convex bowl.
        """

    @abstractmethod
    def slope_over_r(self, r):
        """k(r) = h′(r)/r (smooth at r = 0, k(0) = 1/ρ), same shape as r.

        Parameters
        ----------
        r : float or array_like
            Distance r ≥ 0 from the axis.

        Returns
        -------
        ndarray, same shape as `r`
            k(r), in units of 1/length; ∇f = (−k x, [−k y,] 1).
        """

    def slope(self, r):
        """h′(r), same shape as r.

        Parameters
        ----------
        r : float or array_like
            Distance r ≥ 0 from the axis.

        Returns
        -------
        ndarray, same shape as `r`
            Slope h′(r) = r k(r) (dimensionless; tan of the tilt of the surface).

        Raises
        ------
        ValueError
            Where :meth:`slope_over_r` raises (e.g. off a :class:`SphericalCap`).
        """
        r = np.asarray(r, dtype=float)
        return r * self.slope_over_r(r)


@dataclass(frozen=True)
class Paraboloid(Shape):
    """h(r) = r²/(2ρ): the surface of (4.3), curvature 1/ρ at the apex.

    Parameters
    ----------
    rho : float
        Radius of curvature at the apex, ρ > 0.
    """

    def height(self, r):
        """h(r) = r²/(2ρ).

        Parameters
        ----------
        r : float or array_like
            Distance from the axis.

        Returns
        -------
        ndarray, same shape as `r`
        """
        r = np.asarray(r, dtype=float)
        return 0.5 * r * r / self.rho

    def slope_over_r(self, r):
        """k(r) = 1/ρ for every r.

        Parameters
        ----------
        r : float or array_like
            Distance from the axis.

        Returns
        -------
        ndarray, same shape as `r`
            Constant 1/ρ.
        """
        return np.full(np.shape(r), 1.0 / self.rho)


@dataclass(frozen=True)
class SphericalCap(Shape):
    """The lower cap of the sphere of radius ρ: h(r) = ρ − √(ρ² − r²), for r < ρ.

    Raises ValueError when evaluated at r ≥ ρ (the particle has left the cap).

    Parameters
    ----------
    rho : float
        Radius ρ > 0 of the sphere (= radius of curvature at the apex).
    """

    def _root(self, r):
        r = np.asarray(r, dtype=float)
        d = self.rho * self.rho - r * r
        if np.any(d <= 0.0):
            raise ValueError(f"the spherical cap of radius rho={self.rho:g} is defined for "
                             f"r < rho; got r = {float(np.max(r)):g}.")
        return np.sqrt(d)

    def height(self, r):
        """h(r) = ρ − √(ρ² − r²).

        Parameters
        ----------
        r : float or array_like
            Distance from the axis, |r| < ρ.

        Returns
        -------
        ndarray, same shape as `r`

        Raises
        ------
        ValueError
            If some |r| ≥ ρ.
        """
        return self.rho - self._root(r)

    def slope_over_r(self, r):
        """k(r) = 1/√(ρ² − r²).

        Parameters
        ----------
        r : float or array_like
            Distance from the axis, |r| < ρ.

        Returns
        -------
        ndarray, same shape as `r`

        Raises
        ------
        ValueError
            If some |r| ≥ ρ.
        """
        return 1.0 / self._root(r)
