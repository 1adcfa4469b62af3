"""Build the interface package msgs/rollover_monitor_msgs into a virtual environment (make env).

ament_cmake and the rosidl generators come as PyPI wheels; the package is configured with
cmake, built and installed with the environment as its prefix, so that its Python module lands
in site-packages and its libraries in <venv>/lib (which the wheels' start-up hook puts on the
library path). Needs cmake >= 3.16 and a C/C++ compiler on the machine.

The exported CMake files of the message wheels (std_msgs, builtin_interfaces, ...) name the
Python and numpy include folders of the machine the wheels were built on
(/opt/python/cp311-cp311/...); they are pointed at this environment's folders first, or cmake
refuses the imported targets.

Usage: python msgs/install_msgs.py [VENV]   (default: the running interpreter's prefix)
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

HERE = Path(__file__).resolve().parent
PACKAGE = HERE / 'rollover_monitor_msgs'
BUILD_ROOT = '/opt/python/cp311-cp311'


def fix_wheel_paths(prefix: Path) -> int:
    """Point the wheels' CMake export files at this interpreter's include folders."""
    import numpy
    py_inc = sysconfig.get_paths()['include']
    repl = [(f'{BUILD_ROOT}/include/python3.11', py_inc),
            (f'{BUILD_ROOT}/lib/python3.11/site-packages/numpy/_core/include', numpy.get_include())]
    fixed = 0
    for path in (prefix / 'share').glob('*/cmake/*.cmake'):
        text = path.read_text(errors='replace')
        if BUILD_ROOT not in text:
            continue
        new = text
        for old, rep in repl:
            new = new.replace(old, rep)
        if new != text:
            path.write_text(new)
            fixed += 1
    return fixed


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    prefix = Path(argv[0]).resolve() if argv else Path(sys.prefix)
    cmake = shutil.which('cmake')
    if cmake is None or shutil.which('cc') is None and shutil.which('gcc') is None:
        sys.stderr.write('install_msgs: error: building rollover_monitor_msgs needs cmake and a C/C++ compiler '
                         '(e.g. apt-get install cmake g++)\n')
        return 2
    fix_wheel_paths(prefix)
    build = prefix / 'build' / 'rollover_monitor_msgs'
    env = dict(os.environ, CMAKE_PREFIX_PATH=str(prefix), AMENT_PREFIX_PATH=str(prefix),
               PATH=f'{prefix / "bin"}{os.pathsep}{os.environ.get("PATH", "")}')
    python = str(prefix / 'bin' / 'python')
    steps = [[cmake, '-S', str(PACKAGE), '-B', str(build), f'-DCMAKE_INSTALL_PREFIX={prefix}',
              f'-DPython3_EXECUTABLE={python}', '-DBUILD_TESTING=OFF', '-DCMAKE_BUILD_TYPE=Release'],
             [cmake, '--build', str(build), '-j', '2'],
             [cmake, '--install', str(build)]]
    for cmd in steps:
        res = subprocess.run(cmd, env=env, capture_output=True, text=True)
        if res.returncode != 0:
            tail = '\n'.join((res.stdout + res.stderr).strip().splitlines()[-25:])
            sys.stderr.write(f'install_msgs: error: {" ".join(cmd[:3])} failed:\n{tail}\n')
            return 2
    res = subprocess.run([python, '-c', 'from rollover_monitor_msgs.msg import RolloverState; RolloverState()'],
                         env=env, capture_output=True, text=True)
    if res.returncode != 0:
        sys.stderr.write(f'install_msgs: error: rollover_monitor_msgs built but does not import: {res.stderr[-800:]}\n')
        return 2
    print(f'rollover_monitor_msgs installed into {prefix}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
