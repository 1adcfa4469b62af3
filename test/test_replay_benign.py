"""Benign driving replayed: a turn at 4.5 m/s with the wheels slipping (wheel speed 6 m/s for 2 s
in every 10 s). The filter gates the wheel speed; that is an inconsistency between the sensors,
reported as such, never a SENSOR_FAULT (with advice.stop_on_fault a robot would stop for nothing)."""
from rollover_monitor.recordings import synthetic
from rollover_monitor.recordings.replay import replay


def test_wheel_slip_in_a_turn_is_no_sensor_fault(tmp_path, tractor):
    bag = synthetic.write_bag(tmp_path / 'turn', synthetic.turn_messages(60.0))
    res = replay(bag, tmp_path / 'out', tractor=tractor)
    sm = res.summary
    changes = sm['levels']['changes']
    into_fault = [c for c in changes if c['to'] == 'SENSOR_FAULT']
    assert into_fault == [], changes
    assert sm['levels']['time_in_level_s']['SENSOR_FAULT'] < 1.0          # the start-up only
    speed = sm['monitor_inputs']['speed']
    assert speed['reasons'].get('gated', 0) >= 20, speed                   # the slips were seen and gated
    assert speed['received'] == speed['processed'] + speed['rejected']
