"""ctrsim.env: a PettingZoo ParallelEnv over ctrsim.Simulation (the `rl` extra).

Each UAV is an agent ("uav_0", ...). An action replaces its law for one step: a desired
heading (rad, CCW from +x) for the point model, a turn-rate command in [-1, 1] omega_max
for a fixed-wing; the vehicle model then flies it (ctrsim.Simulation.step). An agent left
out of the actions follows its law. Observations are in the agent's own frame (x along
its heading, y to its left): the target, the agents it senses, its heading, phase and
rank, and a patch of its own map. Rewards are sums of documented terms (EnvOptions),
each also in the infos. The episode terminates when the formation has held for
hold_time, and is truncated at t_max.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, fields, replace
from typing import Any, ClassVar

import numpy as np

try:
    from gymnasium import spaces
    from pettingzoo import ParallelEnv
except ImportError as exc:  # the rl extra
    raise ImportError(f'ctrsim.env needs the rl extra: pip install "ctrsim[rl]" ({exc})') from None

from .engine.simulation import Simulation
from .results import metrics
from .results.formed import formed_at, held_rows, neighbour_pairs, radius_errors, side_errors
from .scenario import Scenario, load_scenario, with_overrides
from .scenario.reader import did_you_mean
from .scenario.world import obstacle_grid

__all__ = ["CtrsimParallelEnv", "EnvOptions", "paper_policy", "parallel_env"]


@dataclass(frozen=True)
class EnvOptions:
    """What an episode observes and is rewarded for: every field an option of
    :func:`parallel_env`.

    The reward of an agent in a step is the sum of the terms below, each also given
    apart in ``infos[agent]["terms"]``.

    Attributes
    ----------
    neighbours : int
        Sensed agents observed, nearest first (zero-padded, with a mask).
    patch : int
        Cells on a side of the observed square of the agent's own map (odd).
    hold_time : float or None
        How long (s) the formation must hold to end the episode; default the
        scenario's.
    t_max : float or None
        Truncation (s); default the scenario's ``sim.t_max``.
    progress_weight : float
        Per metre the agent came closer to ``p_g`` in phase 1.
    formation_weight : float
        Per metre its formation error (its radius error plus the mean error of its two
        sides) shrank in phase 2.
    obstacle_penalty : float
        Subtracted in a step it is in a true obstacle cell.
    proximity_penalty : float
        Subtracted in a step another agent is closer than ``l_a - eps_a``.
    formed_bonus : float
        To every agent in the step the formation has held for ``hold_time`` (the
        episode then terminates).
    render_mode : {None, "rgb_array"}
    """

    neighbours: int = 4  # sensed agents observed, nearest first (padded, masked)
    patch: int = 15  # cells on a side of the map patch observed (odd)
    hold_time: float | None = None  # s the formation must hold to end the episode
    t_max: float | None = None  # s: truncation (default the scenario's sim.t_max)
    progress_weight: float = 1.0  # per m closer to p_g, phase 1
    formation_weight: float = 1.0  # per m the formation error shrinks, phase 2
    obstacle_penalty: float = 10.0  # per step inside a true obstacle cell
    proximity_penalty: float = 10.0  # per step closer than l_a - eps_a to another agent
    formed_bonus: float = 100.0  # to each agent when the formation has held
    render_mode: str | None = None  # "rgb_array" or None

    def checked(self, s: Scenario) -> EnvOptions:
        """These options, each checked (a ValueError naming it, its value and the bound),
        with hold_time and t_max filled in from s."""
        bounds = {"neighbours": self.neighbours >= 1, "patch": self.patch >= 1 and self.patch % 2,
                  "progress_weight": self.progress_weight >= 0,
                  "formation_weight": self.formation_weight >= 0,
                  "obstacle_penalty": self.obstacle_penalty >= 0,
                  "proximity_penalty": self.proximity_penalty >= 0,
                  "formed_bonus": self.formed_bonus >= 0}  # fmt: skip
        for name, ok in bounds.items():
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int | float) or not ok:
                need = {"patch": "an odd integer >= 1", "neighbours": "an integer >= 1"}.get(
                    name, "a number >= 0"
                )
                raise ValueError(f"{name} = {value!r} must be {need}")
        for name in ("hold_time", "t_max"):
            value = getattr(self, name)
            if value is not None and not (isinstance(value, int | float) and value > 0):
                raise ValueError(f"{name} = {value!r} must be > 0 (s) or None")
        if self.render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode = {self.render_mode!r} must be 'rgb_array' or None")
        return replace(self, hold_time=self.hold_time or s.hold_time,
                       t_max=self.t_max or s.sim.t_max)  # fmt: skip


def parallel_env(scenario: Scenario | str, **options: Any) -> CtrsimParallelEnv:
    """A PettingZoo ``ParallelEnv`` of a scenario.

    Parameters
    ----------
    scenario : ctrsim.Scenario or str
        A scenario, a built-in name or a ``.toml`` path.
    **options
        Fields of :class:`EnvOptions` (``neighbours``, ``patch``, ``hold_time``,
        ``t_max`` in s, the reward weights, ``render_mode``).

    Returns
    -------
    CtrsimParallelEnv
        Agents ``"uav_0"``, ``"uav_1"``, ...; an action is a ``Box`` of shape (1,): a
        desired heading in ``[-pi, pi]`` rad (point model) or a turn-rate command in
        ``[-1, 1]`` times ``omega_max`` (fixed-wing). An observation is a ``Dict`` in the
        agent's own frame: ``target`` (m), ``neighbours`` (``(neighbours, 2)`` offsets in
        m) with ``neighbour_mask``, ``heading``, ``phase``, ``rank`` and ``map`` (a
        ``(patch, patch)`` square of its own map).

    Raises
    ------
    TypeError
        For an unknown option (with "did you mean ...?").
    ValueError
        For an option out of its bounds, when the env is reset.

    Examples
    --------
    >>> from ctrsim.env import paper_policy, parallel_env
    >>> env = parallel_env("paper-fig1", t_max=20.0)
    >>> observations, infos = env.reset(seed=0)
    >>> env.possible_agents
    ['uav_0', 'uav_1', 'uav_2']
    >>> sorted(observations["uav_0"])
    ['heading', 'map', 'neighbour_mask', 'neighbours', 'phase', 'rank', 'target', 'target_velocity']
    >>> observations["uav_0"]["map"].shape  # patch x patch cells of its own map
    (15, 15)
    >>> actions = {a: env.action_space(a).sample() for a in env.agents}  # random headings
    >>> observations, rewards, terminations, truncations, infos = env.step(actions)
    >>> sorted(infos["uav_0"]["terms"])  # the reward's terms
    ['formation', 'formed', 'obstacle', 'progress', 'proximity']
    """
    known = [f.name for f in fields(EnvOptions)]
    for name in options:
        if name not in known:
            raise TypeError(f"parallel_env: unknown option {name!r}{did_you_mean(name, known)} "
                            f"(options: {', '.join(known)})")  # fmt: skip
    s = load_scenario(scenario) if isinstance(scenario, str) else scenario
    return CtrsimParallelEnv(s, EnvOptions(**options))


class CtrsimParallelEnv(ParallelEnv):
    """The env of parallel_env (see the module's docstring)."""

    metadata: ClassVar[dict[str, Any]] = {"name": "ctrsim_v0", "render_modes": ["rgb_array"],
                                          "is_parallelizable": True}  # fmt: skip

    def __init__(self, scenario: Scenario, options: EnvOptions) -> None:
        self.options = options.checked(scenario)
        s = scenario
        if self.options.t_max != s.sim.t_max:
            s = with_overrides(s, {"sim.t_max": self.options.t_max})
        self.scenario = s
        self.render_mode = self.options.render_mode
        n = s.n_agents
        self.possible_agents = [f"uav_{i}" for i in range(n)]
        self.agents: list[str] = []
        self.sim: Simulation | None = None
        self._rng = np.random.default_rng(s.sim.seed)  # draws each episode's sim.seed
        self._bound = s.safe_distance
        self._grid = obstacle_grid(s)  # the true obstacle cells (nx, ny)

    @functools.cache  # noqa: B019 (one env, a few agents: the same object)
    def observation_space(self, agent: str) -> spaces.Dict:
        """The observation of agent (the same object on every call): target (2,) m, the
        target's velocity (2,) m/s (SPEC R26) and neighbours (k, 2) m in its frame,
        neighbour_mask (k,), heading (cos, sin),
        phase (0: phase 1, 1: phase 2), rank (0: none yet) and map (p, p) cells, 0 white,
        1 gray, 2 black (outside the area: black), rows along +x, columns along +y."""
        k, p, n = self.options.neighbours, self.options.patch, self.scenario.n_agents
        return spaces.Dict({
            "target": spaces.Box(-np.inf, np.inf, (2,), np.float64),
            "target_velocity": spaces.Box(-np.inf, np.inf, (2,), np.float64),
            "neighbours": spaces.Box(-np.inf, np.inf, (k, 2), np.float64),
            "neighbour_mask": spaces.MultiBinary(k),
            "heading": spaces.Box(-1.0, 1.0, (2,), np.float64),
            "phase": spaces.Discrete(2),
            "rank": spaces.Discrete(n + 1),
            "map": spaces.Box(0, 2, (p, p), np.uint8),
        })  # fmt: skip

    @functools.cache  # noqa: B019
    def action_space(self, agent: str) -> spaces.Box:
        """A desired heading in [-pi, pi] rad (point model) or a turn-rate command in
        [-1, 1] omega_max (fixed-wing), shape (1,), float64."""
        if self.scenario.has("turn_rate_action"):
            return spaces.Box(-1.0, 1.0, (1,), np.float64)
        return spaces.Box(-math.pi, math.pi, (1,), np.float64)

    def reset(self, seed: int | None = None, options: dict | None = None
              ) -> tuple[dict[str, dict], dict[str, dict]]:  # fmt: skip
        """A new episode from the starts. Its sim.seed (the gusts' and the sensing
        noise's) is drawn from the env's generator, which seed reseeds: the episodes
        after a seeded reset differ from each other and repeat with the same seed
        (Gymnasium's convention; before any seed the generator starts from the
        scenario's sim.seed). Returns (observations, infos)."""
        if seed is not None:
            self._rng = np.random.default_rng(int(seed))
        self.sim = Simulation(self.scenario, seed=int(self._rng.integers(2**63)))
        self.agents = self.possible_agents[:]
        self._held = 0
        self._distance = self._distances(self.sim.state)
        self._error = np.full(self.scenario.n_agents, np.nan)  # phase 2's, a step ago
        state = self._state(self.sim.state)
        observations = {a: self._observe(i, state) for i, a in enumerate(self.agents)}
        return observations, {a: {"t": 0.0} for a in self.agents}

    def step(self, actions: dict[str, Any]) -> tuple[dict, dict, dict, dict, dict]:
        """One step with actions for some agents (the others follow their law).
        Returns observations, rewards, terminations, truncations, infos."""
        if self.sim is None or not self.agents:
            raise RuntimeError("the episode has ended (or not begun): call reset()")
        commands, rates = {}, {}
        for agent, action in actions.items():
            i = self._index(agent)
            value = float(np.asarray(action, np.float64).reshape(-1)[0])
            if self.scenario.has("turn_rate_action"):
                rates[i] = value * self.scenario.max_turn_rate
            else:
                commands[i] = value
        state = self.sim.step(commands, rates)
        formed = formed_at(self.scenario, state.positions, state.phases, state.ranks,
                           state.step)  # fmt: skip
        self._held = self._held + 1 if formed else 0
        held = self._held >= held_rows(self.scenario, self.options.hold_time)
        rewards, infos = self._rewards(state, held)
        over = self.sim.done
        agents = self.agents
        view = self._state(state) if not (held or over) else state
        observations = {a: self._observe(i, view) for i, a in enumerate(agents)}
        terminations = dict.fromkeys(agents, held)
        truncations = dict.fromkeys(agents, over and not held)
        if held or over:
            self.agents = []
        return observations, rewards, terminations, truncations, infos

    def _state(self, state):
        """The state to observe, state as it is; under imperfect sensing the next step is
        first run up to its laws (Simulation.law_commands), so that each agent's view of
        this moment is drawn (it then flies in step()), and the state taken again."""
        assert self.sim is not None
        if not self.scenario.noisy or self.sim.done:
            return state
        self.sim.law_commands()
        return self.sim.state

    def _index(self, agent: str) -> int:
        """The index of agent, or a ValueError naming it."""
        try:
            return self.possible_agents.index(agent)
        except ValueError:
            raise ValueError(f"actions: {agent!r} is not an agent of this env "
                             f"({', '.join(self.possible_agents)})") from None  # fmt: skip

    def _distances(self, state) -> np.ndarray:
        """Each agent's horizontal distance to p_g (n,), m, in state (a SimState)."""
        return np.hypot(*(state.positions[:, :2] - state.target).T)

    def _rewards(self, state, held: bool) -> tuple[dict[str, float], dict[str, dict]]:
        """Each agent's reward of the step just taken and its terms (EnvOptions); held:
        the formation has held for hold_time."""
        s, o, p = self.scenario, self.options, state.positions
        distance = self._distances(state)
        progress = np.where(state.phases == 1, self._distance - distance, 0.0)
        self._distance = distance
        target = state.target
        error = radius_errors(p, target, s.formation.radius)
        sides = side_errors(p, target, s.side)
        # each side's error belongs to both its agents: an agent's share is their mean
        pairs = neighbour_pairs(p, target)
        share = np.zeros(s.n_agents)
        np.add.at(share, pairs.ravel(), np.repeat(sides, 2) / 2.0)
        now = np.where(state.phases == 2, error + share, np.nan)
        shrank = np.nan_to_num(self._error - now)  # 0 in phase 1 and on entering phase 2
        self._error = now
        gaps = np.linalg.norm(p[:, None] - p[None], axis=-1) + np.diag(np.full(len(p), np.inf))
        near = gaps.min(axis=1) < self._bound
        inside = metrics.in_obstacle(s, self._grid, p)
        rewards, infos = {}, {}
        for i, agent in enumerate(self.agents):
            terms = {"progress": o.progress_weight * float(progress[i]),
                     "formation": o.formation_weight * float(shrank[i]),
                     "obstacle": -o.obstacle_penalty * float(inside[i]),
                     "proximity": -o.proximity_penalty * float(near[i]),
                     "formed": o.formed_bonus * held}  # fmt: skip
            rewards[agent] = float(sum(terms.values()))
            infos[agent] = {"t": state.t, "terms": terms}
        return rewards, infos

    def _observe(self, i: int, state) -> dict[str, Any]:
        """Agent i's observation (observation_space) in state (a SimState)."""
        assert self.sim is not None
        s = self.scenario
        p = state.positions if state.views is None else state.views[i]  # what i believes
        psi = state.headings[i]
        if psi != psi:  # no heading yet: the direction it sets off in, to the target
            psi = math.atan2(*(state.target - p[i, :2])[::-1])
        c, sn = math.cos(psi), math.sin(psi)
        frame = np.array([[c, sn], [-sn, c]])  # world -> the agent's frame
        offsets = p[:, :2] - p[i, :2]
        true = state.positions  # who is sensed is physics (R1): the true distance
        seen = np.flatnonzero(np.linalg.norm(true - true[i], axis=1) <= s.agents.detection_radius)
        seen = seen[seen != i]
        seen = seen[np.argsort(np.linalg.norm(offsets[seen], axis=1), kind="stable")]
        seen = seen[: self.options.neighbours]
        neighbours = np.zeros((self.options.neighbours, 2))
        neighbours[: len(seen)] = offsets[seen] @ frame.T
        mask = np.zeros(self.options.neighbours, np.int8)
        mask[: len(seen)] = 1
        return {
            "target": frame @ (state.target - p[i, :2]),
            "target_velocity": frame @ state.target_velocity,
            "neighbours": neighbours,
            "neighbour_mask": mask,
            "heading": np.array([c, sn]),
            "phase": int(state.phases[i]) - 1,
            "rank": int(state.ranks[i]),
            "map": self.sim.map_patch(i, self.options.patch),
        }

    def render(self) -> np.ndarray | None:
        """The current frame as an (h, w, 3) uint8 array (render_mode "rgb_array"), drawn
        as the animation draws it; None without a render mode."""
        if self.render_mode is None or self.sim is None:
            return None
        from .viz.animate import render_frames

        result = self.sim.result()
        return next(render_frames(result, np.array([result.t[-1]]), dpi=80))

    def close(self) -> None:
        """End the episode; nothing else is held (no window, no process, no file)."""
        self.sim = None
        self.agents = []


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
