"""The strict TOML reader and writer shared by the scenario and the sweep loaders.

`_Reader` converts raw TOML tables into dataclasses whose fields carry a `kind` in their
metadata, collecting every problem instead of stopping at the first; `dump_toml` writes
the plain data back; `packaged_names` and `read_toml_source` find a file by path or by
the name of one shipped in a data folder of ctrsim (scenarios/, sweeps/).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import tomllib
from collections.abc import Iterable
from importlib import resources
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..values import fmt_value, shown

if TYPE_CHECKING:
    from .model import Vec2


_TOML_ESCAPES = {"\\": "\\\\", '"': '\\"', "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f",
                 "\r": "\\r"}  # fmt: skip


def _toml_char(c: str) -> str:
    """One character of a TOML basic string, escaped where TOML requires it."""
    if c in _TOML_ESCAPES:
        return _TOML_ESCAPES[c]
    if ord(c) < 0x20 or ord(c) == 0x7F:
        return f"\\u{ord(c):04x}"
    return c


def _toml_value(value: Any) -> str:
    """One TOML value: strings, booleans, finite numbers and nested lists."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, str):
        return '"' + "".join(_toml_char(c) for c in value) + '"'
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {type(value).__name__} to TOML")


def dump_toml(data: dict[str, Any]) -> str:
    """Write a dict of scalars, tables and arrays of tables as TOML (enough for ctrsim files)."""
    lines: list[str] = []
    tables: list[tuple[str, dict[str, Any]]] = []
    arrays: list[tuple[str, list[dict[str, Any]]]] = []
    for key, value in data.items():
        if isinstance(value, dict):
            tables.append((key, value))
        elif isinstance(value, list) and value and all(isinstance(v, dict) for v in value):
            arrays.append((key, value))
        else:
            lines.append(f"{key} = {_toml_value(value)}")
    for key, table in tables:
        lines.append(f"\n[{key}]")
        lines.extend(f"{k} = {_toml_value(v)}" for k, v in table.items())
    for key, items in arrays:
        for item in items:
            lines.append(f"\n[[{key}]]")
            lines.extend(f"{k} = {_toml_value(v)}" for k, v in item.items())
    return "\n".join(lines) + "\n"


class _Reader:
    """Collects every problem while converting raw TOML data into dataclasses."""

    def __init__(self) -> None:
        self.problems: list[str] = []
        self.failed: list[str] = []  # key paths that could not be read

    def number(self, path: str, value: Any) -> float | None:
        if isinstance(value, bool) or not isinstance(value, int | float):
            self.problems.append(f"{path} = {value!r} must be a number")
            return None
        try:
            number = float(value)
        except OverflowError:
            number = math.inf
        if not math.isfinite(number):
            quoted = value if isinstance(value, float) else f"{number} ({shown(value)})"
            self.problems.append(f"{path} = {quoted} must be finite")
            return None
        return number

    def integer(self, path: str, value: Any) -> int | None:
        if isinstance(value, bool) or not isinstance(value, int):
            self.problems.append(f"{path} = {value!r} must be an integer")
            return None
        return value

    def vec2(self, path: str, value: Any) -> Vec2 | None:
        if not isinstance(value, list | tuple) or len(value) != 2:
            self.problems.append(f"{path} = {value!r} must be a list of 2 numbers [x, y]")
            return None
        x, y = (self.number(f"{path}[{k}]", v) for k, v in enumerate(value))
        return None if x is None or y is None else (x, y)

    def points(self, path: str, value: Any) -> tuple[Vec2, ...] | None:
        if not isinstance(value, list | tuple):
            self.problems.append(f"{path} = {value!r} must be a list of [x, y] points")
            return None
        pts = [self.vec2(f"{path}[{k}]", v) for k, v in enumerate(value)]
        if any(p is None for p in pts):
            return None
        return tuple(p for p in pts if p is not None)

    def timed_points(self, path: str, value: Any) -> tuple[tuple[float, ...], ...] | None:
        if not isinstance(value, list | tuple) or not value:
            self.problems.append(f"{path} = {value!r} must be a list of [t, x, y] points")
            return None
        rows = []
        for k, v in enumerate(value):
            if not isinstance(v, list | tuple) or len(v) != 3:
                self.problems.append(f"{path}[{k}] = {v!r} must be a list of 3 numbers [t, x, y]")
                return None
            row = tuple(self.number(f"{path}[{k}][{c}]", x) for c, x in enumerate(v))
            if any(x is None for x in row):
                return None
            rows.append(row)
        return tuple(rows)

    def floats(self, path: str, value: Any) -> tuple[float, ...] | None:
        if not isinstance(value, list | tuple):
            self.problems.append(f"{path} = {value!r} must be a list of numbers")
            return None
        values = [self.number(f"{path}[{k}]", v) for k, v in enumerate(value)]
        if any(v is None for v in values):
            return None
        return tuple(v for v in values if v is not None)

    def convert(self, path: str, meta: dict[str, Any], value: Any) -> Any:
        kind = meta["kind"]
        if kind == "float":
            return self.number(path, value)
        if kind == "integer":
            return self.integer(path, value)
        if kind == "vec2":
            return self.vec2(path, value)
        if kind == "points":
            return self.points(path, value)
        if kind == "floats":
            return self.floats(path, value)
        if kind == "timed_points":
            return self.timed_points(path, value)
        if kind in ("choice", "slot"):
            choices = meta["choices"] if kind == "choice" else _slot_names(meta["slot"])
            if value not in choices:
                allowed = ", ".join(repr(c) for c in choices)
                self.problems.append(f"{path} = {value!r} must be one of {allowed}")
                return None
            return value
        raise AssertionError(kind)

    def table(self, cls: type, path: str, raw: Any) -> Any:
        """Build dataclass cls from the TOML table raw.

        A key that is missing or unreadable gets a stand-in value and its path goes into
        self.failed, so the bounds of the other keys can still be checked (and problems
        that involve a failed key are not reported twice).
        """
        fields = {f.name: f for f in dataclasses.fields(cls) if f.metadata["kind"] != "params"}
        slot = next((f for f in fields.values() if f.metadata["kind"] == "slot"), None)
        owners = _slot_keys(slot.metadata["slot"]) if slot else {}  # a slot's own keys
        if not isinstance(raw, dict):
            if raw is None:
                self.problems.append(f"[{path}]: missing required table")
            else:
                self.problems.append(f"{path} must be a table, got {raw!r}")
            raw = {}
        for key in raw:
            if key not in fields and key not in owners:
                known = [*fields, *owners]
                self.problems.append(f"{path}.{key}: unknown key{did_you_mean(key, known)} "
                                     f"(known keys: {', '.join(known)})")  # fmt: skip
        values = self._fields(fields, path, raw)
        if slot is not None and f"{path}.{slot.name}" not in self.failed:
            name = values.get(slot.name, slot.default)
            values["params"] = self._slot_params(slot, name, path, raw, owners)
        elif slot is not None:  # the name is unreadable: which keys belong is moot
            values["params"] = None
        return cls(**values)

    def _slot_params(self, slot: Any, name: str, path: str, raw: dict[str, Any],
                     owners: dict[str, list[str]]) -> Any:  # fmt: skip
        """The Params of the module filling slot (named name) from raw's keys of its own;
        keys of other modules of the slot are problems that name their owners."""
        from ..registry import module  # numba: only once a scenario is read

        chosen = module(slot.metadata["slot"], name)
        mine = {f.name for f in dataclasses.fields(chosen.Params)}
        for key in raw:
            if key in owners and key not in mine:
                which = " or ".join(f'{path}.{slot.name} = "{o}"' for o in owners[key])
                self.problems.append(f"{path}.{key} = {fmt_value(raw[key])} is only "
                                     f"meaningful with {which}")  # fmt: skip
        own = {f.name: f for f in dataclasses.fields(chosen.Params)}
        return chosen.Params(**self._fields(own, path, {k: raw[k] for k in raw if k in mine}))

    def _fields(self, fields: dict[str, Any], path: str, raw: dict[str, Any]) -> dict[str, Any]:
        """The values of fields read from raw (stand-ins for the missing or unreadable)."""
        values: dict[str, Any] = {}
        for name, f in fields.items():
            value = None
            if name in raw:
                value = self.convert(f"{path}.{name}", f.metadata, raw[name])
            elif f.default is dataclasses.MISSING:
                self.problems.append(f"{path}.{name}: missing required key")
            else:
                continue
            if value is None:
                self.failed.append(f"{path}.{name}")
                value = (
                    _STAND_IN[f.metadata["kind"]] if f.default is dataclasses.MISSING else f.default
                )
            values[name] = value
        return values


def _slot_names(slot: str) -> tuple[str, ...]:
    """The names a slot field takes (ctrsim.registry)."""
    from ..registry import names  # numba: only once a scenario is read

    return names(slot)


def _slot_keys(slot: str) -> dict[str, list[str]]:
    """Each key of a slot kind's modules' Params, and the names of the modules it is
    a key of."""
    from ..registry import SLOTS

    owners: dict[str, list[str]] = {}
    for m in SLOTS[slot]:
        for f in dataclasses.fields(m.Params):
            owners.setdefault(f.name, []).append(m.NAME)
    return owners


_STAND_IN = {
    "float": 1.0,
    "integer": 1,
    "vec2": (0.0, 0.0),
    "points": ((0.0, 0.0), (1.0, 1.0)),
    "floats": None,
    "timed_points": None,
}


def did_you_mean(name: str, known: Iterable[str]) -> str:
    """ "; did you mean X?" for the known name closest to a misspelt one, or "": a known
    name the misspelt one starts with or abbreviates (`simulation` for `sim`), else the
    closest by difflib."""
    name, known = str(name), list(known)
    prefixes = [k for k in known if min(len(k), len(name)) >= 3
                and (name.startswith(k) or k.startswith(name))]  # fmt: skip
    close = prefixes[:1] or difflib.get_close_matches(name, known, n=1, cutoff=0.6)
    return f"; did you mean {close[0]}?" if close else ""


def packaged_names(folder: str) -> list[str]:
    """Names of the .toml files shipped in one of ctrsim's data folders."""
    entries = (resources.files("ctrsim") / folder).iterdir()
    return sorted(p.name[:-5] for p in entries if p.name.endswith(".toml"))


def read_toml_source(path_or_name: str | Path, folder: str) -> tuple[bytes, str] | None:
    """(bytes, source) of a .toml path or of a name shipped in folder; None if neither.

    A file is read as a path; a name ending in .toml that is no file raises
    FileNotFoundError; so does an existing folder, unless a built-in has its name (a run
    folder written as `--out paper-fig1` does not hide the built-in paper-fig1).
    """
    text_path = str(path_or_name)
    path = Path(text_path)
    if path.is_file():
        return path.read_bytes(), text_path
    builtin = path.suffix != ".toml" and text_path in packaged_names(folder)
    if not builtin and (path.suffix == ".toml" or path.exists()):
        raise FileNotFoundError(text_path)
    if builtin:
        data = (resources.files("ctrsim") / folder / f"{text_path}.toml").read_bytes()
        return data, f"built-in {text_path}"
    return None


class TomlSourceError(Exception):
    """A TOML source that cannot be read: its one problem, for the caller's error."""


def read_toml_text(path_or_name: str | Path, folder: str, what: str) -> tuple[str, str]:
    """(text, source) of a .toml path or of the name of a file shipped in folder (a
    `what`, e.g. "scenario"); TomlSourceError naming the path and why otherwise."""
    text_path = str(path_or_name)
    try:
        found = read_toml_source(text_path, folder)
    except FileNotFoundError:
        raise TomlSourceError(f"{text_path}: no such {what} file") from None
    if found is None:
        names = ", ".join(packaged_names(folder))
        raise TomlSourceError(f"{text_path!r} is neither a .toml file nor a built-in {what} "
                            f"({names})")  # fmt: skip
    raw, source = found
    try:
        return raw.decode("utf-8"), source
    except UnicodeDecodeError as exc:
        raise TomlSourceError(f"{text_path}: not UTF-8 text ({exc.reason} at byte "
                            f"{exc.start})") from None  # fmt: skip


def parse_toml(text: str) -> dict[str, Any]:
    """TOML text as data; TomlSourceError("not valid TOML: ...") otherwise."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise TomlSourceError(f"not valid TOML: {exc}") from None
    except RecursionError:  # tomllib recurses once per level of nesting
        raise TomlSourceError("not valid TOML: arrays or tables nested too deeply") from None
