# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Dispersion sweeps: thousands to millions of transonic passes (MODEL.md section 9, issue 10).

* :mod:`.spec`: the YAML spec, its distributions and per-case seeds (:class:`.spec.SweepSpec`).
* :mod:`.engine`: the local (processes) and Dask engines, the scalar / batch solver switch.
* :mod:`.results`: ``cases.parquet``, ``spec.yaml``, ``summary.json``.
* :mod:`.plot`: ``sweep.png``.
* :mod:`.cli`: ``lv_aeroelastic sweep`` and ``lv_aeroelastic sweep rerun``.
* ``batch`` (optional): the compiled batch kernel, used when it is importable.

The package imports nothing heavy on import; each module loads pyarrow, dask or matplotlib
only when used.
"""

__all__ = ['cli', 'engine', 'plot', 'results', 'spec']
