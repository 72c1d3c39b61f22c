# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
What a sweep writes: ``cases.parquet``, ``spec.yaml`` and ``summary.json`` in its folder.

``cases.parquet`` has one row per case, sorted by case: ``case``, ``sweep_seed`` (the sweep's
seed, the same in every row: case k draws its values from ``SeedSequence(sweep_seed,
spawn_key=(k, 0))``, so ``sweep_seed`` and ``case`` reproduce it), ``buffet_seed`` (the case's
own buffet seed, from ``spawn_key=(k, 1)`` unless pinned), each dispersed value under its spec
name, the answers of docs/model.md section 9
(:data:`~lv_aeroelastic.core.case.ANSWERS`; null where undefined), ``status`` (``ok`` or the
error of that case) and ``solver`` (``scalar``, ``batch``, or empty for a refused case). It is
merged from one complete part file per finished chunk (sweep/store.py), so an interrupted or
killed sweep keeps its finished cases (pandas, polars and pyarrow read both).
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from .store import CASES_FILE, COMMANDS_FILE, read_table  # noqa: F401 (re-exported)
from ..core.case import ANSWERS

SPEC_FILE = 'spec.yaml'
# a resolved spec's commands table beyond this many rows is stored beside it (Parquet)
INLINE_ROWS = 10_000
SUMMARY_FILE = 'summary.json'
# p99.87: the one-sided 3-sigma-equivalent level (Phi(3) = 0.99865, quoted as 99.87 %)
PERCENTILES = {'p50': 50.0, 'p90': 90.0, 'p99': 99.0, 'p99.87': 99.87}
MAX_LISTED_FAILURES = 1000
MAX_PRINTED_FAILURES = 20
#: the answers a sweep is run for, printed at its end (with each sensor's peak rate and the
#: loads, by their suffixes)
HEADLINE = ('peak_in_regime', 'peak_after_exit')
LOAD_SUFFIXES = ('_rate_rad_s', '_bending_moment_nm', '_shear_n')


def answer_names(spec) -> tuple[str, ...]:
    """
    Return the answers of a sweep's cases.

    docs/model.md section 9's, a peak rate per sensor, and per load station its peak bending
    moment and shear (in the first mode's order of stations).
    """
    data = spec.vehicle_data or {}
    sensors = data.get('sensors') or []
    modes = data.get('modes') or [{}]
    stations = list((modes[0] or {}).get('moment') or {})
    return ANSWERS + tuple(f'peak_{s["name"]}_rate_rad_s' for s in sensors) + tuple(
        f'peak_{station}_{kind}' for station in stations
        for kind in ('bending_moment_nm', 'shear_n'))


def schema(spec):
    """Return the Parquet schema of a sweep's rows."""
    import pyarrow as pa
    kinds = {'float': pa.float64(), 'int': pa.int64(), 'bool': pa.bool_(), 'str': pa.string()}
    fields = [pa.field('case', pa.int64(), nullable=False), pa.field('sweep_seed', pa.int64())]
    names = {d.name for d in spec.dispersions}
    if 'buffet_seed' not in names:
        fields.append(pa.field('buffet_seed', pa.int64()))
    fields += [pa.field(d.name, kinds[d.column_kind]) for d in spec.dispersions]
    fields += [pa.field(name, pa.float64()) for name in answer_names(spec)]
    fields += [pa.field('status', pa.string()), pa.field('solver', pa.string()),
               pa.field('scalar_reason', pa.string())]   # why a case went the scalar way
    return pa.schema(fields)


def rows_table(rows: list[dict], schema):
    """Return a pyarrow Table of row dicts in the schema's column order."""
    import pyarrow as pa
    columns = []
    for field in schema:
        values = [row.get(field.name) for row in rows]
        if pa.types.is_string(field.type):
            values = [None if v is None else str(v) for v in values]
        columns.append(arrow_array(values, field.type))
    return pa.Table.from_arrays(columns, schema=schema)


def _numeric(kind, data: np.ndarray, nulls: np.ndarray):
    """Return a float64 or int64 Arrow array of numpy data and its null mask (buffers)."""
    import pyarrow as pa
    validity = pa.py_buffer(np.packbits(~nulls, bitorder='little')) if nulls.any() else None
    return pa.Array.from_buffers(kind, data.size, [validity, pa.py_buffer(data)],
                                 null_count=int(nulls.sum()))


def numpy_array(values: np.ndarray, kind):
    """
    ``pyarrow.array(values, type=kind, from_pandas=True)`` of a numpy column: NaN as null.

    From buffers for float and integer columns, as :func:`arrow_array` builds them.
    """
    import pyarrow as pa
    if kind in (pa.float64(), pa.int64()):
        dtype = np.float64 if kind == pa.float64() else np.int64
        nulls = np.isnan(values) if values.dtype.kind == 'f' else np.zeros(values.size, bool)
        data = np.where(nulls, 0, values).astype(dtype) if nulls.any() else \
            np.ascontiguousarray(values, dtype=dtype)
        return _numeric(kind, data, nulls)
    return pa.array(values, type=kind, from_pandas=True)


def arrow_array(values: list, kind):
    """
    ``pyarrow.array(values, type=kind)``, from buffers for float, integer and string columns.

    ``pyarrow.array`` imports pandas on its first call (0.3 s of a sweep's whole process,
    in every worker) only to test whether the values are pandas objects.
    """
    import pyarrow as pa
    nulls = np.array([v is None for v in values], dtype=bool)
    validity = pa.py_buffer(np.packbits(~nulls, bitorder='little')) if nulls.any() else None
    if kind in (pa.float64(), pa.int64()) and not any(isinstance(v, bool) for v in values):
        dtype = np.float64 if kind == pa.float64() else np.int64
        data = np.array([0 if v is None else v for v in values], dtype=dtype)
        return _numeric(kind, data, nulls)
    if kind == pa.string():
        encoded = [b'' if v is None else v.encode() for v in values]
        offsets = np.zeros(len(values) + 1, dtype=np.int32)
        np.cumsum([len(b) for b in encoded], out=offsets[1:])
        return pa.Array.from_buffers(kind, len(values), [
            validity, pa.py_buffer(offsets), pa.py_buffer(b''.join(encoded))],
            null_count=int(nulls.sum()))
    return pa.array(values, type=kind)


def write_spec(folder: str | Path, spec) -> Path:
    """
    ``spec.yaml``: the resolved spec, enough to rebuild any case (``sweep rerun``).

    A commands table of more than :data:`INLINE_ROWS` rows goes beside it as
    ``spec_commands.parquet`` (float64 columns: read back bit for bit), referenced from the
    spec as ``commands: {parquet: spec_commands.parquet}``: inline, 820k rows would make a
    17 MB YAML file, beyond what the YAML reader takes.
    """
    import yaml
    from .store import write_atomic
    folder = Path(folder)
    data = spec.resolved()
    commands = (data.get('flight') or {}).get('commands')
    if isinstance(commands, dict) and len(commands.get('time_s', ())) > INLINE_ROWS:
        write_atomic(folder / COMMANDS_FILE, lambda p: _write_commands(p, commands))
        data = {**data, 'flight': {**data['flight'], 'commands': {'parquet': COMMANDS_FILE}}}
    else:
        (folder / COMMANDS_FILE).unlink(missing_ok=True)   # an earlier spec's, now inline
    text = yaml.safe_dump(data, sort_keys=False, default_flow_style=None)
    return write_atomic(folder / SPEC_FILE, lambda p: Path(p).write_text(
        '# resolved sweep spec (lv_aeroelastic sweep); rebuilds every case\n' + text))


def _write_commands(path, commands: dict) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq
    table = pa.table({str(name): pa.array(np.asarray(values, dtype=np.float64))
                      for name, values in commands.items()})
    pq.write_table(table, str(path))


def read_commands(path: Path) -> dict:
    """Return a ``spec_commands.parquet`` table as the spec's inline lists (exact floats)."""
    import pyarrow.parquet as pq
    table = pq.read_table(str(path))
    return {name: numbers(table, name).tolist() for name in table.column_names}


def numbers(table, name: str) -> np.ndarray:
    """
    Return a numeric column as floats, null as NaN.

    Float and integer columns are read from their Arrow buffers (``to_numpy`` would import
    pandas, 0.3 s of a sweep's whole process); other types through ``to_numpy``.
    """
    import pyarrow as pa
    column = table.column(name)
    kind = column.type
    if kind not in (pa.float64(), pa.int64()):
        return np.asarray(column.to_numpy(), dtype=float)
    parts = [np.zeros(0)]
    dtype = np.float64 if kind == pa.float64() else np.int64
    for chunk in column.chunks:
        if len(chunk) == 0:
            continue
        validity, data = chunk.buffers()[:2]
        start, stop = chunk.offset, chunk.offset + len(chunk)
        values = np.frombuffer(data, dtype=dtype, count=stop)[start:].astype(float)
        if chunk.null_count:
            bits = np.unpackbits(np.frombuffer(validity, dtype=np.uint8), count=stop,
                                 bitorder='little')[start:]
            values[bits == 0] = np.nan
        parts.append(values)
    return np.concatenate(parts)


def _scalar_cases(table) -> dict[str, dict]:
    """Why cases went the scalar way: per reason, how many and the first five case numbers."""
    out: dict[str, dict] = {}
    if 'scalar_reason' not in table.column_names:
        return out
    for case, reason in zip(table.column('case').to_pylist(),
                            table.column('scalar_reason').to_pylist()):
        if reason:
            entry = out.setdefault(reason, {'cases': 0, 'first': []})
            entry['cases'] += 1
            if len(entry['first']) < 5:
                entry['first'].append(case)
    return out


def summarize(table, spec, info: dict | None = None) -> dict[str, Any]:
    """
    Return counts, each answer's percentiles over the ok cases, exceedance of the levels.

    Percentiles (numpy's linear interpolation) and exceedances are over the ok cases where the
    answer is defined (``count``); the exceedance of level L is the fraction of those above L.
    ``max_case`` is the case that gave the maximum (the first, at a tie).
    """
    status = table.column('status').to_pylist()
    cases = table.column('case').to_pylist()
    ok = np.array([s == 'ok' for s in status], dtype=bool)
    solvers = table.column('solver').to_pylist()
    failed = [{'case': c, 'status': s} for c, s in zip(cases, status) if s != 'ok']
    out: dict[str, Any] = {
        'cases': spec.cases, 'done': len(cases), 'ok': int(ok.sum()), 'failed': len(failed),
        'seed': spec.seed,
        'solver': {name: solvers.count(name) for name in ('scalar', 'batch')},
        'scalar_cases': _scalar_cases(table),
    }
    out.update(info or {})
    answers = {}
    case_numbers = np.asarray(cases, dtype=np.int64)[ok]
    for name in answer_names(spec):
        values = numbers(table, name)[ok]
        finite = np.isfinite(values)
        values, where = values[finite], case_numbers[finite]
        entry: dict[str, Any] = {'count': int(values.size)}
        if values.size:
            entry['mean'] = float(values.mean())
            for key, q in PERCENTILES.items():
                entry[key] = float(np.percentile(values, q))
            k = int(np.argmax(values))
            entry['max'] = float(values[k])
            entry['max_case'] = int(where[k])
        answers[name] = entry
    out['answers'] = answers
    exceed = {}
    for name, levels in spec.levels.items():
        values = numbers(table, name)[ok]
        values = values[np.isfinite(values)]
        exceed[name] = {f'{level:g}': (float((values > level).mean()) if values.size else None)
                        for level in levels}
    out['exceedance'] = exceed
    out['failed_cases'] = failed[:MAX_LISTED_FAILURES]
    if len(failed) > MAX_LISTED_FAILURES:
        out['failed_cases_truncated'] = len(failed) - MAX_LISTED_FAILURES
    return out


def is_headline(name: str) -> bool:
    """Whether an answer is one a sweep exists for: the peaks, of the mode, sensors, loads."""
    return name in HEADLINE or (name.startswith('peak_') and name.endswith(LOAD_SUFFIXES))


def headline(summary: dict, folder: str | Path, plotted: bool) -> dict[str, Any]:
    """
    Return what ``sweep`` prints at its end.

    Each peak's p99.87 and maximum with the case that gave it, the failed cases (the first
    MAX_PRINTED_FAILURES) and where cases.parquet, summary.json and sweep.png are.
    """
    answers = {}
    for name, entry in summary.get('answers', {}).items():
        if is_headline(name):
            answers[name] = {k: entry.get(k) for k in ('count', 'p99.87', 'max', 'max_case')}
    failed = summary.get('failed_cases', [])
    folder = Path(folder)
    files = {'cases': str(folder / CASES_FILE), 'summary': str(folder / SUMMARY_FILE)}
    if plotted:
        from .plot import PNG
        files['plot'] = str(folder / PNG)
    return {'answers': answers, 'failed_cases': failed[:MAX_PRINTED_FAILURES],
            **({'failed_cases_not_printed': summary['failed'] - MAX_PRINTED_FAILURES}
               if summary.get('failed', 0) > MAX_PRINTED_FAILURES else {}),
            'files': files}


def write_summary(folder: str | Path, summary: dict) -> Path:
    """``summary.json`` (NaN never appears: undefined values are null)."""
    path = Path(folder) / SUMMARY_FILE

    def clean(x):
        if isinstance(x, float) and not math.isfinite(x):
            return None
        if isinstance(x, dict):
            return {k: clean(v) for k, v in x.items()}
        if isinstance(x, list):
            return [clean(v) for v in x]
        return x
    from .store import write_atomic
    text = json.dumps(clean(summary), indent=2) + '\n'
    return write_atomic(path, lambda p: Path(p).write_text(text))
