"""Report figures of one replayed recording: roll and slope, margins, time to rollover, expected
ROPS energy, warning levels. Every panel is shaded by the warning level in force, so a reader
sees at a glance when and why the monitor warned.

Input: a series object with equal-length arrays (``t_ns``, ``level``, ``roll_deg``, ``tilt_deg``,
``static_margin_deg``, ``energy_margin_j``, ``time_to_rollover_s``, ``rops_energy_ratio``, ...),
e.g. ``rollover_monitor.recordings.replay.Series``. Long recordings are drawn as a min/max
envelope (at most ``MAX_POINTS`` per line: two points per bucket, more buckets than an axis has
pixel columns) so extremes are never lost, and the level as its change points.

Drawing cost is part of every replay: the layout is fixed (margins in inches, no tight-layout
pass) and the PNGs are written with fast zlib compression.
"""
from __future__ import annotations

import warnings
from pathlib import Path

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from rollover_monitor.plots.report_files import report_paths  # noqa: E402

MAX_POINTS = 4000      # 2000 buckets: more than the ~1200 pixel columns of an 11-12 inch axis at DPI
TTR_AXIS_MAX_S = 6.0
LEVEL_NAMES = ('OK', 'CAUTION', 'WARNING', 'DANGER', 'SENSOR FAULT')
LEVEL_COLOURS = ('#d9f0d3', '#fff3b0', '#ffc785', '#f4a3a3', '#d0d0d0')
LEVEL_LINE = ('#2e7d32', '#c9a300', '#e07000', '#c62828', '#606060')
DPI = 110
PNG_OPTIONS = {'compress_level': 1}   # zlib level 1: a few times faster than the default, files ~1.5x
# fixed margins (inches): room for the level names and the two-line y labels on the left and the threshold names on the right
_LEFT_IN, _RIGHT_IN, _BOTTOM_IN, _TOP_IN = 1.3, 0.85, 0.55, 0.75


def _arr(x):
    return np.asarray(x, dtype=float)


def _decimate(t, y, max_points=MAX_POINTS):
    """Min/max envelope of (t, y) with at most ~max_points points."""
    n = len(t)
    if n <= max_points:
        return t, y
    k = int(np.ceil(n / (max_points / 2)))
    m = n // k
    tt = t[:m * k].reshape(m, k)
    yy = y[:m * k].reshape(m, k)
    with warnings.catch_warnings():
        warnings.simplefilter('ignore', RuntimeWarning)
        ymin, ymax = np.nanmin(yy, axis=1), np.nanmax(yy, axis=1)
    tc = tt[:, 0]
    tout = np.repeat(tc, 2)
    yout = np.empty(2 * m)
    yout[0::2], yout[1::2] = ymin, ymax
    if m * k < n:
        tout = np.concatenate([tout, t[m * k:]])
        yout = np.concatenate([yout, y[m * k:]])
    return tout, yout


def _spans(t, level):
    """(t_start, t_end, level) of constant-level stretches."""
    if len(t) == 0:
        return []
    cut = np.flatnonzero(np.diff(level)) + 1
    starts = np.concatenate([[0], cut])
    ends = np.concatenate([cut, [len(t) - 1]])
    return [(t[a], t[b], int(level[a])) for a, b in zip(starts, ends)]


def _shade(ax, spans):
    if len(spans) > 3000:       # a flickering level: shading would be noise
        return
    for a, b, lv in spans:
        if lv != 0 and b > a:
            ax.axvspan(a, b, color=LEVEL_COLOURS[lv], lw=0, zorder=0)


def _level_legend(fig, levels_present):
    handles = [Patch(color=LEVEL_COLOURS[i], label=LEVEL_NAMES[i]) for i in range(5) if i in levels_present and i]
    if handles:
        fig.legend(handles=handles, loc='upper right', ncol=len(handles), fontsize=8, frameon=False,
                   title='background: level in force', title_fontsize=8)


class _Data:
    def __init__(self, series, t0_ns, can, accel):
        self.t0 = float(t0_ns if t0_ns is not None else (series.t_ns[0] if len(series.t_ns) else 0.0))
        self.t = (_arr(series.t_ns) - self.t0) * 1e-9
        self.level = np.asarray(series.level, dtype=int)
        self.s = series
        self.spans = _spans(self.t, self.level)
        self.can = None if can is None or len(can[0]) == 0 else ((_arr(can[0]) - self.t0) * 1e-9, _arr(can[1]))
        self.accel = None if accel is None or len(accel[0]) == 0 else ((_arr(accel[0]) - self.t0) * 1e-9,
                                                                       _arr(accel[1]))

    def line(self, ax, name_or_values, t=None, **kw):
        y = _arr(getattr(self.s, name_or_values)) if isinstance(name_or_values, str) else _arr(name_or_values)
        tt, yy = _decimate(self.t if t is None else t, y)
        ax.plot(tt, yy, **kw)


def _panel_roll(d, ax):
    if d.accel is not None:
        tt, yy = _decimate(*d.accel)
        ax.plot(tt, yy, color='#9e9e9e', lw=0.5, label='accelerometer roll atan2(f_y, f_z)')
    if d.can is not None:
        ax.plot(d.can[0], d.can[1], '.', color='#1565c0', ms=2.5, label='CAN slope sensor roll')
    d.line(ax, 'roll_deg', color='k', lw=1.2, label='estimated roll')
    d.line(ax, 'tilt_deg', color='#c62828', lw=0.9, ls='--', label='effective tilt (gravity + turn)')
    ref = [_arr(d.s.roll_deg), _arr(d.s.tilt_deg)] + ([d.can[1]] if d.can is not None else [])
    ref = np.concatenate([r[np.isfinite(r)] for r in ref]) if ref else np.zeros(0)
    if ref.size:    # the accelerometer roll swings wildly in bumps and impacts: keep the axis on the estimate
        lo, hi = float(ref.min()), float(ref.max())
        pad = max(5.0, 0.1 * (hi - lo))
        ax.set_ylim(lo - pad, hi + pad)
    ax.set_ylabel('roll (deg)\n+ right side down')
    ax.legend(fontsize=7, loc='upper left', ncol=2)


def _panel_margin(d, ax, th):
    d.line(ax, 'static_margin_deg', color='k', lw=1.1, label='static margin')
    for val, name, i in ((th.caution_margin_deg, 'caution', 1), (th.warning_margin_deg, 'warning', 2),
                         (th.danger_margin_deg, 'danger', 3)):
        ax.axhline(val, color=LEVEL_LINE[i], lw=0.8, ls=':')
        ax.text(1.002, val, f'{name} {val:g}', transform=ax.get_yaxis_transform(), fontsize=7,
                color=LEVEL_LINE[i], va='center')
    y = _arr(d.s.static_margin_deg)
    fin = y[np.isfinite(y)]
    if fin.size:
        ax.set_ylim(max(min(fin.min(), 0.0) - 2, -30), max(fin.max(), th.caution_margin_deg) + 3)
    ax.set_ylabel('static margin\nto tip (deg)')


def _panel_energy(d, ax):
    d.line(ax, 'energy_margin_j', color='#4a148c', lw=1.0)
    ax.axhline(0, color=LEVEL_LINE[3], lw=0.8, ls=':')
    ax.set_ylabel('energy margin (J)\nbarrier - KE')


def _panel_ttr(d, ax, th):
    y = _arr(d.s.time_to_rollover_s)
    y = np.where(np.isfinite(y), y, np.nan)
    d.line(ax, y, color='k', lw=1.1)
    for val, name, i in ((th.caution_ttr_s, 'caution', 1), (th.warning_ttr_s, 'warning', 2),
                         (th.danger_ttr_s, 'danger', 3)):
        ax.axhline(val, color=LEVEL_LINE[i], lw=0.8, ls=':')
        ax.text(1.002, val, f'{name} {val:g} s', transform=ax.get_yaxis_transform(), fontsize=7,
                color=LEVEL_LINE[i], va='center')
    ax.set_ylim(0, TTR_AXIS_MAX_S)
    ax.set_ylabel('time to\nrollover (s)')
    ax.text(0.005, 0.93, 'blank = not heading for a tip', transform=ax.transAxes, fontsize=7, va='top',
            color='#555555')


def _panel_rops(d, ax, rating):
    d.line(ax, 'rops_energy_ratio', color='#00695c', lw=1.1)
    ax.axhline(1.0, color=LEVEL_LINE[3], lw=0.8, ls=':')
    ax.text(1.002, 1.0, 'rating', transform=ax.get_yaxis_transform(), fontsize=7, color=LEVEL_LINE[3], va='center')
    ax.set_ylabel('expected ROPS\nenergy / rating')
    ax.set_title(f'ROPS rating {rating:.0f} J (OECD Code 6)', fontsize=8, loc='right')


def _level_steps(t, level):
    """The level as (t, level) at its change points (plus the last sample): the same step line."""
    if len(t) == 0:
        return t, level
    keep = np.concatenate([[0], np.flatnonzero(np.diff(level)) + 1, [len(t) - 1]])
    return t[keep], level[keep]


def _panel_levels(d, ax):
    if len(d.t):
        ax.step(*_level_steps(d.t, d.level), where='post', color='k', lw=1.2)
    ax.set_yticks(range(5))
    ax.set_yticklabels(LEVEL_NAMES, fontsize=8)
    ax.set_ylim(-0.5, 4.5)
    ax.set_ylabel('level')


def _finish(fig, axes, d, path, title):
    for ax in axes:
        _shade(ax, d.spans)
        ax.grid(alpha=0.3)
        ax.margins(x=0)
    axes[-1].set_xlabel('recording time (s)')
    _level_legend(fig, set(int(x) for x in np.unique(d.level)) if len(d.level) else set())
    fig.suptitle(title, x=0.01, ha='left', fontsize=10)
    w, h = fig.get_size_inches()
    fig.subplots_adjust(left=_LEFT_IN / w, right=1 - _RIGHT_IN / w, bottom=_BOTTOM_IN / h, top=1 - _TOP_IN / h,
                        hspace=0.25 if len(axes) > 2 else 0.15)
    fig.savefig(path, dpi=DPI, pil_kwargs=PNG_OPTIONS)
    plt.close(fig)


def _fig_overview(d, th, rating):
    fig, axes = plt.subplots(5, 1, figsize=(12, 12), sharex=True, height_ratios=(1.3, 1, 1, 0.8, 0.8))
    _panel_roll(d, axes[0])
    _panel_margin(d, axes[1], th)
    _panel_ttr(d, axes[2], th)
    _panel_rops(d, axes[3], rating)
    _panel_levels(d, axes[4])
    return fig, axes, 'overview'


def _fig_roll_slope(d, th, rating):
    fig, ax = plt.subplots(1, 1, figsize=(11, 4.5))
    _panel_roll(d, ax)
    return fig, [ax], 'roll and slope'


def _fig_margins(d, th, rating):
    fig, axes = plt.subplots(2, 1, figsize=(11, 6.5), sharex=True)
    _panel_margin(d, axes[0], th)
    _panel_energy(d, axes[1])
    return fig, axes, 'margins'


def _fig_time_to_rollover(d, th, rating):
    fig, ax = plt.subplots(1, 1, figsize=(11, 4))
    _panel_ttr(d, ax, th)
    return fig, [ax], 'time to rollover'


def _fig_rops_energy(d, th, rating):
    fig, ax = plt.subplots(1, 1, figsize=(11, 4))
    _panel_rops(d, ax, rating)
    return fig, [ax], 'expected ROPS energy'


def _fig_levels(d, th, rating):
    fig, ax = plt.subplots(1, 1, figsize=(11, 3.5))
    _panel_levels(d, ax)
    return fig, [ax], 'warning levels'


#: the report's figures in report order: file name -> drawing function
FIGURES = {
    'overview.png': _fig_overview,
    'roll_slope.png': _fig_roll_slope,
    'margins.png': _fig_margins,
    'time_to_rollover.png': _fig_time_to_rollover,
    'rops_energy.png': _fig_rops_energy,
    'levels.png': _fig_levels,
}


def plot_report(series, report_dir, thresholds, rops_rating, t0_ns=None, title='', can=None, accel=None,
                names=None) -> list:
    """Write the report PNGs into `report_dir`; returns their paths (overview first).

    `names`: draw only these figures (file names of :data:`FIGURES`; default all). Each figure
    depends only on the arguments, so the figures can be drawn by separate calls (or processes)
    and give the same files as one call.
    """
    report_dir = Path(report_dir)
    if names is not None:
        unknown = sorted(set(names) - set(FIGURES))
        if unknown:
            raise ValueError(f'unknown report figures {unknown}; known: {list(FIGURES)}')
    report_dir.mkdir(parents=True, exist_ok=True)
    d = _Data(series, t0_ns, can, accel)
    paths = report_paths(report_dir, names)
    for path in paths:
        fig, axes, what = FIGURES[path.name](d, thresholds, rops_rating)
        _finish(fig, axes, d, path, f'{title} - {what}')
    return paths
