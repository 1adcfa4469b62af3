"""The definition of ``rollover_monitor_msgs/msg/RolloverState`` (msgs/rollover_monitor_msgs/msg/RolloverState.msg).

The node publishes it with the rclpy class that ``make env`` builds from that file; the replay
writes it to bags with rosbags, which needs the text (``test/test_state_message.py`` checks that
this copy is the file). Field order = CDR order.
"""

STATE_TYPE = 'rollover_monitor_msgs/msg/RolloverState'

DEFINITION = """\
# The rollover monitor's state after one IMU sample (or after a clock tick while the IMU is silent).
# Published at output_rate_hz and at once on every level change. Level and stop request come in one
# message, so they never disagree; header.stamp tells a consumer how old the state is.
# Units are in the field names (SI, REP-103 body axes: x forward, y left, z up; roll > 0 = right
# side down). NaN = not known (no valid estimate yet, SENSOR_FAULT).

# stamp = the header stamp of the IMU sample this state describes (a tick: the monitor clock);
# frame_id = the machine's base frame
std_msgs/Header header

uint8 LEVEL_OK=0
uint8 LEVEL_CAUTION=1
uint8 LEVEL_WARNING=2
uint8 LEVEL_DANGER=3
uint8 LEVEL_SENSOR_FAULT=4
uint8 level
string level_name
# the reasons for the level (e.g. "static margin 9.9 deg"), empty at OK
string[] reasons

# advice to an autonomous machine
bool stop_request                 # DANGER, or SENSOR_FAULT with advice.stop_on_fault
float64 max_speed_m_s             # speed ceiling advised

# risk figures
float64 static_margin_deg         # degrees left to the static tipping line (turn included)
float64 energy_margin_j           # potential barrier minus roll kinetic energy
float64 time_to_rollover_s        # inf: not heading for a tip
float64 rops_energy_j             # energy the ROPS would take if it tipped now
float64 rops_energy_ratio         # rops_energy_j / ROPS rating
float64 rops_rating_j             # certified rating, else the OECD Code 6 side energy
float64 tilt_deg                  # effective tilt towards the side the machine leans to (gravity + turn)
string side                       # 'left' or 'right': the side it would tip to
bool continuous_rolling           # the expected rollover would not stop on the ROPS

# estimate (EKF)
float64 roll_rad
float64 roll_std_rad
float64 pitch_rad
float64 pitch_std_rad
float64 roll_rate_rad_s
float64 speed_m_s
float64 yaw_rate_rad_s
"""
