"""ctrsim: decentralized multi-UAV close target reconnaissance (Shames, Fidan, Anderson)."""

from .errors import CtrsimError, RunFolderError, RunMemoryError, ScenarioError, ScenarioWarning
from .result import Event, Result
from .scenario import Scenario, builtin_names, load_scenario, loads_scenario
from .sim import simulate
from .simulation import SimState, Simulation

__all__ = [
    "CtrsimError",
    "Event",
    "Result",
    "RunFolderError",
    "RunMemoryError",
    "Scenario",
    "ScenarioError",
    "ScenarioWarning",
    "SimState",
    "Simulation",
    "builtin_names",
    "load_scenario",
    "loads_scenario",
    "simulate",
]
__version__ = "0.1.0"
