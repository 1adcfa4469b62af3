"""Raw CAN logs beside a bag: candump ``.log`` and Vector ``.asc`` (``logfiles``), others through python-can.

``can_msgs`` cannot be published from rclpy here, so raw CAN is kept as a candump ``.log``
(``(1700000000.123456) can0 0CF02980#...``, microsecond stamps, absolute) or a Vector ``.asc``
(relative microsecond times after a "Begin Triggerblock" date, UTC, plus a comment with the exact
start in ns, so that the absolute stamps read back to the microsecond on any machine). Both are
written and read line by line by :mod:`rollover_monitor.canbus.logfiles` (bad lines counted and
skipped). Any other suffix python-can writes (``.blf``, ``.csv``, ``.trc``...) goes through
``can.Logger`` / ``can.LogReader``.
"""
from __future__ import annotations

import os
import threading
from pathlib import Path
from typing import Iterable, Iterator

import can

from rollover_monitor.can.errors import CanSourceError
from rollover_monitor.canbus import logfiles
from rollover_monitor.canbus.reader import CanFrame, CanFrameSource

__all__ = ['CanLogWriter', 'LogFrames', 'read_log', 'write_log']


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
        self._kind = logfiles.suffix_kind(self.path)
        self._fh = None
        self._asc = None
        self._logger = None
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            if self._kind is not None:
                self._fh = logfiles.open_text_writer(self.path)
                if self._kind == 'asc':
                    self._asc = logfiles.AscWriter(self._fh)
            else:
                self._logger = can.Logger(str(self.path))
        except Exception as exc:  # noqa: BLE001 - ValueError for an unknown suffix, OSError
            raise CanSourceError(f'cannot write CAN log {self.path}: {type(exc).__name__}: {exc}',
                                 path=str(self.path)) from exc

    def write(self, stamp_ns: int, arbitration_id: int, data: bytes,
              is_extended: bool = True) -> None:
        """Log one data frame stamped ``stamp_ns`` (ns since the epoch, or since any origin)."""
        frame = (int(stamp_ns), int(arbitration_id), bytes(data), bool(is_extended))
        if not 0 <= frame[1] <= (0x1FFFFFFF if frame[3] else 0x7FF) or len(frame[2]) > 8:
            raise CanSourceError(f'cannot write CAN log {self.path}: id 0x{frame[1]:X} / {len(frame[2])} bytes is not '
                                 f'a classic CAN {"29" if frame[3] else "11"}-bit frame', path=str(self.path))
        with self._lock:
            if self._closed:
                raise CanSourceError(f'CAN log {self.path} is closed', path=str(self.path))
            try:
                if self._asc is not None:
                    self._asc.write(frame)
                elif self._fh is not None:
                    logfiles.write_candump_line(self._fh, frame, self.channel)
                else:
                    self._logger.on_message_received(can.Message(
                        timestamp=stamp_ns / 1e9, arbitration_id=frame[1], data=frame[2],
                        is_extended_id=frame[3], channel=self.channel))
            except (ValueError, OSError) as exc:
                raise CanSourceError(f'cannot write CAN log {self.path}: {exc}', path=str(self.path)) from exc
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
            if self._fh is not None:
                if self._asc is not None:
                    self._asc.close()
                self._fh.close()
            else:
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


class LogFrames:
    """Frames of a CAN log in file order, as fast as possible; ``counters`` fills while iterating
    (lines, frames, error / remote frames, bad lines and timestamps: see ``logfiles``)."""

    def __init__(self, path: str | os.PathLike, *, asc_relative: bool = False) -> None:
        self.path = Path(path)
        self.asc_relative = asc_relative
        self.counters: dict[str, int] = {}
        self._source = CanFrameSource.from_log(path, asc_relative=asc_relative)   # opens now: errors here
        self.counters = self._source.counters

    def __iter__(self) -> Iterator[CanFrame]:
        with self._source as source:
            yield from source


def read_log(path: str | os.PathLike, *, asc_relative: bool = False) -> LogFrames:
    """Frames of a CAN log in file order (an iterable with ``.counters``; see :class:`LogFrames`)."""
    return LogFrames(path, asc_relative=asc_relative)
