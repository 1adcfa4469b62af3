"""Topic names, message types and QoS kinds of the monitor, shared by the node, the replay and
the player. Names are the defaults; remap them with --ros-args -r or the replay's --remap.

The names below are as a recording (bag) holds them for a node in the root namespace. The node
itself uses them relative to its namespace (``ros_name``: ``imu/data``, ``rollover/level``, ...),
so ``--ros-args -r __ns:=/left`` gives ``/left/imu/data``; ``/diagnostics`` stays absolute, as
every aggregator expects."""

IMU = '/imu/data'                       # sensor_msgs/msg/Imu, input
CAN_SLOPE = '/can/slope'                # geometry_msgs/msg/Vector3Stamped: x = roll, y = pitch (rad, REP-103); NaN = not available
CAN_WHEEL_SPEED = '/can/wheel_speed'    # geometry_msgs/msg/TwistStamped: linear.x = signed speed (m/s)
CAN_GROUND_SPEED = '/can/ground_speed'  # geometry_msgs/msg/TwistStamped: linear.x = signed speed (m/s)
INPUT_TOPICS = {
    IMU: 'sensor_msgs/msg/Imu',
    CAN_SLOPE: 'geometry_msgs/msg/Vector3Stamped',
    CAN_WHEEL_SPEED: 'geometry_msgs/msg/TwistStamped',
    CAN_GROUND_SPEED: 'geometry_msgs/msg/TwistStamped',
}

LEVEL = '/rollover/level'                       # std_msgs/msg/UInt8: 0 OK, 1 CAUTION, 2 WARNING, 3 DANGER, 4 SENSOR_FAULT
STOP = '/rollover/stop'                         # std_msgs/msg/Bool, stop request
STATE = '/rollover/state'                       # rollover_monitor_msgs/msg/RolloverState: level, stop, every figure
DIAGNOSTICS = '/diagnostics'                    # diagnostic_msgs/msg/DiagnosticArray
STATE_TYPE = 'rollover_monitor_msgs/msg/RolloverState'

OUTPUT_TOPICS = {
    STATE: STATE_TYPE,
    LEVEL: 'std_msgs/msg/UInt8',
    STOP: 'std_msgs/msg/Bool',
    DIAGNOSTICS: 'diagnostic_msgs/msg/DiagnosticArray',
}

#: output topics of earlier versions (one Float64 per figure after every IMU sample), replaced by
#: /rollover/state; a recording that has them keeps them as /recorded/... in a replay
FORMER_OUTPUT_TOPICS = {
    '/rollover/status': 'diagnostic_msgs/msg/DiagnosticStatus',
    '/rollover/static_margin': 'std_msgs/msg/Float64',
    '/rollover/energy_margin': 'std_msgs/msg/Float64',
    '/rollover/time_to_rollover': 'std_msgs/msg/Float64',
    '/rollover/rops_energy': 'std_msgs/msg/Float64',
    '/rollover/rops_energy_ratio': 'std_msgs/msg/Float64',
    '/rollover/tilt': 'geometry_msgs/msg/Vector3Stamped',
    '/rollover/max_speed': 'std_msgs/msg/Float64',
}

# QoS kinds: 'sensor' = best effort, keep last 5 (qos_profile_sensor_data);
# 'latched' = reliable, transient local, keep last 1 (late joiners get the last value);
# 'diagnostics' = reliable, volatile, keep last 10;
# 'state' = reliable, volatile, keep last 10, with the deadline output_deadline_s (set by the node).
QOS = {topic: 'sensor' for topic in INPUT_TOPICS}
QOS.update({topic: 'latched' for topic in OUTPUT_TOPICS})
QOS[DIAGNOSTICS] = 'diagnostics'
QOS[STATE] = 'state'


def ros_name(topic: str) -> str:
    """The name the node uses for `topic`: relative to its namespace, except /diagnostics."""
    return topic if topic == DIAGNOSTICS else topic.lstrip('/')
