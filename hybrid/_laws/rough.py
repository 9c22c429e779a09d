"""The constructive law of impact with friction: eq. (2.8) of the paper, in the metric of A.

    Δq̇ = −(1 + e) ∫_{G*} (N, v)² N dP / ∫_{G*} (N, v) dP,   G* = {(N, v) < 0},

with N = n° cos α + l sin α the unit normal of one facet of the micro-relief (l A-unit and
A-orthogonal to n° = A⁻¹∇f / |A⁻¹∇f|), P the true-area distribution of facets and v the
pre-impact relative velocity. It is the average over a uniform beam of trajectories of the
smooth Newton impact −(1 + e)(N, v) N on the facet each one reaches, e = e(k) of the
Kelvin–Voigt contact (2.3)–(2.5). Derivation: docs/rough-impact.md.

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

    The facets tilt towards the A-orthogonal complement of N whether or not the constraint
    gives a ``tangent``: the contact geometry is ignored (for a rigid body the tilt then
    includes its rotation, and the impulse may contain a couple; the micro-relief on the
    physical surface is a later extension).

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

    def _post_velocity(self, frame: ContactFrame, v: np.ndarray) -> np.ndarray:
        n0, vn, vl, s, r, _ = self._plane(frame, v)
        if not vn < 0.0:
            return v.copy()
        a, B = self.relief.plane_jump(-vn / r, s / r, v.shape[0])
        return v + (1.0 + self.e) * (r * a * n0 + B * vl)

    def _jacobian(self, frame: ContactFrame, v: np.ndarray) -> np.ndarray:
        n = v.shape[0]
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
