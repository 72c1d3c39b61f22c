# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Products of a run, offline: CSV, Parquet and bag, written block by block, and read back.

A *run* is the sampled output of :class:`~lv_aeroelastic.core.simulation.Simulation` (the CSV
columns: the seven of :data:`OUTPUT_COLUMNS`, then ``Output.extra``) plus the regime
intervals; it can come from an offline simulation, from its CSV or Parquet file, or from a
bag that the node or ``simulate --out`` recorded.

:func:`simulate_to_files` runs :meth:`Simulation.blocks` once and streams every block to the
writers (:class:`CsvRunWriter`, :class:`ParquetRunWriter`, :class:`BagRunWriter`) and to the
incremental :class:`RunSummary`, so memory is bounded by one block whatever the duration
(issue 7 item 3). Before anything is written the expected sizes are checked against the free
space; a write that fails later (disk full, file size limit) ends with one
:class:`~lv_aeroelastic.errors.RecordingError` line and leaves readable files: the CSV cut
back to its last whole block, the bag readable to its last flushed chunk (``repair``
finishes it), the Parquet file closed with a valid footer before it would not fit.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
import re
import shutil
import struct

import numpy as np

from . import topics as interface
from ..core import analytic, diagnostics
from ..core.simulation import BLOCK_SAMPLES, ImuSamples, Output, OUTPUT_COLUMNS
from ..errors import ParameterError, RecordingError

#: Sizes the up-front check assumes, measured on paper and two-mode runs (see
#: test_runfiles.py::test_size_estimates_match_real_files): bytes per CSV float cell with its
#: comma (shortest round-trip text of a float64), per Parquet float cell (zstd on float64),
#: and per bag message (MCAP record, zstd chunk, 16-byte message index) by type.
CSV_BYTES_PER_FLOAT = 17.0
PARQUET_BYTES_PER_FLOAT = 5.5
BAG_BYTES_FLOAT64 = 33.0
BAG_BYTES_JOINT_STATE = 40.0
BAG_BYTES_PER_JOINT = 12.0
BAG_BYTES_IMU = 60.0
#: Refuse a run whose outputs would exceed this whatever the free space (a typo in --duration).
MAX_RUN_BYTES = 10 ** 12
#: Parquet row groups: zstd, no dictionary for the floats (unique values), plain encoding.
PARQUET_COMPRESSION = 'zstd'
#: CSV rows formatted at a time (bounded memory for the text).
CSV_BATCH = 8192
#: Bag messages are merged in time order and written in pieces of this many (bounded memory).
BAG_PIECE = 32768


# --- helpers ---------------------------------------------------------------------------------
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


def _schema(names):
    import pyarrow as pa
    return pa.schema([pa.field(n, pa.int8() if n == 'regime_active' else pa.float64(),
                               nullable=False) for n in names])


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


def _table(block: Output, schema):
    import pyarrow as pa
    cols = _column_arrays(block)
    if tuple(cols) != tuple(schema.names):
        raise RecordingError(f'block columns {", ".join(cols)} differ from the file\'s '
                             f'{", ".join(schema.names)}')
    return pa.Table.from_arrays([_arrow(cols[n], 'int8' if n == 'regime_active' else 'float64')
                                 for n in schema.names], schema=schema)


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
    import pyarrow.compute as pc
    values = np.ascontiguousarray(values, dtype=np.float64)
    text = pc.cast(_arrow(values, 'float64'), pa.string())
    mask = np.isfinite(values) & (values == np.trunc(values))
    if mask.any():
        # by bit pattern, so that -0.0 keeps its sign
        bits, inverse = np.unique(values[mask].view(np.int64), return_inverse=True)
        distinct = _strings([repr(float(x)) for x in bits.view(np.float64)])
        text = pc.replace_with_mask(text, _arrow(mask, 'bool'),
                                    pc.take(distinct, _arrow(inverse.ravel(), 'int64')))
    return text


def _csv_table(cols: dict):
    import pyarrow as pa
    return pa.Table.from_arrays(
        [_arrow(v, 'int8') if n == 'regime_active' else float_text(v) for n, v in cols.items()],
        names=list(cols))


# --- CSV ---------------------------------------------------------------------------------------
class RunWriter:
    """
    Base of the run writers: a context manager, and one close for all of them.

    A failed close becomes one :class:`RecordingError` after the file is left readable (each
    writer's ``_fail``).

    Subclasses write blocks with ``write(block)`` and finish the file in ``_finish()``.
    """

    kind = ''
    closed = False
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
        """Create the file as a pyarrow sink (CSV, Parquet); refuse with the reason."""
        import pyarrow as pa
        self.path = Path(path)
        try:
            self._sink = pa.OSFile(str(self.path), 'wb')
        except OSError as err:
            raise RecordingError(f'cannot create {self.path}: {_reason(err)}') from None

    def _finish(self) -> None:
        raise NotImplementedError

    def _fail(self, err: OSError) -> RecordingError:
        raise NotImplementedError

    def abort(self) -> None:
        """Give up after a failure, leaving what was written readable."""
        raise NotImplementedError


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

    def _fail(self, err: OSError) -> RecordingError:
        self.abort()
        kept = (f'kept {self.rows} whole rows (to t = {self.last_time:.6g} s)' if self.rows
                else 'nothing was written')
        return RecordingError(f'writing {self.path} failed: {_reason(err)}; {kept}')

    def abort(self) -> None:
        """Stop after a failure: close and cut the file back to its last whole block."""
        if self.closed:
            return
        self.closed = True
        _close_quietly(self._writer, self._sink)  # the cut below repairs a failed flush
        try:
            if self.good_bytes:
                os.truncate(self.path, self.good_bytes)
            else:
                self.path.unlink(missing_ok=True)
        except OSError:
            pass

    def _finish(self) -> None:
        """Finish the file (the header alone if no sample was written)."""
        if self._writer is not None:
            self._writer.close()
        self._sink.close()


# --- Parquet -----------------------------------------------------------------------------------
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
        self._limit = _file_size_limit(self._folder)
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
            self.close()
            kept = (f'kept {self.rows} rows (to t = {self.last_time:.6g} s) in a valid file'
                    if self.rows else 'the file holds no rows')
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
        self.path.unlink(missing_ok=True)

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


# --- fixed-layout CDR payloads -----------------------------------------------------------------
class FixedLayout:
    """
    CDR payloads of a fixed-size message, built for whole arrays at once by numpy.

    A message's size is fixed once its strings are: a template, with the header stamp and
    ``count`` float64 fields patched in.

    The template and the field offsets come from :mod:`messages` itself (a message encoded
    with sentinel values; each sentinel must occur exactly once), and the construction checks
    that a patched payload equals the encoder's bytes, so the two cannot drift apart.
    """

    SEC, NSEC = 0x5EC0A5B1, 0x0A5B5EC1   # sentinel stamp: int32 seconds, nanoseconds < 1e9

    def __init__(self, encode, count: int):
        self.encode, self.count = encode, count
        sentinels = [1e-300 * (1.0 + 0.1234567891 * (k + 1)) for k in range(count)]
        template = encode(self.SEC * 10 ** 9 + self.NSEC, sentinels)
        names, formats, offsets = ['sec', 'nsec'], ['<i4', '<u4'], []
        patterns = [struct.pack('<i', self.SEC), struct.pack('<I', self.NSEC)] + \
            [struct.pack('<d', s) for s in sentinels]
        for pattern in patterns:
            if template.count(pattern) != 1:
                raise RuntimeError('FixedLayout: a sentinel is not unique in the template')
            offsets.append(template.index(pattern))
        names += [f'v{k}' for k in range(count)]
        formats += ['<f8'] * count
        self.size = len(template)
        self.dtype = np.dtype({'names': names, 'formats': formats, 'offsets': offsets,
                               'itemsize': self.size})
        self.template = np.frombuffer(template, dtype=np.uint8)
        varying = np.zeros(self.size, dtype=bool)
        for offset, pattern in zip(offsets, patterns):
            varying[offset:offset + len(pattern)] = True
        self.constant = ~varying
        check_t, check_v = 1_234_567_890_123, [0.5 + k for k in range(count)]
        if self.payloads(np.array([check_t]), np.array([check_v]))[0] != \
                encode(check_t, check_v):
            raise RuntimeError('FixedLayout: patched payload differs from the encoder')

    def payloads(self, t_ns: np.ndarray, values: np.ndarray) -> list[bytes]:
        """One payload per row: stamps ``t_ns`` (int64), ``values`` (n, count)."""
        n = len(t_ns)
        raw = np.tile(self.template, n)
        rec = raw.view(self.dtype)
        t_ns = np.asarray(t_ns, dtype=np.int64)
        rec['sec'] = t_ns // 1_000_000_000
        rec['nsec'] = t_ns % 1_000_000_000
        values = np.asarray(values, dtype=np.float64).reshape(n, self.count)
        for k in range(self.count):
            rec[f'v{k}'] = values[:, k]
        return raw.view(f'V{self.size}').tolist()

    def parse(self, payloads: list[bytes]):
        """(t_ns, values (n, count)) of payloads of this exact layout, else None."""
        n = len(payloads)
        raw = np.frombuffer(b''.join(payloads), dtype=np.uint8)
        if raw.size != n * self.size:
            return None
        table = raw.reshape(n, self.size)
        if n and not np.array_equal(table[:, self.constant],
                                    np.broadcast_to(self.template[self.constant],
                                                    (n, int(self.constant.sum())))):
            return None
        rec = raw.view(self.dtype)
        t_ns = rec['sec'].astype(np.int64) * 1_000_000_000 + rec['nsec'].astype(np.int64)
        values = np.column_stack([rec[f'v{k}'] for k in range(self.count)]) if n else \
            np.empty((0, self.count))
        return t_ns, values


_FLOAT64 = np.dtype([('h', 'V4'), ('v', '<f8')])


def float64_payloads(values: np.ndarray) -> list[bytes]:
    """std_msgs/Float64 payloads: the CDR header ``00 01 00 00`` then the 8-byte double."""
    from . import messages
    rec = np.empty(len(values), dtype=_FLOAT64)
    rec['h'] = np.void(messages.HEADER)
    rec['v'] = values
    return rec.view('V12').tolist()


def parse_float64(payloads: list[bytes]) -> np.ndarray | None:
    """Values of std_msgs/Float64 payloads, or None if any is not the 12-byte CDR_LE form."""
    from . import messages
    raw = b''.join(payloads)
    if len(raw) != 12 * len(payloads):
        return None
    rec = np.frombuffer(raw, dtype=_FLOAT64)
    if rec.size and not (rec['h'] == np.void(messages.HEADER)).all():
        return None
    return rec['v'].copy()


def joint_layout(frame_id: str, names) -> FixedLayout:
    """``bending_mode`` JointState: position, velocity, effort of each joint (in that order)."""
    from . import messages
    names = tuple(names)
    n = len(names)

    def encode(t_ns, v):
        return messages.encode(interface.JOINT_STATE, {
            'header': {'stamp': messages.stamp(t_ns), 'frame_id': frame_id}, 'name': names,
            'position': list(v[:n]), 'velocity': list(v[n:2 * n]),
            'effort': list(v[2 * n:3 * n])})
    return FixedLayout(encode, 3 * n)


def imu_covariances(gyro_variance: float, accel_variance: float) -> tuple[list, list, list]:
    """
    (angular velocity, linear acceleration, orientation) covariances of sensor_msgs/Imu.

    The per-sample white-noise variances on the diagonals, as the message's comment asks
    ("if all you know is the variance of each measurement ... along the diagonal"), and
    ``orientation_covariance[0] = -1``: no orientation estimate.
    """
    gyro = [0.0] * 9
    accel = [0.0] * 9
    for k in (0, 4, 8):
        gyro[k], accel[k] = float(gyro_variance), float(accel_variance)
    return gyro, accel, [-1.0] + [0.0] * 8


def imu_layout(frame_id: str, covariances) -> FixedLayout:
    """sensor_msgs/Imu of one sensor: angular velocity x, y, z then linear acceleration."""
    from . import messages

    def encode(t_ns, v):
        return messages.imu(t_ns, frame_id, v[0:3], v[3:6], *covariances)
    return FixedLayout(encode, 6)


# --- bag ---------------------------------------------------------------------------------------
def _ns(origin_ns: int, t_s) -> np.ndarray:
    return origin_ns + np.round(np.asarray(t_s, dtype=float) * 1e9).astype(np.int64)


class BagRunWriter(RunWriter):
    """
    Record a run as the node records itself: the same topics, types and QoS, per block.

    Outputs (``displacement``, ``force``, ``envelope``, ``amplitude``, ``bending_mode`` with
    one joint per mode, ``fairing_deflection`` for a vehicle file, ``buffet_force`` with
    buffet) at every sample; ``imu/<sensor>`` at the sensor's own sample times; the inputs
    at their flight times; ``flow_state`` at the start and at each change; ``/diagnostics``
    once a second. Payloads are built with numpy (:class:`FixedLayout`,
    :func:`float64_payloads`) and merged in time order; the one per-message Python step left
    is :meth:`BagWriter.write`. Every chunk the MCAP writer flushes is readable at once.
    """

    kind = 'bag'

    def __init__(self, folder: str | Path, params, *, vehicle_file: bool = False,
                 sensors: dict | None = None, buffet: bool = False, flight=None,
                 origin_ns: int = 0, t0: float = 0.0, initial_flow: tuple | None = None):
        self.params = params
        self.frame_id = params.frame_id
        self.flight = flight
        self.origin_ns = int(origin_ns)
        self.t0 = t0
        self.sensors = dict(sensors or {})   # name: (frame_id, covariances)
        self.vehicle_file = vehicle_file
        from .bags import BagWriter, unique_bag_path
        self.writer = BagWriter(unique_bag_path(folder))
        self.folder = self.writer.folder
        self.path = self.folder
        self._flow = initial_flow            # (active, sides) of the latest flow_state
        self._pending_initial = initial_flow is not None
        self._next_diag_ns = None
        self._input_done = -1                # index of the last flight sample written
        self._joint_layout = None
        self._imu_layouts = {name: imu_layout(frame, cov)
                             for name, (frame, cov) in self.sensors.items()}
        self.messages = 0
        self.last_time = None
        self.closed = False
        outputs = interface.run_outputs(vehicle_file, tuple(self.sensors), buffet)
        try:
            self.writer.set_origin(self.origin_ns)
            for name, type_name in interface.INPUTS.items():
                self.writer.add_topic('/' + name, type_name, interface.SENSOR_QOS)
            for name, type_name in outputs.items():
                self.writer.add_topic('/' + name, type_name, self._qos(name))
            self.writer.add_topic(interface.DIAGNOSTICS, interface.DIAGNOSTIC_ARRAY,
                                  interface.OUTPUT_QOS)
        except OSError as err:
            raise self._fail(err) from None

    @staticmethod
    def _qos(name: str) -> dict:
        if name == 'flow_state':
            return interface.STATE_QOS      # latched: a late joiner gets the state
        if name.startswith('imu/'):
            return interface.SENSOR_QOS     # sensor data, as IMU drivers offer it
        return interface.OUTPUT_QOS

    @classmethod
    def for_simulation(cls, folder, sim, params=None, flight=None,
                       origin_ns: int = 0) -> 'BagRunWriter':
        """Return a writer for ``sim``'s run: its topics, sensors, covariances, start state."""
        sensors = {name: (model.sensor.frame_id or name,
                          imu_covariances(model.gyro_variance, model.accel_variance))
                   for name, model in sim.imus.items()}
        return cls(folder, params if params is not None else sim.params,
                   vehicle_file=not sim.vehicle.normalized, sensors=sensors,
                   buffet=sim.solver.buffet is not None, flight=flight, origin_ns=origin_ns,
                   t0=sim.t0, initial_flow=(sim.active, sim.solver.flow.describe()))

    # streams of one block: (topic, sorted t_ns, make(lo, hi) -> payloads)
    def _streams(self, block: Output) -> list:
        from . import messages
        t_ns = _ns(self.origin_ns, block.time_s)
        streams = []
        first = int(t_ns[0])
        if self.flight is not None:
            f_ns = _ns(self.origin_ns, self.flight.time_s + self.t0)
            upto = int(np.searchsorted(f_ns, int(t_ns[-1]), side='right'))
            lo = self._input_done + 1
            if upto > lo:
                sl = slice(lo, upto)
                for topic, values in (('/mach', self.flight.mach[sl]),
                                      ('/angle_of_attack', self.flight.aoa_rad[sl])):
                    streams.append((topic, f_ns[sl], lambda a, b, v=values:
                                    float64_payloads(v[a:b])))
                self._input_done = upto - 1
        values = {'displacement': block.displacement, 'force': block.force,
                  'envelope': block.envelope, 'amplitude': block.amplitude}
        for name, array in values.items():
            streams.append(('/' + name, t_ns, lambda a, b, v=array: float64_payloads(v[a:b])))
        names = tuple(block.joint_names) or (interface.JOINT_NAME,)
        if self._joint_layout is None:
            self._joint_layout = joint_layout(self.frame_id, names)
        if self.vehicle_file:
            q = np.column_stack([block.extra[f'q_{m}'] for m in names])
            qd = np.column_stack([block.extra[f'qdot_{m}'] for m in names])
        else:
            q, qd = block.displacement[:, None], block.velocity[:, None]
        effort = block.effort if block.effort is not None else block.force[:, None]
        joints = np.hstack([q, qd, effort])
        streams.append(('/bending_mode', t_ns,
                        lambda a, b: self._joint_layout.payloads(t_ns[a:b], joints[a:b])))
        if self.vehicle_file:
            y = block.extra['fairing_deflection_m']
            streams.append(('/' + interface.FAIRING_DEFLECTION, t_ns,
                            lambda a, b: float64_payloads(y[a:b])))
        if 'buffet_force' in block.extra:
            buffet = block.extra['buffet_force']
            streams.append(('/' + interface.BUFFET_FORCE, t_ns,
                            lambda a, b: float64_payloads(buffet[a:b])))
        for name, samples in block.imu.items():
            if name not in self._imu_layouts or samples.time_s.size == 0:
                continue
            i_ns = _ns(self.origin_ns, samples.time_s)
            wa = np.hstack([samples.angular_velocity, samples.linear_acceleration])
            layout = self._imu_layouts[name]
            streams.append(('/' + interface.imu_topic(name), i_ns,
                            lambda a, b, t=i_ns, v=wa, lay=layout: lay.payloads(t[a:b], v[a:b])))
        # flow_state: the start state once, then each change at its own time
        flows = [(first, self._flow)] if self._pending_initial else []
        self._pending_initial = False
        flows += [(int(_ns(self.origin_ns, t)), (bool(active), sides))
                  for t, active, sides in block.flow_changes]
        if flows:
            f_times = np.array([t for t, _ in flows], dtype=np.int64)
            texts = [messages.string(messages.flow_state_text(*state)) for _, state in flows]
            streams.append(('/flow_state', f_times, lambda a, b, x=texts: x[a:b]))
        streams.append(self._diagnostics(block, t_ns, flows))
        return streams

    def _diagnostics(self, block: Output, t_ns: np.ndarray, flows: list) -> tuple:
        """``/diagnostics`` at the first sample at least 1 s after the previous one."""
        from . import messages
        picks = []
        nxt = self._next_diag_ns if self._next_diag_ns is not None else int(t_ns[0])
        while True:
            k = int(np.searchsorted(t_ns, nxt, side='left'))
            if k >= t_ns.size:
                break
            picks.append(k)
            nxt = int(t_ns[k]) + 1_000_000_000
        self._next_diag_ns = nxt
        flow_ns = [t for t, _ in flows]
        states = [s for _, s in flows]
        payloads = []
        before = self._flow
        for k in picks:
            j = int(np.searchsorted(flow_ns, int(t_ns[k]), side='right')) - 1
            flow = states[j] if j >= 0 else before
            state = {'flow_state': flow[1] if flow else '',
                     'displacement': float(block.displacement[k]),
                     'force': float(block.force[k])}
            if self.vehicle_file:
                state['fairing_deflection_m'] = float(block.extra['fairing_deflection_m'][k])
            if self.flight is not None:
                i = max(0, int(np.searchsorted(self.flight.time_s + self.t0,
                                               float(block.time_s[k]), side='right')) - 1)
                state.update(mach=float(self.flight.mach[i]),
                             angle_of_attack_rad=float(self.flight.aoa_rad[i]))
            level, text, values = diagnostics.status(
                self.params, bool(block.regime_active[k]), float(block.amplitude[k]), state)
            payloads.append(messages.diagnostic_array(int(t_ns[k]), level, diagnostics.NAME,
                                                      text, values))
        if states:
            self._flow = states[-1]
        return (interface.DIAGNOSTICS, t_ns[np.array(picks, dtype=np.intp)],
                lambda a, b, x=payloads: x[a:b])

    def write(self, block: Output) -> None:
        """Write the block's messages in time order (inputs, outputs, flow, diagnostics)."""
        if block.time_s.size == 0:
            return
        streams = self._streams(block)
        topics = np.array([s[0] for s in streams], dtype=object)
        sizes = np.array([len(s[1]) for s in streams], dtype=np.intp)
        starts = np.concatenate(([0], np.cumsum(sizes)))
        t_all = np.concatenate([np.asarray(s[1], dtype=np.int64) for s in streams])
        tag = np.repeat(np.arange(len(streams)), sizes)
        order = np.lexsort((tag, t_all))   # by time, then by stream (inputs first, ...)
        done = np.zeros(len(streams), dtype=np.intp)
        write = self.writer.write
        try:
            for p in range(0, order.size, BAG_PIECE):
                piece = order[p:p + BAG_PIECE]
                tags = tag[piece]
                counts = np.bincount(tags, minlength=len(streams))
                payloads = []
                base = np.zeros(len(streams), dtype=np.intp)
                for s, count in enumerate(counts.tolist()):
                    base[s] = len(payloads)
                    if count:
                        payloads += streams[s][2](int(done[s]), int(done[s]) + count)
                pool = np.empty(len(payloads), dtype=object)
                pool[:] = payloads
                index = base[tags] + (piece - starts[tags] - done[tags])
                for topic, data, t in zip(topics[tags].tolist(), pool[index].tolist(),
                                          t_all[piece].tolist()):
                    write(topic, data, t)
                done += counts
                self.messages += piece.size
            self.writer.flush()
        except OSError as err:
            raise self._fail(err) from None
        self.last_time = float(block.time_s[-1])

    def _fail(self, err: OSError) -> RecordingError:
        self.abort()
        kept = (f'the chunks flushed before (to about t = {self.last_time:.6g} s) stay '
                f'readable' if self.last_time is not None else 'it holds no complete block')
        return RecordingError(f'recording to {self.folder} failed: {_reason(err)}; {kept}; '
                              f'finish it with: lv_aeroelastic repair {self.folder}')

    def abort(self) -> None:
        """Stop after a failure: release the file as it is (read_bag reads it, repair ends it)."""
        if self.closed:
            return
        self.closed = True
        self.writer.abort()   # the buffered tail cannot be written either; the file ends there

    def _finish(self) -> None:
        """Write the summary and metadata.yaml."""
        self.writer.close()


# --- summary -----------------------------------------------------------------------------------
class RunSummary:
    """
    :func:`lv_aeroelastic.report.summarize` computed block by block: the same keys and numbers.

    Regime intervals run from the first active sample to the first inactive one after it
    (or the last sample); the peak response in the regime is set against the stable limit
    cycle of Eq. (30).
    """

    def __init__(self):
        self.samples = 0
        self.first_time = None
        self.last_time = None
        self.final_amplitude = None
        self.peak = None
        self.peak_in = None
        self.intervals: list[tuple[float, float]] = []
        self._open: float | None = None
        self._active = False

    def add(self, block: Output) -> None:
        """Take one block of the run."""
        t = block.time_s
        n = t.size
        if n == 0:
            return
        if self.first_time is None:
            self.first_time = float(t[0])
        self.last_time = float(t[-1])
        self.samples += n
        self.final_amplitude = float(block.amplitude[-1])
        z = np.abs(block.displacement)
        top = z.max()
        self.peak = top if self.peak is None else np.maximum(self.peak, top)
        active = block.regime_active.astype(bool)
        if active.any():
            top_in = z[active].max()
            self.peak_in = (top_in if self.peak_in is None
                            else np.maximum(self.peak_in, top_in))
        edges = np.flatnonzero(np.diff(np.concatenate(([self._active], active)).astype(int)))
        for k in edges.tolist():
            if active[k]:
                self._open = float(t[k])
            else:
                self.intervals.append((self._open, float(t[k])))
                self._open = None
        self._active = bool(active[-1])

    def result(self, params) -> dict:
        """Return the summary dict (report.summarize's keys)."""
        intervals = list(self.intervals)
        if self._open is not None:
            intervals.append((self._open, self.last_time))
        r_lc = analytic.limit_cycle_amplitude(params.frequency_hz, params.damping_ratio,
                                              params.flow_lag_s, params.critical_deflection)
        peak_in = float(self.peak_in) if self.peak_in is not None else None
        return {
            'duration_s': float(self.last_time - self.first_time) if self.samples else 0,
            'samples': int(self.samples),
            'regime_intervals_s': intervals,
            'time_in_regime_s': float(sum(b - a for a, b in intervals)),
            'peak_response_in_regime': peak_in,
            'peak_response': float(self.peak) if self.samples else None,
            'final_amplitude': self.final_amplitude,
            'limit_cycle': None if math.isnan(r_lc) else r_lc,
            'peak_over_limit_cycle': (peak_in / r_lc if peak_in is not None and
                                      not math.isnan(r_lc) else None),
        }


# --- the run -----------------------------------------------------------------------------------
def sample_count(duration: float, rate_hz: float) -> int:
    """Count the samples of ``duration`` s at ``rate_hz`` (both ends), as Simulation.blocks."""
    return int(math.floor(duration * rate_hz + 1e-9)) + 1


def estimate_bytes(sim, samples: int, duration: float, csv=None, parquet=None,
                   bag=None) -> dict:
    """
    Estimate each output's size (path: bytes) from the measured sizes per cell and message.

    Columns: the seven plus, for a vehicle file, the fairing deflection, q and q' per mode and
    two per sensor, plus buffet; bag: the Float64 outputs, the JointState, IMU messages at the
    sensors' rates, the inputs (a flight's samples) and one diagnostics message a second.
    """
    v = sim.vehicle
    n_modes, sensors = len(v.modes), list(sim.imus.values())
    buffet = sim.solver.buffet is not None
    floats = 6 + (0 if v.normalized else 1 + 2 * n_modes + 2 * len(sensors)) + buffet
    out = {}
    if csv:
        out[Path(csv)] = samples * (CSV_BYTES_PER_FLOAT * floats + 2)
    if parquet:
        out[Path(parquet)] = samples * (PARQUET_BYTES_PER_FLOAT * floats + 0.2)
    if bag:
        float_topics = 4 + (0 if v.normalized else 1) + buffet
        per_sample = float_topics * BAG_BYTES_FLOAT64 + BAG_BYTES_JOINT_STATE + \
            BAG_BYTES_PER_JOINT * 3 * n_modes
        imu = sum(m.rate for m in sensors) * duration * BAG_BYTES_IMU
        out[Path(bag)] = samples * per_sample + imu + duration * 600
    return out


def check_space(estimates: dict, samples: int, rate_hz: float) -> None:
    """Refuse outputs that cannot fit: the free space of each file system, and a sanity cap."""
    per_device: dict[int, list] = {}
    for path, size in estimates.items():
        folder = _existing_dir(path.parent)
        entry = per_device.setdefault(os.stat(folder).st_dev, [folder, 0.0, []])
        entry[1] += size
        entry[2].append(path.name)
    total = sum(estimates.values())
    for folder, need, names in per_device.values():
        free = shutil.disk_usage(folder).free
        if need > free:
            raise RecordingError(
                f'{" + ".join(names)} need{"s" if len(names) == 1 else ""} about '
                f'{human_bytes(need)} ({samples:.4g} samples '
                f'at {rate_hz:g} Hz), {folder} has {human_bytes(free)} free; nothing written')
    if total > MAX_RUN_BYTES:
        raise RecordingError(f'the outputs would take about {human_bytes(total)} '
                             f'({samples:.4g} samples at {rate_hz:g} Hz), more than the '
                             f'{human_bytes(MAX_RUN_BYTES)} one run may write; nothing written')


def simulate_to_files(sim, duration: float, rate: float, flight=None, csv=None, parquet=None,
                      bag=None, params=None, progress=None, origin_ns: int | None = None,
                      block_samples: int = BLOCK_SAMPLES, changes=None) -> dict:
    """
    Run ``sim`` once over ``duration`` s at ``rate`` Hz, streaming to the outputs given.

    Returns the summary (report.summarize's keys) plus the path of each output written
    (``csv``, ``parquet``, ``bag``). Refuses up front (:func:`check_space`) an output that
    cannot fit; a write error later raises :class:`RecordingError` after every output has
    been left readable (see the module docstring).
    """
    if not (math.isfinite(duration) and duration >= 0):
        raise ParameterError(f'duration must be finite and >= 0 s, got {duration}')
    if not (math.isfinite(rate) and rate > 0):
        raise ParameterError(f'rate must be finite and > 0 Hz, got {rate}')
    params = params if params is not None else sim.params
    samples = sample_count(duration, rate)
    if bag:
        from .bags import unique_bag_path
        bag = unique_bag_path(bag)   # the folder the writer will create
    if csv or parquet or bag:
        check_space(estimate_bytes(sim, samples, duration, csv, parquet, bag), samples, rate)
    if origin_ns is None:
        origin_ns = flight.origin_ns if flight is not None else 0
    writers = []
    try:
        if csv:
            writers.append(CsvRunWriter(csv))
        if parquet:
            writers.append(ParquetRunWriter(parquet))
        if bag:
            writers.append(BagRunWriter.for_simulation(bag, sim, params, flight, origin_ns))
    except BaseException:
        for w in writers:
            w.abort()
        raise
    summary = RunSummary()
    try:
        for block in sim.blocks(duration, rate, flight, progress, changes=changes,
                                block_samples=block_samples):
            summary.add(block)
            for w in writers:
                w.write(block)
    except RecordingError as err:
        problems = [str(err)] + _close_all(writers)
        raise RecordingError(problems[0] + ''.join(f' (also: {p})' for p in problems[1:])
                             ) from None
    except BaseException:
        _close_all(writers)   # Ctrl-C and the like: the files keep the whole blocks so far
        raise
    problems = _close_all(writers)
    if problems:
        raise RecordingError('; '.join(problems))
    result = summary.result(params)
    for w in writers:
        result[{'CSV': 'csv', 'Parquet': 'parquet', 'bag': 'bag'}[w.kind]] = str(w.path)
    return result


def _close_all(writers) -> list[str]:
    problems = []
    for w in writers:
        try:
            w.close()
        except RecordingError as err:
            problems.append(str(err))
    return problems


# --- whole-run helpers (export, tests) -------------------------------------------------------
def write_csv(output: Output, path: str | Path) -> Path:
    """Write a whole run as CSV (see :class:`CsvRunWriter`)."""
    writer = CsvRunWriter(path)
    writer.write(output)
    return writer.close()


def write_parquet(output: Output, path: str | Path) -> Path:
    """Write a whole run as Parquet (see :class:`ParquetRunWriter`)."""
    writer = ParquetRunWriter(path)
    writer.write(output)
    return writer.close()


def write_bag(folder: str | Path, output: Output, params, flight=None,
              origin_ns: int = 0) -> Path:
    """Record a whole run as a bag (see :class:`BagRunWriter`), IMU covariances unknown (0)."""
    sensors = {name: (name, imu_covariances(0.0, 0.0)) for name in output.imu}
    writer = BagRunWriter(folder, params, vehicle_file='fairing_deflection_m' in output.extra,
                          sensors=sensors, buffet='buffet_force' in output.extra,
                          flight=flight, origin_ns=origin_ns)
    writer.write(output)
    return writer.close()


# --- reading -----------------------------------------------------------------------------------
def _output_from_columns(columns: dict, source) -> Output:
    names = tuple(columns)
    if names[:len(OUTPUT_COLUMNS)] != OUTPUT_COLUMNS:
        raise RecordingError(f'{source}: expected the columns {",".join(OUTPUT_COLUMNS)} '
                             f'first, got {",".join(names[:len(OUTPUT_COLUMNS)])}')
    base = [np.asarray(columns[n], dtype=float) for n in OUTPUT_COLUMNS]
    extra = {n: np.asarray(columns[n], dtype=float) for n in names[len(OUTPUT_COLUMNS):]}
    return Output(*base, extra=extra)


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
    return _output_from_columns({n: table.column(n).to_numpy() for n in table.column_names},
                                path)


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
    return _output_from_columns({n: table.column(n).to_numpy() for n in table.column_names},
                                path)


def _decode_joints(decode, topic, payloads):
    """(names, t_ns, position, velocity, effort (n, N)) of JointState payloads."""
    first = decode(topic, payloads[0])
    names = tuple(first.name)
    n = len(names)
    parsed = joint_layout(first.header.frame_id, names).parse(payloads)
    if parsed is None:   # another layout (e.g. Fast-CDR's padding bytes): decode each
        rows = [decode(topic, p) for p in payloads]
        values = np.array([list(m.position) + list(m.velocity) + list(m.effort)
                           for m in rows], dtype=float).reshape(len(rows), 3 * n)
    else:
        values = parsed[1]
    return names, values[:, :n], values[:, n:2 * n], values[:, 2 * n:]


def _decode_imu(decode, topic, payloads):
    """(stamps ns, angular velocity (n, 3), linear acceleration (n, 3)) of Imu payloads."""
    first = decode(topic, payloads[0])
    covariances = (list(first.angular_velocity_covariance),
                   list(first.linear_acceleration_covariance),
                   list(first.orientation_covariance))
    parsed = imu_layout(first.header.frame_id, covariances).parse(payloads)
    if parsed is None:
        rows = [decode(topic, p) for p in payloads]
        values = np.array([[m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z,
                            m.linear_acceleration.x, m.linear_acceleration.y,
                            m.linear_acceleration.z] for m in rows], dtype=float)
        values = values.reshape(len(rows), 6)
    else:
        values = parsed[1]
    return values[:, :3], values[:, 3:]


def read_changes(path: str | Path) -> list[tuple[float, dict]]:
    """
    Return the parameter changes and faults a node recorded on ``faults``.

    Each message is JSON ``{"t": seconds since the run start, "changed": {name: value}, ...}``
    (the node's start-up faults come first, at t = 0); ``Simulation.run(..., changes=...)``
    applies them at their times, so the replay reproduces the run.
    """
    import json
    from .bags import Decoder, read_bag
    contents = read_bag(path)
    names = [t for t in contents.types if t.rsplit('/', 1)[-1] == interface.FAULTS]
    if not names:
        return []
    decode = Decoder(contents)
    out = []
    for topic, _, _, data in contents.messages:
        if topic == names[0]:
            record = json.loads(decode(topic, data).data)
            out.append((float(record['t']), dict(record['changed'])))
    return out


def read_bag_run(path: str | Path) -> Output:
    """
    Return a run from a bag (folder or .mcap) of the node or ``simulate --out``.

    Times are the log times from the first displacement message. ``regime_active`` follows
    the ``flow_state`` messages in file order. A vehicle bag's extra columns are
    ``fairing_deflection_m``, ``q_<mode>``, ``qdot_<mode>`` (the joints) and ``buffet_force``;
    its normalized velocity, which the bag does not carry, is ``dz/dt = sum c_i q_i'`` with
    the c_i fitted by least squares to ``z = sum c_i q_i`` (exact: z is that linear
    combination, c_i = phi_i(x_f) / y_s), NaN if the fit is not exact. IMU topics fill
    ``Output.imu`` (log times).
    """
    from .bags import Decoder, read_bag
    path = Path(path)
    contents = read_bag(path)
    decode = Decoder(contents)
    by_suffix = {}
    for topic in sorted(contents.types, key=len, reverse=True):
        by_suffix[topic.rsplit('/', 1)[-1]] = topic
    imu_topics = {t.rsplit('/', 1)[-1]: t for t in contents.types
                  if t.rsplit('/', 2)[-2:-1] == ['imu']}
    wanted = {'displacement', 'force', 'envelope', 'amplitude', 'bending_mode', 'flow_state',
              interface.FAIRING_DEFLECTION, interface.BUFFET_FORCE}
    keep = {by_suffix[s] for s in wanted if s in by_suffix} | set(imu_topics.values())
    grouped: dict[str, tuple[list, list]] = {t: ([], []) for t in keep}
    for topic, log_ns, _, data in contents.messages:
        if topic in grouped:
            grouped[topic][0].append(log_ns)
            grouped[topic][1].append(data)

    def series(short):
        topic = by_suffix.get(short)
        if topic is None or not grouped[topic][0]:
            return None, None
        times, payloads = grouped[topic]
        values = parse_float64(payloads)
        if values is None:
            values = np.array([decode(topic, p).data for p in payloads], dtype=float)
        return np.array(times, dtype=np.int64), values

    times, z = series('displacement')
    if times is None:
        raise RecordingError(f'{path}: no displacement messages')
    origin = int(times[0])

    def aligned(short):
        t, v = series(short)
        if t is None:
            return None
        if t.size == times.size and np.array_equal(t, times):
            return v
        return np.interp(times, t, v)

    nan = np.full(times.size, math.nan)
    regime = np.zeros(times.size, dtype=bool)
    flow_topic = by_suffix.get('flow_state')
    if flow_topic is not None and grouped[flow_topic][0]:
        # each sample takes the latest flow_state at or before it (the last one in file
        # order when several share a time)
        f_times = np.array(grouped[flow_topic][0], dtype=np.int64)
        active = np.array([decode(flow_topic, d).data.startswith('regime:active')
                           for d in grouped[flow_topic][1]])
        latest = np.searchsorted(f_times, times, side='right') - 1
        regime = np.where(latest >= 0, active[np.maximum(latest, 0)], False)
    extra, effort, names = {}, None, ()
    velocity = nan
    joint_topic = by_suffix.get('bending_mode')
    if joint_topic is not None and grouped[joint_topic][0]:
        j_times = np.array(grouped[joint_topic][0], dtype=np.int64)
        names, q, qd, effort = _decode_joints(decode, joint_topic, grouped[joint_topic][1])
        if not (j_times.size == times.size and np.array_equal(j_times, times)):
            q, qd, effort = (np.column_stack([np.interp(times, j_times, a[:, i])
                                              for i in range(a.shape[1])])
                             for a in (q, qd, effort))
    deflection = aligned(interface.FAIRING_DEFLECTION)
    if deflection is not None:
        extra['fairing_deflection_m'] = deflection
        if names:
            for i, name in enumerate(names):
                extra[f'q_{name}'] = q[:, i]
                extra[f'qdot_{name}'] = qd[:, i]
            coef, *_ = np.linalg.lstsq(q, z, rcond=None)
            scale = max(float(np.abs(z).max()), 1e-300)
            if np.abs(q @ coef - z).max() <= 1e-9 * scale:
                velocity = qd @ coef
    elif names:
        velocity = qd[:, 0]
    buffet = aligned(interface.BUFFET_FORCE)
    if buffet is not None:
        extra['buffet_force'] = buffet
    imu = {}
    for sensor, topic in sorted(imu_topics.items()):
        t_i, payloads = grouped[topic]
        if payloads:
            w, a = _decode_imu(decode, topic, payloads)
        else:
            w = a = np.empty((0, 3))
        imu[sensor] = ImuSamples((np.array(t_i, dtype=np.int64) - origin) * 1e-9, w, a)
    columns = [aligned(n) for n in ('force', 'envelope', 'amplitude')]
    return Output((times - origin) * 1e-9, z, velocity,
                  *[c if c is not None else nan for c in columns],
                  regime.astype(float), extra=extra, effort=effort, imu=imu,
                  joint_names=names)


def read_run(path: str | Path) -> Output:
    """Return a run from a run CSV, a Parquet file or a bag (folder or .mcap)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix == '.csv':
        return read_csv(path)
    if suffix in ('.parquet', '.pq'):
        return read_parquet(path)
    return read_bag_run(path)
