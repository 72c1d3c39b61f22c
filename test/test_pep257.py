# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""ament_pep257, as every ROS 2 Python package runs it."""

from ament_pep257.main import main
import pytest


@pytest.mark.linter
@pytest.mark.pep257
def test_pep257():
    # build products (make demo's out/, colcon's build/ and install/) are copies, not source
    rc = main(argv=['.', 'test', '--exclude', 'out', 'build', 'install', 'log', '.venv'])
    assert rc == 0, 'Found code style errors / warnings'
