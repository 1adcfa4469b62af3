"""Subcommands of the rollover-monitor command line: one module per family, each with register(subparsers)."""
