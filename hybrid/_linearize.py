"""Linearization of a recorded hybrid run through impacts *and* contact phases.

The run is cut at every instant where its vector field or its state jumps: impacts, entries
into contact, lift-offs and stick/slip changes (all read back from the trajectory's records).
Along each piece the variational equation of x = (t, q, v) is integrated with the piece's own
field: the free flow, or the constrained flow of the contact mode active there
(:class:`hybrid._engine._contact.ContactDynamics`). At each instant the jump of δx is:

* an impact: the saltation matrix of its reset, with the fields before and after it (the
  constrained field when it enters or leaves contact); a *capture* (ImpactKind.CAPTURE) and a
  Zeno completion compose the law with the plastic projection u ↦ u − (∇f·u/|N|²)N, whose
  derivative I − N∇fᵀ/|N|² removes the normal velocity variation;
* a lift-off or a stick → slip change: the identity, because the contact force (and with it
  the friction) is continuous there — λ = 0 at a lift-off, |λ_t| = μλ with the same direction
  at the cone — so the field does not jump;
* a slip → stick change: the switching saltation I + (ẋ⁺ − ẋ⁻)∇hᵀ/(∇h·ẋ⁻), h the slip
  velocity along the slip direction (the friction jumps from −μλĉ to the sticking reaction).

A sticking phase makes the map locally constant in the directions it locks (the plastic
projection and the constrained flow give those rows zero, to ~1e-8 where the field's
derivative is a difference of a field that holds γ by differences: the state at a lift-off is
fixed by the surface's motion), never NaN. A direct entry into contact in mid-run (without an
impact) is taken as the identity; its switching term is not modelled.
"""

from __future__ import annotations

import numpy as np

from ._engine._contact import ActiveContact, ContactDynamics
from ._laws import ImpactLaw
from ._saltation import flow_jacobian, guard_saltation, saltation_matrix
from ._trajectory import ContactStart, ImpactKind, SlipState

__all__ = ["run_jacobian", "start_mode"]


class _Plastic(ImpactLaw):
    """The law `inner` followed by the plastic projection onto ḟ = 0 (capture, Zeno)."""

    def __init__(self, inner: ImpactLaw):
        self.inner = inner

    def _post_velocity(self, frame, v):
        u = self.inner.post_velocity(frame, v)
        return u - frame.normal_speed(u) / frame.norm2 * frame.N

    def _jacobian(self, frame, v):
        P = np.eye(v.shape[0]) - np.outer(frame.N, frame.grad) / frame.norm2
        return P @ self.inner.frame_jacobian(frame, v)


def _entry(traj, contact) -> float:
    """The instant the engine entered the contact (a Zeno entry: the completing impact)."""
    if contact.entered_by is ContactStart.ZENO:
        times = [imp.t for imp in traj.impacts if imp.constraint == contact.constraint
                 and imp.kind is not ImpactKind.GRAZING and imp.t <= contact.t_start]
        return max(times) if times else contact.t_start
    return contact.t_start


def _state_at(contact, t):
    for iv in contact.slip:
        if iv.t_start <= t <= iv.t_end:
            return iv.state
    return None


def _mode(system, traj, a, b, q, v, time_scale):
    """The contact mode on (a, b), with slip directions from the state (q, v) at a."""
    mid = 0.5 * (a + b)
    mode = []
    for c in traj.contacts:
        if _entry(traj, c) <= a and c.t_end >= b:
            state = _state_at(c, mid) if c.slip else None
            ac = ActiveContact(c.constraint, state)
            if state is SlipState.SLIP:
                probe = ContactDynamics(system, [ActiveContact(c.constraint, SlipState.STICK)],
                                        time_scale)
                ct = probe.slip_velocity(a, q, v, 0)
                ac.direction = ct / np.linalg.norm(ct)
            mode.append(ac)
    return mode


def start_mode(system, traj, t0, q0, v0, time_scale) -> list:
    """The contact mode the recorded run `traj` starts in at t0 (a list of ActiveContact).

    Parameters
    ----------
    system : MechanicalSystem
    traj : Trajectory
        A run that starts at (t0, q0, v0).
    t0 : float
    q0, v0 : ndarray, shape (n,)
    time_scale : float
        The engine's time scale (``period / 2π`` or 1).

    Returns
    -------
    list of ActiveContact
        The contacts open at t0, with their friction state there (empty: a start in flight).
    """
    return _mode(system, traj, t0, t0, np.asarray(q0, float), np.asarray(v0, float),
                 time_scale)


def _field(system, mode, time_scale):
    return system if not mode else ContactDynamics(system, mode, time_scale)


def run_jacobian(system, traj, t0, q0, v0, t_end, *, time_scale, rtol, atol):
    """∂x(t_end)/∂x(t0) of the recorded run, shape (2n+1, 2n+1), and the field at t_end.

    Parameters
    ----------
    system : MechanicalSystem
    traj : Trajectory
        The run from (t0, q0, v0) to t_end (at least).
    t0 : float
    q0, v0 : ndarray, shape (n,)
    t_end : float
    time_scale : float
        The engine's time scale (``period / 2π`` or 1) for the contact modes.
    rtol, atol : float
        Tolerances of the variational integration.

    Returns
    -------
    M : ndarray, shape (2n+1, 2n+1)
    field : object with ``acceleration(t, q, v)``
        The vector field just after t_end (free or constrained).
    """
    n = q0.shape[0]
    impacts = [imp for imp in traj.impacts if imp.kind is not ImpactKind.GRAZING
               and t0 < imp.t <= t_end]
    cuts = {imp.t for imp in impacts}
    for c in traj.contacts:
        cuts.update(x for x in (_entry(traj, c), c.t_end) if t0 < x < t_end)
        cuts.update(x for iv in c.slip for x in (iv.t_start, iv.t_end) if t0 < x < t_end)
    M = np.eye(2 * n + 1)
    t, q, v = t0, np.asarray(q0, float), np.asarray(v0, float)
    prev = None
    for b in sorted(cuts):
        mode = _mode(system, traj, t, b, q, v, time_scale)
        field = _field(system, mode, time_scale)
        Phi, _ = flow_jacobian(field, t, q, v, b, rtol=rtol, atol=atol)
        M = Phi @ M
        here = [imp for imp in impacts if imp.t == b]
        q_right, v_right = traj(b)  # the right limit: after the instant's jumps
        q_b, v_b = (here[0].q, here[0].v_minus) if here else (q_right, v_right)
        after = _mode(system, traj, b, _next(cuts, b, t_end), q_right, v_right, time_scale)
        field_after = _field(system, after, time_scale)
        if here:
            M = _impact_jump(system, traj, here, field, field_after, after) @ M
        else:
            M = _switch_jump(system, mode, after, field, field_after, b, q_b, v_b,
                             time_scale) @ M
        t, q, v = b, np.asarray(q_right), np.asarray(v_right)
        prev = field_after
    if t_end > t:
        mode = _mode(system, traj, t, t_end, q, v, time_scale)
        field = _field(system, mode, time_scale)
        Phi, _ = flow_jacobian(field, t, q, v, t_end, rtol=rtol, atol=atol)
        M = Phi @ M
        prev = field
    return M, (system if prev is None else prev)


def _next(cuts, b, t_end):
    later = [x for x in cuts if x > b]
    return min(later) if later else t_end


def _impact_jump(system, traj, here, field_before, field_after, after):
    """Composite saltation of the impacts at one instant (grouped by constraint)."""
    m = 2 * here[0].q.shape[0] + 1
    S = np.eye(m)
    groups: dict[int, list] = {}
    for imp in here:
        groups.setdefault(imp.constraint, []).append(imp)
    entering = {ac.index for ac in after}
    items = list(groups.items())
    for k, (i, imps) in enumerate(items):
        first, last = imps[0], imps[-1]
        law = system.constraints[i].law
        plastic = any(imp.kind is ImpactKind.CAPTURE for imp in imps) or (
            i in entering and _is_zeno_entry(traj, i, first.t))
        v_plus = last.v_plus
        if plastic:
            law = _Plastic(law)
            if _is_zeno_entry(traj, i, first.t):
                v_plus = np.asarray(traj(first.t)[1])
        S = saltation_matrix(system, i, first.t, first.q, first.v_minus, v_plus, law=law,
                             field_minus=field_before if k == 0 else system,
                             field_plus=field_after if k == len(items) - 1 else system) @ S
    return S


def _is_zeno_entry(traj, i, t):
    return any(c.constraint == i and c.entered_by is ContactStart.ZENO and _entry(traj, c) == t
               for c in traj.contacts)


def _switch_jump(system, before, after, field_before, field_after, t, q, v, time_scale):
    """Identity, except slip → stick (the friction jumps there)."""
    m = 2 * q.shape[0] + 1
    states_after = {ac.index: ac.state for ac in after}
    for k, ac in enumerate(before):
        if ac.state is SlipState.SLIP and states_after.get(ac.index) is SlipState.STICK:
            dyn = ContactDynamics(system, before, time_scale)
            d = ac.direction

            def guard(ts, qs, vs, k=k, d=d, dyn=dyn):
                return float(d @ dyn.slip_velocity(ts, qs, vs, k))
            return guard_saltation(field_before, field_after, t, q, v, guard)
    return np.eye(m)
