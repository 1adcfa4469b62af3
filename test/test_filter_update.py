"""The filter's compiled step (estimation/kernel.py: predict covariance, gate, Joseph update, the
innovation covariance computed once; estimation/imu_step.py: the model's usual IMU step in one
call) gives what filterpy's ExtendedKalmanFilter predict and update
give with numpy (``reference_update``), within 1e-9, on the demo recording, the short field
recording and the synthetic tip recording: every IMU sample and CAN value, state and covariance after each; and on
a drive whose sensors disagree: the accelerometer gated (its noise adapting), gate recoveries of
the gyro (re-initialised states), the wheel speed (opening the slip state) and the CAN roll
(inflated to admit it). The compiled IMU step gives what the Python model gives around the same
kernel within 1e-12, on the same inputs, and so does the compiled CAN step."""
import math

import numpy as np
import pytest

from rollover_monitor import conversions
from rollover_monitor.estimation import imu_step, kernel
from rollover_monitor.estimation.filter import RollFilter
from rollover_monitor.estimation.samples import ImuSample, ScalarMeasurement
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


def disagreeing_inputs():
    """10 s at 200 Hz IMU, 20 Hz CAN: a roll step the gyro never saw (the accelerometer gated),
    a gyro glitch of two samples, a wheel speed jumping 1.5 m/s once the ground speed is gone
    (slip), a CAN roll 25 deg off."""
    g = 9.80665
    for i in range(2000):
        t = i * 5_000_000
        roll = math.radians(30.0) if i >= 400 else 0.0
        gyro = [3.0, 0.0, 0.0] if i in (1500, 1501) else [0.0, 0.0, 0.0]
        yield ImuSample(t, gyro, [0.0, g * math.sin(roll), g * math.cos(roll)])
        if i % 10 == 5:
            if i < 1000:                   # then the radar drops out and the wheels slip
                yield ScalarMeasurement(t + 1_000_000, 'ground_speed', 3.0)
            yield ScalarMeasurement(t + 2_000_000, 'wheel_speed', 4.5 if i >= 1000 else 3.0)
            if i >= 1200:
                yield ScalarMeasurement(t + 3_000_000, 'roll', roll + math.radians(25.0))


RECORDINGS = {'demo': ROOT / 'bags' / 'demo', 'field_short': ROOT / 'bags' / 'field' / 'short'}


def samples_of(which, tmp_path):
    if which == 'disagreeing':
        return disagreeing_inputs()
    bag = (RECORDINGS[which] if which in RECORDINGS
           else synthetic.write_bag(tmp_path / 'tip', synthetic.tip_messages()))
    return inputs_of(bag)


def compare(fast, ref, samples):
    """Run both filters on the samples: (samples, largest state difference, largest covariance
    difference); every update's verdict must agree."""
    n = worst_x = worst_p = 0
    for sample in samples:
        if hasattr(sample, 'gyro'):
            a, b = fast.update_imu(sample), ref.update_imu(sample)
        else:
            a, b = fast.update_scalar(sample), ref.update_scalar(sample)
        assert (a.accepted, a.reason, a.gated) == (b.accepted, b.reason, b.gated)
        if fast.initialised:
            worst_x = max(worst_x, float(np.max(np.abs(fast._ekf.x - ref._ekf.x))))
            worst_p = max(worst_p, float(np.max(np.abs(fast.covariance() - ref.covariance()))))
        n += 1
    return n, worst_x, worst_p


@pytest.mark.parametrize('which', ['demo', 'field_short', 'tip', 'disagreeing'])
def test_compiled_imu_step_equals_the_python_model(which, tmp_path):
    cfg = build_settings(defaults()).filter
    fast, python = RollFilter(cfg), RollFilter(cfg)
    python.compiled_step = False
    n, worst_x, worst_p = compare(fast, python, samples_of(which, tmp_path))
    assert n > 1000
    assert worst_x <= 1e-12 and worst_p <= 1e-12, (worst_x, worst_p)
    assert fast.counters == python.counters
    assert fast.nis_means() == pytest.approx(python.nis_means(), rel=1e-12, nan_ok=True)
    fused = fast.counters['imu_accepted']
    assert python.compiled_steps == 0 and 0.9 * fused <= fast.compiled_steps <= fused
    can = sum(fast.counters[f'{k}_accepted'] for k in ('can_roll', 'can_pitch', 'can_speed'))
    assert python.compiled_can_steps == 0 and 0.9 * can <= fast.compiled_can_steps <= can and can > 0


@pytest.mark.parametrize('which', ['demo', 'field_short', 'tip', 'disagreeing'])
def test_update_equals_filterpy_reference(which, tmp_path):
    samples = samples_of(which, tmp_path)
    cfg = build_settings(defaults()).filter
    fast, ref = RollFilter(cfg), RollFilter(cfg)
    ref.reference_update = True
    n, worst_x, worst_p = compare(fast, ref, samples)
    assert n > 1000
    assert ref.compiled_steps == ref.compiled_can_steps == 0 and fast.compiled_steps > 0
    assert worst_x <= 1e-9 and worst_p <= 1e-9, (worst_x, worst_p)
    assert fast.counters == ref.counters
    if which == 'disagreeing':
        recovered = {k: v for k, v in fast.counters.items() if k.endswith('_gate_recovered')}
        assert all(recovered[f'{k}_gate_recovered'] >= 1 for k in ('gyro', 'can_speed', 'can_roll')), recovered
        assert fast.counters['accel_rejected'] > 0


def _as_arrays(sample):
    if not hasattr(sample, 'gyro'):
        return sample
    return sample._replace(gyro=np.array(sample.gyro), accel=np.array(sample.accel))


@pytest.mark.parametrize('which', ['demo', 'disagreeing'])
def test_usual_sample_from_floats_equals_the_array_path(which, tmp_path):
    """The shells hand the readings as lists of floats, and the usual sample takes the compiled
    step straight from them (``RollFilter._values_step``); the same readings as numpy arrays
    take the full path into the same kernel: identical states, counters and verdicts."""
    cfg = build_settings(defaults()).filter
    floats, arrays = RollFilter(cfg), RollFilter(cfg)
    taken = []
    values_step = floats._values_step
    floats._values_step = lambda s: taken.append(1) or values_step(s)
    for sample in samples_of(which, tmp_path):
        if hasattr(sample, 'gyro'):
            a, b = floats.update_imu(sample), arrays.update_imu(_as_arrays(sample))
        else:
            a, b = floats.update_scalar(sample), arrays.update_scalar(sample)
        assert a == b
        assert np.array_equal(floats._ekf.x, arrays._ekf.x) and np.array_equal(floats._ekf.P, arrays._ekf.P)
    assert floats.counters == arrays.counters and floats.compiled_steps == arrays.compiled_steps > 1000
    assert len(taken) >= floats.compiled_steps


@pytest.mark.parametrize('bad, why', [
    ([math.nan, 0.0, 0.0], 'gyro is not 3 finite numbers'),
    ([0.0, math.inf, 0.0], 'gyro is not 3 finite numbers'),
    ([40.0, 0.0, 0.0], 'gyro saturated'),
    ([0.0, 0.0, -40.0], 'gyro saturated'),
])
def test_bad_reading_of_an_initialised_filter_is_rejected_and_counted(bad, why):
    """A reading the compiled call declines goes the full way: rejected as invalid, named,
    counted, and the state left as it was; the next good sample is fused again."""
    g = 9.80665
    f = RollFilter()
    for i in range(300):
        f.update_imu(ImuSample(i * 5_000_000, [0.0, 0.0, 0.0], [0.0, 0.0, g]))
    x, steps = f._ekf.x.copy(), f.compiled_steps
    res = f.update_imu(ImuSample(300 * 5_000_000, bad, [0.0, 0.0, g]))
    assert (res.accepted, res.reason) == (False, 'invalid') and res.detail.startswith(why)
    assert f.counters['imu_invalid'] == 1 and np.array_equal(f._ekf.x, x) and f.compiled_steps == steps
    res = f.update_imu(ImuSample(300 * 5_000_000, [0.0, 0.0, 0.0], [0.0, 0.0, 200.0]))
    assert (res.reason, f.counters['imu_invalid']) == ('invalid', 2) and 'accel saturated' in res.detail
    res = f.update_imu(ImuSample(301 * 5_000_000, [0, 0, 0], [0.0, 0.0, g]))        # ints: the full path
    assert res.accepted and f.compiled_steps == steps + 1
    assert f.update_imu(ImuSample(302 * 5_000_000, [0.0, 0.0, 0.0], [0.0, 0.0, g])).accepted
    assert f.compiled_steps == steps + 2


def test_kernel_is_compiled_when_a_filter_is_built():
    """No sample pays for compilation: building a filter loads (or compiles) every kernel for the
    filter's array types, and the first sample runs on the already-compiled code."""
    RollFilter()
    compiled = {f.__name__: len(f.signatures) for f in (kernel.predict_covariance, kernel.innovation,
                                                        kernel.joseph_update, kernel.stacked_update,
                                                        kernel.projected_variance, kernel.all_finite,
                                                        imu_step.imu_step, imu_step.imu_step_into,
                                                        imu_step.imu_values_step, imu_step.estimate_values,
                                                        imu_step.scalar_step, imu_step.scalar_step_into)}
    assert all(compiled.values()), compiled
    kernels = (kernel.innovation, kernel.joseph_update, imu_step.imu_step, imu_step.imu_step_into,
               imu_step.imu_values_step, imu_step.estimate_values, imu_step.scalar_step, imu_step.scalar_step_into,
               imu_step.transition, imu_step.process_noise, imu_step.accel_model, imu_step.scalar_model)
    before = {f.__name__: len(f.signatures) for f in kernels}
    f = RollFilter()
    for s in list(disagreeing_inputs())[:50]:
        f.update_imu(s) if hasattr(s, 'gyro') else f.update_scalar(s)
    assert f.compiled_steps > 0
    assert {fn.__name__: len(fn.signatures) for fn in kernels} == before


@pytest.mark.parametrize('kind', [imu_step.ROLL, imu_step.PITCH, imu_step.SPEED, imu_step.WHEEL_SPEED])
@pytest.mark.parametrize('z', [0.05, 40.0, math.nan])        # usual, far outside the gate, not finite
def test_scalar_step_into_writes_what_scalar_step_returns(kind, z):
    """The CAN step the filter calls writes the state in place: on OK exactly the arrays
    ``scalar_step`` returns, on FALLBACK nothing (the filter's Python path then takes the value)."""
    rng = np.random.default_rng(7 + kind)
    n = imu_step._N
    x = rng.normal(0.0, 0.1, (n, 1))
    a = rng.normal(0.0, 0.05, (n, n))
    P = a @ a.T + 1e-3 * np.eye(n)
    args = (kind, z, 1e-4, 0.005, 0.01, 1.0, 1.0, 1e-3, np.full(6, 0.01), np.zeros(3), np.full(n, 1e6), 9.80665,
            True, False, 0.2, 0.1, 0.1, 3.8)
    status, nis, xn, Pn = imu_step.scalar_step(x.copy(), P.copy(), *args)
    x_in, P_in = x.copy(), P.copy()
    status_in, nis_in = imu_step.scalar_step_into(x_in, P_in, *args)
    assert status_in == status and (nis_in == nis or (math.isnan(nis) and math.isnan(nis_in)))
    if status == imu_step.OK:
        assert np.array_equal(x_in, xn) and np.array_equal(P_in, Pn)
        assert not np.array_equal(x_in, x)
    else:
        assert np.array_equal(x_in, x) and np.array_equal(P_in, P)
    assert (status == imu_step.OK) == (z == 0.05)
