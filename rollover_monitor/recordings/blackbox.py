"""Black box: keep the last seconds of messages; on an event, write them and the seconds after.

``BlackBox(pre_s, post_s, directory)`` is fed every message the machine sees or publishes as
CDR bytes (``add``). It keeps a ring buffer bounded by ``pre_s`` of stamp time and by
``max_messages``. ``trigger(stamp, reason)`` (on WARNING or worse: see ``pipeline.should_trigger``)
opens an event: the buffered ``pre_s`` before the trigger plus everything up to
``trigger + post_s``. A trigger inside an open event extends it (to the later trigger +
``post_s``) and adds its reason. When a stamp passes the end of the event, ``add`` / ``poll``
writes the bag ``directory/blackbox_<UTC stamp>_<reason>`` (rosbag2, mcap by default);
``flush()`` on shutdown writes an open event with what it has.

Time is the key given with each message: the node's clock on receipt (arrival time, which no
sender can push) live, the bag's receive time in a replay, so a replay writes the same black
boxes as the machine did.
An event that reaches ``max_messages`` is written and continued in a new bag (``_partN``).
With ``background=True`` bags are written by a worker thread (the live node must not block its
executor for the ~0.1-1 s a bag takes); ``flush()`` waits for it.
"""
from __future__ import annotations

import re
import threading
import time
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

from rollover_monitor.recordings.bag import BagWriter, TopicInfo
from rollover_monitor.pipeline import should_trigger  # noqa: F401 - the trigger rule, re-exported

_SAFE = re.compile(r'[^A-Za-z0-9_-]+')


def stamp_label(stamp_ns: int) -> str:
    """UTC time of a stamp for a file name: 20250514T100012.345Z."""
    sec, ns = divmod(int(stamp_ns), 1_000_000_000)
    return time.strftime('%Y%m%dT%H%M%S', time.gmtime(sec)) + f'.{ns // 1_000_000:03d}Z'


@dataclass
class _Msg:
    stamp_ns: int
    topic: str
    msgtype: str
    raw: bytes
    msgdef: str = ''


@dataclass
class _Event:
    trigger_ns: int
    start_ns: int
    end_ns: int
    reasons: list
    messages: list = field(default_factory=list)
    part: int = 0


class BlackBox:
    """Ring buffer of recent messages; bags around events. See the module docstring."""

    def __init__(self, pre_s: float, post_s: float, directory, storage: str = 'mcap',
                 max_messages: int = 200_000, background: bool = False):
        if pre_s < 0 or post_s < 0:
            raise ValueError('pre_s and post_s must be >= 0')
        if max_messages < 1:
            raise ValueError('max_messages must be >= 1')
        self.pre_ns = int(round(pre_s * 1e9))
        self.post_ns = int(round(post_s * 1e9))
        self.directory = Path(directory)
        self.storage = storage
        self.max_messages = int(max_messages)
        self.buffer: deque = deque()
        self.event: _Event | None = None
        self.written: list[Path] = []
        self.errors: list[str] = []
        self.dropped = 0                # messages pushed out of the ring buffer by max_messages
        self._lock = threading.RLock()
        self._background = background
        self._jobs: deque = deque()
        self._worker: threading.Thread | None = None
        self._wake = threading.Condition(self._lock)
        self._pending = 0

    # ------------------------------------------------------------ feeding
    def add(self, topic: str, msgtype: str, stamp_ns: int, cdr_bytes, msgdef: str = '') -> None:
        """Keep one message (CDR bytes). Writes a finished event when `stamp_ns` passes its end."""
        stamp_ns = int(stamp_ns)
        with self._lock:
            self._poll(stamp_ns)
            m = _Msg(stamp_ns, topic, msgtype, bytes(cdr_bytes), msgdef)
            ev = self.event
            if ev is not None:
                if stamp_ns >= ev.start_ns:
                    ev.messages.append(m)
                    if len(ev.messages) >= self.max_messages:
                        self._split()
                return
            buf = self.buffer
            buf.append(m)
            limit = stamp_ns - self.pre_ns
            while buf and buf[0].stamp_ns < limit:
                buf.popleft()
            while len(buf) > self.max_messages:
                buf.popleft()
                self.dropped += 1

    def trigger(self, stamp_ns: int, reason: str) -> None:
        """Start an event at `stamp_ns` (or extend the open one)."""
        stamp_ns = int(stamp_ns)
        with self._lock:
            ev = self.event
            if ev is not None and stamp_ns <= ev.end_ns:
                ev.end_ns = max(ev.end_ns, stamp_ns + self.post_ns)
                if reason not in ev.reasons:
                    ev.reasons.append(reason)
                return
            if ev is not None:
                self._finish()
            start = stamp_ns - self.pre_ns
            ev = _Event(stamp_ns, start, stamp_ns + self.post_ns, [reason])
            ev.messages = [m for m in self.buffer if m.stamp_ns >= start]
            self.buffer.clear()
            self.event = ev

    def poll(self, stamp_ns: int) -> None:
        """Write the open event if `stamp_ns` is past its end (called by add, too)."""
        with self._lock:
            self._poll(int(stamp_ns))

    def flush(self) -> list[Path]:
        """Write the open event (if any) with what it has; wait for background writes. Returns all bags written."""
        with self._lock:
            if self.event is not None:
                self._finish()
        self._wait()
        return list(self.written)

    @property
    def active(self) -> bool:
        return self.event is not None

    # ------------------------------------------------------------ internals
    def _poll(self, stamp_ns: int) -> None:
        ev = self.event
        if ev is not None and stamp_ns > ev.end_ns:
            self._finish()

    def _finish(self) -> None:
        ev = self.event
        self.event = None
        # the messages of the event's last pre_s stay available for a following event
        keep_from = (ev.messages[-1].stamp_ns if ev.messages else ev.end_ns) - self.pre_ns
        self.buffer.extend(m for m in ev.messages if m.stamp_ns >= keep_from)
        self._submit(ev)

    def _split(self) -> None:
        ev = self.event
        self._submit(_Event(ev.trigger_ns, ev.start_ns, ev.end_ns, list(ev.reasons), ev.messages, ev.part))
        self.event = _Event(ev.trigger_ns, ev.messages[-1].stamp_ns, ev.end_ns, list(ev.reasons), [], ev.part + 1)

    def _name(self, ev: _Event) -> Path:
        reason = _SAFE.sub('_', '_'.join(ev.reasons)).strip('_')[:48] or 'event'
        base = f'blackbox_{stamp_label(ev.trigger_ns)}_{reason}' + (f'_part{ev.part}' if ev.part else '')
        path = self.directory / base
        n = 1
        while path.exists() or path in self.written:
            path = self.directory / f'{base}_{n}'
            n += 1
        return path

    def _submit(self, ev: _Event) -> None:
        path = self._name(ev)
        self.written.append(path)
        if not self._background:
            self._write(path, ev)
            return
        self._jobs.append((path, ev))
        self._pending += 1
        if self._worker is None or not self._worker.is_alive():
            self._worker = threading.Thread(target=self._run, name='blackbox-writer', daemon=True)
            self._worker.start()
        self._wake.notify_all()

    def _run(self) -> None:
        while True:
            with self._lock:
                if not self._jobs:
                    return
                path, ev = self._jobs.popleft()
            try:
                self._write(path, ev)
            finally:
                with self._lock:
                    self._pending -= 1
                    self._wake.notify_all()

    def _wait(self) -> None:
        with self._lock:
            while self._pending:
                self._wake.wait(timeout=1.0)

    def _write(self, path: Path, ev: _Event) -> None:
        msgs = sorted(ev.messages, key=lambda m: m.stamp_ns)     # stable: arrival order among equal stamps
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            w = BagWriter(path, self.storage)
            try:
                w.set_custom_data('blackbox.trigger_ns', str(ev.trigger_ns))
                w.set_custom_data('blackbox.reasons', '; '.join(ev.reasons))
                w.set_custom_data('blackbox.window_ns', f'{ev.start_ns}..{ev.end_ns}')
                for m in msgs:
                    info = TopicInfo(m.topic, m.topic, m.msgtype, None, m.msgdef) if m.msgdef else None
                    w.write(m.topic, m.msgtype, m.stamp_ns, m.raw, info)
            finally:
                w.close()
        except Exception as exc:  # noqa: BLE001 - a failed black box must not stop the monitor
            self.errors.append(f'{path}: {exc}')
