"""Compile the numba kernels before a first run, in two processes at once.

With an empty numba cache a first run spends about 12 s compiling: numba's front end
runs in Python, one kernel at a time, whatever the number of cores. The kernels fall in
two groups of about equal compile time (planning; sensing, laws and the deadlock
detector). When the cache lacks them, ensure_compiled() starts a helper process that
compiles the second group while this process compiles the first; numba's cache carries
the helper's work over (loading a kernel takes milliseconds). If the helper fails, or
there is one core, this process compiles what is missing itself, as numba would on
first call. CTRSIM_PARALLEL_COMPILE=0 turns the helper off.

GROUPS names each top-level kernel with the exact signature the simulator calls it with
(a test checks that, after ensure_compiled(), running the built-in scenarios compiles
nothing); the kernels they call are compiled and cached along with them. No cached
kernel is called from both groups: numba updates a kernel's cache index without a lock,
so two processes compiling the same kernel at once could lose one's entry (harmless,
it would be compiled again) or, with different signatures, mix them up.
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
GROUPS: tuple[tuple[tuple[str, str, str], ...], ...] = (
    (  # planning: A*, Algorithm 1, the on-conflict check (about 6 s)
        ("ctrsim.planning", "_make_plan",
         f"(uint8{_C2}, int64, int64, int64, int64, float64{_C1}, int32{_C2}, int32{_C1}, "
         f"float64{_C2}, int64{_C1}, int32{_C1}, int64{_C2}, int64{_C1}, int64{_C2}, "
         f"float64{_C2})"),
        ("ctrsim.planning", "_plan_clear",
         f"(uint8{_C2}, int64{_C2}, int64, int64, int64, int64{_C2})"),
    ),
    (  # sensing and colouring, the laws, the deadlock detector (about 6 s)
        ("ctrsim.gridmap", "_sense",
         f"(uint8{_C2}, uint8{_C2}, float64, float64, float64, float64, float64, bool_, "
         f"float64, float64, float64, int64, int64{_C2}, int64{_C2}, uint16{_C2}, "
         f"uint16{_C2}, uint8{_C2}, uint8{_C2}, uint8{_C2}, int64{_C1}, int64{_C1})"),
        ("ctrsim.gridmap", "_sync_plan",
         f"(uint8{_C2}, uint8{_C2}, uint8{_C2}, int64{_C1}, int64{_C1})"),
        ("ctrsim.sim", "_locate",
         f"(float64{_C2}, float64, float64, float64, int64{_C1}, float64, float64, "
         f"int64{_C2}, float64{_C1})"),
        ("ctrsim.sim", "_detected_cells",
         f"(float64{_C2}, int64{_C2}, int64, float64, int64{_C1}, int64{_C1}, int64{_C2})"),
        ("ctrsim.control.team", "team_step",
         f"(float64{_C2}, int8{_C1}, int64{_C1}, int64{_C1}, float64{_C2}, float64{_C3}, "
         f"int64{_C1}, int64{_C1}, float64{_C1}, float64{_C1}, float64, float64{_C2}, "
         f"float64{_C2})"),
        ("ctrsim.deadlock", "_update",
         f"(int64, float64{_C1}, bool_{_C1}, float64{_C1}, float64{_C2}, int64{_C1}, int64, "
         f"float64, int64{_C1})"),
    ),
)  # fmt: skip

_HELPER_TIMEOUT = 300.0  # seconds; a helper still compiling then is killed
_checked = False


def _kernel(module: str, name: str) -> Any:
    return getattr(importlib.import_module(module), name)


def compile_group(k: int) -> None:
    """Compile (or load from numba's cache) every kernel of GROUPS[k] in this process."""
    for module, name, signature in GROUPS[k]:
        kernel = _kernel(module, name)
        if hasattr(kernel, "compile"):  # not a plain function (NUMBA_DISABLE_JIT=1)
            # as a tuple of types, as a call passes it: numba keys its cache on that form
            kernel.compile(tuple(normalize_signature(signature)[0]))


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
        return bool(load_index())  # numba's own check: {} when missing or stale
    except Exception:  # an unreadable index: compiling afresh rewrites it
        return False


def available_cores() -> int:
    """Cores this process may run on (its affinity mask where the platform has one)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def _start_helpers(groups: list[int]) -> list[subprocess.Popen]:
    """A helper process per group, compiling it into numba's cache; none if that cannot be."""
    if available_cores() < 2 or os.environ.get("CTRSIM_PARALLEL_COMPILE", "1") == "0":
        return []
    if getattr(sys, "frozen", False):  # sys.executable is the frozen application itself
        return []
    helpers = []
    for k in groups:
        try:
            helpers.append(subprocess.Popen(
                [sys.executable, "-c", f"import ctrsim.warmup as w; w.compile_group({k})"],
                stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            ))  # fmt: skip
        except OSError:
            break
    return helpers


def ensure_compiled() -> None:
    """Once per process: if numba's cache lacks kernels, compile them now, in parallel."""
    global _checked
    if _checked:
        return
    _checked = True
    cold = [k for k, group in enumerate(GROUPS) if not all(_in_cache(m, n) for m, n, _ in group)]
    if not cold:
        return  # each kernel loads from the cache on first call
    helpers = _start_helpers(cold[1:])
    try:
        compile_group(cold[0])
        for helper in helpers:
            with contextlib.suppress(subprocess.TimeoutExpired):  # killed below; its
                helper.wait(timeout=_HELPER_TIMEOUT)  # group is then compiled here
    finally:  # Ctrl-C, a compile error or a helper past its time: leave no process behind
        for helper in helpers:
            if helper.poll() is None:
                helper.kill()
                helper.wait()
    for k in cold[1:]:  # load what the helpers cached; compile what they did not
        compile_group(k)
