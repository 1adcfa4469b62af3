"""The `rollover-monitor` command line: subcommands, one-line errors, exit code 2 on bad input."""
from __future__ import annotations

import argparse
import sys

from rollover_monitor.errors import RolloverMonitorError


class _Parser(argparse.ArgumentParser):
    """argparse with a one-line error message (no usage dump) and exit code 2."""

    def error(self, message):
        sys.stderr.write(f'{self.prog}: error: {message} (see --help)\n')
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    from rollover_monitor.commands import physics, recordings
    from rollover_monitor.commands import axis3d, rops
    parser = _Parser(prog='rollover-monitor',
                     description='Lateral-rollover physics, OECD Code 6 checks and recording replay for tractors.')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', parser_class=_Parser)
    sub.required = True
    physics.register(sub)
    recordings.register(sub)
    rops.register(sub)
    axis3d.register(sub)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except RolloverMonitorError as exc:
        sys.stderr.write(f'rollover-monitor {args.command}: error: {exc}\n')
        return 2
    except OSError as exc:   # e.g. --out names an existing file or an unwritable place
        where = f': {exc.filename}' if exc.filename else ''
        sys.stderr.write(f'rollover-monitor {args.command}: error: {exc.strerror or exc}{where}\n')
        return 2
    except KeyboardInterrupt:
        sys.stderr.write('rollover-monitor: interrupted\n')
        return 130


if __name__ == '__main__':
    sys.exit(main())
