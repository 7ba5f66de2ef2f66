"""n agents (Remark 4, SPEC R11-R12): the regular polygon from random starts, and built-ins."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ctrsim
from ctrsim.scenario import dump_toml

pytestmark = pytest.mark.slow


def random_polygon_scenario(n: int, seed: int) -> ctrsim.Scenario:
    """Obstacle-free, starts outside B(p_g, L_g) with pairwise distances > l (Theorem 1)."""
    rng = np.random.default_rng(seed)
    radius = 10.0
    side = 2 * radius * math.sin(math.pi / n)
    starts: list[tuple[float, float]] = []
    while len(starts) < n:
        r, a = rng.uniform(radius + 3.0, 45.0), rng.uniform(0, 2 * math.pi)
        p = (round(50 + r * math.cos(a), 3), round(50 + r * math.sin(a), 3))
        if all(math.dist(p, q) > side for q in starts):
            starts.append(p)
    data = {
        "name": f"polygon-{n}-{seed}",
        "world": {"origin": [0.0, 0.0], "size": [100.0, 100.0], "resolution": 1.0},
        "target": {"position": [50.0, 50.0]},
        "formation": {"radius": radius, "eps_g": 1.0, "eps_a": min(2.0, side / 4)},
        "agents": {"speed": 1.0, "detection_radius": 15.0, "rho": 2.0, "eps_w": 0.5,
                   "starts": [list(p) for p in starts]},
        "sim": {"dt": 0.1, "t_max": 800.0},
    }  # fmt: skip
    return ctrsim.loads_scenario(dump_toml(data))


def _check_lower_rank_distance(result: ctrsim.Result) -> None:
    """After its entry each agent keeps l_a - eps_a - vbar dt from every lower rank."""
    s = result.scenario
    bound = s.l_a - s.formation.eps_a - s.agents.speed * s.sim.dt
    order = np.argsort(result.rank)
    for k in range(1, s.n_agents):
        entry = int(np.flatnonzero(result.phase[:, order[k]] == 2)[0])
        gaps = result.positions[entry:, order[:k]] - result.positions[entry:, order[k], None]
        assert np.linalg.norm(gaps, axis=-1).min() >= bound


@pytest.mark.parametrize(("n", "seed"), [(2, 0), (3, 0), (3, 1), (3, 2), (4, 0), (5, 1),
                                         (6, 0), (7, 2), (8, 1)])  # fmt: skip
def test_random_starts_reach_regular_polygon(n: int, seed: int) -> None:
    """The n-agent form of Theorem 1: every run reaches the regular n-gon safely."""
    result = ctrsim.simulate(random_polygon_scenario(n, seed))
    m = result.metrics()
    assert m["formation_reached"], m
    assert sorted(m["ranks"]) == list(range(1, n + 1))
    final = result.positions[-1] - result.scenario.target.position
    angles = np.sort(np.arctan2(final[:, 1], final[:, 0]))
    gaps = np.diff(np.concatenate([angles, angles[:1] + 2 * math.pi]))
    np.testing.assert_allclose(gaps, 2 * math.pi / n, atol=0.05)
    _check_lower_rank_distance(result)


@pytest.mark.parametrize("name", ["ring-6", "ring-12"])
def test_ring_builtins_form_polygon_safely(name: str) -> None:
    """ring-6 (with obstacles) and ring-12 (obstacle-free) reach their polygons."""
    result = ctrsim.simulate(ctrsim.load_scenario(name))
    m = result.metrics()
    assert m["formation_reached"] and m["steps_inside_obstacle"] == 0
    assert sorted(m["ranks"]) == list(range(1, result.scenario.n_agents + 1))
    _check_lower_rank_distance(result)


def test_eps_a_bound_names_n_and_l() -> None:
    """eps_a must be below l/2 for the given n; the message names n and l."""
    s = random_polygon_scenario(8, 0)
    data = s.to_dict()
    data["formation"]["eps_a"] = 4.0  # l/2 = 3.83 for n = 8, L_g = 10
    with pytest.raises(ctrsim.ScenarioError) as err:
        ctrsim.loads_scenario(dump_toml(data))
    (msg,) = [p for p in err.value.problems if p.startswith("formation.eps_a")]
    assert "n = 8" in msg and "l = 7.65" in msg


def test_side_error_uses_angular_neighbours() -> None:
    """For n > 3 the side error compares neighbours around the circle, not every pair."""
    from ctrsim.results.metrics import side_errors

    square = np.array([[[10.0, 0.0], [0.0, 10.0], [-10.0, 0.0], [0.0, -10.0]]])
    errors = side_errors(square[:, [2, 0, 3, 1]], np.zeros(2), 10.0 * math.sqrt(2))
    np.testing.assert_allclose(errors, 0.0, atol=1e-12)
