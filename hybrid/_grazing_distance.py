"""How far a periodic orbit is from grazing: the distances that steer :func:`continue_orbit`.

A branch of periodic orbits with a given sequence of impacts ends at a grazing, where the orbit
touches a constraint with zero normal velocity: either the normal velocity of one of its
impacts vanishes, or an interior minimum of a constraint's gap along a flight reaches zero.
Each such event has its own distance ψ ≥ 0 (:func:`grazing_distances`):

* ``("impact", k)``: the normal speed |ḟ₋| of the k-th impulsive impact of the period over the
  branch's velocity scale (for the impact the orbit starts from on an impact section, the
  section point's own post-impact speed |ḟ₊|: exact on the branch, where the recorded
  pre-impact speed of the map's image carries the map's integration error near grazing);
* ``("flight", j, i, k)``: the k-th interior local minimum of constraint i's gap in flight j
  (between impacts j − 1 and j) over the branch's gap scale.

Both are smooth along the branch up to and through the grazing (the impact velocity is a
coordinate of the orbit, the minimum of a gap a smooth function of it), with a nonzero
derivative in the arclength there; so the parameter is a smooth function of ψ near ψ = 0, and
its value p_g at the grazing is extrapolated by a polynomial in ψ through the approach
(:func:`extrapolate_to_zero`). The parameter itself is not smooth in ψ's inverse: the orbit
depends on p like √(p_g − p) where the impact velocity is the square root of the dip depth
(Nordmark's square-root singularity), which is why the steps are controlled in ψ and not in p.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from ._sections import ImpactSection, SectionChart
from ._trajectory import ImpactKind

__all__ = ["GrazeScales", "describe", "extrapolate_to_zero", "grazing_distances"]

#: samples per flight of the search for interior minima of the gaps
_SAMPLES = 257


@dataclass(frozen=True)
class GrazeScales:
    """The scales of the grazing distances, fixed along a branch.

    Attributes
    ----------
    speed : float
        The smallest velocity scale of the branch's chart (its v entries), or 1.
    gap : float
        The largest gap sampled over the flights of the branch's first orbit (the chart's
        position scale when there is none).
    """

    speed: float
    gap: float

    @classmethod
    def of(cls, orbit) -> GrazeScales:
        """The scales of a branch starting at `orbit`."""
        chart = orbit.chart
        _, top = _flight_minima(orbit)
        return cls(_velocity_scale(chart), top if top > 0 else _position_scale(chart))


def _velocity_scale(chart: SectionChart) -> float:
    n = (chart.reference.shape[0] - 1) // 2
    sc = [s for i, s in zip(chart.kept, chart.scales()) if i > n]
    return min(sc, default=1.0)


def _position_scale(chart: SectionChart) -> float:
    n = (chart.reference.shape[0] - 1) // 2
    return max(float(np.max(np.abs(chart.reference[1:n + 1]), initial=0.0)), 1e-12)


def grazing_distances(orbit, scales: GrazeScales) -> dict:
    """The distance to each grazing the orbit can meet, keyed as in the module notes.

    Parameters
    ----------
    orbit : PeriodicOrbit
    scales : GrazeScales

    Returns
    -------
    dict
        ``{("impact", k): ψ, ("flight", j, i, k): ψ, ...}``; ψ ≤ 0 only for a flight that
        crosses a constraint without an impact.
    """
    out: dict = {("impact", k): s / scales.speed for k, s in enumerate(_impact_speeds(orbit))}
    minima, _ = _flight_minima(orbit)
    out.update({("flight", *key): g / scales.gap for key, g in minima.items()})
    return out


def describe(orbit, key) -> str:
    """What touches at the grazing of `key`, for messages."""
    cons = orbit.map.system.constraints
    if key[0] == "impact":
        imp = _impulsive(orbit)[key[1]]
        name = cons[imp.constraint].name or f"constraint {imp.constraint}"
        return f"the normal velocity of the impact on {name!r} vanishes"
    name = cons[key[2]].name or f"constraint {key[2]}"
    return f"the flight touches {name!r} (an interior minimum of its gap vanishes)"


def _impulsive(orbit) -> list:
    return [i for i in orbit.impacts if i.kind not in (ImpactKind.GRAZING, ImpactKind.CAPTURE)]


def _impact_speeds(orbit) -> list:
    """|ḟ₋| of each impulsive impact of the period (the section's own impact: |ḟ₊|)."""
    sysm = orbit.map.system
    impacts = _impulsive(orbit)
    section = orbit.map.section
    speeds = [abs(sysm.constraints[i.constraint].normal_speed(i.t, i.q, i.v_minus))
              for i in impacts]
    if isinstance(section, ImpactSection) and impacts \
            and impacts[-1].constraint == section.constraint:
        c = sysm.constraints[section.constraint]
        speeds[-1] = abs(c.normal_speed(orbit.t, orbit.q, orbit.v))
    return speeds


def _flight_minima(orbit) -> tuple[dict, float]:
    """The interior local minima of every constraint's gap over the orbit's flights.

    Returns ``({(flight, constraint, k): minimum}, top)``, top the largest gap sampled. The
    minima are bracketed on `_SAMPLES` points per flight and refined by bounded Brent.
    """
    traj = orbit.trajectory
    cons = orbit.map.system.constraints
    times = [traj.t[0]] + [i.t for i in traj.impacts] + [traj.t[-1]]
    minima: dict = {}
    top = 0.0
    for j, (a, b) in enumerate(zip(times[:-1], times[1:])):
        if b - a <= 1e-12 * max(1.0, abs(b)):
            continue
        ts = np.linspace(a, b, _SAMPLES)[1:-1]
        Q, _ = traj(ts)
        for ci, c in enumerate(cons):
            f = np.array([float(c.gap(tt, qq)) for tt, qq in zip(ts, Q)])
            top = max(top, float(np.max(f)))
            dips = np.flatnonzero((f[1:-1] < f[:-2]) & (f[1:-1] <= f[2:])) + 1
            for k, i in enumerate(dips):
                minima[(j, ci, k)] = _refined_minimum(traj, c, ts[i - 1], ts[i + 1], b)
    return minima, top


def _refined_minimum(traj, c, lo, hi, t_end) -> float:
    def gap(tt):
        qq, _ = traj(tt)
        return float(c.gap(tt, qq))
    res = minimize_scalar(gap, bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-13 * max(1.0, abs(t_end))})
    return float(res.fun)


def extrapolate_to_zero(psi, p) -> float:
    """The value at ψ = 0 of the polynomial through the points (ψᵢ, pᵢ) (Lagrange).

    Parameters
    ----------
    psi, p : sequence of float
        Distinct abscissae ψᵢ > 0 and the values pᵢ.

    Returns
    -------
    float
    """
    psi = np.asarray(psi, dtype=float)
    total = 0.0
    for i, pi in enumerate(p):
        others = np.delete(psi, i)
        total += float(pi) * float(np.prod(others / (others - psi[i])))
    return total
