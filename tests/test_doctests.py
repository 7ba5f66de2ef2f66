"""The examples in the public API's docstrings run, and say what they print.

doctest's finder runs over the public objects themselves (and the methods of the public
classes), not over every module: some modules need extras, and those objects are
skipped, with the reason, when their extra is missing. The README's Python example runs
too, in a temporary folder."""

from __future__ import annotations

import dataclasses
import doctest
import importlib
import importlib.util
import inspect
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

# (dotted name, the extra its module needs or None)
PUBLIC = [
    ("ctrsim.load_scenario", None),
    ("ctrsim.loads_scenario", None),
    ("ctrsim.builtin_names", None),
    ("ctrsim.scenario.with_overrides", None),
    ("ctrsim.simulate", None),
    ("ctrsim.Simulation", None),
    ("ctrsim.Result", None),
    ("ctrsim.Scenario", None),
    ("ctrsim.ScenarioError", None),
    ("ctrsim.generate.random_scenario", None),
    ("ctrsim.sweep.sweep_from_dict", None),
    ("ctrsim.sweep.run_sweep", None),
    ("ctrsim.env.parallel_env", "pettingzoo"),
    ("ctrsim.env.paper_policy", "pettingzoo"),
    ("ctrsim.geo.run_geojson", "pymap3d"),
    ("ctrsim.geo.geodetic", "pymap3d"),
    ("ctrsim.mavlink.fly", "pymavlink"),
    ("ctrsim.viz.plot.trajectory_figure", None),
]
# the entry points whose docstring must show an example
WITH_EXAMPLES = [name for name, _ in PUBLIC]


def _resolve(dotted: str):
    module, _, name = dotted.rpartition(".")
    try:
        return getattr(importlib.import_module(module), name)
    except (ImportError, AttributeError):
        return getattr(importlib.import_module(dotted.rsplit(".", 2)[0]), module.split(".")[-1])


def _skip_without(extra: str | None) -> None:
    if extra is not None and importlib.util.find_spec(extra) is None:
        pytest.skip(f"{extra} is not installed (an extra of ctrsim)")


def _tests(dotted: str) -> list[doctest.DocTest]:
    obj = _resolve(dotted)
    finder = doctest.DocTestFinder(recurse=True, exclude_empty=True)
    return [t for t in finder.find(obj, dotted, globs={}) if t.examples]


@pytest.mark.parametrize(("dotted", "extra"), PUBLIC)
def test_docstring_examples_run(dotted, extra, tmp_path, monkeypatch):
    _skip_without(extra)
    monkeypatch.chdir(tmp_path)  # an example that writes, writes here
    tests = _tests(dotted)
    assert tests, f"{dotted} has no example in its docstring"
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    for test in tests:
        runner.run(test)
    outcome = runner.summarize(verbose=False)
    assert outcome.failed == 0, f"{outcome.failed} of {outcome.attempted} examples failed"
    assert outcome.attempted > 0


@pytest.mark.parametrize(("dotted", "extra"), PUBLIC)
def test_docstrings_have_numpydoc_sections(dotted, extra):
    _skip_without(extra)
    obj = _resolve(dotted)
    doc = obj.__doc__ or ""
    sections = set(re.findall(r"^\s*(\w[\w ]*)\n\s*-{3,}\s*$", doc, re.M))
    assert "Examples" in sections, dotted
    takes = [p for p in inspect.signature(obj).parameters if p not in ("self", "args", "kwargs")]
    if takes:  # a dataclass documents its fields as Attributes
        fields_shown = dataclasses.is_dataclass(obj) and "Attributes" in sections
        assert "Parameters" in sections or fields_shown, dotted
    if callable(obj) and not isinstance(obj, type):
        assert "Returns" in sections, dotted


def test_the_doctests_can_fail():
    """A wrong expected output is reported: the runner above is not vacuous."""
    parser = doctest.DocTestParser()
    test = parser.get_doctest(">>> 1 + 1\n3\n", {}, "wrong", None, 0)
    runner = doctest.DocTestRunner()
    runner.run(test, out=lambda _: None)
    assert runner.summarize(verbose=False).failed == 1


def test_the_readme_python_example_runs(tmp_path, monkeypatch):
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, re.S)
    assert blocks, "the README shows a Python example"
    monkeypatch.chdir(tmp_path)  # it saves runs/fig1
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, "README.md", "exec"), namespace)
    assert namespace["result"].metrics()["formation_reached"] is True
    assert (tmp_path / "runs" / "fig1" / "metrics.json").is_file()
    assert namespace["sim"].t >= 120.0
