"""Fuzzing the scenario files: the built-in scenarios, and four with the features none
of them has (FEATURES: sensing, hybrid planning, a radio, obstacles on the Earth),
mutated (wrong types, deleted keys, extreme and non-finite numbers, huge and tiny
sizes, nesting, truncated text). `ctrsim validate` exits 0 or 2 and never raises; what
validates runs (for at most MAX_STEPS steps, to keep CI fast) without an error and with
finite positions; no valid point-model scenario with exact sensing puts an agent inside
an obstacle unless it was warned that an obstacle meets B(p_g, D), where phase 2 does
not avoid obstacles (SPEC R14), and no hybrid-planned one that validates without any
warning does (SPEC R25's safety).

Hypothesis runs derandomized (a fixed seed) with a bounded number of examples and no
example database, so every CI run tries the same scenarios. A longer campaign:
CTRSIM_FUZZ_EXAMPLES=20000 (and CTRSIM_FUZZ_RANDOM=1 for fresh draws).
"""

from __future__ import annotations

import contextlib
import copy
import io
import math
import os
import tomllib
import warnings
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import ctrsim
from ctrsim.cli.main import main
from ctrsim.scenario import builtin_names, with_overrides
from ctrsim.scenario.reader import dump_toml, read_toml_source

MAX_STEPS = 3000
# the features no built-in has, each added to one: imperfect sensing (SPEC R22), hybrid
# planning (R25, R25b), a radio (R29) and obstacles on the Earth (R23)
FEATURES = {
    "paper-fig1+sensing": ("paper-fig1", {"sensing": {
        "position_noise": 0.3, "own_position_noise": 0.3, "miss_probability": 0.1,
        "agent_miss_probability": 0.1}}),
    "fixed-wing-fig1+hybrid": ("fixed-wing-fig1", {"planning": {"method": "hybrid"}}),
    "paper-fig1+comms": ("paper-fig1", {"comms": {
        "range": 40.0, "loss": 0.3, "burst": 4.0, "latency": 0.5, "jitter": 0.2,
        "rate": 5.0}}),
    "paper-fig1+geo": ("paper-fig1", {"world": {"geo_origin": [47.397, 8.546, 488.0]},
                                      "obstacles": [{"corner_geo": [47.3975, 8.5465],
                                                     "size": [30.0, 20.0]}]}),
}  # fmt: skip


def _with(base: str, extra: dict) -> dict:
    """Built-in base's data with extra's tables merged in (its obstacles appended)."""
    data = tomllib.loads(read_toml_source(base, "scenarios")[0].decode())
    for key, value in extra.items():
        if key == "obstacles":
            data["obstacles"] = [*data.get("obstacles", []), *value]
        else:
            data[key] = {**data.get(key, {}), **value}
    return data


TEXTS = {name: read_toml_source(name, "scenarios")[0].decode() for name in builtin_names()}
TEXTS |= {name: dump_toml(_with(*spec)) for name, spec in FEATURES.items()}
BUILTIN = {name: tomllib.loads(text) for name, text in TEXTS.items()}
EXAMPLES = int(os.environ.get("CTRSIM_FUZZ_EXAMPLES", "500"))  # more: a longer campaign
FUZZ = settings(max_examples=EXAMPLES, derandomize=os.environ.get("CTRSIM_FUZZ_RANDOM") is None,
                database=None, deadline=None, suppress_health_check=list(HealthCheck))  # fmt: skip

EXTREMES = [0.0, -0.0, 5e-324, 1e-300, 1e-9, 1e-6, 0.05, 1e6, 1e19, 1e300, 1e308, -1.0,
            math.nan, math.inf, -math.inf, 2**63, -(2**63), 2**70]  # fmt: skip
SCALES = [1e-9, 1e-3, 0.1, 0.5, 0.99, 1.01, 2.0, 10.0, 1e3, 1e9]
SCALARS = st.one_of(
    st.sampled_from(EXTREMES),
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(min_value=-(2**70), max_value=2**70),
    st.booleans(),
    st.text(alphabet=st.characters(codec="utf-8"), max_size=12),
)
VALUES = st.recursive(SCALARS, lambda inner: st.lists(inner, max_size=4), max_leaves=12)


def leaf_paths(data: Any, path: tuple = ()) -> list[tuple]:
    """Every key path into data (tables, arrays and the values in them)."""
    out = [path] if path else []
    if isinstance(data, dict):
        for k, v in data.items():
            out.extend(leaf_paths(v, (*path, k)))
    elif isinstance(data, list):
        for k, v in enumerate(data):
            out.extend(leaf_paths(v, (*path, k)))
    return out


def _parent(data: Any, path: tuple) -> Any:
    for k in path[:-1]:
        data = data[k]
    return data


def _scaled(value: Any, factor: float) -> Any:
    """value (a number, or numbers nested in lists) times factor."""
    if isinstance(value, list):
        return [_scaled(v, factor) for v in value]
    if isinstance(value, int | float) and not isinstance(value, bool):
        return value * factor
    return value


def mutate(data: dict, op: str, path: tuple, value: Any, factor: float) -> None:
    """Apply one mutation to data in place."""
    parent, key = _parent(data, path), path[-1]
    if op == "delete":
        del parent[key]
    elif op == "scale":
        parent[key] = _scaled(parent[key], factor)
    elif op == "nest":
        parent[key] = [parent[key]] if not isinstance(parent[key], dict) else parent[key]
    elif isinstance(parent, dict) or not isinstance(value, dict):
        parent[key] = value
    if op == "unknown" and isinstance(parent, dict):
        parent[f"{key}_extra"] = value


@st.composite
def mutated_scenarios(draw: Any) -> str:
    """A built-in scenario's TOML text with one to three mutations, sometimes truncated."""
    name = draw(st.sampled_from(sorted(BUILTIN)))
    data = copy.deepcopy(BUILTIN[name])
    for _ in range(draw(st.sampled_from([1, 1, 1, 2, 3]))):
        paths = leaf_paths(data)
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        op = draw(st.sampled_from(["delete", "set", "nest", "unknown", *["scale"] * 6]))
        mutate(data, op, path, draw(VALUES), draw(st.sampled_from(SCALES)))
    try:
        text = dump_toml(data)
    except TypeError:  # a table where the writer takes only values: write the built-in
        text = TEXTS[name]
    if draw(st.booleans()) and draw(st.booleans()):
        text = text[: draw(st.integers(0, len(text)))]
    return text


def _validate(path: Path) -> tuple[int, str]:
    """ctrsim validate PATH in this process: its exit code and what it printed."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(["validate", str(path)])
    return code, out.getvalue() + err.getvalue()


@pytest.mark.slow  # a campaign of runs: with the end-to-end runs, not in the fast default
@FUZZ
@given(text=mutated_scenarios())
def test_mutated_scenarios_validate_cleanly_and_valid_ones_run_safely(text: str, tmp_path_factory):
    """validate: 0 or 2, never an exception; a valid one runs without an error event, with
    finite positions and, where the module's docstring says, no step inside an
    obstacle."""
    path = tmp_path_factory.mktemp("fuzz") / "scenario.toml"
    path.write_text(text, encoding="utf-8")
    code, printed = _validate(path)
    assert code in (0, 2), printed
    assert "Traceback" not in printed
    event(f"validate exit {code}")
    if code != 0:
        return
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", ctrsim.ScenarioWarning)
        s = ctrsim.load_scenario(path)
        if s.steps > MAX_STEPS:
            s = with_overrides(s, {"sim.t_max": MAX_STEPS * s.sim.dt})
    near_target = any("phase 2 does not avoid obstacles" in str(w.message) for w in caught)
    result = ctrsim.simulate(s)
    inside = result.metrics()["steps_inside_obstacle"]
    event(f"ran; near target {near_target}; inside {inside > 0}")
    assert result.events_of("error") == []
    assert np.isfinite(result.positions).all()
    guaranteed = (s.vehicle.model == "point" and not s.noisy) or s.planning.method == "hybrid"
    if guaranteed and not (near_target if s.vehicle.model == "point" else caught):
        assert inside == 0, text  # the point model's guarantee, and hybrid plans' (R25)
