"""simulate(): a scenario from its starts to t_max (SPEC R15), on the compiled step
(ctrsim.engine.Simulation) or, for tests and benchmarks, the reference engine."""

from __future__ import annotations

import contextlib
from collections.abc import Callable

from ..results.result import Result
from ..scenario import Scenario
from .simulation import Simulation

ENGINES = ("compiled", "reference")


def simulate(
    scenario: Scenario,
    progress: Callable[[int, int], None] | None = None,
    engine: str = "compiled",
) -> Result:
    """Run a scenario from its starts to t_max (SPEC R15) and return the Result.

    engine "compiled" (the default) runs the compiled step (ctrsim.engine.stepper);
    "reference" the plain-Python oracle of ctrsim.oracle.engine, for tests and benchmarks:
    both give the same trajectory bit for bit.

    progress, if given, is called as progress(step, steps) every 100 steps. A failure
    inside the loop, or Ctrl-C, is recorded as an `error` event and the steps so far are
    kept: the Result then covers t_0 .. t_k.
    """
    scenario.validate(warn=False)  # loading warned already
    if engine not in ENGINES:
        raise ValueError(f"engine = {engine!r} must be one of {', '.join(ENGINES)}")
    if engine == "reference":
        from ..oracle.engine import simulate_reference

        return simulate_reference(scenario, progress)
    sim = Simulation(scenario)
    with contextlib.suppress(Exception, KeyboardInterrupt):  # an error event: steps kept
        sim.run(progress=progress)
    return sim.result()
