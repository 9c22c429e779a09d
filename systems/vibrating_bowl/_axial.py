"""The axial period-m orbit of the vibrating bowl and its transverse stability.

:class:`AxialOrbit` classifies the multipliers; :func:`critical_curvature` finds the 1/ρ where
the orbit loses transverse stability.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, fields
from typing import TYPE_CHECKING

import numpy as np
from scipy.optimize import brentq

from hybrid import PeriodicOrbit, check_positive

from ._theory import check_m

if TYPE_CHECKING:  # pragma: no cover - annotations only
    from ._system import VibratingBowl

__all__ = ["AxialOrbit", "MultiplierKind", "critical_curvature"]


class MultiplierKind(enum.Enum):
    """Which motion a Floquet multiplier of the axial orbit belongs to."""

    #: eigenvector in (phase, v_z): the bouncing ball along the axis
    VERTICAL = "vertical"
    #: eigenvector in (x, [y], v_x, [v_y]): deviation from the axis
    TRANSVERSE = "transverse"


@dataclass(frozen=True)
class AxialOrbit(PeriodicOrbit):
    """The axial period-m orbit, its multipliers split into vertical and transverse.

    A :class:`hybrid.PeriodicOrbit`.

    The reduced coordinates of the impact section are (t mod T, x, [y], v_x, [v_y], v_z) (z is
    solved from f = 0). A multiplier is VERTICAL when its eigenvector lies in (phase, v_z) and
    TRANSVERSE when it lies in (x, [y], v_x, [v_y]); the reflection x ↦ −x maps the orbit to
    itself, so the Jacobian is block diagonal and every eigenvector is one or the other (when a
    vertical and a transverse multiplier coincide the blocks' spectra are used instead).

    Attributes
    ----------
    m : int
        Impacts every m periods of the surface.
    dim : int
        2 (x, z) or 3 (x, y, z).

    All attributes of :class:`hybrid.PeriodicOrbit` (``t, q, v, multipliers, eigenvectors,
    jacobian, stable, trajectory, impacts, chart, ...``) are there too.
    """

    m: int = 1
    dim: int = 3

    @classmethod
    def from_orbit(cls, orbit: PeriodicOrbit, m: int, dim: int) -> AxialOrbit:
        """The classification of an axial `orbit` found by :func:`hybrid.find_periodic_orbit`."""
        return cls(**{f.name: getattr(orbit, f.name) for f in fields(PeriodicOrbit)},
                   m=m, dim=dim)

    @property
    def orbit(self) -> PeriodicOrbit:
        """The orbit itself (an AxialOrbit is a PeriodicOrbit)."""
        return self

    def _indices(self):
        labels = list(self.orbit.chart.labels)
        n = self.dim
        vert = [labels.index("t mod T"), labels.index(f"v[{n - 1}]")]
        trans = [i for i in range(len(labels)) if i not in vert]
        return vert, trans

    @property
    def vertical_indices(self) -> list[int]:
        """Indices of (phase, v_z) in the reduced coordinates."""
        return self._indices()[0]

    @property
    def transverse_indices(self) -> list[int]:
        """Indices of (x, [y], v_x, [v_y]) in the reduced coordinates."""
        return self._indices()[1]


    @property
    def kinds(self) -> tuple:
        """MultiplierKind of each multiplier, from the weight of its eigenvector."""
        V = self.orbit.eigenvectors
        vert = self.vertical_indices
        w = np.sum(np.abs(V[vert]) ** 2, axis=0) / np.sum(np.abs(V) ** 2, axis=0)
        return tuple(MultiplierKind.VERTICAL if wk > 0.5 else MultiplierKind.TRANSVERSE
                     for wk in w)

    @property
    def coupling(self) -> float:
        """Largest entry of the off-diagonal blocks of the Jacobian (0 in exact arithmetic)."""
        J = self.orbit.jacobian
        v, t = self._indices()
        return float(max(np.max(np.abs(J[np.ix_(v, t)])), np.max(np.abs(J[np.ix_(t, v)]))))

    def _select(self, kind: MultiplierKind) -> np.ndarray:
        kinds = self.kinds
        nv = sum(k is MultiplierKind.VERTICAL for k in kinds)
        if nv == 2:
            return self.multipliers[[k is kind for k in kinds]]
        v, t = self._indices()  # degenerate eigenspaces mix: use the blocks' spectra
        idx = v if kind is MultiplierKind.VERTICAL else t
        mu = np.linalg.eigvals(self.orbit.jacobian[np.ix_(idx, idx)]).astype(complex)
        return mu[np.argsort(-np.abs(mu), kind="stable")]

    @property
    def vertical_multipliers(self) -> np.ndarray:
        """The two multipliers of the motion along the axis, shape (2,)."""
        return self._select(MultiplierKind.VERTICAL)

    @property
    def transverse_multipliers(self) -> np.ndarray:
        """The 2(dim − 1) multipliers of deviations from the axis (each twice in 3-D)."""
        return self._select(MultiplierKind.TRANSVERSE)

    @property
    def transverse_radius(self) -> float:
        """Spectral radius of the transverse multipliers."""
        return float(np.max(np.abs(self.transverse_multipliers)))

    @property
    def vertical_radius(self) -> float:
        return float(np.max(np.abs(self.vertical_multipliers)))

    @property
    def transverse_block(self) -> np.ndarray:
        """The (x, v_x) block of the Jacobian, shape (2, 2) (compare :func:`transverse_matrix`)."""
        labels = list(self.orbit.chart.labels)
        i, j = labels.index("q[0]"), labels.index("v[0]")
        return self.orbit.jacobian[np.ix_([i, j], [i, j])]

    @property
    def vertical_block(self) -> np.ndarray:
        """The (phase, v_z) block of the Jacobian, shape (2, 2) (see :func:`vertical_matrix`)."""
        v = self.vertical_indices
        return self.orbit.jacobian[np.ix_(v, v)]


def critical_curvature(bowl: VibratingBowl, m: int, *, start: float = 0.02,
                       xtol: float = 1e-12, orbit: AxialOrbit | None = None,
                       **simulate_options) -> tuple[float, int]:
    """The 1/ρ at which a transverse multiplier of the axial orbit leaves the unit circle.

    Root of (transverse spectral radius − 1) in 1/ρ (units ω²/g), from the full numerical
    monodromy of the axial period-m orbit of ``bowl.with_rho(1/x)``. The bracket comes from a
    scan from `start` (doubling while stable, halving while unstable); the axial orbit is
    found once and reused (it does not depend on ρ).

    Parameters
    ----------
    bowl : VibratingBowl
        Everything but ρ.
    m : int
    start : float
        First 1/ρ of the scan, in units of ω²/g.
    xtol : float
        Absolute tolerance on 1/ρ (units ω²/g) of Brent's method (relative tolerance 1e-10).
    orbit : AxialOrbit, optional
        An axial orbit of the same bowl at any ρ.
    **simulate_options
        Passed to :meth:`VibratingBowl.poincare_map`.

    Returns
    -------
    inv_rho : float
        The critical 1/ρ in units of ω²/g.
    evaluations : int
        Monodromy evaluations used.

    Raises
    ------
    ValueError
        If no stable 1/ρ is found down to 2⁻¹⁶·`start` (e.g. for 1 + κ < λ, where (4.3) has
        B < 0), or no unstable one up to 2²⁰·`start`; or if `bowl` is not a VibratingBowl.
    """
    from ._system import VibratingBowl  # here: _system imports this module

    if not isinstance(bowl, VibratingBowl):
        raise ValueError(f"`bowl` must be a VibratingBowl; got {type(bowl).__name__}.")
    m = check_m(m)
    start = check_positive(start, "start")
    unit = bowl.omega**2 / bowl.g
    ref = bowl.axial_orbit(m, **simulate_options) if orbit is None else orbit
    count = [0]

    def excess(x):
        count[0] += 1
        ax = bowl.with_rho(1.0 / (x * unit)).axial_orbit(m, start=ref, **simulate_options)
        return ax.transverse_radius - 1.0

    x = start
    if excess(x) < 0:
        for _ in range(20):
            if excess(2.0 * x) > 0:
                lo, hi = x, 2.0 * x
                break
            x *= 2.0
        else:
            raise ValueError(f"no transversally unstable 1/ρ found up to {2 * x:g} ω²/g.")
    else:
        for _ in range(16):
            if excess(0.5 * x) < 0:
                lo, hi = 0.5 * x, x
                break
            x *= 0.5
        else:
            raise ValueError("no transversally stable 1/ρ found down to "
                             f"{0.5 * x:.3g} ω²/g: every surface is unstable.")
    root = brentq(excess, lo, hi, xtol=xtol, rtol=1e-10)
    return float(root), count[0]
