"""The ``pc-drake`` command line: one module per family of sub-commands (``scenes``, ``training``,
``planning``, ``benchmarks``), each defining its commands' arguments beside their handlers.

Every bad input ends in one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import re
import sys

# the command families register their commands on import, in the order of --help
from pc_drake.cli import scenes, training, planning, benchmarks  # noqa: F401
from pc_drake.cli.common import COMMANDS, Command, _quiet_drake, command, merge_settings, parse_setting, parse_vector
from pc_drake.cli.training import DEFAULT_TRAIN_MINUTES, TRAIN_METHODS
from pc_drake.errors import PcDrakeError

__all__ = ["main", "build_parser", "parse_vector", "parse_setting", "merge_settings", "COMMANDS", "Command", "command",
           "DEFAULT_TRAIN_MINUTES", "TRAIN_METHODS"]


HELP_ORDER = ("scenes", "check", "view", "train", "plan", "roadmap", "train-sadf", "demo", "bench", "bench-suite", "train-suite",
              "train-many", "cell")
"""The order of ``pc-drake --help`` (a command not named here comes after these)."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="pc-drake", description="PC-Planner neural motion planning on Drake")
    sub = parser.add_subparsers(dest="command", required=True)
    rank = {name: i for i, name in enumerate(HELP_ORDER)}
    for cmd in sorted(COMMANDS.values(), key=lambda c: rank.get(c.name, len(rank))):
        cmd.arguments(sub.add_parser(cmd.name, help=cmd.help))
    return parser


def main(argv: list[str] | None = None) -> int:
    _quiet_drake()
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    # "-0.1,0.2" would read as an option: a leading space keeps it a value (parse_vector strips it)
    argv = [" " + a if re.match(r"^-(\.?\d|inf|infinity|nan)", a, re.I) else a for a in argv]
    args = parser.parse_args(argv)
    try:
        return COMMANDS[args.command].run(args)
    except PcDrakeError as exc:
        print(f"pc-drake {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # unwritable output, missing folder, ...
        print(f"pc-drake {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # pragma: no cover
        print("interrupted", file=sys.stderr)
        return 130

