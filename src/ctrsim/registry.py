"""The step's slots: every formation law and every vehicle model, one module each.

A slot module defines

- ``NAME`` (str): the name the scenario takes (``formation.law``, ``vehicle.model``; a
  target's motion is chosen by the [target] keys given, SPEC R26);
- ``Params``: a frozen dataclass of its own keys in that table, each field's metadata
  made by ``ctrsim.values.param`` (kind, unit, doc); the scenario schema, its
  defaults, the type checks and the docs' key tables come from it;
- ``check(scenario) -> list[str]``: its bounds and cross-checks, as problem texts;
- ``CAPABILITIES`` (a frozenset of str): what callers may ask of it (``CAPABILITIES``
  below lists them); callers ask for a capability, never for a name;
- ``KERNEL_FIELDS`` (dict of name to default) and ``kernel_values(scenario)``: the
  scalars its compiled kernel reads from the run's ``state.Params``, and their values
  for a scenario (the defaults when another module fills the slot);
- its compiled kernel: ``command`` for a law (SPEC R19), ``move`` for a vehicle model
  (SPEC R16), ``move_target`` for a target motion (R26), ``hear`` for a link (R29),
  each of the form of the paper law's, the point model's, the still target's and the
  perfect link's.

A law also defines ``smallest_circle(scenario)`` (m, the tightest circle a follower
flies); a vehicle model ``min_turn_radius(scenario)`` (m, 0 for one that turns at once);
a target motion ``track(scenario)`` (its rows for the step) and, if it moves,
``states(scenario, steps)`` (where it is at those steps: ctrsim.results.formed's
target_states, which the figures read).

A new law, model, target motion or link is one module and its line in ``LAWS``,
``VEHICLES``, ``TARGETS`` or ``LINKS``: the compiled dispatch (``dispatch``) is
generated from these tuples. The scenario selects a law by formation.law and a model by
vehicle.model, the target motion by target.velocity or target.path (ctrsim.targets), and
the link by the [comms] table (ctrsim.links: the radio when a key is given). Append,
never reorder: an index is a run's id of its module, and numba's cache of the step does
not see this file change (after adding a module, clear the ``__pycache__`` folders of
ctrsim once).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from types import ModuleType

from numba import njit

from .control import paper, phase_lock
from .links import perfect, radio
from .targets import moving, still
from .vehicles import fixed_wing, point

LAWS: tuple[ModuleType, ...] = (paper, phase_lock)  # formation.law: SPEC sections 4-5, R20
VEHICLES: tuple[ModuleType, ...] = (point, fixed_wing)  # vehicle.model: SPEC R16
TARGETS: tuple[ModuleType, ...] = (still, moving)  # how p_g moves: SPEC R26 (still: the paper's)
LINKS: tuple[ModuleType, ...] = (perfect, radio)  # what agents hear: SPEC R29

CAPABILITIES = {
    "turn_rate_state": "a heading and a turn rate carried from step to step (SPEC R16): "
    "agents.headings sets the first heading",
    "records_turn_rate": "the trajectory records each step's turn rate; the turn metrics",
    "turn_rate_action": "a caller may command the turn rate (Simulation.step turn_rates, "
    "the env's actions); the module defines turn_command(scenario, psi, cx, cy, feed)",
    "passes_waypoints": "a waypoint counts reached when the agent crosses the line "
    "through it (SPEC R18b)",
    "forward_only": "cannot hover or stop: a fixed-wing airframe to MAVLink and QGC",
    "hears": "agents know each other by messages (SPEC R29): beliefs, claimed ranks, "
    "rank conflicts and the link's metrics",
    "moves": "the target moves (SPEC R26): the laws fly in its frame, plans go stale as "
    "its cell moves, and figures draw its path",
}
SLOTS = {"law": LAWS, "vehicle": VEHICLES, "target": TARGETS, "link": LINKS}  # slot kinds


def names(slot: str) -> tuple[str, ...]:
    """The NAMEs of a slot kind's modules (a key of SLOTS), in registry order."""
    return tuple(m.NAME for m in SLOTS[slot])


def module(slot: str, name: str) -> ModuleType:
    """The module of a slot kind named name; a ValueError listing the names otherwise."""
    for m in SLOTS[slot]:
        if name == m.NAME:
            return m
    raise ValueError(f"{slot} {name!r} is not one of {', '.join(map(repr, names(slot)))}")


def index(slot: str, name: str) -> int:
    """The index of a slot kind's module named name: its id in the run's state.Params."""
    return SLOTS[slot].index(module(slot, name))


def kernel_fields() -> dict[str, object]:
    """Every slot module's kernel scalars and their defaults, in registry order; a name
    two modules declare is an error (state.Params has one field a name)."""
    out: dict[str, object] = {}
    for m in (m for modules in SLOTS.values() for m in modules):
        for name, default in m.KERNEL_FIELDS.items():
            if name in out:
                raise ValueError(f"{m.__name__}.KERNEL_FIELDS: {name!r} is declared twice")
            out[name] = default
    return out


def dispatch(kernels: Sequence[Callable], arguments: Sequence[str], what: str) -> Callable:
    """A compiled function ``f(index, *arguments)`` that calls ``kernels[index]`` with the
    arguments and returns what it returns; an index without a kernel raises ValueError.
    Generated from the registry's tuples (the step's law and plant stages), inlined
    where it is called, as hand-written branches would be."""
    args = ", ".join(arguments)
    lines = [f"def dispatch(which, {args}):"]
    for k in range(len(kernels)):
        lines += [f"    if which == {k}:", f"        return kernel_{k}({args})"]
    lines.append(
        f"    raise ValueError('no {what} of that index (ctrsim.registry): after a module "
        "was added, numba may hold a stale compile of the step; clear the "
        "__pycache__ folders of ctrsim')"
    )
    scope = {f"kernel_{k}": kernel for k, kernel in enumerate(kernels)}
    exec(compile("\n".join(lines), f"<ctrsim.registry.dispatch of {what}>", "exec"), scope)
    return njit(no_cfunc_wrapper=True, inline="always")(scope["dispatch"])
