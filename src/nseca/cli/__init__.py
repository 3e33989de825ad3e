"""The ``nseca`` command.

Each subcommand lives in its own module under :mod:`nseca.cli` and exposes
``register(subparsers)``; the module adds its parser and sets ``func`` to a callable
``func(args) -> int``. Add a module name to :data:`SUBCOMMANDS` to wire it in.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import warnings
from collections.abc import Mapping, Sequence

from nseca import __version__
from nseca.errors import NsecaError, ParameterError
from nseca.io.notes import show_warnings_as_notes

#: Subcommand modules, in the order ``nseca --help`` lists them.
SUBCOMMANDS: tuple[str, ...] = ("muscle", "activation", "design", "reproduce", "simulate",
                                "experiment", "ensemble", "identify", "calibrate", "datasheet",
                                "emulate", "run")


class Parser(argparse.ArgumentParser):
    """argparse with nseca's error style: one line on stderr, exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        sys.stderr.write(f"{self.prog}: error: {' '.join(message.split())}\n")
        sys.exit(2)


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every registered subcommand."""
    parser = Parser(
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


def flag_error(exc: ParameterError, flags: Mapping[str, str]) -> ParameterError:
    """``exc`` with its field renamed to the command-line flag the user wrote.

    ``flags`` maps ``"owner.field"`` or ``"field"`` (as the library names them) to the flag
    (``"get_muscle.name"`` → ``"--muscle"``), or ``"owner.*"`` to a flag whose value is a
    list of ``KEY=VALUE`` (``"DesignBounds.*"`` → ``"--envelope"`` gives ``--envelope
    k_max``); an error whose field is not in it is kept.
    """
    key = f"{exc.owner}.{exc.field}" if exc.owner else exc.field
    flag = flags.get(key) or flags.get(str(exc.field))
    if flag is None and exc.owner and f"{exc.owner}.*" in flags:
        flag = f"{flags[f'{exc.owner}.*']} {exc.field}"
    if flag is None:
        return exc
    return ParameterError(flag, exc.value, exc.allowed)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point: parse, run, and turn nseca's and the OS's errors into one line on stderr
    and exit code 2 (no traceback for a user's mistake); Ctrl-C prints ``interrupted`` and
    exits 130."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, or a usage error (already printed)
        return exc.code if isinstance(exc.code, int) else 2
    old_show = warnings.showwarning
    try:
        with warnings.catch_warnings():
            show_warnings_as_notes(args.command)
            return int(args.func(args) or 0)
    except KeyboardInterrupt:
        print(f"nseca {args.command}: interrupted", file=sys.stderr)
        return 130
    except ParameterError as exc:
        exc = flag_error(exc, getattr(args, "flags", {}))
        print(f"nseca {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except NsecaError as exc:
        print(f"nseca {args.command}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    except OSError as exc:  # a file that cannot be read or written (missing, disk full, …)
        where = f" {exc.filename!r}" if getattr(exc, "filename", None) else ""
        print(f"nseca {args.command}: error: cannot access{where}: {exc.strerror or exc}",
              file=sys.stderr)
        return 2
    except MemoryError:
        print(f"nseca {args.command}: error: out of memory", file=sys.stderr)
        return 2
    finally:
        warnings.showwarning = old_show


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split())


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
