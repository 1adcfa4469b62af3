"""``rollover-monitor evaluate DIR``: score the monitor and the baseline alarms on labelled recordings."""
from __future__ import annotations

import hashlib
import heapq
import json
import math
import sys
from pathlib import Path

from rollover_monitor.commands.common import add_tractor_option, finite_float, out_dir, tractor_from

CACHE_VERSION = '2'
BUDGETS = (0.5, 2.0, 5.0, 10.0)


def _fingerprint(*patterns) -> str:
    """Hash of the package sources matching ``patterns``: a trace cached by older code is not reused."""
    pkg = Path(__file__).resolve().parent.parent
    h = hashlib.sha1()
    for p in sorted({p for pat in patterns for p in pkg.glob(pat)}):
        h.update(p.read_bytes())
    return h.hexdigest()[:12]


#: what the replayed estimates depend on, and what the risk figures computed from them add
ESTIMATE_SOURCES = ('monitor.py', 'estimation/*.py', 'evaluation/trace.py')
RISK_SOURCES = ('risk/*.py', 'physics/*.py', 'standards/*.py', 'tractor.py', 'evaluation/trace.py')
RISK_PARAMS = ('thresholds.', 'prediction.', 'advice.', 'warning.')


def register(sub) -> None:
    p = sub.add_parser(
        'evaluate', help='warning quality: the monitor and baseline alarms on labelled recordings (table + plot)',
        description='Replay every labelled recording of DIR (<name>/ bag, <name>_can.log, <name>.label.json) '
                    'through the monitor core once, then score the monitor and the baseline alarms (fixed tilt '
                    'threshold, roll projection, static stability angle, quasi-static load transfer) over a '
                    'threshold sweep: detection, lead before the point of no return and before the roll, false '
                    'alarms per benign hour. Each operating point is chosen on the "tune" half at the false-alarm '
                    'budget and reported on the "test" half. Writes OUT/evaluation.json, OUT/table.md and '
                    'OUT/lead_vs_false_alarms.png.')
    p.add_argument('directory', type=Path, help='directory of labelled recordings')
    p.add_argument('--out', type=Path, required=True, metavar='DIR', help='output directory')
    p.add_argument('--params', type=Path, default=None, metavar='YAML', help='node parameter file')
    add_tractor_option(p)
    p.add_argument('--max-false-alarms', type=finite_float(0.0), default=0.5, metavar='PER_H',
                   help='false-alarm budget per benign hour for the operating points (default 0.5)')
    p.add_argument('--cache', type=Path, default=None, metavar='DIR',
                   help='keep replayed traces here and reuse them (default OUT/traces)')
    p.add_argument('--only', nargs='*', default=None, metavar='NAME', help='these recordings only')
    p.set_defaults(func=cmd_evaluate)


def _events(bag_dir: Path, can_log: Path | None):
    """(stamp, kind, item) time-ordered: the bag's IMU and either the CAN log or the bag's /can/* topics."""
    from rollover_monitor import conversions, topics
    from rollover_monitor.can.decode import J1939Decoder
    from rollover_monitor.canbus.logs import read_log
    from rollover_monitor.recordings import bagmsg
    from rollover_monitor.recordings.bag import BagReader
    kinds = {topics.CAN_SLOPE: 'slope', topics.CAN_WHEEL_SPEED: 'speed', topics.CAN_GROUND_SPEED: 'speed'}
    reader = BagReader(bag_dir)

    def bag_stream():
        for k, m in enumerate(reader.messages()):
            if m.topic == topics.IMU:
                msg = reader.deserialize(m.raw, m.msgtype)
                yield (conversions.stamp_ns_of(msg), 0, k, 'imu', conversions.imu_sample(msg))
            elif can_log is None and m.topic in kinds:
                msg = reader.deserialize(m.raw, m.msgtype)
                for meas in conversions.input_measurements(kinds[m.topic], msg):
                    yield (meas.stamp_ns, 1, k, 'meas', meas)

    def can_stream():
        decoder = J1939Decoder()
        k = 0
        for frame in read_log(can_log):
            for topic, _msgtype, st, flds in conversions.can_value_messages(decoder.decode(*frame[:4])):
                msg = bagmsg.build(topics.INPUT_TOPICS[topic], flds)
                for meas in conversions.input_measurements(kinds[topic], msg):
                    k += 1
                    yield (st, 1, k, 'meas', meas)

    streams = [bag_stream()] + ([can_stream()] if can_log is not None else [])
    try:
        for stamp, _src, _k, kind, item in heapq.merge(*streams, key=lambda e: (e[0], e[1], e[2])):
            yield stamp, kind, item
    finally:
        reader.close()


def cache_keys(bag: Path, can: Path, values: dict, tractor_text: str) -> tuple:
    """(estimates key, trace key) of a recording: its files, the code and the parameters each stage reads."""
    stat = [(p.name, p.stat().st_size, p.stat().st_mtime_ns) for p in sorted(bag.rglob('*')) if p.is_file()]
    if can.exists():
        stat.append((can.name, can.stat().st_size, can.stat().st_mtime_ns))
    est_values = sorted((k, v) for k, v in values.items() if not k.startswith(RISK_PARAMS))
    risk_values = sorted((k, v) for k, v in values.items() if k.startswith(RISK_PARAMS))
    est_key = hashlib.sha1(repr((CACHE_VERSION, _fingerprint(*ESTIMATE_SOURCES), stat, est_values)).encode()).hexdigest()[:16]
    key = hashlib.sha1(repr((est_key, _fingerprint(*RISK_SOURCES), risk_values, tractor_text)).encode()).hexdigest()[:16]
    return est_key, key


def _trace(label, directory: Path, cache: Path, tractor, tractor_text: str, values: dict):
    """The label's trace: the replayed estimates (cached per estimator code and its parameters),
    then the risk figures over them (cached per risk code, its parameters and the tractor)."""
    from rollover_monitor.evaluation.trace import EstimateLog, Trace, assess_log, record_estimates
    from rollover_monitor.monitor import Monitor
    from rollover_monitor.recordings.schedule import tick_period_s
    from rollover_monitor.risk.assess import RiskAssessor
    from rollover_monitor.settings import build_settings
    bag = directory / label.name
    can = directory / f'{label.name}_can.log'
    est_key, key = cache_keys(bag, can, values, tractor_text)
    path = cache / f'{label.name}.{key}.npz'
    if path.exists():
        return Trace.load(path)
    settings = build_settings(values)
    log_path = cache / f'{label.name}.estimates.{est_key}.npz'
    if log_path.exists():
        log = EstimateLog.load(log_path)
    else:
        tick_ns = int(round(tick_period_s(settings.inputs) * 1e9))
        log = record_estimates(Monitor(tractor, settings), _events(bag, can if can.exists() else None), tick_ns)
        cache.mkdir(parents=True, exist_ok=True)
        for old in cache.glob(f'{label.name}.estimates.*.npz'):
            old.unlink()
        log.save(log_path)
    assessor = RiskAssessor.from_settings(tractor, settings)
    tr = assess_log(log, assessor, label.t0_ns)
    for old in cache.glob(f'{label.name}.*.npz'):
        if '.estimates.' not in old.name:
            old.unlink()
    tr.save(path)
    return tr


def cmd_evaluate(args) -> int:
    from rollover_monitor.evaluation.labels import LabelError, find_labels
    from rollover_monitor.evaluation.methods import MonitorLevels, all_methods
    from rollover_monitor.evaluation.report import at_budgets, budgets_markdown, evaluate, markdown
    from rollover_monitor.paths import default_tractor_file
    from rollover_monitor.plots.warning_quality import plot_curves
    from rollover_monitor.risk.predict import TipAxis
    from rollover_monitor.settings import defaults, load_params_file
    labels = find_labels(args.directory)
    if args.only:
        unknown = sorted(set(args.only) - {lb.name for lb in labels})
        if unknown:
            raise LabelError(f'{args.directory}: no label for {", ".join(unknown)}')
        labels = [lb for lb in labels if lb.name in args.only]
    for lb in labels:
        if not (args.directory / lb.name).exists():
            raise LabelError(f'{args.directory}: label {lb.name}.label.json has no recording {lb.name}/')
    values = load_params_file(args.params) if args.params else defaults()
    tractor = tractor_from(args)
    tractor_text = Path(args.tractor or default_tractor_file()).read_text()
    out = out_dir(args.out)
    cache = args.cache or out / 'traces'
    items = []
    for i, lb in enumerate(labels):
        sys.stderr.write(f'[{i + 1}/{len(labels)}] {lb.name}\n')
        items.append((lb, _trace(lb, args.directory, cache, tractor, tractor_text, values)))
    ssa = TipAxis.from_tractor(tractor).tip_angle
    methods = all_methods(ssa) + [MonitorLevels(ssa)]
    result = evaluate(items, methods, args.max_false_alarms)
    result['recordings'] = {lb.name: {'kind': lb.kind, 'half': lb.half, 'sensible_before_pnr': lb.sensible_before_pnr}
                            for lb, _ in items}
    (out / 'evaluation.json').write_text(json.dumps(result, indent=1, default=_json_default) + '\n')
    budgets = at_budgets(items, methods, BUDGETS)
    result['at_budgets'] = {str(b): row for b, row in budgets.items()}
    table = (markdown(result) + '\n\nMedian lead before the PNR on the test half (its false alarms per hour, share '
             'warned before the PNR) at operating points chosen on the tune half within each budget:\n\n'
             + budgets_markdown(budgets))
    (out / 'table.md').write_text(table + '\n')
    plot_curves(result, out / 'lead_vs_false_alarms.png')
    print(table)
    return 0


def _json_default(v):
    if isinstance(v, float) and math.isinf(v):
        return None
    try:
        return float(v)
    except (TypeError, ValueError):
        return str(v)
