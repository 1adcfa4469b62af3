"""Names: two monitors in two namespaces on one domain run side by side; topics are relative to
the namespace, /diagnostics is absolute, status names come from each node's own name."""
import math
import time

from rollover_monitor import topics
from rollover_monitor.risk.levels import Level
from rollover_monitor.ros.testing import Harness, diag_status

# wall clock (one /clock would serve both): timeouts wide enough for a loaded machine
PARAMS = {'can.enabled': False, 'inputs.require_speed': False, 'inputs.imu_timeout_s': 1.0,
          'inputs.recovery_hold_s': 0.1, 'diagnostics.period_s': 0.2}


def test_two_monitors_in_two_namespaces(context):
    left = Harness(context, {**PARAMS, 'hardware_id': 'left tractor'}, namespace='left')
    right = Harness(context, {**PARAMS, 'hardware_id': 'right tractor'}, namespace='right',
                    executor=left.executor)
    try:
        assert left.node.get_fully_qualified_name() == '/left/rollover_monitor'
        pubs = dict(left.node.get_publisher_names_and_types_by_node('rollover_monitor', '/left'))
        assert '/left/rollover/level' in pubs and '/diagnostics' in pubs and '/rollover/level' not in pubs
        end = time.monotonic() + 2.0
        while time.monotonic() < end:
            left.publish_imu(0.0)                        # level ground
            right.publish_imu(math.radians(40.0))        # 8.9 deg of margin left: WARNING
            left.spin_for(0.005)
        left.spin_for(0.3)
        assert left.levels()[-1] == Level.OK, left.level_sequence()
        assert right.levels()[-1] == Level.WARNING, right.level_sequence()
        names = {st.name: st.hardware_id for rx in left.received[topics.DIAGNOSTICS] for st in rx.msg.status}
        assert names.get('left/rollover_monitor: imu') == 'left tractor'
        assert names.get('right/rollover_monitor: imu') == 'right tractor'
        risk = next(diag_status(rx.msg, 'right/rollover_monitor: rollover risk')
                    for rx in reversed(left.received[topics.DIAGNOSTICS])
                    if diag_status(rx.msg, 'right/rollover_monitor: rollover risk') is not None)
        assert risk.message.startswith('WARNING')
    finally:
        right.close()
        left.close()
