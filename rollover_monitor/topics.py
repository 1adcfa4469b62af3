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
STATUS = '/rollover/status'                     # diagnostic_msgs/msg/DiagnosticStatus: level name, reasons, all figures
STATIC_MARGIN = '/rollover/static_margin'       # std_msgs/msg/Float64, degrees left to the tipping line
ENERGY_MARGIN = '/rollover/energy_margin'       # std_msgs/msg/Float64, J
TIME_TO_ROLLOVER = '/rollover/time_to_rollover'  # std_msgs/msg/Float64, s (inf: not heading for a tip)
ROPS_ENERGY = '/rollover/rops_energy'           # std_msgs/msg/Float64, J expected if it tipped now
ROPS_ENERGY_RATIO = '/rollover/rops_energy_ratio'  # std_msgs/msg/Float64, expected / ROPS rating
TILT = '/rollover/tilt'                         # geometry_msgs/msg/Vector3Stamped: x roll, y pitch, z effective tilt (rad)
MAX_SPEED = '/rollover/max_speed'               # std_msgs/msg/Float64, m/s advised to an autonomous machine
STOP = '/rollover/stop'                         # std_msgs/msg/Bool, stop request
DIAGNOSTICS = '/diagnostics'                    # diagnostic_msgs/msg/DiagnosticArray

OUTPUT_TOPICS = {
    LEVEL: 'std_msgs/msg/UInt8',
    STATUS: 'diagnostic_msgs/msg/DiagnosticStatus',
    STATIC_MARGIN: 'std_msgs/msg/Float64',
    ENERGY_MARGIN: 'std_msgs/msg/Float64',
    TIME_TO_ROLLOVER: 'std_msgs/msg/Float64',
    ROPS_ENERGY: 'std_msgs/msg/Float64',
    ROPS_ENERGY_RATIO: 'std_msgs/msg/Float64',
    TILT: 'geometry_msgs/msg/Vector3Stamped',
    MAX_SPEED: 'std_msgs/msg/Float64',
    STOP: 'std_msgs/msg/Bool',
    DIAGNOSTICS: 'diagnostic_msgs/msg/DiagnosticArray',
}

# QoS kinds: 'sensor' = best effort, keep last 5 (qos_profile_sensor_data);
# 'latched' = reliable, transient local, keep last 1 (late joiners get the last value);
# 'diagnostics' = reliable, volatile, keep last 10.
QOS = {topic: 'sensor' for topic in INPUT_TOPICS}
QOS.update({topic: 'latched' for topic in OUTPUT_TOPICS})
QOS[DIAGNOSTICS] = 'diagnostics'


def ros_name(topic: str) -> str:
    """The name the node uses for `topic`: relative to its namespace, except /diagnostics."""
    return topic if topic == DIAGNOSTICS else topic.lstrip('/')
