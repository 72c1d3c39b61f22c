# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
``make demo``: the default vehicle flies the embedded 1 g transonic pass, for real.

1. ``colcon build`` the package (as a ROS user does) into ``out/colcon``;
2. find ``aeroelastic_node`` and ``flight_replay`` through the ament index, as ``ros2 run``;
3. run them as two processes talking over DDS (own domain, loopback only), the node
   recording everything to a bag under ``out/``;
4. plot the bag and print the loads analyst's answer: the peak response in the regime
   against the limit cycle it would reach given unlimited time (Eq. 30).
"""

import argparse
import json
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / 'test'))
from ros_domain import allocate_domain  # noqa: E402, I100 (test/ros_domain.py, as bench.py)


def sourced_environment(install: Path) -> dict:
    """Return the environment after ``source install/setup.bash``."""
    text = subprocess.run(['bash', '-c', f'source "{install}/setup.bash" && env -0'],
                          capture_output=True, check=True).stdout.decode()
    return dict(line.split('=', 1) for line in text.split('\0') if '=' in line)


def executable(env: dict, name: str) -> str:
    """Resolve ``lib/<package>/<name>`` under the package prefix from the ament index."""
    code = ('from ament_index_python.packages import get_package_prefix;'
            'print(get_package_prefix("lv_aeroelastic"))')
    prefix = subprocess.run([sys.executable, '-c', code], env=env, capture_output=True,
                            text=True, check=True, cwd='/').stdout.strip()
    return os.path.join(prefix, 'lib', 'lv_aeroelastic', name)


def own_domain(env: dict) -> dict:
    """Give ``env`` a DDS domain no other run on the host holds (unless set), loopback only."""
    if 'ROS_DOMAIN_ID' not in env:   # held by its lock file as long as this process lives
        env['ROS_DOMAIN_ID'] = str(allocate_domain())
    env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
    return env


def main() -> int:
    """Build, run the two nodes, plot, summarize."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--out', default='out')
    parser.add_argument('--params', default=str(ROOT / 'config' / 'default_vehicle.yaml'))
    parser.add_argument('--flight', default='', help='flight file (default: embedded pass)')
    parser.add_argument('--vehicle', default='', help='vehicle file (default: the params mode)')
    parser.add_argument('--foxglove-port', type=int, default=8765,
                        help='Foxglove live view port of the node (0: off)')
    args = parser.parse_args()
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    (out / 'COLCON_IGNORE').touch()

    colcon = os.path.join(os.path.dirname(sys.executable), 'colcon')
    print('[demo] colcon build ...', flush=True)
    subprocess.run([colcon, '--log-base', str(out / 'colcon' / 'log'), 'build',
                    '--paths', str(ROOT), '--build-base', str(out / 'colcon' / 'build'),
                    '--install-base', str(out / 'colcon' / 'install'),
                    '--event-handlers', 'console_direct-'], check=True,
                   stdout=subprocess.DEVNULL)
    env = sourced_environment(out / 'colcon' / 'install')
    own_domain(env)
    node_exe, replay_exe = executable(env, 'aeroelastic_node'), executable(env, 'flight_replay')

    from lv_aeroelastic.storage.bags import unique_bag_path
    bag = unique_bag_path(out / 'demo_bag')
    print(f'[demo] {node_exe} (recording to {bag})', flush=True)
    vehicle_args = ['-p', f'vehicle:={Path(args.vehicle).resolve()}'] if args.vehicle else []
    # the node follows the replay's /clock: the flight, the buffet samples and the node's
    # start share one time base, so a run is the offline run of the same seed, whatever
    # the discovery took
    node = subprocess.Popen([node_exe, '--ros-args', '--params-file', args.params, '-p',
                             f'record_path:={bag}', '-p', 'use_sim_time:=true',
                             '-p', f'foxglove_port:={args.foxglove_port}',
                             *vehicle_args], env=env, start_new_session=True)
    try:
        time.sleep(1.0)
        if args.foxglove_port:
            print(f'[demo] live view: ws://127.0.0.1:{args.foxglove_port} (Foxglove: Open '
                  'connection > Foxglove WebSocket; layout config/foxglove_layout.json)',
                  flush=True)
        print(f'[demo] {replay_exe}: the embedded 1 g transonic pass, real time', flush=True)
        replay_args = ['-p', 'publish_clock:=true', '-p', 'tail_s:=1.0']
        replay_args += ['-p', f'flight:={args.flight}'] if args.flight else []
        subprocess.run([replay_exe, '--ros-args', *replay_args], env=env, check=True,
                       timeout=600)
        time.sleep(0.5)  # the flight's last second of ring-down is the replay's tail_s
    finally:
        os.killpg(node.pid, signal.SIGINT)
        node.wait(timeout=30)
    if node.returncode != 0:
        print(f'[demo] aeroelastic_node exited with {node.returncode}', file=sys.stderr)
        return 1

    from lv_aeroelastic.core import analytic
    from lv_aeroelastic.core.params import make_parameters
    from lv_aeroelastic.core.vehicle import dominant_parameters
    from lv_aeroelastic.plotting import plot_run
    from lv_aeroelastic.report import analysis, summarize
    from lv_aeroelastic.storage.config import load_params_file, load_vehicle
    from lv_aeroelastic.storage.runfiles import read_run
    params = make_parameters(load_params_file(args.params))
    vehicle = load_vehicle(args.vehicle) if args.vehicle else None
    mode = dominant_parameters(params, vehicle)
    run = read_run(bag)
    name = Path(args.vehicle).stem if args.vehicle else 'default vehicle'
    png = plot_run(run, str(out / 'demo.png'), title=f'{bag.name}: {name}, 1 g pass',
                   vehicle=vehicle)
    summary = summarize(run, mode)
    theory = analysis(mode, [summary['time_in_regime_s']])
    buffet = (vehicle.buffet if vehicle is not None else None)
    if vehicle is None and params.buffet_psd:
        from lv_aeroelastic.core.buffet import BuffetSpec
        buffet = BuffetSpec.from_parameters(params)
    summary.update(
        vehicle=args.vehicle or None,
        buffet=None if buffet is None else {
            'seed': buffet.seed, 'rate_hz': buffet.rate_hz, 'rms': buffet.rms,
            'unit': 'N' if vehicle is not None else 'F0',
            'psd_frequency_hz': list(buffet.psd_frequency_hz), 'psd': list(buffet.psd),
            'mach': list(buffet.mach), 'rms_scale': list(buffet.rms_scale)},
        bag=str(bag), plot=png,
        eq48_time_in_regime_s=analytic.time_in_regime(mode.mach_max - mode.mach_min),
        eq25_envelope_at_exit_from_z_ic=theory['envelope'][0],
        effective_damping_at_entry=theory['effective_damping_initial'],
        unstable_limit_cycle=theory['unstable_limit_cycle'])
    (out / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
    print(json.dumps(summary, indent=2))
    ratio = summary['peak_over_limit_cycle']
    print(f"\n[demo] peak response in the regime {summary['peak_response_in_regime']:.3f} = "
          f"{100 * ratio:.0f} % of the limit cycle {summary['limit_cycle']:.2f} (Eq. 30): "
          f"{summary['time_in_regime_s']:.2f} s in the transonic regime is too short to "
          "converge to it (the paper's point)." if ratio is not None else '')
    if buffet is not None:
        unit = 'N' if vehicle is not None else 'F0'
        print(f'[demo] buffet: seed {buffet.seed}, {buffet.rate_hz:g} samples/s, RMS '
              f'{buffet.rms:.3g} {unit} at scale 1, scaled '
              f'by {list(buffet.rms_scale)} at Mach {list(buffet.mach)}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
