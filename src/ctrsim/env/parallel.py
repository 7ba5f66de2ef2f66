"""The ParallelEnv of ctrsim.env: its spaces, reset and step, observations and rewards."""

from __future__ import annotations

import functools
import math
from dataclasses import fields
from typing import Any, ClassVar

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from ..engine.simulation import Simulation
from ..results import metrics
from ..results.formed import formed_at, held_rows, neighbour_pairs, radius_errors, side_errors
from ..scenario import Scenario, load_scenario, with_overrides
from ..scenario.reader import did_you_mean
from ..scenario.world import obstacle_grid
from .options import EnvOptions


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
        m) with ``neighbour_mask``, ``leader`` (m: where it believes the leader is) with
        ``leader_known``, ``heading``, ``phase``, ``rank`` and ``map`` (a ``(patch,
        patch)`` square of its own map).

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
    >>> sorted(observations["uav_0"])  # doctest: +NORMALIZE_WHITESPACE
    ['heading', 'leader', 'leader_known', 'map', 'neighbour_mask', 'neighbours', 'phase',
     'rank', 'target', 'target_velocity']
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
        neighbour_mask (k,), leader (2,) m in its frame: where it believes the leader (rank
        1) is, with leader_known (0: it leads, none has a rank yet, or, with a [comms]
        table, it has heard of none; leader then zeros), heading (cos, sin),
        phase (0: phase 1, 1: phase 2), rank (0: none yet) and map (p, p) cells, 0 white,
        1 gray, 2 black (outside the area: black), rows along +x, columns along +y."""
        k, p, n = self.options.neighbours, self.options.patch, self.scenario.n_agents
        return spaces.Dict({
            "target": spaces.Box(-np.inf, np.inf, (2,), np.float64),
            "target_velocity": spaces.Box(-np.inf, np.inf, (2,), np.float64),
            "neighbours": spaces.Box(-np.inf, np.inf, (k, 2), np.float64),
            "neighbour_mask": spaces.MultiBinary(k),
            "leader": spaces.Box(-np.inf, np.inf, (2,), np.float64),
            "leader_known": spaces.Discrete(2),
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
        """The state to observe, state as it is; under imperfect sensing or with a [comms]
        table (SPEC R22, R29) the next step is first run up to its laws
        (Simulation.law_commands), so that each agent's view of this moment is drawn (it
        then flies in step()), and the state taken again."""
        assert self.sim is not None
        if not (self.scenario.noisy or self.scenario.has("hears")) or self.sim.done:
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
        ranks = state.ranks if state.rank_views is None else state.rank_views[i]  # R29
        leads = [j for j in np.flatnonzero(ranks == 1) if j != i and np.isfinite(p[j, 0])]
        known = bool(leads) and ranks[i] != 1  # the lowest index of those believed rank 1
        leader = frame @ (p[leads[0], :2] - p[i, :2]) if known else np.zeros(2)
        return {
            "target": frame @ (state.target - p[i, :2]),
            "target_velocity": frame @ state.target_velocity,
            "neighbours": neighbours,
            "neighbour_mask": mask,
            "leader": leader,
            "leader_known": int(known),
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
        from ..viz.animate import render_frames

        result = self.sim.result()
        return next(render_frames(result, np.array([result.t[-1]]), dpi=80))

    def close(self) -> None:
        """End the episode; nothing else is held (no window, no process, no file)."""
        self.sim = None
        self.agents = []
