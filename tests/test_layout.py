"""The module layout: sizes of modules and functions, numba-free modules, viz imports."""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src" / "ctrsim"
MAX_MODULE_LINES = 400
MAX_FUNCTION_LINES = 60  # from the def line to the last line, docstring included

# Functions allowed over MAX_FUNCTION_LINES, as "ctrsim/PATH:QUALNAME": the compiled step
# itself, whose stages read as named calls.
LONG_FUNCTIONS = {"ctrsim/stepper.py:run_steps"}

MODULES = sorted(SRC.rglob("*.py"))


def _functions(tree: ast.AST, prefix: str = "") -> list[tuple[str, int]]:
    """(qualified name, lines) of every function and method, nested ones included."""
    out = []
    for node in ast.iter_child_nodes(tree):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            name = prefix + node.name
            if not isinstance(node, ast.ClassDef):
                out.append((name, node.end_lineno - node.lineno + 1))
            out += _functions(node, name + ".")
        else:
            out += _functions(node, prefix)
    return out


@pytest.mark.parametrize("path", MODULES, ids=lambda p: p.relative_to(SRC).as_posix())
def test_module_and_function_sizes(path: Path) -> None:
    """No module over 400 lines; no function over 60 but those of LONG_FUNCTIONS."""
    text = path.read_text(encoding="utf-8")
    key = f"ctrsim/{path.relative_to(SRC).as_posix()}"
    assert len(text.splitlines()) <= MAX_MODULE_LINES, f"{key}: {len(text.splitlines())} lines"
    long = [f"{key}:{name} ({lines} lines)" for name, lines in _functions(ast.parse(text))
            if lines > MAX_FUNCTION_LINES and f"{key}:{name}" not in LONG_FUNCTIONS]  # fmt: skip
    assert long == []


def test_the_size_checks_see_every_module() -> None:
    """The exceptions name real files, and the walk finds the package's modules."""
    assert all((SRC.parent / key.partition(":")[0]).is_file() for key in LONG_FUNCTIONS)
    assert SRC / "scenario" / "model.py" in MODULES and SRC / "viz" / "plot.py" in MODULES


NUMBA_FREE = [
    "ctrsim.metrics",
    "ctrsim.world",
    *sorted(f"ctrsim.viz.{p.stem}" for p in (SRC / "viz").glob("*.py") if p.stem != "__init__"),
]

# Imports one module as if ctrsim/__init__.py were empty, then reports whether numba and
# which ctrsim modules got loaded.
_PROBE = """
import importlib, importlib.util, json, sys
package = importlib.util.module_from_spec(importlib.util.find_spec("ctrsim"))
sys.modules["ctrsim"] = package  # the package, its __init__ not run
importlib.import_module(sys.argv[1])
print(json.dumps({"numba": "numba" in sys.modules,
                  "ctrsim": sorted(m for m in sys.modules if m.startswith("ctrsim."))}))
"""


def _imports(module: str) -> dict:
    """What importing module in a fresh interpreter loads (ctrsim/__init__.py not run)."""
    out = subprocess.run([sys.executable, "-c", _PROBE, module], capture_output=True,
                         text=True, check=True)  # fmt: skip
    return json.loads(out.stdout)


@pytest.mark.parametrize("module", NUMBA_FREE)
def test_module_does_not_import_numba(module: str) -> None:
    """metrics, world and the viz modules load no numba, directly or through what they import.

    `import ctrsim.X` runs ctrsim/__init__.py first, which imports ctrsim.sim (for
    ctrsim.simulate) and so numba: checked that way, numba would always be loaded. The
    probe therefore makes the ctrsim package without running its __init__ and imports the
    module in a fresh interpreter: what is loaded then is the module's own import closure
    at import time (imports inside functions, e.g. matplotlib or ctrsim.sim, run later).
    A module-level import of gridmap, planning, control, stepper, sim, geometry, warmup or
    the sweep runners, direct or indirect, fails this test.
    """
    found = _imports(module)
    assert not found["numba"], f"{module} imports numba through: {found['ctrsim']}"


def test_the_probe_sees_numba_where_it_is() -> None:
    """The probe is not blind: gridmap imports numba (its kernels are njit functions)."""
    assert _imports("ctrsim.gridmap")["numba"]


@pytest.mark.parametrize("path", sorted((SRC / "viz").glob("*.py")), ids=lambda p: p.name)
def test_viz_module_imports_no_private_name(path: Path) -> None:
    """The viz modules share ctrsim.viz.style, not each other's (or anyone's) private names."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    private = [f"from {'.' * node.level}{node.module or ''} import {alias.name}"
               for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)
               and node.module != "__future__"
               for alias in node.names if alias.name.startswith("_")]  # fmt: skip
    assert private == []
