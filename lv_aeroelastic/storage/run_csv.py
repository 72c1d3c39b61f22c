# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""A run as CSV: floats in their shortest round-trip text, written block by block, read back."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .run_common import _arrow, _close_quietly, _column_arrays, _reason, _strings, \
    broken_pipe, output_from_columns, RunWriter
from ..core.simulation import Output, OUTPUT_COLUMNS
from ..errors import RecordingError

#: CSV rows formatted at a time (bounded memory for the text).
CSV_BATCH = 8192


def float_text(values: np.ndarray):
    """
    Format float64 as CSV text: pyarrow's shortest round-trip form, integral values as Python's.

    The shortest form writes 1.0 as ``1``; a column whose first rows are integral (the
    amplitude at the start, the flow force before the first change) would then be guessed
    as integers by readers that infer types from the first rows (polars reads 100) and
    fail at the first fraction. Integral values are few distinct ones (0, 1, -1, whole
    seconds), so each distinct one is written once by ``repr`` (``1.0``, ``1e+16``: also
    shortest round-trip) and put in place.
    """
    import pyarrow as pa
    call, cast_options = _compute()
    values = np.ascontiguousarray(values, dtype=np.float64)
    text = call('cast', [_arrow(values, 'float64')], cast_options(pa.string()))
    mask = np.isfinite(values) & (values == np.trunc(values))
    if mask.any():
        # by bit pattern, so that -0.0 keeps its sign
        bits, inverse = np.unique(values[mask].view(np.int64), return_inverse=True)
        distinct = _strings([repr(float(x)) for x in bits.view(np.float64)])
        text = call('replace_with_mask', [text, _arrow(mask, 'bool'),
                                          call('take', [distinct,
                                                        _arrow(inverse.ravel(), 'int64')])])
    return text


def _compute():
    """
    Return pyarrow's ``call_function`` and ``CastOptions`` (public in ``pyarrow.compute``).

    Taken from the extension module they live in: importing ``pyarrow.compute`` itself builds
    a Python wrapper with a docstring for every compute function, 0.1-0.2 s, a good part of a
    whole short ``simulate --csv``.
    """
    try:
        from pyarrow._compute import call_function, CastOptions
    except ImportError:   # another layout of pyarrow: the public module
        from pyarrow.compute import call_function, CastOptions
    return call_function, CastOptions


def _csv_table(cols: dict):
    import pyarrow as pa
    return pa.Table.from_arrays(
        [_arrow(v, 'int8') if n == 'regime_active' else float_text(v) for n, v in cols.items()],
        names=list(cols))


class CsvRunWriter(RunWriter):
    """
    A run CSV, one pyarrow ``CSVWriter`` batch per block.

    Header ``time_s,displacement,...`` (``Output.column_names``, unquoted as before); floats
    in their shortest round-trip text (:func:`float_text`), so reading gives the float64
    values back exactly; ``regime_active`` 0/1. After each block the file size is
    remembered: a failed write cuts the file back to it, so the file ends with a whole row.
    """

    kind = 'CSV'

    def __init__(self, path: str | Path):
        self._open(path)
        self._writer = None
        self._names = None
        self.good_bytes = 0
        self.rows = 0
        self.last_time = None
        self.closed = False

    def write(self, block: Output) -> None:
        """Append the block's rows; on failure cut back to the last block and raise."""
        import pyarrow.csv as pacsv
        n = block.time_s.size
        if n == 0:
            return
        cols = _column_arrays(block)
        try:
            for lo in range(0, n, CSV_BATCH):
                # formatted in batches: the text of a whole block would be ~20 MB at once
                table = _csv_table({k: v[lo:lo + CSV_BATCH] for k, v in cols.items()})
                if self._writer is None:
                    self._names = block.column_names
                    self._sink.write((','.join(block.column_names) + '\n').encode())
                    self._writer = pacsv.CSVWriter(self._sink, table.schema,
                                                   write_options=pacsv.WriteOptions(
                                                       include_header=False,
                                                       quoting_style='none'))
                elif block.column_names != self._names:
                    raise RecordingError(f'{self.path}: block columns differ from the header')
                self._writer.write_table(table)
        except OSError as err:
            raise self._fail(err) from None
        self.good_bytes = self._sink.tell()
        self.rows += n
        self.last_time = float(block.time_s[-1])

    def _fail(self, err: OSError) -> OSError:
        self.abort()
        kept = (f'kept {self.rows} whole rows (to t = {self.last_time:.6g} s)' if self.rows
                else 'nothing was written')
        if isinstance(err, BrokenPipeError):
            return broken_pipe(self.path, kept)
        return RecordingError(f'writing {self.path} failed: {_reason(err)}; {kept}')

    def abort(self) -> None:
        """Stop after a failure: close and cut the file back to its last whole block."""
        if self.closed:
            return
        self.closed = True
        _close_quietly(self._writer, self._sink)  # the cut below repairs a failed flush
        try:
            self.cut(self.good_bytes)
        except OSError:
            pass

    def _finish(self) -> None:
        """Finish the file (the header alone if no sample was written)."""
        if self._writer is not None:
            self._writer.close()
        self._sink.close()


def write_csv(output: Output, path: str | Path) -> Path:
    """Write a whole run as CSV (see :class:`CsvRunWriter`)."""
    writer = CsvRunWriter(path)
    writer.write(output)
    return writer.close()


def read_csv(path: str | Path) -> Output:
    """Read a run CSV (this writer's or the older ``%.9g`` one); extra columns go to extra."""
    import pyarrow as pa
    import pyarrow.csv as pacsv
    path = Path(path)
    try:
        with open(path, 'rb') as stream:
            header = stream.readline().decode('utf-8', 'replace').strip()
        names = [n.strip().strip('"') for n in header.split(',')] if header else []
        if tuple(names[:len(OUTPUT_COLUMNS)]) != OUTPUT_COLUMNS:
            raise RecordingError(f'{path}: expected the header {",".join(OUTPUT_COLUMNS)}'
                                 f'[,...], got {header[:80]!r}')
        types = {n: pa.float64() for n in names}
        table = pacsv.read_csv(path, convert_options=pacsv.ConvertOptions(
            column_types=types))
    except OSError as err:
        raise RecordingError(f'cannot read {path}: {_reason(err)}') from None
    except pa.ArrowInvalid as err:
        raise RecordingError(f'{path} is not a run CSV: {str(err).splitlines()[0]}') from None
    return output_from_columns({n: table.column(n).to_numpy() for n in table.column_names},
                               path)
