"""Scenario validation: every bound of SPEC section 6, and the warnings of SPEC R14."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from ..results.trajectory import RING_STEPS, kept_count, row_bytes
from ..values import fmt_value as _fmt
from .planning import check_planning
from .vehicle_checks import check_geo_origin, check_sensing, check_vehicle
from .world import cell_index

if TYPE_CHECKING:
    from .model import Scenario, Vec2

MAX_CELLS = 25_000_000
MAX_STEPS = 20_000_000
MAX_BYTES = 4 * 2**30  # what a run allocates at most (run_bytes)
MAX_MARGIN_CELLS = 100
MAX_AGENTS = 255


def _on_grid(value: float, res: float) -> bool:
    """Is value an integer multiple of res (to 1e-9 relative)?"""
    q = value / res
    return math.isfinite(q) and abs(q - round(q)) <= 1e-9 * max(1.0, abs(q))


def _check_bounds(s: Scenario) -> list[str]:
    """Every semantic bound of SPEC section 6 (types are already checked)."""
    p = _slot_problems(s)
    if p:  # a table naming no module (built without the reader): its checks are moot
        return p
    w, f, a, sim = s.world, s.formation, s.agents, s.sim
    res = w.resolution
    positive = [
        ("world.resolution", res),
        ("world.size[0]", w.size[0]),
        ("world.size[1]", w.size[1]),
        ("formation.radius", f.radius),
        ("formation.eps_g", f.eps_g),
        ("formation.eps_a", f.eps_a),
        ("agents.speed", a.speed),
        ("agents.detection_radius", a.detection_radius),
        ("agents.rho", a.rho),
        ("agents.eps_w", a.eps_w),
        ("sim.dt", sim.dt),
        ("sim.t_max", sim.t_max),
        ("sim.formation_tol", sim.formation_tol),
        ("sim.deadlock_window", sim.deadlock_window),
    ]
    if sim.hold_time is not None:
        positive.append(("sim.hold_time", sim.hold_time))
    bad = {key for key, v in positive if v <= 0}
    p.extend(f"{key} = {_fmt(v)} must be > 0" for key, v in positive if key in bad)
    grid_ok = not bad & {"world.resolution", "world.size[0]", "world.size[1]"}
    if grid_ok:  # the grid checks divide by the resolution
        grid_ok = _check_world(s, p)  # False: the area is no whole, bounded number of cells
    if not bad & {"agents.speed", "sim.dt"}:
        _check_motion(s, p, grid_ok)
        _check_3d(s, p)
        p.extend(s.target_slot.check(s))  # the target's motion (SPEC R26)
        p.extend(s.link_slot.check(s))  # the agents' link (SPEC R29)
    if "formation.radius" not in bad:
        p.extend(s.law_slot.check(s))  # the law's own keys (ctrsim.registry)
    if not bad & {"agents.speed", "formation.radius"}:
        check_vehicle(s, p)
    check_sensing(s, p)
    check_planning(s, p)
    check_geo_origin(s, p)
    _check_agents(s, p)
    if s.n_agents >= 2 and not bad & {"agents.rho", "formation.radius", "formation.eps_a"}:
        _check_placement(s, p, grid_ok)
    return p


def _slot_problems(s: Scenario) -> list[str]:
    """formation.law and vehicle.model name modules of the registry."""
    from ..registry import names  # numba: only once a scenario is checked

    p = []
    for key, slot, name in (("formation.law", "law", s.formation.law),
                            ("vehicle.model", "vehicle", s.vehicle.model)):  # fmt: skip
        if name not in names(slot):
            allowed = ", ".join(repr(c) for c in names(slot))
            p.append(f"{key} = {name!r} must be one of {allowed}")
    return p


def _check_world(s: Scenario, p: list[str]) -> bool:
    """The grid and the obstacles on it; returns whether the area is a whole number of
    cells within MAX_CELLS (the checks that need cells are moot otherwise)."""
    w = s.world
    res = w.resolution
    for k, name in enumerate(("x0", "y0")):
        if not _on_grid(w.origin[k], res):
            p.append(
                f"world.origin[{k}] = {_fmt(w.origin[k])} ({name}) must be a multiple of "
                f"world.resolution = {_fmt(res)}"
            )
    cells_ok = True
    for k, name in enumerate(("L", "W")):
        if not _on_grid(w.size[k], res):
            cells_ok = False
            p.append(
                f"world.size[{k}] = {_fmt(w.size[k])} ({name}) must be a multiple of "
                f"world.resolution = {_fmt(res)}"
            )
    cells = (w.size[0] / res) * (w.size[1] / res)  # a float: inf rather than an overflow
    if not cells <= MAX_CELLS:
        cells_ok = False
        count = f"{w.shape[0]} x {w.shape[1]} = {w.shape[0] * w.shape[1]}" if math.isfinite(
            cells) else f"{cells:g}"  # fmt: skip
        p.append(f"world: {count} cells exceeds the limit of {MAX_CELLS}")
    x1, y1 = w.origin[0] + w.size[0], w.origin[1] + w.size[1]
    for k, o in enumerate(s.obstacles):
        key = f"obstacles[{k}]"
        for axis in range(2):
            if not _on_grid(o.corner[axis] - w.origin[axis], res):
                p.append(
                    f"{key}.corner[{axis}] = {_fmt(o.corner[axis])} is off the grid "
                    f"(origin {_fmt(w.origin[axis])} + multiples of {_fmt(res)})"
                )
            if o.size[axis] <= 0:
                p.append(f"{key}.size[{axis}] = {_fmt(o.size[axis])} must be > 0")
            elif not _on_grid(o.size[axis], res):
                p.append(
                    f"{key}.size[{axis}] = {_fmt(o.size[axis])} must be a multiple of "
                    f"world.resolution = {_fmt(res)}"
                )
        ox1, oy1 = o.corner[0] + o.size[0], o.corner[1] + o.size[1]
        if o.corner[0] < w.origin[0] or o.corner[1] < w.origin[1] or ox1 > x1 or oy1 > y1:
            p.append(
                f"{key} = corner {_fmt(o.corner)} size {_fmt(o.size)} extends outside the "
                f"area [{_fmt(w.origin[0])}, {_fmt(x1)}] x [{_fmt(w.origin[1])}, {_fmt(y1)}]"
            )
    return cells_ok


def _check_agents(s: Scenario, p: list[str]) -> None:
    if s.n_agents < 2:
        p.append(f"agents.starts has {s.n_agents} agent(s); at least 2 are needed")
    if s.n_agents > MAX_AGENTS:
        p.append(f"agents.starts has {s.n_agents} agents; at most {MAX_AGENTS} are supported")


def _check_motion(s: Scenario, p: list[str], grid_ok: bool) -> None:
    f, a, sim = s.formation, s.agents, s.sim
    step = a.speed * sim.dt
    for key, v in (
        ("agents.eps_w", a.eps_w),
        ("formation.eps_g", f.eps_g),
        ("formation.eps_a", f.eps_a),
    ):
        if v > 0 and not step < v:
            p.append(
                f"{key} = {_fmt(v)} must exceed agents.speed * sim.dt = {_fmt(step)} "
                "(SPEC section 6)"
            )
    wind = math.hypot(*s.wind.velocity)  # the ground speed reaches speed + |w|
    band = s.vehicle.airspeed_range  # (or the band's v_max + |w|, SPEC R27)
    fastest = band[1] if band is not None and len(band) == 2 else a.speed
    reach = (max(fastest, a.speed) + wind) * sim.dt
    if a.detection_radius > 0 and not reach < a.detection_radius:
        by = "agents.speed * sim.dt" if wind == 0 else "(agents.speed + |wind.velocity|) * sim.dt"
        p.append(
            f"agents.detection_radius = {_fmt(a.detection_radius)} must exceed {by} = "
            f"{reach:g}: an agent must see every obstacle cell it can enter in one step "
            "(SPEC R1)"
        )
    if 0 < sim.deadlock_window < 10 * sim.dt:
        p.append(
            f"sim.deadlock_window = {_fmt(sim.deadlock_window)} must be at least "
            f"10 * sim.dt = {_fmt(10 * sim.dt)}"
        )
    if sim.t_max > 0 and sim.t_max < sim.dt:
        p.append(f"sim.t_max = {_fmt(sim.t_max)} must be >= sim.dt = {_fmt(sim.dt)}")
    if sim.t_max > 0 and not sim.t_max / sim.dt <= MAX_STEPS:  # inf included
        p.append(f"sim.t_max / sim.dt = {sim.t_max / sim.dt:.3g} steps exceeds the limit of "
                 f"{MAX_STEPS}")  # fmt: skip
    elif grid_ok and sim.t_max > 0 and 1 <= sim.record_every <= MAX_STEPS:
        _check_memory(s, p)
    if not 0 <= sim.seed < 2**63:
        p.append(f"sim.seed = {sim.seed} must lie in [0, 2^63) (the gusts' and the "
                 "sensing noise's seed)")  # fmt: skip
    if not 1 <= sim.record_every <= MAX_STEPS:
        p.append(f"sim.record_every = {sim.record_every} must lie in [1, {MAX_STEPS}] (keep "
                 "every k-th step)")  # fmt: skip
    if sim.formation_tol >= 1:
        p.append(
            f"sim.formation_tol = {_fmt(sim.formation_tol)} must be < 1 (relative to L_g and l)"
        )
    if grid_ok and a.rho > 0 and not a.rho / s.world.resolution <= MAX_MARGIN_CELLS:
        p.append(
            f"agents.rho = {_fmt(a.rho)} is {a.rho / s.world.resolution:.3g} cells; at most "
            f"{MAX_MARGIN_CELLS} cells of world.resolution = {_fmt(s.world.resolution)}"
        )
    elif grid_ok and a.rho > 0 and a.eps_w > 0:
        _check_corner_cut(s, p)


def run_bytes(s: Scenario) -> dict[str, int]:
    """What a run of s allocates at most (bytes), by part: the recorded trajectory (and
    the ring it is recorded through, with sim.record_every > 1), the agents' maps (8
    bytes a cell each), what every cell costs once (A* and Algorithm 1 work arrays, the
    true grid, the metrics' grid: 112 bytes), the agents' sensing arrays (n^2 blocks of
    the deadlock growth), the plan memo (PlanMemo's 32 MiB of copies and its 4 MiB key
    table) and a fixed part. Measured against tracemalloc
    and the arrays mapped lazily in tests/test_limits.py."""
    n, (nx, ny) = s.n_agents, s.world.shape
    row = row_bytes(s)  # every recorded column and t (ctrsim.results.trajectory)
    rows = kept_count(s.steps, s.sim.record_every)
    if s.sim.record_every > 1:
        rows += min(s.steps + 1, RING_STEPS + 1)
    return {"trajectory": rows * row, "maps": n * nx * ny * 8, "grid": nx * ny * 112,
            "sensing": 1300 * n * n + (n * n * s.dim * 8 if s.noisy else 0),
            "memo": 36 << 20, "fixed": 8 << 20}  # fmt: skip


def _check_memory(s: Scenario, p: list[str]) -> None:
    parts = run_bytes(s)
    need = sum(parts.values())
    if need > MAX_BYTES:
        nx, ny = s.world.shape
        every = s.sim.record_every
        p.append(
            f"the run needs about {need / 2**30:.2f} GiB (a trajectory of {s.steps} steps "
            f"recorded every {every}: {parts['trajectory'] / 2**30:.2f} GiB; {s.n_agents} maps "
            f"of {nx} x {ny} cells: {(parts['maps'] + parts['grid']) / 2**30:.2f} GiB); the "
            f"limit is {MAX_BYTES / 2**30:.0f} GiB: raise sim.record_every (keep every k-th "
            "step), shorten sim.t_max or coarsen sim.dt or world.resolution"
        )


def _check_corner_cut(s: Scenario, p: list[str]) -> None:
    """An agent turns for W_{j+1} within eps_w of W_j (law 9), so it leaves the waypoint
    polyline by up to eps_w; the polyline keeps the gray margin (ceil(rho / delta_r)
    cells, SPEC R3) from every black cell, so eps_w below that width keeps it off them."""
    width = s.margin_cells * s.world.resolution
    if not s.agents.eps_w < width:
        p.append(
            f"agents.eps_w = {_fmt(s.agents.eps_w)} must be < the obstacle margin {width:g} "
            f"(agents.rho = {_fmt(s.agents.rho)} rounded up to whole cells of world.resolution"
            f" = {_fmt(s.world.resolution)}): an agent cuts a waypoint's corner by up to eps_w "
            "and the margin keeps the cut off the obstacle"
        )


def _check_3d(s: Scenario, p: list[str]) -> None:
    """Section VI keys: all of them with agents.altitudes, none without."""
    a, f = s.agents, s.formation
    keys = {"agents.climb_speed": a.climb_speed, "formation.altitude": f.altitude,
            "formation.eps_z": f.eps_z}  # fmt: skip
    if a.altitudes is None:
        p.extend(f"{k} = {_fmt(v)} is only meaningful with agents.altitudes (a 3D run)"
                 for k, v in keys.items() if v is not None)  # fmt: skip
        return
    p.extend(f"{k}: missing required key for a 3D run (agents.altitudes is set)"
             for k, v in keys.items() if v is None)  # fmt: skip
    if len(a.altitudes) != len(a.starts):
        p.append(
            f"agents.altitudes has {len(a.altitudes)} values; one per agent "
            f"({len(a.starts)} starts) is needed"
        )
    if a.climb_speed is not None and not 0 < a.climb_speed < a.speed:
        p.append(
            f"agents.climb_speed = {_fmt(a.climb_speed)} must lie in (0, agents.speed = "
            f"{_fmt(a.speed)}) (SPEC section 5)"
        )
    if f.eps_z is not None and f.eps_z <= 0:
        p.append(f"formation.eps_z = {_fmt(f.eps_z)} must be > 0")
    elif (
        f.eps_z is not None and a.climb_speed is not None and not a.climb_speed * s.sim.dt < f.eps_z
    ):
        p.append(
            f"formation.eps_z = {_fmt(f.eps_z)} must exceed agents.climb_speed * sim.dt = "
            f"{_fmt(a.climb_speed * s.sim.dt)}"
        )


def _inside_area(s: Scenario, pt: Vec2) -> bool:
    (x0, y0), (L, W) = s.world.origin, s.world.size
    return x0 <= pt[0] < x0 + L and y0 <= pt[1] < y0 + W


def _cell_rect(s: Scenario, pt: Vec2) -> tuple[float, float, float, float]:
    """World rectangle of the grid cell containing pt."""
    res = s.world.resolution
    (x0, y0) = s.world.origin
    i, j = cell_index(pt[0], pt[1], x0, y0, res)
    return (x0 + i * res, y0 + j * res, x0 + (i + 1) * res, y0 + (j + 1) * res)


def _rects_meet_open(a: tuple[float, ...], b: tuple[float, ...]) -> bool:
    """Do the interiors of two (xmin, ymin, xmax, ymax) rectangles intersect?"""
    return a[0] < b[2] and b[0] < a[2] and a[1] < b[3] and b[1] < a[3]


def _check_placement(s: Scenario, p: list[str], grid_ok: bool) -> None:
    f = s.formation
    if f.eps_a >= s.side / 2 and s.n_agents >= 2:
        p.append(
            f"formation.eps_a = {_fmt(f.eps_a)} must be < l/2 = {s.side / 2:g} "
            f"(n = {s.n_agents}, l = {s.side:g}) so that l_a = l/2 - eps_a > 0"
        )
    (x0, y0), (L, W) = s.world.origin, s.world.size
    area = f"[{_fmt(x0)}, {_fmt(x0 + L)}) x [{_fmt(y0)}, {_fmt(y0 + W)})"
    tgt = s.target.position
    if not _inside_area(s, tgt):
        p.append(f"target.position = {_fmt(tgt)} lies outside the area {area}")
    elif grid_ok:
        cell = _cell_rect(s, tgt)
        for k, o in enumerate(s.obstacles):
            if _rects_meet_open(cell, o.inflated(0.0)):
                p.append(
                    f"target.position = {_fmt(tgt)} lies inside obstacles[{k}] "
                    f"(corner {_fmt(o.corner)}, size {_fmt(o.size)})"
                )
    rho = s.agents.rho
    for n, start in enumerate(s.agents.starts):
        key = f"agents.starts[{n}]"
        if not _inside_area(s, start):
            p.append(f"{key} = {_fmt(start)} lies outside the area {area}")
            continue
        if not grid_ok:
            continue
        cell = _cell_rect(s, start)
        for k, o in enumerate(s.obstacles):
            box = o.inflated(rho)
            if _rects_meet_open(cell, box):
                p.append(
                    f"{key} = {_fmt(start)} lies inside obstacles[{k}] inflated by "
                    f"agents.rho = {_fmt(rho)} (x in [{box[0]:g}, {box[2]:g}], "
                    f"y in [{box[1]:g}, {box[3]:g}]); its grid cell must be white"
                )
    _check_spacing(s, p)


def _check_spacing(s: Scenario, p: list[str]) -> None:
    """Starts closer than l_a - eps_a (in space in 3D): the least distance the formation
    keeps (Lemma 2) is broken from the start, and two agents on one point have no
    direction apart (SPEC R14)."""
    f = s.formation
    if not math.isfinite(s.switch_radius):
        p.append(f"formation.radius = {_fmt(f.radius)} is too large: D = 2 l + L_g is not finite")
        return
    if f.eps_a >= s.side / 2:
        return  # l_a is not positive: reported above
    bound = max(s.safe_distance, 0.0)
    starts = s.start_positions
    for a in range(len(starts)):
        for b in range(a + 1, len(starts)):
            d = math.dist(starts[a], starts[b])
            if d < bound or d == 0.0:
                p.append(
                    f"agents.starts[{a}] = {_fmt(starts[a])} and agents.starts[{b}] = "
                    f"{_fmt(starts[b])} are {d:g} m apart, closer than l_a - eps_a = "
                    f"{bound:g} m, the least distance the formation keeps between agents "
                    "(Lemma 2); spread the starts"
                )
