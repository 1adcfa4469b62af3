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
