"""The replay summary: ``summary.json`` (machine-readable, byte-identical for identical inputs)
and ``summary.txt`` (the same for a person). No wall-clock times and no absolute output paths
go into the JSON, so two replays of one recording compare equal."""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from rollover_monitor.risk.levels import Level

FORMAT = 'rollover_monitor replay summary 1'


def _clean(x):
    """JSON-safe: NaN -> None, +-inf -> 'inf' / '-inf', numpy scalars -> Python."""
    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        x = float(x)
        if math.isnan(x):
            return None
        if math.isinf(x):
            return 'inf' if x > 0 else '-inf'
        return round(x, 6)
    return x


def _rel(path: Path, base: Path) -> str:
    try:
        return Path(path).relative_to(base).as_posix()
    except ValueError:
        return Path(path).as_posix()


def _extreme(t, y, valid, fn, t0):
    y = np.asarray(y)
    mask = valid & np.isfinite(y)
    if not mask.any():
        return None
    idx = np.flatnonzero(mask)
    i = idx[int(fn(y[mask]))]
    return {'value': float(y[i]), 't_s': (t[i] - t0) * 1e-9, 'stamp_ns': int(t[i])}


def build_summary(rp, reader, bag_path, can_name, decoder, error, out_dir, bb_paths, pngs) -> dict:
    """`rp`: the replayer (recording side: series, topic counts, times); the monitor side comes
    from its pipeline's ``PipelineStats``."""
    s = rp.series
    stats = rp.pipeline.stats
    level_events = [ev.as_dict() for ev in stats.level_events]
    t0 = rp.first_key or 0
    t = np.asarray(s.t_ns, dtype=np.int64) if len(s) else np.zeros(0, dtype=np.int64)
    lv = np.asarray(s.level, dtype=int) if len(s) else np.zeros(0, dtype=int)
    names = rp.names

    def rel_s(stamp):
        return None if stamp is None else (stamp - t0) * 1e-9

    # levels
    first = {}
    if len(lv):
        first[Level(int(lv[0])).name] = rel_s(int(t[0]))
    for ev in level_events:
        first.setdefault(ev['to'], rel_s(ev['stamp_ns']))
    time_in = {lvl.name: 0.0 for lvl in Level}
    if len(t) > 1:
        # Outputs carry the stamps of their inputs; a stamp that steps back (or repeats) adds no
        # time: integrate over the running maximum, which follows the tick grid.
        dt = np.diff(np.maximum.accumulate(t)) * 1e-9
        for lvl in Level:
            time_in[lvl.name] = float(dt[lv[:-1] == int(lvl)].sum())
    risk_levels = [int(x) for x in lv if int(x) != int(Level.SENSOR_FAULT)]
    max_risk = Level(max(risk_levels)).name if risk_levels else None
    changes = [dict(ev, t_s=rel_s(ev['stamp_ns'])) for ev in level_events]

    valid = lv != int(Level.SENSOR_FAULT)
    extremes = {
        'min_static_margin_deg': _extreme(t, s.static_margin_deg, valid, np.argmin, t0),
        'min_energy_margin_J': _extreme(t, s.energy_margin_j, valid, np.argmin, t0),
        'min_time_to_rollover_s': _extreme(t, s.time_to_rollover_s, valid, np.argmin, t0),
        'max_rops_energy_J': _extreme(t, s.rops_energy_j, valid, np.argmax, t0),
        'max_rops_energy_ratio': _extreme(t, s.rops_energy_ratio, valid, np.argmax, t0),
        'max_abs_tilt_deg': _extreme(t, np.abs(np.asarray(s.tilt_deg)), valid, np.argmax, t0),
    }

    counts = {k: v.as_dict() for k, v in sorted(rp.counts.items())}
    can = None
    if can_name is not None or rp.can_counts:
        can = {'log': can_name, 'frames': rp.can_frames, 'log_lines': getattr(rp, 'can_log_counters', None),
               'decoder': dict(decoder.counters) if decoder is not None else {},
               'topics': {k: v.as_dict() for k, v in sorted(rp.can_counts.items())}}
    all_inputs = [v for v in list(rp.counts.values()) + list(rp.can_counts.values()) if v.role == 'input']
    accounted = all(v.messages == v.processed + v.rejected for v in all_inputs)
    ooo = sum(v.out_of_order for v in all_inputs)
    fc = stats.filter_counters
    resets = {'total': int(fc.get('time_reset', 0)) + int(fc.get('numerical_reset', 0)),
              'time_backwards': int(fc.get('time_reset_backwards', 0)), 'time_gap': int(fc.get('time_reset_gap', 0)),
              'numerical': int(fc.get('numerical_reset', 0))}
    first_danger = first.get('DANGER')
    summary = {
        'format': FORMAT,
        'complete': error is None,
        'truncated': error is not None,
        'error': None if error is None else str(error),
        'recording': {
            'bag': names.get('bag', str(bag_path)),
            'storage': reader.storage,
            'read_by': 'salvage reader (index missing)' if reader.damaged else 'rosbags',
            'messages_in_index': reader.message_count,
            'messages_replayed': rp.messages,
            'can_log': can_name,
            'start_stamp_ns': rp.first_key,
            'end_stamp_ns': rp.last_key,
            'duration_s': rel_s(rp.last_key) if rp.last_key is not None else 0.0,
            'topics': {n: {'type': i.msgtype, 'recorded_as': i.original, 'messages': i.count}
                       for n, i in sorted(reader.topics.items())},
        },
        'settings': {
            'params': names.get('params'), 'tractor': rp.tractor.name, 'tractor_file': names.get('tractor'),
            'remap': dict(sorted(rp.remap.items())), 'tick_period_s': rp.tick_ns * 1e-9,
            'diagnostics_period_s': float(rp.values.get('diagnostics.period_s', 1.0)),
            'rops_rating_J': stats.rops_rating_j,
        },
        'levels': {
            'max': max_risk,
            'max_including_fault': Level(int(lv.max())).name if len(lv) else None,
            'final': Level(int(lv[-1])).name if len(lv) else None,
            'first_danger_s': first_danger,
            'first_s': {lvl.name: first.get(lvl.name) for lvl in Level},
            'time_in_level_s': time_in,
            'changes': changes,
        },
        'extremes': extremes,
        'counts': counts,
        'can': can,
        'inputs_accounted': accounted,
        'out_of_order': {'count': ooo, 'examples': rp.out_of_order_examples},
        'stamps_far_from_receive_time': {'count': getattr(rp, 'stamps_far', 0),
                                         'examples': getattr(rp, 'stamps_far_examples', [])},
        'filter_resets': resets,
        'time_jumps': [{'from_s': rel_s(a), 'to_s': rel_s(b)} for a, b in rp.time_jumps],
        'monitor_inputs': stats.inputs,
        'ticks': stats.ticks,
        'outputs': dict(sorted(stats.outputs.items())),
        'output_bag': 'output_bag',
        'report': [_rel(p, out_dir) for p in pngs],
        'blackbox': [_rel(p, out_dir) for p in bb_paths],
        'blackbox_errors': list(rp.blackbox.errors) if rp.blackbox else [],
    }
    return _clean(summary)


def _fmt_s(x):
    return '-' if x is None else f'{x:.2f} s'


def summary_text(sm: dict, limit_changes: int | None = None) -> str:
    rec, lev, ex = sm['recording'], sm['levels'], sm['extremes']
    lines = []
    state = 'complete' if sm['complete'] else 'INCOMPLETE (recording damaged)'
    lines.append(f'replay of {rec["bag"]} ({rec["storage"]}'
                 + (f' + CAN log {rec["can_log"]}' if rec['can_log'] else '')
                 + f'): {rec["messages_replayed"]} messages, {rec["duration_s"]:.2f} s of recording, {state}')
    if sm['error']:
        lines.append(f'  error: {sm["error"]}')
    lines.append(f'tractor: {sm["settings"]["tractor"]}; params: {sm["settings"]["params"] or "defaults"}')
    lines.append(f'max level: {lev["max"]}; first DANGER: {_fmt_s(lev["first_danger_s"])}; final: {lev["final"]}')
    changes = lev['changes']
    shown = changes if limit_changes is None else changes[:limit_changes]
    lines.append(f'level changes ({len(changes)}):')
    for c in shown:
        why = '; '.join(c['reasons']) if c['reasons'] else ''
        lines.append(f'  {c["t_s"]:8.2f} s  {c["from"]:>12} -> {c["to"]:<12} {why}')
    if len(shown) < len(changes):
        lines.append(f'  ... {len(changes) - len(shown)} more in summary.txt')
    m = ex.get('min_static_margin_deg')
    if m:
        lines.append(f'minimum static margin: {m["value"]:.1f} deg at {m["t_s"]:.2f} s')
    r = ex.get('max_rops_energy_ratio')
    if r:
        lines.append(f'max expected ROPS energy: {r["value"]:.2f} x rating at {r["t_s"]:.2f} s')
    lines.append('inputs (messages = processed + rejected):')
    groups = [('bag', sm['counts'])]
    if sm.get('can'):
        groups.append(('can log', sm['can']['topics']))
    for _src, counts in groups:
        for topic, c in counts.items():
            if c['role'] == 'input':
                reasons = ', '.join(f'{k} {v}' for k, v in c['rejected_reasons'].items())
                line = f'  {topic:<20} {c["messages"]:7d} = {c["processed"]} + {c["rejected"]}'
                line += f' ({reasons})' if reasons else ''
                line += f'  [{c["source"]}]' if c['source'] != 'bag' else ''
                line += f'; {c["out_of_order"]} out of order' if c['out_of_order'] else ''
                lines.append(line)
    log_lines = (sm.get('can') or {}).get('log_lines')
    if log_lines and 'lines' in log_lines:
        parts = ('frames', 'error_frames', 'remote_frames', 'bad_lines', 'bad_timestamps', 'timestamp_outliers',
                 'other_lines')
        lines.append(f'CAN log lines: {log_lines["lines"]} = ' + ' + '.join(
            f'{log_lines.get(k, 0)} {k.replace("_", " ")}' for k in parts))
    passed = {k: c for k, c in sm['counts'].items() if c['role'] != 'input'}
    if passed:
        lines.append('passed through: ' + ', '.join(
            f'{k} {c["passed_through"]}' + (f' (as {c["written_as"]})' if c.get('written_as') else '')
            for k, c in passed.items()))
    ooo = sm['out_of_order']
    lines.append(f'out-of-order stamps: {ooo["count"]}' + ''.join(
        f'; {e["topic"]} #{e["index"]} steps {e["step_s"]:+.3f} s' for e in ooo['examples'][:3]))
    far = sm.get('stamps_far_from_receive_time') or {'count': 0, 'examples': []}
    if far['count']:
        lines.append(f'stamps far from their receive time (ordered by receive time): {far["count"]}' + ''.join(
            f'; {e["topic"]} {e["offset_s"]:+.3g} s' for e in far['examples'][:3]))
    fr = sm['filter_resets']
    lines.append(f'filter resets: {fr["total"]} (stamps backwards {fr["time_backwards"]}, gaps {fr["time_gap"]}, '
                 f'numerical {fr["numerical"]})')
    if sm['time_jumps']:
        lines.append(f'time jumps (ticks skipped): {len(sm["time_jumps"])}')
    if sm['blackbox']:
        lines.append('black boxes: ' + ', '.join(sm['blackbox']))
    return '\n'.join(lines) + '\n'


def write_summary(sm: dict, out_dir: Path) -> str:
    out_dir = Path(out_dir)
    (out_dir / 'summary.json').write_text(json.dumps(sm, indent=2, allow_nan=False) + '\n')
    text = summary_text(sm)
    (out_dir / 'summary.txt').write_text(text)
    return text
