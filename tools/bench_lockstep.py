# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
The closing-the-loop sections of ``make bench`` (docs/lockstep.md), against same-run baselines.

``lockstep``: frames per wall second of aeroelastic_node in lockstep with
flight_software_example (config/vehicles/hil_example.yaml, 400 Hz frames, the bare rate loop)
against a bare rclpy ping-pong of the same two message types (tools/bare_pingpong.py: an Imu
out, a JointState back, per frame), interleaved runs, best against best; target >= 0.7 of it.

``engine``: CPU share of one core of the free-running node (1 kHz, its own subsonic flight,
flight_software_example answering each reading) on hil_example.yaml against the same vehicle
without its engine (the same commands' traffic, empty); target <= 1.15x. Also the CPU per
tick (from the node's tick counter in /diagnostics), which a loaded machine does not skew:
there the node falls short of 1000 ticks a second and its CPU share says little.
"""

from __future__ import annotations

import os
from pathlib import Path
import re
import subprocess
import sys
import tempfile
import time

import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / 'tools'))
import hil  # noqa: E402, I100


def _node_fps(frames: int, env: dict) -> float:
    """Frames per wall second of one lockstep run (the node's own real-time factor)."""
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / 'bench_lockstep'
        args = hil.node_args(hil.VEHICLE, hil.FLIGHT, frames / hil.FRAME_HZ, bag)
        text, _ = hil.run_lockstep(bag, args, hil.fsw_args(hil.GAIN, None), env)
    match = re.search(r'lockstep: (\d+) frames, real-time factor ([0-9.e+-]+)', text)
    return float(match.group(2)) * hil.FRAME_HZ if match else float('nan')


def _bare_fps(frames: int, env: dict, raw: bool = False) -> float:
    """Frames per wall second of the bare ping-pong (tools/bare_pingpong.py; raw: CDR bytes)."""
    script = str(ROOT / 'tools' / 'bare_pingpong.py')
    flag = ['--raw'] if raw else []
    fsw = subprocess.Popen([sys.executable, script, 'fsw', *flag], env=env,
                           start_new_session=True, stdout=subprocess.DEVNULL)
    try:
        out = subprocess.run([sys.executable, script, 'sim', str(frames), *flag], env=env,
                             capture_output=True, text=True, timeout=600).stdout
    finally:
        fsw.terminate()
        fsw.wait(timeout=20)
    done = re.search(r'frames (\d+) seconds ([0-9.]+)', out)
    return int(done.group(1)) / float(done.group(2)) if done else float('nan')


def lockstep_fps(frames: int, repeats: int = 3) -> dict:
    """
    Frames per second: the lockstep node with the example, and the bare ping-pong.

    Interleaved ``repeats`` times (node, bare, bare raw, node, ...) and compared best against
    best: on 2 shared cores one run of either can lose half its speed to a neighbour, and a
    ping-pong's speed also depends on how deeply idle cores sleep between messages. ``ratio``
    is against the bare rclpy ping-pong (message objects: the baseline of ``target``);
    ``ratio_to_raw`` against the same ping-pong exchanging CDR bytes, as the node and the
    example flight software do: the transport alone.
    """
    env = hil.ros_env()
    node, bare, raw = [], [], []
    for _ in range(repeats):
        node.append(_node_fps(frames, env))
        bare.append(_bare_fps(frames, env))
        raw.append(_bare_fps(frames, env, raw=True))
    node_fps, bare_fps, raw_fps = max(node), max(bare), max(raw)
    return {'frames': frames, 'repeats': repeats,
            'node_frames_per_s': round(node_fps, 1),
            'bare_pingpong_frames_per_s': round(bare_fps, 1),
            'ratio': round(node_fps / bare_fps, 3), 'target': '>= 0.7',
            'raw_bare_pingpong_frames_per_s': round(raw_fps, 1),
            'ratio_to_raw': round(node_fps / raw_fps, 3),
            'node_runs': [round(x, 1) for x in node], 'bare_runs': [round(x, 1) for x in bare],
            'raw_bare_runs': [round(x, 1) for x in raw],
            'real_time_factor_at_400_hz_frames': round(node_fps / hil.FRAME_HZ, 2)}


def _diagnostics_ticks(listener, after: float, timeout: float = 10.0):
    """Wait for a /diagnostics message received after ``after``: (its time, the node's ticks)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        for at, array in reversed(listener.got('/diagnostics')):
            if at <= after:
                break
            for status in array.status:
                values = {kv.key: kv.value for kv in status.values}
                if 'ticks' in values:
                    return at, int(values['ticks'])
        time.sleep(0.01)
    return None, None


def _cpu_share(vehicle: Path, seconds: float, env: dict, listener) -> tuple[float, float]:
    """
    Return the node's CPU share of one core and its CPU microseconds per tick.

    Per tick: between two /diagnostics messages (1 Hz, with the node's tick counter), so a
    loaded machine, on which the node falls short of 1000 ticks a second, still compares the
    cost of the same work (each tick has the same readings and, with the engine, commands).
    """
    from bench import cpu_seconds  # tools/bench.py: the same CPU reading as its sections
    node = subprocess.Popen([sys.executable, '-m', 'lv_aeroelastic.ros.node', '--ros-args',
                             '-p', f'vehicle:={vehicle}', '-p', f'flight:={hil.FLIGHT}'],
                            env=env, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.STDOUT)
    engine = 'main' if 'engines' in vehicle.read_text() else "''"
    fsw = subprocess.Popen([sys.executable, '-m', 'lv_aeroelastic.ros.flight_software_example',
                            '--ros-args', *hil.fsw_args(hil.GAIN, None, engine=engine)],
                           env=env, start_new_session=True, stdout=subprocess.DEVNULL,
                           stderr=subprocess.STDOUT)
    try:
        time.sleep(4.0)  # discovery, the first pages of everything
        at0, ticks0 = _diagnostics_ticks(listener, time.monotonic())
        t0, c0 = time.monotonic(), cpu_seconds(node.pid)
        time.sleep(seconds)
        at1, ticks1 = _diagnostics_ticks(listener, time.monotonic())
        t1, c1 = time.monotonic(), cpu_seconds(node.pid)
        share = (c1 - c0) / (t1 - t0)
        per_tick = ((c1 - c0) / (ticks1 - ticks0) * 1e6 if ticks0 is not None
                    and ticks1 is not None and ticks1 > ticks0 else float('nan'))
        return share, per_tick
    finally:
        for proc in (fsw, node):
            proc.terminate()
            proc.wait(timeout=20)


def engine_cpu(seconds: float, repeats: int = 5) -> dict:
    """Measure the free-running node's CPU with the engine and without (median ratios)."""
    from diagnostic_msgs.msg import DiagnosticArray
    env = hil.ros_env()
    os.environ['ROS_DOMAIN_ID'] = env['ROS_DOMAIN_ID']  # the listener joins the nodes' domain
    os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = env['ROS_AUTOMATIC_DISCOVERY_RANGE']
    sys.path.insert(0, str(ROOT / 'test'))
    from ros_helpers import Listener
    listener = Listener('bench_engine_cpu')
    listener.listen(DiagnosticArray, '/diagnostics')
    data = yaml.safe_load(hil.VEHICLE.read_text())
    data.pop('engines')
    try:
        with tempfile.TemporaryDirectory() as tmp:
            bare = Path(tmp) / 'no_engine.yaml'
            bare.write_text(yaml.safe_dump(data))
            with_engine, without = [], []
            for _ in range(repeats):  # interleaved: the same load on both
                with_engine.append(_cpu_share(hil.VEHICLE, seconds, env, listener))
                without.append(_cpu_share(bare, seconds, env, listener))
    finally:
        listener.close()

    def ratios(k):
        return [round(a[k] / b[k], 3) for a, b in zip(with_engine, without)]

    def median_ratio(k):
        return sorted(ratios(k))[len(with_engine) // 2]
    return {'cpu_share_with_engine': [round(x, 3) for x, _ in with_engine],
            'cpu_share_without_engine': [round(x, 3) for x, _ in without],
            'ratio_median': median_ratio(0),
            'cpu_us_per_tick_with_engine': [round(x, 1) for _, x in with_engine],
            'cpu_us_per_tick_without_engine': [round(x, 1) for _, x in without],
            'per_tick_ratio_median': median_ratio(1), 'per_tick_ratios': ratios(1),
            'target': '<= 1.15',
            'seconds_each': seconds, 'load_average': round(os.getloadavg()[0], 2)}


if __name__ == '__main__':
    import json
    os.environ.setdefault('ROS_DOMAIN_ID', '150')
    print(json.dumps({'lockstep': lockstep_fps(2000), 'engine': engine_cpu(6.0, 1)}, indent=2))
