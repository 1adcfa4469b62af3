"""Thin adapter around rosbags: read a rosbag2 bag (mcap or sqlite3) and write one.

Reading: ``BagReader(path, remap)`` opens a bag directory (or a bare ``.mcap`` / ``.db3`` file)
with ``rosbags.highlevel.AnyReader``; topic names are remapped as they are read
(``--remap /old=/new``). A damaged MCAP file (no footer: a recorder that lost power, a copy cut
short) is read with :mod:`mcap_salvage` up to the damage, and iteration then raises
:class:`DamagedRecordingError`; a damaged sqlite3 file cannot be read at all (sqlite's page tree
is not a stream) and raises at open.

Writing: ``BagWriter(path, storage)`` creates a rosbag2 bag (version 9) with one connection per
(topic, type), made on first use; mcap (default) or sqlite3.
"""
from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator, NamedTuple

from rosbags.highlevel import AnyReader
from rosbags.interfaces import Nodetype, Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
from rosbags.typesys import get_types_from_idl, get_types_from_msg

from rollover_monitor import topics as topic_table
from rollover_monitor.recordings import bagmsg
from rollover_monitor.recordings.errors import (BagOpenError, BagWriteError, DamagedRecordingError, RecordingError,
                                                RemapError)
from rollover_monitor.recordings.mcap_salvage import MAGIC, McapSalvage
from rollover_monitor.yaml_file import YamlFileError, load_yaml_file

STORAGES = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
_DEFAULT_TIME = QosTime(0, 0)


def _qos(depth, reliability, durability) -> Qos:
    return Qos(QosHistory.KEEP_LAST, depth, reliability, durability, _DEFAULT_TIME, _DEFAULT_TIME,
               QosLiveliness.AUTOMATIC, _DEFAULT_TIME, False)


#: the offered QoS of the node's topics (ros/messages.py), by topics.QOS kind, for the bag channels
OFFERED_QOS = {
    'sensor': _qos(5, QosReliability.BEST_EFFORT, QosDurability.VOLATILE),
    'latched': _qos(1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL),
    'diagnostics': _qos(10, QosReliability.RELIABLE, QosDurability.VOLATILE),
}
_SUFFIX = {'.mcap': 'mcap', '.db3': 'sqlite3'}
METADATA_MAX_BYTES = 16 << 20      # a split bag of many files lists each with its topics


def parse_remap(rules) -> dict:
    """['/old=/new', ...] -> {'/old': '/new'}; raises RemapError naming the bad rule."""
    out = {}
    for rule in rules or ():
        old, sep, new = str(rule).partition('=')
        old, new = old.strip(), new.strip()
        if not sep or not old.startswith('/') or not new.startswith('/') or len(old) < 2 or len(new) < 2:
            raise RemapError(f'remap rule {rule!r} is not of the form /old_topic=/new_topic')
        if old in out and out[old] != new:
            raise RemapError(f'remap rules give {old} two names: {out[old]} and {new}')
        out[old] = new
    return out


@dataclass(frozen=True)
class TopicInfo:
    """One topic of a recording (after remapping)."""

    name: str
    original: str
    msgtype: str
    count: int | None
    msgdef: str = ''
    msgdef_format: str = 'ros2msg'
    digest: str = ''


class BagMessage(NamedTuple):
    """One message as stored (immutable; one per message read, so built cheaply)."""

    topic: str            # remapped name
    msgtype: str
    log_ns: int           # the bag's receive time stamp
    raw: bytes            # CDR bytes
    info: TopicInfo

    def __reduce__(self):
        # unpickled by tuple.__new__ itself, not through the named tuple's Python-level
        # __new__: the replay receives one per input message from its helper
        return tuple.__new__, (BagMessage, tuple(self))


def _storage_file(path: Path):
    """(storage name, file) of a bag directory or file; None if neither."""
    if path.is_file():
        kind = _SUFFIX.get(path.suffix.lower())
        if kind is None:
            with path.open('rb') as fh:
                kind = 'mcap' if fh.read(len(MAGIC)) == MAGIC else None
        return (kind, path) if kind else None
    if path.is_dir():
        for suffix, kind in _SUFFIX.items():
            files = sorted(path.glob(f'*{suffix}'))
            if files:
                return kind, files[0]
    return None


class BagReader:
    """Messages of one rosbag2 recording in the bag's order (receive time), topics remapped."""

    def __init__(self, path, remap: dict | None = None, ts=None):
        self.path = Path(path)
        self.remap = dict(remap or {})
        self.ts = ts or bagmsg.typestore()
        self._reader = None
        self._salvage: McapSalvage | None = None
        self.open_error: str | None = None
        self.unreadable_files: list[tuple[Path, str]] = []     # storage files of a split bag left out
        self.messages_read = 0
        if not self.path.exists():
            raise BagOpenError(f'{self.path}: no such bag (a rosbag2 directory or an .mcap / .db3 file)',
                               path=self.path)
        found = _storage_file(self.path)
        if found is None:
            raise BagOpenError(f'{self.path}: not a rosbag2 bag (no .mcap or .db3 storage file)', path=self.path)
        self.storage, self.storage_file = found
        if self.path.is_dir() and (self.path / 'metadata.yaml').is_file():
            # rosbags' YAML parser expands aliases without limit: check the file first.
            try:
                load_yaml_file(self.path / 'metadata.yaml', max_bytes=METADATA_MAX_BYTES)
            except YamlFileError as exc:
                raise BagOpenError(f'{self.path}: bad metadata.yaml: {exc.problem}', path=self.path) from None
        self._open()

    # ------------------------------------------------------------ opening
    def _try_open(self, targets, errors):
        try:
            reader = AnyReader(list(targets), default_typestore=self.ts)
            reader.open()
        except Exception as exc:  # noqa: BLE001 - AnyReaderError and storage errors
            errors.append(f'{exc}'.strip().splitlines()[0] if str(exc).strip() else type(exc).__name__)
            return None
        return reader

    def _open(self):
        errors = []
        targets = [[self.path]]
        files = self._storage_files()
        if self.path.is_dir():
            targets.append(files if len(files) > 1 else [self.storage_file])
        for target in targets:
            reader = self._try_open(target, errors)
            if reader is not None:
                self._reader = reader
                self.topics = self._topics_from_reader(reader)
                return
        if self.path.is_dir() and len(files) > 1:
            # A split bag with a damaged file: read every file that opens, report the others.
            good = []
            for f in files:
                one = self._try_open([f], errors)
                if one is None:
                    self.unreadable_files.append((f, errors[-1]))
                else:
                    one.close()
                    good.append(f)
            reader = self._try_open(good, errors) if good else None
            if reader is not None:
                self._reader = reader
                self.topics = self._topics_from_reader(reader)
                return
        self.open_error = errors[-1] if errors else 'unknown error'
        if self.storage == 'mcap':
            salvage = McapSalvage(self.storage_file)
            channels = salvage.scan_channels()
            if channels:
                self._salvage = salvage
                self.topics = self._topics_from_salvage(salvage)
                return
        raise BagOpenError(f'{self.storage_file}: cannot open the {self.storage} bag: {self.open_error}',
                           path=self.storage_file)

    def _name(self, topic):
        return self.remap.get(topic, topic)

    def _topics_from_reader(self, reader) -> dict:
        topics = {}
        for conn in reader.connections:
            name = self._name(conn.topic)
            fmt = 'ros2idl' if getattr(conn.msgdef.format, 'name', '') == 'IDL' else 'ros2msg'
            prev = topics.get(name)
            count = conn.msgcount + (prev.count if prev and prev.msgtype == conn.msgtype else 0)
            if prev is not None and prev.msgtype != conn.msgtype:
                raise RecordingError(f'{self.path}: topic {name} carries two types: {prev.msgtype} and {conn.msgtype}',
                                     path=self.path, topic=name)
            topics[name] = TopicInfo(name, conn.topic, conn.msgtype, count, conn.msgdef.data, fmt, conn.digest)
        return topics

    def _topics_from_salvage(self, salvage) -> dict:
        topics = {}
        for cid, ch in sorted(salvage.channels.items()):
            name = self._name(ch.topic)
            schema = ch.schema
            fmt = 'ros2idl' if schema and schema.encoding == 'ros2idl' else 'ros2msg'
            count = salvage.counts.get(cid, 0) + (topics[name].count if name in topics else 0)
            topics[name] = TopicInfo(name, ch.topic, ch.msgtype, count, schema.data if schema else '', fmt, '')
        return topics

    # ------------------------------------------------------------ facts
    @property
    def damaged(self) -> bool:
        """True when the bag is read by the salvage reader (its index or footer is missing)."""
        return self._salvage is not None

    @property
    def message_count(self) -> int | None:
        counts = [t.count for t in self.topics.values()]
        return None if any(c is None for c in counts) else sum(counts)

    def describe_topics(self) -> str:
        ordered = sorted(self.topics.values(), key=lambda t: t.name)
        return ', '.join(f'{t.name} ({t.msgtype}, {t.count} msgs)' for t in ordered) or 'none'

    # ------------------------------------------------------------ reading
    def messages(self) -> Iterator[BagMessage]:
        """Every message; on damage, yields all intact ones first, then raises DamagedRecordingError."""
        self.messages_read = 0
        if self._salvage is not None:
            by_topic = {t.original: t for t in self.topics.values()}
            for ch, log_ns, raw in self._salvage.messages():
                info = by_topic.get(ch.topic)
                if info is None:
                    continue
                self.messages_read += 1
                yield BagMessage(info.name, ch.msgtype, log_ns, raw, info)
            dmg = self._salvage.damage
            if dmg is None:          # the data section is complete; only the summary / footer is missing
                return
            raise DamagedRecordingError(
                f'{self.storage_file}: damaged mcap ({dmg.why} at byte {dmg.offset} of {self._salvage.size}); '
                f'{self.messages_read} messages before the damage were replayed', path=self.storage_file,
                messages_read=self.messages_read, offset=dmg.offset)
        by_topic = {t.original: t for t in self.topics.values()}
        try:
            for conn, log_ns, raw in self._reader.messages():
                info = by_topic[conn.topic]
                self.messages_read += 1
                yield BagMessage(info.name, conn.msgtype, log_ns, bytes(raw), info)
        except Exception as exc:  # noqa: BLE001 - ReaderError, sqlite3.DatabaseError, zstd errors
            raise DamagedRecordingError(
                f'{self.storage_file}: damaged {self.storage} bag after {self.messages_read} messages: '
                f'{str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__}',
                path=self.storage_file, messages_read=self.messages_read) from None
        if self.unreadable_files:
            bad = '; '.join(f'{f.name}: {why}' for f, why in self.unreadable_files)
            raise DamagedRecordingError(
                f'{self.path}: {len(self.unreadable_files)} of {len(self._storage_files())} storage files cannot be '
                f'read ({bad}); the {self.messages_read} messages of the others were replayed', path=self.path,
                messages_read=self.messages_read)
        expected = self.expected_messages()
        if expected is not None and self.messages_read < expected:
            # Messages the storage holds but the reader could not deliver: rows whose topic is
            # gone (an emptied sqlite topics table), chunks that decode to fewer records.
            raise DamagedRecordingError(
                f'{self.storage_file}: damaged {self.storage} bag: it holds {expected} messages, '
                f'{self.messages_read} could be read', path=self.storage_file, messages_read=self.messages_read)

    def expected_messages(self) -> int | None:
        """How many messages the bag says it holds: its index (metadata / mcap statistics) and, for
        sqlite3, the rows of the messages table; the largest of what is known."""
        known = [self.message_count] if self.message_count is not None else []
        if self.storage == 'sqlite3':
            known += _sqlite_rows(self._storage_files())
        return max(known) if known else None

    def _storage_files(self) -> list:
        if self.path.is_dir():
            return sorted(self.path.glob('*.db3' if self.storage == 'sqlite3' else '*.mcap'))
        return [self.path]

    def decodes_like_default(self, msgtype: str) -> bool:
        """True when this reader decodes `msgtype` with the same field definitions, nested types
        included, as the package's typestore (rosbags decodes with the definitions stored in the
        bag; a bag may carry its own version of a type)."""
        ts = self._reader.typestore if self._reader is not None else self.ts
        ref = self.ts
        todo, seen = [msgtype], set()
        while todo:
            name = todo.pop()
            if name in seen:
                continue
            seen.add(name)
            mine, theirs = ts.fielddefs.get(name), ref.fielddefs.get(name)
            if mine is None or mine != theirs:
                return False
            for _field, desc in mine[1]:
                todo.extend(_nested_types(desc))
        return True

    def deserialize(self, raw, msgtype):
        if self._reader is not None:
            return self._reader.deserialize(raw, msgtype)
        return self.ts.deserialize_cdr(raw, msgtype)

    def close(self):
        if self._reader is not None:
            try:
                self._reader.close()
            except Exception:  # noqa: BLE001
                pass
            self._reader = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def _nested_types(desc) -> list:
    """The message type names a rosbags field description refers to (directly or as elements)."""
    node, sub = desc
    if int(node) == int(Nodetype.NAME):
        return [sub]
    if int(node) in (int(Nodetype.ARRAY), int(Nodetype.SEQUENCE)):
        return _nested_types(sub[0])
    return []


def _sqlite_rows(files) -> list:
    """[total rows of the messages tables] of sqlite3 storage files ([] when one cannot be read)."""
    import sqlite3
    total = 0
    for f in files:
        try:
            con = sqlite3.connect(f'file:{f}?mode=ro', uri=True)
            try:
                total += int(con.execute('SELECT COUNT(*) FROM messages').fetchone()[0])
            finally:
                con.close()
        except sqlite3.Error:
            return []
    return [total]


def is_bag_dir(path: Path) -> bool:
    """A directory that holds only rosbag2 files (metadata.yaml, .mcap, .db3 and sqlite side files)."""
    path = Path(path)
    if not path.is_dir():
        return False
    names = [p for p in path.iterdir()]
    ok = {'.mcap', '.db3', '.yaml', '.db3-shm', '.db3-wal', '.zstd'}
    return bool(names) and all(p.is_file() and (p.suffix in ok or p.name.endswith(('-shm', '-wal'))) for p in names)


def remove_bag(path: Path) -> None:
    """Delete an earlier output bag; refuses a directory that holds anything but bag files."""
    path = Path(path)
    if not path.exists():
        return
    if not is_bag_dir(path):
        raise BagWriteError(f'{path} exists and is not a bag written by this program: not overwriting', path=path)
    shutil.rmtree(path)


#: the bag times each storage can hold: mcap's are uint64, sqlite3's a signed 64-bit INTEGER
TIME_LIMIT_NS = {'mcap': 1 << 64, 'sqlite3': 1 << 63}


def bag_time(path, storage: str, topic: str, stamp_ns) -> int:
    """`stamp_ns` as the int a bag of `storage` stores; BagWriteError for a time it cannot hold
    (checked before anything is written, so a refused message leaves no trace in the bag)."""
    if type(stamp_ns) is int and 0 <= stamp_ns < TIME_LIMIT_NS[storage]:
        return stamp_ns                   # the usual time: nothing to convert or refuse
    stamp_ns = int(stamp_ns)
    if stamp_ns < 0:
        raise BagWriteError(f'{path}: {topic}: a bag time cannot be negative ({stamp_ns} ns)', path=path, topic=topic)
    if stamp_ns >= TIME_LIMIT_NS[storage]:
        raise BagWriteError(f'{path}: {topic}: a bag time of {stamp_ns} ns does not fit a {storage} bag', path=path,
                            topic=topic)
    return stamp_ns


class BagWriter:
    """A rosbag2 bag being written through rosbags' public ``Writer``; connections are made on
    first use of a (topic, type).

    No fast path: writing MCAP records through rosbags' ``McapWriter`` internals (as this class once
    did) gave 0.78 M Float64 messages/s of CPU time against 0.34 M through the public ``Writer``
    (``bench/bench_bag_writer.py``). A replay writes about ten outputs per input message and an
    input costs about 330 us, so the private path saved under 4 %: not worth depending on rosbags'
    private attributes.
    """

    def __init__(self, path, storage: str = 'mcap', compress: bool = False, ts=None):
        if storage not in STORAGES:
            raise BagWriteError(f'unknown storage {storage!r}: choose mcap or sqlite3', path=path)
        self.path = Path(path)
        self.storage = storage
        self.ts = ts or bagmsg.typestore()
        self._conns = {}
        self.counts: dict[str, int] = {}
        self._extra_ts = None
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._writer = Writer(self.path, version=9, storage_plugin=STORAGES[storage])
            if compress and storage == 'mcap':
                self._writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
            self._writer.open()
        except Exception as exc:  # noqa: BLE001 - WriterError, OSError
            raise BagWriteError(f'cannot create bag {self.path}: {exc}', path=self.path) from None
        self.closed = False

    def set_custom_data(self, key: str, value: str) -> None:
        self._writer.set_custom_data(key, str(value))

    def _connection(self, topic, msgtype, msgdef='', msgdef_format='ros2msg', digest=''):
        key = (topic, msgtype)
        conn = self._conns.get(key)
        if conn is not None:
            return conn
        kind = topic_table.QOS.get(topic)
        qos = (OFFERED_QOS[kind],) if kind in OFFERED_QOS else ()
        try:
            if msgtype in self.ts.types:
                conn = self._writer.add_connection(topic, msgtype, typestore=self.ts, offered_qos_profiles=qos)
            else:
                conn = self._writer.add_connection(topic, msgtype, msgdef=msgdef or '',
                                                   rihs01=digest or self._hash(msgtype, msgdef, msgdef_format),
                                                   offered_qos_profiles=qos)
        except Exception as exc:  # noqa: BLE001
            raise BagWriteError(f'{self.path}: cannot add topic {topic} ({msgtype}): {exc}', path=self.path,
                                topic=topic) from None
        self._conns[key] = conn
        self.counts.setdefault(topic, 0)
        return conn

    def _hash(self, msgtype, msgdef, fmt):
        """RIHS01 hash of a type the Jazzy typestore does not know, from its stored definition."""
        if not msgdef:
            return 'RIHS01_' + '0' * 64
        try:
            from rosbags.typesys import Stores, get_typestore
            if self._extra_ts is None:
                self._extra_ts = get_typestore(Stores.ROS2_JAZZY)
            types = get_types_from_idl(msgdef) if fmt == 'ros2idl' else get_types_from_msg(msgdef, msgtype)
            self._extra_ts.register(types)
            return self._extra_ts.hash_rihs01(msgtype)
        except Exception:  # noqa: BLE001 - a definition rosbags cannot parse: keep the data, no hash
            return 'RIHS01_' + '0' * 64

    def connect(self, topic: str, msgtype: str, info: TopicInfo | None = None):
        """The connection of (topic, msgtype), made on first use (from `info`'s definition for a type
        the typestore does not know)."""
        conn = self._conns.get((topic, msgtype))
        if conn is None:
            conn = self._connection(topic, msgtype, *((info.msgdef, info.msgdef_format, info.digest) if info else ()))
        return conn

    def write(self, topic: str, msgtype: str, stamp_ns: int, raw, info: TopicInfo | None = None) -> None:
        conn = self._conns.get((topic, msgtype))
        if conn is None:
            conn = self.connect(topic, msgtype, info)
        self._writer.write(conn, bag_time(self.path, self.storage, topic, stamp_ns), raw)
        self.counts[topic] += 1

    def close(self) -> None:
        if self.closed:
            return
        self.closed = True
        try:
            self._writer.close()
        except Exception as exc:  # noqa: BLE001
            raise BagWriteError(f'cannot finish bag {self.path}: {exc}', path=self.path) from None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
