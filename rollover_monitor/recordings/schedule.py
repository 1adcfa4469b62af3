"""When the monitor's outputs are published: one rule for the live node and for the replay.

Rule (monitor clock only: the node's ROS clock on arrival, the replay's bag receive times; no
wall clock):

* ``/rollover/state`` (``RolloverState``: level, stop request, every figure) at
  ``output_rate_hz`` on a fixed grid of the monitor clock (the whole multiples of
  1 / ``output_rate_hz``): the first IMU update at or after a grid point publishes it (stamp = the IMU stamp the estimate stands at). Every IMU sample still
  goes through the filter; only the publication is paced (like robot_localization's
  ``frequency``). On a level change the state goes out at once, whatever the grid.
* The clock ticks every ``tick_period_s(inputs)`` (``TICK_PERIOD_S``, shorter when an input
  timeout is below two ticks; the node: a timer on the ROS clock; the replay: a fixed grid of
  recording time, through gaps). A tick re-evaluates staleness and publishes the state when a
  grid point is due and no IMU update came since the previous tick (the IMU is silent:
  SENSOR_FAULT must still be published).
* ``/rollover/level`` and ``/rollover/stop`` (latched) on the first step and on every change,
  always together and after the state that carries the same level.
* ``/diagnostics`` (``DiagnosticArray`` of ``Monitor.diagnostics``) on the first tick, then
  every ``diagnostics.period_s`` on the tick grid, and at once on every level change. The
  diagnostic strings are built only then.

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


class _Grid:
    """A fixed grid of the monitor clock: ``due(now)`` once per period. ``absolute``: the grid
    points are the whole multiples of the period on the clock (else: from the first step on)."""

    def __init__(self, period_ns: int, absolute: bool = False):
        self.period_ns = max(int(period_ns), 1)
        self.next_ns: int | None = None
        self.absolute = absolute

    def due(self, now: int) -> bool:
        if self.next_ns is not None and now < self.next_ns - self.period_ns:
            self.next_ns = None              # the clock went back (a new time line)
        return self.next_ns is None or now >= self.next_ns

    def advance(self, now: int) -> None:
        if self.next_ns is None:
            self.next_ns = (now // self.period_ns) * self.period_ns if self.absolute else now
        if self.next_ns <= now:
            self.next_ns += ((now - self.next_ns) // self.period_ns + 1) * self.period_ns


class OutputSchedule:
    """Decides, after each monitor step, which output messages are published."""

    def __init__(self, monitor, diagnostics_period_s: float = 1.0, node: str = 'rollover_monitor',
                 output_rate_hz: float | None = None):
        self.monitor = monitor
        self.node = node
        rate = output_rate_hz if output_rate_hz is not None else getattr(monitor.settings, 'output_rate_hz', 50.0)
        # whole multiples of the period: the monitor's prediction runs on the half points between
        self.state_grid = _Grid(round(1e9 / float(rate)), absolute=True)
        self.diag_grid = _Grid(round(diagnostics_period_s * 1e9))
        self._imu_since_tick = False
        self._last_level = None
        self._last_stop = None

    # diagnostics period and its next slot (the node changes the period at run time)
    @property
    def diag_period_ns(self) -> int:
        return self.diag_grid.period_ns

    @diag_period_ns.setter
    def diag_period_ns(self, value: int) -> None:
        self.diag_grid.period_ns = max(int(value), 1)

    @property
    def next_diag_ns(self):
        return self.diag_grid.next_ns

    @next_diag_ns.setter
    def next_diag_ns(self, value) -> None:
        self.diag_grid.next_ns = value

    def _changes(self, out) -> tuple:
        """(level changed, level or stop to publish)."""
        r = out.risk
        first = self._last_level is None
        changed = not first and r.level != self._last_level
        publish = first or changed or r.stop_request != self._last_stop
        self._last_level, self._last_stop = r.level, r.stop_request
        return changed, publish

    def _state(self, out) -> tuple:
        mon = self.monitor
        return conversions.state_message(out, mon.settings.base_frame, mon.risk.rating)

    def _diagnostics(self, stamp_ns) -> tuple:
        return conversions.diagnostics_message(self.monitor.diagnostics(stamp_ns, self.node), stamp_ns)

    def after_update(self, out) -> list:
        """Messages to publish after ``update_imu`` / ``update_measurement`` returned `out`."""
        r = out.risk
        if r.level == self._last_level and r.stop_request == self._last_stop:
            # the usual step, nothing to announce: the state when its grid point is due
            if out.source != 'imu':
                return []
            self._imu_since_tick = True
            now, grid = out.clock_ns, self.state_grid
            if not grid.due(now):
                return []
            msgs = [self._state(out)]
            grid.advance(now)
            return msgs
        changed, publish_level = self._changes(out)
        now = out.clock_ns
        imu = out.source == 'imu'
        if imu:
            self._imu_since_tick = True
        msgs = []
        if changed or publish_level or (imu and self.state_grid.due(now)):
            msgs.append(self._state(out))
            self.state_grid.advance(now)
        if publish_level:
            msgs.extend(conversions.level_messages(out))
        if changed:
            msgs.append(self._diagnostics(now))
        return msgs

    def after_tick(self, out) -> list:
        """Messages to publish after ``tick`` returned `out`."""
        changed, publish_level = self._changes(out)
        now = out.clock_ns
        msgs = []
        if changed or publish_level or (not self._imu_since_tick and self.state_grid.due(now)):
            msgs.append(self._state(out))
            self.state_grid.advance(now)
        if publish_level:
            msgs.extend(conversions.level_messages(out))
        self._imu_since_tick = False
        due = self.diag_grid.due(now)
        if changed or due:
            msgs.append(self._diagnostics(now))
        if due:
            self.diag_grid.advance(now)
        return msgs
