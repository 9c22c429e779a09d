"""Impact laws: maps from the pre- to the post-impact relative velocity (one law per module).

A private subpackage: the public names are re-exported by :mod:`hybrid`.
"""

from ._base import ImpactLaw as ImpactLaw
from ._base import ImpactResult as ImpactResult
from .coulomb import CoulombImpact as CoulombImpact
from .coulomb import Restitution as Restitution
from .kelvin_voigt import ContactResult as ContactResult
from .kelvin_voigt import KelvinVoigt as KelvinVoigt
from .kelvin_voigt import kelvin_voigt_damping as kelvin_voigt_damping
from .kelvin_voigt import kelvin_voigt_restitution as kelvin_voigt_restitution
from .newton import Newton as Newton
from .newton import check_restitution as check_restitution
from .rough import RoughImpact as RoughImpact
from .viscous import ViscousFriction as ViscousFriction
