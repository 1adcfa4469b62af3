"""The replay's output side in a helper process: the output bag and the report plots.

:class:`OutputProcess` has :class:`~rollover_monitor.recordings.bag.BagWriter`'s ``write`` /
``close``; the replay calls it exactly where it would call a ``BagWriter``. Each write becomes a
record ``(topic, msgtype, bag time, CDR bytes)`` in a list (``write_fields``: the message's plain
fields instead of its bytes, serialised in the helper, which has CPU to spare); full lists (``CHUNK_RECORDS``)
are pickled through a pipe to the helper, which owns the ``BagWriter`` and makes the same
calls in the same order, so the bag is byte-identical to one written in the replay's process.
The first record of each (topic, type) is a connection record ``(topic, msgtype, None,
TopicInfo or None)``: the helper makes the connection there, as ``BagWriter.write`` does on first
use (the TopicInfo travels once per topic, not with every message).

What the ``BagWriter`` refuses because of the data (a bag time it cannot store) is checked here,
in the replay's process, with the same function (``bag.bag_time``) before the record is queued: the
replay stops at the same message, with the same error, as with an in-process writer. What is left
for the helper to fail on is the output itself (the bag cannot be created or written: permission,
a full disk, the directory removed) or the helper dying; that is reported as
:class:`OutputProcessError` (a ``BagWriteError``) naming the cause, at the next chunk sent or at the
end, and the helper is always joined or terminated.

:meth:`OutputProcess.send_report` hands the helper the report to draw after closing the bag
(``plot_report``'s keywords, the series as plain arrays), then :meth:`OutputProcess.finish` waits
for the helper's answer and joins it. The helper imports matplotlib in a thread of its own while
it writes (``_Preload``: about half a second, spent beside the writes, which share the helper's
core with it, instead of at the end), and draws ``FORKED_FIGURES`` (two of the six figures, about
half of the drawing time) in a forked child while it draws the others: the replay's process only
waits for the two, never loads matplotlib, and the figures are the same files. A child that
fails or is killed is named in the ``OutputProcessError``; the child is killed with the helper
(Linux ``PR_SET_PDEATHSIG``; elsewhere the helper draws every figure itself).

Start method (:func:`start_method`): ``fork`` (about 10 ms; the helper inherits the imported
modules) when the process runs no other Python thread and has not imported rclpy (whose DDS
threads are native, invisible to ``threading``: a forked child of a process with running threads
can inherit a lock held by one of them); otherwise ``forkserver`` (a clean process forked from a
server without those threads; a slower first start, and the helper imports what it needs itself,
about 0.5 s in which the replay may fill the pipe and wait). As for any program using
``forkserver`` or ``spawn``, a script that replays from a process with threads needs the
``if __name__ == '__main__':`` guard (the helper imports the main module).

The replay's process blocks on the helper only when the pipe is full (its buffer is raised to
``PIPE_BYTES``, about three chunks) and at the end.

Reading the bag in the helper (``source``, a :class:`BagSource`): the helper also reads the
input bag, in a thread of its own (``_Reader``), and sends the replay its events in chunks through
a third pipe (:meth:`OutputProcess.events`): ``bag_events.decoded_events`` of the bag, with each
message's bytes left out (``BagMessage`` with ``raw`` and ``info`` None). It keeps the bytes, and
the replay keeps a message in the output bag with :meth:`OutputProcess.copy` where it would write
it (a record ``(topic, msgtype, bag time, None)``, or, for a run of messages kept as they were read,
one record ``(None, None, count, None)``): the helper writes the messages it read next, so the
writes are the same calls in the same order and the bag is byte-identical. The
replay's process then never reads, parses or pickles the recording's bytes. The end of the bag
comes as a last chunk: the end, the ``DamagedRecordingError`` the reader raised (rebuilt here with
its figures) or what else stopped the reading (``bag_events.ReadFailure``, named as raised), so
the replay stops at the same message either way. No deadlock: the replay only ever waits for
events (which the reader thread sends regardless of the writes) or for room for its records
(which the helper's main thread takes regardless of the reader).
"""
from __future__ import annotations

import multiprocessing
import os
import pickle
import signal
import sys
import threading
import time
from collections import deque
from pathlib import Path
from types import SimpleNamespace
from typing import NamedTuple

from rollover_monitor.recordings.bag import BagMessage, BagReader, BagWriter, bag_time
from rollover_monitor.recordings.bagmsg import serialize
from rollover_monitor.recordings.bag_events import ReadFailure, bag_events, decoded_events
from rollover_monitor.recordings.collector import raise_young_threshold
from rollover_monitor.recordings.errors import BagWriteError, DamagedRecordingError

PRELOAD_AFTER_CHUNKS = 8       # the reader's chunks sent before the helper imports matplotlib
CHUNK_RECORDS = 1024          # ~0.35 MB of IMU records: per-record pipe cost about 1 us
CHUNK_EVENTS = 512            # ~0.14 MB of input events read in the helper
PIPE_BYTES = 1 << 20          # Linux pipe buffer asked for (the unprivileged maximum by default)
JOIN_TIMEOUT_S = 10.0
#: the report figures the helper draws in a forked child while it draws the other four: two of
#: the six, about half of the drawing time (each figure timed alone on the benchmark bag's
#: series, 22 Dec: overview 0.32 s, time to rollover 0.09 s, the other four 0.43 s together)
FORKED_FIGURES = ('overview.png', 'time_to_rollover.png')
_CLOSE = 'close'
_FINISH = 'finish'


class OutputProcessError(BagWriteError):
    """The helper process that writes the output bag (and draws the report) failed; the message
    names its cause."""


class BagSource(NamedTuple):
    """The input bag the helper reads (``BagReader(path, remap)``); `imu_bytes`: IMU messages may
    be read from their bytes (``BagReader.decodes_like_default``)."""

    path: str
    remap: dict
    imu_bytes: bool


def start_method() -> str:
    """'fork' when no other thread runs here (no Python thread, rclpy not imported), else 'forkserver'
    ('spawn' where there is none)."""
    methods = multiprocessing.get_all_start_methods()
    if 'fork' in methods and threading.active_count() == 1 and 'rclpy' not in sys.modules:
        return 'fork'
    return 'forkserver' if 'forkserver' in methods else 'spawn'


def _widen(conn) -> None:
    try:
        import fcntl
        fcntl.fcntl(conn.fileno(), fcntl.F_SETPIPE_SZ, PIPE_BYTES)
    except (ImportError, AttributeError, OSError):      # not Linux, or over the user's pipe limit: 64 KiB
        pass


class OutputProcess:
    """A ``BagWriter`` in a helper process (see the module docstring)."""

    def __init__(self, path, storage: str = 'mcap', method: str | None = None, source: BagSource | None = None):
        self.path = Path(path)
        self.storage = storage
        self.method = method or start_method()
        ctx = multiprocessing.get_context(self.method)
        data_r, data_w = ctx.Pipe(duplex=False)
        result_r, result_w = ctx.Pipe(duplex=False)
        _widen(data_w)
        events_r = events_w = None
        if source is not None:
            events_r, events_w = ctx.Pipe(duplex=False)
            _widen(events_w)
        # A forked child inherits every descriptor: it closes this side's ends first, or it would
        # never see the end of the data pipe if this process died.
        ours = tuple(c for c in (data_w, result_r, events_r) if c is not None) if self.method == 'fork' else ()
        self._proc = ctx.Process(target=_helper, args=(data_r, result_w, ours, str(self.path), storage,
                                                       events_w, source),
                                 name='replay-output', daemon=True)
        self._events = events_r
        self._buf: list = []
        self._run = 0                    # copies of messages as read, not yet in _buf (``copy``)
        self._keys: set = set()
        self._data = data_w
        self._result = result_r
        self.records = 0
        self.stats: dict | None = None
        self.closed = False
        self._finish_sent = False
        try:
            self._proc.start()
        except BaseException:
            for c in (data_r, data_w, result_r, result_w, events_r, events_w):
                if c is not None:
                    c.close()
            raise
        data_r.close()
        result_w.close()
        if events_w is not None:
            events_w.close()

    # ------------------------------------------------------------ BagWriter's interface
    def write(self, topic: str, msgtype: str, stamp_ns: int, raw, info=None) -> None:
        self._queue(topic, msgtype, stamp_ns, raw, info)

    def write_fields(self, topic: str, msgtype: str, stamp_ns: int, fields: dict) -> None:
        """``write`` of a message given as its plain fields (``bagmsg.serialize``'s dict): the helper
        serialises it, with the same function, where ``write`` would have written its bytes. The
        dict must not change after the call (the replay builds a new one for every message)."""
        self._queue(topic, msgtype, stamp_ns, fields)

    def copy(self, topic: str, msgtype: str, stamp_ns: int, read_topic: str | None = None) -> None:
        """Keep the next message the helper read (``source``) in the bag as `topic`, at `stamp_ns`
        (its bag time), where ``write`` would write it (the helper makes its connection, from the
        bag's definition). A message kept as it was read (`topic` is its `read_topic`) joins a run
        of such copies, sent as one record ``(None, None, count, None)`` before the next write:
        the helper writes the next `count` messages it read, each under its own topic and time."""
        t = bag_time(self.path, self.storage, topic, stamp_ns)      # refused here, as write refuses it
        self._keys.add((topic, msgtype))
        if topic == read_topic and t == stamp_ns:
            self._run += 1
            if self._run >= CHUNK_RECORDS:
                self._end_run()
            return
        self._end_run()
        buf = self._buf
        buf.append((topic, msgtype, t, None))
        if len(buf) >= CHUNK_RECORDS:
            self._send_records()

    def _end_run(self) -> None:
        """The run of copies so far as one record (``copy``), before any other record."""
        if self._run:
            buf = self._buf
            buf.append((None, None, self._run, None))
            self._run = 0
            if len(buf) >= CHUNK_RECORDS:
                self._send_records()

    def events(self):
        """The input bag's events, as the helper reads them (``source``; see the module docstring)."""
        loads, recv = pickle.loads, self._events.recv_bytes
        while True:
            try:
                chunk = loads(recv())
            except (EOFError, OSError):
                self._fail(self._receive())
            if type(chunk) is list:
                yield from chunk
                continue
            tag = chunk[0]
            if tag == 'end':
                return
            if tag == 'damaged':
                _tag, message, path, read, offset = chunk
                raise DamagedRecordingError(message, path=path, messages_read=read, offset=offset)
            raise ReadFailure(chunk[1], chunk[2])

    def close(self) -> None:
        """Send what is queued and tell the helper to close the bag (does not wait for it)."""
        if self.closed:
            return
        self.closed = True
        if self._events is not None:
            self._events.close()           # events not taken (a replay stopped early): the reader stops
        self._end_run()
        if self._buf:
            self._send_records()
        self._send((_CLOSE,))

    # ------------------------------------------------------------ the end
    def send_report(self, report: dict | None) -> None:
        """Hand the helper the report to draw after closing the bag (`report`: ``plot_report``'s
        keywords; ``names`` to draw only some figures); returns at once."""
        self.close()
        if self._finish_sent:
            return
        if report is not None:
            report = dict(report)
            report['series'] = report['series'].as_dict()     # plain arrays: the helper needs no replay module
            th = report['thresholds']
            report['thresholds'] = {k: getattr(th, k) for k in _fields(th)}
        self._finish_sent = True
        self._send((_FINISH, report))

    def finish(self) -> dict:
        """Wait for the helper and join it; returns its figures (records, CPU and wall seconds of its
        parts, how long this process waited: for benchmarks, not for outputs). Raises
        :class:`OutputProcessError` when it failed."""
        self.send_report(None)
        t0 = time.perf_counter()
        msg = self._receive()
        wait_s = time.perf_counter() - t0
        if msg is None or msg[0] != 'ok':
            self._fail(msg)
        self._proc.join(JOIN_TIMEOUT_S)
        self.stats = dict(msg[1], wait_s=wait_s, start_method=self.method)
        self.shutdown()
        return self.stats

    def shutdown(self) -> None:
        """Stop the helper if it still runs (a replay that ends in an exception) and release the pipes."""
        p = self._proc
        if p.is_alive():
            p.terminate()
            p.join(JOIN_TIMEOUT_S)
            if p.is_alive():
                p.kill()
                p.join()
        for c in (self._data, self._result, self._events):
            if c is not None:
                c.close()

    # ------------------------------------------------------------ internals
    def _queue(self, topic, msgtype, stamp_ns, payload, info=None):
        """Queue one record: the bytes (``write``) or the plain fields (``write_fields``)."""
        if self._run:
            self._end_run()
        buf = self._buf
        key = (topic, msgtype)
        if key not in self._keys:
            self._keys.add(key)
            buf.append((topic, msgtype, None, info))       # the connection, made before the time is checked
        buf.append((topic, msgtype, bag_time(self.path, self.storage, topic, stamp_ns), payload))
        if len(buf) >= CHUNK_RECORDS:
            self._send_records()

    def _send_records(self):
        buf, self._buf = self._buf, []
        self.records += len(buf)
        self._send(buf)
        if self._result.poll():            # the helper answers before the end only when it failed
            self._fail(self._receive())

    def _send(self, obj):
        try:
            self._data.send_bytes(pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL))
        except (BrokenPipeError, ConnectionResetError):    # the helper is gone: say why
            self._fail(self._receive())

    def _receive(self):
        """The helper's answer, or None if it died without one."""
        try:
            while not self._result.poll(0.5):
                if not self._proc.is_alive() and not self._result.poll(0):
                    return None
            return self._result.recv()
        except (EOFError, OSError):
            return None

    def _fail(self, msg):
        if msg is not None and msg[0] == 'error':
            _tag, phase, written, text = msg
            why = f'failed while {phase} ({written} records written): {text}'
        else:
            self._proc.join(JOIN_TIMEOUT_S)
            code = self._proc.exitcode
            how = f'was killed by signal {-code}' if code is not None and code < 0 else f'exited with code {code}'
            why = f'{how} without an answer'
        self.shutdown()
        raise OutputProcessError(f'{self.path}: the replay\'s output process {why}', path=self.path)


def _fields(obj):
    import dataclasses
    if dataclasses.is_dataclass(obj):
        return [f.name for f in dataclasses.fields(obj)]
    return list(vars(obj))


class _Preload(threading.Thread):
    """Imports the report's plotting (matplotlib, about half a second) in the helper while it
    writes, so that neither the end of the replay nor the replay's process pays for it. A failed
    import is raised where the report is drawn."""

    def __init__(self):
        super().__init__(name='replay-output-preload', daemon=True)
        self.error: BaseException | None = None

    def run(self):
        try:
            import rollover_monitor.plots.recording  # noqa: F401
        except BaseException as exc:  # noqa: BLE001 - raised when the report is drawn
            self.error = exc

    def join(self, timeout=None):
        if self.ident is not None:
            super().join(timeout)
        if self.error is not None:
            raise self.error


def _die_with_parent(parent: int) -> None:
    """In a forked child: be killed by the kernel when the parent dies (Linux ``PR_SET_PDEATHSIG``),
    so that terminating the helper also ends the figure it was waiting for; and leave at once if
    the parent is already gone."""
    try:
        import ctypes
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL, 0, 0, 0)      # 1 = PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent:
        os._exit(1)


def _draw(report) -> tuple:
    """Draw the report's figures: ``FORKED_FIGURES`` in a forked child, the others here at the
    same time (two cores: the replay's process only waits now). Returns (every figure drawn,
    those the child drew, the child's CPU seconds). Where there is no fork that dies with its
    parent (not Linux), all are drawn here."""
    from rollover_monitor.plots.recording import plot_report
    from rollover_monitor.plots.report_files import FIGURE_NAMES
    asked = report.get('names')
    unknown = sorted(set(asked or ()) - set(FIGURE_NAMES))
    if unknown:
        raise ValueError(f'unknown report figures {unknown}; known: {list(FIGURE_NAMES)}')
    names = [n for n in FIGURE_NAMES if asked is None or n in asked]
    forked = [n for n in names if n in FORKED_FIGURES]
    here = [n for n in names if n not in forked]
    if not (forked and here and hasattr(os, 'fork') and sys.platform.startswith('linux')):
        plot_report(**dict(report, names=names))
        return names, [], 0.0
    # no other Python thread runs here now (the preload is joined), so the child is a clean copy
    parent = os.getpid()
    r, w = os.pipe()
    try:
        pid = os.fork()
    except BaseException:
        os.close(r)
        os.close(w)
        raise
    if pid == 0:                                   # the child: its figures, then out (no cleanup)
        code = 0
        try:
            os.close(r)
            _die_with_parent(parent)
            plot_report(**dict(report, names=forked))
        except BaseException as exc:  # noqa: BLE001 - the text goes to the helper
            code = 1
            try:
                os.write(w, f'{type(exc).__name__}: {exc}'.encode()[:4000])
            except OSError:
                pass
        finally:
            os._exit(code)
    os.close(w)
    try:
        plot_report(**dict(report, names=here))
    finally:
        with os.fdopen(r, 'rb') as fh:
            text = fh.read().decode(errors='replace')
        _pid, status, usage = os.wait4(pid, 0)
    if status != 0:
        how = (f'was killed by signal {os.WTERMSIG(status)}' if os.WIFSIGNALED(status)
               else f'exited with code {os.WEXITSTATUS(status)}')
        raise RuntimeError(f'the process drawing {", ".join(forked)} {how}' + (f': {text}' if text else ''))
    return names, forked, usage.ru_utime + usage.ru_stime


class _Reader(threading.Thread):
    """Reads the input bag in the helper (``BagSource``): its events go to the replay in chunks,
    each message's bytes wait in `pending` until the replay keeps it (``OutputProcess.copy``)."""

    def __init__(self, source: BagSource, events, pending: deque, then=None):
        super().__init__(name='replay-input', daemon=True)
        self.source, self.conn, self.pending = source, events, pending
        self.read_s = 0.0
        self._then = then          # called once, after the first PRELOAD_AFTER_CHUNKS chunks (or at the end)

    def _go_on(self):
        then, self._then = self._then, None
        if then is not None:
            then()

    def run(self):
        t0 = time.perf_counter()
        send = self.conn.send_bytes
        dumps, proto = pickle.dumps, pickle.HIGHEST_PROTOCOL
        keep = self.pending.append
        chunk = []
        sent = 0
        end = ('end',)
        reader = None
        try:
            try:
                src = self.source
                reader = BagReader(src.path, src.remap)
                for key, order, seq, kind, m, extra in decoded_events(bag_events(reader.messages(), False, src.imu_bytes),
                                                                       reader.deserialize):
                    keep(m)
                    chunk.append((key, order, seq, kind, BagMessage(m.topic, m.msgtype, m.log_ns, None, None), extra))
                    if len(chunk) >= CHUNK_EVENTS:
                        send(dumps(chunk, proto))
                        chunk = []
                        sent += 1
                        if sent == PRELOAD_AFTER_CHUNKS:
                            self._go_on()
            except DamagedRecordingError as exc:
                end = ('damaged', str(exc), exc.path, exc.messages_read, exc.offset)
            except Exception as exc:  # noqa: BLE001 - corrupt data: the replay stops there, as in its own process
                end = ('failed', getattr(exc, 'type_name', type(exc).__name__), str(exc))
            finally:
                if reader is not None:
                    reader.close()
            if chunk:
                send(dumps(chunk, proto))
            send(dumps(end, proto))
        except OSError:          # the replay stopped taking events (it ended early): nothing to tell
            pass
        finally:
            self.conn.close()
            self.read_s = time.perf_counter() - t0
            self._go_on()


def _helper(data, result, ours, path, storage, events=None, source=None):
    """The helper process: the BagWriter (and, with a `source`, the reader of the input bag), then
    its report figures; one answer at the end (or at the first failure, after which it reads and
    drops what comes until the pipe closes)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)        # Ctrl-C is the replay's: it stops this process
    raise_young_threshold()                              # as in the replay's process
    for c in ours:
        c.close()
    perf = time.perf_counter
    stats = {'records': 0, 'write_s': 0.0, 'close_s': 0.0, 'report_s': 0.0, 'report': [], 'report_forked': [],
             'report_child_cpu_s': 0.0}
    phase = 'creating the bag'
    n = 0
    preload = _Preload()
    pending = deque()
    # With a reader, the import waits until the replay has its first events (both want this
    # process' one interpreter lock at the start).
    reader = None if source is None else _Reader(source, events, pending, then=preload.start)
    try:
        writer = BagWriter(path, storage)
        if reader is not None:
            reader.start()
        else:
            preload.start()
        write, connect = writer.write, writer.connect
        loads = pickle.loads
        recv = data.recv_bytes
        take = pending.popleft
        phase = 'writing'
        while True:
            msg = loads(recv())
            if type(msg) is not list:
                break
            t0 = perf()
            for topic, msgtype, stamp, raw in msg:
                if topic is None:                    # a run of `stamp` messages this process read, kept as read
                    for _ in range(stamp):
                        m = take()
                        write(m.topic, m.msgtype, m.log_ns, m.raw, m.info)
                        n += 1
                    continue
                if stamp is None:
                    connect(topic, msgtype, raw)
                    continue
                if raw is None:                      # a message this process read: the next one
                    m = take()
                    if m.msgtype != msgtype:
                        raise RuntimeError(f'copy out of step: {topic} ({msgtype}) asked, {m.topic} ({m.msgtype}) read')
                    write(topic, msgtype, stamp, m.raw, m.info)
                elif type(raw) is dict:              # plain fields (write_fields): serialised here
                    write(topic, msgtype, stamp, serialize(msgtype, raw))
                else:
                    write(topic, msgtype, stamp, raw)
                n += 1
            stats['write_s'] += perf() - t0
            stats['records'] = n
        if msg[0] != _CLOSE:
            raise RuntimeError(f'unexpected message {msg[0]!r} before the bag was closed')
        if reader is not None:
            # ended: every event sent, or the replay closed its end of the events (the figures
            # below fork, which wants no other thread running here)
            reader.join(JOIN_TIMEOUT_S)
            stats['read_s'] = reader.read_s
        phase = 'closing the bag'
        t0 = perf()
        writer.close()
        stats['close_s'] = perf() - t0
        msg = loads(recv())
        report = msg[1]
        if report:
            phase = 'drawing the report'
            t0 = perf()
            preload.join()
            report['series'] = SimpleNamespace(**report['series'])
            report['thresholds'] = SimpleNamespace(**report['thresholds'])
            stats['report'], stats['report_forked'], stats['report_child_cpu_s'] = _draw(report)
            stats['report_s'] = perf() - t0
        stats['cpu_s'] = time.process_time()
        result.send(('ok', stats))
    except BaseException as exc:  # noqa: BLE001 - everything goes back to the replay, named
        text = f'{type(exc).__name__}: {exc}'
        try:
            result.send(('error', phase, n, text))
        except OSError:
            return
        try:
            while True:
                data.recv_bytes()
        except (EOFError, OSError):
            pass
