"""Real-time playback of a recording (the core of ``rollover_monitor_player``; no ROS here).

``Playback(bag, rate, loop, remap)`` reads the bag's messages (CDR bytes, topics remapped) and
``timeline()`` yields what to publish and when, as ``(due_s, kind, payload)`` with ``due_s``
the wall-clock offset from the start of playback:

* ``('clock', rec_ns)``: a ``/clock`` tick, every ``1 / clock_hz`` s of wall time, carrying the
  recording time then (``rec_start + wall * rate``), so a node with ``use_sim_time`` follows;
* ``('message', PlayMessage)``: a recorded message at its receive time / ``rate``.

Ties go to the clock, so the first ``/clock`` precedes the first message. With ``loop=True`` the
recording repeats; each repetition is shifted forward by the recording's span + ``loop_gap_s``,
in the clock and in the header stamps of messages that start with a ``std_msgs/Header`` (patched
in the CDR bytes), so time never runs backwards for the node that listens.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Iterator

from rollover_monitor.recordings import bagmsg
from rollover_monitor.recordings.bag import BagReader
from rollover_monitor.recordings.errors import DamagedRecordingError, RecordingError


@dataclass(frozen=True)
class PlayMessage:
    rec_ns: int             # recording (receive) time, shifted by the loop offset
    topic: str
    msgtype: str
    raw: bytes
    loop: int


class Playback:
    """Messages of a bag with their play times. See the module docstring."""

    def __init__(self, bag, rate: float = 1.0, loop: bool = False, remap: dict | None = None,
                 clock_hz: float = 100.0, loop_gap_s: float = 0.02, start_offset_s: float = 0.0,
                 topics: list | None = None):
        if not 0 < rate < math.inf:
            raise RecordingError(f'rate must be a finite number > 0, got {rate}')
        if clock_hz is not None and not 0 < clock_hz < math.inf:
            raise RecordingError(f'clock rate must be a finite number > 0 Hz, got {clock_hz}')
        if not 0 <= start_offset_s < math.inf:
            raise RecordingError(f'start offset must be a finite number >= 0 s, got {start_offset_s}')
        self.bag = bag
        self.rate = float(rate)
        self.loop = bool(loop)
        self.remap = dict(remap or {})
        self.clock_hz = clock_hz
        self.loop_gap_ns = int(loop_gap_s * 1e9)
        self.start_offset_ns = int(start_offset_s * 1e9)
        self.only = set(topics) if topics else None
        self.damage: DamagedRecordingError | None = None
        with BagReader(bag, self.remap) as reader:
            self.topics = {t.name: t.msgtype for t in reader.topics.values()
                           if self.only is None or t.name in self.only}
            if not self.topics:
                raise RecordingError(f'{bag}: nothing to play (topics present: {reader.describe_topics()})', path=bag)
        self._header = {name: bagmsg.has_header(mt) for name, mt in self.topics.items()}
        self.start_ns: int | None = None
        self.end_ns: int | None = None

    def _one_pass(self) -> Iterator:
        reader = BagReader(self.bag, self.remap)
        try:
            for m in reader.messages():
                if m.topic in self.topics:
                    yield m
        except DamagedRecordingError as exc:
            self.damage = exc          # play what is there; the shell reports it
        finally:
            reader.close()

    def messages(self) -> Iterator[PlayMessage]:
        """All messages in play order, loops included (endless with loop=True)."""
        loop = 0
        offset = 0
        while True:
            first = last = None
            count = 0
            for m in self._one_pass():
                if first is None:
                    first = m.log_ns
                    if self.start_ns is None:
                        self.start_ns = first
                if m.log_ns - first < self.start_offset_ns:
                    continue
                last = m.log_ns if last is None or m.log_ns > last else last
                raw = m.raw
                if offset and self._header.get(m.topic):
                    stamp = bagmsg.header_stamp_ns(raw)
                    if stamp is not None:
                        raw = bagmsg.with_header_stamp(raw, stamp + offset)
                count += 1
                yield PlayMessage(m.log_ns + offset, m.topic, m.msgtype, raw, loop)
            if self.end_ns is None and last is not None:
                self.end_ns = last
            if not self.loop or count == 0 or self.damage is not None:
                return
            offset += (last - first) + self.loop_gap_ns
            loop += 1

    def timeline(self) -> Iterator[tuple]:
        """(due_s, kind, payload): /clock ticks and messages merged by due wall time; ends with the
        last message (never with loop=True)."""
        msgs = self.messages()
        m = next(msgs, None)
        if m is None:
            return
        rec0, rate = m.rec_ns, self.rate
        period = 1.0 / self.clock_hz if self.clock_hz else None
        k = 0
        while m is not None:
            due = (m.rec_ns - rec0) * 1e-9 / rate
            if period is not None:
                while k * period <= due:
                    yield k * period, 'clock', rec0 + int(round(k * period * rate * 1e9))
                    k += 1
            yield due, 'message', m
            m = next(msgs, None)
