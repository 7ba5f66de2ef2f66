"""Checks of plain values the readers share: a finite number, and named options > 0."""

from __future__ import annotations

import math
from collections.abc import Iterable
from numbers import Real
from typing import Any


def is_finite_number(v: Any) -> bool:
    """A finite real number: not a bool, not a string, not nan or inf."""
    return isinstance(v, Real) and not isinstance(v, bool) and math.isfinite(v)


def not_positive(options: Iterable[tuple[str, Any]]) -> list[str]:
    """For each (name, value) that is no finite number > 0, the problem, naming the
    command-line option --name and the value."""
    return [f"--{name} = {v!r} must be a finite number > 0" for name, v in options
            if not (is_finite_number(v) and v > 0)]  # fmt: skip
