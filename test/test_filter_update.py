"""The filter's update with the gate's innovation covariance (S computed once) gives what
filterpy's ExtendedKalmanFilter.update gives, within 1e-9, on the demo recording and on the
synthetic tip recording: every IMU sample and CAN value, state and covariance after each."""
import numpy as np
import pytest

from rollover_monitor import conversions
from rollover_monitor.estimation.filter import RollFilter
from rollover_monitor.recordings import synthetic
from rollover_monitor.recordings.bag import BagReader
from rollover_monitor.settings import build_settings, defaults

from conftest import ROOT


def inputs_of(bag):
    with BagReader(bag) as reader:
        for m in reader.messages():
            kind = conversions.TOPIC_KINDS.get(m.topic)
            if kind is not None:
                yield from conversions.input_measurements(kind, reader.deserialize(m.raw, m.msgtype))


@pytest.mark.parametrize('which', ['demo', 'tip'])
def test_update_equals_filterpy_reference(which, tmp_path):
    bag = ROOT / 'bags' / 'demo' if which == 'demo' else synthetic.write_bag(tmp_path / 'tip', synthetic.tip_messages())
    cfg = build_settings(defaults()).filter
    fast, ref = RollFilter(cfg), RollFilter(cfg)
    ref.reference_update = True
    n = worst_x = worst_p = 0.0
    for sample in inputs_of(bag):
        if hasattr(sample, 'gyro'):
            a, b = fast.update_imu(sample), ref.update_imu(sample)
        else:
            a, b = fast.update_scalar(sample), ref.update_scalar(sample)
        assert (a.accepted, a.reason, a.gated) == (b.accepted, b.reason, b.gated)
        if fast.initialised:
            worst_x = max(worst_x, float(np.max(np.abs(fast._ekf.x - ref._ekf.x))))
            worst_p = max(worst_p, float(np.max(np.abs(fast.covariance() - ref.covariance()))))
        n += 1
    assert n > 1000
    assert worst_x <= 1e-9 and worst_p <= 1e-9, (worst_x, worst_p)
    assert fast.counters == ref.counters
