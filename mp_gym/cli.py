"""The ``mp-gym`` command.

Each sub-command lives in its own module under :mod:`mp_gym.commands` and provides
``NAME``, ``HELP``, ``add_arguments(parser)`` and ``run(args) -> int``. Adding a command means
adding its module name to :data:`COMMAND_MODULES`.

Errors a user can fix (bad values, missing or foreign files, a missing optional dependency,
whose message names the install command) end the command with ``mp-gym <command>: error:
...`` on stderr and exit code 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from mp_gym._version import __version__
from mp_gym.errors import MPGymError

__all__ = ["COMMAND_MODULES", "build_parser", "main"]

COMMAND_MODULES = [
    "mp_gym.commands.check_trajectory",
    "mp_gym.commands.demo",
    "mp_gym.commands.fit",
    "mp_gym.commands.list_envs",
    "mp_gym.commands.optimize",
    "mp_gym.commands.record_demos",
    "mp_gym.commands.evaluate",
    "mp_gym.commands.render",
    "mp_gym.commands.train_rl",
]


def build_parser() -> argparse.ArgumentParser:
    """Return the argument parser with every sub-command registered."""
    parser = argparse.ArgumentParser(
        prog="mp-gym",
        description="Imitation learning and refinement of Cartesian robot movements.",
    )
    parser.add_argument("--version", action="version", version=f"mp_gym {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for module_name in COMMAND_MODULES:
        module = importlib.import_module(module_name)
        sub = subparsers.add_parser(module.NAME, help=module.HELP, description=module.HELP)
        module.add_arguments(sub)
        sub.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``mp-gym``; returns the process exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args._run(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except (ValueError, FileNotFoundError, MPGymError) as exc:
        print(f"mp-gym {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except ImportError as exc:
        if "pip install" not in str(exc):  # a bug, not a missing optional dependency
            raise
        print(f"mp-gym {args.command}: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
