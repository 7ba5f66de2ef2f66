"""ctrsim: decentralized multi-UAV close target reconnaissance (Shames, Fidan, Anderson).

The engine's names (`simulate`, `Simulation`, `SimState`) are loaded on first use, so
that what needs no simulation (`ctrsim --help`, reading a scenario or a run folder) does
not load numba.
"""

from importlib import import_module
from typing import Any

from .errors import CtrsimError, RunFolderError, RunMemoryError, ScenarioError, ScenarioWarning
from .results.result import Event, Result
from .scenario import Scenario, builtin_names, load_scenario, loads_scenario

_ENGINE = {"simulate": ".engine.simulate", "Simulation": ".engine.simulation",
           "SimState": ".engine.snapshot"}  # fmt: skip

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


def __getattr__(name: str) -> Any:
    """The engine's public names, imported when first asked for (PEP 562)."""
    if name in _ENGINE:
        value = getattr(import_module(_ENGINE[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'ctrsim' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_ENGINE))
