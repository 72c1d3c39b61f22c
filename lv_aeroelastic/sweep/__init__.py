# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Dispersion sweeps: thousands to millions of transonic passes (docs/model.md section 9).

* :mod:`.spec`: the YAML spec, its distributions and per-case seeds (:class:`.spec.SweepSpec`).
* :mod:`.engine`: chunks, the local engine (processes), signals, the scalar / batch switch.
* :mod:`.cluster`: the Dask engine (address check, bounded connection, stall timeout).
* :mod:`.bulk`: paper-mode chunks built as arrays for the batch kernel.
* :mod:`.store`: the folder: a Parquet part per finished chunk, merge, resume, overwrite.
* :mod:`.results`: the rows' schema, ``spec.yaml``, ``summary.json``.
* :mod:`.plot`: ``sweep.png``.
* :mod:`.cli`: ``lv_aeroelastic sweep`` and ``lv_aeroelastic sweep rerun``.
* ``batch`` (optional): the compiled batch kernel, used when it is importable.

The package imports nothing heavy on import; each module loads pyarrow, dask or matplotlib
only when used.
"""

__all__ = ['bulk', 'cli', 'cluster', 'engine', 'plot', 'results', 'spec', 'store']
