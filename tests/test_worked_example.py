"""The docs' worked example of adding a formation law (docs/dev/extending.md):
its module and its registry line, applied to a copy of the package, run as the page
says (one new module, one registry line, nothing else edited)."""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
PAGE = ROOT / "docs" / "dev" / "extending.md"

pytestmark = pytest.mark.slow  # the copy compiles every kernel afresh (its own cache)

CHECKS = """
import json, sys
import ctrsim
from ctrsim.scenario import with_overrides
s = ctrsim.load_scenario("paper-fig1")
out = {"file": ctrsim.__file__, "problems": []}
for changes in ({"formation.law": "orbit", "formation.orbit_radius": -1.0},
                {"formation.law": "phase-lock", "formation.orbit_radius": 15.0},
                {"formation.law": "orbit", "formation.orbit_radius": "wide"}):
    try:
        with_overrides(s, changes)
    except ctrsim.ScenarioError as exc:
        out["problems"].append(exc.problems)
print(json.dumps(out))
"""


def _blocks(kind: str) -> list[str]:
    """The page's fenced code blocks of one language, in order."""
    return re.findall(rf"```{kind}\n(.*?)```", PAGE.read_text(encoding="utf-8"), re.S)


def _copy_with_the_example(tmp: Path) -> Path:
    """A copy of src/ctrsim with the page's module and registry line; its src folder."""
    src = tmp / "src"
    shutil.copytree(ROOT / "src" / "ctrsim", src / "ctrsim",
                    ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
    module, line = _blocks("python")[:2]
    (src / "ctrsim" / "control" / "orbit.py").write_text(module, encoding="utf-8")
    registry = src / "ctrsim" / "registry.py"
    text = registry.read_text(encoding="utf-8")
    laws = re.compile(r"^LAWS: .*$", re.M)
    assert laws.search(text), "registry.py has no LAWS line to replace"
    text = laws.sub(line.strip(), text).replace(
        "from .control import paper, phase_lock", "from .control import orbit, paper, phase_lock"
    )
    registry.write_text(text, encoding="utf-8")
    return src


def test_the_worked_example_law_runs_as_the_page_says(tmp_path) -> None:
    """The copy validates the law's key (its bound, its type, its owner), and `ctrsim run`
    with the page's command flies every agent into phase 2 and round the target
    clockwise at formation.orbit_radius."""
    src = _copy_with_the_example(tmp_path)
    env = {**os.environ, "PYTHONPATH": str(src), "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    checked = subprocess.run([sys.executable, "-c", CHECKS], capture_output=True, text=True,
                             env=env, timeout=600, check=True)  # fmt: skip
    found = json.loads(checked.stdout)
    assert found["file"].startswith(str(src))
    bound, owner, kind = found["problems"]
    assert any("formation.orbit_radius = -1 must exceed R_min = 0 m" in p for p in bound)
    assert any('only meaningful with formation.law = "orbit"' in p for p in owner)
    assert any("formation.orbit_radius = 'wide' must be a number" in p for p in kind)

    command = _blocks("bash")[0].split()
    assert command[:3] == ["ctrsim", "run", "paper-fig1"]
    out = tmp_path / "run"
    run = subprocess.run([sys.executable, "-m", "ctrsim", *command[1:], "--set", "sim.t_max=500",
                          "--out", str(out)], capture_output=True, text=True, env=env,
                         timeout=900)  # fmt: skip
    assert run.returncode == 0, run.stderr[-2000:]
    with np.load(out / "trajectory.npz") as data:
        positions, phase = data["positions"], data["phase"]
    target = np.array([150.0, 150.0])  # paper-fig1's
    assert (phase[-1] == 2).all()
    last = positions[-200:] - target  # the last 20 s
    assert np.abs(np.hypot(last[..., 0], last[..., 1]) - 15.0).max() < 1.0  # eps_g = 1
    step = np.diff(last, axis=0)
    turning = last[:-1, :, 0] * step[..., 1] - last[:-1, :, 1] * step[..., 0]
    assert (turning < 0).all()  # clockwise about the target
