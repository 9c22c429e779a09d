"""hybrid: mechanical systems with impacts.

Systems (:class:`MechanicalSystem`, :class:`Constraint`) → the engine (:func:`simulate`) →
trajectories (:class:`Trajectory`, :class:`Impact`) → return maps and orbits.
Impact laws (:class:`Newton`, ...) and micro-reliefs (:mod:`hybrid.relief`) are leaves.
"""

from ._metric import ContactFrame as ContactFrame
from ._system import Constraint as Constraint
from ._system import MechanicalSystem as MechanicalSystem

# --- impact laws (leaves) ---
from . import relief as relief
from .laws import ImpactLaw as ImpactLaw
from .laws import KelvinVoigt as KelvinVoigt
from .laws import Newton as Newton
from .laws import RoughImpact as RoughImpact
from .laws import kelvin_voigt_restitution as kelvin_voigt_restitution

# --- engine ---
from ._engine import EngineOptions as EngineOptions
from ._engine import simulate as simulate
from ._events import Direction as Direction
from ._events import Event as Event
from ._events import EventRecord as EventRecord
from ._events import ImpactEvent as ImpactEvent
from ._flow import Flow as Flow
from ._flow import NumericFlow as NumericFlow
from ._flow import ParabolicFlow as ParabolicFlow
from ._trajectory import Impact as Impact
from ._trajectory import ImpactKind as ImpactKind
from ._trajectory import SimulationError as SimulationError
from ._trajectory import Status as Status
from ._trajectory import Trajectory as Trajectory


__version__ = "0.1.0"
