"""The files of a replay's report, in report order, without importing matplotlib (a process that
only names the figures, such as the replay when a helper process draws them, does not load it)."""
from __future__ import annotations

from pathlib import Path

#: the report's PNG files, overview first (``plots.recording.FIGURES`` draws each)
FIGURE_NAMES = ('overview.png', 'roll_slope.png', 'margins.png', 'time_to_rollover.png', 'rops_energy.png',
                'levels.png')


def report_paths(report_dir, names=None) -> list:
    """The paths ``plot_report`` writes for `names` (default: every figure), in report order."""
    return [Path(report_dir) / n for n in FIGURE_NAMES if names is None or n in names]
