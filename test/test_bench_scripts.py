"""The benchmark scripts still run against the code (a renamed or removed function breaks a
benchmark only when someone runs ``make bench``): each pure one, with tiny sizes, exits 0 and
prints the figures its README section quotes. Nothing here is timed: the figures' values are not
checked, only that they are printed."""
import os
import subprocess
import sys

import pytest

from conftest import ROOT

CASES = {
    'bench_monitor.py': (['--samples', '1000'], ['| Monitor.update_imu (filter + risk + level) |',
                                                  '| Monitor.update_measurement (CAN speed) |',
                                                  'Monitor.update_imu p99']),
    'bench_replay.py': (['--seconds', '8', '--rounds', '1'], ['ratio replay / ceiling, median of',
                                                              'two replays: summary.json identical',
                                                              'where the replay time goes',
                                                              'the bound without the monitor']),
    'bench_sweep.py': (['--repeats', '1', '--slopes', '5', '--kes', '5', '--loop-slopes', '2', '--loop-kes', '2'],
                       ['speed-up (per scenario):']),
    'bench_bag_writer.py': (['--messages', '2000'], ['run 3: 2000 Float64 messages']),
    'bench_canlog.py': (['--frames', '2000', '--long-line-mb', '1'], ['replay, bag + log:']),
}


@pytest.mark.parametrize('script', sorted(CASES))
def test_benchmark_runs_and_prints_its_figures(script, tmp_path):
    args, lines = CASES[script]
    env = dict(os.environ, MPLBACKEND='Agg')
    done = subprocess.run([sys.executable, str(ROOT / 'bench' / script), *args], capture_output=True, text=True,
                          cwd=tmp_path, env=env, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    missing = [line for line in lines if line not in done.stdout]
    assert not missing, (missing, done.stdout[-3000:])
