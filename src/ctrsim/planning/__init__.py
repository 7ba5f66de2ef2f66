"""Phase-1 planning: A* on the agent's map (R4, R4b) and waypoint pruning (R5)."""

from .astar import astar
from .memo import KEPT, N_COPIES, N_KEYS, PlanMemo, memo_reuse
from .plan import HybridPlanner, Plan, Planner, plan_clear, planner_for
from .waypoints import waypoints

__all__ = [
    "KEPT",
    "N_COPIES",
    "N_KEYS",
    "HybridPlanner",
    "Plan",
    "PlanMemo",
    "Planner",
    "astar",
    "memo_reuse",
    "plan_clear",
    "planner_for",
    "waypoints",
]
