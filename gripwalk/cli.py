"""The ``gripwalk`` command.

Each sub-command is a module of :mod:`gripwalk.commands` with ``NAME``, ``HELP``,
``add_arguments(parser)`` and ``run(args) -> int``; they are found automatically.

Exit codes: 0 success; 2 a usage or configuration error (one line, no
traceback), found before any work; 1 a simulation failure, or an output that
could not be written at the end (the message says where a copy went).
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys
import warnings
from collections.abc import Sequence

from gripwalk import __version__, commands
from gripwalk.errors import GripwalkError, GripwalkWarning, OutputError, SimulationDivergedError


def _command_modules():
    """The modules of :mod:`gripwalk.commands` that are commands (they define ``NAME``;
    ``options`` holds what several share)."""
    names = sorted(
        m.name for m in pkgutil.iter_modules(commands.__path__) if not m.name.startswith("_")
    )
    modules = [importlib.import_module(f"gripwalk.commands.{name}") for name in names]
    return [module for module in modules if hasattr(module, "NAME")]


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``gripwalk`` command."""
    parser = argparse.ArgumentParser(
        prog="gripwalk",
        description="Simulate ground-gripping legged robots walking on small bodies.",
    )
    parser.add_argument("--version", action="version", version=f"gripwalk {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in sorted(_command_modules(), key=lambda m: getattr(m, "ORDER", 50)):
        command = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP)
        module.add_arguments(command)
        command.set_defaults(func=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    with warnings.catch_warnings():
        warnings.showwarning = _one_line_warning
        return _run(args)


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """gripwalk's own warnings as one line on stderr, without the source line."""
    if issubclass(category, GripwalkWarning):
        print(f"gripwalk: warning: {message}", file=sys.stderr, flush=True)
    else:
        sys.stderr.write(warnings.formatwarning(message, category, filename, lineno, line))


def _run(args: argparse.Namespace) -> int:
    try:
        return int(args.func(args))
    except SimulationDivergedError as exc:
        print(f"gripwalk: simulation failed: {exc}", file=sys.stderr)
        return 1
    except OutputError as exc:
        print(f"gripwalk: error: {exc}", file=sys.stderr)
        return 1
    except GripwalkError as exc:
        print(f"gripwalk: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # `gripwalk ... | head`: the reader has gone, say nothing
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # and no error when Python flushes at exit
        return 1
    except KeyboardInterrupt as exc:  # a command may say what was kept
        print(f"gripwalk: interrupted{f': {exc}' if str(exc) else ''}", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
