"""MkDocs hook: the command-line reference, generated from gripwalk's argparse parsers.

A page that holds the line ``<!-- gripwalk-cli -->`` gets, in its place, the
``--help`` of ``gripwalk`` and of every sub-command, as :func:`gripwalk.cli.build_parser`
builds them: a new command or flag is in the reference without an edit of the docs.
"""

from __future__ import annotations

import argparse
import os

MARKER = "<!-- gripwalk-cli -->"


def cli_reference() -> str:
    """The Markdown of every command's help, ``gripwalk`` first."""
    from gripwalk.cli import build_parser

    os.environ.setdefault("COLUMNS", "100")  # argparse wraps its help at the terminal width
    parser = build_parser()
    parts = ["## gripwalk", "", "```text", parser.format_help().rstrip(), "```", ""]
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                parts += [f"## gripwalk {name}", "", f"{sub.description}", ""]
                parts += ["```text", sub.format_help().rstrip(), "```", ""]
    return "\n".join(parts)


def on_page_markdown(markdown: str, page, config, files) -> str:
    """Put the generated reference where a page asks for it."""
    if MARKER in markdown:
        return markdown.replace(MARKER, cli_reference())
    return markdown
