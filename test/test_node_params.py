"""Parameters of the node: declaration from the PARAMS table, runtime changes through the
set_parameters service (what `ros2 param set` calls), and the node started from
config/monitor.yaml as a subprocess, stopped with SIGINT."""
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rcl_interfaces.msg import ParameterType
from rcl_interfaces.srv import SetParameters
from rclpy.parameter import Parameter

from rollover_monitor import topics
from rollover_monitor.monitor import DIAG_ERROR
from rollover_monitor.risk.levels import Level
from rollover_monitor.ros.testing import Harness, diag_level, test_domain_id, unique
from rollover_monitor.settings import PARAMS, load_params_file

ROOT = Path(__file__).resolve().parents[1]
PARAMS_FILE = ROOT / 'config' / 'monitor.yaml'


@pytest.fixture
def harness(context):
    h = Harness(context, {'can.enabled': False, 'inputs.require_speed': False})
    yield h
    h.close()


def set_params(h, **values):
    """Call /rollover_monitor/set_parameters like `ros2 param set` (dots given as __)."""
    client = h.probe.create_client(SetParameters, f'/{h.node.get_name()}/set_parameters')
    try:
        assert h.spin_until(client.service_is_ready, 5.0)
        req = SetParameters.Request()
        req.parameters = [Parameter(k.replace('__', '.'), value=v).to_parameter_msg() for k, v in values.items()]
        future = client.call_async(req)
        assert h.spin_until(future.done, 5.0)
        return future.result().results
    finally:
        h.probe.destroy_client(client)


def test_every_param_declared_with_description_and_range(harness):
    node = harness.node
    for p in PARAMS:
        assert node.has_parameter(p.name), p.name
        d = node.describe_parameter(p.name)
        assert d.description.startswith(p.description), p.name
        assert d.read_only == p.read_only, p.name
        if p.lo is not None:
            assert d.type == ParameterType.PARAMETER_DOUBLE
            assert len(d.floating_point_range) == 1, p.name
            r = d.floating_point_range[0]
            assert (r.from_value, r.to_value) == (p.lo, p.hi), p.name
            assert f'[{p.lo:g} .. {p.hi:g}]' in d.description
        if p.read_only:
            assert d.description.endswith('[read-only]')
        value = node.get_parameter(p.name).value
        if p.name in ('can.enabled', 'inputs.require_speed', 'blackbox.directory', 'output_rate_hz'):   # set by the fixture
            continue
        if isinstance(p.default, list):
            assert list(value) == p.default
        else:
            assert value == p.default, p.name


def test_valid_runtime_parameters_accepted_and_applied(harness):
    h = harness
    # until the start-up fault has passed its recovery hold (the sample count depends on the load)
    for _ in range(2000):
        h.publish_imu(0.0)
        h.spin_for(0.005)
        if h.levels() and h.levels()[-1] == Level.OK:
            break
    assert h.levels()[-1] == Level.OK
    assert h.received[topics.STATE][-1].msg.max_speed_m_s == pytest.approx(3.0)
    res = set_params(h, advice__max_speed=2.0, diagnostics__period_s=0.2, blackbox__enabled=False)
    assert all(r.successful for r in res), [r.reason for r in res]
    assert h.node.monitor.risk.advice.max_speed == 2.0
    assert h.node.monitor.settings.advice.max_speed == 2.0
    assert h.node.blackbox.enabled is False
    assert h.node.pipeline.schedule.diag_period_ns == 200_000_000
    for _ in range(2000):                    # until a state computed after the change arrives
        h.publish_imu(0.0)
        h.spin_for(0.005)
        if h.received[topics.STATE][-1].msg.max_speed_m_s == pytest.approx(2.0):
            break
    assert h.received[topics.STATE][-1].msg.max_speed_m_s == pytest.approx(2.0)
    n = len(h.received[topics.DIAGNOSTICS])
    h.spin_for(0.7)
    assert len(h.received[topics.DIAGNOSTICS]) - n >= 2               # now every 0.2 s
    node_diag = h.find_diagnostic(': node')
    assert {kv.key: kv.value for kv in node_diag.values}['parameter_changes'] == '3'


def _env():
    env = dict(os.environ)
    env.update(ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST', ROS_DOMAIN_ID=str(test_domain_id()),
               PYTHONUNBUFFERED='1')
    return env


def test_node_starts_from_params_file_as_subprocess_and_stops_on_sigint(context, tmp_path):
    assert load_params_file(PARAMS_FILE)             # the file is valid for the replay too
    cmd = [sys.executable, '-m', 'rollover_monitor.ros.node', '--ros-args', '--params-file', str(PARAMS_FILE),
           '-p', 'can.interface:=virtual', '-p', f'can.channel:={unique("rollover_params")}',
           '-p', 'diagnostics.period_s:=0.2', '-p', f'blackbox.directory:={tmp_path}']
    proc = subprocess.Popen(cmd, env=_env(), cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    probe = None
    try:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        from rollover_monitor.ros.messages import message_class, qos_for_topic
        probe = rclpy.create_node(unique('param_probe'), context=context)
        got = {'level': [], 'diag': []}
        probe.create_subscription(message_class('std_msgs/msg/UInt8'), topics.LEVEL,
                                  lambda m: got['level'].append(m.data), qos_for_topic(topics.LEVEL))
        probe.create_subscription(message_class('diagnostic_msgs/msg/DiagnosticArray'), topics.DIAGNOSTICS,
                                  lambda m: got['diag'].append(m), qos_for_topic(topics.DIAGNOSTICS))
        ex = SingleThreadedExecutor(context=context)
        ex.add_node(probe)
        end = time.monotonic() + 20.0
        while time.monotonic() < end and proc.poll() is None:
            ex.spin_once(timeout_sec=0.01)
            if got['level'] and got['diag']:
                break
        assert proc.poll() is None, proc.communicate()
        assert got['level'] and got['level'][-1] == Level.SENSOR_FAULT, got['level']
        names = {st.name: diag_level(st) for st in got['diag'][-1].status}
        assert names['rollover_monitor: imu'] == DIAG_ERROR
        assert 'rollover_monitor: can bus' in names
        ex.remove_node(probe)
        ex.shutdown()
    finally:
        if probe is not None:
            probe.destroy_node()
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        try:
            out, err = proc.communicate(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            out, err = proc.communicate()
            pytest.fail(f'node did not stop on SIGINT: {err}')
    assert proc.returncode == 0, err
    assert 'Traceback' not in err, err
    assert 'rollover monitor up' in err + out


def test_bad_parameter_value_stops_startup_with_a_message():
    cmd = [sys.executable, '-m', 'rollover_monitor.ros.node', '--ros-args', '--params-file', str(PARAMS_FILE),
           '-p', 'can.enabled:=false', '-p', 'thresholds.danger_margin_deg:=200.0']
    proc = subprocess.run(cmd, env=_env(), cwd=ROOT, capture_output=True, text=True, timeout=30)
    assert proc.returncode == 2, proc.stderr
    assert 'thresholds.danger_margin_deg' in proc.stderr and 'not started' in proc.stderr
    assert 'Traceback' not in proc.stderr


@pytest.mark.parametrize('content, expect', [
    ('rollover_monitor:\n  ros__parameters:\n    thresholds:\n      caution_margin_dg: 3.0\n',
     "unknown parameter 'thresholds.caution_margin_dg'"),
    ('rollover_monitor:\n  ros__parameters:\n    thresholds:\n      caution_margin_deg: 300.0\n',
     'thresholds.caution_margin_deg'),
    ('rollover_monitor: [\n', 'not valid YAML'),      # read by the bounded YAML reader before rcl
])
def test_bad_params_file_stops_the_start_with_a_named_error(tmp_path, content, expect):
    """A typo, an out-of-range value or an unparseable file: exit code 2, a message naming it, no traceback."""
    path = tmp_path / 'bad.yaml'
    path.write_text(content)
    env = dict(os.environ, ROS_DOMAIN_ID=str(test_domain_id()))
    res = subprocess.run([sys.executable, '-m', 'rollover_monitor.ros.node', '--ros-args', '--params-file', str(path),
                          '-p', 'can.interface:=virtual'], capture_output=True, text=True, timeout=60, env=env)
    assert res.returncode == 2
    assert expect in res.stdout + res.stderr
    assert 'Traceback' not in res.stdout + res.stderr


@pytest.mark.parametrize('param', [p for p in PARAMS if p.lo is not None], ids=lambda p: p.name)
def test_every_ranged_param_out_of_range_is_refused_naming_it(param, tmp_path):
    """Above its range, below it, or NaN: the params file is refused with an error naming the field
    (the same check the node applies to a params file and to a runtime change)."""
    from rollover_monitor.settings import SettingsError
    span = max(abs(param.hi - param.lo), 1.0)
    for bad in (param.hi + span, param.lo - span, '.nan'):
        head, _, leaf = param.name.rpartition('.')
        body = f'{leaf}: {bad}' if not head else '\n'.join(
            ['  ' * (i + 2) + part + ':' for i, part in enumerate(head.split('.'))]
            + ['  ' * (len(head.split('.')) + 2) + f'{leaf}: {bad}'])
        text = 'rollover_monitor:\n  ros__parameters:\n' + (body if head else '    ' + body) + '\n'
        path = tmp_path / 'bad.yaml'
        path.write_text(text)
        with pytest.raises(SettingsError) as err:
            load_params_file(path)
        assert err.value.name == param.name, (text, str(err.value))
