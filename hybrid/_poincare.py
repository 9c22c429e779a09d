"""Return maps: :class:`PoincareMap` and its Jacobian.

``pm(t, q, v)`` runs :func:`~hybrid.simulate` from a section point until the `iterates`-th return
and gives the section point reached. ``pm.jacobian(t, q, v)`` is the derivative of that map in
the reduced coordinates of the section (:class:`~hybrid._sections.SectionChart`):

* ``method="variational"``: along each flow segment of the recorded run (from the post-impact
  state to the next impact time) the variational equation of the extended state
  x = (t, q, v) is integrated; at each impact the saltation matrix is applied
  (:mod:`hybrid._saltation`). Variations of the extended state are taken at the nominal
  times, so at the end the projection P = I − ẋ∇sᵀ/(∇s·ẋ) slides δx along the flow onto the
  section s = 0 (for an impact section with ẋ = ẋ⁺ just after the last impact; for a
  stroboscopic section it only removes the δt column, which is zero there). The full
  (2n+1)×(2n+1) matrix M is then reduced: J = Sel · M · Dlift.
* ``method="fd"``: central differences of z ↦ reduce(pm(lift(z))), steps
  ``fd_step · scale`` per coordinate; error ~ fd_step² + rtol / fd_step (~1e-7 by default).

A start in contact (a stance on a :class:`~hybrid.Section`) holds constraints the section does
not: its touching gaps, and the normal speeds (and sticking slips) of the contacts the run
starts in. Both methods then differentiate the map along them (:mod:`hybrid._active`): J Π,
with Π the projection onto their tangent space in the chart's scaled coordinates, and the
finite differences step along Π and back onto the constraints, never into a floor.
"""

from __future__ import annotations

import enum
import warnings
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np

from ._active import ActiveConstraints
from ._engine import simulate
from ._errors import NoReturnError
from ._linearize import run_jacobian
from ._metric import check_vector
from ._saltation import extended_field, section_projection
from ._sections import PoincareSection, SectionChart, SectionPoint
from ._system import MechanicalSystem
from ._trajectory import ImpactKind, Trajectory
from ._validate import (
    check_enum,
    check_interval,
    check_optional_positive,
    check_positive,
    check_real,
)

__all__ = ["JacobianMethod", "Linearization", "NoReturnError", "PoincareMap", "Return"]


class JacobianMethod(enum.Enum):
    """How :meth:`PoincareMap.jacobian` differentiates the map."""

    #: variational equations along the flow, saltation matrices at impacts
    VARIATIONAL = "variational"
    #: central finite differences of the whole map in reduced coordinates
    FD = "fd"


def _method(method) -> JacobianMethod:
    return check_enum(method, JacobianMethod, "method")


@dataclass(frozen=True)
class Return:
    """One evaluation of a return map.

    Attributes
    ----------
    point : SectionPoint
        The section point reached (time modulo the period when there is one).
    t_end : float
        Unwrapped time of the last return.
    trajectory : Trajectory
        The run from the start point to the last return.
    """

    point: SectionPoint
    t_end: float
    trajectory: Trajectory


@dataclass(frozen=True)
class Linearization:
    """A return map and its derivative at one point.

    Attributes
    ----------
    point : SectionPoint
        Image of the start point.
    jacobian : ndarray, shape (d, d)
        Derivative in the reduced coordinates of `chart`.
    full : ndarray, shape (2n+1, 2n+1) or None
        Derivative in x = (t, q, v) (variational method only; not restricted to the
        constraints).
    chart : SectionChart
    trajectory : Trajectory
    constrained : ndarray, shape (d, d), or None
        Π, the projection onto the tangent space of the constraints the start holds in
        contact (:mod:`hybrid._active`): `jacobian` is the derivative along them, J Π. None
        when the start holds none beyond the section (a start in flight).
    """

    point: SectionPoint
    jacobian: np.ndarray
    full: np.ndarray | None
    chart: SectionChart
    trajectory: Trajectory
    constrained: np.ndarray | None = None


#: a return within this many ulps of the start time is a return in zero time (not a return)
_ZERO_TIME = 64

#: a finite-difference direction whose projection onto the start's constraints is below this
#: fraction of the step points into them: its column of J Π is zero
_NORMAL = 1e-8

_SIMULATE_OPTIONS = frozenset({"method", "rtol", "atol", "flow", "options", "max_impacts"})


class PoincareMap:
    """The return map of `system` to `section`, composed `iterates` times.

    Parameters
    ----------
    system : MechanicalSystem
    section : PoincareSection
        :class:`ImpactSection`, :class:`StroboscopicSection` or :class:`Section`.
    iterates : int
        Number of returns per map evaluation.
    max_time : float, optional
        Longest run of one evaluation; a run that ends before the `iterates`-th return raises
        :class:`NoReturnError`. Default (None): exactly `iterates` periods for a stroboscopic
        section, else 100·iterates periods of the system, or 1000·iterates time units for an
        autonomous system (:meth:`PoincareSection.span`).
    fd_step : float
        Relative step of ``method="fd"``.
    jacobian_rtol, jacobian_atol : float, optional
        Tolerances of the variational integration (default: the simulate ``rtol``, ``atol``).
        :meth:`with_tolerances` keeps them, so a map re-integrated at tight tolerances near
        grazing does not integrate its variational equations (whose ∂/∂t column is a central
        difference, ~1e-10) at tolerances they cannot reach.
    **simulate_options
        Passed to :func:`simulate` (``method``, ``rtol``, ``atol``, ``flow``, ``options``,
        ``max_impacts``); ``rtol`` and ``atol`` also set the variational integration unless
        `jacobian_rtol`, `jacobian_atol` are given.
    """

    def __init__(self, system, section, *, iterates=1, max_time=None, fd_step=1e-5,
                 jacobian_rtol=None, jacobian_atol=None, **simulate_options):
        if not isinstance(system, MechanicalSystem):
            raise ValueError(f"`system` must be a hybrid.MechanicalSystem; "
                             f"got {type(system).__name__}.")
        if not isinstance(section, PoincareSection):
            raise ValueError("`section` must be a hybrid section (ImpactSection, "
                             f"StroboscopicSection, Section); got {type(section).__name__}.")
        if isinstance(iterates, bool) or not isinstance(iterates, (int, np.integer)) \
                or iterates < 1:
            raise ValueError(f"`iterates` must be a positive int; got {iterates!r}.")
        max_time = check_optional_positive(max_time, "max_time")
        fd_step = check_interval(fd_step, "fd_step", 0.0, 1.0, open_lo=True, open_hi=True)
        for name in ("rtol", "atol"):
            if name in simulate_options:
                check_positive(simulate_options[name], name)
        if "events" in simulate_options:
            raise ValueError("`events` cannot be passed to a PoincareMap: the section sets them.")
        if "t_span" in simulate_options:
            raise ValueError("`t_span` cannot be passed to a PoincareMap: use `max_time`.")
        unknown = set(simulate_options) - _SIMULATE_OPTIONS
        if unknown:
            raise ValueError(f"unknown simulate option(s) {sorted(unknown)}; a PoincareMap "
                             f"passes only {sorted(_SIMULATE_OPTIONS)} to simulate().")
        section.check_system(system)
        self.system = system
        self.section = section
        self.iterates = int(iterates)
        self.max_time = max_time
        self.fd_step = float(fd_step)
        self.simulate_options = MappingProxyType(dict(simulate_options))
        self.rtol = float(simulate_options.get("rtol", 1e-10))
        self.atol = float(simulate_options.get("atol", 1e-12))
        self.jacobian_rtol = (self.rtol if jacobian_rtol is None
                              else check_positive(jacobian_rtol, "jacobian_rtol"))
        self.jacobian_atol = (self.atol if jacobian_atol is None
                              else check_positive(jacobian_atol, "jacobian_atol"))
        self._frozen = True

    def __setattr__(self, name, value):
        if getattr(self, "_frozen", False):
            raise AttributeError(f"a PoincareMap is immutable (cannot set {name!r}); build a "
                                 "new one, e.g. pm.with_iterates(k).")
        object.__setattr__(self, name, value)

    def __repr__(self) -> str:
        return (f"PoincareMap({type(self.section).__name__}, iterates={self.iterates}, "
                f"n_constraints={len(self.system.constraints)})")

    def with_iterates(self, iterates: int) -> PoincareMap:
        """The same map composed `iterates` times (e.g. 2·k after a period doubling).

        Parameters
        ----------
        iterates : int
            Number of returns per evaluation of the new map (≥ 1).

        Returns
        -------
        PoincareMap
            Same system, section, `fd_step` and simulate options; `max_time`, when set, is
            scaled by ``iterates / self.iterates``.

        Raises
        ------
        ValueError
            If `iterates` is not a positive int.
        """
        mt = self.max_time
        if mt is not None:
            mt = mt * iterates / self.iterates
        return PoincareMap(self.system, self.section, iterates=iterates, max_time=mt,
                           fd_step=self.fd_step, jacobian_rtol=self.jacobian_rtol,
                           jacobian_atol=self.jacobian_atol, **self.simulate_options)

    def with_tolerances(self, rtol, atol) -> PoincareMap:
        """The same map integrated by :func:`simulate` at tolerances `rtol`, `atol`.

        The variational tolerances (`jacobian_rtol`, `jacobian_atol`) are kept.

        Parameters
        ----------
        rtol, atol : float
            The new simulate tolerances (> 0).

        Returns
        -------
        PoincareMap

        Raises
        ------
        ValueError
            If a tolerance is not positive, or the map integrates with a user's ``flow``
            (whose tolerances it does not control).
        """
        if "flow" in self.simulate_options:
            raise ValueError("a PoincareMap with a user `flow` cannot change its tolerances.")
        opts = dict(self.simulate_options)
        opts["rtol"], opts["atol"] = check_positive(rtol, "rtol"), check_positive(atol, "atol")
        return PoincareMap(self.system, self.section, iterates=self.iterates,
                           max_time=self.max_time, fd_step=self.fd_step,
                           jacobian_rtol=self.jacobian_rtol, jacobian_atol=self.jacobian_atol,
                           **opts)

    # ------------------------------------------------------------------ evaluation
    def run(self, t, q, v) -> Return:
        """Evaluate the map from (t, q, v), keeping the trajectory.

        Parameters
        ----------
        t : float
            Start time (or phase) of the section point.
        q, v : array_like, shape (n,)
            Configuration and velocity of the section point.

        Returns
        -------
        Return
            The point reached after `iterates` returns (time modulo the period when there is
            one), the unwrapped time of the last return, and the trajectory.

        Raises
        ------
        ValueError
            If the start point is malformed (see :meth:`point`).
        StartError
            If the start point is outside the map's domain (a ValueError): inside a
            constraint beyond the gap's round-off floor (see
            :meth:`MechanicalSystem.validate_state`), or on an impact section's surface but
            not a post-impact state.
        NoReturnError
            When the run ends before the `iterates`-th return (Zeno, contact, failure,
            `max_time`), or "returns" in zero time (an impact at the start time).
        """
        t, q, v = self.point(t, q, v)
        sec = self.section
        sec.check_start(self.system, t, q, v)
        t1 = sec.span(self.system, t, self.iterates, self.max_time)
        q, v = sec.prepare(self.system, t, q, v)
        traj = simulate(self.system, q, v, (t, t1), events=sec.events(t, self.iterates),
                        **self.simulate_options)
        end = sec.endpoint(self.system, traj, self.iterates)
        if end is None:
            raise NoReturnError(f"no {self.iterates}-th return to the section from t={t:.17g}: "
                                f"the run ended with status {traj.status.name} "
                                f"({traj.message})", traj)
        if end.t - t <= _ZERO_TIME * np.finfo(float).eps * max(1.0, abs(t)):
            raise NoReturnError(f"the run from t={t:.17g} reached the section again after "
                                f"{end.t - t:.3g} s: a return in zero time (an impact at the "
                                "start) is not a return.", traj)
        point = SectionPoint(sec.wrap(self.system, end.t), end.q, end.v)
        return Return(point, end.t, traj)

    def __call__(self, t, q, v) -> SectionPoint:
        """The section point after `iterates` returns from (t, q, v).

        Parameters
        ----------
        t : float
        q, v : array_like, shape (n,)

        Returns
        -------
        SectionPoint
            (t, q, v) with shapes (), (n,), (n,); t modulo the period when there is one.
        """
        return self.run(t, q, v).point

    def point(self, t, q, v) -> SectionPoint:
        """(t, q, v) validated: t finite, q and v finite of one shape (n,) matching the system.

        Parameters
        ----------
        t : float
        q, v : array_like, shape (n,)

        Returns
        -------
        SectionPoint
            ``(t, q, v)`` as float, ndarray of shape (n,), ndarray of shape (n,).

        Raises
        ------
        ValueError
            If `t` is not finite, or `q`, `v` are not finite vectors of the system's
            dimension.
        """
        t = check_real(t, "t")
        q = check_vector(q, "q", self.system.dim)
        return SectionPoint(t, q, check_vector(v, "v", q.shape[0]))

    def chart(self, t, q, v) -> SectionChart:
        """Reduced coordinates around the section point (t, q, v).

        Parameters
        ----------
        t : float
        q, v : array_like, shape (n,)
            A point on the section (the reference of the chart).

        Returns
        -------
        SectionChart
            With d reduced coordinates (see :mod:`hybrid._sections`).

        Raises
        ------
        ValueError
            If the point is invalid (see :meth:`point`) or the section's gradient is zero
            there.
        """
        return self.section.chart(self.system, *self.point(t, q, v))

    def chart_like(self, chart: SectionChart, t, q, v) -> SectionChart:
        """`chart`'s coordinate choice around (t, q, v) on this map's section.

        Parameters
        ----------
        chart : SectionChart
            Chart whose kept and eliminated coordinates are reused (e.g. one built at a
            nearby parameter value, so that Jacobians are comparable).
        t : float
        q, v : array_like, shape (n,)
            The new reference point on the section.

        Returns
        -------
        SectionChart
            Same coordinates as `chart`, with reference (t, q, v) and this map's section
            function.
        """
        fresh = self.chart(t, q, v)
        return chart.with_reference(fresh.value, fresh.gradient, t, q, v)

    def reduced(self, z, chart: SectionChart) -> np.ndarray:
        """The map in reduced coordinates: z ↦ reduce(pm(lift(z))), shape (d,).

        Parameters
        ----------
        z : array_like, shape (d,)
            Reduced coordinates of the start point in `chart`.
        chart : SectionChart

        Returns
        -------
        ndarray, shape (d,)
            Reduced coordinates of the image point in `chart`.

        Raises
        ------
        ValueError
            If `z` has the wrong shape or cannot be lifted onto the section.
        NoReturnError
            As :meth:`run`.
        """
        p = self(*chart.lift(z))
        return chart.reduce(*p)

    # -------------------------------------------------------------------- jacobian
    def jacobian(self, t, q, v, method="variational", *, chart: SectionChart | None = None):
        """Derivative of the map in reduced coordinates, shape (d, d).

        Parameters
        ----------
        t : float
        q, v : array_like, shape (n,)
            A point on the section.
        method : {"variational", "fd"} or JacobianMethod
        chart : SectionChart, optional
            Reduced coordinates (default: ``self.chart(t, q, v)``).

        Returns
        -------
        ndarray, shape (d, d)
            J = ∂z'/∂z, with d = ``chart.dim``; its eigenvalues are the Floquet multipliers.

        Raises
        ------
        ValueError
            If `method` is unknown or the point is invalid.
        NoReturnError
            As :meth:`run`.
        """
        return self.linearize(t, q, v, method, chart=chart).jacobian

    def linearize(self, t, q, v, method="variational", *,
                  chart: SectionChart | None = None) -> Linearization:
        """The image point and the Jacobian together (one run for the variational method).

        Parameters
        ----------
        t : float
        q, v : array_like, shape (n,)
            A point on the section.
        method : {"variational", "fd"} or JacobianMethod
        chart : SectionChart, optional
            Reduced coordinates (default: ``self.chart(t, q, v)``).

        Returns
        -------
        Linearization
            The image point, the Jacobian, shape (d, d), the full (2n+1, 2n+1) derivative
            (variational method only, else None), the chart and the trajectory.

        Raises
        ------
        ValueError
            If `method` is unknown or the point is invalid.
        NoReturnError
            As :meth:`run`.
        """
        m = _method(method)
        q, v = np.asarray(q, float), np.asarray(v, float)
        chart = self.chart(t, q, v) if chart is None else chart
        ret = self.run(t, q, v)
        active = ActiveConstraints.at_start(self.system, chart, ret.trajectory, float(t), q, v,
                                            self._time_scale())
        P = None if active is None else active.projector
        if m is JacobianMethod.FD:
            J = self._fd(chart, chart.reduce(t, q, v), active)
            return Linearization(ret.point, J, None, chart, ret.trajectory, P)
        M = self._variational(float(t), q, v, ret, () if active is None else active.contacts)
        J = chart.selection(q.shape[0]) @ M @ chart.tangent(t, q, v)
        return Linearization(ret.point, J if P is None else J @ P, M, chart, ret.trajectory, P)

    def _time_scale(self) -> float:
        """The engine's time scale: ``period / 2π``, or 1 for an autonomous system."""
        period = self.system.period
        return period / (2 * np.pi) if period is not None else 1.0

    def _variational(self, t0, q0, v0, ret: Return, contacts=()) -> np.ndarray:
        """The full derivative M in x = (t, q, v), slid onto the section at the end.

        A grazing record warns, except one at the start on a constraint the run starts in
        contact with (a start whose ḟ is round-off below zero): the Jacobian is taken
        along that contact.
        """
        sysm = self.system
        traj = ret.trajectory
        for imp in traj.impacts:
            if imp.kind is ImpactKind.GRAZING and not (imp.t == t0
                                                       and imp.constraint in contacts):
                warnings.warn(f"grazing contact at t={imp.t:.12g} on the orbit: the return map "
                              "is not differentiable there; the Jacobian ignores it.",
                              RuntimeWarning, stacklevel=3)
        M, field = run_jacobian(sysm, traj, t0, q0, v0, ret.t_end, time_scale=self._time_scale(),
                                rtol=self.jacobian_rtol, atol=self.jacobian_atol)
        # δx is the variation at the nominal final time; slide it along the flow onto s = 0
        qe, ve = ret.point.q, ret.point.v
        xdot = extended_field(field, ret.t_end, qe, ve)
        gs = self.section.gradient(sysm, ret.t_end, qe, ve)
        return section_projection(xdot, gs) @ M

    def _fd(self, chart: SectionChart, z0, active: ActiveConstraints | None) -> np.ndarray:
        """Central differences of :meth:`reduced` at z0, along the start's constraints.

        Column j steps ``fd_step · scale_j`` along e_j, or, when the start holds constraints,
        along Π e_j and back onto them (:meth:`ActiveConstraints.onto`): the column is then
        (J Π)_j, and zero without a run where Π e_j = 0 (a direction into a floor).
        """
        h = self.fd_step * chart.scales()
        d = chart.dim
        J = np.zeros((d, d))
        for j in range(d):
            e = np.zeros(d)
            e[j] = h[j]
            if active is None:
                zp, zm = z0 + e, z0 - e
            else:
                step = active.projector @ e
                if np.max(np.abs(step) / h) <= _NORMAL:
                    continue
                zp, zm = active.onto(z0 + step), active.onto(z0 - step)
            J[:, j] = chart.difference(self.reduced(zp, chart), self.reduced(zm, chart)) / (
                2 * h[j])
        return J
