"""Shared test fixtures. Every rclpy test stays on loopback (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST)."""
import os
from pathlib import Path

import pytest

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ.setdefault('ROS_DOMAIN_ID', '57')
os.environ.setdefault('MPLBACKEND', 'Agg')

ROOT = Path(__file__).resolve().parent.parent
THESIS_TRACTOR = ROOT / 'config' / 'thesis_tractor.yaml'


@pytest.fixture
def tractor():
    from rollover_monitor.tractor import load_tractor
    return load_tractor(THESIS_TRACTOR)


@pytest.fixture(scope='module')
def context():
    """An rclpy context on this test process's own DDS domain, shut down after the module."""
    import rclpy

    from rollover_monitor.ros.testing import init_context
    ctx = init_context()
    yield ctx
    rclpy.shutdown(context=ctx)


@pytest.fixture(scope='module')
def module_tractor():
    from rollover_monitor.tractor import load_tractor
    return load_tractor(THESIS_TRACTOR)


HITCH_DEF = 'float64 height\nbool raised\n'


@pytest.fixture(scope='module')
def mixed_bag(tmp_path_factory):
    """The tip (levels up to DANGER: black boxes), plus a passed-through topic of a known type, one
    of a type the typestore does not know (its definition travels with its TopicInfo) and a
    recorded output (kept under /recorded)."""
    from rollover_monitor import topics
    from rollover_monitor.recordings import synthetic
    t0 = synthetic.T0_NS
    msgs = synthetic.tip_messages(12.0)
    for i in range(6):
        msgs.append(('/operator/note', 'std_msgs/msg/String', t0 + i * 1_000_000_000 + 500_000, {'data': f'note {i}'}))
    for i in range(12):
        msgs.append(('/hitch', 'tractor_msgs/msg/Hitch', t0 + i * 700_000_000 + 100_000,
                     {'height': 0.1 * i, 'raised': bool(i % 2)}))
    for i in range(3):
        msgs.append((topics.LEVEL, 'std_msgs/msg/UInt8', t0 + i * 1_000_000_000, {'data': 0}))
    msgs.sort(key=lambda m: m[2])
    return synthetic.write_bag(tmp_path_factory.mktemp('mixed') / 'bag', msgs,
                               extra_types={'tractor_msgs/msg/Hitch': HITCH_DEF})
