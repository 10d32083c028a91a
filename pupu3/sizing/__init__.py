"""Actuator sizing: per-candidate figures and checks, screening from the force profile, and the
selection that confirms the best candidates by co-simulation."""

from .figures import Candidate, Check, LegFigures, Sizing, Thresholds, size_from_cosimulation
from .screening import screen
from .selection import RANKING, Confirmation, Selection, select

__all__ = [
    "RANKING", "Candidate", "Check", "Confirmation", "LegFigures", "Selection", "Sizing", "Thresholds", "screen",
    "select", "size_from_cosimulation",
]
