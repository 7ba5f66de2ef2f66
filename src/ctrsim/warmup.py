"""Compile the numba kernels before a first run: two processes at once, then the loop.

With an empty numba cache a first run would spend about 20 s compiling: numba's front
end runs in Python, one kernel at a time, whatever the number of cores. The kernels of
the stages of a step fall in two groups of about equal compile time (planning; sensing,
laws, plan reuse and the deadlock detector). When the cache lacks them,
ensure_compiled() starts a helper process that compiles the second group while this
process compiles the first; numba's cache carries the helper's work over (loading a
kernel takes milliseconds). If the helper fails, or there is one core, this process
compiles what is missing itself, as numba would on first call.

The step loop kernel (LOOP, stepper.run_steps: whole steps in one call) calls the
second group's kernels and takes about 5 s more. ensure_compiled(loop=True) compiles it
here (a sweep, whose runs all gain); plain ensure_compiled() leaves it to a helper in the
background, which outlives this process if need be, and the run goes on with the stages
called one by one from Python (loop_ready() tells which; the results are the same bit
for bit). CTRSIM_PARALLEL_COMPILE=0 turns the helpers off: this process compiles all.

GROUPS and LOOP name each top-level kernel with the exact signature the simulator calls
it with (a test checks that, after ensure_compiled(loop=True), running the built-in
scenarios compiles nothing); the kernels they call are compiled and cached along with
them. No cached kernel is called from both groups: numba updates a kernel's cache index
without a lock, so two processes compiling the same kernel at once could lose one's
entry (harmless, it would be compiled again) or, with different signatures, mix them up.
"""

from __future__ import annotations

import contextlib
import importlib
import os
import subprocess
import sys
from typing import Any

from numba.core.sigutils import normalize_signature

_C1 = "[::1]"
_C2 = "[:, ::1]"
_C3 = "[:, :, ::1]"


def _tuple(*items: str) -> str:
    return f"Tuple(({', '.join(items)},))"


# the argument tuples of LOOP, as sim._Run passes them
_MAPS = _tuple(f"uint8{_C3}", f"uint16{_C3}", f"uint16{_C3}", f"uint8{_C3}", f"uint8{_C3}",
               f"uint8{_C3}", f"int64{_C2}", f"int64{_C2}", f"int64{_C3}", f"int64{_C1}",
               f"float64{_C2}", f"bool_{_C1}")  # fmt: skip
_AGENTS = _tuple(f"bool_{_C1}", f"bool_{_C1}", f"int64{_C2}", f"bool_{_C1}", f"int64{_C1}")
_PLANS = _tuple(f"float64{_C3}", f"int64{_C3}", f"int64{_C1}", f"int64{_C1}", f"int64{_C3}",
                f"int64{_C1}")  # fmt: skip
_TEAM = _tuple(f"int8{_C1}", f"bool_{_C1}", f"int64{_C1}", f"int64{_C1}", f"float64{_C2}",
               f"float64{_C1}", f"float64{_C1}", f"float64{_C2}", f"int64{_C2}", f"float64{_C1}",
               f"int64{_C2}", f"int64{_C1}")  # fmt: skip
_DETECTOR = _tuple(f"float64{_C1}", f"float64{_C2}", f"int64{_C1}", f"int64{_C1}")
_MEMO = _tuple(f"int64{_C2}", f"int8{_C1}", f"int64{_C1}", f"uint8{_C3}", f"int64{_C1}",
               f"int64{_C1}", f"int64{_C3}", f"float64{_C3}", f"int64{_C1}",
               f"int64{_C3}")  # fmt: skip
GROUPS: tuple[tuple[tuple[str, str, str], ...], ...] = (
    (  # planning: A*, Algorithm 1, the on-conflict check (about 7 s)
        (
            "ctrsim.planning",
            "_make_plan",
            f"(uint8{_C2}, int64, int64, int64, int64, float64{_C1}, int32{_C2}, int32{_C1}, "
            f"float64{_C2}, int64{_C1}, int32{_C1}, int64{_C2}, int64{_C1}, int64{_C2}, "
            f"float64{_C2})",
        ),
        (
            "ctrsim.planning",
            "_plan_clear",
            f"(uint8{_C2}, int64{_C2}, int64, int64, int64, int64{_C2})",
        ),
    ),
    (  # sensing and colouring, plan reuse, the laws, the deadlock detector (about 7 s)
        (
            "ctrsim.gridmap",
            "sense_agent",
            f"(int64, float64, float64, int64{_C2}, bool_, uint8{_C2}, float64, float64, "
            f"float64, float64, int64, uint8{_C3}, uint16{_C3}, uint16{_C3}, uint8{_C3}, "
            f"uint8{_C3}, uint8{_C3}, int64{_C2}, int64{_C2}, int64{_C3}, int64{_C1}, "
            f"float64{_C2}, bool_{_C1})",
        ),
        (
            "ctrsim.gridmap",
            "_sync_plan",
            f"(uint8{_C2}, uint8{_C2}, uint8{_C2}, int64{_C1}, int64{_C1})",
        ),
        (
            "ctrsim.planning",
            "memo_reuse",
            f"(int64{_C2}, int8{_C1}, int64{_C1}, uint8{_C3}, int64{_C1}, int64, int64, int64, "
            f"uint8{_C2})",
        ),
        ("ctrsim.planning", "_memo_find", f"(int64{_C2}, int8{_C1}, int64, int64, int64)"),
        (
            "ctrsim.stepper",
            "_locate",
            f"(float64{_C2}, float64, float64, float64, int64{_C1}, float64, float64, "
            f"int64{_C2}, float64{_C1})",
        ),
        (
            "ctrsim.stepper",
            "_detected_cells",
            f"(float64{_C2}, int64{_C2}, int64, float64, int64{_C1}, int64{_C1}, int64{_C2})",
        ),
        (
            "ctrsim.control.team",
            "team_step",
            f"(float64{_C2}, int8{_C1}, int64{_C1}, int64{_C1}, float64{_C2}, float64{_C3}, "
            f"int64{_C1}, int64{_C1}, float64{_C1}, float64{_C1}, float64, float64{_C2}, "
            f"float64{_C2})",
        ),
        (
            "ctrsim.deadlock",
            "_update",
            f"(int64, float64{_C1}, bool_{_C1}, float64{_C1}, float64{_C2}, int64{_C1}, int64, "
            f"float64, int64{_C1})",
        ),
    ),
)
# the step loop: every stage of a step in one call; its tuples are sim._Run's arrays
LOOP = ("ctrsim.stepper", "run_steps",
        f"(int64, int64, int64, int64, float64, bool_, int64, "
        f"{_tuple('float64', 'float64', 'int64', 'float64')}, float64{_C3}, int8{_C2}, "
        f"{_tuple(f'uint8{_C2}', 'float64', 'float64', 'float64', 'float64', 'int64')}, "
        f"{_MAPS}, {_AGENTS}, {_PLANS}, {_TEAM}, {_DETECTOR}, {_MEMO}, int64{_C2}, "
        f"float64{_C1}, int64{_C1})")  # fmt: skip

_HELPER_TIMEOUT = 300.0  # seconds; a helper still compiling then is killed
_checked = False
_background: subprocess.Popen | None = None  # the helper compiling LOOP, if one was started


def _kernel(module: str, name: str) -> Any:
    return getattr(importlib.import_module(module), name)


def _compile(entries: tuple[tuple[str, str, str], ...]) -> None:
    for module, name, signature in entries:
        kernel = _kernel(module, name)
        if hasattr(kernel, "compile"):  # not a plain function (NUMBA_DISABLE_JIT=1)
            # as a tuple of types, as a call passes it: numba keys its cache on that form
            kernel.compile(tuple(normalize_signature(signature)[0]))


def compile_group(k: int) -> None:
    """Compile (or load from numba's cache) every kernel of GROUPS[k] in this process."""
    _compile(GROUPS[k])


def lower_priority() -> None:
    """Run this process at a lower scheduling priority, where the system has one."""
    with contextlib.suppress(AttributeError, OSError):
        os.nice(10)


def compile_loop() -> None:
    """Compile (or load from numba's cache) the step loop kernel in this process."""
    _compile((LOOP,))


def _in_cache(module: str, name: str) -> bool:
    """Does numba's cache hold entries for this kernel made from its current source?

    An index left by an older source (a reinstall or an upgrade leaves numba's files in
    __pycache__) does not count. True when that cannot be told (no cache, another numba).
    """
    cache_file = getattr(getattr(_kernel(module, name), "_cache", None), "_cache_file", None)
    load_index = getattr(cache_file, "_load_index", None)
    if load_index is None:
        return True
    try:
        entries = load_index()  # numba's own check: {} when missing or stale
    except Exception:  # an unreadable index: compiling afresh rewrites it
        return False
    data_path = getattr(cache_file, "_data_path", None)
    if data_path is None:
        return bool(entries)
    # numba writes an entry's index line before its data file: an entry counts with both
    return any(os.path.exists(data_path(name)) for name in entries.values())


def available_cores() -> int:
    """Cores this process may run on (its affinity mask where the platform has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def _helpers_allowed() -> bool:
    """May this process start helper processes? Not when turned off or frozen (there
    sys.executable is the application itself, not Python)."""
    return os.environ.get("CTRSIM_PARALLEL_COMPILE", "1") != "0" and not getattr(
        sys, "frozen", False
    )


def _start_helper(code: str, detached: bool = False) -> subprocess.Popen | None:
    """A helper process running code (after import ctrsim.warmup as w); None if it cannot."""
    try:
        return subprocess.Popen(
            [sys.executable, "-c", f"import ctrsim.warmup as w; {code}"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            start_new_session=detached,
        )  # fmt: skip
    except OSError:
        return None


def _wait(helper: subprocess.Popen) -> None:
    """Wait for a helper to finish, at most _HELPER_TIMEOUT seconds."""
    with contextlib.suppress(subprocess.TimeoutExpired):
        helper.wait(timeout=_HELPER_TIMEOUT)


def _stop(helper: subprocess.Popen) -> None:
    """Kill a helper if it is still running, and reap it."""
    if helper.poll() is None:
        helper.kill()
        helper.wait()


def _compile_groups() -> None:
    """Compile the groups the cache lacks, the second ones in helpers while this process
    compiles the first."""
    cold = [k for k, group in enumerate(GROUPS) if not all(_in_cache(m, n) for m, n, _ in group)]
    if not cold:
        return  # each kernel loads from the cache on first call
    helpers = []
    if available_cores() > 1 and _helpers_allowed():
        helpers = [h for k in cold[1:] if (h := _start_helper(f"w.compile_group({k})"))]
    try:
        compile_group(cold[0])
        for helper in helpers:
            _wait(helper)  # one past its time is killed below, its group compiled here
    finally:  # Ctrl-C, a compile error or a helper past its time: leave no process behind
        for helper in helpers:
            _stop(helper)
    for k in cold[1:]:  # load what the helpers cached; compile what they did not
        compile_group(k)


def loop_ready() -> bool:
    """Is the step loop kernel compiled in this process or in numba's cache?"""
    kernel = _kernel(LOOP[0], LOOP[1])
    if bool(getattr(kernel, "signatures", True)):
        return True
    if _background is not None and _background.poll() is None:
        return False  # its helper is still at work (and may be writing the cache)
    return _in_cache(LOOP[0], LOOP[1])


def ensure_compiled(loop: bool = False) -> None:
    """Make sure numba's cache holds the kernels of a run, compiling what it lacks.

    Once per process the two groups, in parallel. Then the step loop kernel: with loop
    (or helpers turned off) here, after any helper compiling it has finished; else a
    helper in the background compiles it, once per process, and this one goes on.
    """
    global _checked, _background
    if not _checked:
        _checked = True
        _compile_groups()
    if loop_ready():
        return
    if loop or not _helpers_allowed():
        if _background is not None:
            try:
                _wait(_background)
            finally:  # past its time, or Ctrl-C: not two compiles at once
                _stop(_background)
        compile_loop()
    elif _background is None:
        # at low priority: on one core it takes only what the run leaves
        _background = _start_helper("w.lower_priority(); w.compile_loop()", detached=True)
