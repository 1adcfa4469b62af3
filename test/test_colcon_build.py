"""The package also builds with colcon in a ROS workspace (ament_python)."""
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
COLCON = Path(sys.executable).parent / 'colcon'


@pytest.mark.skipif(not COLCON.exists(), reason='colcon is installed by requirements.txt')
def test_colcon_build_installs_executables_and_data(tmp_path):
    src = tmp_path / 'ws' / 'src' / 'rollover_monitor'
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns('.venv', 'out', 'build', 'install', 'log', '.git',
                                                             '__pycache__', '*.egg-info', '.pytest_cache'))
    env = dict(os.environ, PATH=f'{COLCON.parent}{os.pathsep}{os.environ.get("PATH", "")}')
    res = subprocess.run([str(COLCON), 'build', '--packages-select', 'rollover_monitor'], cwd=tmp_path / 'ws',
                         env=env, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stdout + res.stderr
    inst = tmp_path / 'ws' / 'install' / 'rollover_monitor'
    for exe in ('rollover-monitor', 'rollover_monitor_node', 'rollover_monitor_player'):
        assert (inst / 'lib' / 'rollover_monitor' / exe).is_file(), exe
    share = inst / 'share' / 'rollover_monitor'
    assert (share / 'package.xml').is_file()
    assert (share / 'config' / 'thesis_tractor.yaml').is_file()
    assert (share / 'config' / 'monitor.yaml').is_file()
    assert (inst / 'share' / 'ament_index' / 'resource_index' / 'packages' / 'rollover_monitor').is_file()
