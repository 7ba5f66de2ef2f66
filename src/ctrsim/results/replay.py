"""The agents' own maps at chosen steps, recomputed by running the scenario again.

A run folder stores no maps. The same scenario and seed give the same run bit for bit
on the same platform (SPEC R15 and the seeding of R18), so the maps of any step are
the compiled step's own, recomputed at the cost of running the steps once more (0.1 s
for paper-fig1's 8,000 steps). The positions the replay reaches are checked, at every
step it yields, against the recorded ones: a folder written by another version of
ctrsim, or edited, is refused rather than shown with maps it never had. A flight's
folder (ctrsim fly, SPEC R24) is replayed from its reported positions, placed step by
step as the bridge placed them.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence

import numpy as np

from ..engine.deadlock import MAX_GROWTH
from ..engine.run import Run
from ..errors import CtrsimError
from .result import Result

__all__ = ["ReplayError", "agent_maps", "map_changes", "recorded_steps"]


class ReplayError(CtrsimError, ValueError):
    """A run folder whose run cannot be replayed as it was recorded."""


def recorded_steps(result: Result) -> np.ndarray:
    """The step index k of each recorded row (t_k = k dt), shape (T,), int64."""
    return np.rint(result.t / result.scenario.sim.dt).astype(np.int64)


def _replay(result: Result, rows: Sequence[int]) -> Iterator[tuple[int, int, Run]]:
    """Run result's scenario again (a Simulation: gusts drawn as the run drew them);
    yield (row, step k, the Run) once step k of each row is done, after checking the
    positions it reached (ReplayError if they differ, or if replaying raises)."""
    from ..engine.simulation import Simulation

    steps = recorded_steps(result)
    s = result.scenario
    flight = bool(result.events_of("flight"))  # ctrsim fly: positions reported, not flown
    sim = Simulation(s)
    run = sim._run
    held = run.state.trajectory.positions.shape[0]
    last = -1
    for r in rows:
        if not last < r < len(steps):
            raise ValueError(f"row {r} must be in ({last}, {len(steps)}): increasing rows")
        last = r
        k = int(steps[r])
        try:  # step k senses at p_k, plans and moves: its map is the row's map
            if flight:  # every step from the position its vehicle reported
                while not sim.done and sim.steps_done <= min(k, len(steps) - 1):
                    sim.place(result.positions[sim.steps_done])
                    sim.step()
            elif not sim.done:
                sim.run(until=min(k + 1, s.steps) * s.sim.dt)
        except (Exception, KeyboardInterrupt) as exc:
            raise ReplayError(f"{s.name}: replaying the run raised {exc!r} before t = "
                              f"{result.t[r]:g} s, so its agents' maps cannot be "
                              "shown") from None  # fmt: skip
        replayed = run.state.trajectory.positions[k % held]
        if (sim.state.step < min(k + 1, s.steps) and not flight) or not np.array_equal(
            replayed, result.positions[r]
        ):
            raise ReplayError(
                f"{s.name}: replaying the run does not reach its recorded positions at t = "
                f"{result.t[r]:g} s (step {k}), so its agents' maps cannot be shown; the "
                "run folder was written by another version of ctrsim or changed since"
            )
        yield r, k, run


def agent_maps(result: Result, rows: Sequence[int]) -> Iterator[tuple[int, np.ndarray]]:
    """For each recorded row r of rows (increasing), yield (r, colour): every agent's map
    as the compiled step held it when it left the row's position, shape (n, nx, ny),
    uint8 WHITE/GRAY/BLACK (ctrsim.geometry; R1-R3, memory as configured).

    colour is the replay's live array: copy what you keep before asking for the next
    row. A phase-2 agent no longer senses (SPEC R15), so its map stays as it entered;
    the last row (t_max) moves no agent and senses nothing, so its maps are the step
    before's. Raises ReplayError when the replayed positions differ from the recorded ones.
    """
    for r, _, run in _replay(result, rows):
        yield r, run.state.maps.colour


def _boxes(run: Run, k_from: int, k: int, s) -> np.ndarray | None:
    """Per agent, the cells [a0, a1) x [b0, b1) its map can have changed in by steps
    k_from + 1 .. k (shape (n, 4)): within sensing reach plus the gray margin of where
    it was in steps k_from .. k, and the largest R8 growth of the agents it marks (an
    agent forgets and un-marks only what it sensed the step before, SPEC R1-R3); None
    (diff the whole maps) when the ring no longer holds those steps, or when noisy views
    may mark the others anywhere (R22 position_noise)."""
    positions = run.state.trajectory.positions
    held = positions.shape[0]
    if k - k_from + 1 > held:
        return None
    path = positions[np.arange(k_from, k + 1) % held, :, :2]  # (steps, n, 2)
    if s.sensing.position_noise > 0:  # the others are marked where the views put them
        return None
    pad = s.sensing_reach + (s.margin_cells + MAX_GROWTH + 1) * s.world.resolution
    x0, y0 = s.world.origin
    nx, ny = s.world.shape
    low = np.floor((path.min(axis=0) - pad - (x0, y0)) / s.world.resolution)
    high = np.floor((path.max(axis=0) + pad - (x0, y0)) / s.world.resolution) + 1
    return np.stack([np.clip(low[:, 0], 0, nx), np.clip(high[:, 0], 0, nx),
                     np.clip(low[:, 1], 0, ny), np.clip(high[:, 1], 0, ny)],
                    axis=1).astype(np.int64)  # fmt: skip


def map_changes(result: Result, rows: Sequence[int]) -> Iterator[tuple[int, list[np.ndarray]]]:
    """For each recorded row r of rows (increasing), yield (r, codes): for each agent
    the cells whose colour differs from its map at the row before in rows (from an
    empty map for the first), as int64 codes cell * 16 + old * 4 + new, cell = i * ny + j
    (a grid cell (i, j); colours as ctrsim.geometry), in increasing cell order.

    The codes undo as well as redo, so a viewer steps its copy of a map either way.
    Raises ReplayError as agent_maps does.
    """
    s = result.scenario
    n, (nx, ny) = s.n_agents, s.world.shape
    before = np.zeros((n, nx, ny), np.uint8)
    k_from = 0
    for r, k, run in _replay(result, rows):
        colour = run.state.maps.colour
        boxes = _boxes(run, k_from, k, s)
        codes = []
        for i in range(n):
            a0, a1, b0, b1 = boxes[i] if boxes is not None else (0, nx, 0, ny)
            old, new = before[i, a0:a1, b0:b1], colour[i, a0:a1, b0:b1]
            a, b = np.nonzero(old != new)
            cell = (a + a0) * ny + b + b0
            codes.append(cell * 16 + old[a, b].astype(np.int64) * 4 + new[a, b])
            old[a, b] = new[a, b]
        k_from = k
        yield r, codes
