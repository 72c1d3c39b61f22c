# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Products of a run, offline: CSV, Parquet and bag, written block by block, and read back.

A *run* is the sampled output of :class:`~lv_aeroelastic.core.simulation.Simulation` (the CSV
columns: the seven of ``OUTPUT_COLUMNS``, then ``Output.extra``) plus the regime intervals;
it can come from an offline simulation, from its CSV or Parquet file, or from a bag that the
node or ``simulate --out`` recorded.

This module only re-exports the public names of the modules that do the work, one per format:

* :mod:`.run_stream`: :func:`simulate_to_files` (one simulation streamed to every writer and
  to :class:`~lv_aeroelastic.core.report.RunSummary`) and :func:`read_run` (any format);
* :mod:`.run_csv`, :mod:`.run_parquet`, :mod:`.run_bag` (+ :mod:`.run_bag_read`): each
  format's writer, whole-run ``write_*`` and reader;
* :mod:`.run_common`: the writer base, write-error reasons, file size limits;
* :mod:`.run_sizes`: the sizes checked against the free space before anything is written;
* :mod:`.cdr_layouts`: fixed-layout CDR payloads built and parsed by numpy.

Before anything is written the expected sizes are checked against the free space; a write
that fails later (disk full, file size limit) ends with one
:class:`~lv_aeroelastic.errors.RecordingError` line and leaves readable files: the CSV cut
back to its last whole block, the bag readable to its last flushed chunk (``repair``
finishes it), the Parquet file closed with a valid footer before it would not fit.
"""

from ..lazy import exports

#: where each public name lives; imported on first use (PEP 562), so that ``simulate --csv``
#: does not import (and compile) the bag and Parquet modules
_HOME = {
    'cdr_layouts': ('FixedLayout', 'float64_array', 'float64_payloads', 'imu_covariances',
                    'imu_layout', 'joint_layout', 'parse_float64'),
    'run_bag': ('BAG_PIECE', 'BagRunWriter', 'RUN_CHUNK_SIZE', 'write_bag'),
    'run_bag_read': ('read_bag_run', 'read_changes', 'read_inputs'),
    'run_common': ('human_bytes', 'RunWriter'),
    'run_csv': ('CSV_BATCH', 'CsvRunWriter', 'float_text', 'read_csv', 'write_csv'),
    'run_parquet': ('PARQUET_COMPRESSION', 'ParquetRunWriter', 'read_parquet',
                    'write_parquet'),
    'run_sizes': ('BAG_BYTES_FLOAT64', 'BAG_BYTES_IMU', 'BAG_BYTES_JOINT_STATE',
                  'BAG_BYTES_PER_JOINT', 'check_space', 'CSV_BYTES_PER_FLOAT',
                  'estimate_bytes', 'MAX_RUN_BYTES', 'PARQUET_BYTES_PER_FLOAT',
                  'sample_count'),
    'run_stream': ('read_run', 'simulate_to_files'),
}
_WHERE = {name: module for module, names in _HOME.items() for name in names}
_WHERE.update(BLOCK_SAMPLES='..core.simulation', OUTPUT_COLUMNS='..core.simulation',
              RunSummary='..core.report')

__all__, __getattr__, __dir__ = exports(__name__, _WHERE, __package__)
