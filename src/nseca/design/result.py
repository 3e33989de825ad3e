"""The result of a design, and the TOML design file later layers load.

File layout (SI units; written atomically with tomli_w, read with tomllib)::

    # nseca design file (written by nseca 0.1.0)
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
    force_scale = 1.0                #    S: the mechanism fits S·F_PE (absent: 1)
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

Plausibility (checked on load, the error naming the file and the TOML key):

- ``mechanism.k`` in [10, 1e6] N/m and ``mechanism.a``, ``b``, ``c`` in [0.001, 0.5] m
  (:data:`~nseca.design.bounds.SPRING_RATE_RANGE`, :data:`~nseca.design.bounds.LENGTH_RANGE`);
- ``design.muscle`` an identifier-like name (:data:`MUSCLE_NAME_FORM`: a letter or ``_``,
  then letters, digits, ``_``, ``.`` or ``-``; at most 128 characters) — any muscle, not
  only arm26's (a user's ``.osim`` muscle is fine); ``design.method`` a non-empty line;
- ``design.rmse``, ``max_error`` in [0, 1e9] N or inf (range not covered), ``peak_force``
  in [0, 1e9] N (a mechanism within the plausible k, a, b, c peaks below 2.5e8 N),
  ``stroke`` in [0, 2] m (below 1.0 m for such a mechanism), ``r_squared`` ≤ 1 or nan,
  ``seed`` an integer ≥ 0, ``force_scale`` in (0, 1000] (absent: 1, the muscle at full
  scale), ``range`` a :class:`FitRange`, ``[design.bounds]`` a
  :class:`DesignBounds` (each with its own ranges).
"""

from __future__ import annotations

import math
import os
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import tomli_w

from nseca import __version__
from nseca.design.bounds import LENGTH_RANGE, SPRING_RATE_RANGE, DesignBounds
from nseca.design.metrics import FitMetrics
from nseca.design.ranges import FitRange
from nseca.design.target import TARGETS, check_force_scale
from nseca.errors import FileFormatError, NsecaError, ParameterError
from nseca.io.atomic import atomic_write
from nseca.mechanism import TriangularSpringMechanism
from nseca.muscle._checks import PlausibleRange

FORMAT = "nseca-design-1"
#: The first line of every design file :meth:`DesignResult.save` writes (a TOML comment).
HEADER = f"# nseca design file (written by nseca {__version__})"
#: The form of a muscle name in a design file: identifier-like (OpenSim names such as
#: ``BIClong``, ``glut_med1_r``, ``ECU_pre-surgery`` match).
MUSCLE_NAME_FORM = re.compile(r"[^\W\d][\w.-]*")
NAME_MAX = 128
_NAME_ALLOWED = ("an identifier-like muscle name: a letter or '_', then letters, digits, '_', "
                 f"'.' or '-' (at most {NAME_MAX} characters)")
#: Plausible forces [N] in a design file (rmse, max_error, peak_force).
FILE_FORCE_RANGE = PlausibleRange(
    0.0, 1e9, "N", "a mechanism within the plausible k, a, b, c peaks below 2.5e8 N")
#: Plausible stroke [m] in a design file.
FILE_STROKE_RANGE = PlausibleRange(
    0.0, 2.0, "m", "a mechanism within the plausible a, b, c has a stroke below 1.0 m")
_MECH_KEYS = ("k", "a", "b", "c")
_REQUIRED = {"format": str, "muscle": str, "method": str, "target": str, "range": list,
             "rmse": float, "max_error": float, "stroke": float, "peak_force": float}
_OPTIONAL = {"range_source": str, "r_squared": float, "covers_range": bool,
             "active_constraints": list, "seed": int, "notes": list, "nseca_version": str,
             "bounds": dict, "force_scale": float}


@dataclass(frozen=True)
class DesignResult:
    """A designed mechanism and how well it matches the muscle (forces N, lengths m).

    ``force_scale`` S: the mechanism matches S times the muscle's passive curve, and every
    later stage renders the muscle S times as strong (:mod:`nseca.design.scale`); the
    forces (rmse, max_error, peak_force) are those of the scaled curve.
    """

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
    force_scale: float = 1.0

    @classmethod
    def from_fit(cls, mechanism: TriangularSpringMechanism, metrics: FitMetrics, *,
                 muscle: str, method: str, target: str, fit_range: FitRange,
                 active_constraints: tuple[str, ...] = (), bounds: DesignBounds | None = None,
                 seed: int | None = None, notes: tuple[str, ...] = (),
                 force_scale: float = 1.0) -> DesignResult:
        return cls(force_scale=float(force_scale), mechanism=mechanism, muscle=muscle,
                   method=method, target=target, fit_range=fit_range, rmse=metrics.rmse,
                   max_error=metrics.max_error,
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
        d = {"muscle": self.muscle, "method": self.method, "target": self.target,
             "force_scale": self.force_scale}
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
                  "target": self.target, "force_scale": float(self.force_scale),
                  "range": list(self.fit_range.as_tuple()),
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
        """Write the design file (atomically: whole or not at all); returns the path.

        The text starts with the comment line :data:`HEADER`. A muscle name that
        :func:`load_design` would refuse raises ParameterError before anything is written.
        """
        if not valid_muscle_name(self.muscle):
            raise ParameterError("muscle", self.muscle, _NAME_ALLOWED, owner="DesignResult")
        text = HEADER + "\n" + tomli_w.dumps(self.to_toml_dict())
        with atomic_write(path, "w") as fh:
            fh.write(text)
        return Path(path)


def valid_muscle_name(name: object) -> bool:
    """Whether ``name`` has the form of :data:`MUSCLE_NAME_FORM` (not whether it exists)."""
    return (isinstance(name, str) and len(name) <= NAME_MAX
            and MUSCLE_NAME_FORM.fullmatch(name) is not None)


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
        rng = SPRING_RATE_RANGE if key == "k" else LENGTH_RANGE
        if values[key] not in rng:
            raise FileFormatError(path, f"mechanism.{key}",
                                  f"{values[key]!r} is not allowed: must be {rng.allowed()}")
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
    for key, rng, allow_inf in (("rmse", FILE_FORCE_RANGE, True),
                                ("max_error", FILE_FORCE_RANGE, True),
                                ("stroke", FILE_STROKE_RANGE, False),
                                ("peak_force", FILE_FORCE_RANGE, False)):
        value = d[key]
        if not (value in rng or (allow_inf and value == math.inf)):
            allowed = rng.allowed() + (" or inf (the stroke does not cover the range)"
                                       if allow_inf else "")
            raise FileFormatError(path, f"design.{key}", f"{value!r} is not allowed: must be "
                                                         f"{allowed}")
    try:
        scale = check_force_scale(d.get("force_scale", 1.0), "design.force_scale")
    except ParameterError as exc:
        raise FileFormatError(path, "design.force_scale",
                              f"{exc.value!r} is not allowed: must be {exc.allowed}") from None
    r2 = d.get("r_squared", math.nan)
    if not (math.isnan(r2) or r2 <= 1.0):
        raise FileFormatError(path, "design.r_squared",
                              f"{r2!r} is not allowed: must be <= 1 (or nan: not covered)")
    if d.get("seed", 0) < 0:
        raise FileFormatError(path, "design.seed",
                              f"{d['seed']!r} is not allowed: must be an integer >= 0")
    if not valid_muscle_name(d["muscle"]):
        raise FileFormatError(path, "design.muscle",
                              f"{d['muscle']!r} is not allowed: must be {_NAME_ALLOWED}")
    if not d["method"].strip() or "\n" in d["method"]:
        raise FileFormatError(path, "design.method",
                              f"{d['method']!r} is not allowed: must be a non-empty line "
                              "(e.g. 'optimize', 'l9 group 7')")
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
    return DesignResult(mechanism=mech, muscle=d["muscle"], method=d["method"],
                        target=d["target"], fit_range=fit_range, rmse=d["rmse"],
                        max_error=d["max_error"], r_squared=r2, stroke=d["stroke"],
                        peak_force=d["peak_force"],
                        covers_range=d.get("covers_range", bool(np.isfinite(d["rmse"]))),
                        active_constraints=tuple(d.get("active_constraints", ())),
                        bounds=bounds, seed=d.get("seed"), notes=tuple(d.get("notes", ())),
                        force_scale=scale)
