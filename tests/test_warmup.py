"""The parallel first-run compile (ctrsim.warmup): complete, cached under the key a call
uses, and falling back to this process when no helper can run."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from numba.core.sigutils import normalize_signature

from ctrsim import warmup

# prints, as JSON, the top-level kernels this process compiled (not loaded from the cache)
# while doing what argv[1] names ("group K": every ctrsim kernel, nested ones included)
CHILD = """
import json, sys
from numba.core import event
import ctrsim
from ctrsim import warmup
from ctrsim.scenario import with_overrides
depth, compiled = [0], []
class Listener(event.Listener):
    def on_start(self, ev):
        depth[0] += 1
    def on_end(self, ev):
        depth[0] -= 1
        f = ev.data["dispatcher"].py_func
        if depth[0] == 0 or (sys.argv[1] == "group" and f.__module__.startswith("ctrsim")):
            compiled.append(f.__module__ + "." + f.__qualname__)
event.register("numba:compile", Listener())
if sys.argv[1] == "ensure":
    warmup.ensure_compiled(loop=True)
elif sys.argv[1] == "background":
    warmup.ensure_compiled()
    if warmup._background is not None:
        warmup._background.wait()
elif sys.argv[1] == "group":
    warmup.compile_group(int(sys.argv[2]))
else:
    for name in ctrsim.scenario.builtin_names():
        s = ctrsim.load_scenario(name)
        for policy in ("on-change", "on-conflict"):
            s2 = with_overrides(s, {"sim.t_max": min(s.sim.t_max, 2.0), "sim.replan": policy})
            ctrsim.simulate(s2)
print(json.dumps(compiled))
"""


def child(what: str, cache: Path, *args: str) -> subprocess.Popen:
    """Start CHILD with its own numba cache folder and the helper allowed."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "CTRSIM_PARALLEL_COMPILE": "1"}
    return subprocess.Popen([sys.executable, "-c", CHILD, what, *args], env=env,
                            stdout=subprocess.PIPE, text=True)  # fmt: skip


def compiled_by(process: subprocess.Popen) -> list[str]:
    """The kernels a CHILD compiled, once it has finished."""
    out, _ = process.communicate(timeout=600)
    assert process.returncode == 0
    return json.loads(out.strip().splitlines()[-1])


def test_groups_name_compiled_kernels_with_valid_signatures() -> None:
    """Every entry is a numba dispatcher, listed once, with a signature numba parses."""
    seen = set()
    for group in warmup.GROUPS:
        for module, name, signature in group:
            assert (module, name) not in seen
            seen.add((module, name))
            assert hasattr(warmup._kernel(module, name), "compile"), (module, name)
            args, _ = normalize_signature(signature)
            assert len(args) > 0


def _loop_name() -> str:
    return ".".join(warmup.LOOP[:2])


def test_first_run_fills_the_cache_so_builtins_then_compile_nothing(tmp_path: Path) -> None:
    """On an empty cache ensure_compiled(loop=True) leaves every kernel the built-in
    scenarios use (both replan policies) in the cache under the key a call looks up: a
    later process running them compiles nothing. With two cores, the helper compiled the
    second group: this process compiled only the first, then the step loop."""
    compiled = compiled_by(child("ensure", tmp_path))
    first = sorted(f"{module}.{name}" for module, name, _ in warmup.GROUPS[0])
    if warmup.available_cores() > 1:
        assert sorted(compiled) == sorted([*first, _loop_name()])
    else:
        assert len(compiled) == sum(len(g) for g in warmup.GROUPS) + 1
    assert compiled_by(child("run", tmp_path)) == []


def test_the_background_helper_caches_the_step_loop(tmp_path: Path) -> None:
    """Plain ensure_compiled() does not compile the step loop kernel itself: its helper in
    the background does, under the key a run looks up."""
    compiled = compiled_by(child("background", tmp_path))
    assert _loop_name() not in compiled
    assert compiled_by(child("run", tmp_path)) == []


def test_no_kernel_is_compiled_by_both_groups(tmp_path: Path) -> None:
    """The two groups, each compiled alone on an empty cache, share no ctrsim kernel (the
    helper and this process would otherwise update one cache index at once)."""
    procs = [child("group", tmp_path / str(k), str(k)) for k in range(len(warmup.GROUPS))]
    names = [set(compiled_by(p)) for p in procs]
    assert all(names)
    assert set.intersection(*names) == set()


def test_falls_back_to_this_process_when_no_helper_starts(monkeypatch: pytest.MonkeyPatch) -> None:
    """If the helper cannot be started, every cold group is compiled here."""
    done = []

    def no_process(*args: object, **kwargs: object) -> None:
        raise OSError("no processes here")

    monkeypatch.setattr(warmup, "_checked", False)
    monkeypatch.setattr(warmup, "_in_cache", lambda module, name: False)
    monkeypatch.setattr(warmup, "loop_ready", lambda: True)
    monkeypatch.setattr(warmup.subprocess, "Popen", no_process)
    monkeypatch.setattr(warmup, "compile_group", done.append)
    monkeypatch.setattr(warmup, "available_cores", lambda: 2)
    warmup.ensure_compiled()
    assert done == list(range(len(warmup.GROUPS)))
    warmup.ensure_compiled()  # once per process
    assert done == list(range(len(warmup.GROUPS)))


def test_nothing_to_do_when_the_cache_has_every_kernel(monkeypatch: pytest.MonkeyPatch) -> None:
    """A warm cache starts no helper and compiles nothing ahead."""
    monkeypatch.setattr(warmup, "_checked", False)
    monkeypatch.setattr(warmup, "_in_cache", lambda module, name: True)
    monkeypatch.setattr(warmup.subprocess, "Popen", lambda *a, **k: pytest.fail("helper"))
    monkeypatch.setattr(warmup, "compile_group", lambda k: pytest.fail("compiled"))
    warmup.ensure_compiled()


class FakeHelper:
    """A helper process that never finishes on its own (poll, kill and wait recorded)."""

    def __init__(self, wait_raises: bool = False) -> None:
        self.killed = self.waited = False
        self.wait_raises = wait_raises

    def poll(self) -> int | None:
        return 0 if self.killed else None

    def kill(self) -> None:
        self.killed = True

    def wait(self, timeout: float | None = None) -> int:
        if timeout is not None and self.wait_raises:
            raise subprocess.TimeoutExpired("helper", timeout)
        self.waited = True
        return 0


def test_helpers_are_stopped_when_this_process_is_interrupted(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """Ctrl-C (or a compile error) while compiling here leaves no helper running."""

    def interrupted(k: int) -> None:
        raise KeyboardInterrupt

    helper = FakeHelper()
    monkeypatch.setattr(warmup, "_checked", False)
    monkeypatch.setattr(warmup, "_in_cache", lambda module, name: False)
    monkeypatch.setattr(warmup, "available_cores", lambda: 2)
    monkeypatch.setattr(warmup, "_start_helper", lambda code, detached=False: helper)
    monkeypatch.setattr(warmup, "compile_group", interrupted)
    with pytest.raises(KeyboardInterrupt):
        warmup.ensure_compiled()
    assert helper.killed and helper.waited


def test_a_helper_past_its_time_is_killed_and_its_group_compiled_here(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """A helper still running after _HELPER_TIMEOUT is killed; the run goes on."""
    done: list[int] = []
    helper = FakeHelper(wait_raises=True)
    monkeypatch.setattr(warmup, "_checked", False)
    monkeypatch.setattr(warmup, "_in_cache", lambda module, name: False)
    monkeypatch.setattr(warmup, "available_cores", lambda: 2)
    monkeypatch.setattr(warmup, "_start_helper", lambda code, detached=False: helper)
    monkeypatch.setattr(warmup, "loop_ready", lambda: True)
    monkeypatch.setattr(warmup, "compile_group", done.append)
    warmup.ensure_compiled()
    assert helper.killed and helper.waited
    assert done == list(range(len(warmup.GROUPS)))


def test_the_step_loop_is_left_to_a_background_helper_once(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """With the groups cached and the loop kernel not, plain ensure_compiled() starts one
    detached helper for it (once per process) and compiles nothing here."""
    started = []
    monkeypatch.setattr(warmup, "_checked", True)
    monkeypatch.setattr(warmup, "_background", None)
    monkeypatch.setattr(warmup, "loop_ready", lambda: False)
    monkeypatch.setattr(warmup, "compile_loop", lambda: pytest.fail("compiled here"))
    monkeypatch.setenv("CTRSIM_PARALLEL_COMPILE", "1")

    def start(code: str, detached: bool = False) -> FakeHelper:
        started.append((code, detached))
        return FakeHelper()

    monkeypatch.setattr(warmup, "_start_helper", start)
    warmup.ensure_compiled()
    warmup.ensure_compiled()
    assert started == [("w.lower_priority(); w.compile_loop()", True)]


@pytest.mark.parametrize("background", [False, True])
def test_loop_true_compiles_the_step_loop_here(
    monkeypatch: pytest.MonkeyPatch, background: bool
) -> None:
    """ensure_compiled(loop=True) (a sweep) compiles the loop kernel in this process,
    after waiting for a background helper already compiling it."""
    done = []
    helper = FakeHelper()
    monkeypatch.setattr(warmup, "_checked", True)
    monkeypatch.setattr(warmup, "_background", helper if background else None)
    monkeypatch.setattr(warmup, "loop_ready", lambda: False)
    monkeypatch.setattr(warmup, "_start_helper", lambda *a, **k: pytest.fail("helper"))
    monkeypatch.setattr(warmup, "compile_loop", lambda: done.append("loop"))
    warmup.ensure_compiled(loop=True)
    assert done == ["loop"] and helper.waited == background


def test_helpers_off_compile_the_step_loop_here(monkeypatch: pytest.MonkeyPatch) -> None:
    """CTRSIM_PARALLEL_COMPILE=0: no background helper, the loop kernel compiled here."""
    done = []
    monkeypatch.setattr(warmup, "_checked", True)
    monkeypatch.setattr(warmup, "_background", None)
    monkeypatch.setattr(warmup, "loop_ready", lambda: False)
    monkeypatch.setattr(warmup, "_start_helper", lambda *a, **k: pytest.fail("helper"))
    monkeypatch.setattr(warmup, "compile_loop", lambda: done.append("loop"))
    monkeypatch.setenv("CTRSIM_PARALLEL_COMPILE", "0")
    warmup.ensure_compiled()
    assert done == ["loop"]


def test_a_cache_index_from_an_older_source_is_not_taken_for_warm(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A kernel counts as cached once compiled, and no longer when its source file has
    changed since (as after reinstalling or upgrading over numba's old cache files)."""
    import importlib

    source = tmp_path / "ctrsim_warmup_probe.py"
    source.write_text(
        "from numba import njit\n\n@njit(cache=True)\ndef twice(x):\n    return 2 * x\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    probe = importlib.import_module("ctrsim_warmup_probe")
    assert not warmup._in_cache("ctrsim_warmup_probe", "twice")
    assert probe.twice(3) == 6  # compiled and written to the cache
    assert warmup._in_cache("ctrsim_warmup_probe", "twice")
    source.write_text(source.read_text() + "# edited\n")
    importlib.reload(probe)
    assert not warmup._in_cache("ctrsim_warmup_probe", "twice")
    del sys.modules["ctrsim_warmup_probe"]


def test_an_index_entry_without_its_data_file_is_not_taken_for_warm(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """numba writes an entry's index line before its data file: until both are there (a
    helper still writing), the kernel does not count as cached."""
    import importlib

    (tmp_path / "ctrsim_warmup_probe2.py").write_text(
        "from numba import njit\n\n@njit(cache=True)\ndef thrice(x):\n    return 3 * x\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    probe = importlib.import_module("ctrsim_warmup_probe2")
    assert probe.thrice(3) == 9
    assert warmup._in_cache("ctrsim_warmup_probe2", "thrice")
    data = list(tmp_path.rglob("*thrice*.nbc"))
    assert data
    for path in data:
        path.unlink()
    assert not warmup._in_cache("ctrsim_warmup_probe2", "thrice")
    del sys.modules["ctrsim_warmup_probe2"]
