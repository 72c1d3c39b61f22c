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


def warm_engine() -> None:
    """Compile the engines' scalar kernels: every node of an engine vehicle loads them."""
    from ..core import engine_kernel
    from ..core.kernel_cache import compile_notice
    with compile_notice('engine', 'warm'):
        engine_kernel.warm_up()


def warm_sweeps() -> None:
    """Compile the sweeps' batch kernels, through one case of each example sweep."""
    from .engine import warm_kernels
    from .spec import SweepSpec
    for name in SPECS:
        warm_kernels(SweepSpec.from_file(config_dir() / 'sweeps' / name), 'auto')


def main(argv=None) -> int:
    """
    Warm the cache (``engine``, ``sweeps`` or, by default, both); return 0.

    A kernel that cannot compile is the first run's to report. The engines' kernels come
    first: a node with an engine vehicle starts with them (a cold one compiles for 9 s in
    every such process until the cache holds them).
    """
    which = (argv if argv is not None else sys.argv[1:]) or ['engine', 'sweeps']
    unknown = sorted(set(which) - {'engine', 'sweeps'})
    if unknown:
        print(f'warm: unknown {", ".join(unknown)} (engine, sweeps)', file=sys.stderr)
        return 2
    if 'engine' in which:
        warm_engine()
    if 'sweeps' in which:
        warm_sweeps()
    print("numba's cache holds " + ('every kernel' if len(set(which)) == 2 else
                                    f'the {which[0]} kernels'), file=sys.stderr)
    return 0


if __name__ == '__main__':
    sys.exit(main())
