"""Chunking and the thread pool of the batch paths (``Workspace.valid`` / ``clearance`` / ``binding``).

Big batches are processed in chunks of ``chunk_points()`` rows, so that numpy temporaries stay in
cache and memory beyond the result is one chunk per thread; with more than two chunks they run on a
small thread pool (numpy and the compiled kernel release the GIL). ``TORSO_FEASIBILITY_THREADS``
sets the thread count (``1`` when processes already use every core, as the sweeps do); default
min(4, cores). ``configure`` changes both for a block (tests, benchmarks).
"""
from __future__ import annotations

import contextlib
import os
import threading
from concurrent.futures import ThreadPoolExecutor

import numpy as np

from torso_planner.validate import integer

DEFAULT_CHUNK = 16384
"""Points per numpy pass."""


def _threads_from_env() -> int:
    txt = os.environ.get("TORSO_FEASIBILITY_THREADS", "").strip()
    return int(txt) if txt.isdigit() and int(txt) > 0 else min(4, os.cpu_count() or 1)


_state = {"chunk": DEFAULT_CHUNK, "threads": _threads_from_env()}
_pool: list[ThreadPoolExecutor | None] = [None]
_pool_lock = threading.Lock()


def _forget_pool_after_fork() -> None:
    """In a forked child the parent's pool threads do not exist: start a new pool there on first use."""
    global _pool_lock
    _pool[0] = None
    _pool_lock = threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_forget_pool_after_fork)


def chunk_points() -> int:
    """Rows per chunk."""
    return _state["chunk"]


def threads() -> int:
    """Threads used for batches of more than two chunks."""
    return _state["threads"]


@contextlib.contextmanager
def configure(*, chunk: int | None = None, n_threads: int | None = None):
    """Within the block, use ``chunk`` rows per chunk and ``n_threads`` threads (None: unchanged)."""
    old = dict(_state)
    if chunk is not None:
        _state["chunk"] = integer(chunk, "chunk", lo=1)
    if n_threads is not None:
        _state["threads"] = integer(n_threads, "n_threads", lo=1)
    try:
        yield
    finally:
        _state.update(old)


def _executor() -> ThreadPoolExecutor:
    with _pool_lock:
        pool = _pool[0]
        if pool is None or pool._max_workers < threads():    # grown by ``configure``
            pool = _pool[0] = ThreadPoolExecutor(max_workers=threads(), thread_name_prefix="feasibility")
        return pool


def for_chunks(n: int, work, chunk: int | None = None) -> None:
    """Call ``work(i, j)`` on consecutive chunks [i, j) covering [0, n), threaded if more than two."""
    c = chunk or chunk_points()
    if n <= 2 * c:
        work(0, n)
        return
    if threads() == 1:
        for i in range(0, n, c):
            work(i, min(i + c, n))
        return
    for _ in _executor().map(lambda i: work(i, min(i + c, n)), range(0, n, c)):
        pass


def map_chunks(n: int, work, dtype, tail: tuple[int, ...] = (), chunk: int | None = None) -> np.ndarray:
    """(n, *tail) array with ``out[i:j] = work(i, j)`` over chunks, on the thread pool if big.

    Memory beyond ``out``: one chunk's temporaries per thread (``work`` sees at most a chunk of rows).
    """
    c = chunk or chunk_points()
    if n <= 2 * c:
        return np.asarray(work(0, n), dtype=dtype)
    out = np.empty((n, *tail), dtype=dtype)

    def one(i: int, j: int) -> None:
        out[i:j] = work(i, j)

    for_chunks(n, one, c)
    return out
