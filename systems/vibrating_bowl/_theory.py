"""The closed forms of paper §4.

(λ, κ) of (4.1)–(4.2), the bound B of (4.3), and the linear return maps of the axial orbit
used as their independent check (derived in docs/vibrating-bowl.md).
"""

from __future__ import annotations

import math

import numpy as np

from hybrid import (
    ImpactLaw,
    check_int,
    check_interval,
    check_nonnegative,
    check_positive,
    check_real,
    check_restitution,
)
from hybrid.relief import Relief
from systems.bouncing_ball import period_m_stability_interval

__all__ = [
    "centered_gamma",
    "check_dim",
    "check_m",
    "impact_parameters",
    "law_parameters",
    "stability_bound",
    "transverse_matrix",
    "vertical_band",
    "vertical_matrix",
]


def check_dim(dim) -> int:
    """`dim` as 2 (q = (x, z)) or 3 (q = (x, y, z)), else a ValueError."""
    if isinstance(dim, bool) or not isinstance(dim, (int, np.integer)) or dim not in (2, 3):
        raise ValueError(f"`dim` must be 2 (q = (x, z)) or 3 (q = (x, y, z)); got {dim!r}.")
    return int(dim)


def check_m(m) -> int:
    """`m`, impacts every m periods of the surface, as an int >= 1 (else a ValueError)."""
    return check_int(m, "m", 1)


def impact_parameters(relief: Relief, e: float, dim: int = 3) -> tuple[float, float]:
    """λ of (4.1) and κ of (4.2) for the rough law (2.8) with micro-relief `relief`.

    λ = 2(1 + e) ∫(a, l)² sin²α cos α dP / ∫cos α dP,   1 + κ = (1 + e) ∫cos³α dP / ∫cos α dP,

    from the true-area tilt moments of the relief (:meth:`hybrid.relief.Relief.moments`); a is
    any unit tangent ((a, l)² averages to 1/(dim − 1) for an isotropic relief and is 1 for a
    ridged one, whose ridges are perpendicular to v_l).

    Parameters
    ----------
    relief : hybrid.relief.Relief
    e : float
        Restitution of a smooth micro-impact, in [0, 1].
    dim : int
        2 or 3 degrees of freedom.

    Returns
    -------
    lam, kappa : float
    """
    if not isinstance(relief, Relief):
        raise ValueError(f"`relief` must be a hybrid.relief.Relief; got {type(relief).__name__}.")
    e = check_restitution(e, "e")
    mo = relief.moments(check_dim(dim))
    lam = 2.0 * (1.0 + e) * mo.sin2cos_l / mo.cos
    kappa = (1.0 + e) * mo.cos3 / mo.cos - 1.0
    return float(lam), float(kappa)


def law_parameters(law: ImpactLaw, dim: int = 3) -> tuple[float, float]:
    """(λ, κ) of any impact law from its linearization at normal incidence on a plane.

    With A = I, ∇f = e_z and v = −e_z: κ = v_z₊ and λ = 1 − ∂v_l₊/∂v_l from ``law.jacobian``.

    Parameters
    ----------
    law : ImpactLaw
    dim : int

    Returns
    -------
    lam, kappa : float

    Raises
    ------
    ValueError
        When the linearization is not of the form (4.1)–(4.2): the tangential block is not
        (1 − λ) I or couples to the normal velocity, or the post-impact velocity at normal
        incidence has a tangential part.
    """
    if not isinstance(law, ImpactLaw):
        raise ValueError(f"`law` must be an ImpactLaw; got {type(law).__name__}.")
    dim = check_dim(dim)
    A, grad, v = np.eye(dim), np.zeros(dim), np.zeros(dim)
    grad[-1], v[-1] = 1.0, -1.0
    vp = law(A, grad, v)
    J = law.jacobian(A, grad, v)
    lam = 1.0 - float(np.mean(np.diag(J)[:-1]))
    off = J.copy()
    off[np.arange(dim - 1), np.arange(dim - 1)] -= 1.0 - lam
    off[-1, -1] = 0.0
    if np.max(np.abs(off)) > 1e-8 or np.max(np.abs(vp[:-1])) > 1e-12:
        raise ValueError(f"`law` {law!r} is not isotropic at normal incidence (its linearization "
                         "is not v_l₊ = (1 − λ) v_l, v_n₊ = −κ v_n).")
    return lam, float(vp[-1])


def stability_bound(lam: float, kappa: float, m: int) -> float:
    """B of (4.3): the axial period-m orbit is transversally stable iff 0 < 1/ρ < B.

    B = (2 − λ)(1 + κ) / (2 π² m² (1 + κ − λ)), 1/ρ in units of ω²/g (ρ in units of g/ω²).
    B ≤ 0 (no stable convex surface) when 1 + κ < λ ≤ 2; B = ±inf at λ = 1 + κ.

    Parameters
    ----------
    lam : float
        Tangential loss λ of (4.1), in [0, 2].
    kappa : float
        Restitution κ of (4.2), in (0, 1].
    m : int
        Impacts every m periods of the surface.

    Returns
    -------
    float
    """
    lam = check_interval(lam, "lam", 0.0, 2.0)
    kappa = check_interval(kappa, "kappa", 0.0, 1.0)
    m = check_m(m)
    if not 0.0 < kappa <= 1.0:
        raise ValueError(f"`kappa` must lie in (0, 1]; got {kappa!r}.")
    den = 1.0 + kappa - lam
    num = (2.0 - lam) * (1.0 + kappa)
    if den == 0.0:
        return math.copysign(math.inf, num) if num else math.nan
    return num / (2.0 * math.pi**2 * m * m * den)


def transverse_matrix(lam, kappa, m, inv_rho, *, g=1.0, omega=1.0) -> np.ndarray:
    """The linear transverse return map of the axial period-m orbit, (x, v_x)₊ ↦ (x, v_x)₊.

    Free flight for T = 2πm/ω: x ← x + T v_x. At the impact the local normal is tilted by −x/ρ,
    n ≈ (−x/ρ, 1), l ≈ (1, x/ρ), and the relative approach velocity is u_z = −2U/(1 + κ),
    U = πmg/ω; the tangential part v_x + (x/ρ) u_z is multiplied by 1 − λ, the normal part
    u_z by −κ, so v_x₊ = (1 − λ) v_x − (1 + κ − λ) (2U/(1 + κ)) x/ρ. Hence

        M = [[1, T], [−c, 1 − λ − cT]],   c = 2U(1 + κ − λ) / ((1 + κ) ρ),

    det M = 1 − λ, tr M = 2 − λ − cT; the flip tr M = −(1 + det M) is 1/ρ = B of (4.3).

    Parameters
    ----------
    lam : float
        Tangential loss λ of (4.1), in [0, 2].
    kappa : float
        Restitution κ of (4.2), in [0, 1].
    m : int
        Impacts every m periods of the surface, ≥ 1.
    inv_rho : float
        Apex curvature 1/ρ, in 1/length (in units of ω²/g with the defaults g = ω = 1).
    g : float
        Gravity.
    omega : float
        Angular frequency ω of the surface.

    Returns
    -------
    ndarray, shape (2, 2)
        M acting on (x, v_x) just after an impact.

    Raises
    ------
    ValueError
        If `m` is not an int ≥ 1, `lam` not in [0, 2], `kappa` not in [0, 1], `inv_rho` not a
        finite number, or `g` or `omega` not positive.
    """
    m = check_m(m)
    lam = check_interval(lam, "lam", 0.0, 2.0)
    kappa = check_interval(kappa, "kappa", 0.0, 1.0)
    inv_rho = check_real(inv_rho, "inv_rho")
    g, omega = check_positive(g, "g"), check_positive(omega, "omega")
    T = 2.0 * math.pi * m / omega
    U = math.pi * m * g / omega
    c = 2.0 * U * (1.0 + kappa - lam) / (1.0 + kappa) * inv_rho
    return np.array([[1.0, T], [-c, 1.0 - lam - c * T]])


def vertical_matrix(kappa, gamma, m, *, g=1.0, omega=1.0) -> np.ndarray:
    """The linear vertical return map of the axial period-m orbit, (t, v_z)₊ ↦ (t, v_z)₊.

    The bouncing ball on the table s = a sin ωt with restitution κ (derivation in the tests):
    J = [[1, (1 + κ)/g], [(1 + κ) s̈*, κ² + (1 + κ)² s̈*/g]], s̈* = −Γ g sin φ*, so det J = κ²
    and tr J = 1 + κ² − (1 + κ)² Γ sin φ*.

    Parameters
    ----------
    kappa : float
        Restitution κ of (4.2), in [0, 1].
    gamma : float
        Γ = a ω² / g; must exceed Γ_m.
    m : int
        Impacts every m periods of the surface, ≥ 1.
    g : float
        Gravity.
    omega : float
        Angular frequency ω of the surface (J does not depend on it).

    Returns
    -------
    ndarray, shape (2, 2)
        J acting on (t, v_z) just after an impact.

    Raises
    ------
    ValueError
        If `kappa` is not in [0, 1], `m` is not an int ≥ 1, `g` or `omega` is not positive,
        or Γ ≤ Γ_m (no orbit).
    """
    m = check_m(m)
    kappa = check_interval(kappa, "kappa", 0.0, 1.0)
    gamma = check_nonnegative(gamma, "gamma")
    g, omega = check_positive(g, "g"), check_positive(omega, "omega")
    gm = period_m_stability_interval(kappa, m)[0]
    if not gamma > gm:
        raise ValueError(f"`gamma` must exceed Γ_m = {gm:.6g}; got {gamma!r}.")
    sdd = -g * math.sqrt(gamma * gamma - gm * gm)
    return np.array([[1.0, (1.0 + kappa) / g],
                     [(1.0 + kappa) * sdd, kappa**2 + (1.0 + kappa) ** 2 * sdd / g]])


def vertical_band(kappa: float, m: int) -> tuple[float, float]:
    """(Γ_m, Γ_pd): the band of Γ where the vertical period-m orbit is stable.

    The orbit exists for Γ > Γ_m and is stable up to Γ_pd (the bouncing ball with restitution
    κ: ``bouncing_ball.period_m_stability_interval``).

    Parameters
    ----------
    kappa : float
        Restitution κ of (4.2), in [0, 1].
    m : int
        Impacts every m periods of the surface, ≥ 1.

    Returns
    -------
    gamma_m, gamma_pd : float
        Existence and period-doubling thresholds of Γ = a ω² / g.

    Raises
    ------
    ValueError
        If `kappa` is not in [0, 1] or `m` is not an int ≥ 1.
    """
    kappa = check_interval(kappa, "kappa", 0.0, 1.0)
    return period_m_stability_interval(kappa, check_m(m))


def centered_gamma(kappa: float, m: int) -> float:
    """The Γ in the middle of the stable band, where tr J_vertical = 0 (multipliers ±iκ).

    There Γ sin φ* = (1 + κ²)/(1 + κ)², i.e. Γ = √(Γ_m² + ((1 + κ²)/(1 + κ)²)²).

    Parameters
    ----------
    kappa : float
        Restitution κ of (4.2), in [0, 1].
    m : int
        Impacts every m periods of the surface, ≥ 1.

    Returns
    -------
    float
        Γ, in (Γ_m, Γ_pd).

    Raises
    ------
    ValueError
        If `kappa` is not in [0, 1] or `m` is not an int ≥ 1.
    """
    kappa = check_restitution(kappa, "kappa")
    gm = period_m_stability_interval(kappa, check_m(m))[0]
    return math.hypot(gm, (1.0 + kappa**2) / (1.0 + kappa) ** 2)
