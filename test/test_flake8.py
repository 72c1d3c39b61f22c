# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""ament_flake8, as every ROS 2 Python package runs it."""

from ament_flake8.main import main_with_errors
import pytest


@pytest.mark.flake8
@pytest.mark.linter
def test_flake8():
    # build products (make demo's out/, colcon's build/ and install/) are copies, not source
    rc, errors = main_with_errors(argv=['--exclude', 'out', 'build', 'install', 'log',
                                        '.venv'])
    assert rc == 0, 'Found %d code style errors / warnings:\n' % len(errors) + '\n'.join(errors)
