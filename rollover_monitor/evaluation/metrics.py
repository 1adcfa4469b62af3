"""Warning-quality metrics of an alarm rule over labelled traces.

For a dangerous recording the alarm counts from ``SETTLE_S`` (start-up) to the roll: its first
onset gives the lead before the point of no return (PNR - alarm) and before the roll (roll -
alarm); a recording with no alarm before the roll is a miss, scored in the lead statistics as
an alarm at the roll. For a benign recording every alarm onset after ``SETTLE_S`` is a false
alarm; their number over the benign hours is the false-alarm rate. Statistics over the
dangerous recordings that are sensible before their PNR; the hidden ones are counted apart.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

SETTLE_S = 5.0


def onsets(t, alarm, start_s=SETTLE_S):
    """Times (s) at which the alarm rises, from ``start_s`` on (an alarm on at ``start_s`` rises there)."""
    keep = t >= start_s
    t, a = t[keep], alarm[keep]
    if not len(a):
        return np.array([])
    rise = a & ~np.r_[False, a[:-1]]
    return t[rise]


def first_alarm(t, alarm, until_s, start_s=SETTLE_S) -> float:
    keep = (t >= start_s) & (t <= until_s) & alarm
    idx = np.flatnonzero(keep)
    return float(t[idx[0]]) if len(idx) else math.inf


@dataclass
class Score:
    detected: int = 0                 # sensible dangerous warned before the roll
    before_pnr: int = 0               # ... and before the PNR
    dangerous: int = 0                # sensible dangerous
    hidden: int = 0                   # dangerous, not sensible before the PNR
    hidden_before_roll: int = 0
    hidden_lead_roll: list = field(default_factory=list)
    lead_pnr: list = field(default_factory=list)
    lead_roll: list = field(default_factory=list)
    false_alarms: int = 0
    benign_hours: float = 0.0
    per_recording: dict = field(default_factory=dict)

    @property
    def detection_rate(self):
        return self.detected / self.dangerous if self.dangerous else math.nan

    @property
    def share_before_pnr(self):
        return self.before_pnr / self.dangerous if self.dangerous else math.nan

    @property
    def fa_per_hour(self):
        return self.false_alarms / self.benign_hours if self.benign_hours else math.nan

    def stat(self, which, q):
        v = getattr(self, which)
        return float(np.percentile(v, q)) if v else math.nan

    def summary(self) -> dict:
        return {'detection_rate': self.detection_rate, 'share_before_pnr': self.share_before_pnr,
                'lead_pnr_median_s': self.stat('lead_pnr', 50), 'lead_pnr_p10_s': self.stat('lead_pnr', 10),
                'lead_roll_median_s': self.stat('lead_roll', 50), 'lead_roll_p10_s': self.stat('lead_roll', 10),
                'false_alarms_per_hour': self.fa_per_hour, 'false_alarms': self.false_alarms,
                'benign_hours': self.benign_hours, 'dangerous': self.dangerous, 'hidden': self.hidden,
                'hidden_warned_before_roll': self.hidden_before_roll}


def score(items, alarm_of) -> Score:
    """``items``: (label, trace) pairs; ``alarm_of(trace)`` -> boolean alarm per sample."""
    s = Score()
    for label, tr in items:
        alarm = alarm_of(tr)
        if not label.dangerous:
            n = len(onsets(tr.t_s, alarm))
            s.false_alarms += n
            s.benign_hours += max(label.duration_s - SETTLE_S, 0.0) / 3600.0
            s.per_recording[label.name] = {'false_alarms': n}
            continue
        t_a = first_alarm(tr.t_s, alarm, label.roll_time_s)
        t_eff = min(t_a, label.roll_time_s)
        rec = {'alarm_s': t_a, 'pnr_s': label.pnr_time_s, 'roll_s': label.roll_time_s}
        s.per_recording[label.name] = rec
        if not label.sensible_before_pnr:
            s.hidden += 1
            if math.isfinite(t_a):
                s.hidden_before_roll += 1
                s.hidden_lead_roll.append(label.roll_time_s - t_a)
            continue
        s.dangerous += 1
        if math.isfinite(t_a):
            s.detected += 1
        if t_a <= label.pnr_time_s:
            s.before_pnr += 1
        s.lead_pnr.append(label.pnr_time_s - t_eff)
        s.lead_roll.append(label.roll_time_s - t_eff)
    return s


def sweep(items, method) -> list:
    """[(threshold, Score)] over the method's thresholds."""
    return [(thr, score(items, lambda tr, thr=thr: method.alarm(tr, thr))) for thr in method.thresholds]


def operating_point(curve, max_fa_per_hour):
    """The most sensitive threshold whose false-alarm rate stays within ``max_fa_per_hour``
    (ties: the larger median lead before the PNR); None if none does."""
    ok = [(thr, sc) for thr, sc in curve if sc.fa_per_hour <= max_fa_per_hour]
    if not ok:
        return None
    return max(ok, key=lambda p: (np.nan_to_num(p[1].stat('lead_pnr', 50), nan=-1e9), p[1].detected))
