# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
What the run writers share: the writer base, write-error reasons, space and size limits.

Also the block's columns as numpy arrays and their zero-copy Arrow wrapping, which the CSV
and Parquet writers both use (see :mod:`.run_csv`, :mod:`.run_parquet`, :mod:`.run_bag`).
"""

from __future__ import annotations

import errno
import math
import os
from pathlib import Path
import re
import stat
import sys

import numpy as np

from .outputs import is_stdout
from ..core.simulation import Output, OUTPUT_COLUMNS
from ..errors import RecordingError


class _CountingStream:
    """A binary stream that counts what was written to it: a pipe has no position to ask."""

    def __init__(self, raw):
        self.raw = raw
        self.written = 0
        self.closed = False

    def write(self, data) -> int:
        self.raw.write(data)
        self.written += len(data)
        return len(data)

    def flush(self) -> None:
        self.raw.flush()

    def tell(self) -> int:
        return self.written

    def writable(self) -> bool:
        return True

    def close(self) -> None:
        """Flush, leaving standard output itself open (the interpreter closes it)."""
        if not self.closed:
            self.closed = True
            self.raw.flush()


def broken_pipe(path, kept: str) -> BrokenPipeError:
    """
    Return the error of a write to a pipe whose reader has gone (``--csv - | head``).

    Not a :class:`RecordingError`: the command line ends quietly when the pipe is its own
    standard output, as Unix tools do (``lv_aeroelastic.cli``), and says this line otherwise.
    """
    return BrokenPipeError(errno.EPIPE, f'writing {path} failed: Broken pipe; {kept}')


def human_bytes(n: float) -> str:
    """``612 GB``: decimal units, three significant figures."""
    for unit, scale in (('TB', 1e12), ('GB', 1e9), ('MB', 1e6), ('kB', 1e3)):
        if n >= scale:
            return f'{n / scale:.3g} {unit}'
    return f'{int(n)} B'


def _reason(err: BaseException) -> str:
    """Return the OS reason of a write error (``File too large``), also from pyarrow."""
    number = getattr(err, 'errno', None)
    if not number:
        match = re.search(r'errno (\d+)', str(err), re.IGNORECASE)
        number = int(match.group(1)) if match else None
    if number:
        return os.strerror(number)
    return str(err).splitlines()[0] if str(err) else type(err).__name__


def _close_quietly(*objects) -> None:
    """Close a writer and its sink after a failed write: closing fails again, and is moot."""
    for obj in objects:
        try:
            getattr(obj, 'close', lambda: None)()
        except (OSError, ValueError):
            pass  # the flush of the failed write fails again; the caller repairs the file


def _existing_dir(path: Path) -> Path:
    """Return the nearest existing folder at or above ``path`` (the one to ask for space)."""
    path = path.absolute()
    while not path.exists():
        path = path.parent
    return path if path.is_dir() else path.parent


def _file_size_limit(folder: Path) -> float:
    """Largest file this process may write in ``folder``: RLIMIT_FSIZE and the file system's."""
    limit = math.inf
    try:
        import resource
        soft = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
        if soft != resource.RLIM_INFINITY:
            limit = float(soft)
    except (ImportError, OSError, ValueError):
        pass
    try:
        bits = os.pathconf(folder, 'PC_FILESIZEBITS')
        if 0 < bits < 64:
            limit = min(limit, float(2 ** (bits - 1) - 1))
    except (OSError, ValueError):
        pass
    return limit


def _regime_int8(block: Output) -> np.ndarray:
    return np.asarray(block.regime_active).astype(np.int8)


def _column_arrays(block: Output) -> dict:
    """Return the block's columns in CSV order: float64, regime_active int8 (0/1)."""
    cols = {}
    for name, values in zip(block.column_names, block.columns()):
        cols[name] = (_regime_int8(block) if name == 'regime_active'
                      else np.ascontiguousarray(values, dtype=np.float64))
    return cols


def _arrow(values: np.ndarray, kind: str):
    """
    Wrap a numpy array as an Arrow array without a copy (float64, int8, int64 or bool).

    ``pyarrow.array`` would do the same but imports pandas on its first call (0.4 s, more than
    a whole short ``simulate --csv``), so the buffers are handed over directly.
    """
    import pyarrow as pa
    if kind == 'bool':
        bits = np.packbits(np.asarray(values, dtype=bool), bitorder='little')
        return pa.Array.from_buffers(pa.bool_(), len(values), [None, pa.py_buffer(bits)])
    data = np.ascontiguousarray(values, dtype=kind)
    return pa.Array.from_buffers(getattr(pa, kind)(), len(data), [None, pa.py_buffer(data)])


def _strings(texts: list[str]):
    """Build a small Arrow string array from ASCII texts (see :func:`_arrow`)."""
    import pyarrow as pa
    data = ''.join(texts).encode('ascii')
    offsets = np.concatenate(([0], np.cumsum([len(t) for t in texts]))).astype(np.int32)
    return pa.Array.from_buffers(pa.string(), len(texts),
                                 [None, pa.py_buffer(offsets), pa.py_buffer(data)])


class RunWriter:
    """
    Base of the run writers: a context manager, and one close for all of them.

    A failed close becomes one :class:`RecordingError` after the file is left readable (each
    writer's ``_fail``).

    Subclasses write blocks with ``write(block)`` and finish the file in ``_finish()``.
    """

    kind = ''
    closed = False
    regular = False
    path: Path

    def __enter__(self) -> 'RunWriter':
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is None:
            self.close()
        else:
            self.abort()
        return False

    def close(self) -> Path:
        """Finish the file; return its path."""
        if not self.closed:
            try:
                self._finish()
                self.closed = True
            except OSError as err:
                raise self._fail(err) from None
        return self.path

    def _open(self, path: str | Path) -> None:
        """
        Create the file as a pyarrow sink (CSV, Parquet); refuse with the reason.

        ``-`` is standard output. Only a regular file is ever cut back or removed after a
        failure: a path such as ``/dev/stdout`` names a pipe or terminal that is not this
        writer's to delete.
        """
        import pyarrow as pa
        self.path = Path(path)
        if is_stdout(path):
            sys.stdout.flush()
            self._sink = pa.PythonFile(_CountingStream(sys.stdout.buffer), mode='w')
            self.regular = False
            return
        try:
            self._sink = pa.OSFile(str(self.path), 'wb')
            self.regular = stat.S_ISREG(os.stat(self.path).st_mode)
        except OSError as err:
            raise RecordingError(f'cannot create {self.path}: {_reason(err)}') from None

    def remove(self) -> None:
        """Remove the file this writer created (a regular file only; see :meth:`_open`)."""
        if self.regular:
            self.path.unlink(missing_ok=True)

    def cut(self, size: int) -> None:
        """Cut the file back to ``size`` bytes (0: remove it); a regular file only."""
        if not self.regular:
            return
        if size:
            os.truncate(self.path, size)
        else:
            self.path.unlink(missing_ok=True)

    def _finish(self) -> None:
        raise NotImplementedError

    def _fail(self, err: OSError) -> RecordingError:
        raise NotImplementedError

    def abort(self) -> None:
        """Give up after a failure, leaving what was written readable."""
        raise NotImplementedError


def output_from_columns(columns: dict, source) -> Output:
    """Return the run of named columns (the seven of OUTPUT_COLUMNS first, then extra)."""
    names = tuple(columns)
    if names[:len(OUTPUT_COLUMNS)] != OUTPUT_COLUMNS:
        raise RecordingError(f'{source}: expected the columns {",".join(OUTPUT_COLUMNS)} '
                             f'first, got {",".join(names[:len(OUTPUT_COLUMNS)])}')
    base = [np.asarray(columns[n], dtype=float) for n in OUTPUT_COLUMNS]
    extra = {n: np.asarray(columns[n], dtype=float) for n in names[len(OUTPUT_COLUMNS):]}
    return Output(*base, extra=extra)
