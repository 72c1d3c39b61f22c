# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
``displacement`` per second of a real node with and without a flood on one of its inputs.

The rig of test/test_node_input_floods.py (the HIL example vehicle at 1 kHz, a listener in
this process, test/flood_publisher.py in a process of its own), one line of JSON per flood:
the rate in its silent parts (``control``) and in its flooded ones (``flooded``), the longest
gap between /diagnostics meanwhile, what was sent per second and the node's input counters
after it.
Run: ``/work/bin/wt python tools/flood_rates.py command_nan@2000 command@20000 ...`` (KIND@HZ,
0 Hz: as fast as the publisher can).
"""

import json
from pathlib import Path
import sys

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / 'test'))
sys.path.insert(0, str(ROOT))
import conftest  # noqa: E402, F401, I100 (a DDS domain of its own, PYTHONPATH for the node)
import ros_helpers  # noqa: E402
import test_node_input_floods as floods  # noqa: E402

COUNTERS = ('ticks', 'commands', 'dropped_commands', 'coalesced_commands', 'dropped_inputs',
            'coalesced_inputs', 'rigid_inputs')


def main() -> int:
    """Flood each KIND@HZ of argv in turn on one node; print what each did."""
    ros_helpers.fresh_namespace()
    rig = floods.Rig()
    try:
        for arg in sys.argv[1:]:
            kind, rate = arg.split('@')
            result = rig.flood(kind, float(rate))
            result['values'] = {k: v for k, v in result['values'].items() if k in COUNTERS}
            print(json.dumps(result), flush=True)
    finally:
        rig.close()
    return 0


if __name__ == '__main__':
    sys.exit(main())
