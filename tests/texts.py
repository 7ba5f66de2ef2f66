"""Scenario texts shared by the test modules."""

# A small valid scenario: 100 x 100 cells of 1 m, one 10 x 10 obstacle at (40, 40)
# (inflated by rho = 2 to [38, 52] x [38, 52]), three agents, target at (80, 80).
# speed * dt = 0.1 < eps_w = 0.3 < eps_g = 0.5 < eps_a = 1.0 < l/2 = 4.33.
BASE_TOML = """\
name = "base"
description = "A small valid scenario for the tests."

[world]
origin = [0.0, 0.0]
size = [100.0, 100.0]
resolution = 1.0

[[obstacles]]
corner = [40.0, 40.0]
size = [10.0, 10.0]
kind = "obstacle"

[target]
position = [80.0, 80.0]

[formation]
radius = 5.0
eps_g = 0.5
eps_a = 1.0

[agents]
speed = 1.0
detection_radius = 10.0
rho = 2.0
eps_w = 0.3
starts = [[5.0, 5.0], [10.0, 5.0], [5.0, 10.0]]

[sim]
dt = 0.1
t_max = 50.0
memory = "none"
replan = "on-change"
"""
