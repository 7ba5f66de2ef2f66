"""Hybrid A* (SPEC R25) against OMPL's asymptotically optimal planners on a Dubins car.

Run on demand: python benchmarks/bench_ompl.py [--maps 20] [--time 2.0]
Needs OMPL's Python bindings: pip install ompl (the ``bench-ompl`` extra).

Measured, on each of ``--maps`` seeded random maps (200 x 200 cells of 1 m, about 20 % of
the area covered by axis-aligned rectangular obstacles, BLACK, each inflated by a 3-cell
GRAY margin), from a start pose (x, y, heading) in a white cell to the goal ball B(p_g, D),
p_g in a white cell at least 100 m from the start, R_plan = 5 m, D = 5 m:

* ctrsim: the length of ``HybridWorkspace.search``'s path (forward-only arcs of curvature
  -k_max, 0, +k_max) and its plan time, the median of ``--repeats`` calls after one warm-up
  call that compiles (or loads) the numba kernels. Draws where ctrsim finds no path are
  redrawn, so every map is reachable.
* OMPL: each planner in ``--planners`` given ``--time`` s with the path length objective
  in ``DubinsStateSpace(turningRadius=R_plan, isSymmetric=False)`` (forward only), bounded
  by the map, a state valid when its point lies in a WHITE cell, motions checked every
  quarter cell (the resolution is a fraction of the space's maximum extent), and the goal
  region: all states within D of p_g (a ``GoalSampleableRegion`` subclass, threshold D, that
  samples from a fixed, seeded set of white states in the ball, most on its boundary).
  Each exact solution is checked again here (sampled every quarter cell, white, ending in
  the ball) and shortened by one ``PathSimplifier.simplify`` pass, as ``SimpleSetup``
  does; the best OMPL length of a map is the shortest simplified length over planners.

The validity checker is a Python callable, so OMPL's time is spent mostly in Python calls:
its budget buys far fewer checks than its C++ checker would. Each planner runs in a forked
process ("crash" or "hang" in the table when it dies or overruns by 30 s). PRM* is not
run: it grows its roadmap in a second thread, which then waits forever for the GIL to call
the checker.
AORRTC is not run by default (``--planners AORRTC`` runs it): on this forward-only space it
can loop in its neighbour search past its time budget, and never return.
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import statistics
import sys
import time
from collections.abc import Callable, Sequence

import numpy as np

from ctrsim.planning.hybrid import LENGTH, HybridWorkspace

N_CELLS = 200  # map side (cells)
RES = 1.0  # cell size (m)
DENSITY = 0.2  # fraction of the area covered by obstacles (black)
MARGIN = 3  # gray margin around each obstacle (cells)
R_PLAN = 5.0  # planning turn radius (m)
D_GOAL = 5.0  # goal ball radius (m)
MIN_SEPARATION = 100.0  # least start-to-goal distance (m)
HEADINGS = 72
GOAL_SAMPLES = 128  # goal states the OMPL goal region samples from
PLANNERS = ("RRTstar", "InformedRRTstar", "SORRTstar", "BITstar", "BFMT", "FMT")
HINT = 'OMPL\'s Python bindings are missing: pip install "ctrsim[bench-ompl]" or pip install ompl'


def random_map(seed: int) -> np.ndarray:
    """A seeded random map of rectangular obstacles.

    Parameters
    ----------
    seed : int
        Seed of the map's generator.

    Returns
    -------
    numpy.ndarray
        (N_CELLS, N_CELLS) uint8 colours: 2 (BLACK) in the obstacles, which cover about
        DENSITY of the area, 1 (GRAY) in their MARGIN-cell margins, 0 (WHITE) elsewhere.
    """
    rng = np.random.default_rng(seed)
    black = np.zeros((N_CELLS, N_CELLS), bool)
    margin = np.zeros((N_CELLS, N_CELLS), bool)
    while black.mean() < DENSITY:
        w, h = rng.integers(4, 30, size=2)
        i, j = rng.integers(0, N_CELLS - 2, size=2)
        black[i : i + w, j : j + h] = True
        margin[max(0, i - MARGIN) : i + w + MARGIN, max(0, j - MARGIN) : j + h + MARGIN] = True
    return np.where(black, 2, np.where(margin, 1, 0)).astype(np.uint8)


def random_white_point(colour: np.ndarray, rng: np.random.Generator) -> tuple[float, float]:
    """A uniform random point (m) in a uniform random white cell of colour.

    Parameters
    ----------
    colour : numpy.ndarray
        The map's colours (origin 0, cells of RES m).
    rng : numpy.random.Generator
        The draw's generator.

    Returns
    -------
    tuple of float
        The point (x, y).
    """
    white = np.argwhere(colour == 0)
    i, j = white[rng.integers(len(white))]
    return float((i + rng.random()) * RES), float((j + rng.random()) * RES)


def ctrsim_conf(goal: tuple[float, float], curvatures: int) -> np.ndarray:
    """The scalars of a ctrsim hybrid search (hybrid.C_ columns) on the benchmark's maps.

    Parameters
    ----------
    goal : tuple of float
        The goal ball's centre (m).
    curvatures : int
        Number of primitive curvatures, 3 or 5.

    Returns
    -------
    numpy.ndarray
        [x0, y0, res, gx, gy, D, step, k_max, headings, curvatures].
    """
    step = 1.5 * math.sqrt(2.0) * RES
    return np.array([0.0, 0.0, RES, goal[0], goal[1], D_GOAL, step, 1.0 / R_PLAN, HEADINGS,
                     curvatures], np.float64)  # fmt: skip


def draw_problem(
    colour: np.ndarray, ws: HybridWorkspace, seed: int, curvatures: int, tries: int = 200
) -> tuple[np.ndarray, tuple[float, float], np.ndarray] | None:
    """A start pose and goal centre on colour, in white cells, at least MIN_SEPARATION
    apart, that ctrsim connects.

    Parameters
    ----------
    colour : numpy.ndarray
        The map's colours.
    ws : HybridWorkspace
        ctrsim's search work room for the map's shape.
    seed : int
        Seed of the draws.
    curvatures : int
        Number of primitive curvatures of ctrsim's search.
    tries : int
        Draws to try before giving up.

    Returns
    -------
    tuple or None
        (start (x, y, psi), goal (x, y), ctrsim's path), or None when no draw was reachable.
    """
    rng = np.random.default_rng(seed)
    for _ in range(tries):
        start_xy = random_white_point(colour, rng)
        goal = random_white_point(colour, rng)
        if math.dist(start_xy, goal) < MIN_SEPARATION:
            continue
        start = np.array([*start_xy, rng.uniform(-math.pi, math.pi)])
        path = ws.search(colour, ctrsim_conf(goal, curvatures), start)
        if path is not None:
            return start, goal, path
    return None


def time_ctrsim(
    colour: np.ndarray, ws: HybridWorkspace, conf: np.ndarray, start: np.ndarray, repeats: int
) -> tuple[float, float]:
    """Median wall time of ctrsim's hybrid search and its path length.

    Parameters
    ----------
    colour, ws, conf, start
        As HybridWorkspace.search.
    repeats : int
        Timed calls.

    Returns
    -------
    tuple of float
        (median time (ms), path length (m)).
    """
    times = []
    length = math.nan
    for _ in range(repeats):
        t0 = time.perf_counter()
        path = ws.search(colour, conf, start)
        times.append((time.perf_counter() - t0) * 1e3)
        length = float(path[:, LENGTH].sum())
    return statistics.median(times), length


def white_checker(colour: np.ndarray) -> Callable[[object], bool]:
    """OMPL's state validity callable: is the state's point in a white cell of colour?

    Parameters
    ----------
    colour : numpy.ndarray
        The map's colours (origin 0, cells of RES m).

    Returns
    -------
    callable
        state -> bool.
    """
    nx, ny = colour.shape
    white = (colour == 0).ravel().tolist()  # a list indexes faster than an array
    hi_x, hi_y = nx * RES, ny * RES

    def valid(state: object) -> bool:
        x, y = state.getX(), state.getY()
        return 0.0 <= x < hi_x and 0.0 <= y < hi_y and white[int(x / RES) * ny + int(y / RES)]

    return valid


def goal_samples(
    colour: np.ndarray, goal: tuple[float, float], seed: int
) -> list[tuple[float, float, float]]:
    """GOAL_SAMPLES seeded white states (x, y, psi) in B(goal, D): three in four just
    inside the ball's boundary (where shortest paths enter it), the others anywhere in it.

    Parameters
    ----------
    colour : numpy.ndarray
        The map's colours.
    goal : tuple of float
        The ball's centre (m).
    seed : int
        Seed of the samples.

    Returns
    -------
    list of tuple of float
        The states.
    """
    rng = np.random.default_rng(seed)
    valid = white_checker(colour)
    out: list[tuple[float, float, float]] = []
    while len(out) < GOAL_SAMPLES:
        r = D_GOAL * (1.0 - 1e-6 if rng.random() < 0.75 else math.sqrt(rng.random()))
        a = rng.uniform(0.0, 2.0 * math.pi)
        x, y = goal[0] + r * math.cos(a), goal[1] + r * math.sin(a)
        if valid(_Point(x, y)):
            out.append((x, y, rng.uniform(-math.pi, math.pi)))
    return out


class _Point:
    """A stand-in for an OMPL SE2 state, for white_checker."""

    def __init__(self, x: float, y: float) -> None:
        self.x, self.y = x, y

    def getX(self) -> float:  # noqa: N802 (OMPL's spelling)
        """The point's x (m)."""
        return self.x

    def getY(self) -> float:  # noqa: N802
        """The point's y (m)."""
        return self.y


def path_ok(ob, path, valid: Callable[[object], bool], goal: tuple[float, float]) -> bool:
    """Is an OMPL path valid on the map (every point a quarter cell apart white) and does
    it end in the goal ball?

    Parameters
    ----------
    ob : module
        ompl.base.
    path : ompl.geometric.PathGeometric
        The path (a copy is interpolated).
    valid : callable
        The map's state validity callable.
    goal : tuple of float
        The goal ball's centre (m).

    Returns
    -------
    bool
        Valid and ending in the ball.
    """
    import ompl.geometric as og

    dense = og.PathGeometric(path)
    dense.interpolate(max(2, math.ceil(path.length() / (0.25 * RES)) + 1))
    states = dense.getStates()
    end = states[-1]
    in_ball = math.hypot(end.getX() - goal[0], end.getY() - goal[1]) <= D_GOAL + 1e-9
    return in_ball and all(valid(s) for s in states)


def run_ompl(
    colour: np.ndarray,
    start: np.ndarray,
    goal: tuple[float, float],
    planners: Sequence[str],
    budget: float,
    seed: int,
) -> dict[str, tuple[float, float] | None]:
    """Plan with each OMPL planner on one map (module docstring).

    Parameters
    ----------
    colour : numpy.ndarray
        The map's colours.
    start : numpy.ndarray
        Start pose (x, y, psi).
    goal : tuple of float
        The goal ball's centre (m).
    planners : sequence of str
        Names of ompl.geometric planners.
    budget : float
        Planning time of each planner (s).
    seed : int
        Seed of the goal region's samples.

    Returns
    -------
    dict
        Planner name -> (raw length, simplified length) (m) of its exact, checked solution,
        or None when it found none.
    """
    import ompl.base as ob
    import ompl.geometric as og

    class BallGoal(ob.GoalSampleableRegion):
        """The states within D of the goal centre; samples a fixed set of them."""

        def __init__(self, si, samples: list[tuple[float, float, float]]) -> None:
            super().__init__(si)
            self.samples, self.next = samples, 0
            self.setThreshold(D_GOAL)

        def distanceGoal(self, state) -> float:  # noqa: N802 (OMPL's spelling)
            """Distance (m) of the state's point to the goal centre."""
            return math.hypot(state.getX() - goal[0], state.getY() - goal[1])

        def sampleGoal(self, state) -> None:  # noqa: N802
            """Write the next of the goal samples into state."""
            x, y, psi = self.samples[self.next % len(self.samples)]
            self.next += 1
            state.setX(x)
            state.setY(y)
            state.setYaw(psi)

        def maxSampleCount(self) -> int:  # noqa: N802
            """How many distinct goal states sampleGoal gives (BIT* and the informed
            samplers take them all)."""
            return len(self.samples)

    space = ob.DubinsStateSpace(turningRadius=R_PLAN, isSymmetric=False)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(0, 0.0)
    bounds.setLow(1, 0.0)
    bounds.setHigh(0, colour.shape[0] * RES)
    bounds.setHigh(1, colour.shape[1] * RES)
    space.setBounds(bounds)
    si = ob.SpaceInformation(space)
    valid = white_checker(colour)
    si.setStateValidityChecker(valid)
    si.setStateValidityCheckingResolution(0.25 * RES / space.getMaximumExtent())
    si.setup()
    s0 = si.allocState()
    s0.setX(float(start[0]))
    s0.setY(float(start[1]))
    s0.setYaw(float(start[2]))
    samples = goal_samples(colour, goal, seed)
    out: dict[str, tuple[float, float] | None] = {}
    for name in planners:
        pdef = ob.ProblemDefinition(si)
        pdef.addStartState(s0)
        region = BallGoal(si, samples)
        pdef.setGoal(region)
        pdef.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
        planner = getattr(og, name)(si)
        planner.setProblemDefinition(pdef)
        planner.setup()
        planner.solve(budget)
        out[name] = None
        if pdef.hasExactSolution():
            path = og.PathGeometric(pdef.getSolutionPath())
            raw = path.length()
            og.PathSimplifier(si, region).simplify(path, 1.0)
            if path_ok(ob, path, valid, goal):
                out[name] = (raw, path.length())
        planner.clear()
        pdef.clearGoal()
        del planner, pdef, region
    return out


def _child(conn, *args) -> None:
    """run_ompl(*args) in a forked process; its result goes back through conn."""
    conn.send(run_ompl(*args))
    conn.close()
    os._exit(0)  # skip the interpreter's teardown (nanobind's leak report, OMPL's globals)


def run_ompl_isolated(
    colour: np.ndarray,
    start: np.ndarray,
    goal: tuple[float, float],
    name: str,
    budget: float,
    seed: int,
) -> tuple[float, float] | str | None:
    """run_ompl for one planner in a forked process, so that a planner that crashes or
    does not return within its budget and 30 s costs that run only.

    Parameters
    ----------
    colour, start, goal, budget, seed
        As run_ompl.
    name : str
        The planner.

    Returns
    -------
    tuple of float or str or None
        As run_ompl's value for the planner, or "crash" or "hang".
    """
    import multiprocessing as mp

    ctx = mp.get_context("fork")  # the parent holds no OMPL state: each child starts afresh
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_child, args=(send, colour, start, goal, [name], budget, seed))
    proc.start()
    send.close()
    if not recv.poll(budget + 30.0):
        proc.kill()
        proc.join()
        return "hang"
    try:
        out = recv.recv()[name]
    except EOFError:  # the child died before it sent its result
        out = "crash"
    proc.join()
    return out


def main() -> int:
    """Run the benchmark and print its table and summary; the exit status."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--maps", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0, help="seed of the first map")
    parser.add_argument("--repeats", type=int, default=5, help="timed ctrsim calls per map")
    parser.add_argument("--time", type=float, default=2.0, help="OMPL time per planner (s)")
    parser.add_argument("--planners", nargs="+", default=list(PLANNERS))
    parser.add_argument("--curvatures", type=int, default=3, choices=(3, 5))
    args = parser.parse_args()
    try:
        import ompl
        import ompl.base  # the wheel's __init__ hides a failed import of these
        import ompl.geometric
        import ompl.util as ou
    except ImportError:
        print(HINT, file=sys.stderr)
        return 2
    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(args.seed + 1)
    from importlib.metadata import version

    print(f"machine: {os.cpu_count()} CPUs, processor {platform.processor() or '?'!r},"
          f" {platform.machine()}, Python {platform.python_version()}, ompl {version('ompl')}"
          f" ({ompl.__name__})")  # fmt: skip
    print(f"maps {N_CELLS} x {N_CELLS} cells of {RES:g} m, {DENSITY:.0%} obstacles + "
          f"{MARGIN}-cell margins, R_plan {R_PLAN:g} m, D {D_GOAL:g} m, OMPL {args.time:g} s"
          f" per planner, ctrsim median of {args.repeats}"
          f" (curvatures {args.curvatures})")  # fmt: skip
    ws = HybridWorkspace((N_CELLS, N_CELLS), HEADINGS)
    abbrev = {name: name.replace("star", "*")[:10] for name in args.planners}
    head = " ".join(f"{abbrev[n]:>10}" for n in args.planners)
    print(f"{'map':>3} {'ctrsim m':>8} {'ms':>7} {head} {'OMPL best':>9} {'raw best':>8}"
          f" {'ratio':>6}")  # fmt: skip
    ratios: list[float] = []
    ctrsim_ms: list[float] = []
    wins = {name: 0 for name in args.planners}
    fails = {name: 0 for name in args.planners}
    no_path = 0
    for m in range(args.maps):
        seed = args.seed + m
        colour = random_map(seed)
        drawn = draw_problem(colour, ws, 1000 + seed, args.curvatures)
        if drawn is None:
            no_path += 1
            print(f"{m:3d}  no reachable draw for ctrsim")
            continue
        start, goal, _ = drawn  # that first search also compiled the kernels (the warm-up)
        conf = ctrsim_conf(goal, args.curvatures)
        ms, length = time_ctrsim(colour, ws, conf, start, args.repeats)
        ctrsim_ms.append(ms)
        res = {n: run_ompl_isolated(colour, start, goal, n, args.time, 2000 + seed)
               for n in args.planners}  # fmt: skip
        found = {n: r for n, r in res.items() if isinstance(r, tuple)}
        cells = " ".join(
            f"{r[1]:10.2f}" if isinstance(r, tuple) else f"{r or '-':>10}" for r in res.values()
        )
        if not found:
            no_path += 1
            print(f"{m:3d} {length:8.2f} {ms:7.2f} {cells} {'none':>9}")
            continue
        best_name = min(found, key=lambda n: found[n][1])
        best = found[best_name][1]
        raw_best = min(r[0] for r in found.values())
        wins[best_name] += 1
        for n in args.planners:
            fails[n] += not isinstance(res[n], tuple)
        ratios.append(length / best)
        print(f"{m:3d} {length:8.2f} {ms:7.2f} {cells} {best:9.2f} {raw_best:8.2f}"
              f" {length / best:6.3f}")  # fmt: skip
    print(f"maps {args.maps}; where ctrsim or every OMPL planner found no path: {no_path}")
    if ratios:
        print(f"length ratio ctrsim / OMPL best: median {statistics.median(ratios):.3f},"
              f" min {min(ratios):.3f}, max {max(ratios):.3f} over {len(ratios)} maps")  # fmt: skip
        print(f"ctrsim plan time: median {statistics.median(ctrsim_ms):.2f} ms,"
              f" max {max(ctrsim_ms):.2f} ms")  # fmt: skip
        print("OMPL best by planner: " + ", ".join(f"{n} {k}" for n, k in wins.items()))
        print("OMPL no exact path by planner: " + ", ".join(f"{n} {k}" for n, k in fails.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
