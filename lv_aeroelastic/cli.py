# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
``lv_aeroelastic``: the offline command line.

Commands: simulate, analyze, plot, info, export, repair, rerun, sweep, bode.

It runs the same core as the node, faster than real time, and reads the same parameter files
(ROS params-file shape) and bags. Bad input ends with one line naming what is wrong and exit
status 2, never a traceback.

Each command imports what it uses when it runs (numpy, the solver, mcap, matplotlib), not
at start-up: a short ``analyze`` or ``simulate --csv`` is a whole process whose time is
mostly imports, and ``--help`` needs none of them.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
import sys

from .errors import LvAeroelasticError, ParameterError, RecordingError

PROG = 'lv_aeroelastic'
# a run beyond these is a typo, not a plan (1e12 samples is 8 TB of one column)
MAX_SAMPLES = 1e12
MAX_DURATION_S = 1e9


def parameters_from(args):
    """Parameters from --params FILE then --set KEY=VALUE (later wins)."""
    from .core.params import make_parameters, parse_assignments
    from .storage.config import load_params_file
    values = load_params_file(args.params) if args.params else {}
    values.update(parse_assignments(getattr(args, 'set', None) or []))
    return make_parameters(values)


def _progress(total: float):
    if not sys.stderr.isatty() or total < 30.0:
        return None, None
    from tqdm import tqdm
    bar = tqdm(total=round(total, 3), unit='sim s', file=sys.stderr)

    def update(done):
        bar.update(round(done, 3) - bar.n)
    return update, bar


def vehicle_from(args):
    """Return the vehicle of --vehicle FILE, or None."""
    path = getattr(args, 'vehicle', None)
    if not path:
        return None
    from .storage.config import load_vehicle
    return load_vehicle(path)


def cmd_simulate(args) -> int:
    from .core.params import make_parameters
    params = parameters_from(args)
    if args.model:
        params = make_parameters({'model': args.model}, base=params)
    return simulate(args, params)


def simulate(args, params, vehicle=None, carried=None) -> int:
    """
    Run ``simulate`` with these parameters (``rerun``: a recording's).

    ``args``: simulate's options (flight, vehicle, duration, rate, outputs). ``vehicle``:
    (vehicle, its file's bytes, its path) instead of the vehicle file; ``carried``: an
    offline recording's (flight, changes), run as they are instead of ``--flight``.
    """
    from .core.params import make_parameters
    from .storage.config import load_vehicle_file
    from .core.simulation import Simulation
    from .core.vehicle import dominant_parameters
    from .storage.outputs import check_outputs
    from .storage.runfiles import simulate_to_files
    # a params file written for the node brings its flight and duration_s (the flags win);
    # the node's '' (topics) and none both run in the regime throughout, as without a flight
    # --flight none as flight: none in the file (an empty --flight is refused: a typo'd $F)
    name = args.flight if args.flight is not None else params.flight
    name = None if name in ('', 'none') else name
    flight = changes = None
    if carried is not None:
        flight, changes = carried
        name = flight.source if flight is not None else None
    elif name:
        from .storage.flights import is_bag, read_flight
        flight = read_flight(None if name == 'default' else name, args.mach_topic,
                             args.aoa_topic)
        if name != 'default' and is_bag(name):
            from .storage.runfiles import read_changes
            changes = read_changes(name)  # a node's recorded faults: replayed at their times
    held = args.duration if args.duration is not None else (params.duration_s or None)
    duration = held if held is not None else flight.duration if flight is not None else 30.0
    if held is None and flight is not None and not flight.duration > 0:
        if flight.always_active:
            raise ParameterError(f'flight {flight.source} holds no input after t = 0 s '
                                 '(recorded in the regime throughout, flight:=none): give '
                                 '--duration')
        raise ParameterError(f'flight {flight.source} holds {flight.time_s.size} sample(s), all '
                             f'at t = {flight.duration:g} s: give --duration to hold them, or '
                             'a flight with later samples')
    if not (duration > 0 and math.isfinite(duration)):
        raise ParameterError(f'--duration must be positive, got {duration}')
    rate = args.rate if args.rate is not None else params.rate_hz
    make_parameters({'rate_hz': rate}, base=params)
    if duration * rate > MAX_SAMPLES or duration > MAX_DURATION_S:
        raise ParameterError(f'a run of {duration:g} s at {rate:g} Hz is {duration * rate:.3g} '
                             f'samples; at most {MAX_SAMPLES:.0e} samples and '
                             f'{MAX_DURATION_S:.0e} s (bag time stamps are int64 ns)')
    if vehicle is None:
        path = args.vehicle or params.vehicle or None
        vehicle = (*load_vehicle_file(path), path) if path else (None, None, None)
    vehicle, vehicle_data, vehicle_path = vehicle
    check_outputs({'--csv': args.csv, '--parquet': args.parquet},
                  [args.params, args.vehicle, params.vehicle,
                   None if name == 'default' else name], bag=args.out)
    # a flight:=none recording replays in the regime throughout, as it ran
    always = flight is None or flight.always_active
    sim = Simulation(params, always_active=always, vehicle=vehicle)
    if flight is not None and flight.commands:
        from .core.engines import check_command_engines, degree_like_commands
        check_command_engines(flight.commands, sim.engine_names, flight.source)  # first: one line
        for line in degree_like_commands(flight.commands, sim.vehicle.engines, flight.source):
            print(f'{PROG}: warning: {line}', file=sys.stderr)
    recorded = None
    if args.out:
        from .storage import provenance
        recorded = provenance.offline(params, vehicle_data, vehicle_path, flight, name,
                                      changes, duration, rate)
    update, bar = _progress(duration)
    try:
        result = simulate_to_files(sim, duration, rate, flight, csv=args.csv,
                                   parquet=args.parquet, bag=args.out,
                                   params=dominant_parameters(params, sim.vehicle),
                                   progress=update, changes=changes, carried=recorded)
    finally:
        if bar is not None:
            bar.close()
    if params.model == 'linearized' and sim.solver.buffet is not None:
        from .core.report import compare_models
        result['comparison'] = compare_models(params, vehicle, flight, duration, rate)
    # with the CSV on standard output the summary goes beside it, to stderr
    print(json.dumps(result, indent=2), file=_report_stream(args.csv))
    return 0


def _report_stream(*outputs):
    """Return where a command's report goes: stderr when an output is standard output."""
    from .storage.outputs import is_stdout
    return sys.stderr if any(map(is_stdout, outputs)) else sys.stdout


def cmd_analyze(args) -> int:
    params = parameters_from(args)
    times = []
    if args.times:
        try:
            times = [float(x) for x in args.times.split(',') if x.strip()]
        except ValueError:
            raise ParameterError(f'--times expects numbers separated by commas, '
                                 f'got {args.times!r}') from None
        if any(not math.isfinite(t) or t < 0 for t in times):
            raise ParameterError(f'--times must be finite and >= 0, got {args.times!r}')
    from .core.vehicle import dominant_parameters
    from .core.report import analysis
    vehicle = vehicle_from(args) or (vehicle_from(argparse.Namespace(vehicle=params.vehicle))
                                     if params.vehicle else None)
    result = analysis(dominant_parameters(params, vehicle), times)
    if vehicle is not None and len(vehicle.modes) > 1:
        result['analytic_mode'] = vehicle.modes[vehicle.dominant_mode].name
        result['analytic_note'] = 'single-mode approximation (dominant mode, docs/model.md sec. 7)'
    print(json.dumps(result, indent=2))
    return 0


def cmd_plot(args) -> int:
    from .plotting import plot_run
    from .storage.outputs import check_outputs
    from .storage.runfiles import read_run
    output = read_run(args.run)
    if output.time_s.size == 0:
        raise RecordingError(f'{args.run} holds no samples: nothing to plot')
    target = args.out if args.out is not None else str(Path(args.run).with_suffix('.png'))
    check_outputs({'--out': target}, [args.run, args.vehicle, args.params])
    from matplotlib.backend_bases import FigureCanvasBase
    formats = FigureCanvasBase.get_supported_filetypes()
    if Path(target).suffix.lower().lstrip('.') not in formats:
        raise ParameterError(f'--out {target}: the picture needs a file type matplotlib '
                             f'writes ({", ".join("." + f for f in sorted(formats))})')
    vehicle = vehicle_from(args)
    params = None
    if args.params or vehicle is not None:   # a vehicle run without --params had the defaults
        from .core.vehicle import dominant_parameters
        params = dominant_parameters(parameters_from(args), vehicle)
    inputs = None
    from .storage.flights import is_bag
    if is_bag(args.run):
        from .storage.runfiles import read_inputs
        inputs = read_inputs(args.run)
    plot_run(output, target, title=Path(args.run).name, vehicle=vehicle, params=params,
             inputs=inputs)
    print(target)
    return 0


def cmd_info(args) -> int:
    import numpy as np

    from .storage.bags import bag_files, read_bag, read_metadata
    from .storage.provenance import describe
    from .storage.runfiles import read_run
    contents = read_bag(args.bag)
    counts = {}
    for topic, *_ in contents.messages:
        counts[topic] = counts.get(topic, 0) + 1
    times = [m[1] for m in contents.messages]
    info = {
        'file': str(contents.file),
        'complete': contents.complete,
        'topics': {t: {'type': contents.types.get(t, ''), 'count': counts.get(t, 0)}
                   for t in sorted(contents.types)},
        'messages': len(times),
        'start_ns': min(times) if times else None,
        'duration_s': (max(times) - min(times)) * 1e-9 if times else 0.0,
        'metadata_yaml': read_metadata(bag_files(args.bag)[0]) is not None,
        'carries': describe(args.bag),   # what made it: vehicle, parameters, flight
    }
    if any(t.rsplit('/', 1)[-1] == 'displacement' for t in contents.types):
        run = read_run(args.bag)
        active = run.regime_active.astype(bool)
        info['time_in_regime_s'] = float(sum(b - a for a, b in run.regime_intervals()))
        info['peak_response'] = float(np.abs(run.displacement).max())
        info['peak_response_in_regime'] = (float(np.abs(run.displacement[active]).max())
                                           if active.any() else None)
    print(json.dumps(info, indent=2))
    return 0


def cmd_export(args) -> int:
    from .storage.outputs import check_outputs
    from .storage.runfiles import read_run, write_csv
    output = read_run(args.bag)
    check_outputs({'--csv': args.csv}, [args.bag])
    write_csv(output, args.csv)
    print(args.csv, file=_report_stream(args.csv))
    return 0


def cmd_repair(args) -> int:
    from .storage.bags import repair
    done = repair(args.bag)
    print(json.dumps({'bag': str(done.folder), 'file': str(done.file),
                      'messages': done.extent.messages, 'complete': done.extent.complete,
                      'kept': done.extent.describe(), 'rewritten': done.rewritten,
                      'metadata_yaml_written': done.metadata}))
    return 0


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser of all subcommands."""
    parser = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest='command', required=True)

    def with_params(p):
        p.add_argument('--params', help='ROS 2 params file (YAML)')
        p.add_argument('--set', action='append', metavar='KEY=VALUE',
                       help='override one parameter (repeatable)')
        return p

    p = with_params(sub.add_parser('simulate', help='run the coupled response offline'))
    p.add_argument('--flight', help="CSV, MCAP or bag flight; 'default' for the embedded pass"
                                    "; 'none' (or without): coupling active throughout")
    p.add_argument('--duration', type=float, help="seconds (default: the flight's last "
                   'input, a Mach/AoA sample or a gimbal command; without a flight 30)')
    p.add_argument('--rate', type=float, help='output rate in Hz (default: rate_hz)')
    p.add_argument('--csv', help="write the run as CSV ('-': standard output, the summary "
                                 'then goes to stderr)')
    p.add_argument('--out', help='write the run as a bag folder')
    p.add_argument('--parquet', help='write the run as Parquet (pandas, polars)')
    p.add_argument('--vehicle', help='vehicle file: several modes, sensors (docs/model.md sec. 7)')
    p.add_argument('--model', choices=('nonlinear', 'linearized'),
                   help='linearized: Eqs. 39-40 in the regime (with buffet: compared with '
                        'the nonlinear run of the same seed)')
    from .storage.inputs import ANGLE_OF_ATTACK, MACH  # the inputs table: no heavy import
    p.add_argument('--mach-topic', default=MACH.bag_topic)
    p.add_argument('--aoa-topic', default=ANGLE_OF_ATTACK.bag_topic)
    p.set_defaults(func=cmd_simulate)

    p = with_params(sub.add_parser('analyze', help='multiple-scales results (JSON)'))
    p.add_argument('--vehicle', help='vehicle file: the dominant mode is analysed')
    p.add_argument('--times', help='times for the envelope, e.g. 0,1,2.5')
    p.set_defaults(func=cmd_analyze)

    p = sub.add_parser('plot', help='plot a run (bag, .mcap, CSV or Parquet)')
    p.add_argument('run')
    p.add_argument('--vehicle', help='the vehicle file of the run: thresholds, forces in N, '
                   "a bag's IMU bending contributions")
    p.add_argument('--params', help="the run's parameters file: the limit cycle (Eq. 30) "
                   "and the regime's Mach edges (with --vehicle, default: the defaults)")
    p.add_argument('--out', help='PNG to write (default: beside the run)')
    p.set_defaults(func=cmd_plot)

    p = sub.add_parser('info', help='what a bag holds')
    p.add_argument('bag')
    p.set_defaults(func=cmd_info)

    p = sub.add_parser('export', help='a bag as a run CSV')
    p.add_argument('bag')
    p.add_argument('--csv', required=True, help="CSV to write ('-': standard output)")
    p.set_defaults(func=cmd_export)

    p = sub.add_parser('repair', help='finish a bag that was never closed (crash, SIGKILL)')
    p.add_argument('bag')
    p.set_defaults(func=cmd_repair)

    from .rerun import add_parser as add_rerun_parser  # argparse only: no heavy import
    add_rerun_parser(sub)
    from .sweep.cli import add_parser as add_sweep_parser
    add_sweep_parser(sub)
    from .bode import add_parser as add_bode_parser
    add_bode_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``lv_aeroelastic`` console script."""
    args = build_parser().parse_args(argv)
    try:
        _refuse_empty_inputs(args)
        status = args.func(args)
        sys.stdout.flush()   # a closed pipe shows here, not at interpreter exit
        return status
    except BrokenPipeError as err:
        if _stdout_gone():
            return _quiet_broken_pipe()
        print(f'{PROG}: error: {error_line(err)}', file=sys.stderr)
        return 2
    except (LvAeroelasticError, OSError) as err:
        print(f'{PROG}: error: {error_line(err)}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


def _refuse_empty_inputs(args) -> None:
    """
    Refuse an input file named by an empty string (``--flight "$F"`` with F unset).

    Left falsy, it would be taken as not given: a run without its flight (in the regime
    throughout), its vehicle or its parameters, ending with exit 0 as if nothing were wrong.
    """
    options = {'params': '--params', 'vehicle': '--vehicle', 'flight': '--flight',
               'run': 'RUN', 'bag': 'BAG'}
    for name, shown in options.items():
        value = getattr(args, name, None)
        if isinstance(value, str) and value.strip() == '':
            raise ParameterError(f'{shown} {value!r} names no file: give a path'
                                 + (', or leave the option out' if shown[0] == '-' else ''))


def error_line(err: BaseException) -> str:
    """Return the one line of a refusal: the message, or for an OS error file and reason."""
    if isinstance(err, OSError) and err.strerror:
        return f'{err.filename}: {err.strerror}' if err.filename else err.strerror
    return ' '.join(str(err).split()) or type(err).__name__


def _stdout_gone() -> bool:
    """Whether stdout is a pipe whose reader has closed it (not some other broken pipe)."""
    import select
    try:
        poller = select.poll()
        poller.register(sys.stdout.fileno(), select.POLLOUT)
        return any(events & select.POLLERR for _, events in poller.poll(0))
    except (OSError, ValueError, AttributeError):
        return True   # no descriptor to ask: the broken pipe was stdout's


def _quiet_broken_pipe() -> int:
    """
    End quietly when the reader of stdout has gone (``analyze ... | head``), as Unix tools do.

    Later writes (the interpreter's own flush at exit) go to /dev/null; the status is the
    shell's for a process ended by SIGPIPE (128 + 13).
    """
    import os
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass   # no file descriptor behind stdout (tests): nothing will flush to the pipe
    return 141


if __name__ == '__main__':
    sys.exit(main())
