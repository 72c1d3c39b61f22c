# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
``lv_aeroelastic sweep``: run a dispersion sweep, or rerun one of its cases as a bag.

    lv_aeroelastic sweep SPEC.yaml --out DIR [--workers N | --scheduler ADDRESS] [--cases N]
                         [--seed S] [--solver auto|scalar|batch] [--resume | --overwrite]
                         [--stall-timeout S] [--connect-timeout S]
    lv_aeroelastic sweep rerun DIR CASE --out BAG_DIR [--csv OUT.csv] [--no-plot]

The main command line adds the subcommand with :func:`add_parser`; heavy libraries (pyarrow,
dask, matplotlib) are imported only when a command runs.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
import sys

from ..errors import ParameterError

PROG = 'lv_aeroelastic'
USAGE = 'SPEC.yaml | rerun DIR CASE'


def add_parser(subparsers):
    """Add the ``sweep`` subcommand to an argparse ``subparsers``; return its parser."""
    p = subparsers.add_parser(
        'sweep', help='dispersion sweep (Parquet results), or rerun one case as a bag',
        description=__doc__.split('\n\n')[0])
    p.add_argument('target', nargs='+', metavar=USAGE,
                   help='a sweep spec (YAML), or: rerun DIR CASE')
    p.add_argument('--out', required=True,
                   help='sweep: results folder; rerun: bag folder to write')
    where = p.add_mutually_exclusive_group()
    where.add_argument('--workers', type=int, help='local worker processes (default: all cores)')
    where.add_argument('--scheduler', metavar='ADDRESS',
                       help='Dask scheduler address, e.g. tcp://10.0.0.5:8786')
    p.add_argument('--cases', type=int, help="number of cases (overrides the spec's)")
    p.add_argument('--seed', type=int, help="sweep seed (overrides the spec's)")
    p.add_argument('--solver', choices=('auto', 'scalar', 'batch'), default='auto',
                   help='auto: the batch kernel where it applies (default)')
    p.add_argument('--resume', action='store_true',
                   help='finish the sweep in --out (same spec): run only its missing cases')
    p.add_argument('--overwrite', action='store_true',
                   help='replace the sweep in --out (removes only the files a sweep writes)')
    p.add_argument('--stall-timeout', type=float, metavar='S',
                   help='Dask: stop when no chunk finished for S seconds (default 600)')
    p.add_argument('--connect-timeout', type=float, metavar='S',
                   help='Dask: give up when the scheduler does not answer in S seconds '
                        '(default 20)')
    p.add_argument('--csv', help='rerun: also write the case as a run CSV')
    p.add_argument('--no-progress', action='store_true', help='no progress bar')
    p.add_argument('--no-plot', action='store_true',
                   help='no sweep.png (the table and summary only: scripted sweeps); rerun: '
                        'no BAG_DIR.png')
    p.set_defaults(func=cmd_sweep)
    return p


def cmd_sweep(args) -> int:
    """Dispatch ``sweep SPEC`` and ``sweep rerun DIR CASE``."""
    if args.target[0] == 'rerun' and len(args.target) != 1:
        if len(args.target) != 3:
            raise ParameterError(f'usage: sweep rerun DIR CASE --out BAG_DIR, got '
                                 f'{" ".join(args.target)}')
        for option in ('workers', 'scheduler', 'cases', 'seed', 'stall_timeout',
                       'connect_timeout'):
            if getattr(args, option) is not None:
                raise ParameterError(f'--{option.replace("_", "-")} does not apply to sweep '
                                     'rerun')
        if args.resume or args.overwrite:
            raise ParameterError('--resume and --overwrite do not apply to sweep rerun')
        return cmd_rerun(args.target[1], args.target[2], args.out, args.csv,
                         plot=not args.no_plot)
    if len(args.target) != 1:
        raise ParameterError(f'usage: sweep {USAGE}, got {" ".join(args.target)}')
    if args.csv:
        raise ParameterError('--csv applies to sweep rerun only')
    return cmd_run(args)


def cmd_run(args) -> int:
    """Run the sweep of a spec file into ``--out``; print the summary's counts as JSON."""
    import signal
    from .cluster import CONNECT_TIMEOUT_S, STALL_TIMEOUT_S
    from .engine import run_sweep
    from .spec import SweepSpec
    stall = _dask_seconds(args, 'stall-timeout', STALL_TIMEOUT_S)
    connect = _dask_seconds(args, 'connect-timeout', CONNECT_TIMEOUT_S)
    spec = SweepSpec.from_file(args.target[0], cases=args.cases, seed=args.seed)
    for line in spec.warnings:
        print(f'{PROG}: warning: {line}', file=sys.stderr)
    summary = run_sweep(spec, args.out, workers=args.workers, scheduler=args.scheduler,
                        solver=args.solver, progress=not args.no_progress,
                        plot=not args.no_plot,
                        resume=args.resume, overwrite=args.overwrite, stall_timeout_s=stall,
                        connect_timeout_s=connect)
    from .results import headline
    keys = ('cases', 'done', 'ok', 'failed', 'interrupted', 'stopped_by', 'complete', 'resumed',
            'engine', 'workers', 'solver', 'elapsed_s', 'cases_per_s')
    # the counts, then the answer the sweep exists for and where its files are
    print(json.dumps({'out': str(args.out), **{k: summary.get(k) for k in keys},
                      **headline(summary, args.out, not args.no_plot and summary.get('done'))},
                     indent=2, default=lambda x: None))
    if summary.get('stopped_by') == 'SIGTERM':
        return 128 + signal.SIGTERM
    return 130 if summary.get('interrupted') else 0


def _dask_seconds(args, option: str, default: float) -> float:
    """Return the seconds of a Dask-only ``--option`` (``default`` if not given), checked."""
    value = getattr(args, option.replace('-', '_'))
    seconds = default if value is None else value
    if not (math.isfinite(seconds) and seconds > 0.0):
        raise ParameterError(f'--{option} must be a positive number of seconds, got {seconds}')
    if value is not None and not args.scheduler:
        raise ParameterError(f'--{option} applies to a Dask sweep (--scheduler) only')
    return seconds


def _row(folder: Path, case: int) -> dict | None:
    """Return the row of ``case`` (finished or interrupted folder), or None when it has none."""
    import pyarrow.compute as pc
    from .store import read_table
    try:
        table = read_table(folder)
    except (OSError, ValueError):
        return None  # no cases.parquet and no parts: nothing ran yet
    rows = table.filter(pc.equal(table.column('case'), case)).to_pylist()
    return rows[0] if rows else None


def _matches(answers: dict, row: dict) -> bool:
    """Answers equal to the row: exactly for a scalar row, to 1e-9 for a batch row."""
    from ..core.case import ANSWERS
    tolerance = 1e-9 if row.get('solver') == 'batch' else 0.0
    loads = tuple(k for k in row if k.endswith(('_bending_moment_nm', '_shear_n')))
    for name in ANSWERS + tuple(k for k in row if k.endswith('_rate_rad_s')) + loads:
        # the loads' peaks are the rerun's own samples' (their times k / rate_hz to round-off)
        tol = max(tolerance, 1e-12) if name in loads else tolerance
        a, b = answers.get(name), row.get(name)
        if (a is None) != (b is None):
            return False
        if a is not None and not (a == b or abs(a - b) <= tol * max(1.0, abs(b))):
            return False
    return answers.get('status') == row.get('status')


def _beside(folder: str, suffix: str) -> Path:
    """``BAG_DIR`` + ``suffix``: a file beside a folder (its name's dots kept)."""
    path = Path(folder)
    return path.with_name(path.name + suffix)


def cmd_rerun(folder: str, case_text: str, out: str, csv: str | None, plot: bool = True) -> int:
    """
    Rebuild case CASE from DIR/spec.yaml, run it through the scalar path, write bag and CSV.

    The outputs are sampled at the case's ``rate_hz``; the answers (printed as JSON) come from
    the event solution as in the sweep, so they equal the case's Parquet row. With ``plot``
    the case's picture goes beside the bag (``BAG_DIR.png``), titled with its dispersed values.
    """
    from .spec import SweepSpec
    from ..core.case import simulate_case
    from ..storage.outputs import check_outputs
    from ..storage.runfiles import write_bag, write_csv
    folder_path = Path(folder)
    spec_path = folder_path / 'spec.yaml'
    if not spec_path.is_file():
        raise ParameterError(f'{folder}: no spec.yaml (not a sweep folder)')
    try:
        case = int(case_text)
    except ValueError:
        raise ParameterError(f'CASE must be a case number, got {case_text!r}') from None
    spec = SweepSpec.from_file(spec_path)
    check_outputs({'--csv': csv}, [folder_path, folder_path / 'parts'], bag=out)
    if not 0 <= case < spec.cases:
        raise ParameterError(f"CASE = {case} is outside the sweep's cases [0, {spec.cases - 1}]")
    built = spec.case(case)
    if built.error is not None:
        raise ParameterError(f'case {case} was refused: {built.error}')
    params = built.params
    run = simulate_case(params, built.flight, built.after_exit_s, rate_hz=params.rate_hz,
                        vehicle=built.vehicle)
    result = {'case': case, 'sweep_seed': spec.seed, 'buffet_seed': built.buffet_seed,
              **built.values, **run.answers}
    result['bag'] = str(write_bag(out, run.output, params, run.flight))
    if csv:
        result['csv'] = str(write_csv(run.output, csv))
    if plot:
        from .plot import plot_rerun
        from ..core.vehicle import dominant_parameters
        result['plot'] = plot_rerun(_beside(result['bag'], '.png'), run, folder_path,
                                    case, built.values, vehicle=built.vehicle,
                                    params=dominant_parameters(params, built.vehicle))
    row = _row(folder_path, case)
    result['matches_row'] = None if row is None else _matches(run.answers, row)
    from ..storage.outputs import is_stdout
    print(json.dumps(result, indent=2, default=lambda x: None if isinstance(x, float) and
                     math.isnan(x) else str(x)), file=sys.stderr if is_stdout(csv) else sys.stdout)
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run ``sweep`` as its own command (until the main command line adds it)."""
    import argparse
    from ..errors import LvAeroelasticError
    parser = argparse.ArgumentParser(prog=PROG)
    add_parser(parser.add_subparsers(dest='command', required=True))
    args = parser.parse_args(['sweep'] + list(sys.argv[1:] if argv is None else argv))
    try:
        status = args.func(args)
        sys.stdout.flush()   # a closed pipe shows here, not at interpreter exit
        return status
    except BrokenPipeError as err:
        from ..cli import _quiet_broken_pipe, _stdout_gone
        if _stdout_gone():
            return _quiet_broken_pipe()
        print(f'{PROG} sweep: error: {err.strerror or err}', file=sys.stderr)
        return 2
    except (LvAeroelasticError, OSError) as err:
        message = str(err) if not isinstance(err, OSError) or not err.strerror else \
            f'{err.filename}: {err.strerror}'
        print(f'{PROG} sweep: error: {message}', file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        return 130


if __name__ == '__main__':
    sys.exit(main())
