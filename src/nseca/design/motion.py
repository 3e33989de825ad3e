"""The model's own motion: a muscle's fiber and musculotendon lengths over one coordinate.

The default fit range of a design (:mod:`nseca.design.ranges`) is the extension a muscle
covers when its model moves. :func:`sweep_muscle` moves one rotational coordinate of an
OpenSim model from ``from_deg`` to ``to_deg`` in steps of at most :data:`MAX_STEP_DEG`
(1°) with every other coordinate at its default value, puts the muscle at activation
:data:`SWEEP_ACTIVATION` (0.01, OpenSim 4.6's floor: the passive state), in equilibrium,
and records its fiber length and musculotendon length:

- **with OpenSim's Python API** (``pip install 'nseca[opensim]'``): the musculotendon
  lengths from OpenSim's path geometry alone (``realizePosition``, ``getLength``) on the
  model loaded by :func:`nseca.activation.opensim_so.load_model` (which raises the
  muscles' ``minimum_activation`` and ``min_control`` to the 0.01 OpenSim 4.6 requires),
  and the fiber lengths from nseca's own Thelen 2003 equilibrium of the muscle as nseca
  reads the file (:meth:`nseca.muscle.Muscle.equilibrium`, all the angles at once), which
  agrees with OpenSim's ``equilibrateMuscles`` to about 1e-9 m (arm26: 4e-10 m; the
  92 muscles of gait2392 over every coordinate: 9e-10 m, apart from musculotendon lengths
  too short for any fiber, where OpenSim reports a fiber length of 0). OpenSim's own
  equilibrium, at every pose, is used for a muscle only where nseca's does not apply (not
  a Thelen2003Muscle, a rigid tendon) or finds no equilibrium; the sweep's ``source``
  says which. Which muscles cross a coordinate is screened at :data:`SCREEN_ANGLES`
  angles of its 1° grid (every muscle there); only the crossers are read at every angle;
- **without it, for a model that ships with nseca** (``arm26``): the shipped table
  ``nseca/data/models/arm26_sweeps.json`` — OpenSim 4.6's ``equilibrateMuscles`` at every
  pose for every muscle × every rotational coordinate over the coordinate's full range in
  1° steps, made by ``scripts/design_arm26_ranges.py`` (its provenance; :func:`tabulate`)
  — interpolated linearly onto the requested angles (exact at whole degrees);
- **without it, for any other model**: :class:`~nseca.errors.DomainError` (the sweep
  needs OpenSim, or the user gives the range explicitly).

The **default coordinate** (``coordinate=None``) is, among the model's unlocked rotational
coordinates, the one whose full-range sweep changes the muscle's musculotendon length the
most. A muscle crosses a coordinate when its length changes with it (by more than
:data:`CROSSING_M`; with OpenSim, between the screening angles); the coordinate it
depends on most is the motion that stretches it most. For arm26 (full ranges, the other
coordinate at 0): BIClong, BICshort and BRA change most with ``r_elbow_flex`` (BIClong
83.9 mm, against 49.5 mm over ``r_shoulder_elev``), TRIlong with ``r_shoulder_elev``
(86.8 mm); TRIlat and TRImed cross only the elbow.

Angles are in degrees. A coordinate's range is read from the model in radians and
rounded to 1e-6° (arm26's ``3.14159265`` is 180°), so whole-degree ranges stay whole.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.resources
import json
import math
import os
import warnings
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

import numpy as np

from nseca.errors import ConvergenceError, DomainError, FileFormatError, ParameterError
from nseca.muscle.osim import BUILTIN_MODELS, missing_model_hint, resolve_model

__all__ = ["CROSSING_M", "MAX_STEP_DEG", "SCREEN_ANGLES", "SWEEP_ACTIVATION", "TABLES",
           "MotionSweep", "coordinate_names", "sweep_muscle", "tabulate"]

#: Activation of every muscle during the sweep: OpenSim 4.6's floor, the passive state.
SWEEP_ACTIVATION = 0.01

#: Largest angle step of a sweep [deg].
MAX_STEP_DEG = 1.0

#: A muscle crosses a coordinate when its musculotendon length changes by more than this
#: over the coordinate's full range [m] (1 µm; a muscle that does not cross it changes by 0).
CROSSING_M = 1e-6

#: Angles of a coordinate's screening, evenly spread over its 1° grid (both ends): a muscle
#: whose musculotendon length changes by more than CROSSING_M between them crosses the
#: coordinate, and only the crossers are read at every angle.
SCREEN_ANGLES = 9

#: Built-in model → its shipped sweep table (package data next to the model).
TABLES: dict[str, str] = {"arm26": "arm26_sweeps.json"}

#: The ``format`` field of a sweep table.
TABLE_FORMAT = "nseca motion sweeps 1"

#: Digits a coordinate's range keeps in degrees (the models store radians to ~1e-8).
_RANGE_DIGITS = 6

#: Tolerance of the range check [deg]: the rounding of the range, not a margin.
_RANGE_TOL_DEG = 1e-6

_OWNER = "sweep_muscle"

#: Bounds of a live model's caches beyond the full ranges' path lengths (those are bounded
#: by the model: its coordinates × crossing muscles × 1° grid): sweeps of one muscle (two
#: arrays of ≤ 361 floats), other motions' path lengths and OpenSim equilibria (of every
#: muscle).
_MAX_SWEEPS = 256
_MAX_MOTIONS = 16
_MAX_EQUILIBRIA = 8


# -- the result --------------------------------------------------------------------------

@dataclass(frozen=True, eq=False)
class MotionSweep:
    """One muscle's lengths over one coordinate's motion.

    Attributes:
        model: the model's name (``"arm26"`` for the built-in one, else the file's name).
        model_path: the model file.
        muscle: the muscle's name.
        coordinate: the coordinate moved.
        from_deg, to_deg: the motion's ends [deg].
        angle_deg: the coordinate's angles [deg], from ``from_deg`` to ``to_deg``, at most
            1° apart.
        fiber_length: the muscle's fiber length at each angle [m].
        mt_length: its musculotendon length at each angle [m].
        source: how the lengths were computed (OpenSim or the shipped table, the model,
            the motion, the activation, and how the coordinate was chosen).
        default_coordinate: whether ``coordinate`` was chosen as the default.
        length_changes: with the default coordinate, each candidate coordinate's
            full-range change of the musculotendon length [m]; else None.
    """

    model: str
    model_path: str
    muscle: str
    coordinate: str
    from_deg: float
    to_deg: float
    angle_deg: np.ndarray
    fiber_length: np.ndarray
    mt_length: np.ndarray
    source: str
    default_coordinate: bool = False
    length_changes: Mapping[str, float] | None = field(default=None)

    def __post_init__(self) -> None:
        n = None
        for name in ("angle_deg", "fiber_length", "mt_length"):
            a = np.array(getattr(self, name), dtype=float)
            if a.ndim != 1 or a.size < 2 or not np.all(np.isfinite(a)):
                raise ParameterError(name, getattr(self, name), "a 1-D array of at least 2 "
                                     "finite values", owner="MotionSweep")
            if n is not None and a.size != n:
                raise ParameterError(name, f"<{a.size} values>", f"{n} values, one per "
                                     "angle", owner="MotionSweep")
            n = a.size
            a.flags.writeable = False
            object.__setattr__(self, name, a)
        if self.length_changes is not None:
            object.__setattr__(self, "length_changes",
                               MappingProxyType(dict(self.length_changes)))

    def to_dict(self) -> dict:
        return {"model": self.model, "model_path": self.model_path, "muscle": self.muscle,
                "coordinate": self.coordinate, "from_deg": self.from_deg,
                "to_deg": self.to_deg, "angle_deg": self.angle_deg,
                "fiber_length": self.fiber_length, "mt_length": self.mt_length,
                "source": self.source, "default_coordinate": self.default_coordinate,
                "length_changes": (None if self.length_changes is None
                                   else dict(self.length_changes))}


# -- models ------------------------------------------------------------------------------

@dataclass(frozen=True)
class _Coordinate:
    name: str
    rotational: bool
    lo_deg: float  # rotational: the range in degrees (translational: nan)
    hi_deg: float
    default: float  # the model's default value (rad or m)
    locked: bool

    @property
    def sweepable(self) -> bool:
        return self.rotational and not self.locked


def _deg_range(lo_rad: float, hi_rad: float) -> tuple[float, float]:
    return (round(math.degrees(lo_rad), _RANGE_DIGITS) + 0.0,
            round(math.degrees(hi_rad), _RANGE_DIGITS) + 0.0)


def _fmt_deg(x: float) -> str:
    return f"{x:g}".replace("-", "−")


def _motion_text(coordinate: str, a: float, b: float) -> str:
    return f"{coordinate} {_fmt_deg(a)}–{_fmt_deg(b)}°"


def _full_grid(c: _Coordinate) -> np.ndarray:
    return _grid(c.lo_deg, c.hi_deg)


def _grid(a: float, b: float) -> np.ndarray:
    """Angles from ``a`` to ``b`` inclusive, evenly spaced, at most MAX_STEP_DEG apart."""
    n = math.ceil(abs(b - a) / MAX_STEP_DEG - 1e-9) + 1
    return np.linspace(a, b, max(n, 2))


class _LiveModel:
    """A model loaded in OpenSim (module docstring): musculotendon lengths from its path
    geometry, fiber lengths from nseca's equilibrium, caches bounded by the model's size
    (its coordinates × muscles) or by a count."""

    def __init__(self, path: Path, name: str) -> None:
        from nseca.activation import opensim_so

        self.osim = opensim_so.import_opensim()
        self._quiet = opensim_so._quiet_opensim
        self.path = path
        self.name = name
        self.model, self.fixes = opensim_so.load_model(path, quiet=True)
        with self._quiet(self.osim, True):
            self.state = self.model.initSystem()
        cs = self.model.getCoordinateSet()
        self._coords = [cs.get(i) for i in range(cs.getSize())]
        coords: dict[str, _Coordinate] = {}
        for c in self._coords:
            rot = c.getMotionType() == self.osim.Coordinate.Rotational
            lo, hi = _deg_range(c.getRangeMin(), c.getRangeMax()) if rot else (math.nan,
                                                                               math.nan)
            coords[c.getName()] = _Coordinate(c.getName(), rot, lo, hi,
                                              float(c.getDefaultValue()),
                                              bool(c.getDefaultLocked()))
        self.coordinates = coords
        ms = self.model.getMuscles()
        self._muscles = [ms.get(i) for i in range(ms.getSize())]
        self.muscles = tuple(m.getName() for m in self._muscles)
        self._row = {m: i for i, m in enumerate(self.muscles)}
        self._constrained = self.model.getConstraintSet().getSize() > 0
        self.version = str(getattr(self.osim, "__version__", "?"))
        # coordinate → each muscle's musculotendon length change over the screening angles
        self._screen: dict[str, np.ndarray] = {}
        # coordinate → muscle row → musculotendon lengths over the full 1° grid (crossers)
        self._full: dict[str, dict[int, np.ndarray]] = {}
        # (coordinate, angles) → every muscle's musculotendon lengths: other motions
        self._motions: dict[tuple, np.ndarray] = {}
        # (coordinate, angles, row) → (fiber, musculotendon, how): the sweeps asked for
        self._sweeps: dict[tuple, tuple[np.ndarray, np.ndarray, str]] = {}
        # (coordinate, angles) → OpenSim's equilibrium of every muscle (tabulate, fallback)
        self._equilibria: dict[tuple, dict[str, tuple[np.ndarray, np.ndarray]]] = {}
        self._thelen: dict[str, Any] | None = None

    # -- poses and path lengths ----------------------------------------------------------

    def _poses(self, coordinate: str, angles: np.ndarray):
        """Put the model at each of ``angles`` [deg] of ``coordinate`` in turn (yielding its
        index) with every other coordinate at its default and speeds 0; with constraints,
        the model is assembled around the driven coordinate, so the others are reset at
        every pose, else once."""
        driven = next(c for c in self._coords if c.getName() == coordinate)
        for k, deg in enumerate(angles):
            if k == 0 or self._constrained:
                for c in self._coords:
                    if c.getName() != coordinate:
                        c.setValue(self.state, float(c.getDefaultValue()), False)
                    c.setSpeedValue(self.state, 0.0)
            # the driven coordinate last: with constraints, the model is assembled around it
            driven.setValue(self.state, float(math.radians(deg)), self._constrained)
            yield k

    def _path_lengths(self, coordinate: str, angles: np.ndarray,
                      rows: list[int]) -> np.ndarray:
        """Musculotendon lengths [m] of the muscles ``rows`` at ``angles`` [deg] from
        OpenSim's path geometry alone (realizePosition, getLength): (len(rows), n)."""
        out = np.empty((len(rows), len(angles)))
        muscles = [self._muscles[i] for i in rows]
        with self._quiet(self.osim, True):
            for k in self._poses(coordinate, angles):
                self.model.realizePosition(self.state)
                for j, m in enumerate(muscles):
                    out[j, k] = m.getLength(self.state)
        return out

    def _screening(self, coordinate: str) -> np.ndarray:
        """Each muscle's musculotendon length change [m] between :data:`SCREEN_ANGLES`
        angles of ``coordinate``'s full 1° grid: a muscle crosses the coordinate where it
        exceeds CROSSING_M."""
        if coordinate not in self._screen:
            grid = _full_grid(self.coordinates[coordinate])
            every = list(range(len(self._muscles)))
            mt = self._path_lengths(coordinate, grid[_screen_index(grid.size)], every)
            self._screen[coordinate] = mt.max(axis=1) - mt.min(axis=1)
        return self._screen[coordinate]

    def _crossers(self, coordinate: str) -> dict[int, np.ndarray]:
        """Row → musculotendon lengths over ``coordinate``'s full 1° grid, for the muscles
        that cross it (:meth:`_screening`); only they are read at every angle."""
        if coordinate not in self._full:
            rows = [int(i) for i in np.flatnonzero(self._screening(coordinate) > CROSSING_M)]
            grid = _full_grid(self.coordinates[coordinate])
            full = self._path_lengths(coordinate, grid, rows) if rows else np.empty((0, 0))
            self._full[coordinate] = {i: full[j] for j, i in enumerate(rows)}
        return self._full[coordinate]

    def mt_changes(self, muscle: str) -> dict[str, float]:
        """Full-range change of ``muscle``'s musculotendon length per sweepable coordinate
        [m] (path geometry only): over the full 1° grid where it crosses the coordinate,
        else its change between the screening angles (at most CROSSING_M)."""
        i = self._row[muscle]
        out = {}
        for name, c in self.coordinates.items():
            if c.sweepable:
                change = float(self._screening(name)[i])
                if change > CROSSING_M:
                    row = self._crossers(name)[i]
                    change = float(row.max() - row.min())
                out[name] = change
        return out

    # -- fiber lengths -------------------------------------------------------------------

    def _nseca_muscle(self, i: int) -> Any:
        """nseca's Muscle for row ``i`` (its Thelen2003Muscle as nseca reads the file), or
        None where OpenSim's own equilibrium is needed: another muscle type, a rigid tendon
        (ignore_tendon_compliance), or a file nseca cannot read."""
        if self._thelen is None:
            from nseca.errors import NsecaError
            from nseca.muscle.osim import OsimCompatibilityWarning, load_osim

            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", OsimCompatibilityWarning)
                    self._thelen = load_osim(self.path)
            except NsecaError:
                self._thelen = {}
        m = self._muscles[i]
        try:
            rigid = bool(m.get_ignore_tendon_compliance())
        except AttributeError:
            rigid = False
        if rigid or m.getConcreteClassName() != "Thelen2003Muscle":
            return None
        return self._thelen.get(self.muscles[i])

    def _opensim_equilibrium(self, coordinate: str, angles: np.ndarray) -> dict[str, tuple]:
        """muscle → (fiber, musculotendon lengths) at ``angles`` [deg] from OpenSim's own
        ``equilibrateMuscles`` at every pose, every muscle at activation SWEEP_ACTIVATION
        (the shipped tables' computation, :func:`tabulate`; cached, at most
        :data:`_MAX_EQUILIBRIA` motions)."""
        key = (coordinate, tuple(float(a) for a in angles))
        if key in self._equilibria:
            return self._equilibria[key]
        n = len(angles)
        fiber = np.empty((len(self._muscles), n))
        mt = np.empty((len(self._muscles), n))
        k = 0
        with self._quiet(self.osim, True):
            try:
                for k in self._poses(coordinate, angles):
                    for m in self._muscles:
                        m.setActivation(self.state, SWEEP_ACTIVATION)
                    self.model.equilibrateMuscles(self.state)
                    self.model.realizeVelocity(self.state)
                    for i, m in enumerate(self._muscles):
                        fiber[i, k] = m.getFiberLength(self.state)
                        mt[i, k] = m.getLength(self.state)
            except Exception as exc:
                raise ConvergenceError(
                    f"OpenSim muscle equilibrium failed on {self.name} at {coordinate} = "
                    f"{angles[k]:.6g} deg (activation {SWEEP_ACTIVATION}): {exc}") from None
        out = {name: (fiber[i], mt[i]) for i, name in enumerate(self.muscles)}
        if len(self._equilibria) >= _MAX_EQUILIBRIA:
            self._equilibria.clear()
        self._equilibria[key] = out
        return out

    def _motion(self, coordinate: str, key: tuple, angles: np.ndarray) -> np.ndarray:
        """Every muscle's path lengths at ``angles`` (another motion than a crossed
        coordinate's full range, as ``--all`` with ``--from``/``--to`` asks for every
        muscle; cached, at most :data:`_MAX_MOTIONS` motions)."""
        k = (coordinate, key)
        if k not in self._motions:
            if len(self._motions) >= _MAX_MOTIONS:
                self._motions.clear()
            self._motions[k] = self._path_lengths(coordinate, angles,
                                                  list(range(len(self._muscles))))
        return self._motions[k]

    def lengths(self, coordinate: str, angles: np.ndarray,
                muscle: str) -> tuple[np.ndarray, np.ndarray, str]:
        """``muscle``'s (fiber lengths, musculotendon lengths, how) at ``angles`` [deg]:
        the path's lengths (the full grid's where the muscle crosses the coordinate and
        the motion is the full range), the fiber from nseca's equilibrium of all the
        angles at once — OpenSim's own equilibrium for this muscle only where nseca's
        does not apply or finds no equilibrium. ``how`` is "nseca" or "opensim"."""
        i = self._row[muscle]
        key = (coordinate, tuple(float(a) for a in angles), i)
        if key in self._sweeps:
            return self._sweeps[key]
        mt = None
        if coordinate in self._full and np.array_equal(
                angles, _full_grid(self.coordinates[coordinate])):
            mt = self._full[coordinate].get(i)
        if mt is None:
            mt = self._motion(coordinate, key[1], angles)[i]
        m = self._nseca_muscle(i)
        fiber = None
        if m is not None:
            try:
                fiber = np.asarray(m.equilibrium(mt, activation=SWEEP_ACTIVATION).fiber_length,
                                   dtype=float).reshape(mt.shape)
            except ConvergenceError:
                fiber = None  # this muscle only: OpenSim's equilibrium below
        how = "nseca"
        if fiber is None:
            fiber, mt = self._opensim_equilibrium(coordinate, angles)[muscle]
            how = "opensim"
        out = (fiber, mt, how)
        if len(self._sweeps) >= _MAX_SWEEPS:  # a long session asking many motions: bounded
            self._sweeps.clear()
        self._sweeps[key] = out
        return out

    def describe(self, coordinate: str, a: float, b: float, n: int, how: str) -> str:
        motion = (f"{_motion_text(coordinate, a, b)} ({n} angles ≤ {MAX_STEP_DEG:g}° apart, "
                  f"other coordinates at their defaults), activation {SWEEP_ACTIVATION:g}")
        if how == "opensim":
            return f"OpenSim {self.version} equilibrium on {self.path.name}, {motion}"
        return (f"OpenSim {self.version} path lengths on {self.path.name} with nseca's "
                f"fiber equilibrium (nseca.muscle.Muscle.equilibrium), {motion}")


def _screen_index(n: int) -> np.ndarray:
    """Indices of the screening angles on a grid of ``n`` angles (both ends included)."""
    return np.unique(np.round(np.linspace(0, n - 1, min(SCREEN_ANGLES, n))).astype(int))


class _TableModel:
    """A built-in model's shipped sweep table (:data:`TABLES`)."""

    def __init__(self, name: str, path: Path) -> None:
        self.name = name
        self.path = path
        self.file = TABLES[name]
        doc = _read_table(name)
        self.version = str(doc["opensim_version"])
        self.muscles = tuple(doc["muscles"])
        self.coordinates: dict[str, _Coordinate] = {}
        self._grid: dict[str, np.ndarray] = {}
        self._fiber: dict[str, dict[str, np.ndarray]] = {}
        self._mt: dict[str, dict[str, np.ndarray]] = {}
        for c in doc["coordinates"]:
            rot = c["motion_type"] == "rotational"
            lo, hi = (float(v) for v in c["range_deg"]) if rot else (math.nan, math.nan)
            self.coordinates[c["name"]] = _Coordinate(c["name"], rot, lo, hi,
                                                      float(c["default"]), bool(c["locked"]))
            if "angle_deg" in c:
                g = c["angle_deg"]
                self._grid[c["name"]] = np.linspace(g["from"], g["to"], g["n"])
                self._fiber[c["name"]] = {m: np.asarray(v, dtype=float)
                                          for m, v in c["fiber_length"].items()}
                self._mt[c["name"]] = {m: np.asarray(v, dtype=float)
                                       for m, v in c["mt_length"].items()}

    def lengths(self, coordinate: str, angles: np.ndarray,
                muscle: str) -> tuple[np.ndarray, np.ndarray, str]:
        grid = self._grid[coordinate]
        return (np.interp(angles, grid, self._fiber[coordinate][muscle]),
                np.interp(angles, grid, self._mt[coordinate][muscle]), "table")

    def mt_changes(self, muscle: str) -> dict[str, float]:
        return {name: float(self._mt[name][muscle].max() - self._mt[name][muscle].min())
                for name, c in self.coordinates.items() if c.sweepable}

    def describe(self, coordinate: str, a: float, b: float, n: int, how: str) -> str:
        return (f"nseca's shipped OpenSim {self.version} table for {self.name} "
                f"({self.file}, 1° steps, interpolated), {_motion_text(coordinate, a, b)} "
                f"({n} angles, other coordinates at their defaults), activation "
                f"{SWEEP_ACTIVATION:g}")


def _table_path(name: str) -> Path:
    return Path(str(importlib.resources.files("nseca") / "data" / "models" / TABLES[name]))


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@functools.lru_cache(maxsize=4)
def _read_table(name: str) -> dict:
    """The shipped table of built-in model ``name``, checked against the packaged model."""
    path = _table_path(name)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise FileFormatError(str(path), "<file>", f"cannot be read as JSON ({exc})") from None
    try:
        if doc["format"] != TABLE_FORMAT:
            raise FileFormatError(str(path), "format", f"{doc['format']!r}, expected "
                                  f"{TABLE_FORMAT!r}")
        model = BUILTIN_MODELS[name]
        if doc["model_sha256"] != _sha256(model):
            raise FileFormatError(str(path), "model_sha256", f"the table was made from "
                                  f"another {model.name} than the packaged one: regenerate "
                                  "it with scripts/design_arm26_ranges.py --write")
        for c in doc["coordinates"]:
            if "angle_deg" in c:
                n = int(c["angle_deg"]["n"])
                for key in ("fiber_length", "mt_length"):
                    if set(c[key]) != set(doc["muscles"]) or any(
                            len(v) != n for v in c[key].values()):
                        raise FileFormatError(str(path), f"{c['name']}.{key}",
                                              f"{n} values for each of {doc['muscles']}")
    except (KeyError, TypeError) as exc:
        raise FileFormatError(str(path), "<table>", f"malformed ({exc!r})") from None
    return doc


@functools.lru_cache(maxsize=4)
def _table_model(name: str) -> _TableModel:
    return _TableModel(name, BUILTIN_MODELS[name])


@functools.lru_cache(maxsize=4)
def _live(path: str, name: str, mtime_ns: int, size: int) -> _LiveModel:
    return _LiveModel(Path(path), name)


def _builtin_name(path: Path) -> str | None:
    for name, p in BUILTIN_MODELS.items():
        try:
            if path == p or (path.is_file() and path.samefile(p)):
                return name
        except OSError:
            continue
    return None


def _model(osim: str | os.PathLike[str] | None) -> _LiveModel | _TableModel:
    """The model ``osim`` names (None: the built-in arm26), in OpenSim when it is installed,
    else its shipped table; DomainError for another model without OpenSim."""
    path = resolve_model("arm26" if osim is None else osim)
    if not path.is_file():
        raise FileFormatError(str(path), "<file>", "no such file" + missing_model_hint(path))
    builtin = _builtin_name(path)
    name = builtin or path.name
    from nseca.activation.opensim_so import opensim_available

    if opensim_available():
        st = path.stat()
        return _live(str(path.resolve()), name, st.st_mtime_ns, st.st_size)
    if builtin in TABLES:
        return _table_model(builtin)
    raise DomainError(
        f"the motion of {path.name} (the default fit range) needs OpenSim's Python API to "
        "sweep it, which is not installed: install it with pip install 'nseca[opensim]', "
        "or pass an explicit fit range (--range LO:HI)")


# -- the sweep ---------------------------------------------------------------------------

def coordinate_names(osim: str | os.PathLike[str] | None = None) -> tuple[str, ...]:
    """The coordinates of the model ``osim`` names (None: the built-in arm26), read from
    the model the sweeps use (OpenSim's, or the shipped table)."""
    return tuple(_model(osim).coordinates)


def _angle(fname: str, value: Any, c: _Coordinate) -> float:
    allowed = f"within {c.name}'s range [{c.lo_deg:g}, {c.hi_deg:g}] deg"
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ParameterError(fname, value, f"a number of degrees {allowed}", owner=_OWNER)
    v = float(value)
    if not (math.isfinite(v) and c.lo_deg - _RANGE_TOL_DEG <= v <= c.hi_deg + _RANGE_TOL_DEG):
        raise ParameterError(fname, value, allowed, owner=_OWNER)
    return v


def _coordinate(model, coordinate: Any) -> _Coordinate:
    names = list(model.coordinates)
    if not isinstance(coordinate, str) or coordinate not in model.coordinates:
        raise ParameterError("coordinate", coordinate,
                             f"a coordinate of {model.name}: {', '.join(names)}", owner=_OWNER)
    c = model.coordinates[coordinate]
    rotational = [n for n, k in model.coordinates.items() if k.sweepable]
    if not c.rotational:
        raise ParameterError("coordinate", coordinate, "a rotational coordinate (the sweep "
                             f"is in degrees; {coordinate} is translational); rotational "
                             f"ones of {model.name}: {', '.join(rotational) or 'none'}",
                             owner=_OWNER)
    if c.locked:
        raise ParameterError("coordinate", coordinate, f"an unlocked coordinate ({coordinate} "
                             f"is locked in {model.name}); unlocked rotational ones: "
                             f"{', '.join(rotational) or 'none'}", owner=_OWNER)
    return c


def _default_coordinate(model, muscle: str) -> tuple[_Coordinate, dict[str, float], str]:
    changes = model.mt_changes(muscle)
    if not changes:
        raise DomainError(f"{model.name} has no unlocked rotational coordinate to sweep for "
                          f"{muscle}; pass an explicit fit range (--range LO:HI)")
    best = max(changes, key=lambda n: changes[n])  # the first of equal ones, model order
    if changes[best] <= CROSSING_M:
        raise DomainError(f"{muscle} crosses no rotational coordinate of {model.name}: its "
                          "musculotendon length does not change over any coordinate's range; "
                          "pass an explicit fit range (--range LO:HI)")
    crossed = sorted((n for n in changes if changes[n] > CROSSING_M),
                     key=lambda n: -changes[n])
    listing = ", ".join(f"{n} {changes[n] * 1e3:.1f} mm" for n in crossed)
    note = (f" (default coordinate: largest musculotendon length change over the full "
            f"range; {muscle} crosses {listing})")
    return model.coordinates[best], changes, note


def sweep_muscle(muscle: str, osim: str | os.PathLike[str] | None = None,
                 coordinate: str | None = None, from_deg: float | None = None,
                 to_deg: float | None = None) -> MotionSweep:
    """``muscle``'s fiber and musculotendon lengths as ``coordinate`` of ``osim`` moves.

    ``osim``: an ``.osim`` path or a built-in model's name; None is the built-in arm26.
    ``coordinate``: a rotational coordinate of the model; None chooses the one whose
    full-range sweep changes the muscle's musculotendon length most (module docstring).
    ``from_deg``, ``to_deg``: the motion's ends, within the coordinate's range [deg];
    default the whole range. Every other coordinate stays at its default; every muscle
    is at activation 0.01. An unknown muscle or coordinate, a translational or locked
    coordinate or an angle outside the range raises
    :class:`~nseca.errors.ParameterError` naming the field (``muscle``, ``coordinate``,
    ``from_deg``, ``to_deg``) and what there is; a model other than a built-in one without
    OpenSim installed raises :class:`~nseca.errors.DomainError`.
    """
    model = _model(osim)
    if not isinstance(muscle, str) or muscle not in model.muscles:
        raise ParameterError("muscle", muscle,
                             f"a muscle of {model.name}: {', '.join(model.muscles)}",
                             owner=_OWNER)
    changes: dict[str, float] | None = None
    note = ""
    if coordinate is None:
        c, changes, note = _default_coordinate(model, muscle)
    else:
        c = _coordinate(model, coordinate)
    a = c.lo_deg if from_deg is None else _angle("from_deg", from_deg, c)
    b = c.hi_deg if to_deg is None else _angle("to_deg", to_deg, c)
    if a == b:
        raise ParameterError("to_deg", to_deg if to_deg is not None else b,
                             f"different from the start of the motion, {a:g} deg (within "
                             f"{c.name}'s range [{c.lo_deg:g}, {c.hi_deg:g}] deg)",
                             owner=_OWNER)
    angles = _grid(a, b)
    fiber, mt, how = model.lengths(c.name, angles, muscle)
    return MotionSweep(model=model.name, model_path=str(model.path), muscle=muscle,
                       coordinate=c.name, from_deg=a, to_deg=b, angle_deg=angles,
                       fiber_length=fiber, mt_length=mt,
                       source=model.describe(c.name, a, b, angles.size, how) + note,
                       default_coordinate=coordinate is None, length_changes=changes)


def tabulate(osim: str | os.PathLike[str] | None = None) -> dict:
    """The sweep table of a model (needs OpenSim): every muscle × every unlocked rotational
    coordinate over its full range in 1° steps, lengths rounded to 1e-9 m — the format of
    the shipped tables (:data:`TABLES`), without their provenance fields
    (``scripts/design_arm26_ranges.py`` adds those)."""
    from nseca.activation import opensim_so

    opensim_so.import_opensim()  # OpenSimUnavailableError when it is not installed
    model = _model(osim)
    assert isinstance(model, _LiveModel)
    coords = []
    for name, c in model.coordinates.items():
        entry: dict[str, Any] = {
            "name": name, "motion_type": "rotational" if c.rotational else "translational",
            "range_deg": [c.lo_deg, c.hi_deg] if c.rotational else None,
            "default": c.default, "locked": c.locked}
        if c.sweepable:
            grid = _full_grid(c)
            lengths = model._opensim_equilibrium(name, grid)
            entry["angle_deg"] = {"from": c.lo_deg, "to": c.hi_deg, "n": int(grid.size)}
            entry["fiber_length"] = {m: [round(float(v), 9) for v in lengths[m][0]]
                                     for m in model.muscles}
            entry["mt_length"] = {m: [round(float(v), 9) for v in lengths[m][1]]
                                  for m in model.muscles}
        coords.append(entry)
    return {"format": TABLE_FORMAT, "model": model.name, "model_file": model.path.name,
            "model_sha256": _sha256(model.path), "opensim_version": model.version,
            "activation": SWEEP_ACTIVATION, "max_step_deg": MAX_STEP_DEG,
            "muscles": list(model.muscles), "coordinates": coords}
