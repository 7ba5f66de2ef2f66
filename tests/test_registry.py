"""The step's slots (ctrsim.registry): every law and vehicle model is one module with
the members the registry names; the compiled dispatch is generated from the registry
and calls each module's kernel; callers ask for capabilities, never for names."""

from __future__ import annotations

import ast
import dataclasses
from pathlib import Path

import numpy as np
import pytest
from numba.core.registry import CPUDispatcher

import ctrsim
from ctrsim import registry
from ctrsim.control.laws import team_commands
from ctrsim.engine.state import Params, build, params_of
from ctrsim.planning import PlanMemo, planner_for
from ctrsim.scenario import with_overrides

SRC = Path(__file__).resolve().parents[1] / "src" / "ctrsim"
SLOTS = [(kind, m) for kind, modules in registry.SLOTS.items() for m in modules]
KERNEL = {"law": "command", "vehicle": "move", "target": "move_target", "link": "hear"}
OWN = {"law": "smallest_circle", "vehicle": "min_turn_radius"}


@pytest.mark.parametrize(("kind", "module"), SLOTS, ids=lambda x: getattr(x, "NAME", x))
def test_a_slot_module_describes_itself(kind: str, module) -> None:
    """NAME, Params (a frozen dataclass whose fields carry kind, unit and doc), check,
    CAPABILITIES (known ones), KERNEL_FIELDS and kernel_values, its own quantity, and
    its compiled kernel."""
    assert isinstance(module.NAME, str) and module.NAME
    assert dataclasses.is_dataclass(module.Params)
    assert module.Params.__dataclass_params__.frozen
    for f in dataclasses.fields(module.Params):
        assert {"kind", "unit", "doc"} <= set(f.metadata), f"{module.NAME}.{f.name}"
        assert f.metadata["doc"], f"{module.NAME}.{f.name} has no doc"
    assert isinstance(module.CAPABILITIES, frozenset)
    assert set(registry.CAPABILITIES) >= module.CAPABILITIES
    assert isinstance(module.KERNEL_FIELDS, dict)
    assert isinstance(getattr(module, KERNEL[kind]), CPUDispatcher)
    assert callable(module.check) and callable(module.kernel_values)
    assert kind not in OWN or callable(getattr(module, OWN[kind]))
    if "turn_rate_action" in module.CAPABILITIES:
        assert callable(module.turn_command)


def test_names_and_kernel_fields_are_unique() -> None:
    for kind in registry.SLOTS:
        assert len(set(registry.names(kind))) == len(registry.names(kind))
    fields = registry.kernel_fields()
    assert set(fields) <= set(Params._fields)
    assert not set(fields) & set(ctrsim.engine.params.CoreParams._fields)


def test_an_unknown_name_lists_the_choices() -> None:
    with pytest.raises(ValueError, match=r"law 'spiral' is not one of 'paper', 'phase-lock'"):
        registry.module("law", "spiral")
    with pytest.raises(ctrsim.ScenarioError, match=r"vehicle.model = 'blimp' must be one of"):
        with_overrides(ctrsim.load_scenario("paper-fig1"), {"vehicle.model": "blimp"})


@pytest.mark.parametrize("law", registry.LAWS, ids=lambda m: m.NAME)
def test_the_law_dispatch_calls_each_laws_kernel(law) -> None:
    """Every agent of a team in phase 2 gets, from the law stage's dispatch, exactly what
    its law's kernel gives it (its index is its place in LAWS)."""
    s = with_overrides(ctrsim.load_scenario("paper-fig1"), {"formation.law": law.NAME})
    st = build(s, PlanMemo(planner_for(s), s.world.shape).memo)
    team, plans = st.team, st.plans
    assert st.params.law == registry.LAWS.index(law)
    rng = np.random.default_rng(3)
    p = np.asarray(s.target.position) + rng.uniform(-12.0, 12.0, (s.n_agents, 2))
    team.phase[:] = 2
    team.rank[:] = np.arange(1, s.n_agents + 1)
    heading = team.heading.copy()
    team_commands(p, st.params, team, plans, st.link)
    for i in range(s.n_agents):
        own = law.command(
            i, p, team.rank, team.by_rank, heading, team.target, st.params, team.phase_table
        )
        assert tuple(team.command[i]) == own[:2]
        assert tuple(team.heading[i]) == own[3:]


def test_an_index_without_a_branch_raises() -> None:
    """A law index past the registry's is an error, not the paper law in disguise."""
    s = ctrsim.load_scenario("paper-fig1")
    st = build(s, PlanMemo(planner_for(s), s.world.shape).memo)
    team, plans = st.team, st.plans
    team.phase[:] = 2
    team.rank[:] = np.arange(1, s.n_agents + 1)
    wrong = st.params._replace(law=len(registry.LAWS))
    p = np.asarray(s.start_positions, np.float64)
    with pytest.raises(ValueError, match="no formation law of that index"):
        team_commands(p, wrong, team, plans, st.link)


def test_the_dispatch_generator_keeps_order_and_raises() -> None:
    from numba import njit

    @njit
    def one(x):
        return x + 1.0

    @njit
    def two(x):
        return x * 2.0

    f = registry.dispatch([one, two], ("x",), "example")

    @njit
    def call(k, x):
        return f(k, x)

    assert (call(0, 3.0), call(1, 3.0)) == (4.0, 6.0)
    with pytest.raises(ValueError, match="no example of that index"):
        call(2, 3.0)


def test_kernel_values_fill_params() -> None:
    """A slot's kernel scalars reach the run's Params; another slot's stay at defaults."""
    locked = with_overrides(ctrsim.load_scenario("phase-lock-fig1"),
                            {"formation.phase_gain": 7.0})  # fmt: skip
    p = params_of(locked)
    assert p.phase_gain == 7.0 and p.heading_gain == 0.0 and p.lag == 0.0
    wing = params_of(ctrsim.load_scenario("fixed-wing-fig1"))
    assert wing.phase_gain == 0.0 and wing.heading_gain > 0.0


def _slot_name_comparisons(path: Path) -> list[str]:
    """The comparisons in path (==, !=, in, match cases) with a slot's NAME."""
    names = {m.NAME for _, m in SLOTS}
    tree = ast.parse(path.read_text(encoding="utf-8"))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Compare):
            constants = [c for c in [node.left, *node.comparators] if isinstance(c, ast.Constant)]
        elif isinstance(node, ast.MatchValue):
            constants = [node.value] if isinstance(node.value, ast.Constant) else []
        else:
            continue
        found += [f"{path.name}:{node.lineno} {c.value!r}" for c in constants if c.value in names]
    return found


@pytest.mark.parametrize("path", sorted(SRC.rglob("*.py")), ids=lambda p: str(p.relative_to(SRC)))
def test_no_module_tests_a_slots_name(path: Path) -> None:
    """Outside its own module no code compares with a law's or a model's name (callers
    ask Scenario.has(capability)), and no module reads a fixed_wing flag."""
    own = {Path(m.__file__).resolve() for _, m in SLOTS}
    if path.resolve() not in own:
        assert _slot_name_comparisons(path) == []
    assert "fixed_wing" not in {n.attr for n in ast.walk(ast.parse(path.read_text()))
                                if isinstance(n, ast.Attribute)}  # fmt: skip


def test_the_name_finder_finds_a_comparison(tmp_path) -> None:
    planted = tmp_path / "planted.py"
    planted.write_text('def f(s):\n    return s.vehicle.model == "fixed-wing"\n')
    assert _slot_name_comparisons(planted) == ["planted.py:2 'fixed-wing'"]


def test_replacing_a_slot_name_takes_its_modules_defaults() -> None:
    """dataclasses.replace of formation.law or vehicle.model: the new module's defaults
    (the old module's keys were at theirs); keys set for the old one are a TypeError."""
    s = ctrsim.load_scenario("paper-fig1")
    locked = dataclasses.replace(s, formation=dataclasses.replace(s.formation, law="phase-lock"))
    assert locked.validate().formation.params == registry.module("law", "phase-lock").Params()
    assert ctrsim.loads_scenario(locked.to_toml()) == locked
    tuned = with_overrides(ctrsim.load_scenario("phase-lock-fig1"), {"formation.phase_gain": 3.0})
    with pytest.raises(TypeError, match="are not the keys of the law 'paper'"):
        dataclasses.replace(tuned.formation, law="paper")


def test_a_scenario_built_with_an_unknown_name_is_a_scenario_error() -> None:
    from ctrsim.scenario import Vehicle

    s = ctrsim.load_scenario("paper-fig1")
    with pytest.raises(ctrsim.ScenarioError, match=r"vehicle.model = 'quad' must be one of"):
        dataclasses.replace(s, vehicle=Vehicle(model="quad")).validate()


def test_an_unreadable_law_does_not_disown_its_keys() -> None:
    """A misspelt law is the one problem: its keys are not called another law's."""
    text = (
        ctrsim.load_scenario("phase-lock-fig1")
        .to_toml()
        .replace('law = "phase-lock"', 'law = "phase_lock"\nphase_gain = 5.0')
    )
    with pytest.raises(ctrsim.ScenarioError) as err:
        ctrsim.loads_scenario(text)
    assert [p for p in err.value.problems if "formation" in p] == [
        "formation.law = 'phase_lock' must be one of 'paper', 'phase-lock'"
    ]


def test_fake_vehicle_model_names_the_choices() -> None:
    from ctrsim.bridge.fake_vehicle import FakeVehicle

    with pytest.raises(ValueError, match=r"--model = 'quad' must be one of 'point', 'fixed"):
        FakeVehicle(ctrsim.load_scenario("paper-fig1"), 0, "udpout:127.0.0.1:9", "quad")


def test_many_cells_at_once_follow_the_one_rule() -> None:
    from ctrsim.scenario.world import cell_index, cell_indices

    rng = np.random.default_rng(5)
    points = rng.uniform(-3.0, 3.0, (500, 2)) * [1.0, 1.0]
    points[:50] = np.round(points[:50] / 0.25) * 0.25  # on cell edges
    i, j = cell_indices(points, -0.5, 0.25, 0.25)
    assert [(int(a), int(b)) for a, b in zip(i, j, strict=True)] == [
        cell_index(float(x), float(y), -0.5, 0.25, 0.25) for x, y in points
    ]
