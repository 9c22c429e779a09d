"""hybrid: mechanical systems with impacts.

Data flows one way: a system (:class:`MechanicalSystem`, :class:`Constraint`) → the engine
(:func:`simulate`) → a trajectory (:class:`Trajectory`, :class:`Impact`) → return maps and
orbits (:class:`PoincareMap`, :func:`find_periodic_orbit`, :func:`continue_orbit`). Impact laws
(:class:`Newton`, :class:`RoughImpact`, :class:`KelvinVoigt`, ...) and micro-reliefs
(:mod:`hybrid.relief`) are leaves that the engine calls.
"""
# ruff: noqa: I001  (grouped by layer, not alphabetically)

# --- what the world is ---
from ._metric import ContactFrame as ContactFrame
from ._system import Constraint as Constraint
from ._system import MechanicalSystem as MechanicalSystem

# --- impact laws and reliefs (leaves) ---
from . import relief as relief
from .laws import ImpactLaw as ImpactLaw
from .laws import KelvinVoigt as KelvinVoigt
from .laws import Newton as Newton
from .laws import RoughImpact as RoughImpact
from .laws import ViscousFriction as ViscousFriction
from .laws import kelvin_voigt_restitution as kelvin_voigt_restitution

# --- the engine and what it records ---
from ._engine import EngineOptions as EngineOptions
from ._engine import simulate as simulate
from ._events import Direction as Direction
from ._events import Event as Event
from ._events import EventRecord as EventRecord
from ._events import ImpactEvent as ImpactEvent
from ._flow import Flow as Flow
from ._flow import NumericFlow as NumericFlow
from ._flow import ParabolicFlow as ParabolicFlow
from ._trajectory import Contact as Contact
from ._trajectory import ContactEnd as ContactEnd
from ._trajectory import ContactStart as ContactStart
from ._trajectory import Impact as Impact
from ._trajectory import ImpactKind as ImpactKind
from ._trajectory import SimulationError as SimulationError
from ._trajectory import SlipInterval as SlipInterval
from ._trajectory import SlipState as SlipState
from ._trajectory import Status as Status
from ._trajectory import Trajectory as Trajectory

# --- return maps, orbits, continuation ---
from ._continuation import Bifurcation as Bifurcation
from ._continuation import BifurcationKind as BifurcationKind
from ._continuation import ContinuationError as ContinuationError
from ._continuation import Branch as Branch
from ._continuation import continue_orbit as continue_orbit
from ._continuation import switch_period_doubling as switch_period_doubling
from ._orbits import ConvergenceError as ConvergenceError
from ._orbits import PeriodicOrbit as PeriodicOrbit
from ._orbits import find_periodic_orbit as find_periodic_orbit
from ._poincare import JacobianMethod as JacobianMethod
from ._poincare import NoReturnError as NoReturnError
from ._poincare import PoincareMap as PoincareMap
from ._sections import ImpactSection as ImpactSection
from ._sections import PoincareSection as PoincareSection
from ._sections import Section as Section
from ._sections import SectionChart as SectionChart
from ._sections import SectionPoint as SectionPoint
from ._sections import StroboscopicSection as StroboscopicSection

__version__ = "0.1.0"
