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
    """Run a scenario from its starts to ``t_max`` (SPEC R15) and return the Result.

    ``simulate(s)`` is ``Simulation(s).run()`` followed by ``.result()``. A failure
    inside the loop, or Ctrl-C, is recorded as an ``error`` event and the steps so far
    are kept: the Result then covers ``t_0 .. t_k``.

    Parameters
    ----------
    scenario : ctrsim.Scenario
        The scenario (validated again here).
    progress : callable, optional
        Called as ``progress(step, steps)`` every 100 steps.
    engine : {"compiled", "reference"}, optional
        ``"compiled"`` (the default) runs the compiled step; ``"reference"`` the
        plain-Python oracle of ``ctrsim.oracle.engine``, for tests and benchmarks. Both give
        the same trajectory bit for bit.

    Returns
    -------
    ctrsim.Result
        ``positions`` has shape ``(steps + 1, n, dim)``: axis 0 the recorded step
        (``t = k dt``, the first row the starts), axis 1 the agent, axis 2 x, y (and z),
        in m.

    Raises
    ------
    ctrsim.ScenarioError
        If the scenario is not valid.
    ValueError
        For an unknown engine.

    Examples
    --------
    >>> import ctrsim
    >>> from ctrsim.scenario import with_overrides
    >>> s = with_overrides(ctrsim.load_scenario("paper-fig1"), {"sim.t_max": 50.0})
    >>> result = ctrsim.simulate(s)
    >>> result.positions.shape  # (steps + 1, n, dim)
    (501, 3, 2)
    >>> float(result.t[-1]), result.completed  # s
    (50.0, True)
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
