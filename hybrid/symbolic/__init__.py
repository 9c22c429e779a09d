"""hybrid.symbolic: a system defined by its Lagrangian, derived exactly with sympy.

:func:`lagrangian_system` takes L(t, q, q̇) (``sympy.physics.mechanics.dynamicsymbols`` for q),
generalized forces Q and :class:`Gap` constraints f(t, q) ≥ 0, derives A(q) = ∂²L/∂q̇², F (with
its gyroscopic terms), every constraint's gradient, surface velocity, γ and contact tangent,
and the exact Jacobian of the vector field, and compiles them into flat numeric code. The result
is an ordinary :class:`hybrid.MechanicalSystem`.

Needs sympy, the optional extra ``symbolic`` (``pip install "hybrid[symbolic]"``); ``import
hybrid`` does not import it.
"""

try:
    import sympy as _sympy  # noqa: F401
except ImportError as err:  # pragma: no cover - exercised in a subprocess by the tests
    raise ImportError(
        "hybrid.symbolic needs sympy, the optional extra `symbolic`: "
        "pip install \"hybrid[symbolic]\" (or pip install sympy).") from err

from ._gap import Gap as Gap
from ._lagrangian import lagrangian_system as lagrangian_system

__all__ = ["Gap", "lagrangian_system"]
