"""The ``gripwalk`` command.

Each sub-command is a module of :mod:`gripwalk.commands` with ``NAME``, ``HELP``,
``add_arguments(parser)`` and ``run(args) -> int``; they are found automatically.

Exit codes: 0 success; 2 a usage or configuration error (one line, no
traceback), found before any work; 1 a simulation failure, or an output that
could not be written at the end (the message says where a copy went).
"""

from __future__ import annotations

import argparse
import difflib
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


class _Parser(argparse.ArgumentParser):
    """argparse's parser whose usage errors are one line, ``gripwalk: error: ...``, with
    the nearest option for an unknown one (not the usage's lines above it)."""

    #: the command whose options were built (its --help is the one to read)
    command_prog: str | None = None

    def error(self, message: str):
        hint = []
        if message.startswith("unrecognized arguments:"):
            known = [name for action in _all_actions(self) for name in action.option_strings]
            for word in message.split(":", 1)[1].split():
                near = difflib.get_close_matches(word.split("=")[0], known, n=1)
                if word.startswith("-") and near:
                    hint.append(f"{word}: did you mean {near[0]}?")
        said = f" ({'; '.join(hint)})" if hint else ""
        where = self.command_prog or self.prog
        self.exit(2, f"gripwalk: error: {message}{said}; '{where} --help' lists them\n")


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The argument parser of the ``gripwalk`` command: every command's options, or
    those of the command ``only`` (the others then list their names and help only:
    what ``gripwalk --help`` shows, with no scenario to load)."""
    parser = _Parser(
        prog="gripwalk",
        description="Simulate ground-gripping legged robots walking on small bodies.",
    )
    parser.add_argument("--version", action="version", version=f"gripwalk {__version__}")
    parser.add_argument(
        "--plugin",
        action="append",
        metavar="FILE.py|MODULE",
        help="run a Python file or module that registers parts of one's own "
        "(gripwalk.register: integrators, swings, grippers, robots, controllers) before "
        "the command; repeatable, anywhere on the line; its names are then valid in "
        "flags and scenario files ('gripwalk info --parts' lists them)",
    )
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for module in sorted(_command_modules(), key=lambda m: getattr(m, "ORDER", 50)):
        command = sub.add_parser(module.NAME, help=module.HELP, description=module.HELP)
        if only is None or only == module.NAME:
            module.add_arguments(command)
        command.set_defaults(func=module.run)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    argv, plugins = _plugins(argv)
    if plugins or os.environ.get("GRIPWALK_PLUGINS", "").strip():
        from gripwalk.registry import load_environment, use_plugins

        try:  # (before the parser: a plugin's names are in its help)
            load_environment()
            use_plugins(plugins)
        except GripwalkError as exc:
            print(f"gripwalk: error: {exc}", file=sys.stderr)
            return 2
    # the command's own options only (the first word that is not an option)
    command = next((word for word in argv if not word.startswith("-")), "")
    parser = build_parser(only=command)
    if command in {m.NAME for m in _command_modules()}:
        parser.command_prog = f"gripwalk {command}"
    args = parser.parse_args(negative_values(parser, argv))
    with warnings.catch_warnings():
        warnings.showwarning = _one_line_warning
        return _run(args)


def _plugins(argv: list[str]) -> tuple[list[str], list[str]]:
    """``argv`` without its ``--plugin X`` / ``--plugin=X`` (anywhere before ``--``),
    and the plugins they name."""
    rest: list[str] = []
    plugins: list[str] = []
    words = iter(argv)
    for word in words:
        if word == "--":
            rest.append(word)
            rest.extend(words)
            break
        if word == "--plugin":
            value = next(words, None)
            if value is None:
                rest.append(word)  # (argparse says it needs a value)
                break
            plugins.append(value)
        elif word.startswith("--plugin="):
            plugins.append(word.split("=", 1)[1])
        else:
            rest.append(word)
    return rest, plugins


def negative_values(parser: argparse.ArgumentParser, argv: list[str]) -> list[str]:
    """``--dt -1e-4`` as ``--dt=-1e-4``: a negative number after an option that takes a
    value is that value (argparse reads ``-1e-4`` as an unknown option), so that the
    option's own check refuses it with its one line."""
    options: dict[str, argparse.Action] = {}
    for action in _all_actions(parser):
        for name in action.option_strings:
            options[name] = action
    out: list[str] = []
    for at, token in enumerate(argv):
        if token == "--":  # the rest is positional
            return out + argv[at:]
        previous = out[-1] if out else ""
        action = options.get(previous)
        if (
            action is not None
            and action.nargs is None
            and action.type is not None
            and token.startswith("-")
            and _is_number(token)
        ):
            out[-1] = f"{previous}={token}"
            continue
        out.append(token)
    return out


def _all_actions(parser: argparse.ArgumentParser):
    """Every action of a parser and of its sub-commands' parsers."""
    for action in parser._actions:
        yield action
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                yield from _all_actions(sub)


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """Every warning as one line on stderr, without the source line: gripwalk's own as
    ``gripwalk: warning: ...``, another library's with its category."""
    if issubclass(category, GripwalkWarning):
        print(f"gripwalk: warning: {message}", file=sys.stderr, flush=True)
    else:
        text = " ".join(str(message).split())
        print(f"gripwalk: warning: {category.__name__}: {text}", file=sys.stderr, flush=True)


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
