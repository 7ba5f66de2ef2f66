"""Plain values the readers share: a finite number, named options > 0, a value as a
problem message shows it, and a scenario key's field metadata."""

from __future__ import annotations

import math
from collections.abc import Iterable
from numbers import Real
from typing import Any


def is_finite_number(v: Any) -> bool:
    """A finite real number: not a bool, not a string, not nan or inf, and (an integer)
    within a float's range."""
    if not isinstance(v, Real) or isinstance(v, bool):
        return False
    try:
        return math.isfinite(v)
    except OverflowError:  # an integer beyond a float's range
        return False


def shown(v: Any) -> str:
    """A number as a message quotes it: repr, but an integer beyond a float's range by
    its number of digits."""
    if isinstance(v, int) and not isinstance(v, bool) and not is_finite_number(v):
        return f"an integer of {len(str(abs(v)))} digits"
    return repr(v)


def not_positive(options: Iterable[tuple[str, Any]]) -> list[str]:
    """For each (name, value) that is no finite number > 0, the problem, naming the
    command-line option --name and the value."""
    return [f"--{name} = {v!r} must be a finite number > 0" for name, v in options
            if not (is_finite_number(v) and v > 0)]  # fmt: skip


def fmt_value(v: Any) -> str:
    """A value as a problem message shows it: floats by %g, tuples as [a, b], else repr."""
    if isinstance(v, tuple):
        return "[" + ", ".join(fmt_value(x) for x in v) + "]"
    return f"{v:g}" if isinstance(v, float) else repr(v)


def param(kind: str, unit: str = "", doc: str = "", **extra: Any) -> dict[str, Any]:
    """A scenario key's field metadata: how the reader parses it (kind: "float",
    "integer", "vec2", "points", "floats", "choice" with choices, "slot" with slot, the
    name of a registry tuple, or "params", a slot's own keys), its unit and a line of
    doc (the docs' key tables come from them)."""
    return {"kind": kind, "unit": unit, "doc": doc, **extra}


def no_problems(s: Any) -> list[str]:
    """The check of a slot module with no bounds of its own (ctrsim.registry): none."""
    return []


def no_kernel_values(s: Any) -> dict[str, float]:
    """The kernel_values of a slot module with no scalars of its own: none."""
    return {}
