"""Array allocation: zeroed arrays taken page by page as written, arrays widened."""

from __future__ import annotations

import mmap

import numpy as np


def lazy_zeros(shape: tuple[int, ...], dtype: type) -> np.ndarray:
    """A zeroed C-contiguous array in anonymous memory of normal pages.

    For the big per-run arrays (stacks of agent maps, the plan memo's copies), of which a
    run writes a part. np.zeros is not always lazy: NumPy asks Linux for huge pages
    (2 MiB) for large arrays, so a stack of maps would hold 2 MiB wherever an agent
    touched one cell (bench-swarm: 365 MiB peak instead of 274), and glibc serves a
    block the size of one just freed from its heap, clearing it byte by byte (the memo
    of a 200 x 200 world: 4 to 35 ms a run, against 0.1 ms). Anonymous mmap memory is
    zeroed by the system and returned when the array is freed.
    """
    count = int(np.prod(shape))
    size = max(count * np.dtype(dtype).itemsize, 1)
    private = getattr(mmap, "MAP_PRIVATE", None)  # POSIX: not shared with a forked child
    memory = mmap.mmap(-1, size) if private is None else mmap.mmap(-1, size, flags=private)
    return np.frombuffer(memory, dtype, count).reshape(shape)


def widened(a: np.ndarray, size: int) -> np.ndarray:
    """A copy of a with axis 1 extended to size entries, the new ones zero."""
    out = np.zeros((a.shape[0], size, *a.shape[2:]), a.dtype)
    out[:, : a.shape[1]] = a
    return out
