"""Calibration targets: what a twin must reproduce (docs/twin.md).

A target file (TOML) lists ``[[target]]`` tables with ``name`` (a metric of
:data:`nseca.calibrate.twin.METRICS`), ``value``, ``scale`` (what one unit of residual
means), ``kind`` (``"equal"``: residual (model − value)/scale; ``"upper"``: only a model
above ``value`` counts) and ``source`` (where the number comes from). ``paper`` is the
shipped file of the paper's reported results (§5.2, Fig. 9–12).
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from nseca.errors import FileFormatError

KINDS = ("equal", "upper")
#: Shipped target sets, by name.
BUILTIN_TARGETS = {"paper": "paper.toml"}


@dataclass(frozen=True)
class Target:
    """One calibration target (module docstring)."""

    name: str
    value: float
    scale: float
    kind: str = "equal"
    source: str = ""

    def residual(self, model: float) -> float:
        """(model − value)/scale; for ``upper`` max(0, ·). A NaN model (the metric
        could not be measured, e.g. a step that never settles) counts as 10 scales."""
        if not math.isfinite(model):
            return 10.0
        r = (model - self.value) / self.scale
        return max(0.0, r) if self.kind == "upper" else r

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "value": self.value, "scale": self.scale,
                "kind": self.kind, "source": self.source}


@dataclass(frozen=True)
class TargetSet:
    """The targets of one file and where they come from."""

    targets: tuple[Target, ...]
    source: str
    path: str

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(t.name for t in self.targets)


def load_targets(spec: str | os.PathLike[str]) -> TargetSet:
    """Read a target file, or a shipped set by name (``"paper"``). Every problem is a
    :class:`~nseca.errors.FileFormatError` naming the file and the key."""
    from nseca.calibrate.twin import METRICS

    name = str(spec)
    if name in BUILTIN_TARGETS:
        ref = resources.files("nseca.data.calibration").joinpath(BUILTIN_TARGETS[name])
        text, where = ref.read_text(encoding="utf-8"), f"{name} (nseca/data/calibration)"
    else:
        p = Path(spec)
        try:
            text, where = p.read_text(encoding="utf-8"), str(p)
        except OSError as exc:
            raise FileFormatError(p, "<file>", str(exc)) from exc
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise FileFormatError(where, "<toml>", str(exc)) from exc
    rows = data.get("target")
    if not isinstance(rows, list) or not rows:
        raise FileFormatError(where, "target", "expected one or more [[target]] tables")
    out = []
    for j, row in enumerate(rows):
        key = f"target[{j}]"
        if not isinstance(row, dict):
            raise FileFormatError(where, key, "expected a table")
        unknown = set(row) - {"name", "value", "scale", "kind", "source"}
        if unknown:
            raise FileFormatError(where, f"{key}.{sorted(unknown)[0]}",
                                  "unknown key; expected name, value, scale, kind, source")
        tname = row.get("name")
        if tname not in METRICS:
            raise FileFormatError(where, f"{key}.name",
                                  f"{tname!r} is not a metric; expected one of "
                                  f"{', '.join(sorted(METRICS))}")
        for fld in ("value", "scale"):
            v = row.get(fld)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise FileFormatError(where, f"{key}.{fld}", f"expected a finite number, got {v!r}")
        if not row["scale"] > 0:
            raise FileFormatError(where, f"{key}.scale", f"{row['scale']!r} must be > 0")
        kind = row.get("kind", "equal")
        if kind not in KINDS:
            raise FileFormatError(where, f"{key}.kind", f"{kind!r}; expected one of {KINDS}")
        out.append(Target(tname, float(row["value"]), float(row["scale"]), kind,
                          str(row.get("source", ""))))
    return TargetSet(tuple(out), str(data.get("source", where)), where)
