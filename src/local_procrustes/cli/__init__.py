"""The ``lpa`` command line: thin, it parses arguments and calls the library.

One command a module. Every module listed in :data:`COMMANDS` exposes two functions:

``add_parser(sub) -> argparse.ArgumentParser``
    Adds its sub-command to `sub` (what :meth:`argparse.ArgumentParser.add_subparsers`
    returns) and returns that parser. It imports nothing heavy (no NumPy, SciPy, ...):
    ``lpa --help`` builds every parser.
``run(args: argparse.Namespace) -> int``
    Does the command, with its heavy imports inside, and returns the exit code: 0, or 2
    after one clear line on stderr for bad input (:func:`._common.fail`).

To add a command ``lpa NAME``: write ``cli/NAME.py`` with these two functions, import it
below (``from . import ..., NAME``) and add one line ``NAME,`` to :data:`COMMANDS` (whose
order is the order of ``lpa --help``). Shared pieces (argument types such as
``positive_int``, ``finite_number``, ``columns_arg``, ``fail``/``warn``, ``progress``,
``load_mapping``) are in :mod:`._common`; a command module imports from there and from the
library, never from this ``__init__`` (the layers of ``tests/test_layers.py``).
"""

from __future__ import annotations

import argparse

from . import (
    babble,
    demo,
    export_urdf,
    fit,
    inspect,
    learn,
    pair,
    predict,
    reproduce,
    suggest,
    table,
    transfer,
)

COMMANDS = (
    demo,
    reproduce,
    fit,
    learn,
    predict,
    transfer,
    suggest,
    inspect,
    table,
    pair,
    export_urdf,
    babble,
)
"""The command modules, in the order of ``lpa --help``."""


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``lpa``: one sub-command a module of :data:`COMMANDS`."""
    parser = argparse.ArgumentParser(
        prog="lpa",
        description="Transfer robot kinematic models between robots with Local Procrustes "
        "Analysis.",
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.add_parser(sub).set_defaults(run=command.run)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run ``lpa`` on `argv` (default: ``sys.argv[1:]``); return the exit code."""
    args = build_parser().parse_args(argv)
    return int(args.run(args) or 0)
