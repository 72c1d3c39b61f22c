# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
``make demo``: the default vehicle flies the embedded 1 g transonic pass, for real.

1. ``colcon build`` the package (as a ROS user does) into ``out/colcon``;
2. find ``aeroelastic_node`` and ``flight_replay`` through the ament index, as ``ros2 run``;
3. run them as two processes talking over DDS (own domain, loopback only), the node
   recording everything to a bag and serving its Foxglove live view while it runs;
4. plot the bag and print the loads analyst's answer: the peak response in the regime
   against the limit cycle it would reach given unlimited time (Eq. 30), and the larger
   response after the exit.

Each run has a folder of its own, ``out/demo/<date-time>/`` (``bag/``, ``demo.png``,
``summary.json``), and ``out/demo/latest`` points to the newest: a second run replaces
nothing of the first (bags are never overwritten). ``--hold`` (``make demo HOLD=1``) waits
for Enter before the flight, so a Foxglove client can connect first, and keeps the node and
its live view up after the flight until Ctrl-C.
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


def build_environment() -> dict:
    """
    Return the environment of ``colcon build``: the Makefile's, minus what only runs need.

    The venv is the ament prefix of the ROS wheels for the nodes, but holds no colcon
    ``local_setup`` files (colcon warns about every such prefix), and an ament_python build
    needs no prefix; PYTHONDONTWRITEBYTECODE (set on many machines) would
    make setuptools skip byte-compiling the install, with a warning per step.
    """
    env = os.environ.copy()
    env.pop('AMENT_PREFIX_PATH', None)
    env.pop('PYTHONDONTWRITEBYTECODE', None)
    return env


def colcon_build(out: Path) -> Path:
    """Build the package into ``out/colcon``; return its install folder."""
    colcon = os.path.join(os.path.dirname(sys.executable), 'colcon')
    print('[demo] colcon build ...', flush=True)
    subprocess.run([colcon, '--log-base', str(out / 'colcon' / 'log'), 'build',
                    '--paths', str(ROOT), '--build-base', str(out / 'colcon' / 'build'),
                    '--install-base', str(out / 'colcon' / 'install'),
                    '--event-handlers', 'console_direct-'], check=True,
                   stdout=subprocess.DEVNULL, env=build_environment())
    return out / 'colcon' / 'install'


def run_folder(out: Path) -> Path:
    """
    Create this run's folder ``out/demo/<date-time>`` and point ``out/demo/latest`` to it.

    A name already taken (two runs in one second) gets a suffix: nothing is overwritten.
    """
    from lv_aeroelastic.storage.bags import unique_bag_path
    base = out / 'demo'
    base.mkdir(parents=True, exist_ok=True)
    folder = unique_bag_path(base / time.strftime('%Y-%m-%d_%H-%M-%S'))
    folder.mkdir()
    latest = base / 'latest'
    staged = base / f'.latest_{os.getpid()}'
    staged.unlink(missing_ok=True)
    staged.symlink_to(folder.name)
    os.replace(staged, latest)   # atomic: latest is never missing
    return folder


def hold(prompt: str) -> None:
    """Wait for Enter (a terminal) or Ctrl-C; return at once without a terminal."""
    if not sys.stdin.isatty():
        return
    try:
        input(prompt)
    except EOFError:
        pass


def wait_for_interrupt(node: subprocess.Popen) -> None:
    """
    Return on Ctrl-C (or SIGTERM), or when the node ends by itself.

    SIGINT is taken even where the shell started this process with it ignored (a background
    job); the node has a session of its own, so it is stopped by the caller, not the terminal.
    """
    def interrupt(signum, frame):
        raise KeyboardInterrupt
    previous = {sig: signal.signal(sig, interrupt) for sig in (signal.SIGINT, signal.SIGTERM)}
    try:
        while node.poll() is None:
            time.sleep(0.2)
    except KeyboardInterrupt:
        print(flush=True)
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def main() -> int:
    """Build, run the two nodes, plot, summarize."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument('--out', default='out')
    parser.add_argument('--params', default=str(ROOT / 'config' / 'default_vehicle.yaml'))
    parser.add_argument('--flight', default='', help='flight file (default: embedded pass)')
    parser.add_argument('--vehicle', default='', help='vehicle file (default: the params mode)')
    parser.add_argument('--foxglove-port', type=int, default=8765,
                        help='Foxglove live view port of the node (0: off)')
    parser.add_argument('--hold', action='store_true',
                        help='wait for Enter before the flight and keep the node and its live '
                             'view up after it until Ctrl-C')
    args = parser.parse_args()
    out = Path(args.out).resolve()
    out.mkdir(parents=True, exist_ok=True)
    (out / 'COLCON_IGNORE').touch()

    env = sourced_environment(colcon_build(out))
    own_domain(env)
    node_exe, replay_exe = executable(env, 'aeroelastic_node'), executable(env, 'flight_replay')

    folder = run_folder(out)
    bag = folder / 'bag'
    print(f'[demo] {node_exe} (recording to {bag})', flush=True)
    vehicle_args = ['-p', f'vehicle:={Path(args.vehicle).resolve()}'] if args.vehicle else []
    # the node follows the replay's /clock: the flight, the buffet samples and the node's
    # start share one time base, so a run is the offline run of the same seed, whatever
    # the discovery took
    node = subprocess.Popen([node_exe, '--ros-args', '--params-file', args.params, '-p',
                             f'record_path:={bag}', '-p', 'use_sim_time:=true',
                             '-p', f'foxglove_port:={args.foxglove_port}',
                             *vehicle_args], env=env, start_new_session=True)
    url = f'ws://127.0.0.1:{args.foxglove_port}'
    try:
        time.sleep(1.0)
        if args.foxglove_port:
            print(f'[demo] live view: {url} (Foxglove: Open connection > Foxglove WebSocket; '
                  'layout config/foxglove_layout.json), served while the node runs: '
                  + ('until Ctrl-C after the flight' if args.hold else
                     'about 10 s, until the flight ends (make demo HOLD=1 keeps it up)'),
                  flush=True)
        if args.hold:
            hold('[demo] connect now; press Enter to start the flight ')
        print(f'[demo] {replay_exe}: the embedded 1 g transonic pass, real time', flush=True)
        replay_args = ['-p', 'publish_clock:=true', '-p', 'tail_s:=1.0']
        replay_args += ['-p', f'flight:={args.flight}'] if args.flight else []
        subprocess.run([replay_exe, '--ros-args', *replay_args], env=env, check=True,
                       timeout=600)
        time.sleep(0.5)  # the flight's last second of ring-down is the replay's tail_s
        if args.hold:
            print(f'[demo] the flight is over; the node and its live view ({url}) stay up '
                  'until Ctrl-C', flush=True)
            wait_for_interrupt(node)
    finally:
        if node.poll() is None:
            os.killpg(node.pid, signal.SIGINT)
        node.wait(timeout=30)
    if node.returncode != 0:
        print(f'[demo] aeroelastic_node exited with {node.returncode}', file=sys.stderr)
        return 1
    return report(args, folder, bag)


def report(args, folder: Path, bag: Path) -> int:
    """Plot the bag, write and print the summary, the headline and what to do next."""
    from lv_aeroelastic.core import analytic
    from lv_aeroelastic.core.params import make_parameters
    from lv_aeroelastic.core.vehicle import dominant_parameters
    from lv_aeroelastic.plotting import plot_run
    from lv_aeroelastic.core.report import after_exit, analysis, describe, summarize
    from lv_aeroelastic.storage.config import load_params_file, load_vehicle
    from lv_aeroelastic.storage.runfiles import read_inputs, read_run
    params = make_parameters(load_params_file(args.params))
    vehicle = load_vehicle(args.vehicle) if args.vehicle else None
    mode = dominant_parameters(params, vehicle)
    run = read_run(bag)
    name = Path(args.vehicle).stem if args.vehicle else 'default vehicle'
    png = plot_run(run, str(folder / 'demo.png'), title=f'{folder.name}: {name}, 1 g pass',
                   vehicle=vehicle, params=mode, inputs=read_inputs(bag))
    summary = summarize(run, mode)
    summary.update(after_exit(run, mode))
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
    numbers = dict(summary)
    summary.update(describe(summary))
    (folder / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
    print(json.dumps(numbers, indent=2))
    for line in headline(summary, buffet, vehicle is not None):
        print(line)
    latest = Path(args.out) / 'demo' / 'latest'
    print(f"""
[demo] this run: {folder}
         bag/           the recording (lv_aeroelastic info / plot / export {latest}/bag)
         demo.png       the picture
         summary.json   the numbers above, with their "units" and "meaning"
       {latest} -> {folder.name}, the newest run; earlier runs stay beside it
[demo] next:
         open {latest}/demo.png
         make demo VEHICLE=config/vehicles/two_mode_example.yaml   a two-mode vehicle, two IMUs
         make demo HOLD=1   watch it live in Foxglove (connect, then Enter; Ctrl-C to end)
         make hil           the flight software closes the loop, without and with a notch""")
    return 0


def headline(summary: dict, buffet, newtons: bool) -> list[str]:
    """Return the loads analyst's answer in words: the regime's peak, then the one after it."""
    lines = []
    ratio = summary['peak_over_limit_cycle']
    if ratio is not None:
        peak = summary['peak_response_in_regime']
        lines.append(f'\n[demo] peak response in the regime {peak:.3f}'
                     f" = {100 * ratio:.0f} % of the limit cycle {summary['limit_cycle']:.2f} "
                     f"(Eq. 30): {summary['time_in_regime_s']:.2f} s in the transonic regime is "
                     "too short to converge to it (the paper's point).")
    after, inside = summary['peak_response_after_exit'], summary['peak_response_in_regime']
    if after is not None and inside is not None and after > inside:
        free = summary['free_amplitude_at_exit']
        lines.append(
            f'[demo] the largest response, {after:.3f}, comes after the exit (t = '
            f"{summary['peak_after_exit_time_s']:.2f} s, "
            f"{summary['peak_after_exit_time_s'] - summary['regime_exit_time_s']:.2f} s after "
            "it): in the regime the flow force +-F0 holds the swing's centre off zero; once it "
            'ramps out the mode rings down freely about 0 with its amplitude at exit'
            + (f" (hypot(z, z'/w) = {free:.3f})" if free is not None else '')
            + (', buffet forcing it on' if buffet is not None else '')
            + ' (docs/model.md section 3, Ref. 3: the amplitude after exit can exceed the '
            "regime's peak).")
    if buffet is not None:
        unit = 'N' if newtons else 'F0'
        lines.append(f'[demo] buffet: seed {buffet.seed}, {buffet.rate_hz:g} samples/s, RMS '
                     f'{buffet.rms:.3g} {unit} at scale 1, scaled '
                     f'by {list(buffet.rms_scale)} at Mach {list(buffet.mach)}')
    return lines


if __name__ == '__main__':
    sys.exit(main())
