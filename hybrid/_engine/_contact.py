"""The contact mode: constrained flow, contact forces, stick and slip.

A *mode* is the set of active constraints (in contact), each sticking or slipping when it has
Coulomb friction. In a mode the motion is the index-reduced DAE

    A q̈ = F + Σᵢ Cᵢ Λᵢ,        Jᵢ q̈ + γᵢ = 0   (i active),

where for a frictionless or slipping contact Jᵢ = ∇fᵢ (the gap's acceleration
f̈ᵢ = ∇fᵢ·q̈ + γᵢ is zero), Λᵢ = λᵢ the normal force, and Cᵢ = ∇fᵢ − μᵢ Tᵢᵀĉᵢ (the friction
−μλ opposes the slip direction ĉ); for a sticking contact Jᵢ = [∇fᵢ; Tᵢ] (the slip
acceleration is zero too), Cᵢ = Jᵢᵀ and Λᵢ = (λᵢ, λ_t,ᵢ). Eliminating q̈ gives the square
system (J A⁻¹ C) Λ = −(J A⁻¹ F + γ); for frictionless contacts J A⁻¹ C = W = G A⁻¹ Gᵀ, the
Delassus matrix.

Which constraints are active is decided at each transition by the acceleration-level
complementarity problem λ ≥ 0, f̈ = Wλ + b ≥ 0, λᵀf̈ = 0, a symmetric positive semidefinite
LCP: it is the optimality condition of min ½λᵀWλ + bᵀλ over λ ≥ 0, i.e. (W = RᵀR) the
non-negative least-squares problem min ‖Rλ + R⁻ᵀb‖ (:func:`scipy.optimize.nnls`). Friction
states are then chosen contact by contact and the whole mode is checked for consistency
(λ ≥ 0, sticking forces inside the cone, slip accelerating along the slip); no consistent mode
is an error, never a silent choice.

Default tangent (no ``Constraint.tangent``): the A-orthogonal complement of N = A⁻¹∇f, with
rows T = |N| Bᵀ Lᵀ (A = LLᵀ, B an orthonormal basis of (L⁻¹∇f)^⊥): for a point mass these are
the unit tangent directions, and the friction force is −μλ|N| A û, û the A-unit slip.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import nnls

from .._metric import complement_tangent
from .._system import directional_rate
from .._trajectory import SlipState

_EPS = float(np.finfo(float).eps)
#: relative singular value below which contacts count as redundant
_REDUNDANT = 1e-10

__all__ = ["ActiveContact", "ContactDynamics", "ModeError", "select_mode"]


class ModeError(ValueError):
    """No consistent contact mode (λ ≥ 0, Coulomb cone, slip direction) was found."""


@dataclass
class ActiveContact:
    """One active constraint of a mode.

    Attributes
    ----------
    index : int
        Index of the constraint.
    state : SlipState or None
        STICK or SLIP for a frictional contact, None for a frictionless one.
    direction : ndarray, shape (k,), or None
        Unit slip direction ĉ in tangent coordinates (SLIP): fixed during a planar slip
        phase (k = 1), the current slip direction when k ≥ 2 (this is the phase's start).
    mu : float or None
        Friction coefficient in place of the constraint's own (the limit of an accumulating
        impact sequence under a Coulomb impact law, :attr:`ImpactLaw.zeno_friction`); None:
        the constraint's ``friction.mu``.
    """

    index: int
    state: SlipState | None = None
    direction: np.ndarray | None = None
    mu: float | None = None

    def friction_mu(self, system) -> float:
        """μ of this contact: :attr:`mu`, else its constraint's ``friction.mu``."""
        if self.mu is not None:
            return self.mu
        return system.constraints[self.index].friction.mu


@dataclass
class _Geometry:
    grad: np.ndarray        # (n,)
    w: np.ndarray           # (n,)
    T: np.ndarray | None    # (k, n) tangent rows, for frictional contacts
    default_tangent: bool


class ContactDynamics:
    """The constrained flow of one mode (a smooth vector field while the mode lasts).

    Parameters
    ----------
    system : MechanicalSystem
    contacts : sequence of ActiveContact
    time_scale : float
        Scale of the difference steps of γ (``system.period / 2π`` or 1).
    """

    def __init__(self, system, contacts, time_scale: float):
        self.system = system
        self.contacts = list(contacts)
        self.time_scale = time_scale
        self.m = len(system.constraints)
        self.dim = system.dim
        self.period = system.period

    # ---------------------------------------------------------------- geometry
    def _geometry(self, t, q, L):
        out = []
        for ac in self.contacts:
            c = self.system.constraints[ac.index]
            grad = c.gradient_value(t, q)
            w = c.surface_velocity(t, q)
            T, default = None, False
            if ac.state is not None:
                T = c.tangent_value(t, q)
                if T is None:
                    default = True
                    T = complement_tangent(L, grad)
            out.append(_Geometry(grad, w, T, default))
        return out

    def slip_velocity(self, t, q, v, k: int) -> np.ndarray:
        """c_t = T (q̇ − w) of the k-th contact of the mode, shape (k,)."""
        L = self.system.cholesky(t, q)
        g = self._geometry(t, q, L)[k]
        return g.T @ (v - g.w)

    # ------------------------------------------------------------------ solve
    def solve(self, t, q, v):
        """Accelerations and contact forces of the mode at (t, q, v).

        Returns
        -------
        qdd : ndarray, shape (n,)
        lam : ndarray, shape (p,)
            Normal force of each contact of the mode.
        lam_t : list of ndarray or None
            Tangential (friction) reaction in tangent coordinates of each sticking contact
            (None for slipping and frictionless ones).
        """
        system = self.system
        L = system.cholesky(t, q)
        F = system.generalized_force(t, q, v)
        geo = self._geometry(t, q, L)
        rows, cols, bias, sizes = self._equations(t, q, v, geo)
        J = np.array(rows)
        C = np.array(cols).T
        AinvC = _ainv(system, L, C)
        AinvF = _ainv(system, L, F)
        M = J @ AinvC
        rhs = -(J @ AinvF + np.array(bias))
        sv = np.linalg.svd(M, compute_uv=False)
        if sv[-1] > _REDUNDANT * sv[0]:
            Lam = np.linalg.solve(M, rhs)
        else:  # redundant contacts: a force distribution that the cones admit
            Lam = self._distribute(np.linalg.lstsq(M, rhs, rcond=_REDUNDANT)[0], C, sizes)
        qdd = AinvF + AinvC @ Lam
        lam, lam_t = self._split_forces(Lam, sizes)
        return qdd, lam, lam_t

    def _equations(self, t, q, v, geo):
        """Rows of J, columns of C, the bias γ and the number of rows of each contact.

        A frictionless or slipping contact has the row ∇f (bias γ) and the column ∇f, or
        ∇f − μTᵀĉ when slipping; a sticking one the rows and columns [∇f; T] (biases γ and
        the tangent rate, :func:`_tangent_rate`).
        """
        rows, cols, bias, sizes = [], [], [], []
        for ac, g in zip(self.contacts, geo):
            c = self.system.constraints[ac.index]
            gam = c.gamma_value(t, q, v, self.time_scale)
            if ac.state is SlipState.STICK:
                rows.extend([g.grad, *g.T])
                cols.extend([g.grad, *g.T])
                bias.extend([gam, *_tangent_rate(c, g, t, q, v, self.time_scale)])
                sizes.append(1 + g.T.shape[0])
            else:
                rows.append(g.grad)
                col = g.grad
                if ac.state is SlipState.SLIP:
                    d = self._slip_direction(ac, g, v)
                    col = g.grad - ac.friction_mu(self.system) * (g.T.T @ d)
                cols.append(col)
                bias.append(gam)
                sizes.append(1)
        return rows, cols, bias, sizes

    def _distribute(self, Lam, C, sizes):
        """Redundant contacts: the forces Λ + z, z ∈ null(C), of least weighted norm.

        Forces z with C z = 0 do not change the motion, so the mode's forces are determined
        only up to them (a flat block on two sticking corners: equal and opposite friction
        forces). Of those, the one minimizing Σ λₙ²/S + Σ |λ_t,k|²/(μₖ λₙ,ₖ) is taken
        (λₙ,ₖ from the least-norm Λ, S = Σ λₙ): it splits the friction of sticking contacts
        in proportion to their capacity μₖλₙ,ₖ, so that every contact lies inside its cone
        whenever the total demand lies inside the total cone (the least-norm split, equal
        shares, puts a lightly loaded contact out of its cone and makes it slip falsely).
        """
        _, s, Vt = np.linalg.svd(C)
        rank = int(np.sum(s > _REDUNDANT * s[0])) if s.size else 0
        null = Vt[rank:].T
        if null.shape[1] == 0:
            return Lam
        normal = np.cumsum([0, *sizes[:-1]])
        total = max(float(np.sum(np.maximum(Lam[normal], 0.0))), np.finfo(float).tiny)
        weight = np.full(Lam.shape[0], 1.0 / total)
        for ac, pos, size in zip(self.contacts, normal, sizes):
            if ac.state is SlipState.STICK:
                mu = ac.friction_mu(self.system)
                weight[pos + 1: pos + size] = 1.0 / max(mu * Lam[pos], 1e-12 * total)
        D = np.sqrt(weight)
        z = np.linalg.lstsq(D[:, None] * null, -D * Lam, rcond=None)[0]
        return Lam + null @ z

    def _split_forces(self, Lam, sizes):
        """(λ, λ_t) of each contact from the solution Λ of the stacked system.

        λ_t is the reaction in tangent coordinates of a sticking contact; None of a slipping
        one (its friction −μλĉ is fixed by λ and enters through its force column) and of a
        frictionless one.
        """
        lam = np.empty(len(self.contacts))
        lam_t: list[np.ndarray | None] = []
        pos = 0
        for k, (ac, size) in enumerate(zip(self.contacts, sizes)):
            lam[k] = Lam[pos]
            if ac.state is SlipState.STICK:
                lam_t.append(Lam[pos + 1: pos + size].copy())
            else:  # frictionless, or slipping: −μλĉ acts through the force column
                lam_t.append(None)
            pos += size
        return lam, lam_t

    @staticmethod
    def _slip_direction(ac, g, v):
        if ac.direction.shape[0] == 1:
            return ac.direction
        ct = g.T @ (v - g.w)
        norm = np.sqrt(ct @ ct)
        return ct / norm if norm > 0 else ac.direction

    def vector_field(self, t, y):
        """ẏ = (v, q̈) of the mode, shape (2n,) (the Flow protocol's system interface)."""
        n = y.shape[0] // 2
        out = np.empty_like(y)
        out[:n] = y[n:]
        out[n:] = self.solve(t, y[:n], y[n:])[0]
        return out

    def acceleration(self, t, q, v):
        """q̈ of the mode, shape (n,)."""
        return self.solve(t, q, v)[0]

    # the system interface of the variational equations (hybrid._saltation)
    def cholesky(self, t, q):
        """Cholesky factor of A(t, q) (the system's)."""
        return self.system.cholesky(t, q)

    def mass_matrix(self, t, q):
        """A(t, q) (the system's)."""
        return self.system.mass_matrix(t, q)

    def generalized_force(self, t, q, v):
        """A q̈ of the mode: the force that gives the constrained acceleration, shape (n,)."""
        return self.system.mass_matrix(t, q) @ self.acceleration(t, q, v)

    # --------------------------------------------------------------- guards
    def guard_values(self, t, q, v):
        """Transition guards of the mode, each positive while the mode lasts.

        Returns
        -------
        values : ndarray, shape (g,)
        labels : list of (str, int)
            ("lift", k): λ of contact k; ("cone", k): μλ − |λ_t| of a sticking contact;
            ("slip", k): the slip velocity along the phase's slip direction.
        lam : ndarray, shape (p,)
        """
        _, lam, lam_t = self.solve(t, q, v)
        values, labels = [], []
        L = None
        for k, ac in enumerate(self.contacts):
            values.append(lam[k])
            labels.append(("lift", k))
            if ac.state is SlipState.STICK:
                mu = ac.friction_mu(self.system)
                values.append(mu * lam[k] - np.sqrt(lam_t[k] @ lam_t[k]))
                labels.append(("cone", k))
            elif ac.state is SlipState.SLIP:
                if L is None:
                    L = self.system.cholesky(t, q)
                    geo = self._geometry(t, q, L)
                g = geo[k]
                values.append(float(ac.direction @ (g.T @ (v - g.w))))
                labels.append(("slip", k))
        return np.array(values), labels, lam

    def forces(self, t, q, v) -> np.ndarray:
        """Normal forces of all m constraints, shape (m,) (0 for inactive ones)."""
        out = np.zeros(self.m)
        _, lam, _ = self.solve(t, q, v)
        for ac, value in zip(self.contacts, lam):
            out[ac.index] = value
        return out

    # ----------------------------------------------------------- projection
    def project(self, t, y) -> np.ndarray:
        """(q, v) projected onto fᵢ = 0 and Jᵢ(q̇ − wᵢ) = 0 of the mode (metric of A).

        Newton on the gaps (quadratically convergent) until they are at round-off level
        (16 ε |∇f| (1 + |q|)), at most 3 corrections; then the one (linear) correction of the
        velocities.
        """
        system = self.system
        n = y.shape[0] // 2
        q, v = y[:n].copy(), y[n:].copy()
        cons = [system.constraints[ac.index] for ac in self.contacts]
        for _ in range(3):
            G = np.array([c.gradient_value(t, q) for c in cons])
            f = np.array([c.gap_value(t, q) for c in cons])
            tol = 16 * _EPS * np.linalg.norm(G, axis=1) * (1.0 + np.linalg.norm(q))
            if np.all(np.abs(f) <= tol):
                break
            q = q - _metric_correction(system, system.cholesky(t, q), G, f)
        L = system.cholesky(t, q)
        rows, rel = [], []
        for ac, g in zip(self.contacts, self._geometry(t, q, L)):
            J = np.vstack([g.grad, g.T]) if ac.state is SlipState.STICK else g.grad[None, :]
            rows.append(J)
            rel.append(J @ (v - g.w))
        J = np.vstack(rows)
        v = v - _metric_correction(system, L, J, np.concatenate(rel))
        return np.concatenate((q, v))


def _ainv(system, L, X):
    """A⁻¹X from the Cholesky factor (the cached inverse for a constant mass matrix)."""
    Ainv = getattr(system, "_Ainv", None)
    if Ainv is not None:
        return Ainv @ X
    return np.linalg.solve(L.T, np.linalg.solve(L, X))


def _metric_correction(system, L, J, r):
    """δ = A⁻¹Jᵀ(J A⁻¹ Jᵀ)⁺ r: the A-smallest change with J δ = r."""
    X = _ainv(system, L, J.T)                    # A⁻¹ Jᵀ
    W = J @ X                                    # J A⁻¹ Jᵀ
    if W.shape == (1, 1) and W[0, 0] > 0.0:
        return X[:, 0] * (r[0] / W[0, 0])
    mult = np.linalg.lstsq(W, r, rcond=None)[0]
    return X @ mult


def _lcp_nnls(W, b):
    """λ ≥ 0 with Wλ + b ≥ 0, λᵀ(Wλ + b) = 0, W symmetric positive semidefinite (nnls).

    W = V diag(s) Vᵀ, R = diag(√s) Vᵀ over the positive eigenvalues: min ½λᵀWλ + bᵀλ equals
    min ½‖Rλ + diag(1/√s) Vᵀb‖² up to a constant when b lies in the range of W (redundant
    contacts: one of the equivalent force distributions, nnls's).
    """
    s, V = np.linalg.eigh(W)
    keep = s > 1e-12 * max(s.max(), 1e-300)
    R = np.sqrt(s[keep])[:, None] * V[:, keep].T
    target = -(V[:, keep].T @ b) / np.sqrt(s[keep])
    lam, _ = nnls(R, target)
    return lam


def select_mode(system, t, q, v, candidates, previous, time_scale, *, vtol, released=(),
                slipping=(), stopping=(), limit=None):
    """The consistent mode among the touching constraints `candidates` at (t, q, v).

    Parameters
    ----------
    system : MechanicalSystem
    t : float
    q, v : ndarray, shape (n,)
        State on the surfaces (f = 0, ḟ = 0 for the candidates).
    candidates : list of int
        Touching constraints (and the active ones of the mode that ends).
    previous : dict int -> ActiveContact
        The mode that ends (to keep slip directions).
    time_scale : float
    vtol : float
        Slip speed below which a frictional contact may stick.
    released : collection of int
        Constraints whose lift-off was located: they leave the mode.
    slipping : collection of int
        Sticking constraints whose friction reached the cone: they slip (against the
        friction they needed).
    stopping : collection of int
        Slipping constraints whose slip velocity was located at zero: they try to stick.
    limit : dict int -> float or None, optional
        Constraints whose contact is the limit of an accumulating impact sequence, with the
        friction coefficient of that limit (None: frictionless; ∞: it sticks, its slip
        velocity set to zero by the mode's projection) in place of the constraint's own
        friction (:attr:`ImpactLaw.zeno_friction`).

    Returns
    -------
    list of ActiveContact
        The new mode (possibly empty: free flight).

    Raises
    ------
    ModeError
        If no consistent mode is found (e.g. Painlevé's paradox of a frictional contact).
    """
    cands = [i for i in candidates if i not in released]
    if not cands:
        return []
    L = system.cholesky(t, q)
    F = system.generalized_force(t, q, v)
    G = np.array([system.constraints[i].gradient_value(t, q) for i in cands])
    X = np.linalg.solve(L, G.T)
    W = X.T @ X
    gam = np.array([system.constraints[i].gamma_value(t, q, v, time_scale) for i in cands])
    b = G @ np.linalg.solve(L.T, np.linalg.solve(L, F)) + gam
    lam = _lcp_nnls(W, b)
    scale = max(float(np.max(np.abs(b) / np.diag(W))), 1e-300)
    active = [i for i, x in zip(cands, lam) if x > 1e-10 * scale]
    mode = []
    limit = {} if limit is None else limit
    for i in active:
        c = system.constraints[i]
        mu = limit[i] if i in limit else (None if c.friction is None else c.friction.mu)
        if mu is None:
            mode.append(ActiveContact(i))
            continue
        override = mu if i in limit else None
        dyn = ContactDynamics(system, [ActiveContact(i, SlipState.STICK, mu=mu)], time_scale)
        ct = dyn.slip_velocity(t, q, v, 0)
        speed = float(np.sqrt(ct @ ct))
        if speed > vtol and i not in stopping and math.isfinite(mu):  # μ = ∞: it sticks
            mode.append(ActiveContact(i, SlipState.SLIP, ct / speed, mu=override))
        else:
            prev = previous.get(i)
            mode.append(ActiveContact(i, SlipState.STICK,
                                      None if prev is None else prev.direction, mu=override))
    return _make_consistent(system, t, q, v, mode, time_scale, scale, set(slipping))


def _make_consistent(system, t, q, v, mode, time_scale, scale, slipping=frozenset()):
    """Adjust the mode until λ ≥ 0 and the Coulomb conditions hold (a bounded iteration)."""
    tol = 1e-10 * scale
    for _ in range(4 * len(mode) + 4):
        if not mode:
            return mode
        dyn = ContactDynamics(system, mode, time_scale)
        qdd, lam, lam_t = dyn.solve(t, q, v)
        k = int(np.argmin(lam))
        if lam[k] < -tol:
            mode = mode[:k] + mode[k + 1:]
            continue
        changed = False
        for j, ac in enumerate(mode):
            if ac.state is not SlipState.STICK:
                continue
            mu = ac.friction_mu(system)
            ft = lam_t[j]
            norm = float(np.sqrt(ft @ ft))
            if norm > mu * lam[j] + tol or (ac.index in slipping and norm > 0.0):
                # the required friction leaves the cone: slip against it
                mode[j] = ActiveContact(ac.index, SlipState.SLIP, -ft / norm, mu=ac.mu)
                slipping = slipping - {ac.index}
                changed = True
                break
        if changed:
            dyn = ContactDynamics(system, mode, time_scale)
            qdd, lam, lam_t = dyn.solve(t, q, v)
            for j, ac in enumerate(mode):
                if ac.state is SlipState.SLIP:
                    ct_dot = _slip_acceleration(dyn, j, t, q, v, qdd)
                    if float(ac.direction @ ct_dot) < -tol:
                        raise ModeError(
                            f"no consistent contact mode on constraint {ac.index} at "
                            f"t={t:.17g}: sticking needs friction outside the Coulomb cone "
                            "and slipping decelerates against its own direction (Painlevé's "
                            "paradox); the rigid-contact model has no solution here.")
            continue
        return mode
    raise ModeError(f"no consistent contact mode found at t={t:.17g} among constraints "
                    f"{[ac.index for ac in mode]} (the mode iteration did not settle).")


def _slip_acceleration(dyn, k, t, q, v, qdd):
    """d/dt of the slip velocity T(q̇ − w) of contact k at q̈ = qdd."""
    c = dyn.system.constraints[dyn.contacts[k].index]
    L = dyn.system.cholesky(t, q)
    g = dyn._geometry(t, q, L)[k]
    return g.T @ qdd + _tangent_rate(c, g, t, q, v, dyn.time_scale)


def _tangent_rate(c, g, t, q, v, time_scale) -> np.ndarray:
    """The terms of the slip acceleration d/dt T(q̇ − w) without q̈, shape (k,).

    With a given `tangent`, the rate of T(q̇ − w) along (1, q̇) at q̇ held fixed
    (:func:`directional_rate`); with the default tangent, its rows T held fixed times the
    same rate of q̇ − w.
    """
    if g.default_tangent:
        rate = g.T @ directional_rate(c, t, q, v, time_scale,
                                      rows=lambda ts, qs: np.eye(q.shape[0]))
    else:
        rate = directional_rate(c, t, q, v, time_scale, rows=c.tangent_value)
    return np.atleast_1d(rate)
