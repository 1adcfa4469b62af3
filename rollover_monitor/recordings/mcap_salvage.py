"""Read what is left of a damaged MCAP file: records front to back, up to the first damage.

An MCAP file written by a recorder that lost power (or a copy cut short) has no summary and no
footer, so index-based readers (rosbags included) refuse it. MCAP is a stream of
self-describing records, though: schemas and channels come before their messages, and each
chunk carries its own length and CRC. This reader walks the records in file order, checks
each chunk (length, decompression, CRC) and yields the messages of every intact chunk; it
stops at the first record that is cut short or fails its check and reports where.

Only the MCAP record layout is implemented here (spec: https://mcap.dev/spec); message payloads
stay CDR bytes for the caller.
"""
from __future__ import annotations

import struct
import sys
import zlib
from dataclasses import dataclass
from pathlib import Path

MAGIC = b'\x89MCAP0\r\n'
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL = 0x01, 0x02, 0x03, 0x04
OP_MESSAGE, OP_CHUNK, OP_DATA_END = 0x05, 0x06, 0x0F


@dataclass(frozen=True)
class SalvageSchema:
    id: int
    name: str
    encoding: str
    data: str


@dataclass(frozen=True)
class SalvageChannel:
    id: int
    topic: str
    msgtype: str
    schema: SalvageSchema | None
    message_encoding: str


class SalvageDamage(Exception):
    """Where and why reading stopped."""

    def __init__(self, offset: int, why: str):
        super().__init__(f'{why} at byte {offset}')
        self.offset = offset
        self.why = why


def _decompress(data: bytes, compression: str, size: int) -> bytes:
    if compression == '':
        return data
    if compression == 'zstd':
        if sys.version_info >= (3, 14):
            from compression import zstd
        else:
            from backports import zstd
        return zstd.decompress(data)
    if compression == 'lz4':
        from lz4.frame import decompress
        return decompress(data)
    raise ValueError(f'unsupported chunk compression {compression!r}')


class _Buf:
    def __init__(self, data: bytes, pos: int = 0):
        self.data, self.pos = data, pos

    def u16(self):
        v = struct.unpack_from('<H', self.data, self.pos)[0]
        self.pos += 2
        return v

    def u32(self):
        v = struct.unpack_from('<I', self.data, self.pos)[0]
        self.pos += 4
        return v

    def u64(self):
        v = struct.unpack_from('<Q', self.data, self.pos)[0]
        self.pos += 8
        return v

    def string(self):
        n = self.u32()
        s = self.data[self.pos:self.pos + n]
        if len(s) != n:
            raise struct.error('string runs past the record')
        self.pos += n
        return s.decode('utf-8', 'replace')


class McapSalvage:
    """Iterate the intact part of an MCAP file. ``channels`` fills as records are read;
    ``scan_channels()`` collects them all (one pass) for a topic listing up front.

    After ``messages()`` ends, ``damage`` is None (the data section was read to its end) or a
    :class:`SalvageDamage` naming the byte offset where reading stopped.
    """

    def __init__(self, path):
        self.path = Path(path)
        self.schemas: dict[int, SalvageSchema] = {}
        self.channels: dict[int, SalvageChannel] = {}
        self.counts: dict[int, int] = {}
        self.damage: SalvageDamage | None = None
        self.size = self.path.stat().st_size

    # ------------------------------------------------------------ records
    def _records(self, fh):
        """(opcode, content, offset, complete) of the top-level records, then SalvageDamage at the
        first bad one. A chunk cut short by the end of the file is yielded once with
        complete=False (its intact messages can still be read when it is not compressed)."""
        head = fh.read(len(MAGIC))
        if head != MAGIC:
            raise SalvageDamage(0, 'not an MCAP file (bad magic)')
        offset = len(MAGIC)
        while True:
            prefix = fh.read(9)
            if not prefix:
                raise SalvageDamage(offset, 'file ends without a data-end record (truncated)')
            if len(prefix) < 9:
                raise SalvageDamage(offset, 'record header cut short (truncated)')
            op, length = struct.unpack('<BQ', prefix)
            if length > self.size - offset - 9:
                if op == OP_CHUNK:
                    yield op, fh.read(), offset, False
                raise SalvageDamage(offset, f'record 0x{op:02x} of {length} bytes runs past the end of the file '
                                            '(truncated)')
            content = fh.read(length)
            if len(content) != length:
                raise SalvageDamage(offset, 'record cut short (truncated)')
            yield op, content, offset, True
            offset += 9 + length
            if op in (OP_DATA_END, OP_FOOTER):
                return

    def _inner(self, data: bytes):
        pos = 0
        n = len(data)
        while pos < n:
            if n - pos < 9:
                raise struct.error('inner record header cut short')
            op, length = struct.unpack_from('<BQ', data, pos)
            start = pos + 9
            if start + length > n:
                raise struct.error('inner record runs past the chunk')
            yield op, data[start:start + length]
            pos = start + length

    def _schema(self, content: bytes):
        b = _Buf(content)
        sid = b.u16()
        name = b.string()
        encoding = b.string()
        size = b.u32()
        data = content[b.pos:b.pos + size].decode('utf-8', 'replace')
        self.schemas[sid] = SalvageSchema(sid, name, encoding, data)

    def _channel(self, content: bytes):
        b = _Buf(content)
        cid = b.u16()
        sid = b.u16()
        topic = b.string()
        encoding = b.string()
        schema = self.schemas.get(sid)
        if cid not in self.channels:
            self.channels[cid] = SalvageChannel(cid, topic, schema.name if schema else '', schema, encoding)
            self.counts.setdefault(cid, 0)

    def _chunk_messages(self, content: bytes, offset: int, complete: bool = True):
        """(log_time, channel, data) of a chunk's messages, sorted by log time. A chunk cut short
        (complete=False) gives the messages before the cut when it is not compressed."""
        try:
            b = _Buf(content)
            b.u64()
            b.u64()
            usize = b.u64()
            crc = b.u32()
            compression = b.string()
            csize = b.u64()
        except struct.error:
            return []
        payload = content[b.pos:b.pos + csize]
        if complete:
            try:
                data = _decompress(payload, compression, usize)
            except Exception as exc:  # noqa: BLE001 - zstd / lz4 errors
                raise SalvageDamage(offset, f'chunk does not decompress ({exc})') from None
            if len(data) != usize:
                raise SalvageDamage(offset, 'chunk size mismatch')
            if crc and zlib.crc32(data) != crc:
                raise SalvageDamage(offset, 'chunk checksum mismatch')
        elif compression == '':
            data = payload
        else:
            return []
        msgs = []
        try:
            for op, rec in self._inner(data):
                if op == OP_SCHEMA:
                    self._schema(rec)
                elif op == OP_CHANNEL:
                    self._channel(rec)
                elif op == OP_MESSAGE:
                    cid, _seq, log_time, _pub = struct.unpack_from('<HIQQ', rec, 0)
                    msgs.append((log_time, cid, rec[22:]))
        except struct.error as exc:
            if complete:
                raise SalvageDamage(offset, f'chunk content is corrupt ({exc})') from None
        msgs.sort(key=lambda m: m[0])    # stable: file order among equal times, as rosbags reads chunks
        return msgs

    def scan_channels(self) -> dict[int, SalvageChannel]:
        """Read the whole intact part once for its schemas, channels and message counts."""
        for ch, _log_time, _data in self.messages():
            self.counts[ch.id] = self.counts.get(ch.id, 0) + 1
        return self.channels

    def messages(self):
        """(channel, log_time_ns, data) of every intact message, in file (chunk) order."""
        self.damage = None
        with self.path.open('rb') as fh:
            try:
                for op, content, offset, complete in self._records(fh):
                    if op == OP_SCHEMA:
                        self._schema(content)
                    elif op == OP_CHANNEL:
                        self._channel(content)
                    elif op == OP_CHUNK:
                        for log_time, cid, data in self._chunk_messages(content, offset, complete):
                            ch = self.channels.get(cid)
                            if ch is not None:
                                yield ch, log_time, data
                    elif op == OP_MESSAGE:
                        cid, _seq, log_time, _pub = struct.unpack_from('<HIQQ', content, 0)
                        ch = self.channels.get(cid)
                        if ch is not None:
                            yield ch, log_time, content[22:]
            except SalvageDamage as dmg:
                self.damage = dmg
