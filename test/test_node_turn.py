"""Turning on a slope through the running node (sim time, CAN speed on /can/wheel_speed).

Same roll of 25 deg (REP-103: right side down). At standstill the static margin is
48.9 - 25 = 23.9 deg: OK. A left turn (yaw rate +0.5 rad/s) at 5 m/s pushes the effective
gravity further right (v·r = 2.5 m/s^2, the accelerometer reads it): the effective tilt is about
37 deg, the margin about 12 deg, so the level must rise to at least CAUTION. A commercial tilt
alarm that reads the roll angle alone would see the same 25 deg in both cases.
"""
import math

import pytest

from rollover_monitor import topics
from rollover_monitor.risk.levels import Level
from rollover_monitor.ros.testing import Harness

ROLL = math.radians(25.0)
DT = 0.005


def drive(context, speed, yaw_rate, seconds=2.0):
    h = Harness(context, {'can.enabled': False}, sim_time=True)
    try:
        for i in range(int(seconds / DT)):
            h.advance(DT)
            if i % 4 == 0:                                   # CAN speed at 50 Hz
                h.publish_speed(speed)
            h.publish_imu(ROLL, speed=speed, yaw_rate=yaw_rate)
        h.spin_for(0.05)
        levels = [lv for lv in h.levels() if lv != Level.SENSOR_FAULT]
        state = h.received[topics.STATE][-1].msg
        margin, tilt, max_speed = state.static_margin_deg, state, state.max_speed_m_s
        est = h.node.monitor.filter.state()
        return levels, margin, tilt, max_speed, est
    finally:
        h.close()


def test_left_turn_on_slope_raises_level_standstill_stays_ok(context):
    still_levels, still_margin, still_tilt, _, _ = drive(context, 0.0, 0.0)
    turn_levels, turn_margin, turn_tilt, turn_vmax, est = drive(context, 5.0, 0.5)

    # the estimator sees the same roll in both cases and the turn's speed and yaw rate
    assert math.degrees(still_tilt.roll_rad) == pytest.approx(25.0, abs=1.0)
    assert math.degrees(turn_tilt.roll_rad) == pytest.approx(25.0, abs=1.5)
    assert est.speed == pytest.approx(5.0, abs=0.3) and est.yaw_rate == pytest.approx(0.5, abs=0.05)

    assert set(still_levels) == {Level.OK}, still_levels
    assert still_margin == pytest.approx(48.9 - 25.0, abs=1.0)

    assert max(turn_levels) >= Level.CAUTION, turn_levels
    assert turn_levels[-1] >= Level.CAUTION
    assert turn_margin < still_margin - 8.0, (turn_margin, still_margin)
    assert turn_tilt.tilt_deg > still_tilt.tilt_deg + 8.0      # effective tilt
    assert turn_vmax < 5.0                                                     # advised to slow down
