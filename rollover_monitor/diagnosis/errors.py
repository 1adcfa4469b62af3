"""Errors of the diagnosis: a recording that cannot be diagnosed, with the reason in one line."""
from rollover_monitor.errors import RolloverMonitorError


class RecordingError(RolloverMonitorError):
    """The recording is unusable for a diagnosis (columns, NaN runs, too short, no event, saturation)."""
