"""The sensing noise's random numbers (SPEC R22): a counter-based generator.

Each draw is a hash of (seed, step, agent, source, index) through splitmix64's
finaliser, not the next number of a generator's state. So a draw does not depend on
how many draws came before it, on how the run is cut into compiled calls, on a paused
step, or on the process it runs in: a run is reproducible bit for bit from sim.seed,
and the draws come in a fixed order by construction. Uniforms carry 53 bits; normals
come from two uniforms by the Box-Muller transform.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

OWN, OTHER, CELL, AGENT = 1, 2, 3, 4  # sources: an own estimate, another agent, misses


@njit(cache=True, no_cfunc_wrapper=True, inline="always")
def _mix(z):
    """splitmix64's finaliser on a uint64."""
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return z ^ (z >> np.uint64(31))


@njit(cache=True, no_cfunc_wrapper=True)
def uniform(seed, step, agent, source, index):
    """A uniform number in [0, 1) for these counters (all int64 >= 0)."""
    z = _mix(np.uint64(seed) ^ np.uint64(0x9E3779B97F4A7C15))
    z = _mix(z ^ np.uint64(step))
    z = _mix(z ^ (np.uint64(agent) << np.uint64(8)) ^ np.uint64(source))
    z = _mix(z ^ np.uint64(index))
    return float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@njit(cache=True, no_cfunc_wrapper=True)
def normal(seed, step, agent, source, index):
    """A standard normal number for these counters (Box-Muller on the uniforms of
    indices 2 index and 2 index + 1)."""
    u = uniform(seed, step, agent, source, 2 * index)
    v = uniform(seed, step, agent, source, 2 * index + 1)
    return math.sqrt(-2.0 * math.log(1.0 - u)) * math.cos(2.0 * math.pi * v)
