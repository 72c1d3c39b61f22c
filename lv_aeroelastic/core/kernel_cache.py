# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
numba's disk cache of the compiled kernels, keyed by every source they are compiled from.

numba keys a cached function by its own file only, but a kernel inlines the compiled helpers
of the other kernel modules and freezes the core constants it reads (the event search's
ROOT_XTOL, SIMULTANEOUS, ...). After an edit of one of those files alone, the cache would
serve the old machine code. The engines' kernel (core.engine_kernel, the scalar solver's too)
and the sweeps' batch kernels share it. The locators below are numba's own with one change:
the source stamp also holds a digest of all those files, so any edit recompiles every kernel
(about 70 s, once). Each kernel module calls :func:`install` before its first
``@njit(cache=True)``.

A run that would compile says so first (:func:`compile_notice`): it looks for a marker that
the last compile of a kind of kernel left beside numba's cache, keyed by the same digest, so
a warm cache costs a file lookup and a cold one a line before the wait and one after it.
"""

from __future__ import annotations

import contextlib
import fcntl
import functools
import hashlib
from pathlib import Path
import sys
import threading
import time

from numba.core import caching

CORE = Path(__file__).resolve().parent
#: the files whose compiled code or constants end up in the kernels' machine code
KERNEL_SOURCES = tuple(CORE / name for name in (
    'engine_kernel.py', 'engine_pairs.py', 'event_kernel.py', 'event_search.py',
    'schedule_source.py', 'segment_events.py', 'segment_readings.py')) + (
    CORE.parent / 'sweep' / 'batch.py',)


def sources_digest(sources=KERNEL_SOURCES) -> str:
    """Return the SHA-256 of the kernel sources' bytes, in order."""
    digest = hashlib.sha256()
    for path in sources:
        digest.update(Path(path).read_bytes())
    return digest.hexdigest()


@functools.lru_cache(maxsize=None)
def _digest() -> str:
    return sources_digest()


def _kernel_locator(base):
    """Return numba's locator ``base`` for the kernel modules only, the digest in its stamp."""
    class KernelLocator(base):
        def get_source_stamp(self):
            return super().get_source_stamp(), _digest()

        @classmethod
        def from_function(cls, py_func, py_file):
            if Path(py_file).resolve() not in KERNEL_SOURCES:
                return None
            return super().from_function(py_func, py_file)
    KernelLocator.__name__ = KernelLocator.__qualname__ = 'Kernel' + base.__name__
    return KernelLocator


# numba's order: a NUMBA_CACHE_DIR first, then __pycache__ beside the file, then user-wide
LOCATORS = tuple(_kernel_locator(base) for base in (
    caching.UserProvidedCacheLocator, caching.InTreeCacheLocator,
    caching.UserWideCacheLocator))


def install() -> None:
    """Put the kernel locators ahead of numba's own (once; other functions are unaffected)."""
    classes = caching.CacheImpl._locator_classes
    if classes[:len(LOCATORS)] != list(LOCATORS):
        classes[:0] = LOCATORS


def _marker(kind: str) -> Path | None:
    """Return the file that says the ``kind`` kernels are compiled for these sources."""
    def probe():
        pass
    for locator in LOCATORS:
        found = locator.from_function(probe, str(KERNEL_SOURCES[0]))
        if found is not None:
            return Path(found.get_cache_path()) / f'lv_aeroelastic-{kind}-{_digest()[:16]}.warm'
    return None


_FIRST_CALL_DONE = threading.Event()


@contextlib.contextmanager
def first_call_lock():
    """
    Hold, around a process's first kernel call on a cold cache, a machine-wide lock.

    A process that would compile the kernels while another compiles them (a second sweep
    started after an install, a test beside ``make test``'s warm-up) waits for it instead,
    then loads its machine code from the cache: one compile's minute of a core, not two. An
    ``flock`` on a file beside numba's cache, released when its holder ends however it ends.
    The first call that ends leaves a marker for these sources, and from then on no process
    takes the lock (a warm cache's first calls, a sweep's workers among them, run side by
    side); no lock either where the cache is not writable.
    """
    marker = None if _FIRST_CALL_DONE.is_set() else _marker('compile')
    if marker is None or marker.exists():
        yield
        _FIRST_CALL_DONE.set()
        return
    handle = None
    with contextlib.suppress(OSError):
        handle = open(marker.with_suffix('.lock'), 'a')
        fcntl.flock(handle, fcntl.LOCK_EX)
    try:
        yield
        _FIRST_CALL_DONE.set()
        with contextlib.suppress(OSError):
            marker.touch()
    finally:
        if handle is not None:
            handle.close()   # closing releases the flock


@contextlib.contextmanager
def compile_notice(kind: str, what: str, stream=None, after_s: float = 2.0):
    """
    Say, around a first call of the ``kind`` kernels, that it compiles them and how long it took.

    Silent when the marker of an earlier compile of the same sources is there, or when the
    call returns within ``after_s`` (numba's cache was warm without a marker: tests, a copy).
    """
    stream = stream or sys.stderr
    marker = _marker(kind)
    if marker is None or marker.exists():
        yield
        return
    said = threading.Event()

    def say():
        said.set()
        print(f'{what}: compiling the {kind} kernels once (after an install or an edit of their '
              'sources; a minute or two on 2 cores) ...', file=stream, flush=True)
    timer = threading.Timer(after_s, say)
    timer.daemon = True
    start = time.perf_counter()
    timer.start()
    try:
        yield
    finally:
        timer.cancel()
        timer.join()
    with contextlib.suppress(OSError):
        marker.touch()
    if said.is_set():
        print(f'{what}: compiled in {time.perf_counter() - start:.0f} s; later runs load them '
              "from numba's cache", file=stream, flush=True)
