"""Under pytest-xdist (``pytest -n 2``), each worker keeps its own numba cache.

numba's cache index has no lock: two processes compiling different signatures of one
kernel at once can leave an index entry pointing at the other's machine code. So each
worker compiles into .pytest_cache/numba/<worker> (kept between runs, so only a first
run compiles), set before anything imports numba. A plain ``pytest`` uses numba's
default cache beside the sources."""

from __future__ import annotations

import os
from pathlib import Path

_worker = os.environ.get("PYTEST_XDIST_WORKER")
if _worker and "NUMBA_CACHE_DIR" not in os.environ:
    _cache = Path(__file__).resolve().parent.parent / ".pytest_cache" / "numba" / _worker
    _cache.mkdir(parents=True, exist_ok=True)
    os.environ["NUMBA_CACHE_DIR"] = str(_cache)
