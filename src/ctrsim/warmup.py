"""Compile the numba kernels before a first run: the step here, the planner in a helper.

With an empty numba cache a run would spend about 15 s compiling: numba's front end runs
in Python, one kernel at a time, whatever the number of cores. The kernels fall in two
halves of about equal compile time: the step (stepper.run_steps and every stage it
calls: sensing, the R6 test, plan reuse, the laws, the vehicle model, the deadlock
detector) and the planner (A* and Algorithm 1 in one call, planning.plan._make_plan).
ensure_compiled() has a helper process compile the planner while this process compiles
the step, waits for the helper, then loads what it cached (or compiles it here if the
helper failed); with one core, or CTRSIM_PARALLEL_COMPILE=0, this process compiles both.
Nothing outlives the call: the helper is waited for, and killed if it overruns or the
call is interrupted.

The types to compile for are those of a real run: a small probe scenario's state
(ctrsim.state), through numba.typeof, and a plan made on its first map. The two halves
share only the supercover kernels (ctrsim.geometry), with the same types in both, so
the worst two processes can do is compile one of them twice (numba's cache index has no
lock: two different signatures of one kernel compiled at once could be mixed up).
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import threading

import numba

from . import stepper
from .planning import PlanMemo, planner_for
from .scenario import Scenario, loads_scenario
from .state import RunState, build

NOTICE_AFTER = 1.5  # s of compiling after which the first-run line is printed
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


def compile_step() -> None:
    """Compile (or load from numba's cache) the step kernel and every stage it calls."""
    _, state = probe()
    stepper.run_steps.compile(tuple(numba.typeof(a) for a in (state, 0, 0, 1)))


def compile_planner() -> None:
    """Compile (or load) the planner by making a plan on the probe's world."""
    s, state = probe()
    planner_for(s).plan(state.maps.colour[0], (2, 2))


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
    """A helper process running code (after import ctrsim.warmup as w); None if it cannot."""
    try:
        return subprocess.Popen(
            [sys.executable, "-c", f"import ctrsim.warmup as w; {code}"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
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


def _announce() -> None:
    print(
        "ctrsim: compiling the numba kernels once for this installation (about 10 s on 2 "
        "cores, 20 s on one); later runs load them from numba's cache",
        file=sys.stderr,
        flush=True,
    )


def ensure_compiled() -> None:
    """Make sure this process has every kernel of a run, compiling what numba's cache
    lacks (once per process; the planner in a helper process when there are cores for
    it). After NOTICE_AFTER seconds of compiling one line on stderr says what is going on."""
    global _done
    if _done:
        return
    notice = threading.Timer(NOTICE_AFTER, _announce)
    notice.daemon = True
    notice.start()
    try:
        helper = None
        if available_cores() > 1 and _helpers_allowed():
            helper = _start_helper("w.compile_planner()")
        try:
            compile_step()
        finally:
            if helper is not None:
                _finish(helper)
        compile_planner()  # what the helper cached loads in milliseconds
    finally:
        notice.cancel()
        notice.join()
    _done = True
