# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""Sizes of a run's outputs, estimated before anything is written, against the free space."""

from __future__ import annotations

import math
import os
from pathlib import Path
import shutil

from .run_common import _existing_dir, human_bytes
from ..errors import RecordingError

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
        if path.exists() and not path.is_file():
            continue   # a pipe or device (/dev/stdout, a FIFO) takes no space of a disk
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
