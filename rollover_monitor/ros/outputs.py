"""Publishers of the node: every output topic of topics.py with its QoS, the /can/* topics of the
node's own CAN decoding, and the black-box feed of everything published or received.

Also ``guarded``: the wrapper that keeps a callback's exception from reaching the executor (the
node never dies on one bad message); failures are counted by name and logged, throttled.
"""
from __future__ import annotations

import functools
import time

from rclpy.event_handler import PublisherEventCallbacks

from rollover_monitor import topics
from rollover_monitor.ros.messages import message_class, qos_for_topic, state_qos, to_message


class Outputs:
    """Creates the publishers and turns plain ``(topic, msgtype, stamp_ns, fields)`` into messages."""

    def __init__(self, node, blackbox=None, can_topics: bool = False, state_deadline_s: float = 0.1):
        self.node = node
        self.blackbox = blackbox
        self.published = 0
        self.deadlines_missed = 0      # of /rollover/state, as the publisher's QoS event counts them
        names = dict(topics.OUTPUT_TOPICS)
        if can_topics:
            names.update({t: topics.INPUT_TOPICS[t] for t in
                          (topics.CAN_SLOPE, topics.CAN_WHEEL_SPEED, topics.CAN_GROUND_SPEED)})
        # No default QoS-event handlers on these publishers: a reliable (transient local) publisher
        # is compatible with every subscriber, so the "incompatible QoS/type" warnings cannot fire
        # in practice, and each handler is a waitable the Python executor scans on every wake-up
        # (2 per publisher: about a third of the node's per-message executor overhead).
        quiet = PublisherEventCallbacks(use_default_callbacks=False)
        self._pubs = {}
        for topic, msgtype in names.items():
            name = topics.ros_name(topic)
            if topic == topics.STATE:
                # the state carries a deadline: the publisher's own 'offered deadline missed' count
                # goes to the node diagnostic
                events = PublisherEventCallbacks(deadline=self._on_deadline_missed, use_default_callbacks=False)
                self._pubs[topic] = node.create_publisher(message_class(msgtype), name, state_qos(state_deadline_s),
                                                          event_callbacks=events)
                continue
            self._pubs[topic] = node.create_publisher(message_class(msgtype), name, qos_for_topic(topic),
                                                      event_callbacks=quiet)

    def _on_deadline_missed(self, info):
        self.deadlines_missed = int(getattr(info, 'total_count', self.deadlines_missed + 1))

    def publish_plain(self, item, clock_ns: int):
        """Publish one plain message; returns the rclpy message (for feeding the monitor).
        `clock_ns`: the node clock now, the black box's time key."""
        topic, msgtype, _stamp_ns, fields = item
        msg = to_message(msgtype, fields)
        self._pubs[topic].publish(msg)
        self.published += 1
        if self.blackbox is not None:
            self.blackbox.add(topic, msgtype, clock_ns, msg)
        return msg


def guarded(name: str):
    """Method decorator: catch and count exceptions (self.callback_errors[name]), log throttled."""
    def wrap(fn):
        @functools.wraps(fn)
        def inner(self, *args, **kwargs):
            try:
                return fn(self, *args, **kwargs)
            except Exception as exc:  # noqa: BLE001 - one bad message must not stop the node
                errors = self.callback_errors
                errors[name] = errors.get(name, 0) + 1
                now = time.monotonic()
                last = self._error_logged.get(name, 0.0)
                if now - last > 5.0:
                    self._error_logged[name] = now
                    self.get_logger().error(f'{name} callback failed ({errors[name]} so far): '
                                            f'{type(exc).__name__}: {exc}')
                return None
        return inner
    return wrap
