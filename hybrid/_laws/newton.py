"""Newton's restitution law for smooth bodies (paper eq. 2.8 with g ≡ 0, property 5°)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._metric import ContactFrame
from .._validate import check_interval
from ._base import ImpactLaw

__all__ = ["Newton", "check_interval", "check_restitution"]


def check_restitution(e, name: str = "e") -> float:
    """Return a coefficient of restitution as a float in [0, 1] or raise a ValueError."""
    return check_interval(e, name, 0.0, 1.0)


@dataclass(frozen=True)
class Newton(ImpactLaw):
    r"""Newton's impact law in the metric of A.

    Implements the smooth impact, eq. (2.8) with g ≡ 0 (paper property 5°; derived in
    docs/newton.md):

    .. math:: Δq̇ = -(1 + e)\, ḟ_- \, A^{-1}∇f / (∇f^T A^{-1} ∇f),

    so that ḟ₊ = −e ḟ₋ (eq. 1.2 with κ = e) and the A-tangential velocity is unchanged.
    Kinetic energy never increases for 0 ≤ e ≤ 1. The jump is along N = A⁻¹∇f whether or
    not the constraint gives a ``tangent`` (the contact geometry is ignored: a smooth
    impact has no tangential impulse in any metric).

    Parameters
    ----------
    e : float
        Coefficient of restitution, in [0, 1].
    """

    e: float = 1.0

    def __post_init__(self):
        object.__setattr__(self, "e", check_restitution(self.e))

    def _post_velocity(self, frame: ContactFrame, v: np.ndarray) -> np.ndarray:
        return v - (1.0 + self.e) * (frame.grad @ v) / frame.norm2 * frame.N

    def _jacobian(self, frame: ContactFrame, v: np.ndarray) -> np.ndarray:
        n = v.shape[0]
        return np.eye(n) - (1.0 + self.e) * np.outer(frame.N, frame.grad) / frame.norm2
