"""The least obstacle clearance of a run (SPEC section 6) taken chunk by chunk, with the
obstacles a chunk's bounding box is too far from skipped, is the brute-force minimum."""

from __future__ import annotations

import numpy as np

import ctrsim
from ctrsim.results.metrics import _obstacle_clearance


def _brute(s: ctrsim.Scenario, positions: np.ndarray) -> float:
    """Every point against every obstacle, as the metric defines it."""
    p = positions[..., :2]
    best = np.inf
    for o in s.obstacles:
        x0, y0, x1, y1 = o.inflated(0.0)
        dx = np.maximum(np.maximum(x0 - p[..., 0], 0.0), p[..., 0] - x1)
        dy = np.maximum(np.maximum(y0 - p[..., 1], 0.0), p[..., 1] - y1)
        best = min(best, float(np.hypot(dx, dy).min()))
    return best


def test_chunked_clearance_with_skips_is_the_brute_minimum() -> None:
    """Random walks over paper-fig1's obstacles, cut into chunks of random sizes (some
    far from every obstacle, some inside one): the chained result equals the brute
    minimum exactly (an over-eager skip fails it: checked by hand with a factor of 3)."""
    s = ctrsim.load_scenario("paper-fig1")
    rng = np.random.default_rng(31)
    lo = np.asarray(s.world.origin, float)
    hi = lo + np.asarray(s.world.size, float)
    unchanged = 0
    for _ in range(60):
        start = lo + rng.random(2) * (hi - lo)
        steps = rng.normal(0.0, rng.choice([0.05, 0.5, 3.0]), (int(rng.integers(2, 400)), 3, 2))
        positions = start + np.cumsum(steps, axis=0)
        known = np.inf
        cuts = np.sort(rng.choice(np.arange(1, len(positions)), 3, replace=False))
        for chunk in np.split(positions, cuts):
            before = known
            known = _obstacle_clearance(s, chunk, known)
            unchanged += known == before and np.isfinite(before)
        assert known == _brute(s, positions)
    assert unchanged > 10
