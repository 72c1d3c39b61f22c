# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The example flight software, silent from one frame on: a test's stand-in for a hung computer.

It answers every lockstep frame before ``LV_SILENT_FROM_NS`` (nanoseconds of simulation time)
as flight_software_example does, and none from there on, so the node's run stops at that
frame whatever the machine's load; the test then kills it and starts a real one. With
``LV_SPEAK_AGAIN_FILE`` it answers again once that file exists (a computer back from a hang).
"""

import os
import sys

from lv_aeroelastic.errors import ParameterError
from lv_aeroelastic.ros.flight_software_example import FlightSoftwareExample, NODE_NAME
from lv_aeroelastic.ros.main import run

SILENT_FROM_NS = int(os.environ['LV_SILENT_FROM_NS'])
SPEAK_AGAIN_FILE = os.environ.get('LV_SPEAK_AGAIN_FILE')


class FallsSilent(FlightSoftwareExample):
    """Answers frames stamped before SILENT_FROM_NS only (or again once SPEAK_AGAIN_FILE is)."""

    def _publish(self, t_ns: int) -> None:
        if t_ns < SILENT_FROM_NS or (SPEAK_AGAIN_FILE and os.path.exists(SPEAK_AGAIN_FILE)):
            super()._publish(t_ns)


if __name__ == '__main__':
    sys.exit(run(NODE_NAME, FallsSilent, (ParameterError,)))
