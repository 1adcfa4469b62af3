"""The node's own CAN input: a python-can reader thread -> J1939 decoding -> the executor thread.

Threading. ``CanFrameSource.start`` reads the bus (or a candump/ASC log with its timing) in a
daemon thread. That thread only stamps and decodes each frame (the decoder belongs to it) and
appends the decoded values to a bounded deque, then triggers a guard condition. The guard
condition's callback runs in the executor thread: it drains the deque and hands each batch to
``on_values`` (which publishes /can/* and feeds the monitor). The monitor, the publishers and the
black box are therefore only touched by the executor thread, and a CAN value reaches the
monitor with no polling delay.

Stamps. Each frame is stamped with the node's clock when the reader thread receives it (what a
ROS CAN driver puts in header.stamp), not with the bus or log timestamp: the IMU stamps and
the CAN stamps are then on the same time base, live, in sim time and when a CAN log from
another day is replayed.

A bus or log that cannot be opened (or that fails later) is an ERROR diagnostic; the node keeps
running and retries every ``RETRY_S`` seconds of steady time. A log is opened once: a finished
or failed log is never reopened (its frames would be published again as fresh).
"""
from __future__ import annotations

import collections
import time

from rclpy.clock import Clock, ClockType

from rollover_monitor.monitor import DIAG_ERROR, DIAG_OK, DIAG_WARN, Diagnostic, diagnostic_strings

RETRY_S = 5.0
MAX_BATCHES = 2000          # decoded batches waiting for the executor before the oldest are dropped
SILENT_WARN_S = 1.0         # no frame at all for this long: WARN
#: decoder counters shown in the diagnostic, in this order
DECODER_KEYS = ('frames', 'decoded', 'values', 'unknown_id', 'malformed', 'not_available', 'error_flag',
                'out_of_range', 'non_extended', 'direction_unknown')
SOURCE_KEYS = ('error_frames', 'remote_frames', 'callback_errors', 'lines', 'bad_lines', 'bad_timestamps',
               'timestamp_outliers')


class CanInput:
    """Owns the decoder, the frame source and the hand-over to the executor thread."""

    def __init__(self, node, values: dict, on_values, diag_name: str):
        self.node = node
        self.on_values = on_values
        self.diag_name = diag_name
        self.hardware_id = str(values.get('hardware_id', 'tractor'))
        self.interface = str(values['can.interface'])
        self.channel = str(values['can.channel'])
        self.log_file = str(values.get('can.log_file', '') or '')
        self.dbc_file = str(values.get('dbc_file', '') or '') or None
        self._clock = node.get_clock()
        self._pending = collections.deque()
        self.dropped = 0
        self.batches = 0
        self.source = None
        self.decoder = None
        self.state = 'closed'
        self.last_error = ''
        self.opened = 0
        self.last_frame_mono = None
        self._reported = {'malformed': 0, 'error_flag': 0}
        self._closed = False
        self._guard = node.create_guard_condition(self._drain)
        try:
            from rollover_monitor.can.decode import J1939Decoder
            self.decoder = J1939Decoder(self.dbc_file)
        except Exception as exc:  # noqa: BLE001 - CanDecodeError: no DBC, no decoding, node runs
            self.state = 'no decoder'
            self.last_error = f'{type(exc).__name__}: {exc}'
            node.get_logger().error(f'CAN decoding disabled: {self.last_error}')
            return
        self._open()
        self._retry = node.create_timer(RETRY_S, self._retry_open, clock=Clock(clock_type=ClockType.STEADY_TIME))

    # ------------------------------------------------------------ source
    @property
    def description(self) -> str:
        return self.log_file if self.log_file else f'{self.interface}:{self.channel}'

    def _open(self):
        from rollover_monitor.canbus.reader import CanFrameSource
        try:
            if self.log_file:
                src = CanFrameSource.from_log(self.log_file, realtime=True)
            else:
                src = CanFrameSource.from_bus(self.interface, self.channel)
        except Exception as exc:  # noqa: BLE001 - CanSourceError, and anything python-can throws
            self.state = 'cannot open'
            self.last_error = f'{type(exc).__name__}: {exc}'
            self.node.get_logger().error(f'CAN {self.description}: {self.last_error} (retrying every {RETRY_S:g} s)')
            return False
        self.source = src
        self.state = 'open'
        self.opened += 1
        src.start(self._on_frame, on_error=self._on_error, on_end=self._on_end)
        self.node.get_logger().info(f'CAN input on {src.description}')
        return True

    def _retry_open(self):
        if self._closed or self.state not in ('cannot open', 'failed'):
            return
        if self.log_file and self.opened:
            # A log that was opened is never read again from its start: that would publish its
            # first frames as fresh. A bad line does not end it (it is skipped and counted); a
            # read error does, and stays an ERROR with its reason.
            return
        if self.source is not None:
            self.source.close()
            self.source = None
        self._open()

    # CAN reader thread ---------------------------------------------------
    def _on_frame(self, _bus_stamp_ns, arbitration_id, data, is_extended):
        stamp = self._clock.now().nanoseconds
        self.last_frame_mono = time.monotonic()
        values = self.decoder.decode(stamp, arbitration_id, data, is_extended)
        if not values:
            return
        if len(self._pending) >= MAX_BATCHES:
            self._pending.popleft()
            self.dropped += 1
        self._pending.append(values)
        if not self._closed:
            self._guard.trigger()

    def _on_error(self, exc):
        self.state = 'failed'
        self.last_error = f'{type(exc).__name__}: {exc}'

    def _on_end(self):
        self.state = 'log finished'

    # executor thread -----------------------------------------------------
    def _drain(self):
        while self._pending:
            try:
                batch = self._pending.popleft()
            except IndexError:
                break
            self.batches += 1
            self.on_values(batch)

    # ------------------------------------------------------------ diagnostics
    def counters(self) -> dict:
        out = dict.fromkeys(DECODER_KEYS, 0)
        if self.decoder is not None:
            dec = dict(self.decoder.counters)
            out.update({k: dec.get(k, 0) for k in DECODER_KEYS})
        src = dict(self.source.counters) if self.source is not None else {}
        out.update({k: src.get(k, 0) for k in SOURCE_KEYS})
        out['queue_dropped'] = self.dropped
        return out

    def diagnostic(self) -> Diagnostic:
        c = self.counters()
        values = {'source': self.description, 'interface': self.interface if not self.log_file else 'log',
                  'channel': self.channel if not self.log_file else '', 'state': self.state,
                  'dbc_file': self.dbc_file or '(bundled)', 'opened': self.opened}
        values.update(c)
        age = None if self.last_frame_mono is None else time.monotonic() - self.last_frame_mono
        values['frame_age_s'] = 'inf' if age is None else f'{age:.3f}'
        if self.last_error:
            values['last_error'] = self.last_error
        new_bad = {k: c[k] - self._reported[k] for k in self._reported}
        self._reported = {k: c[k] for k in self._reported}
        if self.state in ('no decoder', 'cannot open', 'failed'):
            level, msg = DIAG_ERROR, f'{self.state}: {self.last_error}'
        elif self.state == 'log finished':
            level, msg = DIAG_WARN, 'CAN log finished'
        elif age is None or age > SILENT_WARN_S:
            level, msg = DIAG_WARN, 'no CAN frames' + ('' if age is None else f' for {age:.1f} s')
        elif new_bad['malformed'] or new_bad['error_flag']:
            level = DIAG_WARN
            msg = (f'{new_bad["malformed"]} malformed frames, {new_bad["error_flag"]} error-flagged values '
                   'since the last report')
        else:
            level, msg = DIAG_OK, 'ok'
        return Diagnostic(self.diag_name, level, msg, self.hardware_id,
                          diagnostic_strings(values))

    def close(self):
        """Stop the reader thread and release the bus (call before the node is destroyed)."""
        self._closed = True
        if self.source is not None:
            self.source.close()
        self._pending.clear()
