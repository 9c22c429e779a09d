"""Gap: a unilateral constraint f(t, q) ≥ 0 given by its sympy expression."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import sympy as sp

from .._friction import Coulomb
from .._laws import ImpactLaw, Newton

__all__ = ["Gap"]


@dataclass(frozen=True)
class Gap:
    """A unilateral constraint f(t, q) ≥ 0 of :func:`lagrangian_system`, by its expression.

    Everything the engine needs is derived exactly from `expr` (and `contact_point`): the
    gradient ∇f = ∂f/∂q; the surface velocity w with ∂f/∂t = −∇f·w; the contact mode's
    γ = f̈ − ∇f·q̈ = ∂²f/∂t² + 2 (∂²f/∂t∂q)·q̇ + q̇ᵀ(∂²f/∂q²)q̇; and, with a contact point, the
    tangent rows T (the Jacobian of the point's tangential displacement).

    Parameters
    ----------
    expr : sympy expression
        f in the coordinates q (the ``dynamicsymbols`` given to :func:`lagrangian_system`) and
        t; not in q̇. Admissible configurations have f ≥ 0. The engine's tolerances are
        scaled for an f that is a distance.
    law : ImpactLaw
        The impact law (default: elastic ``Newton(1.0)``).
    name : str
        Label in the impact record and in messages.
    friction : Coulomb, optional
        Friction in sustained contact; None: frictionless.
    contact_point : sequence of 2 or 3 sympy expressions, optional
        World position p(t, q) of the body point that touches the surface (planar: (x, y),
        spatial: (x, y, z)); `expr` must then depend on q only through p, f = φ(t, p). Gives
        the constraint its `tangent`, T = t̂ᵀ ∂p/∂q with t̂ spanning the world tangent plane
        (|t̂| = |∇φ|): shape (n,) planar, (2, n) spatial — what friction (and the Coulomb
        impact laws) act through. Default: no tangent (the engine's default for a point mass).
    velocity : sequence of n sympy expressions, optional
        The surface's generalized velocity w(t, q); it must satisfy ∂f/∂t = −∇f·w. Default:
        for a moving surface (∂f/∂t ≠ 0) the smallest w in the kinetic metric with
        ∇f·w = −∂f/∂t and, with a contact point, T w = 0 (the surface moves along its normal
        and does not slide at the contact point); None for a surface at rest.

    Raises
    ------
    ValueError
        If `expr` is not a sympy expression, `law` is not an ImpactLaw, `friction` is not a
        Coulomb, `name` not a str, or `contact_point` not 2 or 3 expressions.
    """

    expr: Any
    law: ImpactLaw = field(default_factory=lambda: Newton(1.0))
    name: str = ""
    friction: Coulomb | None = None
    contact_point: Sequence[Any] | None = field(default=None, kw_only=True)
    velocity: Sequence[Any] | None = field(default=None, kw_only=True)

    def __post_init__(self):
        object.__setattr__(self, "expr", _expression(self.expr, "expr"))
        if not isinstance(self.law, ImpactLaw):
            raise ValueError("`law` must be an ImpactLaw (e.g. hybrid.Newton(0.8)); "
                             f"got {type(self.law).__name__}.")
        if not isinstance(self.name, str):
            raise ValueError(f"`name` must be a str; got {type(self.name).__name__}.")
        if self.friction is not None and not isinstance(self.friction, Coulomb):
            raise ValueError("`friction` must be None or a hybrid.Coulomb; "
                             f"got {type(self.friction).__name__}.")
        if self.contact_point is not None:
            point = _expressions(self.contact_point, "contact_point")
            if len(point) not in (2, 3):
                raise ValueError("`contact_point` must have 2 (planar) or 3 (spatial) "
                                 f"components; got {len(point)}.")
            object.__setattr__(self, "contact_point", point)
        if self.velocity is not None:
            object.__setattr__(self, "velocity", _expressions(self.velocity, "velocity"))


def _expression(x, name: str) -> sp.Expr:
    try:
        e = sp.sympify(x, strict=True)
    except (sp.SympifyError, TypeError):
        raise ValueError(f"`{name}` must be a sympy expression; got {type(x).__name__} "
                         f"{x!r}.") from None
    if not isinstance(e, sp.Expr):
        raise ValueError(f"`{name}` must be a sympy expression; got {type(e).__name__}.")
    return e


def _expressions(xs, name: str) -> tuple:
    if isinstance(xs, (str, sp.Expr)) or not hasattr(xs, "__len__"):
        raise ValueError(f"`{name}` must be a sequence of sympy expressions; got {xs!r}.")
    return tuple(_expression(x, f"{name}[{i}]") for i, x in enumerate(xs))
