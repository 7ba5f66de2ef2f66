"""Unit behaviour of the control laws, without the simulator (eqs. 9-22, SPEC R10-R14)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from ctrsim.control import (
    follower_velocity,
    leader_velocity,
    saturation,
    slot_positions,
    transit_velocity,
)

TARGET = np.array([3.0, -2.0])
L_G, EPS_G, SPEED = 10.0, 1.0, 2.0
L_A, EPS_A = 6.66, 2.0
HEADING = np.array([0.6, 0.8])


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


@pytest.mark.parametrize("angle", np.linspace(0, 2 * math.pi, 13)[:-1])
def test_leader_on_circle_turns_counter_clockwise(angle: float) -> None:
    """On C(p_g, L_g) the leader moves tangentially, counter-clockwise."""
    p = TARGET + L_G * np.array([math.cos(angle), math.sin(angle)])
    v = leader_velocity(p, TARGET, L_G, EPS_G, SPEED, HEADING)
    assert _cross(p - TARGET, v) == pytest.approx(SPEED * L_G)
    assert float(np.dot(v, p - TARGET)) == pytest.approx(0.0, abs=1e-12)


def test_leader_at_east_point_moves_north() -> None:
    """(14) with v_r = (-1, 0) gives v_t = (0, 1): north at the east point."""
    v = leader_velocity(TARGET + [L_G, 0.0], TARGET, L_G, EPS_G, SPEED, HEADING)
    np.testing.assert_allclose(v, [0.0, SPEED], atol=1e-12)


@pytest.mark.parametrize("d", [L_G + EPS_G, L_G + EPS_G + 1e-6, 25.0, 400.0])
def test_leader_outside_band_heads_to_target(d: float) -> None:
    """sigma_1 = 1 at and beyond L_g + eps_g: straight at the target."""
    p = TARGET + d * np.array([0.6, -0.8])
    v = leader_velocity(p, TARGET, L_G, EPS_G, SPEED, HEADING)
    np.testing.assert_allclose(v, SPEED * (TARGET - p) / d, atol=1e-12)


@pytest.mark.parametrize("d", [L_G - EPS_G, L_G - EPS_G - 1e-6, 4.0, 0.5])
def test_leader_inside_band_heads_away(d: float) -> None:
    """sigma_1 = -1 at and below L_g - eps_g: straight away from the target."""
    p = TARGET + d * np.array([-0.8, 0.6])
    v = leader_velocity(p, TARGET, L_G, EPS_G, SPEED, HEADING)
    np.testing.assert_allclose(v, SPEED * (p - TARGET) / d, atol=1e-12)


@pytest.mark.parametrize("frac", [-0.75, -0.25, 0.25, 0.5, 0.9])
def test_leader_in_band_blends_radial_and_tangential(frac: float) -> None:
    """Inside the band v_p = sigma v_r + (1 - |sigma|) v_t with sigma = (d - L_g) / eps_g."""
    p = TARGET + np.array([0.0, L_G + frac * EPS_G])
    v = leader_velocity(p, TARGET, L_G, EPS_G, SPEED, HEADING)
    v_r = np.array([0.0, -1.0])
    v_t = np.array([v_r[1], -v_r[0]])
    v_p = frac * v_r + (1 - abs(frac)) * v_t
    np.testing.assert_allclose(v, SPEED * v_p / np.linalg.norm(v_p), atol=1e-12)


def test_leader_at_target_keeps_heading() -> None:
    """SPEC R14: at the target exactly the direction is undefined; keep the heading."""
    np.testing.assert_allclose(
        leader_velocity(TARGET, TARGET, L_G, EPS_G, SPEED, HEADING), SPEED * HEADING
    )


@pytest.mark.parametrize(
    ("d", "expected"),
    [
        (0.0, 1.0),
        (L_A - EPS_A - 1e-9, 1.0),
        (L_A - EPS_A, 1.0),
        (L_A, 0.5),
        (L_A + EPS_A / 2, 0.25),
        (L_A + EPS_A, 0.0),
        (L_A + EPS_A + 1e-9, 0.0),
        (100.0, 0.0),
    ],
)
def test_saturation_bands(d: float, expected: float) -> None:
    """s(d) is 1 below l_a - eps_a, 0 above l_a + eps_a, linear in between (R10)."""
    assert saturation(d, L_A, EPS_A) == pytest.approx(expected, abs=1e-9)


@pytest.mark.parametrize("theta", [0.0, 1.0, -2.5, math.pi])
def test_slots_for_three_agents(theta: float) -> None:
    """p_g2 = L_g phi(theta - 2pi/3), p_g3 = L_g phi(theta - 4pi/3) (Lemmas 2-3, R11)."""
    leader = TARGET + 17.0 * np.array([math.cos(theta), math.sin(theta)])
    slots = slot_positions(leader, TARGET, L_G, 3)

    def phi(a: float) -> np.ndarray:
        return np.array([math.cos(a), math.sin(a)])

    np.testing.assert_allclose(slots[0], TARGET + L_G * phi(theta), atol=1e-12)
    np.testing.assert_allclose(slots[1], TARGET + L_G * phi(theta - 2 * math.pi / 3), atol=1e-12)
    np.testing.assert_allclose(slots[2], TARGET + L_G * phi(theta + 2 * math.pi / 3), atol=1e-12)


@pytest.mark.parametrize("n", [2, 3, 4, 7])
def test_slots_form_regular_polygon_clockwise(n: int) -> None:
    """Slots lie on the circle, side 2 L_g sin(pi/n), each clockwise of the previous."""
    slots = slot_positions(TARGET + [5.0, 1.0], TARGET, L_G, n)
    np.testing.assert_allclose(np.linalg.norm(slots - TARGET, axis=1), L_G)
    sides = np.linalg.norm(slots - np.roll(slots, -1, axis=0), axis=1)
    np.testing.assert_allclose(sides, 2 * L_G * math.sin(math.pi / n))
    for k in range(n - 1):
        assert _cross(slots[k] - TARGET, slots[k + 1] - TARGET) < 0 or n == 2


def test_first_follower_far_heads_to_slot() -> None:
    """d_12 > l_a + eps_a: sigma_2 = 0, straight at the slot."""
    p, slot, leader = np.array([0.0, 0.0]), np.array([3.0, 4.0]), np.array([-20.0, 0.0])
    v = follower_velocity(p, slot, leader[None], L_A, EPS_A, SPEED, HEADING)
    np.testing.assert_allclose(v, SPEED * np.array([0.6, 0.8]))


def test_first_follower_close_moves_away_from_leader() -> None:
    """d_12 < l_a - eps_a: sigma_2 = 1, straight away from the leader, whatever the slot."""
    p, slot, leader = np.array([0.0, 0.0]), np.array([3.0, 4.0]), np.array([1.0, 1.0])
    v = follower_velocity(p, slot, leader[None], L_A, EPS_A, SPEED, HEADING)
    np.testing.assert_allclose(v, -SPEED * np.array([1.0, 1.0]) / math.sqrt(2))


def test_first_follower_in_band_uses_unit_away_vector() -> None:
    """(19): A_2's v_a2 is the unit vector, not weighted by s (unlike A_3's (20))."""
    p, slot = np.array([0.0, 0.0]), np.array([0.0, 10.0])
    leader = np.array([L_A, 0.0])  # d_12 = l_a: sigma_2 = 1/2
    v = follower_velocity(p, slot, leader[None], L_A, EPS_A, SPEED, HEADING)
    v_p = 0.5 * np.array([-1.0, 0.0]) + 0.5 * np.array([0.0, 1.0])
    np.testing.assert_allclose(v, SPEED * v_p / np.linalg.norm(v_p), atol=1e-12)


def test_ordinary_follower_weights_each_lower_agent() -> None:
    """(18)-(21): sigma_3 = s(min d), v_a3 = sum_j s(d_j3) (p_3 - p_j)/d_j3."""
    p, slot = np.array([0.0, 0.0]), np.array([0.0, -10.0])
    lower = np.array([[L_A, 0.0], [0.0, L_A + EPS_A / 2]])  # s = 0.5 and s = 0.25
    v = follower_velocity(p, slot, lower, L_A, EPS_A, SPEED, HEADING)
    v_a = 0.5 * np.array([-1.0, 0.0]) + 0.25 * np.array([0.0, -1.0])
    v_p = 0.5 * v_a + 0.5 * np.array([0.0, -1.0])
    np.testing.assert_allclose(v, SPEED * v_p / np.linalg.norm(v_p), atol=1e-12)


def test_ordinary_follower_ignores_far_agents() -> None:
    """With every lower agent beyond l_a + eps_a, A_3 heads straight at its slot."""
    p, slot = np.array([0.0, 0.0]), np.array([-6.0, 8.0])
    lower = np.array([[30.0, 0.0], [0.0, -40.0]])
    v = follower_velocity(p, slot, lower, L_A, EPS_A, SPEED, HEADING)
    np.testing.assert_allclose(v, SPEED * np.array([-0.6, 0.8]))


def test_follower_guard_when_terms_cancel() -> None:
    """SPEC R14: v_p = 0 (avoidance exactly opposes the slot) keeps the previous heading."""
    p, leader = np.array([0.0, 0.0]), np.array([L_A, 0.0])  # sigma_2 = 1/2, away = (-1, 0)
    slot = np.array([5.0, 0.0])  # towards the slot = (1, 0)
    v = follower_velocity(p, slot, leader[None], L_A, EPS_A, SPEED, HEADING)
    np.testing.assert_allclose(v, SPEED * HEADING)


def test_follower_guard_on_slot_and_on_other_agent() -> None:
    """SPEC R14: on its slot, or on top of a lower agent, the follower keeps its heading."""
    p = np.array([1.0, 2.0])
    far = np.array([[50.0, 50.0]])
    np.testing.assert_allclose(
        follower_velocity(p, p.copy(), far, L_A, EPS_A, SPEED, HEADING), SPEED * HEADING
    )
    np.testing.assert_allclose(
        follower_velocity(p, [9.0, 9.0], p[None], L_A, EPS_A, SPEED, HEADING), SPEED * HEADING
    )


def test_laws_keep_constant_speed() -> None:
    """Every law returns a velocity of norm vbar at random points."""
    rng = np.random.default_rng(3)
    for _ in range(200):
        p, q, r, s = rng.uniform(-30, 30, size=(4, 2))
        for v in (
            leader_velocity(p, TARGET, L_G, EPS_G, SPEED, HEADING),
            follower_velocity(p, q, r[None], L_A, EPS_A, SPEED, HEADING),
            follower_velocity(p, q, np.stack([r, s]), L_A, EPS_A, SPEED, HEADING),
            transit_velocity(p, q, SPEED),
        ):
            assert np.linalg.norm(v) == pytest.approx(SPEED, rel=1e-12)


def test_transit_velocity_points_at_waypoint() -> None:
    """Law (9): speed vbar along W_j - p; no direction when p = W_j."""
    np.testing.assert_allclose(transit_velocity([1.0, 1.0], [4.0, 5.0], 2.0), [1.2, 1.6])
    with pytest.raises(ValueError, match="waypoint equals position"):
        transit_velocity([1.0, 1.0], [1.0, 1.0], 2.0)


def test_leader_converges_to_circle_from_inside_and_outside() -> None:
    """Lemma 1 on the law alone: V_1 never increases outside the eps_g band; d -> L_g."""
    dt = 0.05
    for start in ([0.3, 0.2], [40.0, -25.0]):
        p = TARGET + np.array(start)
        heading = HEADING.copy()
        values = []
        for _ in range(4000):
            d = float(np.linalg.norm(p - TARGET))
            values.append((0.25 * (d**2 - L_G**2) ** 2, abs(d - L_G) > EPS_G))
            v = leader_velocity(p, TARGET, L_G, EPS_G, SPEED, heading)
            heading = v / SPEED
            p = p + dt * v
        for (v0, outside), (v1, _) in itertools.pairwise(values):
            if outside:
                assert v1 <= v0 * (1 + 1e-12)
        assert abs(np.linalg.norm(p - TARGET) - L_G) < 0.02
