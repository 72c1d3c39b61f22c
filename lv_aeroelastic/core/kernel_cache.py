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
"""

from __future__ import annotations

import functools
import hashlib
from pathlib import Path

from numba.core import caching

CORE = Path(__file__).resolve().parent
#: the files whose compiled code or constants end up in the kernels' machine code
KERNEL_SOURCES = tuple(CORE.parent / 'sweep' / name for name in (
    'batch.py', 'batch_engines.py', 'batch_vehicle_events.py', 'batch_vehicle_kernel.py')) \
    + tuple(CORE / name for name in ('engine_kernel.py', 'event_search.py'))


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
