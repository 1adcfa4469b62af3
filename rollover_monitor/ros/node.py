"""rollover_monitor node: IMU + CAN in, rollover level, risk figures and diagnostics out.

Run: ``rollover_monitor_node --ros-args --params-file config/monitor.yaml``
(or ``python -m rollover_monitor.ros.node --ros-args ...``).
"""
import math
import sys

import rclpy
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node

from rollover_monitor import conversions, topics
from rollover_monitor.monitor import DIAG_OK, DIAG_WARN, Diagnostic, Monitor, diagnostic_strings
from rollover_monitor.paths import default_tractor_file
from rollover_monitor.recordings.schedule import OutputSchedule, tick_period_s
from rollover_monitor.ros.blackbox_hook import BlackBoxHook
from rollover_monitor.ros.can_input import CanInput
from rollover_monitor.ros.messages import message_class, qos_for_topic
from rollover_monitor.ros.outputs import Outputs, guarded
from rollover_monitor.ros.parameters import (ConfigurationError, ParameterGuard, advice_from, declare_all,
                                             with_advice)
from rollover_monitor.settings import NODE_NAME, SettingsError, build_settings, check_params_files
from rollover_monitor.tractor import load_tractor

_CAN_KIND = {t: k for t, k in conversions.TOPIC_KINDS.items() if t != topics.IMU}


class RolloverMonitorNode(Node):
    """Feeds rollover_monitor.monitor.Monitor from ROS and CAN, publishes what it says."""

    def __init__(self, **kwargs):
        kwargs.setdefault('automatically_declare_parameters_from_overrides', True)   # see declare_all
        super().__init__(NODE_NAME, **kwargs)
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
        # When to publish: the replay's rule (recordings/schedule.py), so that a replayed bag
        # shows the same output messages as the live node did.
        self.schedule = OutputSchedule(self.monitor, self.values['diagnostics.period_s'], NODE_NAME)
        self.level = None
        self.blackbox = BlackBoxHook(self.values, self.get_logger())
        can_enabled = bool(self.values['can.enabled'])
        self.outputs = Outputs(self, self.blackbox, can_topics=can_enabled)
        self.params = ParameterGuard(self, self.values, self._on_parameter)

        sub = self.create_subscription
        sub(message_class(topics.INPUT_TOPICS[topics.IMU]), topics.IMU, self._on_imu, qos_for_topic(topics.IMU))
        # CAN values come either from the node's own bus reader (can.enabled: it publishes /can/*
        # and feeds the monitor directly) or from /can/* topics (another CAN driver, bag playback).
        # Never both: the node would otherwise receive its own publications and count each twice.
        self.can = None
        if can_enabled:
            self.can = CanInput(self, self.values, self._on_can_values, f'{NODE_NAME}: can bus')
        else:
            for topic in _CAN_KIND:
                sub(message_class(topics.INPUT_TOPICS[topic]), topic,
                    lambda msg, t=topic: self._on_can_topic(t, msg), qos_for_topic(topic))

        # The tick (ROS clock: follows /clock with use_sim_time) re-evaluates staleness, so a
        # silent input turns into SENSOR_FAULT within its timeout; it also paces /diagnostics.
        self.tick_period_s = tick_period_s(settings.inputs)
        self._tick_timer = self.create_timer(self.tick_period_s, self._on_tick)
        self.get_logger().info(
            f'rollover monitor up: tractor "{tractor.name}", '
            f'tip angle {math.degrees(self.monitor.risk.tip_angle):.1f} deg, '
            f'CAN {self.can.description if self.can else "from /can/* topics"}, tick {self.tick_period_s * 1e3:.0f} ms')

    # ---------------------------------------------------------------- inputs
    @guarded('imu')
    def _on_imu(self, msg):
        self.blackbox.add(topics.IMU, topics.INPUT_TOPICS[topics.IMU], conversions.stamp_ns_of(msg), msg)
        self._handle(self.monitor.update_imu(conversions.imu_sample(msg)))

    @guarded('can_topic')
    def _on_can_topic(self, topic, msg):
        self.blackbox.add(topic, topics.INPUT_TOPICS[topic], conversions.stamp_ns_of(msg), msg)
        self._feed(topic, msg)

    @guarded('can_values')
    def _on_can_values(self, values):
        for item in conversions.can_value_messages(values):
            self._feed(item[0], self.outputs.publish_plain(item))

    def _feed(self, topic, msg):
        # The same conversion a /can/* subscriber (or the replay of a bag) applies.
        for meas in conversions.input_measurements(_CAN_KIND[topic], msg):
            self._handle(self.monitor.update_measurement(meas))

    @guarded('tick')
    def _on_tick(self):
        now = self.get_clock().now().nanoseconds
        out = self.monitor.tick(now)
        self._handle(out, tick=True)
        self.blackbox.poll(out.stamp_ns)

    # ---------------------------------------------------------------- outputs
    def _handle(self, out, tick=False):
        old = self.level
        if out.level != old:
            self.level = out.level
            self.get_logger().info(f'level {old.name if old is not None else "-"} -> {out.level.name}'
                                   + (f' ({"; ".join(out.risk.reasons)})' if out.risk.reasons else ''))
        msgs = self.schedule.after_tick(out) if tick else self.schedule.after_update(out)
        for item in msgs:
            if item[0] == topics.DIAGNOSTICS:
                item[3]['status'].extend(conversions.status_fields(d) for d in self._shell_diagnostics())
            self.outputs.publish_plain(item)
        if out.level != old:
            self.blackbox.level_changed(out, old)

    def _shell_diagnostics(self):
        """Statuses of this shell, appended to the monitor's in every /diagnostics."""
        diags = [self.can.diagnostic()] if self.can is not None else []
        diags.append(self._node_diagnostic())
        return diags

    def _node_diagnostic(self):
        errors = sum(self.callback_errors.values())
        values = {'callback_errors': errors, 'published': self.outputs.published,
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
        return Diagnostic(f'{NODE_NAME}: node', level, msg, self.monitor.settings.hardware_id,
                          diagnostic_strings(values))

    # ---------------------------------------------------------------- parameters
    def _on_parameter(self, name, value):
        if name.startswith('advice.'):
            advice = advice_from(self.values)
            self.monitor.risk.advice = advice
            self.monitor.settings = with_advice(self.monitor.settings, advice)
        elif name == 'diagnostics.period_s':
            sch = self.schedule
            sch.diag_period_ns = max(int(round(value * 1e9)), 1)
            if sch.next_diag_ns is not None and self.monitor.clock_ns is not None:
                sch.next_diag_ns = min(sch.next_diag_ns, self.monitor.clock_ns + sch.diag_period_ns)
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
