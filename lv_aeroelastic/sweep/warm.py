# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Compile every kernel into numba's disk cache once, at install (``make venv``).

One case of each example sweep goes through the kernels it uses (the paper kernel, the
vehicle kernel with buffet, with an engine), and the engines' scalar kernels are loaded, so
the first real run loads machine code instead of compiling it. Each kind that compiles says so
(core.kernel_cache.compile_notice).
"""

import sys

from ..resources import config_dir

SPECS = ('paper_20000.yaml', 'vehicle_buffet_1000.yaml', 'vehicle_engine_1000.yaml')


def main() -> int:
    """Warm the cache; return 0 (a kernel that cannot compile is the first run's to report)."""
    from .engine import warm_kernels
    from .spec import SweepSpec
    from ..core import engine_kernel
    from ..core.kernel_cache import compile_notice
    for name in SPECS:
        warm_kernels(SweepSpec.from_file(config_dir() / 'sweeps' / name), 'auto')
    with compile_notice('engine', 'warm'):
        engine_kernel.warm_up()
    print("numba's cache holds every kernel", file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
