"""Control laws as pure functions: positions and parameters in, velocity out."""

from .altitude import altitude_velocity
from .formation import (
    follower_velocity,
    leader_velocity,
    saturation,
    slot_position,
    slot_positions,
)
from .transit import transit_velocity

__all__ = [
    "altitude_velocity",
    "follower_velocity",
    "leader_velocity",
    "saturation",
    "slot_position",
    "slot_positions",
    "transit_velocity",
]
