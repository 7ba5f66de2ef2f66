"""Control laws as pure functions: positions and parameters in, velocity out."""

from .formation import (
    follower_velocity,
    leader_velocity,
    saturation,
    slot_positions,
)
from .transit import transit_velocity

__all__ = [
    "follower_velocity",
    "leader_velocity",
    "saturation",
    "slot_positions",
    "transit_velocity",
]
