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
LONG_FUNCTIONS = {"ctrsim/engine/stepper.py:run_steps"}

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
    "ctrsim.results.metrics",
    "ctrsim.scenario.world",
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

    `import ctrsim.X` runs ctrsim/__init__.py first, which imports ctrsim.engine.run (for
    ctrsim.simulate) and so numba: checked that way, numba would always be loaded. The
    probe therefore makes the ctrsim package without running its __init__ and imports the
    module in a fresh interpreter: what is loaded then is the module's own import closure
    at import time (imports inside functions, e.g. matplotlib or ctrsim.engine.run, run later).
    A module-level import of gridmap, planning, control, stepper, sim, geometry, warmup or
    the sweep runners, direct or indirect, fails this test.
    """
    found = _imports(module)
    assert not found["numba"], f"{module} imports numba through: {found['ctrsim']}"


def test_the_probe_sees_numba_where_it_is() -> None:
    """The probe is not blind: gridmap imports numba (its kernels are njit functions)."""
    assert _imports("ctrsim.engine.gridmap")["numba"]


@pytest.mark.parametrize("path", sorted((SRC / "viz").glob("*.py")), ids=lambda p: p.name)
def test_viz_module_imports_no_private_name(path: Path) -> None:
    """The viz modules share ctrsim.viz.style, not each other's (or anyone's) private names."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    private = [f"from {'.' * node.level}{node.module or ''} import {alias.name}"
               for node in ast.walk(tree) if isinstance(node, ast.ImportFrom)
               and node.module != "__future__"
               for alias in node.names if alias.name.startswith("_")]  # fmt: skip
    assert private == []


def _import_graph() -> dict[str, set[str]]:
    """Every ctrsim module's imports of other ctrsim modules: module level and inside
    functions alike (those run later, but they are dependencies all the same), but not
    the ones under `if TYPE_CHECKING:`, which never run. Importing ctrsim.a.b.c runs the
    __init__ of ctrsim.a and ctrsim.a.b first, so it counts as importing those too, but
    for the packages the importer itself is in (they are running already) and the root
    (it runs before anything)."""
    names = {}
    for path in MODULES:
        parts = list(path.relative_to(SRC.parent).with_suffix("").parts)
        package = path.name == "__init__.py"
        names[".".join(parts[:-1] if package else parts)] = (path, package)
    graph: dict[str, set[str]] = {}
    for name, (path, package) in names.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        hidden = {id(n) for node in ast.walk(tree) if isinstance(node, ast.If)
                  and "TYPE_CHECKING" in ast.unparse(node.test)
                  for body in node.body for n in ast.walk(body)}  # fmt: skip
        home = name if package else name.rpartition(".")[0]
        found = set()
        for node in ast.walk(tree):
            if id(node) in hidden:
                continue
            if isinstance(node, ast.ImportFrom):
                base = home.split(".")[: len(home.split(".")) - node.level + 1]
                target = ".".join([*base, node.module] if node.level and node.module else base
                                  ) if node.level else (node.module or "")  # fmt: skip
                found |= {f"{target}.{a.name}" if f"{target}.{a.name}" in names else target
                          for a in node.names}  # fmt: skip
            elif isinstance(node, ast.Import):
                found |= {a.name for a in node.names}
        found |= {".".join(m.split(".")[:k]) for m in found for k in range(2, m.count(".") + 1)
                  if not name.startswith(".".join(m.split(".")[:k]) + ".")}  # fmt: skip
        graph[name] = {m for m in found if m in names and m != name}
    return graph


def _cycle(graph: dict[str, set[str]]) -> list[str]:
    """One import circle of graph (a list of modules, the first repeated at the end), or
    [] when there is none."""
    state: dict[str, int] = {}  # 1: on the path being walked, 2: done
    path: list[str] = []

    def walk(module: str) -> list[str]:
        state[module] = 1
        path.append(module)
        for nxt in sorted(graph[module]):
            if state.get(nxt) == 1:
                return [*path[path.index(nxt) :], nxt]
            if nxt not in state and (found := walk(nxt)):
                return found
        state[module] = 2
        path.pop()
        return []

    for module in sorted(graph):
        if module not in state and (found := walk(module)):
            return found
    return []


def test_no_import_circle() -> None:
    """Data flows one way: no module imports itself again through others, counting the
    imports inside functions (DESIGN: the layout)."""
    assert _cycle(_import_graph()) == []


def test_the_circle_finder_finds_circles() -> None:
    """The finder is not blind: a planted circle a -> b -> c -> a is found."""
    assert _cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]
    graph = _import_graph()
    assert "ctrsim.engine.stepper" in graph["ctrsim.engine.run"]  # relative imports resolved


def test_the_package_root_holds_few_modules() -> None:
    """The root keeps the public API and a few leaf helpers; the rest lives in the
    sub-packages that show the architecture (engine, oracle, results, geo, bridge, cli, ...)."""
    root = sorted(p.name for p in SRC.glob("*.py"))
    assert len(root) <= 10, root


def test_help_imports_no_numba() -> None:
    """`ctrsim --help` answers without loading numba (nor the engine): the CLI's parser
    takes its choices from plain data."""
    probe = ("import sys\nfrom ctrsim.cli.main import main\n"
             "try:\n    main(['--help'])\nexcept SystemExit:\n    pass\n"
             "print('NUMBA' if 'numba' in sys.modules else 'FREE')")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True,
                         check=True)  # fmt: skip
    assert out.stdout.strip().endswith("FREE"), out.stdout[-300:]
