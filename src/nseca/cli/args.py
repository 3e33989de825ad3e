"""Argument types with plausibility ranges, and the options every writing command shares.

Each type is an ``argparse`` ``type=`` callable: a value outside its range is refused by
argparse before the command runs, with one line naming the flag, the value and the range
(``nseca simulate: error: argument --seed: -1 is not allowed: must be an integer in
[0, 4294967295]``). The ranges are listed in docs/plausibility.md.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

from nseca.errors import SEED_MAX


def _bracket(lo: float, hi: float, unit: str) -> str:
    u = f" {unit}" if unit else ""
    return f"[{lo:g}, {hi:g}]{u}"


def int_in(lo: int, hi: int, what: str = "an integer") -> Callable[[str], int]:
    """An integer in ``[lo, hi]``."""

    def parse(text: str) -> int:
        try:
            value = int(text, 10)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"{text!r} is not allowed: must be {what} in [{lo}, {hi}]") from None
        if not lo <= value <= hi:
            raise argparse.ArgumentTypeError(
                f"{value} is not allowed: must be {what} in [{lo}, {hi}]")
        return value

    parse.__name__ = "integer"
    parse.allowed = f"{what} in [{lo}, {hi}]"  # type: ignore[attr-defined]
    parse.unit = ""  # type: ignore[attr-defined]
    return parse


def float_in(lo: float, hi: float, unit: str = "") -> Callable[[str], float]:
    """A finite number in ``[lo, hi]`` (in ``unit``)."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        if not (math.isfinite(value) and lo <= value <= hi):
            raise argparse.ArgumentTypeError(
                f"{text!r} is not allowed: must be a number in {_bracket(lo, hi, unit)}")
        return value

    parse.__name__ = "number"
    parse.allowed = f"a number in [{lo:g}, {hi:g}]"  # type: ignore[attr-defined]
    parse.unit = unit  # type: ignore[attr-defined]
    return parse


#: ``--seed``: a non-negative integer.
seed = int_in(0, SEED_MAX)


def force_scale(text: str) -> float | str:
    """``--force-scale``: ``auto`` or a number in (0, 1000] (the design's force scale S)."""
    if text.strip().lower() == "auto":
        return "auto"
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and 0.0 < value <= 1e3):
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: must be {force_scale.allowed}")
    return value


force_scale.allowed = "auto or a number in (0, 1000]"  # type: ignore[attr-defined]
force_scale.unit = ""  # type: ignore[attr-defined]


def add_force_scale(p: argparse.ArgumentParser) -> None:
    """The ``--force-scale S|auto`` option of the commands that design a mechanism."""
    p.add_argument("--force-scale", type=force_scale, default=1.0, metavar="S|auto",
                   help="fit the mechanism to S times the muscle's passive curve and emulate "
                        "the muscle S times as strong in every later stage (default 1); auto: "
                        "the largest S the envelope, the spring sensor and the motor match "
                        "to RMSE <= 3 %% of the scaled peak")


def option_ranges() -> list[tuple[str, str, str, str]]:
    """(command, flag, allowed, unit) of every ranged option of every subcommand, from the
    parser itself (docs/plausibility.md is generated from it)."""
    from nseca.cli import build_parser

    rows = []
    top = build_parser()
    sub = next(a for a in top._actions if isinstance(a, argparse._SubParsersAction))
    for name, p in sub.choices.items():
        for a in p._actions:
            allowed = getattr(a.type, "allowed", None)
            if allowed is not None and a.option_strings:
                rows.append((name, a.option_strings[-1], allowed, a.type.unit))
    return rows


def add_seed(p: argparse.ArgumentParser, help_: str = "random seed") -> None:
    """``--seed N`` (default 0)."""
    p.add_argument("--seed", type=seed, default=0, metavar="N",
                   help=f"{help_}, an integer in [0, {SEED_MAX}] (default 0)")


def add_plant(p: argparse.ArgumentParser) -> None:
    """``--profile FILE``, ``--design FILE``, ``--osim MODEL``: the plant an experiment
    runs on (:func:`nseca.sim.experiments.setup.load_setup`)."""
    p.add_argument("--profile", metavar="FILE", help="hardware profile: a TOML file, "
                   "'twin' (the default, docs/twin.md) or 'dissipative'")
    p.add_argument("--design", metavar="FILE", help="design file (mechanism, muscle)")
    p.add_argument("--osim", metavar="MODEL",
                   help="the model the design's muscle comes from (.osim file or a built-in "
                        "model's name; with --design; default: the built-in arm26 muscles)")


def add_force(p: argparse.ArgumentParser) -> None:
    """``--force``: allow replacing an existing output that nseca did not write."""
    p.add_argument("--force", action="store_true",
                   help="replace an existing output path nseca did not write (never the "
                   "current directory, its parents, home or /)")
