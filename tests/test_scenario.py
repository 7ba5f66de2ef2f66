"""Scenario files: loading, validation (SPEC section 6), round trips and overrides."""

from __future__ import annotations

import copy
import dataclasses
import math
import re
import tomllib
import warnings
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import ctrsim
from ctrsim.scenario import dump_toml, with_overrides
from texts import BASE_TOML

DELETE = object()  # sentinel value for _mutated: remove the key


@pytest.fixture
def base_text() -> str:
    """The valid base scenario as TOML text."""
    return BASE_TOML


@pytest.fixture
def base_data() -> dict[str, Any]:
    """The valid base scenario as parsed TOML data (a fresh copy per test)."""
    return tomllib.loads(BASE_TOML)


def _set_path(data: dict[str, Any], path: str, value: Any) -> None:
    """Set (or with DELETE remove) a dotted key such as "agents.starts.1" or "obstacles.0.kind"."""
    parts = path.split(".")
    node: Any = data
    for part in parts[:-1]:
        node = node[int(part)] if isinstance(node, list) else node[part]
    last = parts[-1]
    if isinstance(node, list):
        if value is DELETE:
            del node[int(last)]
        else:
            node[int(last)] = value
    elif value is DELETE:
        del node[last]
    else:
        node[last] = value


def _mutated(changes: dict[str, Any]) -> str:
    """The base scenario with dotted keys changed, written back to TOML."""
    data = copy.deepcopy(tomllib.loads(BASE_TOML))
    for path, value in changes.items():
        _set_path(data, path, value)
    return dump_toml(data)


def _problems(text: str) -> list[str]:
    """Load text expecting a ScenarioError (a ValueError); return its problem list."""
    with pytest.raises(ctrsim.ScenarioError) as info:
        ctrsim.loads_scenario(text)
    assert isinstance(info.value, ValueError)
    assert info.value.problems, "a ScenarioError must carry at least one problem"
    return info.value.problems


def _assert_reported(problems: list[str], *parts: str) -> None:
    """Some single problem message contains every part (case-insensitive)."""
    for message in problems:
        if all(part.lower() in message.lower() for part in parts):
            return
    raise AssertionError(f"no problem mentions all of {parts!r}; problems: {problems!r}")


def _load_quietly(text: str) -> ctrsim.Scenario:
    """Load a scenario, ignoring ScenarioWarning."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", ctrsim.ScenarioWarning)
        return ctrsim.loads_scenario(text)


# ------------------------------------------------------------------ the base is valid


def test_base_scenario_loads(base_text):
    """The base text loads into a Scenario with the values written in it."""
    s = ctrsim.loads_scenario(base_text)
    assert s.name == "base"
    assert s.world.origin == (0.0, 0.0)
    assert s.world.size == (100.0, 100.0)
    assert s.obstacles[0].corner == (40.0, 40.0)
    assert s.agents.starts == ((5.0, 5.0), (10.0, 5.0), (5.0, 10.0))
    assert s.sim.memory == "none"


def test_base_scenario_gives_no_warning(base_text):
    """The base scenario has no obstacle near the target, hence no ScenarioWarning."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", ctrsim.ScenarioWarning)
        ctrsim.loads_scenario(base_text)


def test_optional_keys_take_their_defaults(base_data):
    """Omitted optional keys get their documented defaults."""
    del base_data["description"]
    del base_data["obstacles"][0]["kind"]
    del base_data["sim"]["memory"]
    del base_data["sim"]["replan"]
    s = ctrsim.loads_scenario(dump_toml(base_data))
    assert s.description == ""
    assert s.obstacles[0].kind == "obstacle"
    assert s.sim.memory == "none"
    assert s.sim.replan == "on-change"
    assert s.sim.formation_tol == 0.05
    assert s.sim.hold_time is None


def test_integers_are_accepted_as_numbers():
    """TOML integers are read as floats wherever a number is expected."""
    text = BASE_TOML.replace("size = [100.0, 100.0]", "size = [100, 100]")
    s = ctrsim.loads_scenario(text)
    assert s.world.size == (100.0, 100.0)
    assert all(isinstance(v, float) for v in s.world.size)


def test_start_just_outside_the_margin_is_valid():
    """A start whose grid cell only touches the inflated obstacle's border is accepted."""
    s = ctrsim.loads_scenario(_mutated({"agents.starts.0": [37.5, 45.0]}))
    assert s.agents.starts[0] == (37.5, 45.0)


def test_obstacle_flush_with_the_area_border_is_valid():
    """An obstacle touching the far edges of the area lies inside it."""
    s = ctrsim.loads_scenario(
        _mutated({"obstacles.0.corner": [90.0, 0.0], "obstacles.0.size": [10.0, 10.0]})
    )
    assert s.obstacles[0].corner == (90.0, 0.0)


# ------------------------------------------------------------------ derived values


def test_side_for_three_agents_is_sqrt3_radius():
    """l = 2 L_g sin(pi/3) = sqrt(3) L_g for n = 3."""
    s = ctrsim.loads_scenario(BASE_TOML)
    assert s.n_agents == 3
    assert s.side == pytest.approx(math.sqrt(3.0) * 5.0)


@pytest.mark.parametrize("n", [2, 3, 4, 5, 8])
def test_side_for_n_agents(n):
    """l = 2 L_g sin(pi/n) for n agents (Remark 4)."""
    starts = [[5.0 + 3.0 * k, 5.0] for k in range(n)]
    eps_a = 0.2 if n == 8 else 1.0  # l/2 = 1.91 for n = 8
    s = ctrsim.loads_scenario(_mutated({"agents.starts": starts, "formation.eps_a": eps_a}))
    assert s.side == pytest.approx(2.0 * 5.0 * math.sin(math.pi / n))


def test_l_a_is_half_side_minus_eps_a():
    """l_a = l/2 - eps_a."""
    s = ctrsim.loads_scenario(BASE_TOML)
    assert s.l_a == pytest.approx(math.sqrt(3.0) * 5.0 / 2.0 - 1.0)


def test_switch_radius_is_two_sides_plus_radius():
    """D = 2 l + L_g."""
    s = ctrsim.loads_scenario(BASE_TOML)
    assert s.switch_radius == pytest.approx(2.0 * math.sqrt(3.0) * 5.0 + 5.0)


def test_hold_time_defaults_to_one_revolution():
    """Without sim.hold_time, T_hold = 2 pi L_g / speed."""
    s = ctrsim.loads_scenario(_mutated({"agents.speed": 0.5, "sim.dt": 0.1}))
    assert s.sim.hold_time is None
    assert s.hold_time == pytest.approx(2.0 * math.pi * 5.0 / 0.5)


def test_hold_time_explicit_value_wins():
    """sim.hold_time, when given, is the hold time."""
    s = ctrsim.loads_scenario(_mutated({"sim.hold_time": 7.5}))
    assert s.hold_time == 7.5


def test_steps_and_grid_shape():
    """steps = round(t_max / dt) and the grid has L/res x W/res cells."""
    s = ctrsim.loads_scenario(_mutated({"world.resolution": 0.5}))
    assert s.steps == 500
    assert s.world.shape == (200, 200)


# ------------------------------------------------------------------ one problem per rule

# (id, changes to the base, parts that one problem message must contain)
BOUND_CASES: list[tuple[str, dict[str, Any], tuple[str, ...]]] = [
    # speed * dt must be below eps_w, eps_g and eps_a (SPEC section 6)
    ("eps_w-below-step", {"agents.eps_w": 0.05}, ("agents.eps_w", "0.05", "0.1")),
    ("eps_w-equal-step", {"agents.eps_w": 0.1}, ("agents.eps_w", "0.1", "speed")),
    (
        "eps_w-below-step-via-dt",
        {"sim.dt": 0.4},
        ("agents.eps_w", "0.3", "0.4"),
    ),
    ("eps_g-below-step", {"formation.eps_g": 0.08}, ("formation.eps_g", "0.08", "0.1")),
    (
        "eps_g-equal-step",
        {"agents.speed": 2.0, "sim.dt": 0.25, "agents.eps_w": 0.6},
        ("formation.eps_g", "0.5", "0.5"),
    ),
    ("eps_a-below-step", {"formation.eps_a": 0.08}, ("formation.eps_a", "0.08", "0.1")),
    # an agent must see what it can enter in one step, and cut corners inside the margin
    (
        "detection-radius-below-step",
        {"agents.detection_radius": 1e-6},
        ("agents.detection_radius", "1e-06", "0.1"),
    ),
    ("detection-radius-equal-step", {"agents.detection_radius": 0.1}, ("detection_radius", "0.1")),
    ("eps_w-beyond-margin", {"agents.eps_w": 7.0}, ("agents.eps_w", "7", "margin 2")),
    ("eps_w-equal-margin", {"agents.eps_w": 2.0}, ("agents.eps_w", "2", "margin 2")),
    ("eps_w-huge", {"agents.eps_w": 1e19}, ("agents.eps_w", "1e+19", "margin 2")),
    (
        "eps_w-beyond-rounded-margin",
        {"agents.rho": 1.5, "agents.eps_w": 2.0},
        ("agents.eps_w", "2", "margin 2", "rho = 1.5"),
    ),
    # dt > 0
    ("dt-zero", {"sim.dt": 0.0}, ("sim.dt", "0", "> 0")),
    ("dt-negative", {"sim.dt": -0.1}, ("sim.dt", "-0.1", "> 0")),
    # every length > 0
    ("resolution-zero", {"world.resolution": 0.0}, ("world.resolution", "0", "> 0")),
    ("resolution-negative", {"world.resolution": -1.0}, ("world.resolution", "-1", "> 0")),
    ("size-L-zero", {"world.size": [0.0, 100.0]}, ("world.size[0]", "0", "> 0")),
    ("size-W-negative", {"world.size": [100.0, -10.0]}, ("world.size[1]", "-10", "> 0")),
    ("radius-zero", {"formation.radius": 0.0}, ("formation.radius", "0", "> 0")),
    ("radius-negative", {"formation.radius": -5.0}, ("formation.radius", "-5", "> 0")),
    ("eps_g-zero", {"formation.eps_g": 0.0}, ("formation.eps_g", "0", "> 0")),
    ("eps_a-negative", {"formation.eps_a": -1.0}, ("formation.eps_a", "-1", "> 0")),
    ("speed-zero", {"agents.speed": 0.0}, ("agents.speed", "0", "> 0")),
    ("speed-negative", {"agents.speed": -1.0}, ("agents.speed", "-1", "> 0")),
    (
        "detection-radius-zero",
        {"agents.detection_radius": 0.0},
        ("agents.detection_radius", "0", "> 0"),
    ),
    ("rho-zero", {"agents.rho": 0.0}, ("agents.rho", "0", "> 0")),
    ("rho-negative", {"agents.rho": -2.0}, ("agents.rho", "-2", "> 0")),
    ("eps_w-zero", {"agents.eps_w": 0.0}, ("agents.eps_w", "0", "> 0")),
    ("t_max-zero", {"sim.t_max": 0.0}, ("sim.t_max", "0", "> 0")),
    ("hold_time-zero", {"sim.hold_time": 0.0}, ("sim.hold_time", "0", "> 0")),
    ("hold_time-negative", {"sim.hold_time": -3.0}, ("sim.hold_time", "-3", "> 0")),
    ("formation_tol-zero", {"sim.formation_tol": 0.0}, ("sim.formation_tol", "0", "> 0")),
    (
        "obstacle-size-zero",
        {"obstacles.0.size": [0.0, 10.0]},
        ("obstacles[0].size[0]", "0", "> 0"),
    ),
    (
        "obstacle-size-negative",
        {"obstacles.0.size": [10.0, -4.0]},
        ("obstacles[0].size[1]", "-4", "> 0"),
    ),
    # l_a = l/2 - eps_a > 0
    ("eps_a-above-half-side", {"formation.eps_a": 9.0}, ("formation.eps_a", "9", "l/2", "8.66")),
    # the grid: x0, y0, L, W and every obstacle on multiples of the resolution
    ("origin-x-off-grid", {"world.origin": [0.5, 0.0]}, ("world.origin[0]", "0.5", "multiple")),
    ("origin-y-off-grid", {"world.origin": [0.0, 0.25]}, ("world.origin[1]", "0.25", "multiple")),
    ("size-L-off-grid", {"world.size": [100.5, 100.0]}, ("world.size[0]", "100.5", "multiple")),
    ("size-W-off-grid", {"world.size": [100.0, 99.5]}, ("world.size[1]", "99.5", "multiple")),
    (
        "obstacle-corner-off-grid",
        {"obstacles.0.corner": [40.5, 40.0]},
        ("obstacles[0].corner[0]", "40.5", "grid"),
    ),
    (
        "obstacle-corner-off-grid-relative-to-origin",
        {"world.origin": [0.5, 0.5], "world.resolution": 0.5, "obstacles.0.corner": [40.25, 40.5]},
        ("obstacles[0].corner[0]", "40.25", "grid"),
    ),
    (
        "obstacle-size-off-grid",
        {"obstacles.0.size": [10.0, 10.5]},
        ("obstacles[0].size[1]", "10.5", "multiple"),
    ),
    # obstacles inside the area
    (
        "obstacle-past-far-edge",
        {"obstacles.0.corner": [95.0, 40.0]},
        ("obstacles[0]", "[95, 40]", "outside", "100"),
    ),
    (
        "obstacle-before-origin",
        {"obstacles.0.corner": [-5.0, 40.0]},
        ("obstacles[0]", "[-5, 40]", "outside", "0"),
    ),
    (
        "obstacle-entirely-outside",
        {"obstacles.0.corner": [200.0, 200.0]},
        ("obstacles[0]", "[200, 200]", "outside"),
    ),
    # starts inside the area and outside every inflated obstacle
    (
        "start-outside-area",
        {"agents.starts.1": [150.0, 5.0]},
        ("agents.starts[1]", "[150, 5]", "outside", "100"),
    ),
    (
        "start-negative-coordinate",
        {"agents.starts.2": [5.0, -1.0]},
        ("agents.starts[2]", "[5, -1]", "outside"),
    ),
    (
        "start-on-far-edge",
        {"agents.starts.0": [100.0, 5.0]},
        ("agents.starts[0]", "[100, 5]", "outside"),
    ),
    (
        "start-in-rho-margin",
        {"agents.starts.0": [39.5, 45.0]},
        ("agents.starts[0]", "[39.5, 45]", "obstacles[0]", "rho", "2"),
    ),
    (
        "start-in-rho-margin-above",
        {"agents.starts.1": [45.0, 51.5]},
        ("agents.starts[1]", "[45, 51.5]", "obstacles[0]", "rho"),
    ),
    (
        "start-inside-obstacle",
        {"agents.starts.0": [45.0, 45.0]},
        ("agents.starts[0]", "[45, 45]", "obstacles[0]"),
    ),
    # target inside the area and not inside an obstacle
    (
        "target-outside-area",
        {"target.position": [150.0, 150.0]},
        ("target.position", "[150, 150]", "outside", "100"),
    ),
    (
        "target-before-origin",
        {"target.position": [-0.5, 50.0]},
        ("target.position", "[-0.5, 50]", "outside"),
    ),
    (
        "target-inside-obstacle",
        {"target.position": [45.0, 45.0]},
        ("target.position", "[45, 45]", "inside", "obstacles[0]"),
    ),
    (
        "target-inside-no-fly-zone",
        {"target.position": [41.0, 49.5], "obstacles.0.kind": "no-fly"},
        ("target.position", "[41, 49.5]", "inside", "obstacles[0]"),
    ),
    # at least 2 agents
    ("one-agent", {"agents.starts": [[5.0, 5.0]]}, ("agents.starts", "1 agent", "at least 2")),
    # further bounds of the implementation
    ("t_max-below-dt", {"sim.t_max": 0.05}, ("sim.t_max", "0.05", "sim.dt", "0.1")),
    ("formation_tol-one", {"sim.formation_tol": 1.0}, ("sim.formation_tol", "1", "< 1")),
    ("too-many-steps", {"sim.t_max": 1e7}, ("sim.t_max / sim.dt", "exceeds")),
    (
        "too-many-cells",
        {"world.size": [10000.0, 10000.0]},
        ("world", "100000000", "exceeds"),
    ),
    (
        "too-many-agents",
        {"agents.starts": [[float(k % 50), float(k // 50)] for k in range(256)]},
        ("agents.starts", "256", "255"),
    ),
    ("rho-too-many-cells", {"agents.rho": 150.0}, ("agents.rho", "150", "100")),
]


@pytest.mark.parametrize(
    ("changes", "parts"),
    [pytest.param(c, p, id=i) for i, c, p in BOUND_CASES],
)
def test_bound_violation_is_reported(changes, parts):
    """Each violated bound gives a ScenarioError naming the key, the value and the bound."""
    _assert_reported(_problems(_mutated(changes)), *parts)


def test_zero_agents_does_not_crash():
    """agents.starts = [] raises ScenarioError (and nothing else)."""
    with pytest.raises(ctrsim.ScenarioError):
        ctrsim.loads_scenario(_mutated({"agents.starts": []}))


# ------------------------------------------------------------------ unknown keys

UNKNOWN_KEY_CASES = [
    ("top-level", "nmae", "nmae"),
    ("world", "world.resolutoin", "world.resolutoin"),
    ("obstacles", "obstacles.0.knd", "obstacles[0].knd"),
    ("target", "target.positon", "target.positon"),
    ("formation", "formation.radus", "formation.radus"),
    ("agents", "agents.detection_raduis", "agents.detection_raduis"),
    ("sim", "sim.memroy", "sim.memroy"),
]


@pytest.mark.parametrize(
    ("path", "reported"),
    [pytest.param(p, r, id=i) for i, p, r in UNKNOWN_KEY_CASES],
)
def test_unknown_key_is_an_error(path, reported):
    """A key the schema does not know (a typo) is an error, never silently ignored."""
    problems = _problems(_mutated({path: 1.0}))
    _assert_reported(problems, reported, "unknown")


def test_typo_error_lists_the_known_keys():
    """The detection_raduis typo names the key that was probably meant."""
    problems = _problems(_mutated({"agents.detection_raduis": 10.0}))
    _assert_reported(problems, "agents.detection_raduis", "detection_radius")


def test_typo_with_the_right_key_missing_reports_both():
    """Renaming detection_radius to detection_raduis reports the typo and the missing key."""
    text = BASE_TOML.replace("detection_radius =", "detection_raduis =")
    problems = _problems(text)
    _assert_reported(problems, "agents.detection_raduis", "unknown")
    _assert_reported(problems, "agents.detection_radius", "missing")


# ------------------------------------------------------------------ missing keys and tables

REQUIRED_KEYS = [
    "world.origin",
    "world.size",
    "world.resolution",
    "obstacles.0.corner",
    "obstacles.0.size",
    "target.position",
    "formation.radius",
    "formation.eps_g",
    "formation.eps_a",
    "agents.speed",
    "agents.detection_radius",
    "agents.rho",
    "agents.eps_w",
    "agents.starts",
    "sim.dt",
    "sim.t_max",
]


@pytest.mark.parametrize("path", REQUIRED_KEYS)
def test_missing_required_key_is_an_error(path):
    """A required key left out is reported with its key path."""
    problems = _problems(_mutated({path: DELETE}))
    reported = path.replace("obstacles.0", "obstacles[0]")
    _assert_reported(problems, reported, "missing")


def test_missing_name_is_an_error():
    """A scenario without a name is rejected, naming the key "name"."""
    problems = _problems(_mutated({"name": DELETE}))
    assert any(p.startswith("name") for p in problems), problems


def test_empty_name_is_an_error():
    """name = "" is rejected."""
    problems = _problems(_mutated({"name": ""}))
    _assert_reported(problems, "name", "non-empty")


@pytest.mark.parametrize("table", ["world", "target", "formation", "agents", "sim"])
def test_missing_table_is_an_error(table):
    """A required table left out is reported by name."""
    problems = _problems(_mutated({table: DELETE}))
    _assert_reported(problems, f"[{table}]", "missing")


def test_no_obstacles_is_valid():
    """[[obstacles]] is optional: a scenario without any loads."""
    s = ctrsim.loads_scenario(_mutated({"obstacles": DELETE}))
    assert s.obstacles == ()


# ------------------------------------------------------------------ wrong types

TYPE_CASES: list[tuple[str, dict[str, Any], tuple[str, ...]]] = [
    ("string-for-number", {"world.resolution": "1.0"}, ("world.resolution", "'1.0'", "number")),
    ("string-for-speed", {"agents.speed": "fast"}, ("agents.speed", "'fast'", "number")),
    ("bool-for-number", {"agents.speed": True}, ("agents.speed", "true", "number")),
    ("bool-for-dt", {"sim.dt": False}, ("sim.dt", "false", "number")),
    ("list-for-number", {"formation.radius": [5.0]}, ("formation.radius", "[5.0]", "number")),
    ("point-too-short", {"target.position": [80.0]}, ("target.position", "[80.0]", "2 numbers")),
    (
        "point-too-long",
        {"world.origin": [0.0, 0.0, 0.0]},
        ("world.origin", "[0.0, 0.0, 0.0]", "2 numbers"),
    ),
    ("point-empty", {"world.size": []}, ("world.size", "[]", "2 numbers")),
    ("number-for-point", {"target.position": 80.0}, ("target.position", "80.0", "2 numbers")),
    (
        "string-in-point",
        {"target.position": ["a", 80.0]},
        ("target.position[0]", "'a'", "number"),
    ),
    (
        "bool-in-obstacle-point",
        {"obstacles.0.corner": [40.0, True]},
        ("obstacles[0].corner[1]", "true", "number"),
    ),
    (
        "start-wrong-length",
        {"agents.starts.1": [10.0, 5.0, 0.0]},
        ("agents.starts[1]", "[10.0, 5.0, 0.0]", "2 numbers"),
    ),
    ("starts-not-a-list", {"agents.starts": 3}, ("agents.starts", "3", "points")),
    ("starts-flat-list", {"agents.starts": [5.0, 5.0]}, ("agents.starts[0]", "5.0", "2 numbers")),
    ("table-is-a-number", {"world": 5}, ("world", "5", "table")),
    ("obstacles-not-an-array", {"obstacles": 5}, ("obstacles", "array")),
    ("obstacle-not-a-table", {"obstacles": [1, 2]}, ("obstacles[0]", "table")),
    ("name-not-a-string", {"name": 5}, ("name", "5", "string")),
    ("description-not-a-string", {"description": 5}, ("description", "5", "string")),
    ("number-for-choice", {"sim.memory": 5}, ("sim.memory", "5", "one of")),
]


@pytest.mark.parametrize(
    ("changes", "parts"),
    [pytest.param(c, p, id=i) for i, c, p in TYPE_CASES],
)
def test_wrong_type_is_reported(changes, parts):
    """A value of the wrong type is reported with its key path and value."""
    _assert_reported(_problems(_mutated(changes)), *parts)


# ------------------------------------------------------------------ NaN and infinities

NONFINITE_CASES = [
    ("nan-radius", "radius = 5.0", "radius = nan", ("formation.radius", "nan", "finite")),
    ("inf-speed", "speed = 1.0", "speed = inf", ("agents.speed", "inf", "finite")),
    ("plus-inf-t_max", "t_max = 50.0", "t_max = +inf", ("sim.t_max", "inf", "finite")),
    ("minus-inf-dt", "dt = 0.1", "dt = -inf", ("sim.dt", "-inf", "finite")),
    ("minus-nan-rho", "rho = 2.0", "rho = -nan", ("agents.rho", "nan", "finite")),
    (
        "nan-in-target",
        "position = [80.0, 80.0]",
        "position = [nan, 80.0]",
        ("target.position[0]", "nan", "finite"),
    ),
    (
        "inf-in-origin",
        "origin = [0.0, 0.0]",
        "origin = [0.0, inf]",
        ("world.origin[1]", "inf", "finite"),
    ),
    (
        "nan-in-start",
        "starts = [[5.0, 5.0],",
        "starts = [[nan, 5.0],",
        ("agents.starts[0][0]", "nan", "finite"),
    ),
    (
        "inf-in-obstacle-size",
        "size = [10.0, 10.0]",
        "size = [inf, 10.0]",
        ("obstacles[0].size[0]", "inf", "finite"),
    ),
]


@pytest.mark.parametrize(
    ("old", "new", "parts"),
    [pytest.param(o, n, p, id=i) for i, o, n, p in NONFINITE_CASES],
)
def test_nan_and_inf_are_rejected(old, new, parts):
    """TOML nan and inf (any sign) are rejected wherever a number is expected."""
    assert old in BASE_TOML
    _assert_reported(_problems(BASE_TOML.replace(old, new, 1)), *parts)


def test_overflowing_float_literal_is_rejected():
    """A float literal beyond the double range (1e400 = inf) is rejected."""
    problems = _problems(BASE_TOML.replace("t_max = 50.0", "t_max = 1e400"))
    _assert_reported(problems, "sim.t_max", "inf", "finite")


def test_huge_integer_is_rejected():
    """An integer too large to convert to a float is a ScenarioError."""
    problems = _problems(BASE_TOML.replace("t_max = 50.0", "t_max = 1" + "0" * 400))
    _assert_reported(problems, "sim.t_max")


# ------------------------------------------------------------------ enumerations

ENUM_CASES = [
    ("memory", {"sim.memory": "forever"}, ("sim.memory", "'forever'", "'none'", "'static'")),
    (
        "replan",
        {"sim.replan": "always"},
        ("sim.replan", "'always'", "'on-change'", "'on-conflict'"),
    ),
    (
        "obstacle-kind",
        {"obstacles.0.kind": "wall"},
        ("obstacles[0].kind", "'wall'", "'obstacle'", "'no-fly'"),
    ),
    ("memory-wrong-case", {"sim.memory": "Static"}, ("sim.memory", "'Static'", "'static'")),
]


@pytest.mark.parametrize(
    ("changes", "parts"),
    [pytest.param(c, p, id=i) for i, c, p in ENUM_CASES],
)
def test_bad_enum_value_lists_allowed_values(changes, parts):
    """A value outside an enumeration is reported with every allowed value."""
    _assert_reported(_problems(_mutated(changes)), *parts)


@pytest.mark.parametrize(
    ("memory", "replan", "kind"),
    [("none", "on-change", "obstacle"), ("static", "on-conflict", "no-fly")],
)
def test_every_enum_value_is_accepted(memory, replan, kind):
    """Each documented enumeration value loads."""
    s = ctrsim.loads_scenario(
        _mutated({"sim.memory": memory, "sim.replan": replan, "obstacles.0.kind": kind})
    )
    assert (s.sim.memory, s.sim.replan, s.obstacles[0].kind) == (memory, replan, kind)


# ------------------------------------------------------------------ invalid TOML


@pytest.mark.parametrize(
    "text",
    [
        pytest.param("name = ", id="missing-value"),
        pytest.param(BASE_TOML.replace("[world]", "[world"), id="unclosed-table-header"),
        pytest.param(BASE_TOML.replace("dt = 0.1", "dt = 0.1\ndt = 0.2"), id="duplicate-key"),
        pytest.param(BASE_TOML.replace("size = [100.0, 100.0]", "size = [100.0, "), id="open-list"),
        pytest.param(BASE_TOML.replace('"base"', "base"), id="bare-string"),
    ],
)
def test_invalid_toml_is_a_scenario_error(text):
    """Text that is not TOML gives a ScenarioError saying so, not a TOMLDecodeError."""
    problems = _problems(text)
    _assert_reported(problems, "not valid TOML")


# ------------------------------------------------------------------ all problems in one error


def test_several_bound_problems_are_reported_together():
    """Independent bound violations all appear in one ScenarioError."""
    text = _mutated(
        {
            "agents.eps_w": 0.05,
            "agents.starts.1": [150.0, 5.0],
            "target.position": [45.0, 45.0],
            "obstacles.0.size": [10.0, 10.5],
            "formation.eps_a": 9.0,
        }
    )
    problems = _problems(text)
    _assert_reported(problems, "agents.eps_w", "0.05")
    _assert_reported(problems, "agents.starts[1]", "outside")
    _assert_reported(problems, "target.position", "obstacles[0]")
    _assert_reported(problems, "obstacles[0].size[1]", "10.5")
    _assert_reported(problems, "formation.eps_a", "l/2")
    assert len(problems) == 5


def test_several_schema_problems_are_reported_together():
    """Unknown keys, wrong types, bad enums, NaN and missing keys all appear in one error."""
    text = _mutated(
        {
            "agents.detection_raduis": 10.0,
            "world.resolution": "1.0",
            "sim.memory": "forever",
            "target.position": [math.nan, 80.0],
            "formation.eps_g": DELETE,
            "colour": "red",
        }
    )
    problems = _problems(text)
    _assert_reported(problems, "agents.detection_raduis", "unknown")
    _assert_reported(problems, "world.resolution", "number")
    _assert_reported(problems, "sim.memory", "forever")
    _assert_reported(problems, "target.position[0]", "nan")
    _assert_reported(problems, "formation.eps_g", "missing")
    _assert_reported(problems, "colour", "unknown")
    assert len(problems) == 6


def test_several_non_positive_lengths_are_reported_together():
    """Every length <= 0 is listed, not just the first."""
    text = _mutated({"agents.rho": 0.0, "formation.radius": -1.0, "sim.t_max": 0.0})
    problems = _problems(text)
    for key in ("agents.rho", "formation.radius", "sim.t_max"):
        _assert_reported(problems, key, "> 0")


def test_zero_dt_does_not_hide_other_problems():
    """sim.dt = 0 and a start outside the area are both reported."""
    problems = _problems(_mutated({"sim.dt": 0.0, "agents.starts.1": [150.0, 5.0]}))
    _assert_reported(problems, "sim.dt", "> 0")
    _assert_reported(problems, "agents.starts[1]", "outside")


def test_error_message_lists_every_problem():
    """str(ScenarioError) contains the count and every problem."""
    with pytest.raises(ctrsim.ScenarioError) as info:
        ctrsim.loads_scenario(_mutated({"agents.eps_w": 0.05, "sim.memory": "x"}), "here.toml")
    err = info.value
    text = str(err)
    assert f"{len(err.problems)} problem(s)" in text
    assert "here.toml" in text
    for p in err.problems:
        assert p in text


def test_scenario_error_is_a_ctrsim_error():
    """ScenarioError belongs to the ctrsim exception tree and to ValueError."""
    assert issubclass(ctrsim.ScenarioError, ctrsim.CtrsimError)
    assert issubclass(ctrsim.ScenarioError, ValueError)


def test_validate_method_checks_bounds():
    """Scenario.validate() on a hand-built invalid scenario raises ScenarioError."""
    s = ctrsim.loads_scenario(BASE_TOML)
    bad = dataclasses.replace(s, sim=dataclasses.replace(s.sim, dt=-1.0))
    with pytest.raises(ctrsim.ScenarioError) as info:
        bad.validate()
    _assert_reported(info.value.problems, "sim.dt", "-1")


def test_validate_method_returns_valid_scenario():
    """Scenario.validate() returns the scenario itself when it is valid."""
    s = ctrsim.loads_scenario(BASE_TOML)
    assert s.validate() is s


# ------------------------------------------------------------------ R14 warning


def test_obstacle_near_target_warns():
    """An inflated obstacle meeting B(p_g, D) gives a ScenarioWarning (R14), not an error."""
    # inflated [68, 77] x [58, 67]; distance to (80, 80) is hypot(3, 13) = 13.3 < D = 22.3
    text = _mutated({"obstacles.0.corner": [70.0, 60.0], "obstacles.0.size": [5.0, 5.0]})
    with pytest.warns(ctrsim.ScenarioWarning, match=r"obstacles\[0\].*R14"):
        s = ctrsim.loads_scenario(text)
    assert s.obstacles[0].corner == (70.0, 60.0)


def test_only_the_inflation_brings_obstacle_near_target():
    """The warning uses the inflated rectangle: within rho of B(p_g, D) is enough."""
    # D = 22.32; obstacle x-edge at 80 - 23 = 57, inflated by rho = 2 to 59: 21 < D
    text = _mutated({"obstacles.0.corner": [47.0, 75.0], "obstacles.0.size": [10.0, 10.0]})
    with pytest.warns(ctrsim.ScenarioWarning):
        ctrsim.loads_scenario(text)


def test_obstacle_outside_switch_radius_does_not_warn():
    """An obstacle whose inflated rectangle stays outside B(p_g, D) gives no warning."""
    # x-edge at 55, inflated to 57: distance 23 > D = 22.32
    text = _mutated({"obstacles.0.corner": [45.0, 75.0], "obstacles.0.size": [10.0, 10.0]})
    with warnings.catch_warnings():
        warnings.simplefilter("error", ctrsim.ScenarioWarning)
        ctrsim.loads_scenario(text)


def test_warning_names_each_close_obstacle():
    """Two obstacles near the target give one warning that names both (and not the far one)."""
    data = tomllib.loads(BASE_TOML)
    data["obstacles"] = [
        {"corner": [70.0, 60.0], "size": [5.0, 5.0]},
        {"corner": [40.0, 40.0], "size": [10.0, 10.0]},
        {"corner": [85.0, 90.0], "size": [5.0, 5.0]},
    ]
    with pytest.warns(ctrsim.ScenarioWarning) as record:
        ctrsim.loads_scenario(dump_toml(data))
    messages = [str(w.message) for w in record if issubclass(w.category, ctrsim.ScenarioWarning)]
    assert len(messages) == 1
    assert "obstacles[0], obstacles[2] inflated by rho meet B(p_g" in messages[0]


@pytest.mark.parametrize("name", ctrsim.builtin_names())
def test_builtin_gives_no_warning(name):
    """No built-in scenario triggers a ScenarioWarning."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", ctrsim.ScenarioWarning)
        ctrsim.load_scenario(name)


# ------------------------------------------------------------------ load_scenario


def test_builtin_names_is_a_sorted_nonempty_list():
    """builtin_names() lists the shipped scenarios, sorted."""
    names = ctrsim.builtin_names()
    assert names
    assert names == sorted(names)
    assert all(isinstance(n, str) and not n.endswith(".toml") for n in names)


@pytest.mark.parametrize("name", ctrsim.builtin_names())
def test_builtin_loads_by_name(name):
    """Every built-in loads by its name and has a description."""
    s = ctrsim.load_scenario(name)
    assert isinstance(s, ctrsim.Scenario)
    assert s.description


def test_load_from_path_object_and_string(tmp_path):
    """load_scenario accepts a Path and a str to a .toml file."""
    path = tmp_path / "mine.toml"
    path.write_text(BASE_TOML, encoding="utf-8")
    assert ctrsim.load_scenario(path) == ctrsim.load_scenario(str(path))
    assert ctrsim.load_scenario(path) == ctrsim.loads_scenario(BASE_TOML)


def test_load_invalid_file_names_the_source(tmp_path):
    """A ScenarioError from a file records the file as its source."""
    path = tmp_path / "bad.toml"
    path.write_text(_mutated({"agents.eps_w": 0.05}), encoding="utf-8")
    with pytest.raises(ctrsim.ScenarioError) as info:
        ctrsim.load_scenario(path)
    assert info.value.source == str(path)
    assert str(path) in str(info.value)


def test_load_missing_file_is_a_scenario_error(tmp_path):
    """A .toml path that does not exist is a ScenarioError naming it."""
    path = tmp_path / "nope.toml"
    with pytest.raises(ctrsim.ScenarioError) as info:
        ctrsim.load_scenario(path)
    _assert_reported(info.value.problems, str(path))


def test_load_directory_is_a_scenario_error(tmp_path):
    """A directory is not a scenario file."""
    with pytest.raises(ctrsim.ScenarioError):
        ctrsim.load_scenario(tmp_path)


def test_unknown_builtin_name_lists_the_builtins():
    """An unknown name is a ScenarioError listing the built-in names."""
    with pytest.raises(ctrsim.ScenarioError) as info:
        ctrsim.load_scenario("no-such-scenario")
    for name in ctrsim.builtin_names():
        _assert_reported(info.value.problems, "no-such-scenario", name)


def test_non_utf8_file_is_a_scenario_error(tmp_path):
    """A file that is not UTF-8 is a ScenarioError."""
    path = tmp_path / "latin1.toml"
    path.write_bytes(BASE_TOML.replace("A small", "A sm\xe4ll").encode("latin-1"))
    with pytest.raises(ctrsim.ScenarioError):
        ctrsim.load_scenario(path)


# ------------------------------------------------------------------ round trips


def _roundtrip(s: ctrsim.Scenario) -> ctrsim.Scenario:
    return _load_quietly(s.to_toml())


@pytest.mark.parametrize("name", ctrsim.builtin_names())
def test_builtin_roundtrips(name):
    """load(to_toml(s)) == s for every built-in."""
    s = ctrsim.load_scenario(name)
    assert _roundtrip(s) == s


def test_roundtrip_with_optional_keys_set():
    """Optional keys (hold_time, formation_tol, enums, kind) survive the round trip."""
    text = _mutated(
        {
            "sim.hold_time": 12.25,
            "sim.formation_tol": 0.125,
            "sim.memory": "static",
            "sim.replan": "on-conflict",
            "obstacles.0.kind": "no-fly",
        }
    )
    s = ctrsim.loads_scenario(text)
    back = _roundtrip(s)
    assert back == s
    assert back.sim.hold_time == 12.25
    assert back.obstacles[0].kind == "no-fly"


def test_roundtrip_without_obstacles():
    """A scenario with no obstacles round-trips to one with no obstacles."""
    s = ctrsim.loads_scenario(_mutated({"obstacles": DELETE}))
    assert _roundtrip(s) == s
    assert "[[obstacles]]" not in s.to_toml()


def test_roundtrip_with_several_obstacles_keeps_order():
    """Obstacles keep their order through the round trip."""
    data = tomllib.loads(BASE_TOML)
    data["obstacles"] = [
        {"corner": [40.0, 40.0], "size": [10.0, 10.0]},
        {"corner": [10.0, 60.0], "size": [5.0, 20.0], "kind": "no-fly"},
        {"corner": [60.0, 10.0], "size": [20.0, 5.0]},
    ]
    s = ctrsim.loads_scenario(dump_toml(data))
    assert _roundtrip(s) == s


def test_roundtrip_with_default_hold_time_keeps_it_unset():
    """An unset hold_time stays unset (None), so the default still follows the speed."""
    s = ctrsim.loads_scenario(BASE_TOML)
    assert "hold_time" not in s.to_toml()
    assert _roundtrip(s).sim.hold_time is None


def test_roundtrip_of_quotes_backslashes_and_newlines():
    """Strings with quotes, backslashes, newlines, tabs and non-ASCII text round-trip."""
    data = tomllib.loads(BASE_TOML)
    data["name"] = 'quote " back \\ slash'
    data["description"] = "line one\nline two\tand Ω ünïcode"
    s = ctrsim.loads_scenario(dump_toml(data))
    assert _roundtrip(s) == s


def test_roundtrip_of_control_characters():
    """A description with control characters (valid TOML escapes) round-trips."""
    text = BASE_TOML.replace(
        'description = "A small', 'description = "\\u0001 and \\r\\n in A small'
    )
    s = ctrsim.loads_scenario(text)
    assert _roundtrip(s) == s


def test_to_toml_parses_to_to_dict():
    """to_toml() is TOML whose parsed data equals to_dict()."""
    s = ctrsim.loads_scenario(_mutated({"sim.hold_time": 3.0}))
    assert tomllib.loads(s.to_toml()) == s.to_dict()


def test_roundtrip_through_a_file(tmp_path):
    """to_toml() written to disk loads back with load_scenario to an equal scenario."""
    s = ctrsim.loads_scenario(BASE_TOML)
    path = tmp_path / "copy.toml"
    path.write_text(s.to_toml(), encoding="utf-8")
    assert ctrsim.load_scenario(path) == s


_positive = st.floats(min_value=1e-3, max_value=1e6, allow_nan=False, allow_infinity=False)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    eps_w=st.floats(min_value=0.1, max_value=2.0, exclude_min=True, exclude_max=True),
    detection_radius=st.floats(min_value=0.1, max_value=1e6, exclude_min=True),
    formation_tol=st.floats(min_value=1e-9, max_value=1.0, exclude_max=True),
    hold_time=st.one_of(st.none(), _positive),
    t_max=st.floats(min_value=0.1, max_value=1e5),
    tx=st.floats(min_value=55.0, max_value=99.999),
    ty=st.floats(min_value=0.0, max_value=99.999),
)
def test_roundtrip_property(eps_w, detection_radius, formation_tol, hold_time, t_max, tx, ty):
    """Random valid floats for several fields survive load(to_toml(s)) == s exactly."""
    changes: dict[str, Any] = {
        "agents.eps_w": eps_w,
        "agents.detection_radius": detection_radius,
        "sim.formation_tol": formation_tol,
        "sim.t_max": t_max,
        "target.position": [tx, ty],
    }
    if hold_time is not None:
        changes["sim.hold_time"] = hold_time
    s = _load_quietly(_mutated(changes))
    assert _roundtrip(s) == s
    assert s.agents.eps_w == eps_w
    assert s.target.position == (tx, ty)


# ------------------------------------------------------------------ with_overrides


def _fields(s: ctrsim.Scenario) -> dict[str, Any]:
    """Every leaf value of a scenario keyed by dotted path."""
    out: dict[str, Any] = {}
    for key, value in s.to_dict().items():
        if isinstance(value, dict):
            out.update({f"{key}.{k}": v for k, v in value.items()})
        else:
            out[key] = value
    return out


def _changed(a: ctrsim.Scenario, b: ctrsim.Scenario) -> set[str]:
    fa, fb = _fields(a), _fields(b)
    return {k for k in fa.keys() | fb.keys() if fa.get(k) != fb.get(k)}


@pytest.mark.parametrize(
    ("key", "value", "read"),
    [
        ("sim.memory", "static", lambda s: s.sim.memory),
        ("sim.replan", "on-conflict", lambda s: s.sim.replan),
        ("agents.speed", 0.5, lambda s: s.agents.speed),
        ("sim.hold_time", 4.0, lambda s: s.sim.hold_time),
        ("target.position", [85.0, 30.0], lambda s: s.target.position),
        ("description", "changed", lambda s: s.description),
    ],
)
def test_with_overrides_changes_exactly_one_value(key, value, read):
    """with_overrides sets the given key and leaves everything else equal."""
    s = ctrsim.loads_scenario(BASE_TOML)
    new = with_overrides(s, {key: value})
    expected = tuple(value) if isinstance(value, list) else value
    assert read(new) == expected
    assert _changed(s, new) == {key}


def test_with_overrides_leaves_the_original_alone():
    """The scenario passed in is not modified."""
    s = ctrsim.loads_scenario(BASE_TOML)
    with_overrides(s, {"sim.memory": "static"})
    assert s.sim.memory == "none"
    assert s == ctrsim.loads_scenario(BASE_TOML)


def test_with_overrides_several_keys():
    """Several overrides at once are all applied."""
    s = ctrsim.loads_scenario(BASE_TOML)
    new = with_overrides(s, {"sim.memory": "static", "sim.dt": 0.05})
    assert _changed(s, new) == {"sim.memory", "sim.dt"}


def test_with_overrides_result_is_validated():
    """An override that breaks a bound raises ScenarioError (speed * dt >= eps_w)."""
    s = ctrsim.loads_scenario(BASE_TOML)
    with pytest.raises(ctrsim.ScenarioError) as info:
        with_overrides(s, {"sim.dt": 1.0})
    _assert_reported(info.value.problems, "agents.eps_w", "0.3", "1")


def test_with_overrides_rejects_bad_enum():
    """sim.memory = "forever" as an override is rejected with the allowed values."""
    s = ctrsim.loads_scenario(BASE_TOML)
    with pytest.raises(ctrsim.ScenarioError) as info:
        with_overrides(s, {"sim.memory": "forever"})
    _assert_reported(info.value.problems, "sim.memory", "forever", "'none'", "'static'")


def test_with_overrides_rejects_unknown_key():
    """An override of a key the table does not have is an unknown-key error."""
    s = ctrsim.loads_scenario(BASE_TOML)
    with pytest.raises(ctrsim.ScenarioError) as info:
        with_overrides(s, {"sim.memroy": "static"})
    _assert_reported(info.value.problems, "sim.memroy", "unknown")


def test_with_overrides_rejects_unknown_table():
    """An override into a table that does not exist is rejected, naming the dotted key."""
    s = ctrsim.loads_scenario(BASE_TOML)
    with pytest.raises(ctrsim.ScenarioError) as info:
        with_overrides(s, {"nosuch.key": 1.0})
    _assert_reported(info.value.problems, "nosuch.key")


def test_with_overrides_rejects_wrong_type():
    """A string override for a number is rejected."""
    s = ctrsim.loads_scenario(BASE_TOML)
    with pytest.raises(ctrsim.ScenarioError) as info:
        with_overrides(s, {"agents.speed": "fast"})
    _assert_reported(info.value.problems, "agents.speed", "fast", "number")


def test_with_overrides_accepts_tuple_points():
    """A point given as a tuple, as the Scenario itself stores points, is accepted."""
    s = ctrsim.loads_scenario(BASE_TOML)
    new = with_overrides(s, {"target.position": (85.0, 30.0)})
    assert new.target.position == (85.0, 30.0)


def test_base_text_fixture_matches_base_data(base_text, base_data):
    """The fixtures describe the same scenario (dump_toml of the data loads equal)."""
    assert ctrsim.loads_scenario(base_text) == ctrsim.loads_scenario(dump_toml(base_data))


def test_value_in_message_uses_the_given_number():
    """The eps_w message shows both the value and speed*dt exactly as computed."""
    problems = _problems(_mutated({"agents.speed": 2.0, "agents.eps_w": 0.15}))
    assert any(re.search(r"agents\.eps_w = 0\.15\b.*\b0\.2\b", p) for p in problems), problems


def test_key_and_bound_problems_reported_together():
    """A typo'd key, a bad enum and violated bounds elsewhere all come in one error."""
    data = tomllib.loads(BASE_TOML)
    data["agents"]["detection_raduis"] = data["agents"].pop("detection_radius")
    data["agents"]["eps_w"] = 0.05
    data["sim"]["memory"] = "statc"
    data["target"]["position"] = [5000.0, 1.0]
    problems = _problems(dump_toml(data))
    joined = "\n".join(problems)
    assert "agents.detection_raduis: unknown key" in joined
    assert "agents.detection_radius: missing required key" in joined
    assert "agents.eps_w = 0.05 must exceed" in joined
    assert "sim.memory = 'statc'" in joined
    assert "target.position = [5000, 1] lies outside" in joined
    assert not any("detection_radius =" in p for p in problems)


def test_a_misspelt_key_or_table_gets_the_closest_known_one():
    """`detection_raduis` -> detection_radius, `[simulation]` -> sim; known top-level keys
    are listed in a fixed order."""
    text = BASE_TOML.replace("detection_radius =", "detection_raduis =").replace(
        "[sim]", "[simulation]")  # fmt: skip
    problems = _problems(text)
    _assert_reported(problems, "agents.detection_raduis", "did you mean detection_radius?")
    order = "(known: name, description, world, target, formation, agents, sim"
    _assert_reported(problems, "simulation: unknown top-level key", "did you mean sim?", order)
    said = r"no such table \[simulation\] to set a key in; did you mean sim\?"
    with pytest.raises(ctrsim.ScenarioError, match=said):
        with_overrides(ctrsim.load_scenario("pocket"), {"simulation.t_max": 3.0})
