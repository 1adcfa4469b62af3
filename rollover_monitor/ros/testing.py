"""In-process harness for the node: one rclpy context, one executor, the node under test and a
probe node (publishers of /imu/data, /clock, /can/*; subscribers of every output), plus
synthetic IMU data consistent with the estimator's model. Used by test/test_node*.py and the
latency benchmark; no launch, no ros2 CLI.

Set ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and ROS_DOMAIN_ID before importing rclpy (the
tests' conftest.py and the benches do). ``test_domain_id()`` picks a per-process domain so that
test runs in parallel processes on one machine do not see each other's topics.
"""
from __future__ import annotations

import collections
import itertools
import math
import os
import tempfile
import time

import rclpy
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter

from rollover_monitor import conversions, topics
from rollover_monitor.can.decode import CanValue
from rollover_monitor.ros.messages import message_class, qos_for_topic, to_message

G = 9.80665
_ids = itertools.count()
Rx = collections.namedtuple('Rx', 'mono sim_ns msg')


_domain = {}


def test_domain_id() -> int:
    """ROLLOVER_TEST_DOMAIN_ID if set, else a domain reserved for this process's lifetime by
    ``domain_coordinator`` (ros-jazzy-domain-coordinator: it holds a local port per domain, so
    test processes running in parallel on one machine never share a domain)."""
    env = os.environ.get('ROLLOVER_TEST_DOMAIN_ID')
    if env:
        return int(env)
    if 'id' not in _domain:
        import contextlib

        import domain_coordinator
        start = os.getpid()

        def selector(state=[start]):      # noqa: B006 - a counter kept between calls
            state[0] += 1
            return state[0] % 100 + 1
        stack = contextlib.ExitStack()
        _domain['id'] = stack.enter_context(domain_coordinator.domain_id(selector))
        _domain['stack'] = stack            # released when the process ends
    return _domain['id']


test_domain_id.__test__ = False  # not a pytest test


def init_context(domain_id: int | None = None) -> Context:
    ctx = Context()
    rclpy.init(context=ctx, domain_id=test_domain_id() if domain_id is None else domain_id)
    return ctx


def unique(prefix: str) -> str:
    return f'{prefix}_{os.getpid()}_{next(_ids)}'


def imu_fields(stamp_ns: int, roll: float, roll_rate: float = 0.0, speed: float = 0.0,
               yaw_rate: float = 0.0, frame_id: str = 'imu_link') -> dict:
    """sensor_msgs/Imu fields of a tractor at roll `roll` (rad, REP-103: right side down > 0),
    zero pitch, rolling at `roll_rate`, driving at `speed` (m/s) with body yaw rate `yaw_rate`
    (rad/s, > 0 turning left), IMU aligned with base_link.

    Steady turn at constant roll and pitch (θ = 0): the Euler kinematics need q = r·tanφ.
    Specific force (REP-145, the estimator's model): f = (0, g·sinφ + v·r, g·cosφ − v·q).
    Covariances as a real IMU driver publishes them (sensor_msgs/Imu, REP-145): all zeros
    ("unknown": the monitor uses its configured noise) for the rates and the accelerations,
    element 0 = −1 ("not provided") only for the orientation, which this IMU does not estimate.
    """
    p = roll_rate
    r = yaw_rate
    q = r * math.tan(roll)
    fy = G * math.sin(roll) + speed * r
    fz = G * math.cos(roll) - speed * q
    not_given, unknown = [-1.0] + [0.0] * 8, [0.0] * 9
    return {'header': conversions.header(stamp_ns, frame_id),
            'orientation': {'x': 0.0, 'y': 0.0, 'z': 0.0, 'w': 1.0},
            'orientation_covariance': not_given,
            'angular_velocity': {'x': p, 'y': q, 'z': r}, 'angular_velocity_covariance': unknown,
            'linear_acceleration': {'x': 0.0, 'y': fy, 'z': fz}, 'linear_acceleration_covariance': unknown}


def imu_message(stamp_ns: int, roll: float, **kwargs):
    return to_message(topics.INPUT_TOPICS[topics.IMU], imu_fields(stamp_ns, roll, **kwargs))


def diag_status(array_msg, name_suffix: str):
    """The DiagnosticStatus of `array_msg` whose name ends with `name_suffix`, or None."""
    for st in array_msg.status:
        if st.name.endswith(name_suffix):
            return st
    return None


def diag_values(status) -> dict:
    return {kv.key: kv.value for kv in status.values}


def diag_level(status) -> int:
    lv = status.level
    return lv[0] if isinstance(lv, (bytes, bytearray)) else int(lv)


class Harness:
    """The node under test + a probe node in one executor.

    ``params``: parameter overrides of the node (dotted names; blackbox.directory defaults to a
    temporary directory removed by ``close()``). ``sim_time``: the node uses
    /clock, which ``advance()`` publishes. Every recorded topic is kept in ``received[topic]``
    as ``Rx(mono, sim_ns, msg)``: receive time (time.monotonic) and the sim time then (0 without
    sim time).
    """

    def __init__(self, context: Context, params: dict | None = None, sim_time: bool = False,
                 record=tuple(topics.OUTPUT_TOPICS), node_factory=None, executor_factory=None,
                 namespace: str | None = None, executor=None):
        from rollover_monitor.ros.node import RolloverMonitorNode
        self.context = context
        params = dict(params or {})
        if 'blackbox.directory' not in params:          # never write black boxes into the cwd
            self._tmp = tempfile.TemporaryDirectory(prefix='rollover_blackbox_')
            params['blackbox.directory'] = self._tmp.name
        if sim_time:
            params['use_sim_time'] = True
        # one /rollover/state per IMU sample (the tests' IMU runs at 200 Hz): behaviour tests read
        # the level of every step; the default 50 Hz is tested on its own
        params.setdefault('output_rate_hz', 1000.0)
        overrides = [Parameter(k, value=v) for k, v in params.items()]
        factory = node_factory or RolloverMonitorNode
        extra = {'namespace': namespace} if namespace else {}
        self.node = factory(context=context, parameter_overrides=overrides, **extra)
        self.probe = rclpy.create_node(unique('probe'), context=context)
        self._own_executor = executor is None
        self.executor = executor or (executor_factory or SingleThreadedExecutor)(context=context)
        self.executor.add_node(self.node)
        self.executor.add_node(self.probe)
        ns = '/' + namespace.strip('/') if namespace else ''

        def name(topic):                  # the node's topics live in its namespace; /diagnostics does not
            return topic if topic == topics.DIAGNOSTICS else ns + topic
        self.received = collections.defaultdict(list)
        self.sim_ns = 0
        self._subs = []
        for topic in record:
            cls = message_class({**topics.INPUT_TOPICS, **topics.OUTPUT_TOPICS}[topic])
            self._subs.append(self.probe.create_subscription(
                cls, name(topic), lambda msg, t=topic: self.received[t].append(Rx(time.monotonic(), self.sim_ns, msg)),
                qos_for_topic(topic)))
        self._pubs = {}
        for topic, msgtype in topics.INPUT_TOPICS.items():
            self._pubs[topic] = self.probe.create_publisher(message_class(msgtype), name(topic), qos_for_topic(topic))
        self.clock_pub = None
        if sim_time:
            from rclpy.qos import QoSProfile
            from rosgraph_msgs.msg import Clock
            self._clock_cls = Clock
            self.clock_pub = self.probe.create_publisher(Clock, '/clock', QoSProfile(depth=10))
            self.sim_ns = 1_000_000_000_000     # t = 1000 s
            self.publish_clock()
        self.wait_connected()

    # ------------------------------------------------------------ spinning
    # Always the same spin_once timeout: rclpy's executor starts a new wait (dropping the ready
    # callbacks it had not handed out yet) whenever the arguments of spin_once change, and a
    # guard condition, handed out last, can then starve behind ever-ready subscriptions.
    STEP_S = 0.001

    def spin_once(self):
        self.executor.spin_once(timeout_sec=self.STEP_S)

    def spin_for(self, seconds: float):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.executor.spin_once(timeout_sec=self.STEP_S)

    def spin_until(self, predicate, timeout_s: float = 5.0) -> bool:
        end = time.monotonic() + timeout_s
        while time.monotonic() < end:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=self.STEP_S)
        return bool(predicate())

    def wait_connected(self, timeout_s: float = 5.0):
        def ok():
            return (self._pubs[topics.IMU].get_subscription_count() > 0
                    and all(s.get_publisher_count() > 0 for s in self._subs))
        if not self.spin_until(ok, timeout_s):
            raise TimeoutError('node and probe did not discover each other')

    # ------------------------------------------------------------ clock and inputs
    def now_ns(self) -> int:
        return self.sim_ns if self.clock_pub is not None else self.probe.get_clock().now().nanoseconds

    def publish_clock(self):
        msg = self._clock_cls()
        msg.clock.sec, msg.clock.nanosec = divmod(self.sim_ns, 1_000_000_000)
        self.clock_pub.publish(msg)

    def advance(self, dt_s: float, spins: int = 2):
        """Sim time only: move /clock forward by dt_s, wait until the node's clock has it, then
        let the executor run the timers that became due."""
        self.sim_ns += int(round(dt_s * 1e9))
        self.publish_clock()
        clock = self.node.get_clock()
        self.spin_until(lambda: clock.now().nanoseconds >= self.sim_ns, 1.0)
        for _ in range(spins):
            self.spin_once()

    def _delivered(self, name: str, before: int, wait: bool):
        if wait:
            inputs = self.node.monitor.inputs[name]
            self.spin_until(lambda: inputs.received > before, 1.0)

    def publish_imu(self, roll: float, stamp_ns: int | None = None, msg=None, wait: bool | None = None,
                    **kwargs):
        """Publish one IMU message; with sim time (or wait=True) spin until the node has it."""
        stamp = self.now_ns() if stamp_ns is None else stamp_ns
        if msg is None:
            msg = imu_message(stamp, roll, **kwargs)
        before = self.node.monitor.inputs['imu'].received
        self._pubs[topics.IMU].publish(msg)
        self._delivered('imu', before, self.clock_pub is not None if wait is None else wait)
        return msg

    def publish_speed(self, speed: float, stamp_ns: int | None = None, topic: str = topics.CAN_WHEEL_SPEED,
                      wait: bool | None = None):
        """Publish a /can/*_speed message (for a node with can.enabled false)."""
        stamp = self.now_ns() if stamp_ns is None else stamp_ns
        before = self.node.monitor.inputs['speed'].received
        quantity = 'ground_speed' if topic == topics.CAN_GROUND_SPEED else 'wheel_speed'
        item = conversions.can_value_messages([CanValue(stamp, quantity, float(speed), 'test', 0)])[0]
        self._pubs[topic].publish(to_message(item[1], item[3]))
        self._delivered('speed', before, self.clock_pub is not None if wait is None else wait)

    def publish_slope(self, roll: float, pitch: float = 0.0, stamp_ns: int | None = None):
        stamp = self.now_ns() if stamp_ns is None else stamp_ns
        values = [CanValue(stamp, 'roll', float(roll), 'test', 0), CanValue(stamp, 'pitch', float(pitch), 'test', 0)]
        item = conversions.can_value_messages(values)[0]
        self._pubs[topics.CAN_SLOPE].publish(to_message(item[1], item[3]))

    # ------------------------------------------------------------ outputs
    def levels(self) -> list:
        """The level of every /rollover/state received."""
        return [rx.msg.level for rx in self.received[topics.STATE]]

    def level_sequence(self) -> list:
        """Distinct consecutive levels received on /rollover/state."""
        out = []
        for lv in self.levels():
            if not out or out[-1] != lv:
                out.append(lv)
        return out

    def last_diagnostics(self):
        msgs = self.received[topics.DIAGNOSTICS]
        return msgs[-1].msg if msgs else None

    def find_diagnostic(self, name_suffix: str, predicate=lambda st: True):
        """The newest received DiagnosticStatus named ...name_suffix that satisfies predicate."""
        for rx in reversed(self.received[topics.DIAGNOSTICS]):
            st = diag_status(rx.msg, name_suffix)
            if st is not None and predicate(st):
                return st
        return None

    def close(self):
        self.executor.remove_node(self.probe)
        self.executor.remove_node(self.node)
        self.node.destroy_node()
        self.probe.destroy_node()
        if self._own_executor:
            self.executor.shutdown()
        if getattr(self, '_tmp', None) is not None:
            self._tmp.cleanup()

