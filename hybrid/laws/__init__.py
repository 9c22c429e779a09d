"""Impact laws: maps from the pre- to the post-impact relative velocity."""

from ._base import ImpactLaw as ImpactLaw
from .kelvin_voigt import KelvinVoigt as KelvinVoigt
from .kelvin_voigt import kelvin_voigt_restitution as kelvin_voigt_restitution
from .newton import Newton as Newton
from .rough import RoughImpact as RoughImpact
from .viscous import ViscousFriction as ViscousFriction
