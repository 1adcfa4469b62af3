"""rollover_monitor node: IMU + CAN in, rollover level, risk figures and diagnostics out.

Run: ``rollover_monitor_node --ros-args --params-file config/monitor.yaml``
(or ``python -m rollover_monitor.ros.node --ros-args ...``).
"""
import math
import sys

import rclpy
from rclpy.event_handler import SubscriptionEventCallbacks
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import QoSProfile

from rollover_monitor import conversions, topics
from rollover_monitor.monitor import DIAG_OK, DIAG_WARN, Diagnostic, Monitor, diagnostic_strings
from rollover_monitor.paths import default_tractor_file
from rollover_monitor.pipeline import Pipeline
from rollover_monitor.recordings.schedule import tick_period_s
from rollover_monitor.ros.blackbox_hook import BlackBoxHook
from rollover_monitor.ros.can_input import CanInput
from rollover_monitor.ros.messages import message_class, qos_for_topic
from rollover_monitor.ros.outputs import Outputs, guarded
from rollover_monitor.ros.parameters import (ConfigurationError, ParameterGuard, advice_from, declare_all,
                                             with_advice)
from rollover_monitor.settings import NODE_NAME, SettingsError, build_settings, check_params_files
from rollover_monitor.tractor import load_tractor

#: IMU subscription queue: 0.2 s at 1 kHz
IMU_QUEUE_DEPTH = 200
_CAN_KIND = {t: k for t, k in conversions.TOPIC_KINDS.items() if t != topics.IMU}


class RolloverMonitorNode(Node):
    """Feeds rollover_monitor.monitor.Monitor from ROS and CAN, publishes what it says."""

    def __init__(self, **kwargs):
        kwargs.setdefault('automatically_declare_parameters_from_overrides', True)   # see declare_all
        super().__init__(NODE_NAME, **kwargs)
        # Status names from the node's own name (with its namespace, so that two monitors on one
        # robot report apart on the absolute /diagnostics): "<ns>/<node>: <task>".
        self.status_prefix = self.get_fully_qualified_name().lstrip('/')
        self.callback_errors = {}
        self._error_logged = {}
        self.values = declare_all(self)
        try:
            tractor = load_tractor(self.values['tractor_file'] or default_tractor_file())
            settings = build_settings(self.values)
        except (SettingsError, ValueError, OSError) as exc:
            raise ConfigurationError(str(exc)) from None
        except Exception as exc:  # noqa: BLE001 - TractorError and friends
            raise ConfigurationError(f'{type(exc).__name__}: {exc}') from None
        self.monitor = Monitor(tractor, settings)
        # After each monitor step: the replay's pipeline (output rule, level changes, black-box
        # triggers), so that a replayed bag shows the same output messages as the live node did.
        self.pipeline = Pipeline(self.monitor, self.values['diagnostics.period_s'], self.status_prefix,
                                 extra_diagnostics=self._shell_diagnostics)
        self.blackbox = BlackBoxHook(self.values, self.get_logger())
        can_enabled = bool(self.values['can.enabled'])
        self.outputs = Outputs(self, self.blackbox, can_topics=can_enabled,
                               state_deadline_s=settings.output_deadline_s)
        self.params = ParameterGuard(self, self.values, self._on_parameter)

        sub = self.create_subscription
        lost = {name: SubscriptionEventCallbacks(message_lost=lambda info, n=name: self._on_lost(n, info))
                for name in ('imu', 'speed', 'slope')}
        # Topics relative to the node's namespace (imu/data, can/..., rollover/...); /diagnostics
        # stays absolute (topics.ros_name).
        # The IMU: best effort like qos_profile_sensor_data, with a deeper queue than its 5: a node
        # not scheduled for a few ms (a busy machine) then still gets every sample of a 1 kHz IMU
        # and runs each through the filter, instead of DDS dropping them.
        base = qos_for_topic(topics.IMU)
        imu_qos = QoSProfile(history=base.history, depth=IMU_QUEUE_DEPTH, reliability=base.reliability,
                             durability=base.durability)
        self._imu_sub = sub(message_class(topics.INPUT_TOPICS[topics.IMU]), topics.ros_name(topics.IMU),
                            self._on_imu, imu_qos, event_callbacks=lost['imu'])
        # CAN values come either from the node's own bus reader (can.enabled: it publishes /can/*
        # and feeds the monitor directly) or from /can/* topics (another CAN driver, bag playback).
        # Never both: the node would otherwise receive its own publications and count each twice.
        self.can = None
        if can_enabled:
            self.can = CanInput(self, self.values, self._on_can_values, f'{self.status_prefix}: can bus')
        else:
            for topic in _CAN_KIND:
                kind = 'slope' if _CAN_KIND[topic] == 'slope' else 'speed'
                sub(message_class(topics.INPUT_TOPICS[topic]), topics.ros_name(topic),
                    lambda msg, t=topic: self._on_can_topic(t, msg), qos_for_topic(topic),
                    event_callbacks=lost[kind])

        # The tick (ROS clock: follows /clock with use_sim_time) re-evaluates staleness, so a
        # silent input turns into SENSOR_FAULT within its timeout; it also paces /diagnostics.
        self.tick_period_s = tick_period_s(settings.inputs)
        self._tick_timer = self.create_timer(self.tick_period_s, self._on_tick)
        self.get_logger().info(
            f'rollover monitor up: tractor "{tractor.name}", '
            f'tip angle {math.degrees(self.monitor.risk.tip_angle):.1f} deg, '
            f'CAN {self.can.description if self.can else "from /can/* topics"}, tick {self.tick_period_s * 1e3:.0f} ms')

    # ---------------------------------------------------------------- inputs
    # Every input is judged on its arrival time on the node's clock (silence, holds, the black
    # box); the filter gets the header stamps.
    def _now(self) -> int:
        return self.get_clock().now().nanoseconds

    def _on_imu(self, msg):
        """One IMU sample, then every other one already queued, in arrival order. The executor
        costs more per callback than the monitor's step (it rebuilds its wait set and wraps each
        callback in a task); a node woken with several samples waiting (a fast IMU, a busy
        machine) takes the rest straight from the subscription in the same callback. Each sample
        still gets its own arrival time and its own monitor step."""
        self._imu_step(msg)
        sub = self._imu_sub
        for _ in range(IMU_QUEUE_DEPTH):
            with sub.handle:
                taken = sub.handle.take_message(sub.msg_type, sub.raw)
            if taken is None:
                break
            self._imu_step(taken[0])

    @guarded('imu')
    def _imu_step(self, msg):
        now = self._now()
        self.blackbox.add(topics.IMU, topics.INPUT_TOPICS[topics.IMU], now, msg)
        self._handle(self.pipeline.imu(conversions.imu_sample(msg), now, msg.header.frame_id))

    @guarded('can_topic')
    def _on_can_topic(self, topic, msg):
        now = self._now()
        self.blackbox.add(topic, topics.INPUT_TOPICS[topic], now, msg)
        self._feed(topic, msg, now)

    @guarded('can_values')
    def _on_can_values(self, values):
        now = self._now()
        for item in conversions.can_value_messages(values, self.monitor.settings.base_frame):
            self._feed(item[0], self.outputs.publish_plain(item, now), now)

    def _feed(self, topic, msg, now):
        # The same conversion a /can/* subscriber (or the replay of a bag) applies.
        for meas in conversions.input_measurements(_CAN_KIND[topic], msg):
            self._handle(self.pipeline.measurement(meas, now))

    def _on_lost(self, name, info):
        self.pipeline.message_lost(name, int(getattr(info, 'total_count_change', 0)))

    @guarded('tick')
    def _on_tick(self):
        step = self.pipeline.tick(self._now())
        self._handle(step)
        self.blackbox.poll(step.out.clock_ns)

    # ---------------------------------------------------------------- outputs
    def _handle(self, step):
        out = step.out
        for item in step.messages:
            self.outputs.publish_plain(item, out.clock_ns)
        ev = step.level_event
        if ev is not None:
            self.get_logger().info(f'level {ev.old.name} -> {ev.new.name}'
                                   + (f' ({"; ".join(ev.reasons)})' if ev.reasons else ''))
        if step.trigger is not None:
            self.blackbox.trigger(out.clock_ns, step.trigger)

    def _shell_diagnostics(self):
        """Statuses of this shell, appended to the monitor's in every /diagnostics."""
        diags = [self.can.diagnostic()] if self.can is not None else []
        diags.append(self._node_diagnostic())
        return diags

    def _node_diagnostic(self):
        errors = sum(self.callback_errors.values())
        values = {'callback_errors': errors, 'published': self.outputs.published,
                  'state_deadlines_missed': self.outputs.deadlines_missed,
                  'parameter_changes': self.params.applied, 'parameter_rejections': self.params.rejected,
                  'tick_period_s': f'{self.tick_period_s:g}', 'use_sim_time': self.get_parameter('use_sim_time').value,
                  'can_input': self.can.description if self.can else 'topics'}
        values.update({f'callback_errors_{k}': v for k, v in self.callback_errors.items()})
        values.update(self.blackbox.values())
        level, msg = DIAG_OK, 'ok'
        if errors:
            level, msg = DIAG_WARN, f'{errors} callback errors'
        elif self.blackbox.enabled and (not self.blackbox.available or self.blackbox.failing):
            level, msg = DIAG_WARN, 'black box enabled but not recording: ' + values.get('blackbox_last_error', '')
        return Diagnostic(f'{self.status_prefix}: node', level, msg, self.monitor.settings.hardware_id,
                          diagnostic_strings(values))

    # ---------------------------------------------------------------- parameters
    def _on_parameter(self, name, value):
        if name.startswith('advice.'):
            advice = advice_from(self.values)
            self.monitor.risk.advice = advice
            self.monitor.settings = with_advice(self.monitor.settings, advice)
        elif name == 'diagnostics.period_s':
            self.pipeline.set_diagnostics_period(value)
        elif name == 'blackbox.enabled':
            self.blackbox.enabled = bool(value)
        self.get_logger().info(f'parameter {name} = {value!r}')

    def destroy_node(self):
        if self.can is not None:
            self.can.close()
        self.blackbox.close()
        return super().destroy_node()


def main(args=None):
    try:
        check_params_files(sys.argv if args is None else args)
    except SettingsError as exc:
        sys.stderr.write(f'{NODE_NAME}: not started: {exc}\n')
        return 2
    try:
        rclpy.init(args=args)
    except Exception as exc:  # noqa: BLE001 - RCLError: unreadable --params-file, bad --ros-args
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        sys.stderr.write(f'{NODE_NAME}: not started: bad --ros-args or --params-file: {first}\n')
        return 2
    node = None
    try:
        node = RolloverMonitorNode()
        rclpy.spin(node)
    except ConfigurationError as exc:
        rclpy.logging.get_logger(NODE_NAME).fatal(f'not started: {exc}')
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
