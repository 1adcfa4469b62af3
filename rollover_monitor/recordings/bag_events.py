"""A bag's messages as the replay's input events, in bag order.

An event is ``(key, 0, seq, kind, message, extra)``, ordered by ``(key, 0, seq)`` (a CAN log's
events have 1 in the second place, so a bag message goes first at equal keys):

* ``key``: the bag receive time (ns): the replay merges and clocks on it, as the live node's
  clock said when the message arrived (header stamps go to the filter);
* ``kind``: the monitor input kind (``conversions.TOPIC_KINDS``), None for a topic passed
  through, or ``'bad_stamp'`` for an input whose header stamp is unusable;
* ``message``: the ``BagMessage``;
* ``extra``: for an IMU message in the plain layout, its fields read from the bytes
  (``bagmsg.imu_fields_of_cdr``; only when the bag's definition of sensor_msgs/Imu is the one
  that reading assumes, ``read_imu_bytes``); for ``'bad_stamp'``, ``(input kind, problem,
  example)`` with the example of a stamp far from the receive time (else None); otherwise None.
"""
from __future__ import annotations

from rollover_monitor import conversions
from rollover_monitor.recordings import bagmsg

#: an input whose header stamp is further than this from its bag receive time is rejected
#: (``stamp_far_from_receive_time``) and ordered by its receive time: one message stamped years
#: ahead must not drag the tick grid or the filter there
KEY_WINDOW_S = 5.0
FAR = 'stamp_far_from_receive_time'


class ReadFailure(Exception):
    """What stopped the reading or the conversion of a bag's message, possibly in another process
    (the replay's helper), named as it was raised (``type_name``; ``str()``: its text)."""

    def __init__(self, type_name: str, text: str):
        super().__init__(text)
        self.type_name = type_name


def bag_events(messages, can_log: bool, read_imu_bytes: bool = True):
    """The events of `messages` (``BagReader.messages()``); `can_log`: a CAN log is the CAN source,
    so the bag's CAN topics are passed through; `read_imu_bytes`: IMU messages may be read from
    their bytes (``BagReader.decodes_like_default('sensor_msgs/msg/Imu')``), else rosbags reads
    every one."""
    kinds = conversions.TOPIC_KINDS
    window = int(KEY_WINDOW_S * 1e9)
    imu_fields = bagmsg.imu_fields_of_cdr
    seq = 0
    for m in messages:
        kind = kinds.get(m.topic)
        if kind is not None and can_log and kind != 'imu':
            kind = None
        seq += 1
        if kind is None:
            yield (m.log_ns, 0, seq, None, m, None)
            continue
        parts = bagmsg.header_stamp_parts(m.raw)
        if parts is not None:
            problem = conversions.stamp_problem(*parts)
            if problem:
                yield (m.log_ns, 0, seq, 'bad_stamp', m, (kind, problem, None))
                continue
            s = parts[0] * 1_000_000_000 + parts[1]
            if abs(s - m.log_ns) > window:
                example = {'topic': m.topic, 'stamp_ns': s, 'receive_ns': m.log_ns, 'offset_s': (s - m.log_ns) * 1e-9}
                yield (m.log_ns, 0, seq, 'bad_stamp', m, (kind, FAR, example))
                continue
        yield (m.log_ns, 0, seq, kind, m, imu_fields(m.raw) if kind == 'imu' and read_imu_bytes else None)


def decode_input(kind, m, deserialize):
    """``(header stamp or None, decoded)`` of an input message: ``decoded`` is ``('imu', ImuSample,
    frame_id)``, ``('values', [ScalarMeasurement])`` for a CAN topic, None when rosbags cannot
    deserialise the bytes (undecodable: the input is rejected and the replay goes on), or
    ``('error', exception type name, text)`` when the conversion fails on what rosbags read (the
    replay stops there as at corrupt data, after the message is kept and counted)."""
    stamp = bagmsg.header_stamp_ns(m.raw)
    try:
        msg = deserialize(m.raw, m.msgtype)
    except Exception:  # noqa: BLE001 - corrupt CDR
        return stamp, None
    try:
        if kind == 'imu':
            return stamp, ('imu', conversions.imu_sample(msg), msg.header.frame_id)
        return stamp, ('values', conversions.input_measurements(kind, msg))
    except Exception as exc:  # noqa: BLE001 - named where the replay stops (ReadFailure)
        return stamp, ('error', type(exc).__name__, str(exc))


def decoded_events(events, deserialize):
    """``bag_events``' events with an input's extra replaced by what the monitor is fed:
    ``(stamp, decoded)`` (``decode_input``; an IMU message read from its bytes:
    ``('imu_fields', fields)``, plain values, cheap to send to another process, that the replay
    turns into the sample); pass-through and bad-stamp events unchanged."""
    for ev in events:
        kind = ev[3]
        if kind is None or kind == 'bad_stamp':
            yield ev
        elif kind == 'imu' and ev[5] is not None:
            yield ev[:5] + ((ev[5][0], ('imu_fields', ev[5])),)
        else:
            yield ev[:5] + (decode_input(kind, ev[4], deserialize),)
