"""Recordings: bags and CAN logs in and out, replay, report, player core, black box, demo data.

Recording format: a rosbag2 bag (version 9; mcap written by default, mcap and sqlite3 read) with
``/imu/data`` (sensor_msgs/Imu) and the decoded CAN topics ``/can/slope``, ``/can/wheel_speed``,
``/can/ground_speed`` (what the node publishes), optionally with the raw CAN frames beside it as a
candump ``.log`` or Vector ``.asc`` file (python-can, through ``rollover_monitor.canbus``).

Modules: ``bag`` (rosbags adapter: BagReader / BagWriter, --remap), ``mcap_salvage`` (reads a
damaged MCAP file up to the damage), ``bagmsg`` (plain dicts <-> CDR), ``schedule`` (when outputs
are published: shared with the node), ``replay`` + ``summary`` (the offline pipeline),
``blackbox`` (ring buffer + event bags), ``playback`` (timeline of the real-time player),
``demo`` (the demo recording generator), ``synthetic`` (small recordings for tests and benches),
``errors`` (RecordingError and its kinds). bag libraries stay in this package; python-can is
reached only through the ``canbus`` shell by the command line.
"""
