"""Errors of the CAN layers (decoding here, bus/log access in ``rollover_monitor.canbus``).

The decoder itself never raises on a bad frame (it counts it); these errors are for
configuration problems (a missing or broken DBC), for values that cannot be encoded, and
for CAN sources that cannot be opened. They carry the object they concern.
"""


from rollover_monitor.errors import RolloverMonitorError


class CanError(RolloverMonitorError):
    """Base class of all rollover_monitor CAN errors."""


class CanDecodeError(CanError):
    """The decoder cannot be built: DBC missing, unreadable or lacking a needed message/signal."""

    def __init__(self, message: str, *, path: str | None = None) -> None:
        super().__init__(message)
        self.path = path


class CanEncodeError(CanError, ValueError):
    """A value cannot be put into a J1939 frame (out of the signal's valid range, bad address)."""

    def __init__(self, message: str, *, signal: str | None = None) -> None:
        super().__init__(message)
        self.signal = signal


class CanSourceError(CanError):
    """A CAN bus or CAN log cannot be opened or read.

    Defined here (no python-can import) so that pipelines can catch it without importing the
    bus shell; raised by ``rollover_monitor.canbus``.
    """

    def __init__(self, message: str, *, interface: str | None = None,
                 channel: str | None = None, path: str | None = None) -> None:
        super().__init__(message)
        self.interface = interface
        self.channel = channel
        self.path = path
