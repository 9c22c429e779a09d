"""hybrid: mechanical systems with impacts.

Systems (:class:`MechanicalSystem`, :class:`Constraint`) → the engine (:func:`simulate`) →
trajectories (:class:`Trajectory`, :class:`Impact`) → return maps and orbits.
Impact laws (:class:`Newton`, ...) and micro-reliefs (:mod:`hybrid.relief`) are leaves.
"""

from ._metric import ContactFrame as ContactFrame
from ._system import Constraint as Constraint
from ._system import MechanicalSystem as MechanicalSystem

# --- impact laws (leaves) ---
from .laws import ImpactLaw as ImpactLaw
from .laws import Newton as Newton

# --- engine ---

__version__ = "0.1.0"
