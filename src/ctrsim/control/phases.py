"""The two phases of the scheme (Section III), as the trajectory schema records them."""

from ..results.trajectory import PHASE_FORMATION, PHASE_TRANSIT

__all__ = ["PHASE_FORMATION", "PHASE_TRANSIT"]
