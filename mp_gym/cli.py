"""The ``mp-gym`` command.

Each sub-command lives in its own module under :mod:`mp_gym.commands` and provides
``NAME``, ``HELP``, ``add_arguments(parser)`` and ``run(args) -> int``. Adding a command means
adding its module name to :data:`COMMAND_MODULES`.

Errors a user can fix (bad values, missing, foreign or damaged files, an output path that is a
file, read-only or on a full disk, a missing optional dependency, whose message names the
install command) end the command with one line ``mp-gym <command>: error: ...`` on stderr and
exit code 2. Ctrl-C and SIGTERM end it with exit code 130 (``optimize`` and ``train-rl``
write a checkpoint first). Every ``--help`` shows the defaults.
"""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import threading
from collections.abc import Sequence
from typing import Any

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


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the epilogs' line breaks and appends ``(default: X)`` to every option whose help
    does not state its default already (not for flags and ``None`` defaults)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        default = action.default
        if ("default" in text or default is None or default is argparse.SUPPRESS
                or isinstance(default, bool) or not action.option_strings):
            return text
        if isinstance(default, (list, tuple)):
            shown = " ".join(str(v) for v in default)
        else:
            shown = str(default)
        return f"{text} (default: {shown.replace('%', '%%')})"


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
        sub.formatter_class = HelpFormatter
        sub.set_defaults(_run=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``mp-gym``; returns the process exit code."""
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(argv)
    args._argv = argv  # for "continue with: mp-gym ... --resume"
    previous = _sigterm_as_interrupt()
    try:
        return int(args._run(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except (ValueError, OSError, MPGymError) as exc:  # OSError: a file, read-only, disk full
        print(f"mp-gym {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except ImportError as exc:
        if "pip install" not in str(exc):  # a bug, not a missing optional dependency
            raise
        print(f"mp-gym {args.command}: error: {exc}", file=sys.stderr)
        return 2
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _one_line(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.filename is not None and exc.strerror:
        return f"cannot write or read {exc.filename!r}: {exc.strerror}"
    return " ".join(str(exc).split()) or type(exc).__name__


def _interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def _sigterm_as_interrupt() -> Any:
    """SIGTERM raises KeyboardInterrupt as Ctrl-C does (commands then write a checkpoint);
    returns the previous handler (None off the main thread)."""
    if threading.current_thread() is not threading.main_thread():
        return None
    return signal.signal(signal.SIGTERM, _interrupt)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
