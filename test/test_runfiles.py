# Copyright 2026 The lv_aeroelastic Authors
# SPDX-License-Identifier: Apache-2.0
"""
Streamed run files: CSV, Parquet and bag written block by block.

Round trips against the in-memory :meth:`Simulation.run`, readers of other libraries (pandas,
polars, rosbags), the incremental summary against ``report.summarize``, flat memory, a full
disk and absurd sizes.
"""

import copy
import json
import math
import os
from pathlib import Path
import subprocess
import sys
import textwrap

from lv_aeroelastic.core.params import make_parameters
from lv_aeroelastic.core.report import summarize
from lv_aeroelastic.core.simulation import Output, OUTPUT_COLUMNS, Simulation
from lv_aeroelastic.core.vehicle import vehicle_from_mapping
from lv_aeroelastic.errors import RecordingError
from lv_aeroelastic.storage import messages, run_sizes, runfiles, topics
from lv_aeroelastic.storage.bags import Decoder, read_bag, repair
from lv_aeroelastic.storage.flights import read_flight
import numpy as np
import pytest
from reference_modal import TWO_MODE

ROOT = Path(__file__).resolve().parent.parent

# TWO_MODE with noisy IMUs, so the covariances and the seeded noise are exercised
NOISY = copy.deepcopy(TWO_MODE)
NOISY['sensors'][0].update(gyro_noise_density=2e-4, accel_noise_density=3e-3, seed=7)
NOISY['sensors'][1].update(gyro_noise_density=1e-4, gyro_bias_random_walk=1e-5,
                           accel_noise_density=1e-3, plane='yaw', seed=8)

BUFFET = {'buffet_seed': 3, 'buffet_rate_hz': 200.0,
          'buffet_psd_frequency_hz': [1.0, 4.0, 10.0, 50.0],
          'buffet_psd': [4.0e-4, 8.0e-4, 8.0e-4, 3.2e-5]}


def paper_sim(**values):
    return Simulation(make_parameters(values))


def vehicle_sim():
    return Simulation(make_parameters({}), vehicle=vehicle_from_mapping(NOISY))


CASES = {'vehicle': vehicle_sim, 'paper': paper_sim,
         'buffet': lambda: paper_sim(**BUFFET)}


def column(output: Output, name: str) -> np.ndarray:
    return getattr(output, name) if name in OUTPUT_COLUMNS else output.extra[name]


@pytest.fixture(scope='module', params=sorted(CASES))
def written(request, tmp_path_factory):
    """One run streamed to all three formats in uneven blocks, and the same run in memory."""
    folder = tmp_path_factory.mktemp(request.param)
    make = CASES[request.param]
    reference = make().run(10.0, 1000.0)
    summary = runfiles.simulate_to_files(
        make(), 10.0, 1000.0, csv=folder / 'run.csv', parquet=folder / 'run.parquet',
        bag=folder / 'bag', block_samples=3001)
    return request.param, folder, reference, summary


def test_csv_and_parquet_equal_the_in_memory_run_exactly(written):
    """
    Streamed in blocks of 3001 samples, both files hold Simulation.run's float64 values.

    Exact equality, stricter than 1e-12: CSV floats are written in shortest round-trip form
    (pyarrow) and Parquet stores the float64 bits.
    """
    case, folder, reference, summary = written
    for name in ('run.csv', 'run.parquet'):
        run = runfiles.read_run(folder / name)
        assert run.column_names == reference.column_names, name
        for col in reference.column_names:
            assert np.array_equal(column(run, col), column(reference, col)), (name, col)
    assert summary['csv'] == str(folder / 'run.csv')
    assert summary['parquet'] == str(folder / 'run.parquet')
    if case == 'vehicle':
        assert reference.column_names[7:] == (
            'fairing_deflection_m', 'q_bending_1', 'qdot_bending_1', 'q_bending_2',
            'qdot_bending_2', 'imu_fwd_rate_rad_s', 'imu_fwd_accel_m_s2',
            'imu_aft_rate_rad_s', 'imu_aft_accel_m_s2')
    elif case == 'buffet':
        assert reference.column_names[7:] == ('buffet_force',)
    text = (folder / 'run.csv').read_text().splitlines()
    assert text[0] == ','.join(reference.column_names)
    assert text[1].split(',')[6] in ('0', '1')   # regime_active as an integer


def test_bag_round_trip(written):
    """
    The bag holds the node's topics; read back, it equals the run.

    Values are exact (Float64 bits, patched JointState and Imu payloads); times are the log
    times in integer ns, so within 0.5 ns plus float64 rounding of ~1e-15 s at 10 s. The
    vehicle bag's normalized velocity comes from the least-squares fit of z on the q_i
    (read_bag_run), hence 1e-12 relative.
    """
    case, folder, reference, summary = written
    bag = Path(summary['bag'])
    run = runfiles.read_run(bag)
    assert np.abs(run.time_s - reference.time_s).max() < 1e-9
    for col in ('displacement', 'force', 'envelope', 'amplitude', 'regime_active'):
        assert np.array_equal(column(run, col), column(reference, col)), col
    scale = np.abs(reference.velocity).max()
    assert np.abs(run.velocity - reference.velocity).max() <= 1e-12 * scale
    bag_columns = [c for c in reference.extra if not c.endswith(('_rad_s', '_m_s2'))]
    assert list(run.extra) == bag_columns
    for col in bag_columns:
        assert np.array_equal(run.extra[col], reference.extra[col]), col
    assert run.joint_names == reference.joint_names
    assert np.array_equal(run.effort, reference.effort)
    assert sorted(run.imu) == sorted(reference.imu)
    for name, samples in reference.imu.items():
        got = run.imu[name]
        assert np.abs(got.time_s - samples.time_s).max() < 1e-9
        assert np.array_equal(got.angular_velocity, samples.angular_velocity)
        assert np.array_equal(got.linear_acceleration, samples.linear_acceleration)

    contents = read_bag(bag)
    assert contents.complete
    sim = CASES[case]()
    expected = {'/' + k: v for k, v in topics.run_outputs(
        not sim.vehicle.normalized, tuple(sim.imus), sim.solver.buffet is not None).items()}
    expected[topics.DIAGNOSTICS] = topics.DIAGNOSTIC_ARRAY
    assert contents.types == expected     # the input topics are declared, without messages
    counts = {}
    for topic, *_ in contents.messages:
        counts[topic] = counts.get(topic, 0) + 1
    n = reference.time_s.size
    for name, type_name in expected.items():
        if type_name == topics.FLOAT64 and name not in ('/mach', '/angle_of_attack'):
            assert counts[name] == n, name
    assert counts['/bending_mode'] == n
    assert counts[topics.DIAGNOSTICS] == 11          # t = 0, 1, ..., 10 s
    assert counts['/flow_state'] == 1 + len(reference.flow_changes)
    assert '/mach' not in counts                     # no flight: no inputs
    times = [m[1] for m in contents.messages]
    assert times == sorted(times)


@pytest.mark.parametrize('written', ['vehicle'], indirect=True)
def test_vehicle_bag_decodes_with_rosbags(written):
    """
    An independent reader (rosbags) decodes the same JointState and Imu messages.

    rosbags has its own MCAP reader and CDR decoder. Checked: joints, frame_id, axes,
    covariances (REP 145: the configured per-sample variances N^2 rate on the diagonal,
    orientation_covariance[0] = -1).
    """
    case, folder, reference, summary = written
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import get_typestore, Stores
    store = get_typestore(Stores.ROS2_JAZZY)
    seen = {}
    with Reader(summary['bag']) as reader:
        wanted = [c for c in reader.connections
                  if c.topic in ('/bending_mode', '/imu/imu_fwd', '/imu/imu_aft')]
        for connection, stamp, raw in reader.messages(connections=wanted):
            seen.setdefault(connection.topic, []).append(
                store.deserialize_cdr(raw, connection.msgtype))
    joints = seen['/bending_mode']
    assert len(joints) == reference.time_s.size
    assert joints[5].name == ['bending_1', 'bending_2']
    assert joints[5].header.frame_id == 'bending_mode'
    q = np.array([j.position for j in joints])
    assert np.array_equal(q[:, 1], reference.extra['q_bending_2'])
    assert np.array_equal(np.array([j.effort for j in joints]), reference.effort)
    for k, name in enumerate(('imu_fwd', 'imu_aft')):
        msgs = seen[f'/imu/{name}']
        sensor = NOISY['sensors'][k]
        assert len(msgs) == reference.imu[name].time_s.size == 4001
        first = msgs[1]
        assert first.header.frame_id == sensor['frame_id']
        gyro_var = sensor['gyro_noise_density'] ** 2 * 400
        accel_var = sensor['accel_noise_density'] ** 2 * 400
        assert np.allclose(first.angular_velocity_covariance.reshape(3, 3),
                           np.eye(3) * gyro_var, rtol=1e-15, atol=0)
        assert np.allclose(first.linear_acceleration_covariance.reshape(3, 3),
                           np.eye(3) * accel_var, rtol=1e-15, atol=0)
        assert first.orientation_covariance[0] == -1.0
        w = np.array([[m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z]
                      for m in msgs])
        assert np.array_equal(w, reference.imu[name].angular_velocity)
        axis = 1 if k == 0 else 2           # pitch: gyro on y; yaw: on z
        assert np.count_nonzero(w[:, axis]) > 3900 and not w[:, 0].any()


def test_summary_equals_report_summarize():
    """
    The incremental RunSummary gives report.summarize's dict on the whole run, identically.

    A flight run (the embedded 1 g pass) enters and leaves the regime; blocks of 997 samples
    cut its intervals at arbitrary places. Dict equality: same keys, bit-identical floats.
    """
    params = make_parameters({})
    flight = read_flight(None)
    whole = Simulation(params, always_active=False).run(flight.duration, 200.0, flight)
    summary = runfiles.RunSummary()
    streamed = Simulation(params, always_active=False)
    for block in streamed.blocks(flight.duration, 200.0, flight, block_samples=997):
        summary.add(block)
    expected = summarize(whole, params)
    assert expected['regime_intervals_s'] and expected['peak_response_in_regime']
    assert summary.result(params) == expected
    # always active, ending inside the regime; and a run entering at a block's first sample
    for block_samples in (1, 2, 500):
        sim = paper_sim(critical_deflection=0.3)
        out = paper_sim(critical_deflection=0.3).run(2.0, 250.0)
        s = runfiles.RunSummary()
        for block in sim.blocks(2.0, 250.0, block_samples=block_samples):
            s.add(block)
        assert s.result(sim.params) == summarize(out, sim.params)


def test_block_size_does_not_change_the_files(tmp_path):
    """
    The streamed CSV is the same whatever the block size; a file holds exactly its blocks.

    Byte-identical files for blocks of 65536, 1000 and 7 samples.

    The paper run: its trajectory is bit-identical under any block cut. (A vehicle run's
    velocity can differ by 1 ulp at a block's last sample, which is the solver's business,
    not the writer's; hence the second check, which holds for any run.)
    """
    texts = []
    for k, size in enumerate((65536, 1000, 7)):
        target = tmp_path / f'{k}.csv'
        runfiles.simulate_to_files(paper_sim(), 2.0, 500.0, csv=target, block_samples=size)
        texts.append(target.read_bytes())
    assert texts[0] == texts[1] == texts[2]
    blocks = list(vehicle_sim().blocks(2.0, 500.0, block_samples=7))
    writer = runfiles.CsvRunWriter(tmp_path / 'v.csv')
    for block in blocks:
        writer.write(block)
    run = runfiles.read_run(writer.close())
    whole = Output.concatenate(blocks)
    for name in whole.column_names:
        assert np.array_equal(column(run, name), column(whole, name)), name


def test_pandas_and_polars_read_the_files(written):
    """The analyst's libraries read both formats with the documented column names and values."""
    import pandas as pd
    import polars as pl
    case, folder, reference, _ = written
    names = list(reference.column_names)
    for frame in (pd.read_csv(folder / 'run.csv'), pd.read_parquet(folder / 'run.parquet')):
        assert list(frame.columns) == names
        assert np.array_equal(frame['displacement'].to_numpy(), reference.displacement)
        assert frame['regime_active'].dtype.kind == 'i'
    for frame in (pl.read_csv(folder / 'run.csv'), pl.read_parquet(folder / 'run.parquet')):
        assert frame.columns == names
        assert np.array_equal(frame[names[-1]].to_numpy(), column(reference, names[-1]))
        assert frame['regime_active'].dtype.is_integer()


def test_fixed_layouts_equal_the_encoder():
    """The numpy-patched payloads are the bytes messages.encode writes, and parse back."""
    rng = np.random.default_rng(1)
    t_ns = np.array([0, 999_999_999, 1_000_000_000, 1_234_567_890_123, -1_500_000_000])
    values = rng.normal(size=(t_ns.size, 6)) * 10.0 ** rng.integers(-300, 300, (t_ns.size, 6))
    names = ('bending_1', 'b2')
    layout = runfiles.joint_layout('frame', names)
    for t, v, data in zip(t_ns, values, layout.payloads(t_ns, values)):
        assert data == messages.encode(topics.JOINT_STATE, {
            'header': {'stamp': messages.stamp(int(t)), 'frame_id': 'frame'}, 'name': names,
            'position': list(v[:2]), 'velocity': list(v[2:4]), 'effort': list(v[4:])})
    parsed_t, parsed_v = layout.parse(layout.payloads(t_ns, values))
    assert np.array_equal(parsed_t, t_ns) and np.array_equal(parsed_v, values)
    cov = runfiles.imu_covariances(1e-6, 2e-3)
    imu = runfiles.imu_layout('imu_link', cov)
    for t, v, data in zip(t_ns, values, imu.payloads(t_ns, values)):
        assert data == messages.imu(int(t), 'imu_link', v[:3], v[3:], *cov)
    assert runfiles.float64_payloads(values[:, 0]) == [messages.float64(x) for x in values[:, 0]]
    assert np.array_equal(runfiles.parse_float64(runfiles.float64_payloads(values[:, 1])),
                          values[:, 1])
    other = runfiles.joint_layout('other_frame', names).payloads(t_ns[:1], values[:1])
    assert layout.parse(other) is None     # another layout is refused, not misread


def test_flight_bag_inputs_and_diagnostics(tmp_path):
    """With a flight the inputs go in at their times, once each, across block boundaries."""
    flight = read_flight(None)
    sim = Simulation(make_parameters({}), always_active=False)
    summary = runfiles.simulate_to_files(sim, flight.duration, 100.0, flight,
                                         bag=tmp_path / 'bag', block_samples=333)
    contents = read_bag(summary['bag'])
    decode = Decoder(contents)
    mach = [(t, decode(topic, d).data) for topic, t, _, d in contents.messages
            if topic == '/mach']
    keep = flight.time_s <= flight.duration
    assert [t for t, _ in mach] == list(flight.origin_ns + np.round(
        flight.time_s[keep] * 1e9).astype(np.int64))
    assert [m for _, m in mach] == list(flight.mach[keep])
    diags = [decode(topic, d) for topic, _, _, d in contents.messages
             if topic == topics.DIAGNOSTICS]
    assert len(diags) == math.floor(flight.duration) + 1
    values = {kv.key: kv.value for kv in diags[-1].status[0].values}
    assert 'mach' in values and 'flow_state' in values
    run = runfiles.read_run(summary['bag'])
    assert run.regime_intervals() == [(a, b) for a, b in summary['regime_intervals_s']]


def test_old_csv_still_reads(tmp_path):
    """A CSV of the previous writer (numpy %.6f / %.9g, seven columns) reads as before."""
    path = tmp_path / 'old.csv'
    path.write_text(','.join(OUTPUT_COLUMNS) + '\n0.000000,1,0,0.5,1,1,1\n'
                    '0.001000,0.999980261,-0.0394,0.5,0.99999,1,1\n')
    run = runfiles.read_run(path)
    assert run.displacement.tolist() == [1.0, 0.999980261] and not run.extra


def test_size_estimates_match_real_files(written):
    """The up-front estimate is within -35 %/+60 % of the real sizes (it only guards a fit)."""
    case, folder, reference, summary = written
    sim = CASES[case]()
    estimate = runfiles.estimate_bytes(sim, reference.time_s.size, 10.0,
                                       folder / 'run.csv', folder / 'run.parquet',
                                       Path(summary['bag']))
    for path, guess in estimate.items():
        real = (path.stat().st_size if path.is_file()
                else sum(f.stat().st_size for f in path.iterdir()))
        assert 0.65 * real <= guess <= 1.6 * real, (case, path.name, guess, real)


def test_parquet_bounds_hold_for_incompressible_data(tmp_path):
    """
    The Parquet writer's worst-case row group and footer sizes bound the real ones.

    Random normal floats do not compress, the worst case for zstd; 3 blocks of 20000 rows,
    sixteen columns.
    """
    import pyarrow.parquet as pq
    rng = np.random.default_rng(0)
    writer = runfiles.ParquetRunWriter(tmp_path / 'r.parquet')
    names = [f'x{k}' for k in range(9)]
    for k in range(3):
        n = 20000
        cols = [np.arange(k * n, (k + 1) * n) / 1000.0] + [rng.normal(size=n) for _ in range(5)]
        out = Output(*cols, regime_active=rng.integers(0, 2, n).astype(float),
                     extra={name: rng.normal(size=n) for name in names})
        writer.write(out)
    writer.close()
    meta = pq.ParquetFile(tmp_path / 'r.parquet').metadata
    data = (tmp_path / 'r.parquet').read_bytes()
    footer = int.from_bytes(data[-8:-4], 'little')
    assert footer <= writer.footer_bound(3, 16)
    for i in range(meta.num_row_groups):
        group = meta.row_group(i)
        size = sum(group.column(c).total_compressed_size for c in range(group.num_columns))
        assert 8 * 14 * 20000 * 0.9 < size <= writer.block_bound(20000, 16)


def test_absurd_size_refused_before_writing(tmp_path, monkeypatch):
    """--duration 1e7 at 1 kHz: one line naming the need and the free space; no file."""
    target = tmp_path / 'run.csv'
    with pytest.raises(RecordingError) as err:
        runfiles.simulate_to_files(paper_sim(), 1e7, 1000.0, csv=target, bag=tmp_path / 'b')
    text = str(err.value)
    assert '\n' not in text and 'need about' in text and 'free' in text  # two files
    assert ' TB' in text and 'nothing written' in text
    assert not target.exists() and not (tmp_path / 'b').exists()
    monkeypatch.setattr(run_sizes, 'MAX_RUN_BYTES', 10 ** 6)
    with pytest.raises(RecordingError, match='more than the 1 MB one run may write'):
        runfiles.simulate_to_files(paper_sim(), 60.0, 1000.0, parquet=tmp_path / 'r.parquet')
    assert not (tmp_path / 'r.parquet').exists()


# --- subprocesses: memory, full disk ---------------------------------------------------------
SCRIPT = textwrap.dedent("""
    import json, math, sys
    from lv_aeroelastic.core.params import make_parameters
    from lv_aeroelastic.core.simulation import Simulation
    from lv_aeroelastic.errors import LvAeroelasticError
    from lv_aeroelastic.storage import run_common, runfiles
    duration, outputs, blocks, patch = json.loads(sys.argv[1])
    if patch:   # the file size limit unknown to the writer: the kernel's EFBIG mid-write
        run_common._file_size_limit = lambda folder: math.inf
    try:
        runfiles.simulate_to_files(Simulation(make_parameters({})), duration, 1000.0,
                                   block_samples=blocks, **outputs)
    except LvAeroelasticError as err:
        print(f'lv_aeroelastic: error: {err}', file=sys.stderr)
        sys.exit(2)
    # VmHWM: this process's own peak (ru_maxrss would include the pytest parent's RSS,
    # which Linux carries over a fork and exec)
    print(next(line.split()[1] for line in open('/proc/self/status')
               if line.startswith('VmHWM:')))
""")


def run_script(duration, outputs, blocks=runfiles.BLOCK_SAMPLES, file_limit=None,
               patch=False):
    def limit():
        import resource
        import signal
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)   # EFBIG instead of a kill
        resource.setrlimit(resource.RLIMIT_FSIZE, (file_limit, file_limit))
    args = json.dumps([duration, {k: str(v) for k, v in outputs.items()}, blocks, patch])
    return subprocess.run([sys.executable, '-c', SCRIPT, args], capture_output=True,
                          text=True, timeout=120, cwd=ROOT,
                          preexec_fn=limit if file_limit else None)


def test_peak_memory_does_not_grow_with_duration(tmp_path):
    """
    12 min and 4 min at 1 kHz to CSV: the longer run's peak RSS is within 4 MB of the shorter.

    Holding the run would add 480 000 samples x 7 columns x 8 B = 27 MB (more with the
    formatting copies). What legitimately grows is small: the solver's recorded flow changes
    and peaks (about 14 a second at ~150 B, 1 MB over the extra 8 min). Both runs are past
    the first blocks, over which the allocators' high-water marks settle (a 2 min run of two
    blocks stays 7-8 MB below any longer one); measured: 107.9 MB at 4 min, 108.2 MB at 12.
    """
    rss = {}
    for duration in (240.0, 720.0):
        proc = run_script(duration, {'csv': tmp_path / f'{duration:g}.csv'})
        assert proc.returncode == 0, proc.stderr
        rss[duration] = int(proc.stdout.split()[-1]) / 1024.0   # kB -> MB
    assert rss[720.0] - rss[240.0] < 4.0, rss


def one_line_error(proc, name):
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and name in lines[0], proc.stderr
    return lines[0]


def test_full_disk_csv_keeps_whole_blocks(tmp_path):
    """
    A CSV write that fails with EFBIG leaves the file cut back to its last whole block.

    RLIMIT_FSIZE of 1 MB: the write fails in the third block of 5000 rows; one error line,
    exit 2.
    """
    target = tmp_path / 'run.csv'
    proc = run_script(60.0, {'csv': target}, blocks=5000, file_limit=1_000_000)
    line = one_line_error(proc, str(target))
    assert 'File too large' in line and 'whole rows' in line
    assert 0 < target.stat().st_size <= 1_000_000
    assert target.read_bytes().endswith(b'\n')
    run = runfiles.read_run(target)
    assert run.time_s.size and run.time_s.size % 5000 == 0
    whole = paper_sim().run(run.time_s[-1], 1000.0)
    assert np.array_equal(run.displacement, whole.displacement)


def test_full_disk_bag_stays_readable_and_repairs(tmp_path):
    """The bag write fails mid-run: read_bag reads the flushed chunks, repair finishes it."""
    target = tmp_path / 'bag'
    proc = run_script(60.0, {'bag': target}, blocks=5000, file_limit=1_000_000)
    line = one_line_error(proc, str(target))
    assert 'File too large' in line and 'repair' in line
    partial = read_bag(target)
    assert not partial.complete and len(partial.messages) > 1000
    repair(target)
    fixed = read_bag(target)
    assert fixed.complete and len(fixed.messages) == len(partial.messages)
    run = runfiles.read_run(target)
    whole = paper_sim().run(run.time_s[-1], 1000.0)
    assert np.array_equal(run.displacement, whole.displacement[:run.time_s.size])


def test_full_disk_parquet_closes_valid_or_is_removed(tmp_path):
    """
    Parquet before the limit: closed with its footer at the last block that fits, readable.

    A limit the writer cannot see (EFBIG in the middle of a row group): no footer can
    follow, so the file is removed and the error line says so.
    """
    import pyarrow.parquet as pq
    target = tmp_path / 'run.parquet'
    proc = run_script(60.0, {'parquet': target}, blocks=5000, file_limit=700_000)
    line = one_line_error(proc, str(target))
    assert 'stopped' in line and 'valid file' in line
    table = pq.read_table(target)
    assert table.num_rows and table.num_rows % 5000 == 0
    whole = paper_sim().run(table.num_rows / 1000.0, 1000.0)
    assert np.array_equal(table.column('displacement').to_numpy(),
                          whole.displacement[:table.num_rows])
    target.unlink()
    proc = run_script(60.0, {'parquet': target}, blocks=5000, file_limit=700_000, patch=True)
    line = one_line_error(proc, str(target))
    assert 'File too large' in line and 'removed' in line
    assert not target.exists()
    assert os.listdir(tmp_path) == []


def test_writers_are_context_managers(tmp_path):
    """A writer closes at the end of a with block, and aborts (readable file) on an error."""
    out = Simulation(make_parameters({})).run(2.0, 100.0)
    with runfiles.CsvRunWriter(tmp_path / 'a.csv') as writer:
        writer.write(out)
    assert writer.closed
    assert np.array_equal(runfiles.read_run(tmp_path / 'a.csv').displacement, out.displacement)
    with runfiles.ParquetRunWriter(tmp_path / 'a.parquet') as writer:
        writer.write(out)
    assert np.array_equal(runfiles.read_run(tmp_path / 'a.parquet').force, out.force)
    with pytest.raises(KeyboardInterrupt):
        with runfiles.CsvRunWriter(tmp_path / 'b.csv') as writer:
            writer.write(out)
            raise KeyboardInterrupt
    assert writer.closed   # aborted: the whole block written so far stays
    assert runfiles.read_run(tmp_path / 'b.csv').time_s.size == out.time_s.size
