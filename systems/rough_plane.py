"""A particle hitting a horizontal rough plane (paper §3): friction and restitution coefficients.

The mass matrix is the identity (A ∝ I), the constraint is the plane x_dim = 0 with gradient
e_dim, and the incoming velocity is v ∝ (tan β, −1) (dim = 2) or (tan β, 0, …, 0, −1). The
coefficient of friction (3.1) and the coefficient of restitution are outputs of the law:

    μ = |Δv_l| / |Δv_n|,   κ = −v_n₊ / v_n₋.
"""

from __future__ import annotations

import numpy as np

from hybrid import ImpactLaw, check_int
from hybrid.relief import check_tan_beta

__all__ = ["impact_coefficients"]


def impact_coefficients(law: ImpactLaw, tan_beta, dim: int = 2):
    """Coefficients of friction μ (3.1) and of restitution κ of `law` on a horizontal plane.

    Parameters
    ----------
    law : hybrid.ImpactLaw
        Any impact law (e.g. ``hybrid.RoughImpact(hybrid.relief.Sawtooth(1.0), e=0.5)``).
    tan_beta : float or array_like, shape (...)
        Tangent of the angle of attack β = arctan(|v_l| / |v_n|), finite.
    dim : int
        Number of degrees of freedom (2: v = (tan β, −1); 3: v = (tan β, 0, −1); larger: zeros
        in between).

    Returns
    -------
    mu, kappa : float or ndarray, shape (...)
        μ = |Δv_l| / |Δv_n| and κ = −v_n₊ / v_n₋; floats for a scalar `tan_beta`.
    """
    if not isinstance(law, ImpactLaw):
        raise ValueError(f"`law` must be an ImpactLaw; got {type(law).__name__}.")
    dim = check_int(dim, "dim", 2)
    t = check_tan_beta(tan_beta)
    A = np.eye(dim)
    grad = np.zeros(dim)
    grad[-1] = 1.0
    mu = np.empty(t.shape)
    kappa = np.empty(t.shape)
    for idx, ti in np.ndenumerate(t):
        v = np.zeros(dim)
        v[0], v[-1] = ti, -1.0
        dv = law(A, grad, v) - v
        mu[idx] = np.linalg.norm(dv[:-1]) / abs(dv[-1])
        kappa[idx] = v[-1] + dv[-1]
    if t.ndim == 0:
        return float(mu), float(kappa)
    return mu, kappa
