"""Recording subcommands: replay (a bag, optionally with a raw CAN log, through the monitor) and
make-demo (write the bundled demo recording)."""
from __future__ import annotations

import sys
from pathlib import Path

from rollover_monitor.commands.common import add_tractor_option, seed_int


def register(sub) -> None:
    p = sub.add_parser(
        'replay', help='run the monitor over a recording (rosbag2 mcap/sqlite3 + optional CAN log): '
                       'output bag, plots, summary',
        description='Replay a rosbag2 recording (mcap or sqlite3; /imu/data and the decoded CAN topics /can/*) '
                    'through the monitor as fast as possible, in the bag\'s order (as the node would have received it), '
                    'with the settings of a node parameter file. Raw CAN frames from a candump .log or .asc file '
                    'can be merged in by stamp (--can): they are then the CAN source and the bag\'s /can/* '
                    'topics are passed through as /recorded/can/*. '
                    'Writes OUT/output_bag (inputs + every output topic of the node), OUT/report/*.png, '
                    'OUT/summary.json and OUT/summary.txt. A damaged bag is replayed up to the damage '
                    '(outputs kept, summary marked incomplete) and ends with exit code 2.')
    p.add_argument('bag', type=Path, help='rosbag2 bag directory, or an .mcap / .db3 file')
    p.add_argument('--can', type=Path, default=None, metavar='LOG',
                   help='raw CAN log (candump .log, .asc, or any format python-can reads) merged in by stamp')
    p.add_argument('--params', type=Path, default=None, metavar='YAML',
                   help='node parameter file (ROS 2 --params-file format; default: the built-in defaults, '
                        'which config/monitor.yaml lists)')
    add_tractor_option(p)
    p.add_argument('--remap', action='append', default=[], metavar='/OLD=/NEW',
                   help='rename a recorded topic, e.g. --remap /xsens/imu=/imu/data (repeatable)')
    p.add_argument('--out', type=Path, required=True, metavar='DIR', help='output directory')
    p.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap',
                   help='storage of the output bag (default mcap)')
    p.add_argument('--blackbox', action='store_true',
                   help='also write black-box bags (blackbox.pre_s / post_s of the parameters) around every '
                        'WARNING or worse into OUT/blackbox/')
    p.add_argument('--quiet', action='store_true', help='no progress bar and no summary on stdout')
    p.set_defaults(func=cmd_replay)

    p = sub.add_parser(
        'make-demo', help='synthesise the demo recording (bags/demo + bags/demo_can.log) with a fixed seed',
        description='Synthesise the demo recording with the project\'s own models: a kinematic tractor on a 12 deg '
                    'side slope (turn at speed, a bump, a near tip that recovers) and a final lateral rollover '
                    'from the planar physics model; IMU specific force per REP-103/145 with Gaussian noise and '
                    'vibration, J1939 slope sensor and ISO 11783 speeds. Deterministic for a given seed.')
    add_tractor_option(p)
    p.add_argument('--out', type=Path, default=Path('bags/demo'), help='bag to write (default bags/demo)')
    p.add_argument('--can-log', type=Path, default=None, metavar='LOG',
                   help='raw CAN log to write beside it (default: <out>_can.log; "none" to skip)')
    p.add_argument('--seed', type=seed_int, default=7, help='random seed, an integer >= 0 (default 7)')
    p.add_argument('--imu-rate', type=float, default=200.0, choices=(100.0, 200.0, 400.0),
                   help='IMU rate in Hz (default 200)')
    p.add_argument('--storage', choices=('mcap', 'sqlite3'), default='mcap', help='bag storage (default mcap)')
    p.add_argument('--force', action='store_true', help='replace an existing demo bag')
    p.set_defaults(func=cmd_make_demo)


def _values(args):
    from rollover_monitor.settings import defaults, load_params_file
    return load_params_file(args.params) if args.params else defaults()


def _tractor(args, values):
    from rollover_monitor.paths import default_tractor_file
    from rollover_monitor.tractor import load_tractor
    if args.tractor is not None:
        return load_tractor(args.tractor), str(args.tractor)
    if values.get('tractor_file'):
        path = Path(values['tractor_file'])
        if not path.is_absolute() and args.params is not None and not path.exists():
            path = args.params.parent / path
        return load_tractor(path), str(values['tractor_file'])
    return load_tractor(default_tractor_file()), None


def _can_frames(path):
    """Frames of a CAN log through the canbus shell (an iterable with ``.counters``, opened now)."""
    from rollover_monitor.can.errors import CanError
    from rollover_monitor.canbus.logs import read_log
    from rollover_monitor.recordings.errors import RecordingError
    try:
        return read_log(path)
    except CanError as exc:
        raise RecordingError(str(exc), path=path) from None


def cmd_replay(args) -> int:
    from rollover_monitor.recordings.bag import parse_remap
    from rollover_monitor.recordings.errors import DamagedRecordingError, RecordingError
    from rollover_monitor.recordings.replay import replay
    from rollover_monitor.recordings.summary import summary_text
    values = _values(args)
    tractor, tractor_name = _tractor(args, values)
    remap = parse_remap(args.remap)
    frames = None
    if args.can is not None:
        if not args.can.is_file():
            raise RecordingError(f'CAN log not found: {args.can}', path=args.can)
        frames = _can_frames(args.can)
    progress = not args.quiet and sys.stderr.isatty()
    names = {'bag': str(args.bag), 'params': None if args.params is None else str(args.params), 'tractor': tractor_name}
    try:
        result = replay(args.bag, args.out, tractor=tractor, values=values, remap=remap, can_frames=frames,
                        can_name=None if args.can is None else str(args.can), storage=args.storage,
                        blackbox=args.blackbox, dbc_path=values.get('dbc_file') or None, progress=progress,
                        names=names)
    except DamagedRecordingError as exc:
        result = getattr(exc, 'result', None)
        if result is not None and not args.quiet:
            print(summary_text(result.summary, limit_changes=12), end='')
            print(f'wrote what was replayed to {args.out}/ (summary.json says "complete": false)')
        raise
    if not args.quiet:
        print(summary_text(result.summary, limit_changes=12), end='')
        rate = result.messages / result.wall_s if result.wall_s > 0 else 0.0
        print(f'replayed in {result.wall_s:.1f} s ({rate:,.0f} msg/s); wrote {args.out}/output_bag, '
              f'{args.out}/report/ ({len(result.summary["report"])} PNG), summary.json, summary.txt'
              + (f', {len(result.summary["blackbox"])} black box(es)' if result.summary['blackbox'] else ''))
    return 0


def cmd_make_demo(args) -> int:
    from rollover_monitor.can.errors import CanError
    from rollover_monitor.canbus.logs import write_log
    from rollover_monitor.commands.common import tractor_from
    from rollover_monitor.recordings import demo
    from rollover_monitor.recordings.bag import remove_bag
    from rollover_monitor.recordings.errors import RecordingError
    out = args.out
    tractor = tractor_from(args)          # validated before anything on disk changes
    if out.exists():
        if not args.force:
            raise RecordingError(f'{out} exists; use --force to replace it', path=out)
        remove_bag(out)
    if args.can_log is None:
        can_log = out.with_name(out.name + '_can.log')
    else:
        can_log = None if str(args.can_log).lower() == 'none' else args.can_log
    rec = demo.generate(tractor, demo.DemoConfig(seed=args.seed, imu_rate=args.imu_rate))
    demo.write_bag(rec, out, storage=args.storage)
    if can_log is not None:
        try:
            write_log(can_log, rec.can_frames)
        except CanError as exc:
            raise RecordingError(str(exc), path=can_log) from None
    size = sum(p.stat().st_size for p in out.iterdir())
    print(f'wrote {out} ({size / 1e6:.2f} MB, {len(rec.messages)} messages, {rec.duration_s:.1f} s; '
          f'rollover outcome: {rec.outcome})' + (f' and {can_log} ({len(rec.can_frames)} frames)' if can_log else ''))
    for t, what in rec.scenario:
        print(f'  {t:5.1f} s  {what}')
    return 0
