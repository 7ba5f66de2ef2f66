"""A one-line progress bar on stderr, shared by the long-running commands."""

from __future__ import annotations

import sys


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
