"""The first-run compile (ctrsim.engine.warmup): complete, cached under the key a run uses, in
two processes that share no kernel under two signatures, and leaving no process behind."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from ctrsim.engine import warmup

pytestmark = pytest.mark.slow

# prints, as JSON, the kernels this process compiled (not loaded from the cache) while
# doing what argv[1] names, as [module.name, argument types]; "top" ones only, or every
# ctrsim kernel (nested ones included) with argv[2] == "all"; then its child processes.
# argv[1] may also be parts of warmup ("sensing|step": compile_sensing unrecorded, then
# compile_step recorded)
CHILD = """
import json, os, sys
from numba.core import event
import ctrsim
from ctrsim.engine import warmup
from ctrsim.scenario import with_overrides
depth, compiled, recording = [0], [], [True]
class Listener(event.Listener):
    def on_start(self, ev):
        depth[0] += 1
    def on_end(self, ev):
        depth[0] -= 1
        f = ev.data["dispatcher"].py_func
        if recording[0] and (depth[0] == 0 or (sys.argv[2] == "all"
                                               and f.__module__.startswith("ctrsim"))):
            compiled.append([f.__module__ + "." + f.__qualname__, str(ev.data["args"])])
event.register("numba:compile", Listener())
if sys.argv[1] == "ensure":
    warmup.ensure_compiled()
elif sys.argv[1] == "run":
    for name in ctrsim.scenario.builtin_names():
        s = ctrsim.load_scenario(name)
        for policy in ("on-change", "on-conflict"):
            s2 = with_overrides(s, {"sim.t_max": min(s.sim.t_max, 2.0), "sim.replan": policy})
            ctrsim.simulate(s2)
elif sys.argv[1] == "run-comms":  # a radio (SPEC R29): the step with its link stage
    s = ctrsim.load_scenario("paper-fig1")
    ctrsim.simulate(with_overrides(s, {"sim.t_max": 2.0, "comms.range": 50.0}))
else:
    before, _, parts = sys.argv[1].rpartition("|")
    recording[0] = False
    for part in filter(None, before.split(",")):
        getattr(warmup, "compile_" + part)()
    recording[0] = True
    for part in parts.split(","):
        getattr(warmup, "compile_" + part)()
children = []
if os.path.exists(f"/proc/{os.getpid()}/task"):
    for task in os.listdir(f"/proc/{os.getpid()}/task"):
        with open(f"/proc/{os.getpid()}/task/{task}/children") as fh:
            children += fh.read().split()
print(json.dumps({"compiled": compiled, "children": children}))
"""


def child(what: str, cache: Path, scope: str = "top") -> subprocess.Popen:
    """Start CHILD with its own numba cache folder and the helper allowed."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(cache), "CTRSIM_PARALLEL_COMPILE": "1"}
    return subprocess.Popen([sys.executable, "-c", CHILD, what, scope], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)  # fmt: skip


def report(process: subprocess.Popen) -> tuple[dict, str]:
    """What a CHILD printed, once it has finished: its JSON line, and its stderr."""
    out, err = process.communicate(timeout=600)
    assert process.returncode == 0, err
    return json.loads(out.strip().splitlines()[-1]), err


def test_first_run_fills_the_cache_so_builtins_then_compile_nothing(tmp_path: Path) -> None:
    """On an empty cache ensure_compiled() leaves every kernel the built-in scenarios use
    (both replan policies) in the cache under the key a call looks up: a later process
    running them compiles nothing. With two cores the helper compiled the planner and
    this process the step; it says so once on stderr; no process is left behind. The
    radio's kernels (SPEC R29) are not compiled: no built-in has a [comms] table."""
    first, err = report(child("ensure", tmp_path, "all"))
    top = {name for name, _ in first["compiled"]}
    assert "ctrsim.engine.stepper.run_steps" in top
    assert not {name for name in top if name.startswith("ctrsim.links.radio.")}
    if warmup.available_cores() > 1:
        assert "ctrsim.planning.plan._make_plan" not in top  # the helper's, loaded here
    assert err.count("compiling the numba kernels once") == 1
    assert first["children"] == []
    later, err = report(child("run", tmp_path))
    assert later["compiled"] == []
    assert "compiling" not in err


def compiled_together(first: str, second: str, cache: Path) -> list[set[str]]:
    """Two parts of warmup that run at once on a cold cache, each as it runs there (after
    the parts that come before it, unrecorded): the kernels each compiles."""
    a, _ = report(child(first, cache / "a", "all"))
    b, _ = report(child(second, cache / "b", "all"))
    return [{f"{name} {args}" for name, args in part["compiled"]} for part in (a, b)]


@pytest.mark.parametrize(
    ("first", "second"),
    [("plant,laws,bookkeeping", "sensing"), ("sensing|step", "sensing|planner")],
    ids=["while-the-helper-compiles-sensing", "while-the-helper-compiles-the-planner"],
)
def test_the_two_processes_never_compile_one_kernel_under_two_signatures(
    first: str, second: str, tmp_path: Path
) -> None:
    """This process and the helper, in each stretch of time they run at once: a kernel
    both compile (the supercover ones) has the same single signature in both, so they can
    never write two signatures of it into one numba cache index at once."""
    mine, helpers = compiled_together(first, second, tmp_path)
    assert mine and helpers
    names = [{entry.partition(" ")[0] for entry in part} for part in (mine, helpers)]
    for name in names[0] & names[1]:
        ours = {e for e in mine if e.startswith(name + " ")}
        theirs = {e for e in helpers if e.startswith(name + " ")}
        assert ours == theirs and len(ours) == 1, (name, ours, theirs)


def test_the_warmup_command_compiles_everything(tmp_path: Path) -> None:
    """`ctrsim warmup` on an empty cache: afterwards the built-ins compile nothing, nor
    a run with a radio (SPEC R29)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path)}
    done = subprocess.run([sys.executable, "-m", "ctrsim", "warmup"], env=env, text=True,
                          capture_output=True, timeout=600)  # fmt: skip
    assert done.returncode == 0 and "kernels compiled" in done.stdout
    later, _ = report(child("run", tmp_path))
    assert later["compiled"] == []
    radio, _ = report(child("run-comms", tmp_path))
    assert radio["compiled"] == []


@pytest.fixture
def fresh(monkeypatch: pytest.MonkeyPatch) -> list[str]:
    """ensure_compiled() as in a new process on a cold cache, its parts recorded instead
    of run."""
    calls: list[str] = []
    monkeypatch.setattr(warmup, "_done", False)
    monkeypatch.setattr(warmup, "_compiles", lambda action: calls.append("plant") or True)
    for part in ("laws", "bookkeeping", "step", "sensing", "planner"):
        monkeypatch.setattr(warmup, f"compile_{part}", lambda part=part: calls.append(part))
    monkeypatch.setattr(warmup, "available_cores", lambda: 2)
    return calls


EVERY_PART = ["plant", "laws", "bookkeeping", "step", "sensing", "planner"]


def sleeper(seconds: float) -> subprocess.Popen:
    """A stand-in helper that takes its time (and prints nothing)."""
    return subprocess.Popen([sys.executable, "-c", f"import time; time.sleep({seconds})"],
                            stdout=subprocess.PIPE)  # fmt: skip


def test_falls_back_to_this_process_when_no_helper_starts(
    fresh: list[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """No helper (it failed to start): this process compiles every part, once."""
    monkeypatch.setattr(warmup, "_start_helper", lambda code: None)
    warmup.ensure_compiled()
    warmup.ensure_compiled()
    assert fresh == EVERY_PART


def test_a_warm_cache_starts_no_helper_and_loads_the_step(monkeypatch: pytest.MonkeyPatch) -> None:
    """The smallest kernel loaded from the cache: no helper, the step loaded, the kernels
    called from Python left to load when first called."""
    calls: list[str] = []
    monkeypatch.setattr(warmup, "_done", False)
    monkeypatch.setattr(warmup, "_compiles", lambda action: False)
    for part in ("laws", "bookkeeping", "step", "sensing", "planner"):
        monkeypatch.setattr(warmup, f"compile_{part}", lambda part=part: calls.append(part))
    monkeypatch.setattr(warmup, "_start_helper", lambda code: pytest.fail("a helper started"))
    warmup.ensure_compiled()
    assert calls == ["step"]


def test_a_helper_past_its_time_is_killed_and_its_half_compiled_here(
    fresh: list[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """A helper that neither signals nor ends within _HELPER_TIMEOUT is killed and
    reaped, and its half is compiled here."""
    helpers: list[subprocess.Popen] = []
    monkeypatch.setattr(warmup, "_HELPER_TIMEOUT", 0.2)
    monkeypatch.setattr(warmup, "_start_helper", lambda code: helpers.append(sleeper(60)) or
                        helpers[-1])  # fmt: skip
    warmup.ensure_compiled()
    assert fresh == EVERY_PART
    assert helpers[0].poll() is not None


def test_the_helper_is_stopped_when_this_process_is_interrupted(
    fresh: list[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """Ctrl-C while this process compiles: the helper is killed, nothing is marked done."""
    helpers: list[subprocess.Popen] = []
    monkeypatch.setattr(warmup, "_start_helper", lambda code: helpers.append(sleeper(60)) or
                        helpers[-1])  # fmt: skip

    def interrupted() -> None:
        raise KeyboardInterrupt

    monkeypatch.setattr(warmup, "compile_laws", interrupted)
    with pytest.raises(KeyboardInterrupt):
        warmup.ensure_compiled()
    assert helpers[0].poll() is not None
    assert not warmup._done


def test_helpers_off_compile_everything_here(
    fresh: list[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    """CTRSIM_PARALLEL_COMPILE=0: no helper is started."""
    monkeypatch.setenv("CTRSIM_PARALLEL_COMPILE", "0")
    monkeypatch.setattr(warmup, "_start_helper", lambda code: pytest.fail("a helper started"))
    warmup.ensure_compiled()
    assert fresh == EVERY_PART


KILLED_PARENT = """
import os, signal, sys
from ctrsim.engine.warmup import _start_helper
helper = _start_helper("import time; time.sleep(120)")
print(helper.pid, flush=True)
os.kill(os.getpid(), signal.SIGKILL)
"""


def _alive(pid: int) -> bool:
    """Is pid a process that has not ended (a zombie counts as ended)?"""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc (Linux)")
def test_the_compiling_helper_ends_when_its_parent_is_killed() -> None:
    """kill -9 of a process while its helper compiles: the helper does not live on (it
    would for up to its timeout, holding a core)."""
    done = subprocess.run([sys.executable, "-c", KILLED_PARENT], capture_output=True,
                          text=True, timeout=60)  # fmt: skip
    assert done.returncode == -9
    pid = int(done.stdout.split()[0])
    deadline = time.monotonic() + 20.0
    while _alive(pid) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not _alive(pid)


def test_the_first_run_says_how_long_it_will_take_from_its_first_compile(capsys) -> None:
    """The cold-cache line scales the plant stage's measured compile time (not a fixed
    figure) by the ratio measured for a whole first run."""
    from ctrsim.engine.warmup import REST_PER_PLANT, _announce

    _announce(2.0, True)
    _announce(6.0, False)
    first, second = capsys.readouterr().err.splitlines()
    assert f"about {2.0 * REST_PER_PLANT[True]:.0f} s more on this machine" in first
    assert f"about {6.0 * REST_PER_PLANT[False]:.0f} s more" in second
    assert "took 6.0 s" in second
