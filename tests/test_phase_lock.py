"""The phase-lock formation law (SPEC R20), the slot check (R21) and formation_time_1pct."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ctrsim
from ctrsim.angles import wrap_kernel
from ctrsim.control import phase_lock
from ctrsim.control.phase_lock import circle_radius_kernel
from ctrsim.results.metrics import Tally, slot_order_ok
from ctrsim.scenario import with_overrides
from test_ngon import random_polygon_scenario


def locked(s: ctrsim.Scenario, **changes) -> ctrsim.Scenario:
    return with_overrides(s, {"formation.law": "phase-lock", **changes})


# ------------------------------------------------------------------ the keys


def test_the_gains_default_to_r20s_measured_values_scaled_with_l_g() -> None:
    """k_phi = 0.1 L_g^2 and u_max = 0.45 L_g: 10 and 4.5 at L_g = 10 (SPEC R20)."""
    s = locked(ctrsim.load_scenario("paper-fig1"))
    assert phase_lock.gains(s) == (10.0, 4.5)
    wide = with_overrides(ctrsim.load_scenario("ring-12"), {"formation.law": "phase-lock",
                                                            "formation.radius": 20.0})  # fmt: skip
    assert phase_lock.gains(wide) == (pytest.approx(40.0), 9.0)
    own = locked(s, **{"formation.phase_gain": 3.0, "formation.max_radius_offset": 2.0})
    assert phase_lock.gains(own) == (3.0, 2.0)
    assert ctrsim.loads_scenario(own.to_toml()) == own


@pytest.mark.parametrize(("changes", "message"), [
    ({"formation.max_radius_offset": 5.0}, r"max_radius_offset = 5 must lie in \(0, formation"),
    ({"formation.max_radius_offset": 0.0}, "max_radius_offset = 0 must lie in"),
    ({"formation.phase_gain": -1.0}, "phase_gain = -1 must be > 0"),
])  # fmt: skip
def test_the_phase_lock_bounds_are_checked(changes, message: str) -> None:
    with pytest.raises(ctrsim.ScenarioError, match=message):
        locked(ctrsim.load_scenario("paper-fig1"), **changes)


def test_the_phase_lock_keys_need_the_phase_lock_law() -> None:
    with pytest.raises(ctrsim.ScenarioError, match=r'only meaningful with formation\.law = "phase'):
        with_overrides(ctrsim.load_scenario("paper-fig1"), {"formation.phase_gain": 3.0})


# ------------------------------------------------------------------ the law's parts


def test_wrap_is_into_minus_pi_pi() -> None:
    cases = [(0.0, 0.0), (math.pi, math.pi), (-math.pi, math.pi),
             (3 * math.pi / 2, -math.pi / 2), (-5.0, -5.0 + 2 * math.pi)]  # fmt: skip
    for angle, wrapped in cases:
        assert wrap_kernel(angle) == pytest.approx(wrapped)


def test_a_follower_ahead_of_its_slot_flies_a_wider_circle() -> None:
    """Leader at angle 0 on C((0,0), 10): rank 2 of 3 belongs at -120 degrees. At -100
    degrees it is 20 degrees ahead (counter-clockwise), at -140 behind; the offset is
    k_phi e clipped to u_max."""
    at = lambda deg: (10 * math.cos(math.radians(deg)), 10 * math.sin(math.radians(deg)))  # noqa: E731
    angles = (False, np.zeros(2))  # angle spacing: no time-phase table
    ahead = circle_radius_kernel(*at(-100), 10.0, 0.0, 0.0, 0.0, 10.0, 3, 2, 3.0, 4.5, *angles)
    behind = circle_radius_kernel(*at(-140), 10.0, 0.0, 0.0, 0.0, 10.0, 3, 2, 3.0, 4.5, *angles)
    assert ahead == pytest.approx(10.0 + 3.0 * math.radians(20.0))
    assert behind == pytest.approx(10.0 - 3.0 * math.radians(20.0))
    far = circle_radius_kernel(*at(60), 10.0, 0.0, 0.0, 0.0, 10.0, 3, 2, 3.0, 4.5, *angles)
    assert far == 14.5  # 180 degrees ahead: clipped


# ------------------------------------------------------------------ what it achieves

DRAWS = [(n, seed) for n in range(3, 9) for seed in range(5)]


@pytest.fixture(scope="module")
def paired() -> list[tuple[ctrsim.Scenario, dict, dict]]:
    """Both laws on the same obstacle-free random starts (Theorem 1's hypothesis)."""
    out = []
    for n, seed in DRAWS:
        s = random_polygon_scenario(n, seed)
        out.append((s, ctrsim.simulate(s).metrics(), ctrsim.simulate(locked(s)).metrics()))
    return out


@pytest.mark.slow
def test_phase_lock_forms_in_a_third_of_the_paper_laws_time(paired) -> None:
    """The issue's target: median formation_time_1pct at most 1/3 of the paper law's on
    the same 30 draws (n = 3..8; a run that never gets within 1 % counts as its t_max)."""

    def median(which: int) -> float:
        return float(np.median([m[which]["formation_time_1pct"] or s.sim.t_max
                                for s, *m in paired]))  # fmt: skip

    assert median(1) <= median(0) / 3


@pytest.mark.slow
def test_phase_lock_ends_within_a_thousandth_of_the_side(paired) -> None:
    """Final side error below 1e-3 l in at least 95 % of runs (the paper's law: about
    1e-2 l at 800 s), every run with its slots in order, none closer than l_a - eps_a."""
    tight = [m["final_side_error_max"] < 1e-3 * s.side for s, _, m in paired]
    assert np.mean(tight) >= 0.95
    assert all(m["slot_order_ok"] and m["formation_reached"] for _, _, m in paired)
    assert all(m["min_interagent_distance"] >= s.l_a - s.formation.eps_a for s, _, m in paired)


@pytest.mark.parametrize("name", ["ring-6", "paper-fig3"])
def test_the_compiled_law_is_the_references(name: str) -> None:
    """Bit for bit, in 2D and in 3D."""
    s = locked(ctrsim.load_scenario(name), **{"sim.t_max": 300.0})
    fast, slow = ctrsim.simulate(s), ctrsim.simulate(s, engine="reference")
    assert fast.positions.tobytes() == slow.positions.tobytes()
    assert fast.events == slow.events


def test_phase_lock_keeps_lemma_2s_bound_in_3d() -> None:
    """SPEC R5-3D: the paper's law comes to 4.16 m on paper-fig3 against l_a - eps_a =
    4.66; phase-lock, avoiding first, keeps the bound there and from random 3D starts."""
    s = ctrsim.load_scenario("paper-fig3")
    bound = s.l_a - s.formation.eps_a
    assert ctrsim.simulate(s).metrics()["min_interagent_distance"] < bound
    assert ctrsim.simulate(locked(s)).metrics()["min_interagent_distance"] >= bound
    rng = np.random.default_rng(5)
    for _ in range(4):
        changes = {"agents.altitudes": rng.uniform(0.0, 120.0, 3).round(1).tolist()}
        m = ctrsim.simulate(locked(s, **changes)).metrics()
        assert m["min_interagent_distance"] >= bound


# ------------------------------------------------------------------ R21 and the 1 % time


def test_a_swapped_slot_order_is_not_a_formation() -> None:
    """Three agents on the triangle, ranks 2 and 3 exchanged: the sides are perfect, but
    the order is not, so slot_order_ok (and with it formation_reached) is False."""
    s = ctrsim.load_scenario("paper-fig1")
    gx, gy = s.target.position
    angles = np.array([0.0, -2 * np.pi / 3, -4 * np.pi / 3])
    final = np.column_stack([gx + 10 * np.cos(angles), gy + 10 * np.sin(angles)])
    still = (np.asarray(s.target.position), np.zeros(2))
    assert slot_order_ok(s, final, np.array([1, 2, 3]), *still)
    assert not slot_order_ok(s, final, np.array([1, 3, 2]), *still)
    assert not slot_order_ok(s, final, np.array([1, 2, 0]), *still)
    held = np.repeat(final[None], 1000, axis=0)
    swapped = ctrsim.Result(s, np.arange(1000) * 0.1, held, np.full((1000, 3), 2, np.int8),
                            np.array([1, 3, 2]), [])  # fmt: skip
    m = swapped.metrics()  # SPEC R21b: the order is checked at every step of the hold
    assert m["time_to_formation"] is None and not m["formation_reached"]


def test_formation_time_1pct_is_the_last_loose_step_plus_one() -> None:
    """Side errors above 1 % of l until step 4,999 (across the Tally's blocks), below
    after: 500.0 s; loose again at the last step: None."""
    s = ctrsim.load_scenario("paper-fig1")
    gx, gy = s.target.position
    angles = np.array([0.0, -2 * np.pi / 3, -4 * np.pi / 3])
    good = np.column_stack([gx + 10 * np.cos(angles), gy + 10 * np.sin(angles)])
    pos = np.repeat(good[None], 9000, axis=0)
    pos[:5000, 1, 0] += 1.0  # a side off by about 0.9 m, 5 % of l
    ranks = np.array([1, 2, 3])
    tally = Tally(s)
    tally.add({"positions": pos[:3000]}, ranks)
    tally.add({"positions": pos[3000:]}, ranks)
    assert tally.figures()["formation_time_1pct"] == 500.0
    pos[-1, 1, 0] += 1.0
    tally = Tally(s)
    tally.add({"positions": pos}, ranks)
    assert tally.figures()["formation_time_1pct"] is None


@pytest.mark.slow
def test_the_phase_lock_built_ins() -> None:
    """ring-12-phase-lock (the 12-gon at L_g = 30, which takes the paper's law over
    2,000 s) forms before 600 s; phase-lock-fig1 forms, keeping the bound, nothing inside."""
    ring = ctrsim.simulate(ctrsim.load_scenario("ring-12-phase-lock")).metrics()
    assert ring["formation_reached"] and ring["time_to_formation"] < 600.0
    s = ctrsim.load_scenario("phase-lock-fig1")
    m = ctrsim.simulate(s).metrics()
    assert m["formation_reached"] and m["steps_inside_obstacle"] == 0
    assert m["min_interagent_distance"] >= s.l_a - s.formation.eps_a
    assert m["final_side_error_max"] < 1e-3 * s.side
