"""The 3D extension (Section VI, SPEC section 5)."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ctrsim
from ctrsim.control import altitude_velocity
from ctrsim.scenario import with_overrides

SPEED, CLIMB, Z_D, EPS_Z = 2.0, 0.5, 50.0, 2.0
TARGET = np.array([0.0, 0.0])


@pytest.fixture(scope="module")
def fig3() -> ctrsim.Result:
    """paper-fig3, run once."""
    return ctrsim.simulate(ctrsim.load_scenario("paper-fig3"))


@pytest.mark.parametrize("z", [0.0, 30.0, 49.0, 49.999, 50.0, 51.5, 90.0])
def test_altitude_law_keeps_speed_and_climb_bound(z: float) -> None:
    """||v|| = vbar exactly, |v_z| <= vbar_z, v_z points towards z_d."""
    planar = SPEED * np.array([0.6, -0.8])
    v = altitude_velocity(planar, np.array([12.0, 5.0, z]), TARGET, Z_D, EPS_Z, SPEED, CLIMB)
    assert np.linalg.norm(v) == pytest.approx(SPEED, rel=1e-12)
    assert abs(v[2]) <= CLIMB + 1e-12
    assert v[2] * (Z_D - z) >= 0


def test_altitude_law_far_from_plane_circles_tangentially() -> None:
    """sigma_z = 1: the horizontal direction is v_t of (44)-(45), climbing at vbar_z."""
    v = altitude_velocity(SPEED * np.array([1.0, 0.0]), np.array([10.0, 0.0, 0.0]), TARGET,
                          Z_D, EPS_Z, SPEED, CLIMB)  # fmt: skip
    horizontal = math.sqrt(SPEED**2 - CLIMB**2)
    np.testing.assert_allclose(v, [0.0, horizontal, CLIMB], atol=1e-12)


def test_altitude_law_in_plane_is_the_2d_law() -> None:
    """At z = z_d the 2D phase-2 velocity is returned unchanged, v_z = 0."""
    planar = SPEED * np.array([0.28, 0.96])
    v = altitude_velocity(planar, np.array([3.0, 4.0, Z_D]), TARGET, Z_D, EPS_Z, SPEED, CLIMB)
    assert v.tolist() == [planar[0], planar[1], 0.0]


@pytest.mark.slow
def test_fig3_speed_climb_and_final_plane(fig3: ctrsim.Result) -> None:
    """Every step at speed vbar (1e-9), |v_z| <= vbar_z, all end at z_d and in formation."""
    s = fig3.scenario
    assert fig3.positions.shape == (s.steps + 1, 3, 3)
    v = np.diff(fig3.positions, axis=0) / s.sim.dt
    np.testing.assert_allclose(np.linalg.norm(v, axis=-1), s.agents.speed, atol=1e-9)
    assert np.abs(v[..., 2]).max() <= s.agents.climb_speed + 1e-9
    m = fig3.metrics()
    assert m["formation_reached"] and m["steps_inside_obstacle"] == 0
    assert m["final_altitude_error_max"] <= s.formation.eps_z
    assert np.abs(fig3.positions[-1, :, 2] - s.formation.altitude).max() < 1e-6


@pytest.mark.slow
def test_fig3_keeps_altitude_in_phase_1(fig3: ctrsim.Result) -> None:
    """Phase 1 flies at the start altitude; the climb starts only inside the cylinder."""
    starts = np.asarray(fig3.scenario.agents.altitudes)
    for i in range(3):
        transit = fig3.phase[:, i] == 1
        np.testing.assert_array_equal(fig3.positions[transit, i, 2], starts[i])


@pytest.mark.slow
def test_2d_unchanged_when_all_agents_start_in_the_plane() -> None:
    """A 3D run whose agents all start at z_d flies exactly the 2D run's (x, y) path."""
    flat = ctrsim.load_scenario("paper-fig2")
    short = {"sim.t_max": 200.0}
    flat = with_overrides(flat, short)
    lifted = with_overrides(flat, {"agents.altitudes": [50.0, 50.0, 50.0],
                                   "agents.climb_speed": 0.3, "formation.altitude": 50.0,
                                   "formation.eps_z": 2.0})  # fmt: skip
    a, b = ctrsim.simulate(flat), ctrsim.simulate(lifted)
    assert b.positions.shape[-1] == 3
    assert a.positions.tobytes() == np.ascontiguousarray(b.positions[..., :2]).tobytes()
    assert a.events == b.events


def test_3d_keys_need_altitudes_and_bounds() -> None:
    """3D keys without altitudes, a climb speed >= vbar, and a wrong count are errors."""
    s = ctrsim.load_scenario("paper-fig3")
    with pytest.raises(ctrsim.ScenarioError, match=r"agents\.climb_speed = 1 must lie in"):
        with_overrides(s, {"agents.climb_speed": 1.0})
    with pytest.raises(ctrsim.ScenarioError, match="one per agent"):
        with_overrides(s, {"agents.altitudes": [1.0, 2.0]})
    flat = ctrsim.load_scenario("paper-fig2")
    with pytest.raises(ctrsim.ScenarioError, match=r"only meaningful with agents\.altitudes"):
        with_overrides(flat, {"formation.altitude": 40.0})


def test_3d_run_writes_both_figures(tmp_path) -> None:
    """ctrsim run on a 3D scenario writes the top view and the 3D view."""
    from ctrsim.cli.main import main

    assert main(["run", "paper-fig3", "--out", str(tmp_path), "--set", "sim.t_max=20"]) == 0
    assert (tmp_path / "trajectory.png").stat().st_size > 0
    assert (tmp_path / "trajectory-3d.png").stat().st_size > 0
    back = ctrsim.Result.load(tmp_path)
    assert back.positions.shape[-1] == 3
