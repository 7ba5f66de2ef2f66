"""The paper's law as a policy of ctrsim.env."""

from __future__ import annotations

import math

import numpy as np

from .parallel import CtrsimParallelEnv


def paper_policy(env: CtrsimParallelEnv) -> dict[str, np.ndarray]:
    """The paper's law's own command for every live agent of an env at its current step.

    From :meth:`ctrsim.Simulation.law_commands`: an episode driven by it flies as
    :func:`ctrsim.simulate` does (to 1e-9 m: the heading goes through an angle and
    back).

    Parameters
    ----------
    env : CtrsimParallelEnv
        An env that has been reset.

    Returns
    -------
    dict of str to numpy.ndarray
        Agent name -> an action of shape (1,): the heading its law flies (rad, point
        model), or the turn rate its heading controller commands as a fraction of
        ``omega_max`` (fixed-wing).

    Raises
    ------
    RuntimeError
        If the env has not been reset.

    Examples
    --------
    >>> from ctrsim.env import paper_policy, parallel_env
    >>> env = parallel_env("paper-fig1", t_max=20.0)
    >>> _ = env.reset(seed=0)
    >>> while env.agents:
    ...     _ = env.step(paper_policy(env))
    >>> round(env.sim.t, 6)  # truncated at t_max
    20.0
    """
    if env.sim is None:
        raise RuntimeError("paper_policy: reset() the env first")
    commands = env.sim.law_commands()
    if env.scenario.has("turn_rate_action"):
        rates = env.sim.law_turn_rates()
        return {a: np.array([rates[env._index(a)] / env.scenario.max_turn_rate])
                for a in env.agents}  # fmt: skip
    return {a: np.array([math.atan2(commands[env._index(a)][1], commands[env._index(a)][0])])
            for a in env.agents}  # fmt: skip
