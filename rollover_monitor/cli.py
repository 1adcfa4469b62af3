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
    from rollover_monitor.commands import axis3d, diagnose, evaluate, physics, recordings, rops
    parser = _Parser(prog='rollover-monitor',
                     description='Lateral-rollover physics, OECD Code 6 checks and recording replay for tractors.')
    sub = parser.add_subparsers(dest='command', metavar='COMMAND', parser_class=_Parser)
    sub.required = True
    physics.register(sub)
    recordings.register(sub)
    rops.register(sub)
    axis3d.register(sub)
    evaluate.register(sub)
    diagnose.register(sub)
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
    except Exception as exc:  # noqa: BLE001 - last resort: one line, never a traceback on a user's screen
        where = exc.__traceback__
        while where is not None and where.tb_next is not None:
            where = where.tb_next
        at = f' at {where.tb_frame.f_code.co_filename.rsplit("/", 1)[-1]}:{where.tb_lineno}' if where else ''
        sys.stderr.write(f'rollover-monitor {args.command}: internal error: {type(exc).__name__}: {exc}{at} '
                         '(a bug: please report it with the command line)\n')
        return 1


if __name__ == '__main__':
    sys.exit(main())
