# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The compiled kernels' numba cache is keyed by every source compiled into them (kernel_cache).

numba keys a cached function by its own file: after an edit of engine_pairs.py alone the
kernel of event_kernel.py, which inlines it, would come from the stale cache. Here
every cached kernel function's locator stamps its entry with the digest of all the kernel
sources (and the core constants they freeze), and the digest changes with any one of them.
Nothing is compiled.
"""

from lv_aeroelastic.core import engine_kernel, engine_pairs, event_kernel, kernel_cache, \
    schedule_source, segment_events, segment_readings
from lv_aeroelastic.sweep import batch
from numba import njit
from numba.core.registry import CPUDispatcher


def _dispatchers(module):
    return [f for f in vars(module).values()
            if isinstance(f, CPUDispatcher) and f.__module__ == module.__name__]


def test_every_cached_kernel_is_stamped_with_all_the_kernel_sources():
    modules = (batch, engine_pairs, segment_events, segment_readings, event_kernel,
               engine_kernel, schedule_source)
    found = 0
    for module in modules:
        for dispatcher in _dispatchers(module):
            cache = dispatcher._cache
            if not hasattr(cache, '_impl'):
                continue   # not cached
            locator = cache._impl.locator
            assert type(locator) in kernel_cache.LOCATORS, (module.__name__, dispatcher)
            stamp = locator.get_source_stamp()
            assert stamp[1] == kernel_cache.sources_digest()
            found += 1
    assert found >= 40   # the six modules hold about 45 cached functions
    assert {p.name for p in kernel_cache.KERNEL_SOURCES} >= {
        'engine_pairs.py', 'event_kernel.py', 'engine_kernel.py', 'event_search.py',
        'schedule_source.py', 'segment_events.py'}


def test_the_digest_changes_with_any_one_source(tmp_path):
    copies = []
    for k, path in enumerate(kernel_cache.KERNEL_SOURCES):
        copy = tmp_path / f'{k}_{path.name}'
        copy.write_bytes(path.read_bytes())
        copies.append(copy)
    base = kernel_cache.sources_digest(copies)
    assert base == kernel_cache.sources_digest()
    for copy in copies:
        text = copy.read_bytes()
        copy.write_bytes(text + b'\n# edited\n')
        assert kernel_cache.sources_digest(copies) != base, copy.name
        copy.write_bytes(text)


def test_other_numba_functions_keep_numbas_own_locator():
    @njit(cache=True)
    def elsewhere(x):
        return x + 1.0
    assert type(elsewhere._cache._impl.locator) not in kernel_cache.LOCATORS


def test_a_compile_is_announced_once_and_a_warm_load_never(tmp_path, monkeypatch):
    """The notice speaks before a slow first call and after it, once per sources' digest."""
    import io
    import time
    import numba
    monkeypatch.setattr(numba.config, 'CACHE_DIR', str(tmp_path))  # numba's first locator

    def run(kind, seconds):
        out = io.StringIO()
        with kernel_cache.compile_notice(kind, 'sweep', stream=out, after_s=0.05):
            time.sleep(seconds)
        return out.getvalue()
    first = run('paper', 0.4).splitlines()
    assert len(first) == 2
    assert first[0].startswith('sweep: compiling the paper kernels once')
    assert first[1].startswith('sweep: compiled in ')
    assert list(tmp_path.rglob('lv_aeroelastic-paper-*.warm'))
    assert run('paper', 0.4) == ''           # compiled before: silent however long it takes
    assert run('vehicle', 0.0) == ''         # a quick first call (a warm cache) says nothing
    assert run('vehicle', 0.4) == ''         # ... and counts as compiled
    monkeypatch.setattr(kernel_cache, '_digest', lambda: '0' * 64)   # the sources changed
    assert run('paper', 0.4).startswith('sweep: compiling the paper kernels once')


def test_a_first_call_waits_for_a_compile_in_progress_and_not_once_marked(tmp_path,
                                                                          monkeypatch):
    """first_call_lock: on a cold cache a first call waits for the lock's holder; marked, none."""
    import fcntl
    import threading
    marker = tmp_path / 'lv_aeroelastic-compile-0123.warm'
    monkeypatch.setattr(kernel_cache, '_marker', lambda kind: marker)

    def first_call_in_a_new_process():
        monkeypatch.setattr(kernel_cache, '_FIRST_CALL_DONE', threading.Event())
        entered = threading.Event()

        def call():
            with kernel_cache.first_call_lock():
                entered.set()
        thread = threading.Thread(target=call, daemon=True)
        thread.start()
        return entered, thread

    holder = open(marker.with_suffix('.lock'), 'a')   # another process compiling
    fcntl.flock(holder, fcntl.LOCK_EX)
    entered, thread = first_call_in_a_new_process()
    assert not entered.wait(0.5)           # it waits for that compile
    holder.close()
    assert entered.wait(10.0)
    thread.join(10.0)
    assert marker.exists()                 # and its first call marked the cache
    holder = open(marker.with_suffix('.lock'), 'a')
    fcntl.flock(holder, fcntl.LOCK_EX)
    entered, thread = first_call_in_a_new_process()
    assert entered.wait(10.0)              # marked: no lock, whoever holds it
    holder.close()
