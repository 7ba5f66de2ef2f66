"""Scenario tables as the model keeps them: a slot table's params filled in, and any
table as plain TOML-ready data (a slot's own keys written in its table)."""

from __future__ import annotations

import dataclasses
from typing import Any


def default_params(table: Any, slot: str, name: str) -> None:
    """A slot table built without its params, or with another module's left at their
    defaults (dataclasses.replace of the name), gets its module's defaults; another
    module's params with values set are a TypeError naming both (they would be lost). A
    name that is no module's is left for validation to report."""
    from ..registry import module, names  # numba: only once a scenario is built

    if name not in names(slot):
        return
    own, given = module(slot, name).Params, table.params
    if given is None or (type(given) is not own and given == type(given)()):
        object.__setattr__(table, "params", own())
    elif type(given) is not own:
        raise TypeError(f"{type(table).__name__}: {given!r} are not the keys of the {slot} "
                        f"{name!r}; give params={own.__module__}.Params(...), or none for "
                        "its defaults")  # fmt: skip


def table_to_dict(obj: Any) -> dict[str, Any]:
    """Dataclass fields as lists/scalars, None values dropped, and those of a choice marked
    omit_default when at their default (so that older files and fingerprints stay)."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(obj):
        value = getattr(obj, f.name)
        if f.metadata["kind"] == "params":  # a slot's own keys, in the slot's table
            out |= table_to_dict(value) if value is not None else {}
            continue
        if value is None or (f.metadata.get("omit_default") and value == f.default):
            continue
        if f.metadata["kind"] in ("points", "timed_points"):
            value = [list(p) for p in value]
        elif f.metadata["kind"] in ("vec2", "floats"):
            value = list(value)
        out[f.name] = value
    return out
