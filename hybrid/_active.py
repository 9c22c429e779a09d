"""The constraints a return map's start holds, in the reduced coordinates of its section.

A section point in contact (a rimless wheel's stance tip on a :class:`~hybrid.Section` crossed
mid-stance) lies on a manifold of lower dimension than the section: the gaps that touch there
are zero, and for each contact of the mode the run starts in (read back from the run's
records, :func:`~hybrid._linearize.start_mode`) the normal speed ḟ = ∇f·(v − w) is zero too,
and a sticking contact's slip velocity T(v − w). A perturbation off that manifold enters a
constraint (not a start at all) or leaves the contact (another branch of the map), so the
Jacobians of :class:`~hybrid.PoincareMap` differentiate the map *along* it.

With K the derivative of these constraints r(x) in the chart's coordinates (K = ∂r/∂x · D,
D the chart's :meth:`~hybrid.SectionChart.tangent`), written in the scaled coordinates
u = z / scales, the tangent space is the null space of K and Π = I − V Vᵀ (V its row space)
the orthogonal projection onto it; the Jacobian is J Π, zero on the normal directions. A row
that the section itself implies (an impact section's own gap, which the chart already solves
for) has K ≈ 0 and is dropped. :meth:`ActiveConstraints.onto` returns a nearby point to the
manifold by the chord Newton iteration z ← z − K⁺ r(lift(z)), so that a finite-difference step
along Π stays within the constraints to round-off, not merely to first order.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ._engine._contact import ContactDynamics
from ._linearize import start_mode
from ._sections import SectionChart, _join, _split
from ._system import gap_floor
from ._trajectory import SlipState

__all__ = ["ActiveConstraints"]

_EPS = float(np.finfo(float).eps)
#: difference step of ∂r/∂x, relative to max(1, |xᵢ|) (error ~ ε^(2/3) ≈ 1e-10)
_H = _EPS ** (1 / 3)
#: a constraint row whose derivative along the section is below this fraction of its whole
#: (scaled) derivative is implied by the section; a singular value below this fraction of the
#: largest is a redundant constraint (both far above the differences' error, ~1e-10)
_IMPLIED = 1e-6
#: chord Newton corrections of :meth:`ActiveConstraints.onto` (each gains ~ the step size)
_CORRECTIONS = 4


@dataclass(frozen=True)
class ActiveConstraints:
    """The constraints a start holds, linearized in a chart's scaled coordinates.

    Attributes
    ----------
    chart : SectionChart
        The chart of the start.
    touching : tuple of int
        The constraints at f = 0 at the start (to the gap's round-off floor).
    contacts : tuple of int
        Those of them in contact: the mode the run starts in.
    labels : tuple of str
        The constraints kept, e.g. ``("gap 6", "ḟ 6", "slip 6")``.
    projector : ndarray, shape (d, d)
        Π in the chart's coordinates z: the projection onto the tangent space of the
        constraints (orthogonal in the scaled coordinates z / scales).
    """

    chart: SectionChart
    touching: tuple
    contacts: tuple
    labels: tuple
    projector: np.ndarray
    _residual: Callable[[np.ndarray], np.ndarray]
    _rows: np.ndarray       # which entries of the residual are kept
    _size: np.ndarray       # their scaled derivatives' norms (the residuals' units)
    _pinv: np.ndarray       # K⁺ in the scaled coordinates, normalized rows, shape (d, rows)

    @classmethod
    def at_start(cls, system, chart: SectionChart, traj, t, q, v,
                 time_scale: float) -> ActiveConstraints | None:
        """The constraints the start (t, q, v) of the run `traj` holds, or None (none).

        Parameters
        ----------
        system : MechanicalSystem
        chart : SectionChart
            Reduced coordinates around the start.
        traj : Trajectory
            The map's run from (t, q, v) (its contact records give the start's mode).
        t : float
        q, v : ndarray, shape (n,)
        time_scale : float
            The engine's time scale (``period / 2π`` or 1).

        Returns
        -------
        ActiveConstraints or None
            None when no constraint restricts the chart (a start in flight, or only the
            impact section's own surface): the Jacobian is then the full derivative.
        """
        q, v = np.asarray(q, float), np.asarray(v, float)
        mode = start_mode(system, traj, t, q, v, time_scale)
        in_mode = [ac.index for ac in mode]
        touching = [i for i, c in enumerate(system.constraints)
                    if i in in_mode or _touches(c, t, q)]
        if not touching:
            return None
        residual = _Residual(system, touching, mode, time_scale, t, q, v)
        x0 = _join(t, q, v)
        C = _derivative(residual, x0)
        size = np.linalg.norm(C * chart.state_scales(), axis=1)
        scales = chart.scales()
        K = (C @ chart.tangent(t, q, v)) * scales
        rows = np.flatnonzero(np.linalg.norm(K, axis=1) > _IMPLIED * size)
        if not rows.size:
            return None
        U, s, Vt = np.linalg.svd(K[rows] / size[rows, None], full_matrices=False)
        rank = int(np.count_nonzero(s > _IMPLIED * s[0]))
        V = Vt[:rank].T
        pinv = V @ (U[:, :rank].T / s[:rank, None])
        proj_u = np.eye(chart.dim) - V @ V.T
        projector = proj_u * scales[:, None] / scales[None, :]
        labels = tuple(residual.labels[i] for i in rows)
        return cls(chart, tuple(touching), tuple(in_mode), labels, projector, residual, rows,
                   size[rows], pinv)

    def onto(self, z) -> np.ndarray:
        """A point of the chart near `z` where the constraints hold (chord Newton), shape (d,).

        Parameters
        ----------
        z : array_like, shape (d,)
            Reduced coordinates near the start (e.g. a finite-difference step along
            :attr:`projector`).

        Returns
        -------
        ndarray, shape (d,)
        """
        z = np.array(z, dtype=float)
        scales = self.chart.scales()
        for _ in range(_CORRECTIONS):
            r = self._residual(_join(*self.chart.lift(z)))[self._rows] / self._size
            du = self._pinv @ r
            z -= scales * du
            if np.max(np.abs(du)) <= 4 * _EPS:
                break
        return z


class _Residual:
    """r(x): the touching gaps, then each mode contact's ḟ (and slip velocity if it sticks)."""

    def __init__(self, system, touching, mode, time_scale, t, q, v):
        self.system, self.touching, self.mode = system, list(touching), list(mode)
        self.dyn = ContactDynamics(system, self.mode, time_scale)
        self.labels = [f"gap {i}" for i in self.touching]
        for k, ac in enumerate(self.mode):
            self.labels.append(f"ḟ {ac.index}")
            if ac.state is SlipState.STICK:
                rows = self.dyn.slip_velocity(t, q, v, k).shape[0]
                self.labels.extend(f"slip {ac.index}" for _ in range(rows))

    def __call__(self, x) -> np.ndarray:
        t, q, v = _split(x)
        cons = self.system.constraints
        out = [cons[i].gap_value(t, q) for i in self.touching]
        for k, ac in enumerate(self.mode):
            out.append(cons[ac.index].normal_speed(t, q, v))
            if ac.state is SlipState.STICK:
                out.extend(self.dyn.slip_velocity(t, q, v, k))
        return np.array(out, dtype=float)


def _touches(c, t, q) -> bool:
    """Whether the gap of `c` is zero up to round-off (:func:`~hybrid._system.gap_floor`)."""
    f = c.gap_value(t, q)
    return abs(f) <= gap_floor(f, c.gradient_value(t, q), c.surface_velocity(t, q), t, q)


def _derivative(fun, x0) -> np.ndarray:
    """∂fun/∂x at x0 by central differences, shape (len(fun(x0)), len(x0))."""
    cols = []
    for i in range(x0.shape[0]):
        h = _H * max(1.0, abs(x0[i]))
        xp, xm = x0.copy(), x0.copy()
        xp[i] += h
        xm[i] -= h
        cols.append((fun(xp) - fun(xm)) / (2 * h))
    return np.column_stack(cols)
