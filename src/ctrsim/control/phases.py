"""The two phases of the scheme (Section III)."""

PHASE_TRANSIT = 1  # phase 1: motion towards the target (Section III-A)
PHASE_FORMATION = 2  # phase 2: reconnaissance near the target (Section III-B)
