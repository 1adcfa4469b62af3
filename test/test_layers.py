"""The house rules: no import runs up a floor, and the core imports no ROS, bag or CAN-bus library."""
import ast
from pathlib import Path

PKG = Path(__file__).resolve().parent.parent / 'rollover_monitor'

# floor of each module (first match wins): 0 ground, 1 physics, 2 domain, 3 pipelines, 4 shells
FLOORS = [
    ('recordings.schedule', 3), ('recordings.summary', 3), ('recordings.errors', 3),
    ('recordings.mcap_salvage', 3), ('recordings', 4),         # the rest of recordings/ is the bag shell
    ('tractor', 0), ('paths', 0), ('errors', 0), ('yaml_file', 0),
    ('physics', 1), ('standards', 1),
    ('estimation', 2), ('risk', 2), ('can', 2),
    ('monitor', 3), ('pipeline', 3), ('evaluation', 3), ('diagnosis', 3), ('settings', 3), ('topics', 3),
    ('state_definition', 3), ('conversions', 3), ('plots', 3),
    ('cli', 4), ('commands', 4), ('ros', 4), ('canbus', 4),
]
SHELL_LIBRARIES = ('rclpy', 'rosbags', 'can', 'sensor_msgs', 'std_msgs', 'geometry_msgs', 'diagnostic_msgs',
                   'rosgraph_msgs', 'rcl_interfaces')


def floor(module: str):
    rel = module.removeprefix('rollover_monitor.')
    for prefix, level in FLOORS:
        if rel == prefix or rel.startswith(prefix + '.'):
            return level
    return None


def modules():
    for path in sorted(PKG.rglob('*.py')):
        parts = path.relative_to(PKG.parent).with_suffix('').parts
        name = '.'.join(parts[:-1] if parts[-1] == '__init__' else parts)
        yield name, ast.parse(path.read_text())


def imports(tree):
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module
        elif isinstance(node, ast.Import):
            for alias in node.names:
                yield alias.name


def test_every_module_has_a_floor():
    assert [m for m, _ in modules() if m != 'rollover_monitor' and floor(m) is None] == []


def test_no_import_runs_up_a_floor():
    up = []
    for name, tree in modules():
        me = floor(name)
        for target in imports(tree):
            if target.startswith('rollover_monitor.') and me is not None:
                there = floor(target)
                if there is not None and there > me:
                    up.append(f'{name} (floor {me}) imports {target} (floor {there})')
    assert up == []


def test_core_imports_no_ros_bag_or_can_bus_library():
    bad = []
    for name, tree in modules():
        if floor(name) is not None and floor(name) < 4:
            for target in imports(tree):
                if target.split('.')[0] in SHELL_LIBRARIES:
                    bad.append(f'{name} imports {target}')
    assert bad == []


BLOCKED_AT_RUN_TIME = ('can', 'rclpy', 'rosbags', 'cantools', 'ament_index_python', 'sensor_msgs', 'std_msgs',
                       'geometry_msgs', 'diagnostic_msgs', 'rcl_interfaces')


def test_core_imports_and_runs_with_ros_bag_and_can_libraries_blocked():
    """Not only the import statements: every core module is imported, and a monitor run on the
    thesis tractor, in a process where these libraries cannot be imported at all."""
    import subprocess
    import sys
    core = sorted(name for name, _ in modules() if floor(name) is not None and floor(name) < 4)
    code = f'''
import sys
class Blocker:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in {BLOCKED_AT_RUN_TIME!r}:
            raise ImportError('blocked: ' + name)
sys.meta_path.insert(0, Blocker())
import importlib
for m in {core!r}:
    importlib.import_module(m)
from rollover_monitor.monitor import Monitor
from rollover_monitor.estimation.samples import ImuSample
from rollover_monitor.settings import build_settings, defaults
from rollover_monitor.tractor import load_tractor
from rollover_monitor.paths import default_tractor_file
m = Monitor(load_tractor(default_tractor_file()), build_settings(defaults()))
for i in range(50):
    out = m.update_imu(ImuSample(stamp_ns=10**18 + i * 5_000_000, gyro=(0.0, 0.0, 0.0), accel=(0.0, 0.0, 9.81)))
leaked = sorted({{n.split('.')[0] for n in sys.modules}} & set({BLOCKED_AT_RUN_TIME!r}))
print('ok', len({core!r}), leaked)
'''
    proc = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert proc.stdout.split()[0] == 'ok' and proc.stdout.strip().endswith('[]'), proc.stdout
