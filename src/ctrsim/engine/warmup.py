"""Compile the numba kernels before a first run, in two processes when the cache is cold.

With an empty numba cache a run spends tens of seconds compiling (21-24 s for
paper-fig1 on this project's 2-core machine): numba's front end runs in Python, one
kernel at a time, whatever the number of cores. ensure_compiled() first loads the
smallest kernel; if that needed compiling, the cache is cold (a line on stderr says
about how long the rest will take, from that kernel's compile time), and a helper
process compiles an agent's sensing (gridmap.sense_agent) and then the planner (A* and
Algorithm 1 in one call) while this process compiles the laws, waits for the sensing
kernel to be cached, and compiles the step (stepper.run_steps) around it, loading that
kernel from the cache. It then loads the planner the helper cached (or compiles what the
helper did not). With one core, or CTRSIM_PARALLEL_COMPILE=0, this process compiles all.
Nothing outlives the call: the helper is waited for, and killed if it overruns or the
call is interrupted. A warm cache costs no helper: each kernel loads in milliseconds.

The types to compile for are those of a real run: a small probe scenario's state
(ctrsim.engine.state), through numba.typeof for the step, and calls of the stages on it. The
two processes share only the supercover kernels (ctrsim.geometry, called by the planner
and by the step's on-conflict check), with the same types in both, so the worst they can
do is compile one of them twice (numba's cache index has no lock: two different
signatures of one kernel compiled at once could be mixed up).
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import threading
import time
from collections.abc import Callable

import numba
import numpy as np
from numba.core import event

from ..control.laws import team_commands
from ..control.time_phase import time_phases
from ..planning import PlanMemo, memo_reuse, plan_clear, planner_for
from ..scenario import Scenario, loads_scenario, with_overrides
from ..targets import moving
from . import stepper
from .gridmap import AgentMap, mark_planned
from .state import RunState, build, flat, hearing
from .stepper import detected_cells

_HELPER_TIMEOUT = 300.0  # seconds; a helper still compiling then is killed
_done = False  # this process has compiled or loaded every kernel

PROBE = """\
name = "probe"
description = "The types of a run, for compiling the kernels ahead of it."
[world]
origin = [0.0, 0.0]
size = [30.0, 30.0]
resolution = 1.0
[[obstacles]]
corner = [8.0, 6.0]
size = [4.0, 8.0]
[target]
position = [25.0, 25.0]
[formation]
radius = 2.0
eps_g = 0.5
eps_a = 0.5
[agents]
speed = 1.0
detection_radius = 6.0
rho = 1.0
eps_w = 0.3
starts = [[2.0, 2.0], [2.0, 28.0]]
[sim]
dt = 0.1
t_max = 1.0
"""


def probe() -> tuple[Scenario, RunState]:
    """The probe scenario and its state at t = 0."""
    s = loads_scenario(PROBE, "warmup probe")
    return s, build(s, PlanMemo(planner_for(s), s.world.shape).memo)


def compile_plant() -> None:
    """Compile (or load from numba's cache) the plant stage (the step's stage (4),
    stepper._fly: every vehicle model's kernel through its dispatch), one of the
    smallest, called as the step calls it, with the probe state's records."""
    _, st = probe()
    stepper._fly(0, st.params, st.team, st.craft, st.trajectory, st.log)


def compile_laws() -> None:
    """Compile (or load) the law stage (the step's stage (3)), called as the step calls
    it, with the probe state's records."""
    _, st = probe()
    team_commands(st.trajectory.positions[0], st.params, st.team, st.plans, st.link)


def compile_bookkeeping() -> None:
    """Compile (or load) the step's kernels for the agents one senses and for kept and
    fresh plans (the planner itself is compile_planner's)."""
    _, st = probe()
    p, team, memo, maps = st.trajectory.positions[0], st.team, st.memo, st.maps
    detected_cells(p, 0, st.params.r_d2, st.agents.growth, team.cells, team.last_cell,
                   team.detected, team.missed)  # fmt: skip
    memo_reuse(memo.keys, memo.tags, memo.slots, memo.copies, memo.counts, 0, 0, 0, 0, 0,
               maps.colour[0])  # fmt: skip
    mark_planned(maps, 0)
    plans, cells = st.plans, np.zeros((2, 2), np.int64)  # a fresh plan's arrays, as a Plan
    stepper.install_plan(0, np.zeros((2, 2)), cells, cells[:0], np.zeros((0, 3)), plans.wps,
                         plans.wcell, plans.n_wps, plans.leg, plans.escape, plans.n_escape,
                         plans.arcs)  # fmt: skip


def compile_sensing() -> None:
    """Compile (or load) an agent's sensing (the probe's first agent senses) and the
    on-conflict check of its plan."""
    s, st = probe()
    sensed = np.zeros((1, 2), np.int64)
    AgentMap(st.maps.truth, s, st.maps, 0).sense(st.trajectory.positions[0][0], sensed, False)
    plans = st.plans
    plan_clear(st.maps.colour[0], plans.wcell[0, :1], 0, 0, 0, plans.escape[0, :0])


def compile_step(hears: bool = False) -> None:
    """Compile (or load) the step kernel and every stage it calls: with the paper's
    perfect link, or (hears) with the radio of SPEC R29, whose stage a run without a
    [comms] table does not compile."""
    s, st = probe()
    if hears:
        s = with_overrides(s, {"comms.range": 100.0})
        st = build(s, PlanMemo(planner_for(s), s.world.shape).memo)
    args = (flat(st), 0, 0, 1, hearing(st))
    stepper.run_steps.compile(tuple(numba.typeof(a) for a in args))


def compile_figures() -> None:
    """Compile (or load) the kernels the figures call from Python: where a moving target
    is at given steps (SPEC R26) and the time phases of R28."""
    s, _ = probe()
    moving.states(with_overrides(s, {"target.velocity": [0.1, 0.0]}), np.zeros(1, np.int64))
    time_phases(np.zeros(1), (0.1, 0.0), 1.0, 1.0)


def compile_planner() -> None:
    """Compile (or load) the planner by making a plan on the probe's world."""
    s, st = probe()
    planner_for(s).plan(st.maps.colour[0], (2, 2))


def available_cores() -> int:
    """Cores this process may run on (its affinity mask where the platform has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def _helpers_allowed() -> bool:
    """May this process start a helper process? Not when turned off or frozen (there
    sys.executable is the application itself, not Python)."""
    return os.environ.get("CTRSIM_PARALLEL_COMPILE", "1") != "0" and not getattr(
        sys, "frozen", False
    )


def _start_helper(code: str) -> subprocess.Popen | None:
    """A helper process running code (after import ctrsim.engine.warmup as w); None if it cannot."""
    try:
        return subprocess.Popen(
            [sys.executable, "-c", "from ctrsim.engine.processes import end_with_parent; "
             f"end_with_parent({os.getpid()}); import ctrsim.engine.warmup as w; {code}"],
            stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
        )  # fmt: skip
    except OSError:
        return None


def _finish(helper: subprocess.Popen) -> None:
    """Wait for a helper, at most _HELPER_TIMEOUT seconds; kill it if still running."""
    try:
        with contextlib.suppress(subprocess.TimeoutExpired):
            helper.wait(timeout=_HELPER_TIMEOUT)
    finally:  # past its time, or Ctrl-C while waiting: leave no process behind
        if helper.poll() is None:
            helper.kill()
            helper.wait()
        if helper.stdout is not None:
            helper.stdout.close()


def _wait_for_line(helper: subprocess.Popen) -> None:
    """Wait until the helper prints a line (or ends), at most _HELPER_TIMEOUT seconds."""
    reader = threading.Thread(target=helper.stdout.readline, daemon=True)
    reader.start()
    reader.join(_HELPER_TIMEOUT)


class _Counter(event.Listener):
    """Counts the compiles numba starts (its event API; a load from the cache is none)."""

    def __init__(self) -> None:
        self.started = 0

    def on_start(self, ev: event.Event) -> None:
        self.started += 1

    def on_end(self, ev: event.Event) -> None:
        pass


def _compiles(action: Callable[[], None]) -> bool:
    """Run action; did numba compile anything for it (rather than load its cache)?"""
    counter = _Counter()
    with event.install_listener("numba:compile", counter):
        action()
    return counter.started > 0


# the rest of a cold first run of paper-fig1 (compiling, then the run) over the plant
# stage's compile, with the helper process and without it (this project's 2-core x86_64
# machine, 2026-12-25: the plant 3.1 s, then 18-19 s with the helper, 28 s without)
REST_PER_PLANT = {True: 6.0, False: 9.1}


def _announce(plant: float, helped: bool) -> None:
    """Say on stderr that the kernels compile, and about how long the rest will take
    here: the plant stage's compile, plant (s), just measured, times REST_PER_PLANT
    (helped: a helper process compiles beside this one)."""
    print(f"ctrsim: compiling the numba kernels once for this installation: about "
          f"{plant * REST_PER_PLANT[helped]:.0f} s more on this machine (its first kernel "
          f"took {plant:.1f} s); later runs load them from numba's cache", file=sys.stderr,
          flush=True)  # fmt: skip


def ensure_compiled() -> None:
    """Make sure this process has every kernel of a run, compiling what numba's cache
    lacks, once per process.

    This process loads the smallest kernel first: when numba had to compile it (its
    event API says so), the cache is cold, a line on stderr says so, and with two cores
    or more a helper process starts, to compile an agent's sensing and the on-conflict
    check, then the planner, while this process compiles the laws and the step's
    bookkeeping, waits for the sensing kernel to be cached, and compiles the step around
    it. Then what the helper cached is loaded here (or compiled, if it failed).
    """
    global _done
    if _done:
        return
    helper = None
    cold = False
    try:
        began = time.perf_counter()
        cold = _compiles(compile_plant)
        if cold:
            helped = available_cores() > 1 and _helpers_allowed()
            _announce(time.perf_counter() - began, helped)
            if helped:
                helper = _start_helper(
                    "w.compile_sensing(); print('sensing cached', flush=True); "
                    "w.compile_planner(); w.compile_figures()"
                )
            compile_laws()
            compile_bookkeeping()
            if helper is not None:
                _wait_for_line(helper)  # so that the step finds the sensing kernel cached
        compile_step()  # from a warm cache, the step's library brings its stages along
    except BaseException:  # Ctrl-C or a compile error: the helper's work is not waited for
        if helper is not None:
            helper.kill()
        raise
    finally:
        if helper is not None:
            _finish(helper)
    if cold:  # what the helper cached loads in milliseconds; from a warm cache the
        compile_sensing()  # kernels called from Python load as they are first called
        compile_planner()
        compile_figures()
    _done = True


def compile_all() -> None:
    """ensure_compiled(), then what a run compiles only when its scenario asks for it:
    the step with the radio's link stage (SPEC R29). ctrsim warmup's work."""
    ensure_compiled()
    compile_step(hears=True)
