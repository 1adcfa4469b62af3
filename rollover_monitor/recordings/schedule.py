"""When the monitor's outputs are published: one rule for the live node and for the replay.

Rule (stamps only, no wall clock):

* After every IMU update: all typed outputs (``conversions.output_messages``: level, margins,
  time to rollover, ROPS energy and ratio, tilt, max speed, stop) and ``/rollover/status``.
* After a CAN update (slope, speed): nothing, unless the level changed; the CAN value shows
  in the next IMU output.
* The clock ticks every ``tick_period_s(inputs)`` of stamp time (``TICK_PERIOD_S``, shorter
  when an input timeout is below two ticks; the node: a timer on the ROS clock; the replay: a
  fixed grid of recording time, through gaps). A tick re-evaluates staleness; it publishes
  the typed outputs and the status only when no IMU update came since the previous tick
  (the IMU is silent: SENSOR_FAULT must still be published) or when the level changed.
* ``/diagnostics`` (``DiagnosticArray`` of ``Monitor.diagnostics``) on the first tick, then
  every ``diagnostics.period_s`` on the tick grid, and at once on every level change.

``OutputSchedule`` applies the rule and returns the messages as plain
``(topic, msgtype, stamp_ns, fields)`` tuples; each shell turns them into its own messages.
"""
from __future__ import annotations

from rollover_monitor import conversions

#: period of the monitor's clock tick (stamp time), s
TICK_PERIOD_S = 0.02
TICK_PERIOD_NS = int(TICK_PERIOD_S * 1e9)


def tick_period_s(inputs) -> float:
    """The tick period for an ``InputPolicy``: ``TICK_PERIOD_S``, or half the shortest input
    timeout when that is shorter (so a silent input is seen within its timeout), >= 1 ms."""
    timeouts = [inputs.imu_timeout_s, inputs.speed_timeout_s, inputs.slope_timeout_s]
    return min(TICK_PERIOD_S, max(min(timeouts) / 2.0, 0.001))


class OutputSchedule:
    """Decides, after each monitor step, which output messages are published."""

    def __init__(self, monitor, diagnostics_period_s: float = 1.0, node: str = 'rollover_monitor'):
        self.monitor = monitor
        self.node = node
        self.diag_period_ns = max(int(round(diagnostics_period_s * 1e9)), 1)
        self.next_diag_ns: int | None = None
        self._imu_since_tick = False
        self._last_level = None

    def _level_changed(self, out) -> bool:
        changed = self._last_level is not None and out.level != self._last_level
        self._last_level = out.level
        return changed

    def _typed(self, out) -> list:
        msgs = conversions.output_messages(out, self.monitor.settings.base_frame)
        msgs.append(conversions.status_message(self.monitor.risk_diagnostic(out.clock_ns, self.node), out.stamp_ns))
        return msgs

    def _diagnostics(self, stamp_ns) -> tuple:
        return conversions.diagnostics_message(self.monitor.diagnostics(stamp_ns, self.node), stamp_ns)

    def after_update(self, out) -> list:
        """Messages to publish after ``update_imu`` / ``update_measurement`` returned `out`."""
        changed = self._level_changed(out)
        msgs = []
        if out.source == 'imu':
            self._imu_since_tick = True
            msgs = self._typed(out)
        elif changed:
            msgs = self._typed(out)
        if changed:
            msgs.append(self._diagnostics(out.clock_ns))
        return msgs

    def after_tick(self, out) -> list:
        """Messages to publish after ``tick`` returned `out`."""
        changed = self._level_changed(out)
        msgs = []
        if changed or not self._imu_since_tick:
            msgs = self._typed(out)
        self._imu_since_tick = False
        now = out.clock_ns
        if self.next_diag_ns is not None and now < self.next_diag_ns - self.diag_period_ns:
            self.next_diag_ns = None         # the clock went back (a new time line)
        due = self.next_diag_ns is None or now >= self.next_diag_ns
        if changed or due:
            msgs.append(self._diagnostics(now))
        if due:
            if self.next_diag_ns is None:
                self.next_diag_ns = now
            if self.next_diag_ns <= now:     # next period after now, without stepping empty time
                periods = (now - self.next_diag_ns) // self.diag_period_ns + 1
                self.next_diag_ns += periods * self.diag_period_ns
        return msgs
