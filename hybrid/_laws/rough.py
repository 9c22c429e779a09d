"""The constructive law of impact with friction: eq. (2.8) of the paper, in the metric of A.

    Δq̇ = −(1 + e) ∫_{G*} (N, v)² N dP / ∫_{G*} (N, v) dP,   G* = {(N, v) < 0},

with N = n° cos α + l sin α the unit normal of one facet of the micro-relief (l A-unit and
A-orthogonal to n° = A⁻¹∇f / |A⁻¹∇f|), P the true-area distribution of facets and v the
pre-impact relative velocity. It is the average over a uniform beam of trajectories of the
smooth Newton impact −(1 + e)(N, v) N on the facet each one reaches, e = e(k) of the
Kelvin–Voigt contact (2.3)–(2.5). Derivation: docs/rough-impact.md.

On a physical surface (the constraint gives ``tangent``, rows T): the relief lives on the
surface at the contact point. With G = [∇f; T], u = G v (the contact point's velocity),
W = G A⁻¹ Gᵀ and the facet normals ν = (cos α, sin α d) of the contact space (d a unit tangent
direction, azimuth φ in a spatial contact), each facet is the constraint of gradient
g = Gᵀν = cos α ∇f + sin α dᵀT, its micro-impact is Newton's in the metric of A, and the beam
meets it with the flux −ν·u of the contact point:

    Δq̇ = A⁻¹ Gᵀ P,   P = −(1 + e) ∫_{G*} (ν·u)² ν / (νᵀWν) dP / ∫_{G*} (ν·u) dP,

G* the facets reached by u (the paper's shading rule applied to u). Derivation:
docs/rough-impact.md, "The relief on a physical surface".

Misprints of the printed special cases ((2.8) rules; derived in docs/rough-impact.md): in
(2.10)–(2.12) the n° term has the wrong sign (the jump is along +n°, e.g. (2.11) is
Δq̇ = +(1 + e)|v_n| cos²α n°); the condition before (2.13) must read β ≥ π/2 − α, and (2.13) is
Δv = (1 + e)(|v_l| sin α + |v_n| cos α)(−sin α sgn v_l, cos α).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._metric import ContactFrame
from ..relief import Relief
from ._base import ImpactLaw
from .newton import check_restitution

__all__ = ["RoughImpact"]


@dataclass(frozen=True)
class RoughImpact(ImpactLaw):
    """Impact with friction on a rough surface: the average (2.8) of smooth micro-impacts.

    Works for any number of degrees of freedom n ≥ 2 and any mass matrix: all geometry is in
    the metric (a, b) = aᵀ A b (eq. 2.1), so the physical jump does not depend on the choice of
    generalized coordinates. Write v = v_n n° + v_l with v_n = (v, n°) < 0 and β = arctan(|v_l| /
    |v_n|). By properties 1°–2° of §3 the jump lies in the plane of n° and v and is homogeneous
    of degree one in v:

        Δv = (1 + e) |v| (a(β) n° + b(β) û),   û = v_l / |v_l|,

    with (a, b) from :meth:`hybrid.relief.Relief.mean_jump` (closed form or deterministic
    quadrature, no Monte Carlo). The coefficients of friction μ (3.1) and restitution κ are
    outputs that depend on β (:func:`systems.rough_plane.impact_coefficients`).

    A velocity that does not approach the surface ((∇f, v) ≥ 0) is returned unchanged.

    **Without tangent** (``frame.tangent is None``) the facets tilt towards the A-orthogonal
    complement of N, as above: the A-metric meaning of the paper (for a rigid body the tilt
    then includes its rotation, and the impulse may contain a couple).

    **With tangent** (``Constraint(..., tangent=T)``) the relief lives on the physical
    surface at the contact point: with G = [∇f; T], u = G v and W = G A⁻¹ Gᵀ, the facet of
    tilt α in the tangent direction d (a unit vector of the k-dimensional tangent plane) is the
    constraint of gradient g = cos α ∇f + sin α dᵀT, its micro-impact is Newton's in the
    metric of A (normal A⁻¹g), and facets are reached and weighted by the contact point's
    velocity u:

        Δv = A⁻¹ Gᵀ P,   P = −(1 + e) ∫_{G*} (ν·u)² ν/(νᵀWν) dP / ∫_{G*} (ν·u) dP,

    ν = (cos α, sin α d). The relief is evaluated in the contact space (``dim = k + 1``: 2 for a
    planar contact, 3 for a spatial one) with β = arctan(|u_t|/|u_n|); a ridged relief's
    ridges lie across u_t (across T's first row when u_t = 0). Every micro-impulse is Gᵀ(·):
    it acts at the contact point, so the angular momentum about it is conserved.

    *Normalization.* ∇f and T must be physical up to one common factor, the convention of
    ``Constraint.tangent`` ("scaled like `gradient`"): ∇f·v and T v are the normal and
    tangential velocities of the contact point times the same c > 0 (e.g. f a distance and T
    the Jacobian of the point's tangential displacement along orthonormal tangent
    directions). The factor cancels (P scales as 1/c, Gᵀ as c); a relative scale between ∇f
    and T, or non-orthonormal rows, would change the slopes (the law cannot see it: A holds
    the inertia, not the geometry). For a point mass (A = mI) whose T is the A-orthogonal
    complement of N scaled like ∇f, W = |N|² I and the law is exactly the one without
    tangent. Reliefs need a tilt quadrature (:meth:`hybrid.relief.Relief.reached_facets`).

    Parameters
    ----------
    relief : hybrid.relief.Relief
        The micro-relief (Sawtooth, ConstantSlope, SlopeDistribution, Profile, ...).
    e : float
        Restitution of one smooth micro-impact, in [0, 1] (e = exp(−kπ/√(1 − k²)), eq. 2.8).

    Notes
    -----
    :meth:`jacobian` is exact (up to the quadrature, ~1e-12) for reliefs without shading: the
    integrands of (2.8) vanish on the boundary (N, v) = 0 of G*, so only the integrands are
    differentiated. For :class:`~hybrid.relief.Profile` (shading moves the boundaries of the
    reached set) the in-plane derivative is a Richardson-extrapolated central difference in β
    (error ~1e-9). Across the regime boundary β = π/2 − α of a sawtooth the map is only
    Lipschitz, and there the Jacobian is the average of the one-sided derivatives.

    With a tangent the Jacobian is I + A⁻¹Gᵀ (∂P/∂u) G with ∂P/∂u exact (the same Leibniz
    argument, on the same facet quadrature) for reliefs without shading whose facets do not
    turn with u (isotropic reliefs, and ridged ones at a planar contact); for shading reliefs
    and ridged reliefs at a spatial contact ∂P/∂u is a Richardson-extrapolated central
    difference in the (k + 1)-dimensional contact space, step 1e-3 |u| (error ~1e-9). A
    spatial contact's azimuths use the trapezoid rule, doubled from 32 nodes until P changes by
    less than 1e-13 relative (at most 4096 nodes).
    """

    relief: Relief
    e: float = 1.0

    def __post_init__(self):
        if not isinstance(self.relief, Relief):
            raise ValueError("`relief` must be a hybrid.relief.Relief (e.g. "
                             f"hybrid.relief.Sawtooth(0.5)); got {type(self.relief).__name__}.")
        object.__setattr__(self, "e", check_restitution(self.e))

    def check_dimension(self, n) -> None:
        """Check that the system has n ≥ 2 degrees of freedom.

        The facets tilt towards a tangent direction, and a 1-DOF system has none.

        Parameters
        ----------
        n : int
            Number of degrees of freedom of the system.

        Raises
        ------
        ValueError
            If `n` is not an int, or n < 2.
        """
        super().check_dimension(n)
        if n < 2:
            raise ValueError(f"RoughImpact needs a system with n ≥ 2 degrees of freedom (its "
                             f"facets tilt towards the tangent plane, which a system with "
                             f"n = {n} does not have); use hybrid.Newton(e) instead.")

    # -- geometry in the plane Π(v) ------------------------------------------------------------

    @staticmethod
    def _plane(frame: ContactFrame, v: np.ndarray):
        """n°, v_n, v_l, |v_l|, û (an arbitrary A-unit tangent when v_l = 0)."""
        n0 = frame.n
        vn = float(frame.grad @ v) / math.sqrt(frame.norm2)
        vl = v - vn * n0
        s = math.sqrt(max(frame.dot(vl, vl), 0.0))
        r = math.hypot(vn, s)
        if s > 1e-300 and s > 1e-15 * r:
            u = vl / s
        else:
            s = 0.0
            vl = np.zeros_like(v)
            A = frame.A
            k = int(np.argmin(np.abs(A @ n0) / np.sqrt(np.diag(A))))
            u = np.zeros_like(v)
            u[k] = 1.0
            u = u - frame.dot(u, n0) * n0
            u = u / math.sqrt(frame.dot(u, u))
        return n0, vn, vl, s, r, u

    # -- the relief on the physical surface (the constraint gives `tangent`) -------------------

    def _surface(self, frame: ContactFrame, v: np.ndarray, jacobian: bool = False):
        """(2.8) on the physical surface: v⁺, and ∂v⁺/∂v⁻ when `jacobian`; None if receding.

        None when the contact point does not approach the surface (u_n = ∇f·v ≥ 0).

        With G = [∇f; T], u = G v, W = G A⁻¹ Gᵀ: v⁺ = v + A⁻¹Gᵀ P(u) (:meth:`_impulse`), and
        ∂v⁺/∂v⁻ = I + A⁻¹Gᵀ (∂P/∂u) G, with ∂P/∂u exact (Leibniz) or, when the reached set
        moves with the direction of u (shading, ridges turning with u_t), by Richardson-
        extrapolated central differences of P in the (k + 1)-dimensional contact space.
        """
        G = frame.contact_rows()
        u = G @ v
        if not u[0] < 0.0:
            return None
        AiGt = np.linalg.solve(frame.A, G.T)
        W = G @ AiGt
        W = 0.5 * (W + W.T)
        if not jacobian:
            return v + AiGt @ self._impulse(u, W)[0]
        k = G.shape[0] - 1
        if self.relief.shading or (self.relief.planar and k == 2):
            h = 1e-3 * float(np.linalg.norm(u))
            eye = np.eye(k + 1)

            def central(hh):
                return np.column_stack([(self._impulse(u + hh * eye[j], W)[0]
                                         - self._impulse(u - hh * eye[j], W)[0]) / (2.0 * hh)
                                        for j in range(k + 1)])

            P = self._impulse(u, W)[0]
            dP = (4.0 * central(0.5 * h) - central(h)) / 3.0
        else:
            P, dP = self._impulse(u, W, True)
        return v + AiGt @ P, np.eye(v.shape[0]) + AiGt @ dP @ G

    def _impulse(self, u: np.ndarray, W: np.ndarray, derivative: bool = False):
        """The contact impulse P(u) of (2.8) on the physical surface (and ∂P/∂u).

        Facets ν = n° cos α + sin α d (unit in the contact space, n° = e₀, d a unit tangent)
        from :meth:`hybrid.relief.Relief.reached_facets` in the frame (n°, û = u_t/|u_t|, ŵ):
        P = −(1 + e) S₁/S₀ with S₀ = ∫_{G*} ν·u dP and S₁ = ∫_{G*} (ν·u)² ν / (νᵀWν) dP.
        Both integrands vanish on ν·u = 0, so ∂S₀/∂u = ∫ ν dP and
        ∂S₁/∂u = ∫ 2 (ν·u) ν νᵀ / (νᵀWν) dP (exact for reliefs without shading whose facets
        do not turn with u). Isotropic spatial reliefs: the azimuth rule is doubled from 32
        nodes until P changes by less than 1e-13 relative (at most 4096).
        """
        k = u.shape[0] - 1
        ut = u[1:]
        st = float(np.linalg.norm(ut))
        r = math.hypot(float(u[0]), st)
        if st > 1e-300 and st > 1e-15 * r:
            uh = ut / st
        else:
            st = 0.0
            uh = np.zeros(k)
            uh[0] = 1.0  # normal incidence: a planar relief's ridges across T's first row
        c, s = -float(u[0]) / r, st / r
        E = np.zeros((3, k + 1))  # rows: n°, û, ŵ in contact coordinates
        E[0, 0] = 1.0
        E[1, 1:] = uh
        if k == 2:
            E[2, 1:] = (-uh[1], uh[0])
        spatial_azimuths = k == 2 and not self.relief.planar
        P: np.ndarray | None = None
        dP = None
        m = 32
        while True:
            F = self.relief.reached_facets(c, s, k + 1, m)
            perp = np.sqrt(np.maximum(F.perp2, 0.0))
            split = perp > 0.0
            wt = np.where(split, 0.5, 1.0) * F.weight
            nodes = np.concatenate([np.column_stack([F.normal, F.tangent, perp]),
                                    np.column_stack([F.normal, F.tangent, -perp])[split]])
            w = np.concatenate([wt, wt[split]])
            nu = nodes @ E  # (m, k + 1)
            proj = nu @ u
            wq = w * proj / np.einsum("ij,jk,ik->i", nu, W, nu)
            S0 = float(np.sum(w * proj))
            S1 = (wq * proj) @ nu
            P_new = -(1.0 + self.e) * S1 / S0
            converged = (P is not None
                         and np.linalg.norm(P_new - P) <= 1e-13 * np.linalg.norm(P_new))
            P = P_new
            if derivative:
                dS1 = 2.0 * (nu * wq[:, None]).T @ nu
                dP = -(1.0 + self.e) * (dS1 / S0 - np.outer(S1, w @ nu) / S0 ** 2)
            if not spatial_azimuths or converged or m >= 4096:
                return P, dP
            m *= 2

    def _post_velocity(self, frame: ContactFrame, v: np.ndarray) -> np.ndarray:
        if frame.tangent is not None:
            out = self._surface(frame, v)
            return v.copy() if out is None else out
        n0, vn, vl, s, r, _ = self._plane(frame, v)
        if not vn < 0.0:
            return v.copy()
        a, B = self.relief.plane_jump(-vn / r, s / r, v.shape[0])
        return v + (1.0 + self.e) * (r * a * n0 + B * vl)

    def _jacobian(self, frame: ContactFrame, v: np.ndarray) -> np.ndarray:
        n = v.shape[0]
        if frame.tangent is not None:
            out = self._surface(frame, v, jacobian=True)
            return np.eye(n) if out is None else out[1]
        n0, vn, vl, s, r, u = self._plane(frame, v)
        if not vn < 0.0:
            return np.eye(n)
        Jin, B = self.relief.plane_jacobian(-vn / r, s / r, n)
        A = frame.A
        An, Au = A @ n0, A @ u
        dW = (np.outer(n0, Jin[0, 0] * An + Jin[0, 1] * Au)
              + np.outer(u, Jin[1, 0] * An + Jin[1, 1] * Au))
        if n > 2:
            dW += B * (np.eye(n) - np.outer(n0, An) - np.outer(u, Au))
        return np.eye(n) + (1.0 + self.e) * dW
