# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
A run streamed to its outputs: :func:`simulate_to_files`, and :func:`read_run` of any format.

:func:`simulate_to_files` runs :meth:`Simulation.blocks` once and streams every block to the
writers (:class:`~.run_csv.CsvRunWriter`, :class:`~.run_parquet.ParquetRunWriter`,
:class:`~.run_bag.BagRunWriter`) and to the incremental
:class:`~lv_aeroelastic.core.report.RunSummary`, so memory is bounded by one block whatever the
duration.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

from . import run_sizes
from .outputs import is_stdout
from ..core.report import RunSummary
from ..core.simulation import BLOCK_SAMPLES, Output
from ..errors import ParameterError, RecordingError


def simulate_to_files(sim, duration: float, rate: float, flight=None, csv=None, parquet=None,
                      bag=None, params=None, progress=None, origin_ns: int | None = None,
                      block_samples: int = BLOCK_SAMPLES, changes=None, carried=None) -> dict:
    """
    Run ``sim`` once over ``duration`` s at ``rate`` Hz, streaming to the outputs given.

    Returns the summary (report.summarize's keys) plus the path of each output written
    (``csv``, ``parquet``, ``bag``; ``csv`` ``-`` is standard output). Refuses up front
    (:func:`~.run_sizes.check_space`) an output that cannot fit; a write error later raises
    :class:`RecordingError` after every output has been left readable (see :mod:`.runfiles`).
    ``carried``: what made the run (:class:`~.provenance.Carried`), stored in the bag.
    """
    if not (math.isfinite(duration) and duration >= 0):
        raise ParameterError(f'duration must be finite and >= 0 s, got {duration}')
    if not (math.isfinite(rate) and rate > 0):
        raise ParameterError(f'rate must be finite and > 0 Hz, got {rate}')
    params = params if params is not None else sim.params
    samples = run_sizes.sample_count(duration, rate)
    if bag:
        from .bags import unique_bag_path
        bag = unique_bag_path(bag)   # the folder the writer will create
    file_csv = None if is_stdout(csv) else csv   # standard output takes no disk space
    if file_csv or parquet or bag:
        run_sizes.check_space(run_sizes.estimate_bytes(sim, samples, duration, file_csv,
                                                       parquet, bag), samples, rate)
    from .outputs import check_file_target
    for path, option in ((file_csv, 'csv'), (parquet, 'parquet')):
        if path:
            check_file_target(path, option)
    if origin_ns is None:
        origin_ns = flight.origin_ns if flight is not None else 0
    blocks = sim.blocks(duration, rate, flight, progress, changes=changes,
                        block_samples=block_samples)
    writers = []
    try:
        # each format's module only where it is used (a whole short run costs less than
        # the imports and compilation of the other formats)
        if bag:   # a new folder, never an existing one; it takes the state before the run
            from .run_bag import BagRunWriter
            writers.append(BagRunWriter.for_simulation(bag, sim, params, flight, origin_ns,
                                                       changes=changes, carried=carried))
        # the first block before a CSV or Parquet file is opened (truncated): a flight or
        # change the simulation refuses (an engine the vehicle lacks) leaves it as it was
        first = next(blocks, None)
        if csv:
            from .run_csv import CsvRunWriter
            writers.insert(0, CsvRunWriter(csv))
        if parquet:
            from .run_parquet import ParquetRunWriter
            writers.insert(1 if csv else 0, ParquetRunWriter(parquet))
    except BaseException:
        for w in writers:
            w.abort()
            if getattr(w, 'messages', 1) == 0 and hasattr(w, 'discard'):
                w.discard()   # the bag this run created holds nothing
        raise
    summary = RunSummary()
    try:
        for block in itertools.chain([first] if first is not None else [], blocks):
            summary.add(block)
            for w in writers:
                w.write(block)
    except RecordingError as err:
        problems = [str(err)] + _close_all(writers, failed=True)
        raise RecordingError(problems[0] + ''.join(f' (also: {p})' for p in problems[1:])
                             ) from None
    except Exception:
        _close_all(writers, failed=True)
        raise
    except BaseException:
        _close_all(writers)   # Ctrl-C and the like: the files keep the whole blocks so far
        raise
    problems = _close_all(writers)
    if problems:
        raise RecordingError('; '.join(problems))
    result = summary.result(params)
    if sim.vehicle.reference_dynamic_pressure_pa > 0.0:
        # docs/model.md 11: the forces' scale at the end, or that it stayed 1 and why
        result['dynamic_pressure'] = sim.dynamic_pressure.describe()
    for w in writers:
        result[{'CSV': 'csv', 'Parquet': 'parquet', 'bag': 'bag'}[w.kind]] = str(w.path)
    return result


def _close_all(writers, failed: bool = False) -> list[str]:
    """
    Close every writer; after a failure (``failed``), remove instead each one that holds nothing.

    So a run that fails leaves no 0-byte CSV, Parquet file of no rows or bag of no message
    behind; what holds data is closed readable.
    """
    problems = []
    for w in writers:
        if failed and not w.closed and getattr(w, 'rows', getattr(w, 'messages', 1)) == 0:
            w.abort()
            if hasattr(w, 'discard'):
                w.discard()
            else:
                w.remove()
            continue
        try:
            w.close()
        except RecordingError as err:
            problems.append(str(err))
    return problems


def read_run(path: str | Path) -> Output:
    """Return a run from a run CSV, a Parquet file or a bag (folder or .mcap)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == '.csv':
        from .run_csv import read_csv
        return read_csv(path)
    if suffix in ('.parquet', '.pq'):
        from .run_parquet import read_parquet
        return read_parquet(path)
    from .run_bag_read import read_bag_run
    return read_bag_run(path)
