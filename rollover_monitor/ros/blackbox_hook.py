"""The node's side of the black box (rollover_monitor.recordings.blackbox, written separately).

Time is the node's clock (arrival time, ``MonitorOutput.clock_ns``), never a header stamp: a
sender cannot push the windows (a message stamped a year ahead would otherwise open an event
whose end never comes). Every message the node receives or publishes goes through ``add`` (serialised to CDR with
``rclpy.serialization.serialize_message``, the bytes a bag stores); a level rising to WARNING or
worse calls ``trigger``; the tick timer calls ``poll`` so the post-event window is closed and
written even when inputs stop. The recorder is expected as
``BlackBox(pre_s, post_s, directory)`` with ``.add(topic, msgtype, stamp_ns, cdr_bytes)``,
``.trigger(stamp_ns, reason)``, ``.poll(stamp_ns)`` and ``.flush()``; the node asks for
``background=True`` (bags are written by the recorder's worker thread, the executor never
waits for a disk). The trigger rule is the pipeline's (``pipeline.should_trigger``: into
WARNING or DANGER, or a SENSOR_FAULT out of a running state), shared with the replay. When the module is missing
the hook is inert (and says so in the node diagnostic); a recorder that raises is counted,
never fatal.
"""
from __future__ import annotations

from rclpy.serialization import serialize_message



def _load_recorder():
    try:
        from rollover_monitor.recordings.blackbox import BlackBox
    except ImportError as exc:
        return None, f'{type(exc).__name__}: {exc}'
    return BlackBox, ''


class BlackBoxHook:
    def __init__(self, values: dict, logger, recorder_cls=None):
        self.logger = logger
        self.enabled = bool(values['blackbox.enabled'])
        self.pre_s = float(values['blackbox.pre_s'])
        self.post_s = float(values['blackbox.post_s'])
        self.directory = str(values['blackbox.directory'])
        self.errors = 0
        self.triggers = 0
        self.added = 0
        self.last_error = ''
        self.box = None
        if recorder_cls is None:
            recorder_cls, self.last_error = _load_recorder()
        self._cls = recorder_cls
        if self._cls is not None:
            try:
                try:
                    self.box = self._cls(self.pre_s, self.post_s, self.directory, background=True)
                except TypeError:
                    self.box = self._cls(self.pre_s, self.post_s, self.directory)
            except Exception as exc:  # noqa: BLE001
                self._fail('create', exc)

    @property
    def available(self) -> bool:
        return self.box is not None

    @property
    def active(self) -> bool:
        return self.enabled and self.box is not None

    def _fail(self, what, exc):
        self.errors += 1
        self.last_error = f'{what}: {type(exc).__name__}: {exc}'
        if self.errors <= 3 or self.errors % 1000 == 0:
            self.logger.error(f'black box {self.last_error} ({self.errors} errors)')

    def add(self, topic: str, msgtype: str, stamp_ns: int, msg) -> None:
        if not self.active:
            return
        try:
            self.box.add(topic, msgtype, int(stamp_ns), serialize_message(msg))
            self.added += 1
        except Exception as exc:  # noqa: BLE001
            self._fail('add', exc)

    def trigger(self, clock_ns: int, reason: str) -> None:
        """A black-box event (the pipeline's ``should_trigger`` rule) at `clock_ns`."""
        if not self.active:
            return
        try:
            self.box.trigger(int(clock_ns), reason)
            self.triggers += 1
        except Exception as exc:  # noqa: BLE001
            self._fail('trigger', exc)

    def poll(self, stamp_ns: int) -> None:
        if not self.active:
            return
        try:
            self.box.poll(int(stamp_ns))
        except Exception as exc:  # noqa: BLE001
            self._fail('poll', exc)

    def values(self) -> dict:
        out = {'blackbox_enabled': self.enabled, 'blackbox_available': self.available,
               'blackbox_messages': self.added, 'blackbox_triggers': self.triggers,
               'blackbox_directory': self.directory}
        box_errors = list(getattr(self.box, 'errors', []) or [])
        out['blackbox_errors'] = self.errors + len(box_errors)
        out['blackbox_bags'] = len(getattr(self.box, 'written', []) or [])
        if box_errors:
            out['blackbox_last_error'] = box_errors[-1]
        elif self.last_error:
            out['blackbox_last_error'] = self.last_error
        return out

    @property
    def failing(self) -> bool:
        return bool(self.errors or getattr(self.box, 'errors', None))

    def close(self) -> None:
        """Write an open event with what it has and wait for the writer (recorder.flush())."""
        if self.box is None:
            return
        fn = getattr(self.box, 'flush', None)
        if callable(fn):
            try:
                fn()
            except Exception as exc:  # noqa: BLE001
                self._fail('flush', exc)
