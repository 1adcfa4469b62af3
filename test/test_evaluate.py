"""Warning-quality harness: metrics on alarm logs worked out by hand, and `evaluate` on real
labelled MuJoCo recordings (one dangerous, one benign) through the monitor core."""
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from rollover_monitor import cli
from rollover_monitor.evaluation.labels import Label
from rollover_monitor.evaluation.methods import LoadTransfer, StaticStabilityAngle, Tilt
from rollover_monitor.evaluation.metrics import score
from rollover_monitor.evaluation.trace import Trace

ROOT = Path(__file__).resolve().parent.parent
SCENARIOS = ROOT / 'bags' / 'scenarios'
SSA = math.atan2(0.688, 0.600)


def trace(t, roll, speed=None, yaw_rate=None):
    n = len(t)
    z = np.zeros(n)
    return Trace(t_s=np.asarray(t, float), roll=np.asarray(roll, float), pitch=z, roll_rate=z,
                 yaw_rate=z if yaw_rate is None else yaw_rate, speed=z if speed is None else speed,
                 level=np.zeros(n, np.int8), margin_deg=z + 40, ttr_s=z + math.inf, energy_margin=z + 1e3,
                 ttp_s=z + math.inf, valid=np.ones(n, bool))


def ramp_trace():
    # roll grows 2 deg/s from 0: it reaches 20 deg at t = 10 s
    t = np.arange(0.0, 14.0, 0.01)
    return trace(t, np.radians(2.0 * t))


def benign_trace(spike_s):
    # one hour and 5 s (5 s of start-up are not scored) at 10 Hz, two roll spikes to 25 deg
    t = np.arange(0.0, 3605.0, 0.1)
    roll = np.full_like(t, math.radians(5.0))
    for start in (100.0, 200.0):
        roll[(t >= start) & (t < start + spike_s)] = math.radians(25.0)
    return trace(t, roll)


DANGER = Label('ramp', 'dangerous', 0, 14.0, pnr_time_s=12.0, roll_time_s=13.0)
BENIGN = Label('hour', 'benign', 0, 3605.0)


def test_tilt_alarm_lead_times_by_hand():
    # threshold 20 deg reached at 10.00 s, held 0.5 s: the alarm rises at 10.50 s.
    # lead before the PNR 12.0 - 10.5 = 1.5 s; before the roll 13.0 - 10.5 = 2.5 s.
    s = score([(DANGER, ramp_trace())], lambda tr: Tilt(SSA).alarm(tr, 20))
    assert s.detected == 1 and s.before_pnr == 1
    assert s.lead_pnr == [pytest.approx(1.5, abs=0.011)]
    assert s.lead_roll == [pytest.approx(2.5, abs=0.011)]


def test_ssa_alarm_after_the_pnr_is_late():
    # 0.5 x SSA = 24.45 deg, reached at 12.23 s: after the PNR (lead -0.23 s), before the roll
    s = score([(DANGER, ramp_trace())], lambda tr: StaticStabilityAngle(SSA).alarm(tr, 0.5))
    expected = 12.0 - math.degrees(0.5 * SSA) / 2.0
    assert s.detected == 1 and s.before_pnr == 0
    assert s.lead_pnr == [pytest.approx(expected, abs=0.011)]


def test_a_miss_is_scored_as_an_alarm_at_the_roll():
    s = score([(DANGER, ramp_trace())], lambda tr: Tilt(SSA).alarm(tr, 40))
    assert s.detected == 0
    assert s.lead_pnr == [pytest.approx(-1.0)] and s.lead_roll == [pytest.approx(0.0)]


def test_false_alarms_per_hour_by_hand():
    # two 1 s spikes above 20 deg: each lasts past the 0.5 s delay -> 2 alarms in 1 h
    s = score([(BENIGN, benign_trace(1.0))], lambda tr: Tilt(SSA).alarm(tr, 20))
    assert s.benign_hours == pytest.approx(1.0)
    assert s.false_alarms == 2 and s.fa_per_hour == pytest.approx(2.0)
    # 0.3 s spikes never outlast the delay
    s = score([(BENIGN, benign_trace(0.3))], lambda tr: Tilt(SSA).alarm(tr, 20))
    assert s.false_alarms == 0
    # the load-transfer alarm has no delay: tan(25)/tan(48.9) = 0.41 >= 0.4 trips on both
    s = score([(BENIGN, benign_trace(0.3))], lambda tr: LoadTransfer(SSA).alarm(tr, 0.4))
    assert s.false_alarms == 2


def test_hidden_hazard_is_counted_apart():
    hidden = Label('trench', 'dangerous', 0, 14.0, pnr_time_s=12.0, roll_time_s=13.0, sensible_before_pnr=False)
    s = score([(hidden, ramp_trace())], lambda tr: Tilt(SSA).alarm(tr, 20))
    assert s.dangerous == 0 and s.hidden == 1 and s.hidden_before_roll == 1


DANGEROUS_REC = 'fast_turn_b'
BENIGN_REC = 'turn_flat_right'


@pytest.fixture(scope='module')
def evaluated(tmp_path_factory):
    out = tmp_path_factory.mktemp('evaluate')
    rc = cli.main(['evaluate', str(SCENARIOS), '--only', DANGEROUS_REC, BENIGN_REC, '--out', str(out)])
    assert rc == 0
    return out, json.loads((out / 'evaluation.json').read_text())


def test_evaluate_writes_table_plot_and_json(evaluated):
    out, result = evaluated
    assert (out / 'lead_vs_false_alarms.png').stat().st_size > 1000
    table = (out / 'table.md').read_text()
    for name in ('monitor', 'tilt', 'roll_projection', 'ssa', 'ltr'):
        assert f'| {name} |' in table
    assert set(result['recordings']) == {DANGEROUS_REC, BENIGN_REC}


def test_monitor_warns_before_the_pnr_and_not_on_the_benign_turn(evaluated):
    _, result = evaluated
    label = json.loads((SCENARIOS / f'{DANGEROUS_REC}.label.json').read_text())
    rec = result['methods']['monitor_levels']['per_recording']
    assert rec[DANGEROUS_REC]['alarm_s'] is not None
    assert rec[DANGEROUS_REC]['alarm_s'] <= label['pnr_time_s']
    assert rec[BENIGN_REC]['false_alarms'] == 0


def test_bad_label_is_a_one_line_error(tmp_path, capsys):
    shutil.copytree(SCENARIOS / BENIGN_REC, tmp_path / BENIGN_REC)
    data = json.loads((SCENARIOS / f'{BENIGN_REC}.label.json').read_text())
    data['kind'] = 'scary'
    (tmp_path / f'{BENIGN_REC}.label.json').write_text(json.dumps(data))
    rc = cli.main(['evaluate', str(tmp_path), '--out', str(tmp_path / 'out')])
    err = capsys.readouterr().err
    assert rc == 2
    assert '"kind"' in err and len(err.strip().splitlines()) == 1


def test_risk_over_recorded_estimates_is_what_the_monitor_published():
    # The harness replays the filter once and computes the risk over the recorded estimates; the
    # levels must be those the monitor itself publishes when it runs the recording end to end.
    from rollover_monitor.commands.evaluate import _events
    from rollover_monitor.evaluation.trace import assess_log, record_estimates
    from rollover_monitor.monitor import Monitor
    from rollover_monitor.paths import default_tractor_file
    from rollover_monitor.recordings.schedule import tick_period_s
    from rollover_monitor.risk.assess import RiskAssessor
    from rollover_monitor.settings import build_settings, defaults
    from rollover_monitor.tractor import load_tractor
    tractor = load_tractor(default_tractor_file())
    settings = build_settings(defaults())
    tick = int(round(tick_period_s(settings.inputs) * 1e9))
    name = DANGEROUS_REC
    events = list(_events(SCENARIOS / name, SCENARIOS / f'{name}_can.log'))
    published = []
    mon = Monitor(tractor, settings)
    next_tick = None
    for stamp, kind, item in events:
        if next_tick is None:
            next_tick = -(-stamp // tick) * tick
        while next_tick <= stamp:
            mon.tick(next_tick)
            next_tick += tick
        if kind == 'imu':
            published.append(int(mon.update_imu(item).level))
        else:
            mon.update_measurement(item)
    log = record_estimates(Monitor(tractor, settings), events, tick)
    tr = assess_log(log, RiskAssessor.from_settings(tractor, settings), 0)
    assert max(published) >= 2                          # the run reaches WARNING: a real comparison
    assert tr.level.tolist() == published


NEAR_LIMIT_TURNS = ('turn_limit_a', 'turn_limit_b', 'turn_limit_c', 'turn_limit_d')


def test_no_warning_in_brisk_uphill_turns_near_the_limit(tmp_path):
    # The fast_turn manoeuvre (uphill, 4.5 m radius, on 12-14 deg) at 4.9-5.1 m/s instead of
    # 6.5-7.0: the engine's tractor stays on its four wheels. Extrapolating the turn-in's yaw-rate
    # trend 1.5 s ahead (the earlier default) forecast a point of no return in these turns and
    # raised WARNING; the monitor as scored (config/warning_quality.yaml) must stay below WARNING
    # on all four, and still warn before the PNR of the turn that is too fast.
    rc = cli.main(['evaluate', str(SCENARIOS), '--only', *NEAR_LIMIT_TURNS, DANGEROUS_REC,
                   '--params', str(ROOT / 'config' / 'warning_quality.yaml'), '--out', str(tmp_path)])
    assert rc == 0
    result = json.loads((tmp_path / 'evaluation.json').read_text())
    assert all(result['recordings'][name]['kind'] == 'benign' for name in NEAR_LIMIT_TURNS)
    levels = result['methods']['monitor_levels']
    (_, tune), = levels['curve_tune']          # turn_limit_a and _c
    (_, test), = levels['curve_test']          # turn_limit_b and _d, and fast_turn_b
    assert tune['false_alarms'] == 0 and tune['benign_hours'] > 0
    assert test['false_alarms'] == 0 and test['benign_hours'] > 0
    assert test['dangerous'] == 1 and test['share_before_pnr'] == 1.0
