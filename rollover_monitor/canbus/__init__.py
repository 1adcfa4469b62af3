"""Thin shell around python-can: live buses and CAN log files in, plain frame tuples out.

:class:`~rollover_monitor.canbus.reader.CanFrameSource` reads a bus or a log (iterator or
background-thread callback); :mod:`rollover_monitor.canbus.logs` writes and reads candump
``.log`` / ``.asc`` files. This is the only package that imports python-can.
"""
from rollover_monitor.can.errors import CanSourceError
from rollover_monitor.canbus.logs import CanLogWriter, read_log, write_log
from rollover_monitor.canbus.reader import CanFrame, CanFrameSource

__all__ = ['CanFrame', 'CanFrameSource', 'CanLogWriter', 'CanSourceError', 'read_log',
           'write_log']
