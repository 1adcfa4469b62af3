"""Helpers of the replay tests that compare output files: a bag's connections and messages, a
directory's files, the replay's helper processes."""
import multiprocessing
from pathlib import Path

from rosbags.highlevel import AnyReader

from rollover_monitor.recordings import bagmsg


def read_all(bag_dir):
    """(sorted connections (topic, type, definition, digest, extension), every message
    (topic, type, time, bytes) in the bag's order)."""
    with AnyReader([Path(bag_dir)], default_typestore=bagmsg.typestore()) as r:
        conns = sorted((c.topic, c.msgtype, c.msgdef.data, c.digest, str(c.ext)) for c in r.connections)
        return conns, [(c.topic, c.msgtype, t, bytes(raw)) for c, t, raw in r.messages()]


def files(out: Path) -> dict:
    """{relative path: bytes} of every file under `out`."""
    return {p.relative_to(out).as_posix(): p.read_bytes() for p in sorted(out.rglob('*')) if p.is_file()}


def no_helper_left() -> bool:
    return multiprocessing.active_children() == []
