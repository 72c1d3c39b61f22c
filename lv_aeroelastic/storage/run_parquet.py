# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""A run as Parquet: one zstd row group per block, closed valid before it would not fit."""

from __future__ import annotations

from pathlib import Path
import shutil

from . import run_common
from .run_common import _arrow, _close_quietly, _column_arrays, _existing_dir, _reason, \
    human_bytes, output_from_columns, RunWriter
from ..core.simulation import Output, OUTPUT_COLUMNS
from ..errors import RecordingError

#: Parquet row groups: zstd, no dictionary for the floats (unique values), plain encoding.
PARQUET_COMPRESSION = 'zstd'


def _schema(names):
    import pyarrow as pa
    return pa.schema([pa.field(n, pa.int8() if n == 'regime_active' else pa.float64(),
                               nullable=False) for n in names])


def _table(block: Output, schema):
    import pyarrow as pa
    cols = _column_arrays(block)
    if tuple(cols) != tuple(schema.names):
        raise RecordingError(f'block columns {", ".join(cols)} differ from the file\'s '
                             f'{", ".join(schema.names)}')
    return pa.Table.from_arrays([_arrow(cols[n], 'int8' if n == 'regime_active' else 'float64')
                                 for n in schema.names], schema=schema)


class ParquetRunWriter(RunWriter):
    """
    A run as Parquet: one row group per block, zstd, the CSV's columns (float64, int8 regime).

    A Parquet file is readable only with its footer, written at close. So that a full disk
    or a file size limit never leaves an unreadable file, each block is first bounded (raw
    size plus zstd's and the pages' worst-case overhead, checked against the measured sizes
    in the tests) and written only if it and the footer that follows still fit the free space
    and the file size limit; otherwise the file is closed there, valid, and a
    :class:`RecordingError` says so. A write that fails all the same (space taken by another
    process meanwhile) leaves no valid footer: the file is removed and the error says so.
    """

    kind = 'Parquet'
    #: the footer's share per column chunk and its fixed part (schema, Arrow schema), bounds
    FOOTER_PER_CHUNK = 600
    FOOTER_FIXED = 65536
    #: free space kept back (the other writers of the same run share the disk)
    MARGIN = 1 << 20

    def __init__(self, path: str | Path):
        self._open(path)
        self._folder = _existing_dir(self.path.parent)
        self._limit = run_common._file_size_limit(self._folder)
        self._writer = None
        self._schema = None
        self.row_groups = 0
        self.rows = 0
        self.last_time = None
        self.closed = False

    def block_bound(self, rows: int, columns: int) -> int:
        """Worst-case bytes of one row group: raw values, zstd's bound, page headers."""
        raw = rows * (8 * (columns - 1) + 1)
        return int(raw * 1.01) + 4096 * columns + 65536

    def footer_bound(self, row_groups: int, columns: int) -> int:
        """Worst-case bytes of the footer of ``row_groups`` row groups."""
        return self.FOOTER_FIXED + self.FOOTER_PER_CHUNK * row_groups * columns

    def _room(self) -> float:
        position = self._sink.tell()
        free = shutil.disk_usage(self._folder).free - self.MARGIN
        return min(self._limit - position, free)

    def write(self, block: Output) -> None:
        """Append the block as a row group, or close the file valid when it would not fit."""
        import pyarrow.parquet as pq
        n = block.time_s.size
        if n == 0:
            return
        columns = len(block.column_names)
        need = self.block_bound(n, columns) + self.footer_bound(self.row_groups + 1, columns)
        room = self._room()
        if need > room:
            why = ('the file size limit' if self._limit - self._sink.tell() < need
                   else 'the free space')
            if self.rows:
                self.close()
            else:
                self.abort()   # a file of no rows keeps nothing: removed
            kept = (f'kept {self.rows} rows (to t = {self.last_time:.6g} s) in a valid file'
                    if self.rows else 'no row fitted, and the file was removed')
            raise RecordingError(f'writing {self.path} stopped: the next block would exceed '
                                 f'{why} ({human_bytes(max(room, 0))} left); {kept}')
        try:
            if self._writer is None:
                self._schema = _schema(block.column_names)
                self._writer = pq.ParquetWriter(
                    self._sink, self._schema, compression=PARQUET_COMPRESSION,
                    use_dictionary=['regime_active'])
            self._writer.write_table(_table(block, self._schema), row_group_size=n)
        except OSError as err:
            self.abort()
            raise RecordingError(f'writing {self.path} failed: {_reason(err)}; the Parquet '
                                 'file had no footer yet and was removed') from None
        self.row_groups += 1
        self.rows += n
        self.last_time = float(block.time_s[-1])

    def abort(self) -> None:
        """Give up after a failed write: a Parquet file without footer is removed."""
        if self.closed:
            return
        self.closed = True
        _close_quietly(self._writer, self._sink)
        self.remove()

    def _finish(self) -> None:
        """Write the footer."""
        if self._writer is None:  # no block: an empty file with the schema
            import pyarrow.parquet as pq
            self._writer = pq.ParquetWriter(self._sink, _schema(OUTPUT_COLUMNS),
                                            compression=PARQUET_COMPRESSION)
        self._writer.close()
        self._sink.close()

    def _fail(self, err: OSError) -> RecordingError:
        self.abort()
        return RecordingError(f'closing {self.path} failed: {_reason(err)}; the Parquet '
                              'file had no footer and was removed')


def write_parquet(output: Output, path: str | Path) -> Path:
    """Write a whole run as Parquet (see :class:`ParquetRunWriter`)."""
    writer = ParquetRunWriter(path)
    writer.write(output)
    return writer.close()


def read_parquet(path: str | Path) -> Output:
    """Read a run Parquet file written by :class:`ParquetRunWriter`."""
    import pyarrow as pa
    import pyarrow.parquet as pq
    path = Path(path)
    try:
        table = pq.read_table(path)
    except OSError as err:
        raise RecordingError(f'cannot read {path}: {_reason(err)}') from None
    except pa.ArrowInvalid as err:
        raise RecordingError(f'{path} is not a Parquet run: {str(err).splitlines()[0]}'
                             ) from None
    return output_from_columns({n: table.column(n).to_numpy() for n in table.column_names},
                               path)
