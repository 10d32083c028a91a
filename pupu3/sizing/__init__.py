"""Actuator sizing: per-candidate figures and checks, screening from the force profile, and the
selection that confirms the best candidates by co-simulation."""

from .figures import Candidate, Check, LegFigures, Sizing, Thresholds, size_from_cosimulation
from .screening import screen, screen_all
from .selection import DEFAULT_OBJECTIVE, OBJECTIVES, Confirmation, Selection, select

__all__ = [
    "DEFAULT_OBJECTIVE", "OBJECTIVES", "Candidate", "Check", "Confirmation", "LegFigures", "Selection", "Sizing",
    "Thresholds", "screen", "screen_all", "select", "size_from_cosimulation",
]
