"""Helpers shared by the subcommands: JSON output and progress bars."""

from __future__ import annotations

import sys
from collections.abc import Iterable, Iterator
from typing import Any, TypeVar

from nseca.io.jsonout import dumps, to_jsonable

__all__ = ["fmt_number", "print_json", "progress", "to_jsonable"]

T = TypeVar("T")


def fmt_number(v: object) -> str:
    """A table cell: ``—`` for no value, a float to 4 significant digits, else ``str``."""
    if v is None:
        return "—"
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def print_json(obj: Any) -> None:
    """Print ``obj`` as indented strict JSON on stdout."""
    sys.stdout.write(dumps(obj) + "\n")


def progress(items: Iterable[T], *, total: int | None = None, desc: str = "",
             quiet: bool = False) -> Iterator[T]:
    """Wrap ``items`` in a progress bar on a terminal; silent when ``quiet`` or not a tty."""
    if quiet or not sys.stderr.isatty():
        yield from items
        return
    from tqdm import tqdm

    yield from tqdm(items, total=total, desc=desc, file=sys.stderr, leave=False)
