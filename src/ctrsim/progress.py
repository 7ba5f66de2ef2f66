"""A one-line progress bar on stderr, shared by the long-running commands."""

from __future__ import annotations

import sys


def show_progress(
    done: int, total: int, label: str = "", suffix: str = "", width: int = 30
) -> None:
    """Redraw `label [####....] done/total suffix` in place; end the line when done."""
    filled = width * done // max(total, 1)
    end = "\n" if done >= total else ""
    sys.stderr.write(f"\r{label}[{'#' * filled}{'.' * (width - filled)}] {done}/{total}"
                     f"{suffix}{end}")  # fmt: skip
    sys.stderr.flush()
