"""hybrid: mechanical systems with impacts.

Data flows one way: a system (:class:`MechanicalSystem`, :class:`Constraint`) → the engine
(:func:`simulate`) → a trajectory (:class:`Trajectory`, :class:`Impact`) → return maps and
orbits (:class:`PoincareMap`, :func:`find_periodic_orbit`, :func:`continue_orbit`); many runs at
once: :func:`simulate_ensemble` (one system, many starts) and :func:`sweep` (a function over
parameter points, on processes or a dask cluster). Impact laws (:class:`Newton`,
:class:`RoughImpact`, :class:`CoulombImpact`, :class:`KelvinVoigt`, ...) and micro-reliefs
(:mod:`hybrid.relief`) are leaves that the engine calls.

One layout convention: private modules for singletons (``_engine``, ``_orbits``, ...), private
subpackages for families (``_laws``), and the public API re-exported explicitly here, grouped by
layer; the reliefs are the public subpackage :mod:`hybrid.relief`, with the same convention
inside.
"""
# ruff: noqa: I001  (grouped by layer, not alphabetically)

# --- what the world is ---
from ._metric import ContactFrame as ContactFrame
from ._friction import Coulomb as Coulomb
from ._system import Constraint as Constraint
from ._system import MechanicalSystem as MechanicalSystem

# --- impact laws and reliefs (leaves) ---
from . import relief as relief
from ._laws import ContactResult as ContactResult
from ._laws import CoulombImpact as CoulombImpact
from ._laws import ImpactLaw as ImpactLaw
from ._laws import ImpactResult as ImpactResult
from ._laws import KelvinVoigt as KelvinVoigt
from ._laws import Newton as Newton
from ._laws import Restitution as Restitution
from ._laws import RoughImpact as RoughImpact
from ._laws import ViscousFriction as ViscousFriction
from ._laws import kelvin_voigt_damping as kelvin_voigt_damping
from ._laws import kelvin_voigt_restitution as kelvin_voigt_restitution

# --- the engine and what it records ---
from ._engine import ContactHandling as ContactHandling
from ._engine import EngineOptions as EngineOptions
from ._engine import simulate as simulate
from ._ensemble import Ensemble as Ensemble
from ._ensemble import simulate_ensemble as simulate_ensemble
from ._sweep import sweep as sweep
from ._events import Direction as Direction
from ._events import Event as Event
from ._events import EventRecord as EventRecord
from ._events import ImpactEvent as ImpactEvent
from ._flow import ClosedFormFlow as ClosedFormFlow
from ._flow import Flow as Flow
from ._flow import NumericFlow as NumericFlow
from ._flow import ParabolicFlow as ParabolicFlow
from ._linear_flow import LinearFlow as LinearFlow
from ._trajectory import Contact as Contact
from ._trajectory import ContactEnd as ContactEnd
from ._trajectory import ContactStart as ContactStart
from ._trajectory import Impact as Impact
from ._trajectory import ImpactKind as ImpactKind
from ._trajectory import ImpactRegime as ImpactRegime
from ._trajectory import SlipInterval as SlipInterval
from ._trajectory import SlipState as SlipState
from ._trajectory import Status as Status
from ._trajectory import Trajectory as Trajectory

# --- return maps, orbits, continuation ---
from ._continuation import Bifurcation as Bifurcation
from ._continuation import BifurcationKind as BifurcationKind
from ._continuation import Branch as Branch
from ._continuation import continue_orbit as continue_orbit
from ._continuation import switch_period_doubling as switch_period_doubling
from ._orbits import PeriodicOrbit as PeriodicOrbit
from ._orbits import find_periodic_orbit as find_periodic_orbit
from ._poincare import JacobianMethod as JacobianMethod
from ._poincare import PoincareMap as PoincareMap
from ._sections import ImpactSection as ImpactSection
from ._sections import PoincareSection as PoincareSection
from ._sections import Section as Section
from ._sections import SectionChart as SectionChart
from ._sections import SectionPoint as SectionPoint
from ._sections import StroboscopicSection as StroboscopicSection

# --- errors of a computation that failed (bad input raises ValueError) ---
from ._errors import ContinuationError as ContinuationError
from ._errors import ConvergenceError as ConvergenceError
from ._errors import FlowModelError as FlowModelError
from ._errors import HybridError as HybridError
from ._errors import NoReturnError as NoReturnError
from ._errors import SimulationError as SimulationError
from ._errors import StartError as StartError
from ._errors import SweepError as SweepError

# --- argument checks, for users' own systems, laws and reliefs (a ValueError naming the
# argument; the package's own checks) ---
from ._laws import check_restitution as check_restitution
from ._validate import check_int as check_int
from ._validate import check_interval as check_interval
from ._validate import check_nonnegative as check_nonnegative
from ._validate import check_positive as check_positive
from ._validate import check_real as check_real
from ._validate import check_vector as check_vector

__version__ = "0.1.0"
