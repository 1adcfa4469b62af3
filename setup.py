"""Package definition: installs with pip (editable) and builds with colcon (ament_python)."""
import os
from glob import glob

from setuptools import find_packages, setup

PACKAGE = 'rollover_monitor'


def tree(folder):
    """data_files entries for every file below `folder`, keeping the sub-folders."""
    out = []
    for root, _dirs, files in os.walk(folder):
        paths = [os.path.join(root, f) for f in sorted(files)]
        if paths:
            out.append((os.path.join('share', PACKAGE, root), paths))
    return out


setup(
    name=PACKAGE,
    version='0.1.0',
    packages=find_packages(exclude=['test', 'test.*']),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + PACKAGE]),
        ('share/' + PACKAGE, ['package.xml']),
        ('share/' + PACKAGE + '/config', glob('config/*')),
    ] + tree('bags'),
    install_requires=['setuptools'],
    zip_safe=True,
    maintainer='rollover_monitor maintainers',
    maintainer_email='maintainers@rollover-monitor.invalid',
    description='Lateral-rollover safety monitor for tractors: physics, fusion, warnings, replay.',
    license='Apache-2.0',
    tests_require=['pytest'],
    entry_points={
        'console_scripts': [
            'rollover-monitor = rollover_monitor.cli:main',
            'rollover_monitor_node = rollover_monitor.ros.node:main',
            'rollover_monitor_player = rollover_monitor.ros.player:main',
        ],
    },
)
