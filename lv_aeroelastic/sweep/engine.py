# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Run a sweep's cases: on the local cores, or on a Dask distributed cluster.

The cases are cut into chunks (consecutive case numbers) whose size depends only on the number
of cases, never on the workers or the engine, and every chunk is computed by the same function
(:func:`run_chunk`) from the resolved spec, so the local run with any number of workers and the
Dask run give the same rows. A chunk goes to the batch kernel (``sweep/batch.py``, many cases at
once) for the cases it supports and to the scalar reference path (core/case.py) for the others.

Ctrl-C (SIGINT) stops the run: nothing more is started, the finished chunks are kept and
``cases.parquet`` is still finished as a valid file.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
import sys
import time
from typing import Any
import warnings

from .results import CASES_FILE, read_table, ResultsWriter, summarize, write_spec, \
    write_summary
from .spec import SweepSpec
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
    for name in ANSWERS + tuple(k for k in answers if k.endswith('_rate_rad_s')):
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
        # flight.duration_s (a held regime, Fig. 10) is this module's extension of CASE.md's
        # flight; the kernel is given only the flights CASE.md defines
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

    Returns ``(start, stop, rows)``; a row is ``case``, ``seed``, ``buffet_seed``, the drawn
    values, the answers, ``status`` and ``solver``.
    """
    spec = SweepSpec(spec_data)
    cases = spec.cases_between(start, stop)
    valid = [c for c in cases if c.error is None]
    solved = iter(solve_cases(valid, solver))
    rows = []
    for c in cases:
        row = {'case': c.case, 'seed': c.seed, 'buffet_seed': c.buffet_seed, **c.values}
        if c.error is None:
            row.update(next(solved))
        else:
            row.update(dict.fromkeys(ANSWERS), status=c.error, solver=None)
        rows.append(row)
    return start, stop, rows


def _ignore_sigint() -> None:
    """
    Worker initializer: Ctrl-C is the parent's to handle (it stops the pool).

    Each worker runs the batch kernel on one thread: the workers already share the cores,
    and a kernel spreading over every core in every worker would oversubscribe them.
    """
    import signal
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if batch_module() is not None:
        import numba
        numba.set_num_threads(1)


def _run_chunk_args(args):
    return run_chunk(*args)


def _local(tasks, workers: int, take) -> None:
    if workers <= 1 or len(tasks) <= 1:
        for task in tasks:
            take(run_chunk(*task))
        return
    import multiprocessing
    method = 'fork' if 'fork' in multiprocessing.get_all_start_methods() else 'spawn'
    pool = multiprocessing.get_context(method).Pool(min(workers, len(tasks)),
                                                    initializer=_ignore_sigint)
    try:
        for result in pool.imap_unordered(_run_chunk_args, tasks):
            take(result)
        pool.close()
    except BaseException:
        pool.terminate()  # stop the running chunks now (Ctrl-C, or a chunk's exception)
        raise
    finally:
        pool.join()


def _dask(tasks, address: str, take) -> None:
    try:
        from dask.distributed import as_completed, Client
    except ImportError as err:
        raise ParameterError(f'--scheduler needs dask.distributed: {err}') from None
    try:
        client = Client(address, timeout='20s', set_as_default=False)
    except (OSError, TimeoutError) as err:
        raise ParameterError(f'--scheduler {address}: cannot connect: {err}') from None
    futures = []
    try:
        futures = [client.submit(run_chunk, *task, pure=False) for task in tasks]
        for future in as_completed(futures, loop=client.loop):
            take(future.result())
            future.release()
    finally:
        pending = [f for f in futures if not f.done()]
        if pending:
            client.cancel(pending)
        client.close()


def run_sweep(spec: SweepSpec, out: str | Path, workers: int | None = None,
              scheduler: str | None = None, solver: str = 'auto', progress: bool = True,
              plot: bool = True) -> dict[str, Any]:
    """
    Run every case of ``spec`` into the folder ``out``; return the summary (summary.json).

    ``workers`` local processes (default: all cores), or the Dask scheduler at ``scheduler``.
    The summary's ``interrupted`` tells whether Ctrl-C stopped the run early.
    """
    if solver not in SOLVERS:
        raise ParameterError(f'--solver {solver!r} is not one of {", ".join(SOLVERS)}')
    if solver == 'batch' and batch_module() is None:
        raise ParameterError('--solver batch: the batch kernel (lv_aeroelastic.sweep.batch) '
                             'is not available')
    if workers is not None and workers < 1:
        raise ParameterError(f'--workers must be at least 1, got {workers}')
    workers = workers or os.cpu_count() or 1
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_spec(out, spec)
    data = spec.resolved()
    tasks = [(data, a, b, solver) for a, b in chunk_bounds(spec.cases, spec.chunk_size)]
    from tqdm import tqdm
    bar = tqdm(total=spec.cases, unit='case', file=sys.stderr, disable=not progress,
               mininterval=0.5, smoothing=0.05, desc='sweep')
    interrupted = False
    start = time.perf_counter()
    scalar: dict[str, dict] = {}
    with ResultsWriter(out / CASES_FILE, spec) as writer:

        def take(result):
            a, b, rows = result
            writer.add(a, b, rows)
            bar.update(b - a)
            for row in rows:        # which cases went the scalar way, and why
                if row.get('scalar_reason'):
                    entry = scalar.setdefault(row['scalar_reason'], {'cases': 0, 'first': []})
                    entry['cases'] += 1
                    entry['first'] = sorted(entry['first'] + [row['case']])[:5]
        try:
            if scheduler:
                _dask(tasks, scheduler, take)
            else:
                _local(tasks, workers, take)
        except KeyboardInterrupt:
            interrupted = True
        finally:
            bar.close()
    elapsed = time.perf_counter() - start
    table = read_table(out)
    info = {'interrupted': interrupted, 'engine': 'dask' if scheduler else 'local',
            'workers': None if scheduler else workers, 'scheduler': scheduler,
            'solver_requested': solver, 'elapsed_s': elapsed,
            'cases_per_s': table.num_rows / elapsed if elapsed > 0 else None,
            'scalar_cases': scalar}
    summary = summarize(table, spec, info)
    write_summary(out, summary)
    if plot:
        from .plot import plot_sweep
        try:
            plot_sweep(out, spec, table)
        except KeyboardInterrupt:
            summary['interrupted'] = True
    return summary
