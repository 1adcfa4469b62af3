"""candump ``.log`` and Vector ``.asc`` files, line by line: streamed, bounded, every line counted.

python-can's readers (4.6) stop at the first line they cannot parse (``not enough values to
unpack``), hold a whole line in memory however long it is, drop error and remote frames of an
``.asc`` without a count, and read an ``.asc`` date in the machine's time zone with the
millisecond field that python-can's own writer leaves unpadded (``10:00:00.50`` written for 50 ms,
read back as 500 ms). For the two formats the project writes, this module reads and writes the
lines itself:

* a line is read with at most :data:`MAX_LINE` bytes in memory; a longer one is skipped to its end;
* a line that is not a frame is counted (``bad_lines``) and skipped, never the end of the log;
* error and remote frames are counted (``error_frames``, ``remote_frames``), not returned;
* a timestamp that is negative, not a number or beyond the year 2262 is ``bad_timestamps``; a
  frame whose timestamp is more than ``jump_s`` away from both the frame before and the frame
  after is ``timestamp_outliers`` (one wrong clock value; a real gap moves the whole log on);
* stamps are parsed from the text as integers (nanoseconds), never through a float.

Counters, for every file: ``lines = frames + error_frames + remote_frames + bad_lines +
bad_timestamps + timestamp_outliers + other_lines`` (other: headers, comments, events, blanks).

``.asc`` dates carry no time zone: they are read and written as UTC, so a file gives the same
stamps on every machine. The writer adds a comment line ``// rollover_monitor start_ns: <ns>``
with the exact start of the measurement, which the reader prefers to the date (whose resolution is
1 ms); the date line is also written as CANoe does (three millisecond digits). A date whose
millisecond field has fewer than three digits was written by python-can and is read as an integer
number of milliseconds.
"""
from __future__ import annotations

import calendar
import os
import re
import time
from pathlib import Path
from typing import IO, Iterator, NamedTuple

MAX_LINE = 4096                 # a CAN line is < 100 bytes (CAN FD: < 300)
_BLOCK = 1 << 20
JUMP_S = 3600.0
_MAX_SEC = 9_200_000_000        # int64 nanoseconds end in 2262
_CAN_ERR_FLAG = 0x20000000
_CAN_EFF_MASK = 0x1FFFFFFF
_HEX = set('0123456789abcdefABCDEF')

COUNTER_NAMES = ('lines', 'frames', 'error_frames', 'remote_frames', 'bad_lines', 'long_lines',
                 'bad_timestamps', 'timestamp_outliers', 'other_lines')
#: the counters whose sum is ``lines`` (``long_lines`` is a part of ``bad_lines``)
LINE_PARTS = ('frames', 'error_frames', 'remote_frames', 'bad_lines', 'bad_timestamps',
              'timestamp_outliers', 'other_lines')
_START_COMMENT = '// rollover_monitor start_ns:'
_MONTHS = {m: i for i, m in enumerate(('Jan', 'Feb', 'Mar', 'Apr', 'May', 'Jun', 'Jul', 'Aug', 'Sep', 'Oct',
                                        'Nov', 'Dec'), start=1)}
_MONTHS.update({'Mär': 3, 'Mai': 5, 'Okt': 10, 'Dez': 12})
_DATE = re.compile(r'(?:\w+\s+)?(\w+)\s+(\d{1,2})\s+(\d{1,2}):(\d{2}):(\d{2})(?:[.,](\d+))?\s+(?:(am|pm)\s+)?(\d{4})',
                   re.IGNORECASE)


class CanFrame(NamedTuple):
    """One CAN data frame as plain values (the decoder's input); from a log: stamp exact to the text."""

    stamp_ns: int
    arbitration_id: int
    data: bytes
    is_extended: bool


def new_counters() -> dict:
    return dict.fromkeys(COUNTER_NAMES, 0)


def suffix_kind(path) -> str | None:
    """'candump', 'asc' or None (another format: python-can reads it)."""
    return {'.log': 'candump', '.asc': 'asc'}.get(Path(path).suffix.lower())


# ------------------------------------------------------------------------------ lines
def _lines(fh: IO[bytes], counters: dict) -> Iterator[str | None]:
    """Decoded lines (None for a line too long or not text: counted as bad by the caller).

    Read in blocks of ``_BLOCK`` bytes and split; at most ``MAX_LINE`` bytes of an unfinished line
    are kept, the rest of a longer line is skipped as it streams past.
    """
    pending = b''
    skipping = False
    while True:
        block = fh.read(_BLOCK)
        if not block:
            break
        parts = block.split(b'\n')
        last = parts.pop()                    # unfinished (or b'' after a final newline)
        if parts:
            first = parts[0]
            if skipping:
                parts[0] = None               # the end of the long line
                skipping = False
            elif pending:
                parts[0] = pending + first
                if len(parts[0]) > MAX_LINE:
                    parts[0] = None
        elif not skipping:
            pending += last
            if len(pending) > MAX_LINE:
                skipping, pending = True, b''
            continue
        else:
            continue
        for raw in parts:
            counters['lines'] += 1
            if raw is None or len(raw) > MAX_LINE:
                counters['long_lines'] += 1
                yield None
                continue
            try:
                yield raw.decode('ascii')
            except UnicodeDecodeError:
                yield None
        pending = last
        if len(pending) > MAX_LINE:
            skipping, pending = True, b''
    if skipping:
        counters['lines'] += 1
        counters['long_lines'] += 1
        yield None
    elif pending:
        counters['lines'] += 1
        try:
            yield pending.decode('ascii')
        except UnicodeDecodeError:
            yield None


def _stamp_ns(text: str) -> int | None:
    """'1747216800.003448' -> ns, exactly; None when not a usable time."""
    sec, _, frac = text.partition('.')
    if not sec.isdigit() or (frac and not frac.isdigit()) or len(frac) > 9:
        return None
    s = int(sec)
    if s > _MAX_SEC:
        return None
    return s * 1_000_000_000 + int(frac.ljust(9, '0') or 0)


def _hex_bytes(text: str) -> bytes | None:
    if len(text) % 2 or len(text) > 128 or not set(text) <= _HEX:
        return None
    return bytes.fromhex(text)


# ------------------------------------------------------------------------------ candump
def _candump_records(fh: IO[bytes], counters: dict) -> Iterator[CanFrame]:
    """Frames of a candump -l file: ``(1747216800.003448) can0 0CF02980#C9F57CC8F57C1100 [R|T]``."""
    for line in _lines(fh, counters):
        if line is None:
            counters['bad_lines'] += 1
            continue
        parts = line.split()
        if not parts or parts[0].startswith('#'):
            counters['other_lines'] += 1
            continue
        if len(parts) < 3 or not (parts[0].startswith('(') and parts[0].endswith(')')):
            counters['bad_lines'] += 1
            continue
        stamp = _stamp_ns(parts[0][1:-1])
        if stamp is None:
            counters['bad_timestamps'] += 1
            continue
        ident, sep, payload = parts[2].partition('#')
        if not sep or len(ident) not in (3, 8) or not set(ident) <= _HEX:
            counters['bad_lines'] += 1
            continue
        can_id = int(ident, 16)
        extended = len(ident) == 8
        if extended and can_id & _CAN_ERR_FLAG:
            counters['error_frames'] += 1
            continue
        if payload[:1] in ('R', 'r'):
            counters['remote_frames'] += 1
            continue
        if payload.startswith('#'):             # CAN FD: ID##<flags nibble><data>
            payload = payload[2:]
        data = _hex_bytes(payload)
        if data is None or (extended and can_id > _CAN_EFF_MASK) or (not extended and can_id > 0x7FF):
            counters['bad_lines'] += 1
            continue
        yield CanFrame(stamp, can_id, data, extended)


def write_candump_line(fh: IO[str], frame, channel: str = 'can0') -> None:
    stamp_ns, arb, data, ext = frame[0], int(frame[1]), bytes(frame[2]), bool(frame[3])
    sec, ns = divmod(int(stamp_ns), 1_000_000_000)
    ident = f'{arb:08X}' if ext else f'{arb:03X}'
    fh.write(f'({sec}.{ns // 1000:06d}) {channel} {ident}#{data.hex().upper()}\n')


# ------------------------------------------------------------------------------ asc
def _asc_date_ns(text: str) -> int | None:
    """'Wed May 14 10:00:00.050 2025' (UTC) -> ns; None when not a date."""
    m = _DATE.search(text)
    if m is None:
        return None
    month = _MONTHS.get(m.group(1)[:3].capitalize()) or _MONTHS.get(m.group(1))
    if month is None:
        return None
    day, hour, minute, second = (int(m.group(i)) for i in (2, 3, 4, 5))
    frac, ampm, year = m.group(6) or '', (m.group(7) or '').lower(), int(m.group(8))
    if ampm == 'pm' and hour < 12:
        hour += 12
    elif ampm == 'am' and hour == 12:
        hour = 0
    try:
        sec = calendar.timegm((year, month, day, hour, minute, second, 0, 0, 0))
    except (ValueError, OverflowError):
        return None
    if len(frac) == 3 or not frac:
        ms = int(frac or 0)
    elif len(frac) < 3:
        ms = int(frac)                        # python-can's unpadded milliseconds
    else:
        return sec * 1_000_000_000 + int(frac[:9].ljust(9, '0'))
    return sec * 1_000_000_000 + ms * 1_000_000


def _asc_records(fh: IO[bytes], counters: dict, relative: bool = False) -> Iterator[CanFrame]:
    """Frames of a Vector ASC file (classic CAN lines; CAN FD and events are counted as other)."""
    base_ns = 0
    exact_start = None
    base = 16
    deltas = False
    previous = 0
    for line in _lines(fh, counters):
        if line is None:
            counters['bad_lines'] += 1
            continue
        parts = line.split()
        if not parts:
            counters['other_lines'] += 1
            continue
        head = parts[0].lower()
        if line.startswith(_START_COMMENT):
            value = line[len(_START_COMMENT):].strip()
            exact_start = int(value) if value.isdigit() else None
            counters['other_lines'] += 1
            continue
        if head.startswith('//') or head in ('date', 'end', 'internal', 'no'):
            counters['other_lines'] += 1
            continue
        if head == 'base':
            base = 10 if len(parts) > 1 and parts[1].lower() == 'dec' else 16
            deltas = 'relative' in (p.lower() for p in parts)
            counters['other_lines'] += 1
            continue
        if head == 'begin':
            date = _asc_date_ns(line)
            base_ns = 0 if relative else (exact_start if exact_start is not None else (date or 0))
            counters['other_lines'] += 1
            continue
        t = _asc_time_ns(parts[0])
        if t is None:
            counters['bad_lines'] += 1
            continue
        if len(parts) < 2 or not parts[1].isdigit():
            if len(parts) >= 2 and parts[1].upper() == 'CANFD':
                counters['other_lines'] += 1      # CAN FD records: not read here
            elif len(parts) >= 2 and not parts[1][:1].isdigit():
                counters['other_lines'] += 1      # an event: "0.000 Start of measurement"
            else:
                counters['bad_lines'] += 1
            continue
        if deltas:
            t += previous
        previous = t
        if len(parts) >= 3 and parts[2].lower() == 'errorframe':
            counters['error_frames'] += 1
            continue
        frame = _asc_frame(parts, base)
        if frame is None:
            counters['bad_lines'] += 1
            continue
        if frame == 'remote':
            counters['remote_frames'] += 1
            continue
        if frame == 'other':
            counters['other_lines'] += 1
            continue
        stamp = base_ns + t
        if stamp < 0 or stamp > _MAX_SEC * 1_000_000_000:
            counters['bad_timestamps'] += 1
            continue
        yield CanFrame(stamp, *frame)


def _asc_time_ns(text: str) -> int | None:
    sec, _, frac = text.partition('.')
    if not sec.isdigit() or not frac.isdigit() or len(frac) > 9:
        return None
    s = int(sec)
    if s > _MAX_SEC:
        return None
    return s * 1_000_000_000 + int(frac.ljust(9, '0'))


def _asc_frame(parts, base):
    """(id, data, extended) | 'remote' | 'other' | None of ``t ch id[x] Rx d dlc b0 b1 ...``."""
    if len(parts) < 5:
        return None
    ident = parts[2]
    extended = ident[-1:] in ('x', 'X')
    digits = ident[:-1] if extended else ident
    try:
        can_id = int(digits, base)
    except ValueError:
        return 'other' if not digits[:1].isdigit() and not set(digits) <= _HEX else None
    if can_id > (_CAN_EFF_MASK if extended else 0x7FF) or parts[3] not in ('Rx', 'Tx'):
        return None
    kind = parts[4].lower()
    if kind == 'r':
        return 'remote'
    if kind != 'd' or len(parts) < 6:
        return None
    try:
        dlc = int(parts[5], 16)
    except ValueError:
        return None
    if dlc > 8 or len(parts) < 6 + dlc:
        return None
    try:
        data = bytes(int(b, 16) for b in parts[6:6 + dlc])
    except ValueError:
        return None
    if any(len(b) > 2 for b in parts[6:6 + dlc]):
        return None
    return can_id, data, extended


def _asc_date_text(stamp_ns: int) -> str:
    sec, ns = divmod(int(stamp_ns), 1_000_000_000)
    t = time.gmtime(sec)
    return time.strftime(f'%a %b %d %H:%M:%S.{ns // 1_000_000:03d} %Y', t)


class AscWriter:
    """Writes an ``.asc`` whose stamps read back exactly (UTC date, exact start comment)."""

    def __init__(self, fh: IO[str], channel: int = 1) -> None:
        self.fh = fh
        self.channel = channel
        self.start_ns: int | None = None

    def _header(self, start_ns: int) -> None:
        # Written with the first frame, dated by it: the same frames give the same file.
        self.fh.write(f'date {_asc_date_text(start_ns)}\nbase hex  timestamps absolute\n'
                      'internal events logged\n')

    def write(self, frame) -> None:
        stamp_ns, arb, data, ext = int(frame[0]), int(frame[1]), bytes(frame[2]), bool(frame[3])
        if self.start_ns is None:
            self.start_ns = stamp_ns // 1000 * 1000
            self._header(self.start_ns)
            self.fh.write(f'{_START_COMMENT} {self.start_ns}\n'
                          f'Begin Triggerblock {_asc_date_text(self.start_ns)}\n'
                          ' 0.000000 Start of measurement\n')
        rel = stamp_ns - self.start_ns
        if rel < 0:
            raise ValueError(f'frame at {stamp_ns} ns precedes the start of the log ({self.start_ns} ns)')
        sec, ns = divmod(rel, 1_000_000_000)
        ident = f'{arb:X}x' if ext else f'{arb:X}'
        self.fh.write(f' {sec}.{ns // 1000:06d} {self.channel}  {ident:<15} Rx   d {len(data)} '
                      + ' '.join(f'{b:02X}' for b in data) + '\n')

    def close(self) -> None:
        if self.start_ns is None:
            self._header(0)
            self.fh.write(f'Begin Triggerblock {_asc_date_text(0)}\n')
        self.fh.write('End TriggerBlock\n')


# ------------------------------------------------------------------------------ stamps
def drop_outliers(frames: Iterator[CanFrame], counters: dict, jump_s: float = JUMP_S) -> Iterator[CanFrame]:
    """Drop a frame whose stamp is more than ``jump_s`` from both neighbours (one wrong value);
    a jump that the following frame confirms is a gap in the log and passes."""
    jump = int(jump_s * 1e9)
    prev = None          # last frame passed
    held = None          # frame waiting for its successor
    for frame in frames:
        counters['frames'] += 1
        if held is not None:
            near_prev = prev is not None and abs(held.stamp_ns - prev.stamp_ns) <= jump
            if near_prev or abs(frame.stamp_ns - held.stamp_ns) <= jump:
                yield held
                prev = held
            else:
                counters['timestamp_outliers'] += 1
                counters['frames'] -= 1
        held = frame
    if held is not None:
        if prev is None or abs(held.stamp_ns - prev.stamp_ns) <= jump:
            yield held
        else:
            counters['timestamp_outliers'] += 1
            counters['frames'] -= 1


def iter_log_frames(path, counters: dict | None = None, *, asc_relative: bool = False,
                    jump_s: float = JUMP_S) -> Iterator[CanFrame]:
    """Frames of a ``.log`` / ``.asc`` file in file order; ``counters`` (see the module doc) filled."""
    counters = new_counters() if counters is None else counters
    kind = suffix_kind(path)
    with open(path, 'rb') as fh:
        records = _candump_records(fh, counters) if kind == 'candump' else _asc_records(fh, counters, asc_relative)
        yield from drop_outliers(records, counters, jump_s)


def open_text_writer(path: str | os.PathLike):
    return open(path, 'w', encoding='ascii', newline='\n')
