"""Impact with viscous tangential friction: the law of the paper's reference /6/, used in §4.

In the metric (a, b) = aᵀ A b of the mass matrix, split the pre-impact relative velocity as
v = v_n n + v_l with n = A⁻¹∇f / |A⁻¹∇f|, v_n = (v, n) < 0 and (v_l, n) = 0. The law is

    v₊ = −κ v_n n + (1 − λ) v_l,   i.e.   Δv_n = −(1 + κ) v_n,   Δv_l = −λ v_l,

Newton's restitution (1.2) along the normal and a tangential velocity loss proportional to the
tangential velocity ("viscous" impact friction). The rough law (2.8) linearized at normal
incidence has exactly this form, eqs. (4.1)–(4.2), with κ and λ fixed by the micro-relief and e;
here they are free parameters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .._metric import ContactFrame
from ._base import ImpactLaw
from .newton import check_interval, check_restitution

__all__ = ["ViscousFriction"]


@dataclass(frozen=True)
class ViscousFriction(ImpactLaw):
    r"""Newton restitution along the normal and viscous friction along the tangent plane.

    Implements, in the A-metric, for an approaching velocity (v_n = (v, n) < 0):

    .. math:: v_+ = -κ\, v_n\, n + (1 - λ)\, v_l,

    with v = v_n n + v_l, n = A⁻¹∇f / |A⁻¹∇f|, (v_l, n) = 0, so Δv_l = −λ v_l (eq. 4.1) and
    ḟ₊ = −κ ḟ₋ (eq. 1.2). A velocity that does not approach ((∇f, v) ≥ 0) is unchanged. The
    kinetic energy of the relative motion is multiplied by (κ² v_n² + (1 − λ)² |v_l|²) / |v|²,
    so it never increases for 0 ≤ κ ≤ 1, 0 ≤ λ ≤ 2. λ ≤ 1 is the classical viscous case (the
    tangential velocity is slowed, not reversed); 1 < λ ≤ 2 reverses it, as the rough law (4.1)
    can. The split is in the metric of A whether or not the constraint gives a ``tangent``
    (ignored: the tangential loss acts on the whole A-orthogonal complement of N, which for a
    rigid body includes its rotation).

    Parameters
    ----------
    kappa : float
        Normal coefficient of restitution κ, in [0, 1].
    lam : float
        Tangential loss λ, in [0, 2].
    """

    kappa: float = 1.0
    lam: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "kappa", check_restitution(self.kappa, "kappa"))
        object.__setattr__(self, "lam", check_interval(self.lam, "lam", 0.0, 2.0))

    @property
    def zeno_friction(self) -> float | None:
        """∞ for 0 < λ < 2 (the limit sticks), None for λ = 0 (frictionless).

        Each impact multiplies the tangential velocity by 1 − λ, so an accumulating sequence,
        with infinitely many impacts, ends with none at t∞: the contact sticks from the last
        impact t_k (its slip velocity is set to zero there, and over [t_k, t∞] no finite
        friction bound applies). With a constraint ``tangent`` (a rigid body's contact
        point) the stick holds the contact point; the law itself acts on the whole
        A-orthogonal complement of N, so a rotation about a sticking point is not removed.
        λ = 2 reverses the tangential velocity at every impact: no limit; treated as
        frictionless.
        """
        return math.inf if 0.0 < self.lam < 2.0 else None

    def _post_velocity(self, frame: ContactFrame, v: np.ndarray) -> np.ndarray:
        fdot = float(frame.grad @ v)
        if not fdot < 0.0:
            return v.copy()
        vn = fdot / frame.norm2 * frame.N  # normal part, along N
        return -self.kappa * vn + (1.0 - self.lam) * (v - vn)

    def _jacobian(self, frame: ContactFrame, v: np.ndarray) -> np.ndarray:
        n = v.shape[0]
        if not float(frame.grad @ v) < 0.0:
            return np.eye(n)
        Pn = np.outer(frame.N, frame.grad) / frame.norm2  # v ↦ normal part (A-orthogonal proj.)
        return -self.kappa * Pn + (1.0 - self.lam) * (np.eye(n) - Pn)
