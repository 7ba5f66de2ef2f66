"""Files written whole or not at all, and never through a link: each is written under a
temporary name in its folder and renamed over its own name once complete (os.replace
replaces a link planted there, not the file it points to), and the temporary file is
removed when the write fails (a full disk leaves nothing behind). Ctrl-C is held back
while a run folder is written, so an interruption leaves the folder as it was before or
as it is after."""

from __future__ import annotations

import os
import shutil
import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any


@contextmanager
def replacing(path: Path) -> Iterator[Path]:
    """A temporary path beside path (in its folder) to write; renamed over path when the
    block ends without an exception, removed otherwise."""
    temporary = path.with_name(f".{path.name}.{os.getpid()}-{threading.get_ident()}.partial")
    try:
        yield temporary
        os.replace(temporary, path)
    finally:
        temporary.unlink(missing_ok=True)


def write_text(path: Path, text: str) -> None:
    """Write text (UTF-8) to path whole, replacing what is there (a link: the link)."""
    with replacing(path) as temporary:
        temporary.write_text(text, encoding="utf-8")


def save_figure(fig: Any, path: Path, **options: Any) -> Path:
    """fig.savefig to path whole (as write_text), its format from path's suffix; a path
    without one gets matplotlib's default format's (as savefig gives it). Returns the
    path written."""
    import matplotlib

    if not path.suffix:
        path = path.with_name(f"{path.name}.{matplotlib.rcParams['savefig.format']}")
    with replacing(path) as temporary:
        fig.savefig(temporary, format=path.suffix.lstrip("."), **options)
    return path


@contextmanager
def held_interrupts() -> Iterator[None]:
    """Ctrl-C (SIGINT) held back in the block and raised as KeyboardInterrupt after it
    (in the main thread only; where SIGINT is ignored it stays ignored)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught: list[int] = []
    previous = signal.signal(signal.SIGINT, lambda number, frame: caught.append(number))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous if previous is not None else signal.SIG_DFL)
    if not caught:
        return
    if previous is signal.default_int_handler:
        raise KeyboardInterrupt
    if callable(previous):
        previous(signal.SIGINT, None)
    elif previous == signal.SIG_DFL:  # as it would have been: the process ends
        signal.raise_signal(signal.SIGINT)


def write_folder(out: Path, write: Callable[[Path], None]) -> None:
    """Have write(folder) fill the folder out whole: a new folder is written under a
    temporary name and renamed into place (it appears complete or not at all); in an
    existing one each file write() makes replaces its own (write uses replacing for
    that). Ctrl-C is held back meanwhile."""
    with held_interrupts():
        if out.is_dir():
            write(out)
            return
        out.parent.mkdir(parents=True, exist_ok=True)
        temporary = out.with_name(f".{out.name}.{os.getpid()}-{threading.get_ident()}.partial")
        try:
            temporary.mkdir()
            write(temporary)
            try:
                os.rename(temporary, out)
            except OSError:  # another writer made the folder meanwhile: file by file
                if not out.is_dir():
                    raise
                write(out)
        finally:
            shutil.rmtree(temporary, ignore_errors=True)
