"""rollover_monitor: lateral-rollover physics, fusion, warnings and replay for tractors.

Layers (no import runs back up a floor):
  floor 0  tractor.py, paths.py                    the validated tractor description
  floor 1  physics/, standards/                    planar phases A-F, impact laws, OECD Code 6
  floor 2  estimation/, risk/, can/                Kalman filter, margins and levels, J1939 decoding
  floor 3  monitor.py, recordings/                 one update() shared by node and replay
  floor 4  cli.py, ros/, canbus/                   shells: command line, rclpy node, python-can bus
"""

__version__ = '0.1.0'
