"""Sub-commands of the ``gripwalk`` command line, one module each.

A module here defines ``NAME`` (the sub-command), ``HELP`` (one line),
optionally ``ORDER`` (position in ``--help``), ``add_arguments(parser)`` and
``run(args) -> int`` (the exit code). :mod:`gripwalk.cli` finds them itself.
"""
