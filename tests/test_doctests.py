"""The examples in the public API's docstrings run, and say what they print.

doctest's finder runs over the public objects themselves (and the methods of the public
classes), not over every module: some modules need extras, and those objects are
skipped, with the reason, when their extra is missing. The API pages' own examples and
the README's Python example run too, in a temporary folder."""

from __future__ import annotations

import doctest
import importlib
import importlib.util
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

# dotted name -> (the extra its module needs or None, the numpydoc sections its docstring
# has). A few entry points keep a compact docstring (prose, and an example where the
# module's size limits of tests/test_layout.py allow one): their sections are fewer.
FULL = {"Parameters", "Returns", "Raises", "Examples"}
PUBLIC = {
    "ctrsim.load_scenario": (None, FULL),
    "ctrsim.loads_scenario": (None, FULL),
    "ctrsim.builtin_names": (None, {"Returns", "Examples"}),
    "ctrsim.scenario.with_overrides": (None, FULL),
    "ctrsim.simulate": (None, FULL),
    "ctrsim.Simulation": (None, {"Parameters", "Examples"}),
    "ctrsim.Result": (None, {"Attributes", "Examples"}),
    "ctrsim.Result.save": (None, {"Parameters", "Returns", "Examples"}),
    "ctrsim.Result.load": (None, {"Parameters", "Returns", "Raises"}),
    "ctrsim.Scenario": (None, {"Attributes", "Examples"}),
    "ctrsim.ScenarioError": (None, {"Parameters", "Attributes", "Examples"}),
    "ctrsim.generate.random_scenario": (None, FULL),
    "ctrsim.sweep.sweep_from_dict": (None, FULL),
    "ctrsim.sweep.run_sweep": (None, {"Examples"}),
    "ctrsim.env.parallel_env": ("pettingzoo", FULL),
    "ctrsim.env.paper_policy": ("pettingzoo", FULL),
    "ctrsim.env.EnvOptions": ("pettingzoo", {"Attributes"}),
    "ctrsim.geo.geojson.run_geojson": ("pymap3d", {"Parameters", "Returns", "Examples"}),
    "ctrsim.geo.frames.geodetic": ("pymap3d", FULL),
    "ctrsim.geo.frames.ned": (None, {"Parameters", "Returns", "Examples"}),
    "ctrsim.viz.plot.trajectory_figure": (None, {"Parameters", "Returns", "Examples"}),
}
# the API pages' own examples (reStructuredText doctest blocks), with the extra they need
PAGES = {"docs/api/bridge.rst": "pymavlink"}
WITH_EXAMPLES = sorted(name for name, (_, sections) in PUBLIC.items() if "Examples" in sections)
FLAGS = doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE


def _resolve(dotted: str):
    """The object of a dotted name: a module attribute, or a class attribute."""
    module, _, name = dotted.rpartition(".")
    try:
        return getattr(importlib.import_module(module), name)
    except ModuleNotFoundError:
        owner, _, cls = module.rpartition(".")
        return getattr(getattr(importlib.import_module(owner), cls), name)


def _skip_without(extra: str | None) -> None:
    if extra is not None and importlib.util.find_spec(extra) is None:
        pytest.skip(f"{extra} is not installed (an extra of ctrsim)")


@pytest.mark.parametrize("dotted", WITH_EXAMPLES)
def test_docstring_examples_run(dotted, tmp_path, monkeypatch):
    _skip_without(PUBLIC[dotted][0])
    monkeypatch.chdir(tmp_path)  # an example that writes, writes here
    finder = doctest.DocTestFinder(recurse=True, exclude_empty=True)
    tests = [t for t in finder.find(_resolve(dotted), dotted, globs={}) if t.examples]
    assert tests, f"{dotted} has no example in its docstring"
    runner = doctest.DocTestRunner(optionflags=FLAGS)
    for test in tests:
        runner.run(test)
    outcome = runner.summarize(verbose=False)
    assert outcome.failed == 0, f"{outcome.failed} of {outcome.attempted} examples failed"
    assert outcome.attempted > 0


@pytest.mark.parametrize("dotted", sorted(PUBLIC))
def test_docstrings_have_numpydoc_sections(dotted):
    extra, expected = PUBLIC[dotted]
    _skip_without(extra)
    doc = _resolve(dotted).__doc__ or ""
    sections = set(re.findall(r"^\s*(\w[\w ]*)\n\s*-{3,}\s*$", doc, re.M))
    assert expected <= sections, f"{dotted}: {sorted(expected - sections)} missing"


@pytest.mark.parametrize("page", sorted(PAGES))
def test_api_page_examples_run(page, tmp_path, monkeypatch):
    _skip_without(PAGES[page])
    monkeypatch.chdir(tmp_path)
    outcome = doctest.testfile(str(ROOT / page), module_relative=False, optionflags=FLAGS)
    assert outcome.attempted > 0
    assert outcome.failed == 0, outcome


def test_the_doctests_can_fail():
    """A wrong expected output is reported: the runner above is not vacuous."""
    test = doctest.DocTestParser().get_doctest(">>> 1 + 1\n3\n", {}, "wrong", None, 0)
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
