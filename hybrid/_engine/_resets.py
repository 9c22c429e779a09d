"""Impacts: projection onto the surfaces and the sequential resolution of the jump.

At an impact instant the *impact set* is every constraint that fired and every one that
touches its surface (f = 0 up to round-off: resting contacts, a row of touching balls). The
configuration is projected onto all their surfaces at once (Newton steps in the metric of A,
q ← q − A⁻¹Gᵀ(GA⁻¹Gᵀ)⁺f), then the laws are applied sequentially in constraint-index order,
sweeping the set until no constraint of it still approaches (ḟ < 0): an active contact pushed
into its surface by another impact's impulse takes its own law, so a resting contact is never
violated. This is the sequential (propagation) model of multiple impacts; it gives Newton's
cradle its textbook outcome. A law whose output still approaches its own surface (κ < 0 on a
steep relief) is *captured*: the remaining normal approach is removed by a plastic impulse
(recorded as ImpactKind.CAPTURE), after which the constraint may enter contact. If the sweep
has not settled after ``10 ×`` the size of the set, the remaining approach is removed by one
plastic impulse LCP (also CAPTURE).
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from .._metric import ContactFrame
from .._trajectory import Impact, ImpactKind
from .._validate import all_finite, check_vector
from ._contact import _lcp_nnls, _metric_correction

__all__ = ["Instant", "frame_of", "project_onto", "resolve"]


class Instant:
    """The system's callables at one instant, each evaluated once per (t, q) (and v).

    At an impact the same gradient, surface velocity, contact frame and free acceleration
    are needed by the law, the grazing and resting tests, the Zeno monitor and the restart
    step; the callables are functions of their arguments, so each value is computed (and
    validated) once and reused. The memo is cleared whenever `t` changes, so it holds the
    values of one instant only.
    """

    def __init__(self, system):
        self.system = system
        self._t: float | None = None
        self._memo: dict = {}

    def _get(self, key, t, make):
        if t != self._t:
            self._memo.clear()
            self._t = t
        try:
            return self._memo[key]
        except KeyError:
            value = self._memo[key] = make()
            return value

    def gradient(self, i, t, q) -> np.ndarray:
        """∇fᵢ(t, q) (validated, :meth:`Constraint.gradient_value`); do not modify."""
        return self._get(("grad", i, q.tobytes()), t,
                         lambda: self.system.constraints[i].gradient_value(t, q))

    def surface_velocity(self, i, t, q) -> np.ndarray:
        """wᵢ(t, q) (:meth:`Constraint.surface_velocity`); do not modify."""
        return self._get(("w", i, q.tobytes()), t,
                         lambda: self.system.constraints[i].surface_velocity(t, q))

    def frame(self, i, t, q) -> ContactFrame:
        """The contact frame of constraint i (:func:`frame_of`)."""
        return self._get(("frame", i, q.tobytes()), t, lambda: frame_of(self.system, i, t, q))

    def acceleration(self, t, q, v) -> np.ndarray:
        """The free acceleration (:meth:`MechanicalSystem.acceleration`); do not modify."""
        return self._get(("acc", q.tobytes(), v.tobytes()), t,
                         lambda: self.system.acceleration(t, q, v))

    def normal_speed(self, i, t, q, v) -> float:
        """ḟᵢ = ∇fᵢ·(v − wᵢ), validated finite as :meth:`Constraint.normal_speed`."""
        value = float(self.gradient(i, t, q).dot(v - self.surface_velocity(i, t, q)))
        if not math.isfinite(value):
            raise self.system.constraints[i]._bad("gradient` or `velocity", "finite values",
                                                  f"ḟ = {value}", t)
        return value

    def memo(self, key, t, make):
        """Any other value of this instant, computed by ``make()`` once per `key`."""
        return self._get(key, t, make)


def frame_of(system, i, t, q) -> ContactFrame:
    """The contact frame of constraint `i` at (t, q), validated, with a located message."""
    c = system.constraints[i]
    grad = c.gradient_value(t, q)  # a float array of the shape of q
    try:
        if not all_finite(grad):
            check_vector(grad, "gradient", q.shape[0])  # names the non-finite entry
        return ContactFrame.from_cholesky(system.mass_matrix(t, q), system.cholesky(t, q), grad,
                                          c.tangent_value(t, q))
    except ValueError as err:
        raise ValueError(f"constraint {i} ({c.name!r}) at t={t:.17g}: {err}") from None


def project_onto(system, t, q, indices, iterations: int = 2) -> np.ndarray:
    """Q moved A-orthogonally onto fᵢ = 0 for all i in `indices` (Newton iterations)."""
    for _ in range(iterations):
        G = np.array([system.constraints[i].gradient_value(t, q) for i in indices])
        f = np.array([system.constraints[i].gap_value(t, q) for i in indices])
        if not f.any():
            break
        q = q - _metric_correction(system, system.cholesky(t, q), G, f)
    return q


def resolve(system, options, t, q, v_minus, hit, touching, capture=False, depth=None,
            instant=None):
    """Apply the impact laws at time t.

    Parameters
    ----------
    system : MechanicalSystem
    options : EngineOptions
    t : float
    q : ndarray, shape (n,)
        Configuration at the impact (before projection).
    v_minus : ndarray, shape (n,)
    hit : list of int
        Constraints that fired.
    touching : list of int
        Other constraints at f = 0 (active contacts, touching surfaces).
    capture : bool
        Remove a sub-grazing approach of the fired constraints (a disarmed constraint that
        sinks into its surface: the motion is held at f = 0 instead).
    depth : dict of int to float, optional
        Gap tolerance δᵢ of each fired constraint (the integration's resolution of f): a
        fired constraint whose motion turns away by itself (f̈ > 0) within that depth, ḟ₋² ≤
        2 f̈ δᵢ, is a grazing minimum of f, not an impact (:func:`_grazes`).
    instant : Instant, optional
        The values of the system's callables at this instant, shared with the caller
        (default: a new one).

    Returns
    -------
    q : ndarray, shape (n,)
        The projected configuration.
    v : ndarray, shape (n,)
        The post-impact velocity.
    impacts : list of Impact
        In the order applied; grazing contacts of the fired constraints included.
    """
    group = sorted(set(hit) | set(touching))
    at = Instant(system) if instant is None else instant
    if options.project:
        q = project_onto(system, t, q, group if len(group) > 1 else hit)
    frames = {i: at.frame(i, t, q) for i in group}
    v = v_minus.copy()
    new: list[Impact] = []
    pending_grazing = set(hit)
    grazes = {i for i in hit if depth is not None
              and _grazes(at, t, q, frames[i], i, v, depth.get(i, 0.0))}
    settled = False
    for _ in range(10 * len(group)):
        changed = False
        for i in group:
            fdot, threshold, w = _approach(at, options, t, q, frames[i], i, v)
            if i in grazes and i in pending_grazing:
                v = _grazing(system, t, q, frames[i], i, v, fdot, capture, new)
            elif fdot < -threshold:
                v = _law_impact(at, options, t, q, frames[i], i, v, w, new)
                changed = True
                pending_grazing.discard(i)
            elif i in pending_grazing and fdot <= threshold:
                v = _grazing(system, t, q, frames[i], i, v, fdot, capture, new)
            pending_grazing.discard(i)
        if not changed:
            settled = True
            break
    if not settled:
        v = _plastic_completion(system, t, q, v, group, frames, new)
    return q, v, _simultaneous(new, hit)


def _approach(at, options, t, q, frame, i, v):
    """(ḟ, grazing threshold, w) of constraint `i` at velocity `v` (relative to its surface).

    The threshold is ``grazing_rtol · |N| |v_rel|`` (metric of A): the impact is grazing when
    |ḟ| is below it.
    """
    w = at.surface_velocity(i, t, q)
    v_rel = v - w
    fdot = frame.normal_speed(v_rel)
    return fdot, options.grazing_rtol * np.sqrt(frame.norm2 * frame.dot(v_rel, v_rel)), w


def _grazes(at, t, q, frame, i, v, depth) -> bool:
    """The motion at constraint `i` is a minimum of f within `depth`: f̈ > 0, ḟ² ≤ 2 f̈ δ.

    Then the free motion would dip at most ḟ²/(2f̈) ≤ δ below the surface and turn back by
    itself (f̈ = ∇f·q̈ + γ, the free acceleration): a grazing contact, which gets no impulse,
    in any dimension (the incidence-angle test cannot see it in one degree of freedom, where
    the velocity is purely normal).
    """
    if depth <= 0.0:
        return False
    c = at.system.constraints[i]
    fdot = frame.normal_speed(v - at.surface_velocity(i, t, q))
    if fdot >= 0.0:
        return False
    acc = at.acceleration(t, q, v)
    fddot = float(frame.grad @ acc) + c.gamma_value(t, q, v)
    return fddot > 0.0 and fdot * fdot <= 2.0 * fddot * depth


def _law_impact(at, options, t, q, frame, i, v, w, new):
    """The velocity after the law's impact on constraint `i` (recorded in `new`).

    A law output that still approaches the surface beyond the grazing threshold is captured:
    its normal approach is removed by a plastic impulse (a second record, CAPTURE).
    """
    c = at.system.constraints[i]
    result = c.law.resolve(frame, v - w)
    v_plus = result.v_plus + w
    new.append(_record(frame, t, q, v.copy(), v_plus, i, c.name, ImpactKind.IMPACT,
                       result.regime))
    fdot_plus, thr_plus, _ = _approach(at, options, t, q, frame, i, v_plus)
    if fdot_plus < -thr_plus:
        captured = v_plus - fdot_plus / frame.norm2 * frame.N
        new.append(_record(frame, t, q, v_plus, captured, i, c.name, ImpactKind.CAPTURE))
        v_plus = captured
    return v_plus


def _grazing(system, t, q, frame, i, v, fdot, capture, new):
    """Record a grazing contact of constraint `i` (no impulse); return the velocity after.

    With `capture`, a grazing motion that would sink (ḟ < 0) has ḟ removed (CAPTURE).
    """
    name = system.constraints[i].name
    new.append(_record(frame, t, q, v.copy(), v.copy(), i, name, ImpactKind.GRAZING))
    if capture and fdot < 0.0:  # the grazing motion would sink: remove ḟ < 0
        v_plus = v - fdot / frame.norm2 * frame.N
        new.append(_record(frame, t, q, v.copy(), v_plus, i, name, ImpactKind.CAPTURE))
        return v_plus
    return v


def _simultaneous(new, hit):
    """The records relabelled SIMULTANEOUS when several constraints fired or took impulses."""
    impulsive = {imp.constraint for imp in new if imp.kind is not ImpactKind.GRAZING}
    if len(impulsive) > 1 or len(hit) > 1:
        return [replace(imp, kind=ImpactKind.SIMULTANEOUS) if imp.kind is ImpactKind.IMPACT
                else imp for imp in new]
    return new


def _plastic_completion(system, t, q, v, group, frames, new):
    """Remove the remaining approach of the group by one plastic impulse (an LCP, nnls)."""
    cons = system.constraints
    G = np.array([frames[i].grad for i in group])
    fdot = np.array([frames[i].normal_speed(v - cons[i].surface_velocity(t, q)) for i in group])
    L = system.cholesky(t, q)
    X = np.linalg.solve(L, G.T)
    P = _lcp_nnls(X.T @ X, fdot)
    v_new = v + np.linalg.solve(L.T, X @ P)
    for i, p in zip(group, P):
        if p > 0.0:
            tangent = None if frames[i].tangent is None else np.zeros(frames[i].tangent.shape[0])
            new.append(Impact(t, q, v.copy(), v_new, i, cons[i].name, ImpactKind.CAPTURE,
                              p * frames[i].grad, float(p), tangent))
    return v_new


def _record(frame, t, q, v_minus, v_plus, i, name, kind, regime=None) -> Impact:
    """An Impact record with its impulse A(v⁺ − v⁻) and contact components from `frame`."""
    impulse, normal, tangent = frame.impulse_components(v_plus - v_minus)
    return Impact(t, q, v_minus, v_plus, i, name, kind, impulse, normal, tangent, regime)
