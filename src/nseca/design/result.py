"""The result of a design, and the TOML design file later layers load.

File layout (SI units; written atomically with tomli_w, read with tomllib)::

    [mechanism]            # exactly these four numbers
    k = 4250.0             # spring rate [N/m]
    a = 0.01               # [m]
    b = 0.03               # [m]
    c = 0.01               # [m]

    [design]               # metadata; required keys marked *
    format = "nseca-design-1"        # *
    muscle = "BIClong"               # *
    method = "optimize"              # *  optimize | l9 group N | ...
    target = "fiber"                 # *  fiber | musculotendon
    range = [0.0, 0.0329]            # *  fit range [m]
    range_source = "..."
    rmse = 0.05                      # *  [N]
    max_error = 0.1                  # *  [N]
    r_squared = 0.9999
    stroke = 0.0487                  # *  [m]
    peak_force = 66.0                # *  [N]
    covers_range = true
    active_constraints = ["k_max"]
    seed = 0
    notes = []
    nseca_version = "0.1.0"

    [design.bounds]                  # optional: the DesignBounds used (inf allowed)
    k_min = 100.0
    ...

Floats are written with their shortest round-trip repr, so a loaded mechanism is
bit-identical to the saved one and reproduces the same curve exactly. A file with only a
``[mechanism]`` table is a valid mechanism file (:func:`load_mechanism`). Unknown, missing or
non-numeric fields, malformed TOML and impossible geometry raise
:class:`~nseca.errors.FileFormatError` naming the file and the field.
"""

from __future__ import annotations

import math
import os
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import tomli_w

from nseca import __version__
from nseca.design.bounds import DesignBounds
from nseca.design.metrics import FitMetrics
from nseca.design.ranges import FitRange
from nseca.design.target import TARGETS
from nseca.errors import FileFormatError, NsecaError
from nseca.io.atomic import atomic_write
from nseca.mechanism import TriangularSpringMechanism

FORMAT = "nseca-design-1"
_MECH_KEYS = ("k", "a", "b", "c")
_REQUIRED = {"format": str, "muscle": str, "method": str, "target": str, "range": list,
             "rmse": float, "max_error": float, "stroke": float, "peak_force": float}
_OPTIONAL = {"range_source": str, "r_squared": float, "covers_range": bool,
             "active_constraints": list, "seed": int, "notes": list, "nseca_version": str,
             "bounds": dict}


@dataclass(frozen=True)
class DesignResult:
    """A designed mechanism and how well it matches the muscle (forces N, lengths m)."""

    mechanism: TriangularSpringMechanism
    muscle: str
    method: str
    target: str
    fit_range: FitRange
    rmse: float
    max_error: float
    r_squared: float
    stroke: float
    peak_force: float
    covers_range: bool = True
    active_constraints: tuple[str, ...] = ()
    bounds: DesignBounds | None = None
    seed: int | None = None
    notes: tuple[str, ...] = field(default_factory=tuple)

    @classmethod
    def from_fit(cls, mechanism: TriangularSpringMechanism, metrics: FitMetrics, *,
                 muscle: str, method: str, target: str, fit_range: FitRange,
                 active_constraints: tuple[str, ...] = (), bounds: DesignBounds | None = None,
                 seed: int | None = None, notes: tuple[str, ...] = ()) -> DesignResult:
        return cls(mechanism=mechanism, muscle=muscle, method=method, target=target,
                   fit_range=fit_range, rmse=metrics.rmse, max_error=metrics.max_error,
                   r_squared=metrics.r_squared, stroke=metrics.stroke,
                   peak_force=metrics.peak_force, covers_range=metrics.covers_range,
                   active_constraints=tuple(active_constraints), bounds=bounds, seed=seed,
                   notes=tuple(notes))

    @property
    def k(self) -> float:
        return self.mechanism.k

    @property
    def a(self) -> float:
        return self.mechanism.a

    @property
    def b(self) -> float:
        return self.mechanism.b

    @property
    def c(self) -> float:
        return self.mechanism.c

    def to_dict(self) -> dict:
        d = {"muscle": self.muscle, "method": self.method, "target": self.target}
        d.update(self.mechanism.to_dict())
        d.update({
            "rmse": self.rmse, "max_error": self.max_error, "r_squared": self.r_squared,
            "range": list(self.fit_range.as_tuple()), "range_source": self.fit_range.source,
            "stroke": self.stroke, "peak_force": self.peak_force,
            "covers_range": self.covers_range,
            "active_constraints": list(self.active_constraints),
            "bounds": self.bounds.to_dict() if self.bounds is not None else None,
            "seed": self.seed, "notes": list(self.notes),
        })
        return d

    def to_toml_dict(self) -> dict:
        design = {"format": FORMAT, "muscle": self.muscle, "method": self.method,
                  "target": self.target, "range": list(self.fit_range.as_tuple()),
                  "range_source": self.fit_range.source, "rmse": float(self.rmse),
                  "max_error": float(self.max_error), "r_squared": float(self.r_squared),
                  "stroke": float(self.stroke), "peak_force": float(self.peak_force),
                  "covers_range": bool(self.covers_range),
                  "active_constraints": list(self.active_constraints),
                  "notes": list(self.notes), "nseca_version": __version__}
        if self.seed is not None:
            design["seed"] = int(self.seed)
        if self.bounds is not None:
            design["bounds"] = self.bounds.to_dict()
        return {"mechanism": self.mechanism.to_dict(), "design": design}

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the design file (atomically: whole or not at all); returns the path."""
        text = tomli_w.dumps(self.to_toml_dict())
        with atomic_write(path, "w") as fh:
            fh.write(text)
        return Path(path)


# -- loading ------------------------------------------------------------------------------

def _read_toml(path: str | os.PathLike[str]) -> dict:
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise FileFormatError(p, "file", f"cannot read: {exc.strerror or exc}") from None
    try:
        return tomllib.loads(raw.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise FileFormatError(p, "toml", f"not valid TOML: {exc}") from None


def _number(path, name: str, value, integer: bool = False) -> float:
    ok = isinstance(value, int) if integer else isinstance(value, (int, float))
    if isinstance(value, bool) or not ok:
        kind = "an integer" if integer else "a number"
        raise FileFormatError(path, name, f"must be {kind}, got {value!r}")
    return int(value) if integer else float(value)


def _mechanism(path, data: dict) -> TriangularSpringMechanism:
    table = data.get("mechanism")
    if not isinstance(table, dict):
        raise FileFormatError(path, "[mechanism]", "missing table with k, a, b, c (SI)")
    unknown = sorted(set(table) - set(_MECH_KEYS))
    if unknown:
        raise FileFormatError(path, f"mechanism.{unknown[0]}",
                              f"unknown field (allowed: {', '.join(_MECH_KEYS)})")
    values = {}
    for key in _MECH_KEYS:
        if key not in table:
            raise FileFormatError(path, f"mechanism.{key}", "missing")
        values[key] = _number(path, f"mechanism.{key}", table[key])
    try:
        return TriangularSpringMechanism(**values)
    except NsecaError as exc:
        field_name = getattr(exc, "field", None) or "?"
        raise FileFormatError(path, f"mechanism.{field_name}", str(exc)) from None


def _check_tables(path, data: dict) -> None:
    unknown = sorted(set(data) - {"mechanism", "design"})
    if unknown:
        raise FileFormatError(path, f"[{unknown[0]}]",
                              "unknown table (allowed: [mechanism], [design])")


def load_mechanism(path: str | os.PathLike[str]) -> TriangularSpringMechanism:
    """The mechanism of a design file (``[design]`` optional, validated if present)."""
    data = _read_toml(path)
    _check_tables(path, data)
    if "design" in data:
        return load_design(path).mechanism
    return _mechanism(path, data)


def load_design(path: str | os.PathLike[str]) -> DesignResult:
    """Read a design file written by :meth:`DesignResult.save` (see the module docstring)."""
    data = _read_toml(path)
    _check_tables(path, data)
    mech = _mechanism(path, data)
    d = data.get("design")
    if not isinstance(d, dict):
        raise FileFormatError(path, "[design]", "missing table")
    unknown = sorted(set(d) - set(_REQUIRED) - set(_OPTIONAL))
    if unknown:
        raise FileFormatError(path, f"design.{unknown[0]}", "unknown field")
    for key, kind in {**_REQUIRED, **_OPTIONAL}.items():
        if key not in d:
            if key in _REQUIRED:
                raise FileFormatError(path, f"design.{key}", "missing")
            continue
        value = d[key]
        if kind is float:
            d[key] = _number(path, f"design.{key}", value)
        elif kind is int:
            d[key] = _number(path, f"design.{key}", value, integer=True)
        elif not isinstance(value, kind) or (kind is not bool and isinstance(value, bool)):
            raise FileFormatError(path, f"design.{key}",
                                  f"must be a {kind.__name__}, got {value!r}")
    for key, allow_inf in (("rmse", True), ("max_error", True), ("stroke", False),
                           ("peak_force", False)):
        value = d[key]
        if math.isnan(value) or value < 0 or (math.isinf(value) and not allow_inf):
            allowed = ">= 0 (inf: the stroke does not cover the range)" if allow_inf \
                else "finite and >= 0"
            raise FileFormatError(path, f"design.{key}", f"{value!r} is not allowed: must be "
                                                         f"{allowed}")
    if d["format"] != FORMAT:
        raise FileFormatError(path, "design.format", f"unsupported {d['format']!r} "
                                                     f"(expected {FORMAT!r})")
    if d["target"] not in TARGETS:
        raise FileFormatError(path, "design.target",
                              f"{d['target']!r} is not one of {', '.join(TARGETS)}")
    rng = d["range"]
    if len(rng) != 2:
        raise FileFormatError(path, "design.range", f"must be [lo, hi] in m, got {rng!r}")
    lo, hi = (_number(path, "design.range", v) for v in rng)
    try:
        fit_range = FitRange(lo, hi, d.get("range_source", "design file"))
    except NsecaError as exc:
        raise FileFormatError(path, "design.range", str(exc)) from None
    for key in ("active_constraints", "notes"):
        if not all(isinstance(s, str) for s in d.get(key, [])):
            raise FileFormatError(path, f"design.{key}", "must be a list of strings")
    bounds = None
    if "bounds" in d:
        for key, value in d["bounds"].items():
            _number(path, f"design.bounds.{key}", value)
        try:
            bounds = DesignBounds.from_dict(d["bounds"])
        except NsecaError as exc:
            name = getattr(exc, "field", "?")
            raise FileFormatError(path, f"design.bounds.{name}", str(exc)) from None
    r2 = d.get("r_squared", math.nan)
    return DesignResult(mechanism=mech, muscle=d["muscle"], method=d["method"],
                        target=d["target"], fit_range=fit_range, rmse=d["rmse"],
                        max_error=d["max_error"], r_squared=r2, stroke=d["stroke"],
                        peak_force=d["peak_force"],
                        covers_range=d.get("covers_range", bool(np.isfinite(d["rmse"]))),
                        active_constraints=tuple(d.get("active_constraints", ())),
                        bounds=bounds, seed=d.get("seed"), notes=tuple(d.get("notes", ())))
