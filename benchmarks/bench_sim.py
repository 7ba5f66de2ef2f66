"""Simulation benchmark: bench-fig1 (both replan policies) against the reference engine,
bench-fig1 with the phase-lock law, with fixed-wings, with imperfect sensing and with a
moving target and time spacing (SPEC R26, R28) and with a radio link (R29) against the
paper's point model (targets: 1.3x for the laws, models and the radio, 1.2x for the noise
and for the moving frame),
bench-swarm (20 agents, 1000 x 1000 cells), and the first run's numba compile cost.

Run on demand: python benchmarks/bench_sim.py [--fig1 PATH] [--no-reference] [--no-swarm]
[--no-laws] [--no-compile] [--only TEXT] [--baseline TREE]. Every compiled run is timed in fresh
processes (the fastest of --repeats runs, after one untimed, in each of --rounds
processes); the reference engine
(plain-Python A*, whole-map recolouring) runs in this process, so the speed-up ratios
compare like with like. With
--baseline TREE (a checkout of another version, e.g. `git worktree add ../old REV`) the
same runs are timed on TREE/src too, in this same session, and the ratios printed.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import ctrsim
from ctrsim.scenario import with_overrides

HERE = Path(__file__).resolve().parent
FIG1 = HERE / "bench-fig1.toml"  # the project's copy of the benchmark scenario

# times argv[3] runs of scenario argv[1] with overrides argv[2] (JSON), after one untimed;
# prints the fastest (the machine's noise only ever adds time) with that run's own stage
# timings, so that no share can pass 100 %
CHILD = """
import json, resource, sys, time
import ctrsim
from ctrsim.scenario import with_overrides
s = with_overrides(ctrsim.load_scenario(sys.argv[1]), json.loads(sys.argv[2]))
fresh = [0]  # plans made by A* (the others came from the plan memo)
try:
    from ctrsim.engine.run import Run
except ImportError:  # a baseline tree from before the engine package
    from ctrsim.sim import Run
replan = Run._replan
def counted(run, i):
    fresh[0] += 1
    replan(run, i)
Run._replan = counted
ctrsim.simulate(s)
best = None  # (wall, result) of the fastest run: its stage timings are of that run
fresh[0] = 0
for _ in range(int(sys.argv[3])):
    began = time.perf_counter()
    r = ctrsim.simulate(s)
    wall = time.perf_counter() - began
    best = (wall, r) if best is None or wall < best[0] else best
wall, r = best
m = r.metrics()
print(json.dumps({"wall": wall, "replans": m["replans"],
                  "fresh": fresh[0] // int(sys.argv[3]),
                  "steps": m["steps"], "agents": s.n_agents, "timings": r.timings,
                  "formation": m["formation_reached"],
                  "maxrss_mib": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}))
"""


def shares(timings: dict[str, float], wall: float) -> str:
    """Percent of the wall time in each stage of the run's timings."""
    return ", ".join(f"{k} {100 * v / wall:4.1f} %" for k, v in timings.items())


def run_child(code: str, argv: list[str], tree: Path | None = None) -> dict:
    """Run code in a fresh process with argv, on this installation or on the source tree
    `tree`; the JSON of its last line of output."""
    env = dict(os.environ)
    if tree is not None:
        env["PYTHONPATH"] = str(tree / "src")
    out = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True,
                         check=True, env=env)  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def alternate(code: str, argv: list[str], baseline: Path | None,
              rounds: int) -> tuple[dict, dict | None]:  # fmt: skip
    """The fastest (by "wall") of `rounds` processes of code on this installation and,
    alternating with them, on the baseline tree: both sides see the same moments of the
    machine."""
    best: dict | None = None
    base: dict | None = None
    for _ in range(rounds):
        r = run_child(code, argv)
        best = r if best is None or r["wall"] < best["wall"] else best
        if baseline is not None:
            b = run_child(code, argv, baseline)
            base = b if base is None or b["wall"] < base["wall"] else base
    assert best is not None
    return best, base


def child(scenario: str, overrides: dict, repeats: int, tree: Path | None = None) -> dict:
    """Run CHILD in a fresh process, on this installation or on the source tree `tree`."""
    return run_child(CHILD, [scenario, json.dumps(overrides), str(repeats)], tree)


def timed(scenario: str, overrides: dict, repeats: int, baseline: Path | None,
          rounds: int) -> tuple[dict, dict | None]:  # fmt: skip
    """The fastest of `rounds` CHILD processes, alternating with the baseline's."""
    return alternate(CHILD, [scenario, json.dumps(overrides), str(repeats)], baseline, rounds)


def versus(r: dict, base: dict | None) -> str:
    """The baseline's figures and the ratio of the wall times, when there is a baseline."""
    if base is None:
        return ""
    return (f"; baseline {base['wall']:.3f} s, {base['maxrss_mib']:.0f} MiB: "
            f"{r['wall'] / base['wall']:.3f}x its time")  # fmt: skip


def bench_fig1(path: Path, reference: bool, repeats: int, baseline: Path | None,
               rounds: int) -> None:  # fmt: skip
    """bench-fig1 with both policies, compiled against reference (and the baseline)."""
    targets = {"on-change": 50, "on-conflict": 200}
    for policy, target in targets.items():
        overrides = {"sim.replan": policy}
        r, base = timed(str(path), overrides, repeats, baseline, rounds)
        agent_steps = r["steps"] * r["agents"]
        print(
            f"bench-fig1 {policy:11s} compiled  {r['wall']:7.3f} s  "
            f"{agent_steps / r['wall']:9.0f} agent-steps/s  {r['replans']:5d} replans  "
            f"[{shares(r['timings'], r['wall'])}]  peak RSS {r['maxrss_mib']:.0f} MiB"
            f"{versus(r, base)}"
        )
        if reference:
            s = with_overrides(ctrsim.load_scenario(path), overrides)
            began = time.perf_counter()
            ctrsim.simulate(s, engine="reference")
            ref_wall = time.perf_counter() - began
            print(
                f"bench-fig1 {policy:11s} reference {ref_wall:7.2f} s  speed-up "
                f"{ref_wall / r['wall']:6.1f}x (target >= {target}x)"
            )


VARIANTS = {  # against the paper's law on the point model, in still air
    "phase-lock law": {"formation.law": "phase-lock"},
    "fixed-wing R_min 3 m": {"vehicle.model": "fixed-wing", "vehicle.min_turn_radius": 3.0},
    "fixed-wing in wind 0.2 m/s": {"vehicle.model": "fixed-wing",
                                   "vehicle.min_turn_radius": 3.0, "wind.velocity": [0.2, 0.0]},
    "sensing: all four noises": {"sensing.position_noise": 0.3, "sensing.own_position_noise": 0.3,
                                 "sensing.miss_probability": 0.1,
                                 "sensing.agent_miss_probability": 0.1},
    "sensing: noisy positions": {"sensing.position_noise": 0.3, "sensing.own_position_noise": 0.3},
    "sensing: missed cells 0.1": {"sensing.miss_probability": 0.1},
    "moving target 0.1 m/s": {"target.velocity": [0.0, -0.1]},
    "time spacing (phase-lock)": {"formation.law": "phase-lock", "formation.spacing": "time"},
    "moving target, time spacing": {"target.velocity": [0.0, -0.1], "formation.law": "phase-lock",
                                    "formation.spacing": "time"},
    "radio: a perfect link": {"comms.loss": 0.0},  # SPEC R29: the link stage, nothing lost
    "radio: loss 0.5, latency 1 s": {"comms.loss": 0.5, "comms.latency": 1.0},
    "radio: bursts, jitter, range": {"comms.loss": 0.5, "comms.burst": 5.0, "comms.latency": 1.0,
                                     "comms.jitter": 0.5, "comms.range": 60.0},
}  # fmt: skip


TIGHT = ("sensing", "moving", "time")  # the variants whose target is 1.2x

WORK = {  # bench-fig1 as given, and with memory static, where both models plan as often
    "": {},
    " static": {"sim.memory": "static"},
}


def bench_variants(path: Path, repeats: int, rounds: int, only: str = "") -> None:
    """bench-fig1 (on-change) with another law or vehicle model, in fresh processes
    alternating with the paper's law on the point model: the target is 1.3x its wall time.
    With the fresh A* plans of each run, and again with memory static, so that the
    vehicle model's own cost shows apart from the planning its path asks for. only: the
    variants whose name holds it (all by default)."""
    variants = {name: o for name, o in VARIANTS.items() if only in name}
    best: dict[str, dict] = {}
    for _ in range(rounds):
        for memory, base in WORK.items():
            for name, overrides in {"paper": {}, **variants}.items():
                r = child(str(path), {**base, **overrides}, repeats)
                key = name + memory
                best[key] = r if key not in best or r["wall"] < best[key]["wall"] else best[key]
    for memory in WORK:
        point = best["paper" + memory]
        for name in variants:
            r = best[name + memory]
            print(f"bench-fig1{memory:7s} {name:27s} {r['wall']:7.3f} s, {r['fresh']:5d} A* "
                  f"plans, against the point model's {point['wall']:.3f} s, "
                  f"{point['fresh']:5d} A* plans: {r['wall'] / point['wall']:.3f}x "
                  f"(target <= {1.2 if name.startswith(TIGHT) else 1.3}x)")  # fmt: skip


def bench_swarm(baseline: Path | None, rounds: int) -> None:
    """bench-swarm in fresh processes: wall, throughput, shares and peak memory."""
    r, base = timed(str(HERE / "bench-swarm.toml"), {}, 1, baseline, rounds)
    agent_steps = r["steps"] * r["agents"]
    print(f"bench-swarm 20 agents  {r['wall']:7.2f} s (target < 60 s)  "
          f"{agent_steps / r['wall']:9.0f} agent-steps/s  {r['replans']} replans  "
          f"[{shares(r['timings'], r['wall'])}]  peak RSS {r['maxrss_mib']:.0f} MiB "
          f"(target < 1024); formation reached: {r['formation']}{versus(r, base)}")  # fmt: skip


def _ctrsim_run(env: dict, out: str) -> tuple[float, float]:
    """Seconds of `ctrsim run paper-fig1` in a fresh process, starting Python included:
    wall, and CPU (user and system, its helper process's too)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    began = time.perf_counter()
    subprocess.run([sys.executable, "-m", "ctrsim", "run", "paper-fig1", "--out", out],
                   env=env, check=True, capture_output=True)  # fmt: skip
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
    return time.perf_counter() - began, cpu


def bench_compile(baseline: Path | None) -> None:
    """`ctrsim run paper-fig1` with an empty numba cache (parallel, then in one process),
    then cached; with a baseline tree, its cold first run alternating with this one's and
    the ratio of their CPU times (issue 29's target: at most 0.5x)."""
    trees = [None] if baseline is None else [None, baseline]
    cold: dict = {}
    warm = 0.0
    for parallel in ("1", "0"):
        for tree in trees:
            with tempfile.TemporaryDirectory() as cache:
                env = {**os.environ, "NUMBA_CACHE_DIR": cache,
                       "CTRSIM_PARALLEL_COMPILE": parallel}  # fmt: skip
                if tree is not None:
                    env["PYTHONPATH"] = str(tree / "src")
                cold[parallel, tree] = _ctrsim_run(env, str(Path(cache) / "run"))
                if tree is None:
                    warm = _ctrsim_run(env, str(Path(cache) / "run"))[0]
    (wall, cpu), (one, _) = cold["1", None], cold["0", None]
    print(f"ctrsim run paper-fig1, empty numba cache {wall:6.2f} s, {cpu:.1f} s of CPU (in "
          f"one process {one:.2f} s); cached {warm:6.2f} s (starting Python, the figure and "
          "the run folder included)")  # fmt: skip
    if baseline is not None:
        (b_wall, b_cpu), (b_one, _) = cold["1", baseline], cold["0", baseline]
        print(f"  baseline {b_wall:6.2f} s, {b_cpu:.1f} s of CPU (in one process "
              f"{b_one:.2f} s): {cpu / b_cpu:.3f}x its CPU time (target <= 0.5x), "
              f"{wall / b_wall:.3f}x its wall time")  # fmt: skip


def main() -> None:
    """Print every figure of the speed targets."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--fig1", type=Path, default=FIG1, help="path to bench-fig1.toml")
    parser.add_argument("--repeats", type=int, default=3, help="runs timed in each process")
    parser.add_argument("--rounds", type=int, default=3,
                        help="processes on each side, alternating with the baseline's")  # fmt: skip
    parser.add_argument("--no-reference", action="store_true")
    parser.add_argument("--no-swarm", action="store_true")
    parser.add_argument("--no-laws", action="store_true")
    parser.add_argument("--no-compile", action="store_true")
    parser.add_argument("--only", default="", metavar="TEXT",
                        help="time only the variants whose name holds TEXT (radio)")  # fmt: skip
    parser.add_argument("--baseline", type=Path, metavar="TREE",
                        help="a source tree of another version to time alongside")  # fmt: skip
    args = parser.parse_args()
    print(f"{os.cpu_count()} CPUs, Python {sys.version.split()[0]}")
    if not args.no_compile:
        bench_compile(args.baseline)
    bench_fig1(args.fig1, not args.no_reference, args.repeats, args.baseline, args.rounds)
    if not args.no_laws:
        bench_variants(args.fig1, args.repeats, args.rounds, args.only)
    if not args.no_swarm:
        bench_swarm(args.baseline, args.rounds)


if __name__ == "__main__":
    main()
