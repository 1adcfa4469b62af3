"""Errors of the recordings package: bags and CAN logs that cannot be read, written or used.

Each error carries the path and, where it concerns one, the topic. The CLI prints them as one
line and exits with code 2 (``rollover_monitor.cli``).
"""
from __future__ import annotations

from rollover_monitor.errors import RolloverMonitorError


class RecordingError(RolloverMonitorError):
    """A recording (bag or CAN log) cannot be opened, read, written or used."""

    def __init__(self, message: str, *, path=None, topic: str | None = None) -> None:
        super().__init__(message)
        self.path = None if path is None else str(path)
        self.topic = topic


class BagOpenError(RecordingError):
    """The bag does not exist, is not a rosbag2 bag, or its storage cannot be opened."""


class DamagedRecordingError(RecordingError):
    """The recording is truncated or corrupt; everything before the damage was read.

    ``messages_read`` counts the messages delivered before the damage, ``offset`` is the byte
    offset in the storage file where reading stopped (None if unknown).
    """

    def __init__(self, message: str, *, path=None, messages_read: int = 0, offset: int | None = None) -> None:
        super().__init__(message, path=path)
        self.messages_read = messages_read
        self.offset = offset


class MissingTopicError(RecordingError):
    """A topic the replay needs is not in the recording; ``present`` lists what is there."""

    def __init__(self, message: str, *, path=None, topic: str | None = None, present: dict | None = None) -> None:
        super().__init__(message, path=path, topic=topic)
        self.present = dict(present or {})


class TopicTypeError(RecordingError):
    """An input topic carries a message type the monitor does not read."""


class RemapError(RecordingError):
    """A --remap rule is not of the form /old=/new."""


class BagWriteError(RecordingError):
    """An output bag cannot be created or written."""
