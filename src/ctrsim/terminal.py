"""Text from scenario files made safe for a terminal and for a file system, the command
line's own value parsers, and the one-line progress bar of the long-running commands."""

from __future__ import annotations

import argparse
import hashlib
import math
import re
import sys
import time
import tomllib
from typing import Any

from .errors import ScenarioError

# C0 and C1 controls (ESC, BEL, newline, ...), DEL, the bidirectional marks, embeddings,
# overrides and isolates that can reorder what a terminal shows, the zero-width characters
# that can hide text, the Unicode line and paragraph separators, and the backslash itself
_UNSAFE = re.compile(
    "[\\\\\x00-\x1f\x7f-\x9f\u061c\u200b-\u200f\u2028-\u202e\u2060\u2066-\u2069\ufeff]"
)
_FOLDER_UNSAFE = re.compile(r"[^A-Za-z0-9._-]")
_TAGGED = re.compile(r"-[0-9a-f]{12}$")  # how folder_name's tag ends a name
MAX_FOLDER_NAME = 100  # characters of a default run folder's name


def printable(text: str) -> str:
    """text with every control character and bidirectional mark written as its Python
    escape (ESC as \\x1b, U+202E as \\u202e), so that printing it cannot move the cursor,
    ring the bell, change colours or reorder the line; a backslash as two, so that an
    escape shown is never one the text spelt out."""
    return _UNSAFE.sub(lambda m: m.group().encode("unicode_escape").decode("ascii"), text)


def folder_name(name: str) -> str:
    """A single, safe folder name for a scenario name, one for each name: a name of
    letters, digits, '.', '_' and '-' with no leading dot, at most MAX_FOLDER_NAME
    characters and not ending as a tag does, is its own folder name; any other has
    anything else (path separators included) as '_', no leading dot (so neither '..' nor
    a hidden folder), and a tag of its own: '-' and 12 hexadecimal digits of its SHA-256
    (so 'a b' and 'a/b' differ; 'unnamed-<tag>' where nothing is left)."""
    safe = _FOLDER_UNSAFE.sub("_", name).lstrip(".")
    if safe == name and 0 < len(name) <= MAX_FOLDER_NAME and not _TAGGED.search(name):
        return name
    tag = hashlib.sha256(name.encode("utf-8", "surrogatepass")).hexdigest()[:12]
    return f"{safe[: MAX_FOLDER_NAME - 13] or 'unnamed'}-{tag}"


def print_problems(exc: ScenarioError) -> None:
    """Every problem of an invalid scenario on stderr, one a line, made printable."""
    where = f" ({printable(exc.source)})" if exc.source else ""
    print(f"invalid scenario{where}: {len(exc.problems)} problem(s)", file=sys.stderr)
    for p in exc.problems:
        print(f"  - {printable(p)}", file=sys.stderr)


def show_warning(message: Warning | str, *args: Any, **kwargs: Any) -> None:
    """A warning as one printable line on stderr ("warning: ..."), for warnings.showwarning
    (which passes the category, file name and line, unused here)."""
    print(f"warning: {printable(str(message))}", file=sys.stderr)


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} must be >= 1")
    return value


def parse_set(items: list[str]) -> dict[str, object]:
    """--set KEY=VALUE pairs; VALUE is read as TOML (numbers, strings, lists), else as text."""
    out: dict[str, object] = {}
    for item in items:
        key, sep, raw = item.partition("=")
        if not sep or not key:
            raise ScenarioError([f"--set {item!r} must look like table.key=value"])
        try:
            out[key.strip()] = tomllib.loads(f"v = {raw}")["v"]
        except (tomllib.TOMLDecodeError, RecursionError):
            out[key.strip()] = raw
    return out


def show_progress(
    done: int, total: int, label: str = "", suffix: str = "", width: int = 30
) -> None:
    """Redraw `label [####....] done/total suffix` in place and end the line when done,
    on a terminal only: a log file or a pipe gets no stream of carriage returns."""
    if not sys.stderr.isatty():
        return
    filled = width * done // max(total, 1)
    end = "\n" if done >= total else ""
    sys.stderr.write(f"\r{label}[{'#' * filled}{'.' * (width - filled)}] {done}/{total}"
                     f"{suffix}{end}")  # fmt: skip
    sys.stderr.flush()


class RunProgress:
    """progress(step, steps) for Simulation.run: a bar on stderr once a run has taken
    `after` seconds (a short run draws none), redrawn at most ten times a second, on a
    terminal only; close() ends its line.

    Parameters
    ----------
    label : str
        Shown before the bar.
    after : float, optional
        Seconds (wall clock) before the first bar.
    """

    def __init__(self, label: str, after: float = 3.0) -> None:
        self.label, self.after = label, after
        self.started = time.perf_counter()
        self.drawn = False
        self.last = -math.inf  # when the bar was drawn last (perf_counter, s)

    def __call__(self, step: int, steps: int) -> None:
        """Redraw the bar at step of steps, with the run's rate (steps/s)."""
        now = time.perf_counter()
        elapsed = now - self.started
        if elapsed >= self.after and step > 0 and now - self.last >= 0.1:
            show_progress(step, steps, self.label, f" steps, {step / elapsed:,.0f} steps/s")
            self.drawn, self.last = True, now

    def close(self) -> None:
        """End the bar's line, if one was drawn."""
        if self.drawn and sys.stderr.isatty():
            sys.stderr.write("\n")
            sys.stderr.flush()
