"""`rollover-monitor diagnose`: model-mismatch discovery on an upset recording (CSV or bag)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from rollover_monitor.commands.common import add_tractor_option, finite_float, out_dir, tractor_from, write_json
from rollover_monitor.diagnosis.errors import RecordingError


def register(sub) -> None:
    p = sub.add_parser(
        'diagnose', help='compare an upset recording with the planar model, name and fit the missing physics',
        description='Model-mismatch discovery on a lateral upset recording (machine held near its tipping point, '
                    'then released; IMU running before the release). RECORDING is a CSV with the header '
                    't,gyro_x,gyro_y,gyro_z,acc_x,acc_y,acc_z (s, rad/s, m/s^2, REP-103 body axes, REP-145 specific '
                    'force) or a rosbag2 bag with /imu/data. Compares with the inelastic base model, locates the '
                    'mismatch per phase and impact, fits every candidate effect and the pairs of those that help, '
                    'selects by BIC (threshold 10) and writes OUT/diagnosis.json and PNGs; prints one sentence. '
                    'Bad input: one line and exit code 2.')
    p.add_argument('recording', type=Path, help='CSV file, or a rosbag2 bag directory / .mcap / .db3')
    add_tractor_option(p)
    p.add_argument('--slope', type=finite_float(0.0, 45.0), default=12.0, metavar='DEG',
                   help='slope of the test ground in degrees (default 12, the thesis test)')
    p.add_argument('--remap', action='append', default=[], metavar='/OLD=/NEW',
                   help='bag input: rename a recorded topic, e.g. --remap /xsens/imu=/imu/data')
    p.add_argument('--workers', type=int, default=None, help='fitting processes (default: up to 2 cores)')
    p.add_argument('--no-plots', action='store_true', help='write diagnosis.json only')
    p.add_argument('--out', type=Path, required=True, metavar='DIR', help='output directory')
    p.set_defaults(func=cmd_diagnose)


def load_recording(path: Path, remap=()):
    """A CSV file, or a bag read through the recordings layer, as a diagnosis Recording."""
    from rollover_monitor.diagnosis.recording import Recording, load_csv, validate
    if not path.exists():
        raise RecordingError(f'{path}: no such file or bag')
    if path.is_file() and path.suffix.lower() in ('.csv', '.txt'):
        return load_csv(path)
    from rollover_monitor.conversions import imu_sample
    from rollover_monitor.recordings.bag import BagReader, parse_remap
    rows = []
    with BagReader(path, remap=parse_remap(remap)) as reader:
        if '/imu/data' not in reader.topics:
            raise RecordingError(f'{path}: no /imu/data topic (topics: {reader.describe_topics()})')
        for m in reader.messages():
            if m.topic != '/imu/data':
                continue
            s = imu_sample(reader.deserialize(m.raw, m.msgtype))
            rows.append([s.stamp_ns * 1e-9, *s.gyro, *s.accel])
    if not rows:
        raise RecordingError(f'{path}: /imu/data has no messages')
    data = np.array(sorted(rows, key=lambda r: r[0]), float)
    return validate(Recording(t=data[:, 0], gyro=data[:, 1:4], acc=data[:, 4:7], source=str(path)))


def cmd_diagnose(args) -> int:
    from rollover_monitor.diagnosis import report
    from rollover_monitor.diagnosis.run import diagnose
    from rollover_monitor.paths import default_tractor_file
    tractor = tractor_from(args)
    rec = load_recording(args.recording, args.remap)
    problem, base, fits, sel = diagnose(rec, tractor, args.slope, workers=args.workers)
    chosen = fits.get(sel.chosen, base) if sel.chosen else base
    base_phys = problem.physics(base.values)
    fit_phys = problem.physics(chosen.values)
    doc = report.build(problem, base, fits, sel, base_phys, fit_phys, rec,
                       args.tractor or default_tractor_file(), args.slope)
    out = out_dir(args.out)
    if not args.no_plots:
        from rollover_monitor.plots.diagnosis import plot_diagnosis
        doc['plots'] = plot_diagnosis(problem, base, chosen, doc, out)
    write_json(out / 'diagnosis.json', doc)
    print(doc['sentence'])
    return 0

