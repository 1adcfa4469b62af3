"""Errors of the estimation package.

The filter's update methods never raise on bad *data* (they reject and count it); these
errors are for bad *configuration*, raised when a ``FilterConfig`` or a mount rotation is
built.  They carry the name of the field they concern.
"""
from __future__ import annotations

from rollover_monitor.errors import RolloverMonitorError


class EstimationError(RolloverMonitorError):
    """Base class of all rollover_monitor estimation errors."""


class ConfigError(EstimationError, ValueError):
    """A ``FilterConfig`` field (or a mount rotation) has an unusable value."""

    def __init__(self, message: str, *, field: str | None = None) -> None:
        super().__init__(f'{field}: {message}' if field else message)
        self.field = field
