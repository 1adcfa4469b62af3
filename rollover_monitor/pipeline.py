"""The monitor pipeline: everything that happens after a monitor step, once, for the node and
the replay alike (no ROS, no bag library).

A shell (``ros/node.py``, ``recordings/replay.py``) hands each input to :class:`Pipeline` with
its arrival time on the shell's clock and gets a :class:`Step` back: the monitor's output, the
plain output messages to publish now (``recordings.schedule``'s rule), the level change if
there was one, and the black-box trigger reason if the change is a black-box event. The shell
only turns messages into its own kind (rclpy messages, bag records) and writes black boxes.
The level is tracked here only. :class:`PipelineStats` is the small record a summary reads.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

from rollover_monitor import conversions, topics
from rollover_monitor.monitor import Monitor, MonitorOutput
from rollover_monitor.recordings.schedule import OutputSchedule
from rollover_monitor.risk.levels import Level


def should_trigger(old, new) -> bool:
    """True when a level change is a black-box event: into WARNING or DANGER, or a SENSOR_FAULT
    out of a running state (not the start-up fault before the first valid data)."""
    if new is None or new == old:
        return False
    if new == Level.SENSOR_FAULT:
        return old is not None and old != Level.SENSOR_FAULT
    return new >= Level.WARNING and (old is None or old == Level.SENSOR_FAULT or new > old)


def _finite_or_none(x):
    return x if isinstance(x, (int, float)) and math.isfinite(x) else None


@dataclass
class LevelEvent:
    """One change of the published level."""

    clock_ns: int            # monitor clock (arrival time)
    stamp_ns: int            # header stamp of the input that caused it (tick: the clock)
    old: Level
    new: Level
    source: str
    reasons: list
    static_margin_deg: float | None
    time_to_rollover_s: float

    def as_dict(self) -> dict:
        return {'stamp_ns': self.clock_ns, 'from': self.old.name, 'to': self.new.name, 'source': self.source,
                'reasons': list(self.reasons), 'static_margin_deg': self.static_margin_deg,
                'time_to_rollover_s': self.time_to_rollover_s}


@dataclass
class Step:
    out: MonitorOutput
    messages: list                       # plain (topic, msgtype, stamp_ns, fields), in publishing order
    level_event: LevelEvent | None = None
    trigger: str | None = None           # black-box reason, when the change is a black-box event


@dataclass
class PipelineStats:
    """What a summary needs from a run: level changes, output counts, clock ticks, inputs."""

    level_events: list = field(default_factory=list)
    outputs: dict = field(default_factory=dict)      # topic -> messages published
    ticks: int = 0
    steps: int = 0
    inputs: dict = field(default_factory=dict)       # Monitor.counts() at the last read
    filter_counters: dict = field(default_factory=dict)
    rops_rating_j: float = math.nan


class Pipeline:
    """One monitor and its output rule. `extra_diagnostics()`: statuses of the shell appended to
    every /diagnostics (the node's CAN bus and node statuses)."""

    def __init__(self, monitor: Monitor, diagnostics_period_s: float = 1.0, node: str = 'rollover_monitor',
                 extra_diagnostics: Callable[[], list] | None = None):
        self.monitor = monitor
        self.node = node
        self.schedule = OutputSchedule(monitor, diagnostics_period_s, node)
        self.extra_diagnostics = extra_diagnostics
        self.level: Level | None = None
        self._stats = PipelineStats()

    # ------------------------------------------------------------ inputs
    def imu(self, sample, arrival_ns: int | None = None, frame_id: str | None = None) -> Step:
        return self._step(self.monitor.update_imu(sample, arrival_ns, frame_id), False)

    def measurement(self, meas, arrival_ns: int | None = None) -> Step:
        return self._step(self.monitor.update_measurement(meas, arrival_ns), False)

    def tick(self, now_ns: int) -> Step:
        self._stats.ticks += 1
        return self._step(self.monitor.tick(now_ns), True)

    def message_lost(self, name: str, count: int) -> None:
        self.monitor.message_lost(name, count)

    def set_diagnostics_period(self, period_s: float) -> None:
        sch = self.schedule
        sch.diag_period_ns = max(int(round(period_s * 1e9)), 1)
        if sch.next_diag_ns is not None and self.monitor.clock_ns is not None:
            sch.next_diag_ns = min(sch.next_diag_ns, self.monitor.clock_ns + sch.diag_period_ns)

    # ------------------------------------------------------------ after a step
    def _step(self, out: MonitorOutput, tick: bool) -> Step:
        st = self._stats
        st.steps += 1
        msgs = self.schedule.after_tick(out) if tick else self.schedule.after_update(out)
        if msgs:
            if self.extra_diagnostics is not None:
                for item in msgs:
                    if item[0] == topics.DIAGNOSTICS:
                        item[3]['status'].extend(conversions.status_fields(d) for d in self.extra_diagnostics())
            outputs = st.outputs
            for item in msgs:
                outputs[item[0]] = outputs.get(item[0], 0) + 1
        step = Step(out, msgs)
        old, new = self.level, out.level
        if old is not None and new != old:
            r = out.risk
            step.level_event = LevelEvent(out.clock_ns, out.stamp_ns, old, new, out.source, list(r.reasons),
                                          _finite_or_none(r.static_margin_deg), r.time_to_rollover_s)
            st.level_events.append(step.level_event)
            if should_trigger(old, new):
                step.trigger = new.name + (f' {r.reasons[0]}' if r.reasons else '')
        self.level = new
        return step

    @property
    def stats(self) -> PipelineStats:
        st = self._stats
        st.inputs = self.monitor.counts()
        st.filter_counters = dict(self.monitor.filter.counters)
        st.rops_rating_j = self.monitor.risk.rating
        return st
