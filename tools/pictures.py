# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
``make pictures``: redraw the documentation's pictures with the commands the documents name.

``docs/vehicle_run.png`` is what a user gets from

    lv_aeroelastic simulate --vehicle config/vehicles/two_mode_example.yaml --flight default \
        --out BAG
    lv_aeroelastic plot BAG --vehicle config/vehicles/two_mode_example.yaml --out PNG

run here as those two commands (the offline run is deterministic: same seed, same picture),
so the picture cannot drift from what the code draws.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import subprocess
import sys
import tempfile

ROOT = Path(__file__).resolve().parent.parent
VEHICLE = Path('config') / 'vehicles' / 'two_mode_example.yaml'


def commands(bag: Path, png: Path) -> list[list[str]]:
    """Return the documented commands that draw ``docs/vehicle_run.png`` (to ``png``)."""
    return [['simulate', '--vehicle', str(VEHICLE), '--flight', 'default', '--out', str(bag)],
            ['plot', str(bag), '--vehicle', str(VEHICLE), '--out', str(png)]]


def vehicle_run(png: Path) -> Path:
    """Draw the two-mode vehicle run to ``png`` with :func:`commands`; return ``png``."""
    with tempfile.TemporaryDirectory(prefix='lv_aeroelastic_pictures_') as tmp:
        for args in commands(Path(tmp) / 'two_mode_example_1g_pass', png):
            print('[pictures] lv_aeroelastic ' + ' '.join(args), flush=True)
            subprocess.run([sys.executable, '-m', 'lv_aeroelastic', *args], cwd=ROOT,
                           check=True, stdout=subprocess.DEVNULL)
    return png


def main(argv: list[str] | None = None) -> int:
    """Redraw every documentation picture (into ``--docs``, default ``docs/``)."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--docs', default=str(ROOT / 'docs'), help='folder of the pictures')
    args = parser.parse_args(argv)
    docs = Path(args.docs).resolve()
    docs.mkdir(parents=True, exist_ok=True)
    print(f'[pictures] {vehicle_run(docs / "vehicle_run.png")}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
