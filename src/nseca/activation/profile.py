"""Activation profiles: a muscle's activation and lengths over time.

An :class:`ActivationProfile` is what drives the virtual muscle (paper §5.4, Fig. 14): the
activation φ(t) ∈ [0, 1] of one muscle (Eq. 3's φ) and, when known, its fiber and
musculotendon lengths and velocities along the motion that produced it. Profiles come
from OpenSim Static Optimization (:mod:`nseca.activation.opensim_so`), from a user's own
OpenSim ``.sto`` file, from a CSV file, or built in (:mod:`nseca.activation.builtin`:
every arm26 muscle, elbow 0° → 90° → 0° in 4 s).

CSV layout (``save``/``load_profile``): ``# key: value`` metadata lines (``muscle``,
``coordinate``, ``source``, ``note``), then a header line with the columns of
:data:`CSV_COLUMNS` (``time_s`` and ``activation`` required, the others optional), then
one row per sample. SI units; the coordinate in degrees.
"""

from __future__ import annotations

import csv
import io
import math
import numbers
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from nseca.errors import DomainError, FileFormatError, NsecaError, ParameterError
from nseca.io.atomic import atomic_write
from nseca.io.sto import read_sto, write_sto

__all__ = [
    "CSV_COLUMNS",
    "ActivationProfile",
    "StrokeCheck",
    "load_profile",
    "validate_stroke",
]

#: CSV column → ActivationProfile field. ``time_s`` and ``activation`` are required.
CSV_COLUMNS: Mapping[str, str] = {
    "time_s": "time",
    "activation": "activation",
    "fiber_length_m": "fiber_length",
    "mt_length_m": "mt_length",
    "fiber_velocity_m_s": "fiber_velocity",
    "mt_velocity_m_s": "mt_velocity",
    "coordinate_deg": "coordinate",
}
_REQUIRED = ("time_s", "activation")
_ARRAY_FIELDS = tuple(CSV_COLUMNS.values())
_OPTIONAL_FIELDS = _ARRAY_FIELDS[2:]

# (field, allowed text, predicate on a float array → bool mask of good values)
_RANGES: dict[str, tuple[str, Callable[[np.ndarray], np.ndarray]]] = {
    "activation": ("in [0, 1]", lambda a: (a >= 0.0) & (a <= 1.0)),
    "fiber_length": ("> 0 m", lambda a: a > 0.0),
    "mt_length": ("> 0 m", lambda a: a > 0.0),
}

Raiser = Callable[[str, int | None, object, str], NsecaError]


def _param_raiser(field_name: str, row: int | None, value: object, allowed: str) -> NsecaError:
    where = field_name if row is None else f"{field_name}[{row}]"
    return ParameterError(where, value, allowed, owner="ActivationProfile")


def _check_arrays(arrays: Mapping[str, np.ndarray | None], raiser: Raiser) -> None:
    """Validate profile arrays; ``raiser(field, row, value, allowed)`` builds the error."""
    t = arrays["time"]
    n = t.shape[0] if t.ndim == 1 else -1
    for name, a in arrays.items():
        if a is None:
            continue
        if a.ndim != 1 or a.shape[0] != n:
            raise raiser(name, None, f"shape {a.shape}", f"a 1-D array of {max(n, 0)} values "
                         "(the length of time)")
        bad = ~np.isfinite(a)
        if bad.any():
            i = int(np.argmax(bad))
            raise raiser(name, i, float(a[i]), "finite (no NaN or inf)")
    if n < 2:
        raise raiser("time", None, f"{n} samples", "at least 2 samples")
    dt = np.diff(t)
    if (dt <= 0).any():
        i = int(np.argmax(dt <= 0)) + 1
        raise raiser("time", i, float(t[i]),
                     f"strictly increasing (previous sample is {float(t[i - 1])!r} s)")
    for name, (allowed, ok) in _RANGES.items():
        a = arrays.get(name)
        if a is None:
            continue
        good = ok(a)
        if not good.all():
            i = int(np.argmin(good))
            raise raiser(name, i, float(a[i]), f"{allowed} (at time {float(t[i])!r} s)")


def _as_array(v: object) -> np.ndarray | None:
    if v is None:
        return None
    a = np.array(v, dtype=float)
    a.setflags(write=False)
    return a


@dataclass(frozen=True)
class ActivationProfile:
    """One muscle's activation over time, with its lengths when known.

    Attributes (SI units; arrays are 1-D, read-only, all of the length of ``time``):
        time: sample times [s], strictly increasing.
        activation: muscle activation φ ∈ [0, 1] (paper Eq. 3) [-].
        muscle: the muscle's name (e.g. ``BIClong``).
        fiber_length: fiber length l_m [m], or ``None``.
        mt_length: musculotendon length [m], or ``None``.
        fiber_velocity: fiber lengthening velocity [m/s] (shortening negative), or ``None``.
        mt_velocity: musculotendon lengthening velocity [m/s], or ``None``.
        coordinate: the driven joint coordinate [deg], or ``None``.
        coordinate_name: that coordinate's name, or ``None``.
        source: where the profile comes from (free text: model, method, file).
        notes: remarks (e.g. what was fixed in the model), one per entry.
    """

    time: np.ndarray
    activation: np.ndarray
    muscle: str
    fiber_length: np.ndarray | None = None
    mt_length: np.ndarray | None = None
    fiber_velocity: np.ndarray | None = None
    mt_velocity: np.ndarray | None = None
    coordinate: np.ndarray | None = None
    coordinate_name: str | None = None
    source: str = ""
    notes: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        arrays = {}
        for name in _ARRAY_FIELDS:
            try:
                a = _as_array(getattr(self, name))
            except (TypeError, ValueError):
                raise ParameterError(name, type(getattr(self, name)).__name__,
                                     "an array of numbers", owner="ActivationProfile") from None
            object.__setattr__(self, name, a)
            arrays[name] = a
        if arrays["time"] is None or arrays["activation"] is None:
            raise ParameterError("time/activation", None, "arrays", owner="ActivationProfile")
        if not isinstance(self.muscle, str) or not self.muscle.strip() \
                or any(c in self.muscle for c in "\r\n"):
            raise ParameterError("muscle", self.muscle, "a non-empty one-line name",
                                 owner="ActivationProfile")
        if self.coordinate_name is not None and (
                not isinstance(self.coordinate_name, str) or not self.coordinate_name.strip()):
            raise ParameterError("coordinate_name", self.coordinate_name,
                                 "None or a non-empty name", owner="ActivationProfile")
        object.__setattr__(self, "notes", tuple(str(n) for n in self.notes))
        object.__setattr__(self, "source", str(self.source))
        _check_arrays(arrays, _param_raiser)

    # ----------------------------------------------------------------- derived values
    @property
    def n_samples(self) -> int:
        return int(self.time.shape[0])

    @property
    def duration(self) -> float:
        """Time span [s]."""
        return float(self.time[-1] - self.time[0])

    def activation_at(self, t: float | np.ndarray) -> np.ndarray:
        """Activation at times ``t`` [s] by linear interpolation.

        Times outside the profile raise :class:`DomainError` (no silent extrapolation).
        """
        tt = np.asarray(t, dtype=float)
        lo, hi = float(self.time[0]), float(self.time[-1])
        if np.any(~np.isfinite(tt)) or np.any(tt < lo) or np.any(tt > hi):
            raise DomainError(f"activation_at: t = {t!r} s is outside the profile's time "
                              f"span [{lo}, {hi}] s")
        return np.interp(tt, self.time, self.activation)

    def summary(self) -> dict:
        """Key numbers: peak activation and its time, length ranges, duration."""
        i = int(np.argmax(self.activation))
        out: dict = {
            "muscle": self.muscle, "coordinate_name": self.coordinate_name,
            "source": self.source, "n_samples": self.n_samples,
            "t_start_s": float(self.time[0]), "duration_s": self.duration,
            "activation_peak": float(self.activation[i]),
            "activation_peak_time_s": float(self.time[i]),
            "activation_min": float(self.activation.min()),
            "activation_mean": float(np.mean(self.activation)),
        }
        for name in ("fiber_length", "mt_length", "coordinate"):
            a = getattr(self, name)
            unit = "deg" if name == "coordinate" else "m"
            out[f"{name}_min_{unit}"] = None if a is None else float(a.min())
            out[f"{name}_max_{unit}"] = None if a is None else float(a.max())
        out["notes"] = list(self.notes)
        return out

    def to_dict(self) -> dict:
        """Metadata, summary and every array (for JSON)."""
        d = {"summary": self.summary()}
        d.update({name: getattr(self, name) for name in _ARRAY_FIELDS})
        return d

    # ----------------------------------------------------------------------- writing
    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the profile, atomically: CSV (``.csv``) or OpenSim storage (``.sto``).

        The ``.sto`` uses OpenSim 4 state labels (``/forceset/<muscle>/activation``,
        ``/forceset/<muscle>/fiber_length``) plus nseca's ``/forceset/<muscle>/mt_length``
        etc., and the coordinate in degrees under its own name. Returns the path.
        """
        p = Path(path)
        suffix = p.suffix.lower()
        if suffix == ".csv":
            with atomic_write(p, newline="") as fh:
                fh.write(self._csv_text())
            return p
        if suffix in (".sto", ".mot"):
            labels, cols = ["time"], [self.time]
            for name in _ARRAY_FIELDS[1:]:
                a = getattr(self, name)
                if a is None:
                    continue
                if name == "coordinate":
                    labels.append(self.coordinate_name or "coordinate")
                else:
                    labels.append(f"/forceset/{self.muscle}/{name}")
                cols.append(a)
            comments = [f"muscle={self.muscle}"]
            if self.coordinate_name:
                comments.append(f"coordinate={self.coordinate_name}")
            comments.append(f"source: {self.source}")
            comments += [f"note: {n}" for n in self.notes]
            return write_sto(p, labels, np.column_stack(cols), name="nseca activation profile",
                             in_degrees=True, comments=[c.replace("\n", " ") for c in comments])
        raise ParameterError("path", str(path), "a file name ending in .csv or .sto",
                             owner="ActivationProfile.save")

    def _csv_text(self) -> str:
        buf = io.StringIO()
        buf.write("# nseca activation profile\n")
        buf.write(f"# muscle: {self.muscle}\n")
        if self.coordinate_name:
            buf.write(f"# coordinate: {self.coordinate_name}\n")
        if self.source:
            buf.write(f"# source: {self.source}\n".replace("\n", " ").rstrip() + "\n")
        for n in self.notes:
            buf.write(f"# note: {n}".replace("\n", " ") + "\n")
        cols = [c for c, f in CSV_COLUMNS.items() if getattr(self, f) is not None]
        buf.write(",".join(cols) + "\n")
        data = np.column_stack([getattr(self, CSV_COLUMNS[c]) for c in cols])
        np.savetxt(buf, data, fmt="%.10g", delimiter=",")
        return buf.getvalue()


# -------------------------------------------------------------------------- reading
def _file_raiser(path: str, time: np.ndarray | None, labels: Mapping[str, str]) -> Raiser:
    def raiser(field_name: str, row: int | None, value: object, allowed: str) -> NsecaError:
        label = labels.get(field_name, field_name)
        where = f"column {label!r}"
        if row is not None:
            where += f", data row {row + 1}"
            if time is not None and field_name != "time" and row < len(time):
                where += f" (time {float(time[row])!r} s)"
        return FileFormatError(path, where, f"value {value!r} is not allowed: must be {allowed}")
    return raiser


def _read_csv(path: Path) -> ActivationProfile:
    p = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise FileFormatError(p, "file", "does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise FileFormatError(p, "file", f"cannot be read as text ({exc})") from None
    meta: dict[str, str] = {}
    notes: list[str] = []
    lines = text.splitlines()
    k = 0
    while k < len(lines) and (lines[k].startswith("#") or not lines[k].strip()):
        body = lines[k].lstrip("#").strip()
        if ":" in body:
            key, value = (s.strip() for s in body.split(":", 1))
            if key == "note":
                notes.append(value)
            else:
                meta[key] = value
        k += 1
    if k >= len(lines):
        raise FileFormatError(p, "header", "no column header line (expected e.g. "
                              f"{','.join(CSV_COLUMNS)})")
    rows = list(csv.reader(lines[k:]))
    header = [h.strip() for h in rows[0]]
    unknown = [h for h in header if h not in CSV_COLUMNS]
    if unknown:
        raise FileFormatError(p, f"line {k + 1}: columns",
                              f"unknown column(s) {unknown}; allowed: {list(CSV_COLUMNS)}")
    missing = [h for h in _REQUIRED if h not in header]
    if missing:
        raise FileFormatError(p, f"line {k + 1}: columns",
                              f"missing required column(s) {missing}; found {header}")
    dup = sorted({h for h in header if header.count(h) > 1})
    if dup:
        raise FileFormatError(p, f"line {k + 1}: columns", f"duplicate column(s) {dup}")
    values = []
    for j, row in enumerate(rows[1:]):
        lineno = k + 2 + j
        if not row or all(not c.strip() for c in row):
            continue
        if len(row) != len(header):
            raise FileFormatError(p, f"line {lineno}",
                                  f"{len(row)} values but {len(header)} columns")
        vals = []
        for h, c in zip(header, row, strict=True):
            try:
                vals.append(float(c))
            except ValueError:
                raise FileFormatError(p, f"line {lineno}, column {h!r}",
                                      f"{c.strip()!r} is not a number") from None
        values.append(vals)
    if not values:
        raise FileFormatError(p, "data", "no data rows")
    data = np.array(values, dtype=float)
    arrays = {CSV_COLUMNS[h]: data[:, i] for i, h in enumerate(header)}
    full = {f: arrays.get(f) for f in _ARRAY_FIELDS}
    _check_arrays(full, _file_raiser(p, arrays["time"], {v: c for c, v in CSV_COLUMNS.items()}))
    muscle = meta.get("muscle", "").strip() or path.stem
    return ActivationProfile(muscle=muscle, coordinate_name=meta.get("coordinate") or None,
                             source=meta.get("source", f"file {path.name}"), notes=tuple(notes),
                             **full)


def _read_sto(path: Path, muscle: str | None) -> ActivationProfile:
    p = str(path)
    table = read_sto(path)
    labels = table.labels

    def find(m: str, quantity: str) -> str | None:
        for lab in (f"/forceset/{m}/{quantity}", f"{m}.{quantity}", f"{m}_{quantity}"):
            if lab in labels:
                return lab
        return None

    candidates = sorted({lab.split("/")[2] for lab in labels
                         if lab.startswith("/forceset/") and lab.count("/") == 3
                         and lab.endswith("/activation")}
                        | {lab[:-len(".activation")] for lab in labels
                           if lab.endswith(".activation")})
    if muscle is None and table.header.get("muscle"):
        muscle = table.header["muscle"]
    if muscle is None:
        plain = [lab for lab in labels if "/" not in lab and "." not in lab]
        if len(candidates) == 1:
            muscle = candidates[0]
        elif not candidates and len(plain) == 1:
            muscle = plain[0]
        else:
            raise FileFormatError(p, "columns", "several columns could be a muscle's activation; "
                                  f"choose one (muscle=..., CLI --muscle) of "
                                  f"{candidates or plain}")
    act = find(muscle, "activation")
    if act is None and muscle in labels:
        act = muscle  # Static Optimization activation file: one column per muscle
    if act is None:
        raise FileFormatError(p, f"column {muscle!r}",
                              f"no activation column for muscle {muscle!r}; columns are "
                              f"{list(labels)}")
    arrays: dict[str, np.ndarray | None] = {"time": table.time, "activation": table.column(act)}
    names = {"time": "time", "activation": act}
    for q in ("fiber_length", "mt_length", "fiber_velocity", "mt_velocity"):
        lab = find(muscle, q)
        arrays[q] = None if lab is None else table.column(lab)
        if lab is not None:
            names[q] = lab
    coord_name = table.header.get("coordinate") or None
    coord = None
    if coord_name and coord_name in labels:
        coord = table.column(coord_name)
        if table.in_degrees is False:
            coord = np.degrees(coord)
        names["coordinate"] = coord_name
    arrays["coordinate"] = coord
    _check_arrays(arrays, _file_raiser(p, table.time, names))
    notes = tuple(c[len("note: "):] for c in table.comments if c.startswith("note: "))
    source = next((c[len("source: "):] for c in table.comments if c.startswith("source: ")),
                  f"OpenSim storage file {path.name}")
    return ActivationProfile(muscle=muscle, coordinate_name=coord_name, source=source,
                             notes=notes, **arrays)


def load_profile(path: str | os.PathLike[str], muscle: str | None = None) -> ActivationProfile:
    """Read a profile from a CSV file (see the module doc) or an OpenSim ``.sto``/``.mot``.

    For a ``.sto``, ``muscle`` picks the column (needed when the file has several muscles,
    e.g. a Static Optimization ``*_activation.sto``); labels understood: ``<muscle>``,
    ``/forceset/<muscle>/activation``, ``<muscle>.activation`` and the same forms for
    ``fiber_length``, ``mt_length``, ``fiber_velocity``, ``mt_velocity``.
    Raises :class:`FileFormatError` naming the file, the column and the value on wrong or
    missing columns, non-increasing time, activation outside [0, 1], NaN or non-positive
    lengths.
    """
    p = Path(path)
    suffix = p.suffix.lower()
    if suffix == ".csv":
        prof = _read_csv(p)
        if muscle is not None and prof.muscle != muscle:
            raise FileFormatError(str(p), "muscle", f"the file is for {prof.muscle!r}, "
                                  f"not {muscle!r}")
        return prof
    if suffix in (".sto", ".mot"):
        return _read_sto(p, muscle)
    raise FileFormatError(str(p), "file name", "must end in .csv, .sto or .mot")


# -------------------------------------------------------------------------- stroke
@dataclass(frozen=True)
class StrokeCheck:
    """The outcome of :func:`validate_stroke` (lengths in m).

    ``excursion_min``/``excursion_max`` are the extremes of ``length − rest_length``;
    ``allowed`` is the interval they must lie in; ``margin`` the smallest distance to its
    ends (≥ 0 when the check passed).
    """

    length_field: str
    rest_length: float
    stroke: float
    allowed: tuple[float, float]
    excursion_min: float
    excursion_max: float
    span: float
    margin: float

    def to_dict(self) -> dict:
        return dict(self.__dict__)


def validate_stroke(profile: ActivationProfile, rest_length: float,
                    stroke: float | tuple[float, float], *,
                    length: str = "fiber_length") -> StrokeCheck:
    """Check that a profile's length trajectory fits in the actuator's stroke.

    The actuator stands for the muscle's ``length`` (``"fiber_length"`` or
    ``"mt_length"``) with its cable position ``x(t) = length(t) − rest_length``. With a
    float ``stroke`` the allowed positions are ``[0, stroke]`` (``rest_length`` is the
    shortest length the actuator represents); with a pair ``(x_min, x_max)`` they are that
    interval. Raises :class:`DomainError` before anything runs when the trajectory needs
    more travel than the stroke or leaves the interval; the message names the time, the
    length and the limits. Returns a :class:`StrokeCheck`.
    """
    own = "validate_stroke"
    if not isinstance(profile, ActivationProfile):
        raise ParameterError("profile", type(profile).__name__, "an ActivationProfile",
                             owner=own)
    if length not in ("fiber_length", "mt_length"):
        raise ParameterError("length", length, "'fiber_length' or 'mt_length'", owner=own)
    if not isinstance(rest_length, numbers.Real) or not math.isfinite(rest_length) \
            or rest_length <= 0:
        raise ParameterError("rest_length", rest_length, "a finite length > 0 m", owner=own)
    if isinstance(stroke, Sequence) and not isinstance(stroke, str):
        if len(stroke) != 2:
            raise ParameterError("stroke", stroke, "a length > 0 m or a pair (x_min, x_max)",
                                 owner=own)
        lo, hi = (float(s) for s in stroke)
    elif isinstance(stroke, numbers.Real):
        lo, hi = 0.0, float(stroke)
    else:
        raise ParameterError("stroke", stroke, "a length > 0 m or a pair (x_min, x_max)",
                             owner=own)
    if not (math.isfinite(lo) and math.isfinite(hi) and hi > lo):
        raise ParameterError("stroke", stroke, "a finite travel > 0 m (x_max > x_min)",
                             owner=own)
    arr = getattr(profile, length)
    if arr is None:
        raise DomainError(f"validate_stroke: profile for {profile.muscle} has no {length} "
                          "trajectory; cannot check it against the stroke")
    x = arr - rest_length
    span = float(arr.max() - arr.min())
    travel = hi - lo
    if span > travel:
        raise DomainError(
            f"{profile.muscle} {length} trajectory spans {span:.6g} m "
            f"({arr.min():.6g} to {arr.max():.6g} m) but the actuator stroke is only "
            f"{travel:.6g} m: the motion cannot be emulated")
    for i, bad in ((int(np.argmin(x)), x.min() < lo), (int(np.argmax(x)), x.max() > hi)):
        if bad:
            raise DomainError(
                f"{profile.muscle} {length} = {arr[i]:.6g} m at t = {profile.time[i]:.6g} s "
                f"puts the actuator at x = {x[i]:.6g} m, beyond its stroke "
                f"[{lo:.6g}, {hi:.6g}] m (rest_length = {rest_length:.6g} m)")
    return StrokeCheck(length_field=length, rest_length=float(rest_length), stroke=travel,
                       allowed=(lo, hi), excursion_min=float(x.min()),
                       excursion_max=float(x.max()), span=span,
                       margin=float(min(x.min() - lo, hi - x.max())))
