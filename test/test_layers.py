# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The layers: the core imports without rclpy, mcap or matplotlib.

So do the CLI's offline commands that need nothing else.
"""

import subprocess
import sys

from ros_helpers import CONFIG

BLOCKER = """
import sys
class Blocked:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ('rclpy', 'mcap', 'mcap_ros2', 'matplotlib'):
            raise ImportError(f'{name} is blocked: the core must not need it')
        return None
sys.meta_path.insert(0, Blocked())
"""


def run(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, '-c', BLOCKER + code], capture_output=True,
                          text=True, timeout=120)


def test_core_imports_and_runs_with_ros_mcap_and_matplotlib_blocked():
    proc = run("""
import importlib, pkgutil
import lv_aeroelastic.core as core
for m in pkgutil.iter_modules(core.__path__):
    importlib.import_module('lv_aeroelastic.core.' + m.name)
from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.simulation import Simulation
from lv_aeroelastic.core.case import run_case
out = Simulation(make_parameters()).run(2.0, 100.0)
print(run_case(make_parameters(), {}, 0.5)['status'], out.time_s.size)
""")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ['ok', '201']


def test_simulate_csv_parquet_and_analyze_run_with_them_blocked(tmp_path):
    proc = run(f"""
from lv_aeroelastic.cli import main
assert main(['simulate', '--duration', '2', '--csv', {str(tmp_path / 'x.csv')!r},
             '--parquet', {str(tmp_path / 'x.parquet')!r}]) == 0
assert main(['analyze', '--times', '1,2']) == 0
assert main(['simulate', '--vehicle', {str(CONFIG / 'vehicles' / 'two_mode_example.yaml')!r},
             '--duration', '1', '--csv', {str(tmp_path / 'v.csv')!r}]) == 0
""")
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / 'x.csv').stat().st_size > 1000 and (tmp_path / 'v.csv').exists()
