"""The comparison table: each method's curve on the tune half, its operating point chosen there at
the false-alarm budget, and its figures at that threshold on the held-out (test) half."""
from __future__ import annotations

import math

from rollover_monitor.evaluation.metrics import operating_point, score, sweep

COLUMNS = ('method', 'threshold', 'detection', 'before PNR', 'lead PNR median (s)', 'lead PNR p10 (s)',
           'lead roll median (s)', 'lead roll p10 (s)', 'false alarms / h', 'hidden warned before roll')


def evaluate(items, methods, max_fa_per_hour: float = 0.5) -> dict:
    tune = [(lb, tr) for lb, tr in items if lb.half == 'tune']
    test = [(lb, tr) for lb, tr in items if lb.half == 'test'] or items
    tune = tune or test
    out = {'max_false_alarms_per_hour': max_fa_per_hour, 'methods': {}}
    for m in methods:
        curve_tune = sweep(tune, m)
        curve_test = sweep(test, m)
        op = operating_point(curve_tune, max_fa_per_hour)
        entry = {'label': m.label, 'unit': m.unit, 'describe': None,
                 'curve_test': [(thr, sc.summary()) for thr, sc in curve_test],
                 'curve_tune': [(thr, sc.summary()) for thr, sc in curve_tune]}
        if op is not None:
            thr = op[0]
            test_score = score(test, lambda tr, thr=thr: m.alarm(tr, thr))
            entry.update(threshold=thr, describe=m.describe(thr), tune=op[1].summary(), test=test_score.summary(),
                         per_recording=test_score.per_recording)
        out['methods'][m.name] = entry
    return out


def _f(v, fmt='{:.2f}'):
    return '–' if v is None or (isinstance(v, float) and math.isnan(v)) else fmt.format(v)


def table_rows(result) -> list:
    rows = []
    for name, e in result['methods'].items():
        t = e.get('test')
        if t is None:
            rows.append([name, 'none within budget'] + ['–'] * (len(COLUMNS) - 2))
            continue
        rows.append([name, e['describe'], f"{t['detection_rate']:.0%}",
                     f"{t['share_before_pnr']:.0%}", _f(t['lead_pnr_median_s']), _f(t['lead_pnr_p10_s']),
                     _f(t['lead_roll_median_s']), _f(t['lead_roll_p10_s']),
                     f"{t['false_alarms_per_hour']:.2f} ({t['false_alarms']} in {t['benign_hours']:.2f} h)",
                     f"{t['hidden_warned_before_roll']}/{t['hidden']}"])
    return rows


def markdown(result) -> str:
    rows = table_rows(result)
    lines = ['| ' + ' | '.join(COLUMNS) + ' |', '|' + '---|' * len(COLUMNS)]
    lines += ['| ' + ' | '.join(r) + ' |' for r in rows]
    return '\n'.join(lines)


def at_budgets(items, methods, budgets) -> dict:
    """For each false-alarm budget (per benign hour): every method's operating point chosen on the
    tune half, and its median lead before the PNR and false-alarm rate on the test half."""
    tune = [(lb, tr) for lb, tr in items if lb.half == 'tune']
    test = [(lb, tr) for lb, tr in items if lb.half == 'test'] or items
    tune = tune or test
    curves = {m.name: sweep(tune, m) for m in methods}
    out = {}
    for b in budgets:
        row = {}
        for m in methods:
            op = operating_point(curves[m.name], b)
            if op is None:
                row[m.name] = None
                continue
            sc = score(test, lambda tr, thr=op[0]: m.alarm(tr, thr))
            row[m.name] = {'threshold': m.describe(op[0]), 'lead_pnr_median_s': sc.stat('lead_pnr', 50),
                           'false_alarms_per_hour': sc.fa_per_hour, 'before_pnr': sc.share_before_pnr}
        out[b] = row
    return out


def budgets_markdown(table) -> str:
    names = list(next(iter(table.values())))
    lines = ['| budget (false alarms / h, tune half) | ' + ' | '.join(names) + ' |', '|' + '---|' * (len(names) + 1)]
    for b, row in table.items():
        cells = []
        for n in names:
            e = row[n]
            cells.append('–' if e is None else
                         f"{_f(e['lead_pnr_median_s'])} s ({e['false_alarms_per_hour']:.1f}/h, {e['before_pnr']:.0%})")
        lines.append(f'| ≤ {b:g} | ' + ' | '.join(cells) + ' |')
    return '\n'.join(lines)
