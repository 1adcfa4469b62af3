"""Raw CAN logs beside a bag: write with ``can.Logger``, read back with ``can.LogReader``.

``can_msgs`` cannot be published from rclpy here, so raw CAN is kept as a candump ``.log``
(``(1700000000.123456) can0 0CF02980#...``, microsecond stamps, absolute) or a Vector ``.asc``
(relative microsecond times after a "Begin Triggerblock" date with millisecond resolution;
:class:`CanLogWriter` starts the measurement on a whole millisecond so that the absolute stamps
read back exactly).
Any other suffix python-can writes (``.blf``, ``.csv``, ``.trc``...) also works.
"""
from __future__ import annotations

import os
import threading
from pathlib import Path
from typing import Iterable, Iterator

import can

from rollover_monitor.can.errors import CanSourceError
from rollover_monitor.canbus.reader import CanFrame, CanFrameSource

__all__ = ['CanLogWriter', 'read_log', 'write_log']


class CanLogWriter:
    """Append frames to a CAN log through ``can.Logger`` (thread-safe).

    :meth:`write` has the signature of a :class:`CanFrameSource` callback, so a writer can be
    fed directly by a live source. The file is overwritten if it exists.
    """

    def __init__(self, path: str | os.PathLike, *, channel: str = 'can0') -> None:
        """Create the log (parent directories too); raises :class:`CanSourceError` on failure."""
        self.path = Path(path)
        self.channel = channel
        self.frames_written = 0
        self._lock = threading.Lock()
        self._closed = False
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._logger = can.Logger(str(self.path))
        except Exception as exc:  # noqa: BLE001 - ValueError for an unknown suffix, OSError
            raise CanSourceError(f'cannot write CAN log {self.path}: {type(exc).__name__}: {exc}',
                                 path=str(self.path)) from exc

    def write(self, stamp_ns: int, arbitration_id: int, data: bytes,
              is_extended: bool = True) -> None:
        """Log one data frame stamped ``stamp_ns`` (ns since the epoch, or since any origin)."""
        msg = can.Message(timestamp=stamp_ns / 1e9, arbitration_id=int(arbitration_id),
                          data=bytes(data), is_extended_id=bool(is_extended),
                          channel=self.channel)
        with self._lock:
            if self._closed:
                raise CanSourceError(f'CAN log {self.path} is closed', path=str(self.path))
            if self.frames_written == 0 and isinstance(self._logger, can.ASCWriter):
                # The "Begin Triggerblock" date has millisecond resolution: start the
                # measurement on the millisecond at or before the first frame, so that
                # base + relative time gives the absolute stamps back to the microsecond.
                self._logger.log_event('Start of measurement', (stamp_ns // 1_000_000) / 1e3)
            self._logger.on_message_received(msg)
            self.frames_written += 1

    def write_frame(self, frame: CanFrame | tuple[int, int, bytes, bool]) -> None:
        """Log a :class:`CanFrame` or an equivalent tuple."""
        self.write(*frame)

    def close(self) -> None:
        """Flush and close the file. Safe to call twice."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            self._logger.stop()

    def __enter__(self) -> 'CanLogWriter':
        """Context manager: closes on exit."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Close the log."""
        self.close()


def write_log(path: str | os.PathLike,
              frames: Iterable[CanFrame | tuple[int, int, bytes, bool]], *,
              channel: str = 'can0') -> int:
    """Write ``frames`` to ``path`` (format from the suffix); returns how many were written."""
    with CanLogWriter(path, channel=channel) as writer:
        for frame in frames:
            writer.write_frame(frame)
        return writer.frames_written


def read_log(path: str | os.PathLike, *, asc_relative: bool = False) -> Iterator[CanFrame]:
    """Frames of a CAN log in file order, as fast as possible (see :class:`CanFrameSource`)."""
    with CanFrameSource.from_log(path, asc_relative=asc_relative) as source:
        yield from source
