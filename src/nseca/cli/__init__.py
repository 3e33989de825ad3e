"""The ``nseca`` command.

Each subcommand lives in its own module under :mod:`nseca.cli` and exposes
``register(subparsers)``; the module adds its parser and sets ``func`` to a callable
``func(args) -> int``. Add a module name to :data:`SUBCOMMANDS` to wire it in.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from nseca import __version__
from nseca.errors import NsecaError

#: Subcommand modules, in the order ``nseca --help`` lists them.
SUBCOMMANDS: tuple[str, ...] = ("muscle", "activation", "design", "reproduce", "simulate",
                                "experiment", "identify")


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every registered subcommand."""
    parser = argparse.ArgumentParser(
        prog="nseca",
        description="Design, simulate and control nonlinear series elastic cable actuators "
        "that emulate Hill-type muscles.",
    )
    parser.add_argument("--version", action="version", version=f"nseca {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for name in SUBCOMMANDS:
        importlib.import_module(f"nseca.cli.{name}_cmd").register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: parse, run, and turn nseca's and the OS's errors into a message and exit
    code 2 (no traceback for a user's mistake)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except NsecaError as exc:
        print(f"nseca {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file that cannot be read or written (missing, disk full, …)
        where = f" {exc.filename!r}" if getattr(exc, "filename", None) else ""
        print(f"nseca {args.command}: error: cannot access{where}: {exc.strerror or exc}",
              file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
