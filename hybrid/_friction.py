"""Friction in sustained contact: Coulomb's law.

While a constraint is active (in contact) its normal force is λ ≥ 0 and its friction force
Tᵀλ_t acts along the tangent rows T of the contact (:attr:`Constraint.tangent`, or the
A-orthogonal complement of N = A⁻¹∇f by default). Coulomb's law: sliding (slip velocity
c_t = T(q̇ − w) ≠ 0) gives λ_t = −μ λ c_t/|c_t|; sticking (c_t = 0) needs |λ_t| ≤ μ λ.
"""

from __future__ import annotations

from dataclasses import dataclass

from ._validate import check_nonnegative

__all__ = ["Coulomb"]


@dataclass(frozen=True)
class Coulomb:
    """Coulomb friction in sustained contact, |λ_t| ≤ μ λ_n (sliding: equality, opposing).

    Parameters
    ----------
    mu : float
        Friction coefficient μ ≥ 0 (the same for sliding and sticking).

    Notes
    -----
    The engine's contact mode applies it: sliding against −μλ ĉ_t, sticking when the slip
    velocity reaches zero and the required friction stays inside the cone, slipping again
    when it leaves the cone. Impacts on the constraint follow its impact law, not this.
    """

    mu: float

    def __post_init__(self):
        object.__setattr__(self, "mu", check_nonnegative(self.mu, "mu"))
