"""Impact laws: maps from the pre- to the post-impact relative velocity."""

from ._base import ImpactLaw as ImpactLaw
from .newton import Newton as Newton
