"""Frames from a live CAN bus or a CAN log file, through python-can.

This is the thin shell around python-can: it opens a bus (``can.Bus``: socketcan, virtual, ...)
or a log (``can.LogReader``: candump ``.log``, Vector ``.asc``, ...), drops error and remote
frames, and hands plain ``(stamp_ns, arbitration_id, data, is_extended)`` tuples on, either to a
callback from a background thread (:meth:`CanFrameSource.start`, for the live node) or as an
iterator (offline replay). Decoding is ``rollover_monitor.can``'s job.

Stamps: live buses give python-can's ``msg.timestamp`` (seconds; kernel/hardware receive time
for socketcan, send time for the virtual bus) converted to ns; logs give the log's own stamps,
rounded to the microsecond they are written with. For ``.asc`` files python-can turns the
relative times into absolute ones with the "Begin Triggerblock" date, which has millisecond
resolution: intervals are exact to 1 us, the absolute base only to 1 ms (``asc_relative=True``
gives the times relative to the start of the measurement instead).
"""
from __future__ import annotations

import logging
import os
import threading
import time
from pathlib import Path
from typing import Any, Callable, Iterator

import can

from rollover_monitor.can.errors import CanSourceError
from rollover_monitor.canbus import logfiles
from rollover_monitor.canbus.logfiles import CanFrame

__all__ = ['CanFrame', 'CanFrameSource', 'CanSourceError', 'FrameCallback']

_LOG = logging.getLogger(__name__)


FrameCallback = Callable[[int, int, bytes, bool], Any]

#: Counter names of :attr:`CanFrameSource.counters` (a log adds the line counters of ``logfiles``).
SOURCE_COUNTER_NAMES = ('frames', 'error_frames', 'remote_frames', 'callback_errors')


def _stamp_ns_live(timestamp: float | None) -> int:
    if not timestamp:
        return time.time_ns()
    return int(round(timestamp * 1e9))


def _stamp_ns_log(timestamp: float | None) -> int:
    # Log files store microseconds; rounding there first makes the ns stamp exact.
    return int(round((timestamp or 0.0) * 1e6)) * 1000


class CanFrameSource:
    """A live CAN bus or a CAN log, read frame by frame.

    Build with :meth:`from_bus` / :meth:`from_log` (or the keyword constructor). Then either
    iterate (``for frame in source``: blocks on a live bus until :meth:`close`; ends at the end of
    a log) or call :meth:`start` with a callback, which runs in a daemon thread. Error frames and
    remote frames are skipped and counted in :attr:`counters`.

    Log replay: ``realtime=False`` (default) yields as fast as possible; ``realtime=True``
    reproduces the recorded gaps like ``can.MessageSync`` (scaled by ``rate``, silences longer
    than ``max_gap_s`` shortened to it), but with an interruptible wait so :meth:`close` returns
    at once.
    """

    def __init__(self, *, interface: str | None = None, channel: str | int | None = None,
                 path: str | os.PathLike | None = None, bitrate: int | None = None,
                 realtime: bool = False, rate: float = 1.0, max_gap_s: float = 5.0,
                 asc_relative: bool = False, recv_timeout_s: float = 0.05,
                 **bus_kwargs: Any) -> None:
        """Open a bus (``interface`` + ``channel``) or a log (``path``); see the class doc.

        Raises :class:`CanSourceError` naming the interface/channel or path when it cannot open.
        """
        if (path is None) == (interface is None):
            raise CanSourceError('give either interface (+ channel) for a live bus or path for a '
                                 'log file', interface=interface, channel=_str(channel),
                                 path=_str(path))
        if rate <= 0:
            raise ValueError(f'rate must be > 0, got {rate}')
        self.interface = interface
        self.channel = channel
        self.path = Path(path) if path is not None else None
        self.realtime = realtime
        self.rate = float(rate)
        self.max_gap_s = float(max_gap_s)
        self.recv_timeout_s = float(recv_timeout_s)
        self.counters: dict[str, int] = dict.fromkeys(SOURCE_COUNTER_NAMES, 0)
        #: The exception that ended the background thread, if any.
        self.error: BaseException | None = None
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._closed = False
        self._bus: can.BusABC | None = None
        self._reader: Any = None
        self._own_format: str | None = None
        self._asc_relative = False
        if self.path is not None:
            self._open_log(asc_relative)
        else:
            self._open_bus(bitrate, bus_kwargs)

    # -- construction ------------------------------------------------------------------------
    @classmethod
    def from_bus(cls, interface: str, channel: str | int | None = None, *,
                 bitrate: int | None = None, **kwargs: Any) -> 'CanFrameSource':
        """Open a live bus, e.g. ``from_bus('socketcan', 'can0')`` or ``('virtual', 'test')``."""
        return cls(interface=interface, channel=channel, bitrate=bitrate, **kwargs)

    @classmethod
    def from_log(cls, path: str | os.PathLike, *, realtime: bool = False, rate: float = 1.0,
                 **kwargs: Any) -> 'CanFrameSource':
        """Open a log file (``.log`` candump, ``.asc``, or any suffix ``can.LogReader`` reads)."""
        return cls(path=path, realtime=realtime, rate=rate, **kwargs)

    def _open_bus(self, bitrate: int | None, bus_kwargs: dict[str, Any]) -> None:
        kwargs = dict(bus_kwargs)
        if bitrate is not None:
            kwargs['bitrate'] = bitrate
        kwargs.setdefault('receive_own_messages', False)
        try:
            self._bus = can.Bus(interface=self.interface, channel=self.channel, **kwargs)
        except Exception as exc:  # noqa: BLE001 - CanError, OSError, ValueError, ImportError...
            raise CanSourceError(
                f'cannot open CAN bus interface={self.interface!r} channel={self.channel!r}: '
                f'{type(exc).__name__}: {exc}', interface=self.interface,
                channel=_str(self.channel)) from exc

    def _open_log(self, asc_relative: bool) -> None:
        path = self.path
        assert path is not None
        if not path.is_file():
            raise CanSourceError(f'CAN log not found: {path}', path=str(path))
        self._own_format = logfiles.suffix_kind(path)
        if self._own_format is not None:
            # candump .log and .asc: streamed here, bad lines skipped and counted (logfiles)
            try:
                with open(path, 'rb'):
                    pass
            except OSError as exc:
                raise CanSourceError(f'cannot open CAN log {path}: {exc.strerror or exc}', path=str(path)) from exc
            self.counters.update(logfiles.new_counters())
            self._asc_relative = asc_relative
            return
        kwargs: dict[str, Any] = {}
        if path.suffix.lower() == '.asc':
            kwargs['relative_timestamp'] = asc_relative
        try:
            self._reader = can.LogReader(str(path), **kwargs)
        except Exception as exc:  # noqa: BLE001 - ValueError (suffix), OSError, parse errors
            raise CanSourceError(f'cannot open CAN log {path}: {type(exc).__name__}: {exc}',
                                 path=str(path)) from exc

    # -- properties ----------------------------------------------------------------------------
    @property
    def is_live(self) -> bool:
        """True for a bus, False for a log file."""
        return self._bus is not None

    @property
    def description(self) -> str:
        """Human-readable origin, e.g. ``socketcan:can0`` or the log path."""
        if self.path is not None:
            return str(self.path)
        return f'{self.interface}:{self.channel}'

    @property
    def running(self) -> bool:
        """True while the background thread of :meth:`start` runs."""
        return self._thread is not None and self._thread.is_alive()

    # -- reading -------------------------------------------------------------------------------
    def _convert(self, msg: can.Message, live: bool) -> CanFrame | None:
        if msg.is_error_frame:
            self.counters['error_frames'] += 1
            return None
        if msg.is_remote_frame:
            self.counters['remote_frames'] += 1
            return None
        self.counters['frames'] += 1
        stamp = _stamp_ns_live(msg.timestamp) if live else _stamp_ns_log(msg.timestamp)
        return CanFrame(stamp, int(msg.arbitration_id), bytes(msg.data), bool(msg.is_extended_id))

    def _iter_bus(self) -> Iterator[CanFrame]:
        bus = self._bus
        assert bus is not None
        while not self._stop.is_set():
            try:
                msg = bus.recv(timeout=self.recv_timeout_s)
            except Exception as exc:  # noqa: BLE001
                if self._stop.is_set():
                    return
                raise CanSourceError(f'CAN bus {self.description} failed: '
                                     f'{type(exc).__name__}: {exc}', interface=self.interface,
                                     channel=_str(self.channel)) from exc
            if msg is None:
                continue
            frame = self._convert(msg, live=True)
            if frame is not None:
                yield frame

    def _log_records(self) -> Iterator[tuple[float, Any]]:
        """(timestamp s, CanFrame or python-can Message) of the log, in file order."""
        if self._own_format is not None:
            for f in logfiles.iter_log_frames(self.path, self.counters, asc_relative=self._asc_relative):
                yield f.stamp_ns * 1e-9, f
            return
        for msg in self._reader:
            yield (msg.timestamp or 0.0), msg

    def _iter_log(self) -> Iterator[CanFrame]:
        t_start: float | None = None
        log_start: float | None = None
        t_skipped = 0.0
        try:
            for stamp, msg in self._log_records():
                if self._stop.is_set():
                    return
                if self.realtime:
                    now = time.perf_counter()
                    if t_start is None:
                        t_start, log_start = now, stamp
                    due = t_start + (stamp - log_start) / self.rate - t_skipped
                    wait = due - now
                    if wait > self.max_gap_s:
                        t_skipped += wait - self.max_gap_s
                        wait = self.max_gap_s
                    if wait < -self.max_gap_s:        # the log's clock stepped back: follow it
                        t_start, log_start, t_skipped = now, stamp, 0.0
                    if wait > 1e-4 and self._stop.wait(wait):
                        return
                if isinstance(msg, CanFrame):
                    yield msg
                    continue
                frame = self._convert(msg, live=False)
                if frame is not None:
                    yield frame
        except CanSourceError:
            raise
        except Exception as exc:  # noqa: BLE001 - parse errors inside the reader
            if self._stop.is_set():
                return
            raise CanSourceError(f'cannot read CAN log {self.path}: {type(exc).__name__}: {exc}',
                                 path=str(self.path)) from exc

    def __iter__(self) -> Iterator[CanFrame]:
        """Frames in arrival (bus) or file (log) order."""
        if self._closed:
            raise CanSourceError(f'CAN source {self.description} is closed',
                                 interface=self.interface, channel=_str(self.channel),
                                 path=_str(self.path))
        return self._iter_bus() if self._bus is not None else self._iter_log()

    def start(self, callback: FrameCallback, *,
              on_error: Callable[[BaseException], Any] | None = None,
              on_end: Callable[[], Any] | None = None) -> threading.Thread:
        """Call ``callback(stamp_ns, arbitration_id, data, is_extended)`` for each frame.

        Runs in a daemon thread until :meth:`close` (bus) or the end of the log (then
        ``on_end()``). An exception from ``callback`` is logged and counted
        (``callback_errors``), and reading goes on; a bus/log failure ends the thread, is stored
        in :attr:`error` and passed to ``on_error``.
        """
        if self._thread is not None:
            raise RuntimeError(f'CAN source {self.description} already started')
        frames = iter(self)

        def run() -> None:
            try:
                for frame in frames:
                    try:
                        callback(*frame)
                    except Exception:  # noqa: BLE001 - one bad frame must not stop the reader
                        self.counters['callback_errors'] += 1
                        _LOG.exception('CAN frame callback failed (%s)', self.description)
            except BaseException as exc:  # noqa: BLE001
                self.error = exc
                _LOG.error('CAN source %s stopped: %s', self.description, exc)
                if on_error is not None:
                    on_error(exc)
                return
            if on_end is not None and not self._stop.is_set():
                on_end()

        self._thread = threading.Thread(target=run, name=f'can-{self.description}', daemon=True)
        self._thread.start()
        return self._thread

    def join(self, timeout: float | None = None) -> bool:
        """Wait for the background thread (end of a log); True when it has finished."""
        if self._thread is None:
            return True
        self._thread.join(timeout)
        return not self._thread.is_alive()

    def close(self, timeout: float = 2.0) -> None:
        """Stop the thread (if any) and release the bus or file. Safe to call twice."""
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout)
        if self._bus is not None:
            try:
                self._bus.shutdown()
            except Exception:  # noqa: BLE001
                _LOG.exception('shutting down CAN bus %s', self.description)
        if self._reader is not None:
            try:
                self._reader.stop()
            except Exception:  # noqa: BLE001
                _LOG.exception('closing CAN log %s', self.path)

    def __enter__(self) -> 'CanFrameSource':
        """Context manager: closes on exit."""
        return self

    def __exit__(self, *exc: object) -> None:
        """Close the source."""
        self.close()

    def __repr__(self) -> str:
        """Show the origin."""
        return f'CanFrameSource({self.description!r})'


def _str(value: object) -> str | None:
    return None if value is None else str(value)
