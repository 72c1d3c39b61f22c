# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Run a sweep's cases: on the local cores, or on a Dask distributed cluster.

The cases are cut into chunks (consecutive case numbers) whose size depends only on the number
of cases, never on the workers or the engine, and every chunk is computed by the same function
(:func:`run_chunk`) from the resolved spec, so the local run with any number of workers and the
Dask run give the same rows. A chunk goes to the batch kernel (``sweep/batch.py``, many cases at
once) for the cases it supports and to the scalar reference path (core/case.py) for the others.

Each finished chunk is written at once as its own Parquet part (sweep/store.py), so SIGKILL
loses only the chunks being computed. SIGINT (Ctrl-C) and SIGTERM (``timeout``, systemd, batch
schedulers) stop the run alike: nothing more is started and the finished chunks are merged into
``cases.parquet``; ``resume=True`` later runs only the chunks without a part. A Dask run in
which no chunk finishes for ``stall_timeout_s`` (every worker gone, say) stops the same way
with one line; a scheduler that does not answer within ``connect_timeout_s`` is one line too.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
import signal
import sys
import time
from typing import Any
import warnings

from .cluster import check_address, CONNECT_TIMEOUT_S, run_on_cluster, STALL_TIMEOUT_S, \
    SweepStopped
from .results import read_table, rows_table, schema, SPEC_FILE, summarize, write_spec, \
    write_summary
from .spec import SweepSpec
from .store import check_inputs_outside, spec_hash, SweepFolder
from ..core.case import ANSWERS, run_case
from ..errors import LvAeroelasticError, ParameterError

SOLVERS = ('auto', 'scalar', 'batch')
MIN_CHUNK, MAX_CHUNK, CHUNKS_TARGET = 16, 2000, 32


def chunk_bounds(cases: int, chunk_size: int | None = None) -> list[tuple[int, int]]:
    """
    (start, stop) of each chunk: about :data:`CHUNKS_TARGET` chunks of 16 to 2000 cases.

    Large chunks let the batch kernel advance many cases at once; enough chunks keep every
    worker busy. The size depends on the number of cases only, so every engine cuts alike.
    """
    size = chunk_size or min(MAX_CHUNK, max(MIN_CHUNK, math.ceil(cases / CHUNKS_TARGET)))
    return [(a, min(cases, a + size)) for a in range(0, cases, size)]


def batch_module():
    """Return the batch kernel module, or None when it is not available."""
    try:
        from . import batch
    except ImportError:
        return None
    return batch


def _error_text(err: BaseException) -> str:
    if isinstance(err, LvAeroelasticError):
        return str(err) or type(err).__name__
    return f'{type(err).__name__}: {err}'


def _clean(answers: dict) -> dict:
    """Answers as column values: floats, with NaN as null."""
    out = {}
    peaks = ('_rate_rad_s', '_bending_moment_nm', '_shear_n')   # per sensor, per load station
    for name in ANSWERS + tuple(k for k in answers
                                if k.startswith('peak_') and k.endswith(peaks)):
        value = answers.get(name)
        out[name] = None if value is None or (isinstance(value, float) and math.isnan(value)) \
            else float(value)
    return out


def _scalar(case) -> dict:
    try:
        answers = run_case(case.params, case.flight, case.after_exit_s, vehicle=case.vehicle)
    except Exception as err:  # a failing case never stops the sweep: its status says why
        return {**dict.fromkeys(ANSWERS), 'status': _error_text(err), 'solver': 'scalar'}
    return {**_clean(answers), 'status': answers.get('status', 'ok'), 'solver': 'scalar'}


def solve_cases(cases: list, solver: str = 'auto') -> list[dict]:
    """
    Answers (with ``status`` and ``solver``) of valid cases, by the batch kernel where it can.

    ``solver``: ``scalar`` always uses the reference path; ``batch`` and ``auto`` give the
    kernel every case it supports (``batch.supports``) and the scalar path the rest.
    """
    results: list[dict | None] = [None] * len(cases)
    why: dict[int, str] = {}    # why a case goes the scalar way (summary.json)
    batch = batch_module() if solver != 'scalar' else None
    if batch is None and solver == 'batch':
        raise ParameterError('--solver batch: the batch kernel (lv_aeroelastic.sweep.batch) '
                             'is not available')
    if batch is not None:
        inputs = [c.solver_input() for c in cases]
        # flight.duration_s (a held regime, Fig. 10) goes the scalar way; the kernel is given
        # only the flights that pass through the regime (docs/sweeps.md, "The spec")
        for i, x in enumerate(inputs):
            why[i] = ('flight.duration_s (a held regime)' if x['flight'].get('duration_s')
                      is not None else batch.unsupported_reason(x))
        chosen = [i for i in why if why[i] is None]
        if chosen:
            try:
                answers = batch.solve_batch([inputs[i] for i in chosen])
            except Exception as err:  # the kernel's failure is no case's: use the scalar path
                warnings.warn(f'batch kernel failed ({_error_text(err)}); using the scalar path')
                why.update(dict.fromkeys(chosen, f'the batch kernel failed: {_error_text(err)}'))
            else:
                for i, a in zip(chosen, answers):
                    results[i] = {**_clean(a), 'status': a.get('status', 'ok'),
                                  'solver': 'batch'}
    default = ('requested (--solver scalar)' if solver == 'scalar'
               else 'the batch kernel is not available')
    return [r if r is not None else {**_scalar(c), 'scalar_reason': why.get(i) or default}
            for i, (r, c) in enumerate(zip(results, cases))]


def run_chunk(spec_data: dict, start: int, stop: int, solver: str = 'auto'):
    """
    Rows of cases start .. stop - 1 of the resolved spec (the task every engine runs).

    Returns ``(start, stop, table)``: a pyarrow Table (results.schema) whose rows are
    ``case``, ``seed``, ``buffet_seed``, the drawn values, the answers, ``status`` and
    ``solver``.
    """
    spec = SweepSpec(spec_data)
    table = None
    if solver != 'scalar' and batch_module() is not None:
        from .bulk import bulk_table   # paper-mode specs: the chunk built as arrays (15.3)
        table = bulk_table(spec, start, stop, lambda numbers: case_rows(spec, numbers, solver))
    if table is None:
        table = rows_table(case_rows(spec, range(start, stop), solver), schema(spec))
    return start, stop, table


def case_rows(spec: SweepSpec, numbers, solver: str = 'auto') -> list[dict]:
    """
    Rows (dicts) of the cases ``numbers``, solved one by one (the reference) or in batches.

    A vehicle spec's consecutive cases are built in bulk (sweep/bulk_vehicle.py: the same
    cases); any other spec's one by one.
    """
    numbers = list(numbers)
    cases = None
    if numbers and numbers == list(range(numbers[0], numbers[-1] + 1)):
        from .bulk_vehicle import vehicle_cases
        cases = vehicle_cases(spec, numbers[0], numbers[-1] + 1)
    if cases is None:
        cases = [spec.case(k) for k in numbers]
    valid = [c for c in cases if c.error is None]
    solved = iter(solve_cases(valid, solver))
    rows = []
    for c in cases:
        row = {'case': c.case, 'sweep_seed': c.seed, 'buffet_seed': c.buffet_seed, **c.values}
        if c.error is None:
            row.update(next(solved))
        else:
            row.update(dict.fromkeys(ANSWERS), status=c.error, solver=None)
        rows.append(row)
    return rows


def _init_worker() -> None:
    """
    Worker initializer: Ctrl-C and SIGTERM are the parent's to handle (it stops the pool).

    SIGTERM gets its default action back (the parent's handler came with fork), so the
    pool's terminate() still ends a worker at once. Each worker runs the batch kernel on one
    thread: the workers already share the cores, and a kernel spreading over every core in
    every worker would oversubscribe them.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    if 'pandas' not in sys.modules:
        # pyarrow.array imports pandas (0.3 s) only to test for pandas objects; a worker
        # builds its tables from lists and numpy arrays and never needs it
        sys.modules['pandas'] = None
    if batch_module() is not None:
        import numba
        numba.set_num_threads(1)


def _import_plotting() -> None:
    """Import sweep.png's modules (matplotlib: about 0.4 s) while the workers compute."""
    try:
        from . import plot  # noqa: F401
        import matplotlib.backends.backend_agg  # noqa: F401
        import matplotlib.figure  # noqa: F401
    except Exception:  # the picture's own import reports it later, in the main thread
        pass


def _run_chunk_args(args):
    """
    Run a chunk in a local worker, which writes its part itself (atomic, fsync'ed).

    The table then never travels back through a pipe, and the parent, which shares the cores
    with the workers, does no Parquet encoding while they compute.
    """
    *task, folder = args
    start, stop, table = run_chunk(*task)
    SweepFolder(folder).write_part(start, stop, table)
    return start, stop, None


def _local(tasks, workers: int, take, folder, meanwhile=None) -> None:
    """
    Run the tasks here (one worker) or on a pool of ``workers`` processes.

    With a pool the first chunk still runs here: it loads numba, the kernels' machine code
    from numba's cache, scipy and pyarrow once (about a second), and the workers forked after
    it inherit them instead of loading them each. ``meanwhile`` (say, importing what the
    picture needs) runs on a thread of this process while the pool works.
    """
    if workers <= 1 or len(tasks) <= 1:
        for task in tasks:
            take(run_chunk(*task))
        return
    take(run_chunk(*tasks[0]))
    tasks = tasks[1:]
    import gc
    import multiprocessing
    method = 'fork' if 'fork' in multiprocessing.get_all_start_methods() else 'spawn'
    # what exists now is left out of the cycle collector while the pool runs: the workers'
    # collections would otherwise walk (and so copy, page by page) the whole inherited heap
    gc.freeze()
    pool = multiprocessing.get_context(method).Pool(min(workers, len(tasks)),
                                                    initializer=_init_worker)
    if meanwhile is not None:   # after the fork: no thread of ours is copied into a worker
        import threading
        threading.Thread(target=meanwhile, daemon=True).start()
    try:
        for result in pool.imap_unordered(_run_chunk_args, [(*task, folder) for task in tasks]):
            take(result)
        pool.close()
    except BaseException:
        pool.terminate()  # stop the running chunks now (a signal, or a chunk's exception)
        raise
    finally:
        pool.join()
        gc.unfreeze()


class _StopSignals:
    """
    SIGTERM handled as SIGINT while armed (KeyboardInterrupt in the main thread).

    Disarmed (while the parts are merged) a signal is only recorded, so the merge finishes.
    ``signum`` is the first signal received.
    """

    def __init__(self):
        self.signum = None
        self.armed = True
        self._old = {}

    def _handle(self, signum, frame):
        if self.signum is None:
            self.signum = signum
        if self.armed:
            raise KeyboardInterrupt

    def __enter__(self):
        import threading
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handle)
        return self

    def __exit__(self, *exc):
        for sig, handler in self._old.items():
            signal.signal(sig, handler)


def _check_options(solver: str, workers: int | None, scheduler: str | None) -> None:
    if solver not in SOLVERS:
        raise ParameterError(f'--solver {solver!r} is not one of {", ".join(SOLVERS)}')
    if solver == 'batch' and batch_module() is None:
        raise ParameterError('--solver batch: the batch kernel (lv_aeroelastic.sweep.batch) '
                             'is not available')
    if workers is not None and workers < 1:
        raise ParameterError(f'--workers must be at least 1, got {workers}')
    if scheduler is not None:
        check_address(scheduler)


def warm_kernels(spec: SweepSpec, solver: str) -> None:
    """
    Load the kernels this sweep runs here, once, before any worker needs them.

    On a cold cache they compile now, with a line saying so (core.kernel_cache), instead of
    the progress bar sitting at 0 % while every worker compiles on its own.
    """
    if solver == 'scalar' or batch_module() is None:
        return
    case = next((c for c in map(spec.case, range(min(spec.cases, 100))) if c.error is None),
                None)
    if case is None:
        return
    vehicle = case.vehicle
    kind = ('paper' if vehicle is None or vehicle.normalized
            else 'vehicle-engines' if vehicle.engines else 'vehicle')
    from ..core.kernel_cache import compile_notice
    with compile_notice(kind, 'sweep'):
        solve_cases([case], solver)


def run_sweep(spec: SweepSpec, out: str | Path, workers: int | None = None,
              scheduler: str | None = None, solver: str = 'auto', progress: bool = True,
              plot: bool = True, resume: bool = False, overwrite: bool = False,
              stall_timeout_s: float = STALL_TIMEOUT_S,
              connect_timeout_s: float = CONNECT_TIMEOUT_S) -> dict[str, Any]:
    """
    Run every case of ``spec`` into the folder ``out``; return the summary (summary.json).

    ``workers`` local processes (default: all cores), or the Dask scheduler at ``scheduler``
    (which must answer within ``connect_timeout_s``: else a ParameterError).
    ``out`` must be new, empty, or a sweep folder with ``resume`` (the same spec: only the
    chunks without a part run) or ``overwrite``. The summary's ``interrupted`` tells whether
    a signal stopped the run early (``stopped_by``: SIGINT or SIGTERM). A stalled Dask
    cluster raises :class:`SweepStopped` after the finished chunks are merged.
    """
    _check_options(solver, workers, scheduler)
    workers = workers or os.cpu_count() or 1
    store = SweepFolder(out)
    data = spec.resolved()
    if overwrite:
        check_inputs_outside(store.path, spec.inputs)
    store.prepare(spec_hash(data), resume=resume, overwrite=overwrite)
    own = store.path / SPEC_FILE
    if not (own.exists() and spec.source and Path(spec.source).resolve() == own.resolve()):
        write_spec(store.path, spec)   # (resuming from the folder's own spec: it is that)
    bounds = chunk_bounds(spec.cases, spec.chunk_size)
    done = dict(bounds) if store.complete else store.done(check=True)
    tasks = [(data, a, b, solver) for a, b in bounds if done.get(a) != b]
    from tqdm import tqdm
    bar = tqdm(total=spec.cases, initial=spec.cases - sum(b - a for _, a, b, _ in tasks),
               unit='case', file=sys.stderr, disable=not progress, mininterval=0.5,
               smoothing=0.05, desc='sweep')
    stopped = None
    ran = 0
    start = time.perf_counter()

    def take(result):
        nonlocal ran
        a, b, table = result
        if table is not None:  # a local worker has written its part itself
            store.write_part(a, b, table)
        ran += b - a
        bar.update(b - a)
    with _StopSignals() as signals:
        try:
            if tasks:
                warm_kernels(spec, solver)
            if scheduler:
                run_on_cluster(tasks, scheduler, run_chunk, take, stall_timeout_s,
                               connect_timeout_s=connect_timeout_s)
            else:
                _local(tasks, workers, take, store.path, _import_plotting if plot else None)
        except KeyboardInterrupt:
            pass
        except SweepStopped as err:
            stopped = err
        finally:
            signals.armed = False
            bar.close()
        elapsed = time.perf_counter() - start
        summary, table = _finish(store, spec, bounds, {
            'interrupted': signals.signum is not None or stopped is not None,
            'stopped_by': None if signals.signum is None else signal.Signals(
                signals.signum).name,
            'engine': 'dask' if scheduler else 'local',
            'workers': None if scheduler else workers, 'scheduler': scheduler,
            'solver_requested': solver, 'resumed': bool(done), 'elapsed_s': elapsed,
            'cases_run': ran, 'cases_per_s': ran / elapsed if elapsed > 0 else None})
    if stopped is not None:
        raise SweepStopped(f'{stopped}; the {summary["done"]} finished cases are kept in '
                           f'{store.path} (--resume runs the rest)')
    if plot and summary['done']:
        from .plot import plot_sweep
        try:
            plot_sweep(store.path, spec, table)
        except KeyboardInterrupt:
            summary['interrupted'] = True
    return summary


def _finish(store: SweepFolder, spec: SweepSpec, bounds, info: dict):
    """
    Merge the parts into cases.parquet, write summary.json, drop the parts if complete.

    Returns the summary and the table of the rows.
    """
    table = None
    if not store.complete:
        complete = all(store.done().get(a) == b for a, b in bounds)
        table = store.merge(schema(spec))
        if complete:
            store.mark_complete()
    if table is None:
        table = read_table(store.path)
    info['complete'] = store.complete
    summary = summarize(table, spec, info)
    write_summary(store.path, summary)
    return summary, table
