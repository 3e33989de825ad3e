"""Activation from OpenSim: Static Optimization on a joint motion (paper §5.4, Fig. 14).

The paper gets the biceps long head's activation from OpenSim for the elbow moving
0° → 90° → 0° in 4 s. This module does the same with OpenSim's own tools (the optional
``opensim`` package, ``pip install nseca[opensim]``):

1. :func:`load_model` reads an ``.osim`` file (or a built-in model by name, ``"arm26"``)
   and fixes what OpenSim 4.6 rejects in older models (``minimum_activation`` and
   ``min_control`` of muscles below 0.01 are raised to 0.01), reporting each fix
   (:class:`ModelFix`).
2. :func:`run_static_optimization` runs an AnalyzeTool setup file with its
   StaticOptimization analysis in a temporary directory on the fixed model and reads the
   result files back with :mod:`nseca.io.sto`.
3. :func:`generate_profiles` builds a smooth motion of one coordinate
   (:class:`~nseca.activation.motion.JointMotion`; other coordinates at their defaults),
   writes it as a ``.mot``, writes an AnalyzeTool setup for it and runs step 2 once, which
   gives every muscle's activation; then, per frame, it sets OpenSim's state
   (coordinates, speeds, every muscle's Static Optimization activation), calls
   ``equilibrateMuscles`` once and reads each requested muscle's fiber and musculotendon
   lengths and velocities, so those numbers are OpenSim's own. :func:`generate_profile`
   is the same for one muscle.
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import tempfile
import time as _time
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType, ModuleType

import numpy as np

from nseca.activation.motion import JointMotion
from nseca.activation.profile import ActivationProfile
from nseca.errors import ConvergenceError, FileFormatError, NsecaError, ParameterError
from nseca.io.sto import StoTable, read_sto, write_sto
from nseca.muscle.osim import missing_model_hint, resolve_model

__all__ = [
    "OPENSIM_ACTIVATION_FLOOR",
    "GeneratedProfile",
    "GeneratedProfiles",
    "ModelFix",
    "OpenSimUnavailableError",
    "StaticOptimizationResult",
    "fix_activation_floor",
    "generate_profile",
    "generate_profiles",
    "import_opensim",
    "load_model",
    "run_static_optimization",
]

#: OpenSim 4.6's Thelen2003Muscle rejects minimum_activation below this (and SO needs
#: min_control ≥ the same floor).
OPENSIM_ACTIVATION_FLOOR = 0.01


class OpenSimUnavailableError(NsecaError, ImportError):
    """OpenSim's Python API is not installed."""


def import_opensim() -> ModuleType:
    """Import the ``opensim`` package or raise :class:`OpenSimUnavailableError`."""
    try:
        import opensim
    except ImportError as exc:
        raise OpenSimUnavailableError(
            "this needs OpenSim's Python API (the optional 'opensim' extra), which is not "
            f"installed ({exc}); install it with: pip install 'nseca[opensim]' — or use the "
            "built-in default profile / an existing .sto or .csv activation file") from exc
    return opensim


def opensim_available() -> bool:
    """Whether OpenSim's Python API imports (:func:`import_opensim` would succeed)."""
    try:
        import_opensim()
    except OpenSimUnavailableError:
        return False
    return True


@contextlib.contextmanager
def _quiet_opensim(osim: ModuleType, quiet: bool) -> Iterator[None]:
    """Silence OpenSim's logger (it prints to stdout) while the block runs.

    Quiet mode also removes OpenSim's file sink (``opensim.log`` in the working
    directory) for the rest of the process: nseca writes files only where it is asked to.
    Add it back with ``opensim.Logger.addFileSink()`` if wanted.
    """
    off = osim.Logger.Level_Off
    old = osim.Logger.getLevel()
    if not quiet or old == off:
        yield
        return
    osim.Logger.removeFileSink()
    osim.Logger.setLevel(off)
    try:
        yield
    finally:
        _restore_log_level(osim, old)


def _restore_log_level(osim: ModuleType, level: int) -> None:
    """Set OpenSim's log level without its "[info] Set log level to ..." line on stdout.

    The line goes through C stdio to file descriptor 1, so fd 1 points at /dev/null
    while the level is set and C stdio is flushed.
    """
    import ctypes
    import sys

    try:
        libc = ctypes.CDLL(None)
        sys.stdout.flush()
        saved = os.dup(1)
    except (OSError, AttributeError, ValueError):
        osim.Logger.setLevel(level)
        return
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            try:
                osim.Logger.setLevel(level)
                libc.fflush(None)
            finally:
                os.dup2(saved, 1)
    finally:
        os.close(saved)


@contextlib.contextmanager
def _work_dir(work_dir: str | os.PathLike[str] | None) -> Iterator[Path]:
    if work_dir is not None:
        p = Path(work_dir)
        p.mkdir(parents=True, exist_ok=True)
        yield p
        return
    tmp = Path(tempfile.mkdtemp(prefix="nseca-opensim-"))
    try:
        yield tmp
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


@dataclass(frozen=True)
class ModelFix:
    """One property changed so that OpenSim 4.6 accepts the model."""

    component: str
    property: str
    old: float
    new: float

    def __str__(self) -> str:
        return (f"{self.component}: {self.property} {self.old:g} -> {self.new:g} "
                "(OpenSim 4.6 requires >= 0.01)")

    def to_dict(self) -> dict:
        return {"component": self.component, "property": self.property,
                "old": self.old, "new": self.new}


def fix_activation_floor(model, floor: float = OPENSIM_ACTIVATION_FLOOR) -> tuple[ModelFix, ...]:
    """Raise every muscle's ``minimum_activation`` and ``min_control`` to ``floor``.

    ``model`` is an ``opensim.Model`` (loaded, not yet initialized). Non-muscle actuators
    (reserves, coordinate actuators) are left alone. Calls ``finalizeFromProperties``.
    Returns the fixes made.
    """
    osim = import_opensim()
    if not isinstance(floor, (int, float)) or not 0.01 <= floor < 1.0:
        raise ParameterError("activation_floor", floor, "in [0.01, 1)",
                             owner="fix_activation_floor")
    fixes: list[ModelFix] = []
    forces = model.updForceSet()
    for i in range(forces.getSize()):
        f = forces.get(i)
        muscle = osim.Muscle.safeDownCast(f)
        if muscle is None:
            continue
        path = f"/forceset/{f.getName()}"
        if f.hasProperty("minimum_activation"):
            prop = f.updPropertyByName("minimum_activation")
            old = osim.PropertyHelper.getValueDouble(prop)
            if old < floor:
                osim.PropertyHelper.setValueDouble(float(floor), prop)
                fixes.append(ModelFix(path, "minimum_activation", float(old), float(floor)))
        old = muscle.getMinControl()
        if old < floor:
            muscle.setMinControl(float(floor))
            fixes.append(ModelFix(path, "min_control", float(old), float(floor)))
    model.finalizeFromProperties()
    return tuple(fixes)


def load_model(path: str | os.PathLike[str], *, activation_floor: float =
               OPENSIM_ACTIVATION_FLOOR, quiet: bool = True):
    """Load an ``.osim`` model, apply :func:`fix_activation_floor`; ``(model, fixes)``.

    ``path`` is a file or the name of a model that ships with nseca (``"arm26"``; see
    :func:`nseca.muscle.osim.resolve_model`).
    """
    osim = import_opensim()
    p = resolve_model(path)
    if not p.is_file():
        raise FileFormatError(str(p), "file", "does not exist" + missing_model_hint(p))
    with _quiet_opensim(osim, quiet):
        try:
            model = osim.Model(str(p))
        except Exception as exc:  # OpenSim raises RuntimeError with its own message
            raise FileFormatError(str(p), "model", f"OpenSim cannot read it: {exc}") from None
        try:
            fixes = fix_activation_floor(model, activation_floor)
        except NsecaError:
            raise
        except Exception as exc:
            raise FileFormatError(str(p), "model", f"OpenSim rejects it: {exc}") from None
    return model, fixes


@dataclass(frozen=True)
class StaticOptimizationResult:
    """What OpenSim's Static Optimization computed.

    Attributes:
        time: frame times [s] (as OpenSim wrote them).
        muscles: actuator names, the columns of ``activation`` and ``force``.
        activation: ``(n_frames, n_muscles)`` activations [-].
        force: ``(n_frames, n_muscles)`` actuator forces [N].
        fixes: what was changed in the model so OpenSim 4.6 accepts it.
        elapsed_s: wall time of the OpenSim run (setup, model load and analysis) [s].
        setup_file: the setup file that was run (the user's, before path rewriting).
    """

    time: np.ndarray
    muscles: tuple[str, ...]
    activation: np.ndarray
    force: np.ndarray
    fixes: tuple[ModelFix, ...]
    elapsed_s: float
    setup_file: str

    def activation_of(self, muscle: str) -> np.ndarray:
        """One muscle's activation over ``time``."""
        if muscle not in self.muscles:
            raise ParameterError("muscle", muscle, f"one of {list(self.muscles)}",
                                 owner="StaticOptimizationResult")
        return self.activation[:, self.muscles.index(muscle)]

    def to_dict(self) -> dict:
        return {"setup_file": self.setup_file, "elapsed_s": self.elapsed_s,
                "fixes": list(self.fixes), "time": self.time,
                "activation": {m: self.activation[:, i] for i, m in enumerate(self.muscles)},
                "force": {m: self.force[:, i] for i, m in enumerate(self.muscles)}}


def _resolve(name: str, base: Path) -> str:
    name = name.strip()
    if not name or name.lower() == "unassigned":
        return ""
    p = Path(name)
    return str(p if p.is_absolute() else (base / p).resolve())


def run_static_optimization(setup_file: str | os.PathLike[str], *,
                            activation_floor: float = OPENSIM_ACTIVATION_FLOOR,
                            work_dir: str | os.PathLike[str] | None = None,
                            quiet: bool = True) -> StaticOptimizationResult:
    """Run an OpenSim AnalyzeTool setup (with a StaticOptimization analysis).

    The model named in the setup is loaded, fixed (:func:`fix_activation_floor`) and
    written to a temporary directory (``work_dir`` if given), with a copy of the setup
    whose paths are made absolute and whose results directory is in that temporary
    directory; nothing is written beside the inputs. The ``*_activation.sto`` and
    ``*_force.sto`` results are read with :func:`nseca.io.sto.read_sto`.
    """
    osim = import_opensim()
    setup = Path(setup_file).resolve()
    if not setup.is_file():
        raise FileFormatError(str(setup_file), "file", "does not exist")
    base = setup.parent
    t0 = _time.perf_counter()
    with _quiet_opensim(osim, quiet), _work_dir(work_dir) as tmp:
        try:
            tool = osim.AnalyzeTool(str(setup), False)
        except Exception as exc:
            raise FileFormatError(str(setup), "AnalyzeTool",
                                  f"OpenSim cannot read the setup: {exc}") from None
        model_file = _resolve(tool.getModelFilename(), base)
        if not model_file:
            raise FileFormatError(str(setup), "model_file", "is empty")
        coords = _resolve(tool.getCoordinatesFileName(), base)
        states = _resolve(tool.getStatesFileName(), base)
        if not coords and not states:
            raise FileFormatError(str(setup), "coordinates_file",
                                  "is empty (and so is states_file): nothing to analyze")
        for name, getter, setter in (
                ("coordinates_file", tool.getCoordinatesFileName, tool.setCoordinatesFileName),
                ("states_file", tool.getStatesFileName, tool.setStatesFileName),
                ("speeds_file", tool.getSpeedsFileName, tool.setSpeedsFileName),
                ("external_loads_file", tool.getExternalLoadsFileName,
                 tool.setExternalLoadsFileName)):
            resolved = _resolve(getter(), base)
            if resolved and not Path(resolved).is_file():
                raise FileFormatError(str(setup), name, f"{resolved} does not exist")
            setter(resolved)
        if not any(tool.getAnalysisSet().get(i).getConcreteClassName() == "StaticOptimization"
                   for i in range(tool.getAnalysisSet().getSize())):
            raise FileFormatError(str(setup), "AnalysisSet", "has no StaticOptimization")
        model, fixes = load_model(model_file, activation_floor=activation_floor, quiet=quiet)
        fixed_model = tmp / "model_fixed.osim"
        model.printToXML(str(fixed_model))
        results = tmp / "results"
        tool.setModelFilename(str(fixed_model))
        tool.setResultsDir(str(results))
        run_setup = tmp / "setup_fixed.xml"
        tool.printToXML(str(run_setup))
        try:
            runner = osim.AnalyzeTool(str(run_setup), True)
            ok = runner.run()
        except Exception as exc:
            raise ConvergenceError(f"OpenSim Static Optimization failed for {setup}: "
                                   f"{exc}") from None
        if not ok:
            raise ConvergenceError(f"OpenSim Static Optimization did not finish for {setup}")
        act_files = sorted(results.glob("*_activation.sto"))
        force_files = sorted(results.glob("*_force.sto"))
        if not act_files:
            raise ConvergenceError(f"OpenSim Static Optimization wrote no activation file "
                                   f"for {setup}")
        act = read_sto(act_files[0])
        force: StoTable | None = read_sto(force_files[0]) if force_files else None
    elapsed = _time.perf_counter() - t0
    muscles = act.labels
    fdata = np.full((act.data.shape[0], len(muscles)), np.nan)
    if force is not None and force.data.shape[0] == act.data.shape[0]:
        for i, m in enumerate(muscles):
            if m in force.labels:
                fdata[:, i] = force.column(m)
    adata = act.data[:, 1:].copy()
    for a in (adata, fdata):
        a.setflags(write=False)
    return StaticOptimizationResult(time=act.time.copy(), muscles=tuple(muscles),
                                    activation=adata, force=fdata, fixes=fixes,
                                    elapsed_s=elapsed, setup_file=str(setup_file))


@dataclass(frozen=True)
class GeneratedProfile:
    """The result of :func:`generate_profile`: one muscle.

    Attributes:
        profile: the muscle's activation, lengths and velocities along the motion.
        motion: the joint motion that was analysed.
        static_optimization: the full Static Optimization result (every muscle).
        fixes: what was changed in the model so OpenSim 4.6 accepts it.
        so_elapsed_s: wall time of Static Optimization [s].
        equilibrium_elapsed_s: wall time of the per-frame muscle equilibria [s].
        elapsed_s: total wall time [s].
    """

    profile: ActivationProfile
    motion: JointMotion
    static_optimization: StaticOptimizationResult
    fixes: tuple[ModelFix, ...]
    so_elapsed_s: float
    equilibrium_elapsed_s: float
    elapsed_s: float

    def to_dict(self) -> dict:
        return {"summary": self.profile.summary(), "motion": self.motion,
                "fixes": list(self.fixes), "so_elapsed_s": self.so_elapsed_s,
                "equilibrium_elapsed_s": self.equilibrium_elapsed_s,
                "elapsed_s": self.elapsed_s}


@dataclass(frozen=True)
class GeneratedProfiles:
    """The result of :func:`generate_profiles`: several muscles from one Static Optimization.

    Attributes:
        profiles: muscle name → its profile, in the order requested (read-only mapping).
        motion, static_optimization, fixes, so_elapsed_s, equilibrium_elapsed_s,
        elapsed_s: as in :class:`GeneratedProfile`, shared by every profile (one Static
        Optimization run, one muscle equilibrium per frame).
    """

    profiles: Mapping[str, ActivationProfile]
    motion: JointMotion
    static_optimization: StaticOptimizationResult
    fixes: tuple[ModelFix, ...]
    so_elapsed_s: float
    equilibrium_elapsed_s: float
    elapsed_s: float

    @property
    def muscles(self) -> tuple[str, ...]:
        """The muscles of :attr:`profiles`, in order."""
        return tuple(self.profiles)

    def one(self, muscle: str) -> GeneratedProfile:
        """One muscle's result as a :class:`GeneratedProfile` (same run, same timings)."""
        if muscle not in self.profiles:
            raise ParameterError("muscle", muscle, f"one of {list(self.profiles)}",
                                 owner="GeneratedProfiles")
        return GeneratedProfile(profile=self.profiles[muscle], motion=self.motion,
                                static_optimization=self.static_optimization,
                                fixes=self.fixes, so_elapsed_s=self.so_elapsed_s,
                                equilibrium_elapsed_s=self.equilibrium_elapsed_s,
                                elapsed_s=self.elapsed_s)

    def to_dict(self) -> dict:
        return {"summaries": {m: p.summary() for m, p in self.profiles.items()},
                "motion": self.motion, "fixes": list(self.fixes),
                "so_elapsed_s": self.so_elapsed_s,
                "equilibrium_elapsed_s": self.equilibrium_elapsed_s,
                "elapsed_s": self.elapsed_s}


#: Per-frame quantities read from OpenSim's muscle state after ``equilibrateMuscles``:
#: ActivationProfile field → the ``opensim.Muscle`` getter.
_STATE_GETTERS = {"fiber_length": "getFiberLength", "mt_length": "getLength",
                  "fiber_velocity": "getFiberVelocity", "mt_velocity": "getLengtheningSpeed"}


def _requested_muscles(muscles: Sequence[str] | str | None, available: list[str],
                       model_name: str, own: str) -> tuple[str, ...]:
    """The requested muscle names (``None``: all of ``available``), checked, in order."""
    if muscles is None:
        wanted: tuple[str, ...] = tuple(available)
    else:
        names = [muscles] if isinstance(muscles, str) else list(muscles)
        if not names:
            raise ParameterError("muscles", muscles, "None (every muscle) or at least one "
                                 "muscle name", owner=own)
        wanted = tuple(dict.fromkeys(names))  # duplicates once, order kept
    for m in wanted:
        if m not in available:
            raise ParameterError("muscle", m, f"a muscle of {model_name}: {available}",
                                 owner=own)
    if not wanted:
        raise ParameterError("model", model_name, "a model with at least one muscle",
                             owner=own)
    return wanted


def _check_driven_coordinate(osim: ModuleType, coords: list, motion: JointMotion,
                             model_name: str, own: str) -> None:
    """Check the coordinate ``motion`` moves: it exists, rotates, the angles fit its range."""
    coordinate = motion.coordinate
    names = [c.getName() for c in coords]
    if coordinate not in names:
        raise ParameterError("coordinate", coordinate,
                             f"a coordinate of {model_name}: {names}", owner=own)
    driven = coords[names.index(coordinate)]
    if driven.getMotionType() != osim.Coordinate.Rotational:
        raise ParameterError("coordinate", coordinate, "a rotational coordinate (angles in "
                             "degrees)", owner=own)
    lo, hi = math.degrees(driven.getRangeMin()), math.degrees(driven.getRangeMax())
    for fname, v in (("start_deg", motion.start_deg), ("end_deg", motion.end_deg)):
        if not lo - 1e-9 <= v <= hi + 1e-9:
            raise ParameterError(fname, v, f"within {coordinate}'s range [{lo:.6g}, {hi:.6g}] "
                                 "deg", owner=own)


def _static_optimization_on_motion(osim: ModuleType, model_path: Path, coords: list,
                                   motion: JointMotion, t: np.ndarray, q_deg: np.ndarray, *,
                                   activation_floor: float,
                                   work_dir: str | os.PathLike[str] | None,
                                   quiet: bool) -> StaticOptimizationResult:
    """Write ``motion`` as a ``.mot`` (every other coordinate at its default) and an
    AnalyzeTool setup for it, and run :func:`run_static_optimization` on them."""
    # Motion file: every coordinate, rotational ones in degrees (inDegrees=yes).
    cols, labels = [t], ["time"]
    for c in coords:
        labels.append(c.getName())
        if c.getName() == motion.coordinate:
            cols.append(q_deg)
            continue
        d = c.getDefaultValue()
        rot = c.getMotionType() == osim.Coordinate.Rotational
        cols.append(np.full_like(t, math.degrees(d) if rot else d))
    with _work_dir(work_dir) as tmp, _quiet_opensim(osim, quiet):
        mot = write_sto(tmp / "motion.mot", labels, np.column_stack(cols),
                        name="nseca joint motion", in_degrees=True)
        tool = osim.AnalyzeTool()
        tool.setName("nseca")
        tool.setModelFilename(str(model_path))
        tool.setCoordinatesFileName(str(mot))
        tool.setLowpassCutoffFrequency(-1.0)  # the motion is smooth: no filtering
        tool.setInitialTime(float(t[0]))
        tool.setFinalTime(float(t[-1]))
        tool.setResultsDir(str(tmp / "results"))
        so = osim.StaticOptimization()
        so.setName("StaticOptimization")
        so.setStartTime(float(t[0]))
        so.setEndTime(float(t[-1]))
        so.setStepInterval(1)
        so.setInDegrees(True)
        so.setUseModelForceSet(True)
        so.setActivationExponent(2.0)
        so.setUseMusclePhysiology(True)
        tool.getAnalysisSet().cloneAndAppend(so)
        setup = tmp / "setup_static_optimization.xml"
        tool.printToXML(str(setup))
        return run_static_optimization(setup, activation_floor=activation_floor,
                                       work_dir=tmp / "so", quiet=quiet)


def _equilibrium_states(osim: ModuleType, osim_model, coords: list, motion: JointMotion,
                        t: np.ndarray, q_deg: np.ndarray, qd_deg: np.ndarray,
                        acts: Mapping[str, np.ndarray], muscles: tuple[str, ...], *,
                        model_name: str, quiet: bool,
                        progress) -> dict[str, dict[str, np.ndarray]]:
    """Per frame: OpenSim's state at the motion's coordinates and speeds and every muscle
    at its activation in ``acts``, ``equilibrateMuscles``, then each of ``muscles``'
    fiber and musculotendon lengths and velocities (:data:`_STATE_GETTERS`)."""
    n = t.shape[0]
    out = {m: {k: np.empty(n) for k in _STATE_GETTERS} for m in muscles}
    q_rad = np.radians(q_deg)
    qd_rad = np.radians(qd_deg)
    with _quiet_opensim(osim, quiet):
        state = osim_model.initSystem()
        forces = osim_model.getForceSet()
        driven = {m: osim.Muscle.safeDownCast(forces.get(m)) for m in acts}
        readers = [(out[m], [(k, getattr(driven[m], g)) for k, g in _STATE_GETTERS.items()])
                   for m in muscles]
        defaults = [c.getDefaultValue() for c in coords]
        frames = range(n) if progress is None else progress(range(n), total=n,
                                                             desc="muscle equilibrium")
        k = 0
        try:
            for k in frames:
                for c, d in zip(coords, defaults, strict=True):
                    if c.getName() == motion.coordinate:
                        c.setValue(state, float(q_rad[k]), False)
                        c.setSpeedValue(state, float(qd_rad[k]))
                    else:
                        c.setValue(state, float(d), False)
                        c.setSpeedValue(state, 0.0)
                for m, obj in driven.items():
                    obj.setActivation(state, float(acts[m][k]))
                osim_model.equilibrateMuscles(state)
                osim_model.realizeVelocity(state)
                for arrays, getters in readers:
                    for key, get in getters:
                        arrays[key][k] = get(state)
        except Exception as exc:
            raise ConvergenceError(f"OpenSim muscle equilibrium failed on {model_name} at "
                                   f"t = {t[k]:.6g} s ({motion.coordinate} = {q_deg[k]:.6g} "
                                   f"deg): {exc}") from None
    return out


def generate_profiles(model: str | os.PathLike[str], muscles: Sequence[str] | str | None,
                      coordinate: str, start_deg: float, end_deg: float, duration_s: float, *,
                      round_trip: bool = False, shape: str = "minimum_jerk",
                      rate_hz: float = 50.0,
                      activation_floor: float = OPENSIM_ACTIVATION_FLOOR,
                      work_dir: str | os.PathLike[str] | None = None,
                      quiet: bool = True, progress=None) -> GeneratedProfiles:
    """Several muscles' activations and lengths from ONE Static Optimization on a motion.

    ``model`` is an ``.osim`` file or a built-in model's name (``"arm26"``;
    :func:`nseca.muscle.osim.resolve_model`); ``muscles`` names the muscles wanted
    (``None``: every muscle of the model, in the model's order; a single name is one
    muscle); ``coordinate`` (rotational) moves from ``start_deg`` to ``end_deg`` (and back
    with ``round_trip``) over ``duration_s`` with a smooth ``shape`` sampled at
    ``rate_hz``; every other coordinate stays at its default value. Static Optimization
    (activation exponent 2, muscle physiology on, the model's force set) gives every
    muscle's activation at once; then, per frame, one OpenSim ``equilibrateMuscles`` with
    every muscle at its SO activation gives each requested muscle's fiber and
    musculotendon lengths and velocities. Inputs are checked (muscle and coordinate
    names, the angles against the coordinate's range) before anything runs.
    ``progress`` optionally wraps the frame loop (e.g. :func:`nseca.cli.common.progress`).
    """
    own = "generate_profiles"
    motion = JointMotion(coordinate=coordinate, start_deg=float(start_deg),
                         end_deg=float(end_deg), duration_s=float(duration_s),
                         round_trip=bool(round_trip), shape=shape, rate_hz=float(rate_hz))
    osim = import_opensim()
    t_start = _time.perf_counter()
    model_path = resolve_model(model).resolve()
    osim_model, fixes = load_model(model_path, activation_floor=activation_floor, quiet=quiet)
    forces = osim_model.getForceSet()
    available = [forces.get(i).getName() for i in range(forces.getSize())
                 if osim.Muscle.safeDownCast(forces.get(i)) is not None]
    wanted = _requested_muscles(muscles, available, model_path.name, own)
    cs = osim_model.getCoordinateSet()
    coords = [cs.get(i) for i in range(cs.getSize())]
    _check_driven_coordinate(osim, coords, motion, model_path.name, own)

    t, q_deg, qd_deg = motion.sample()
    so_res = _static_optimization_on_motion(osim, model_path, coords, motion, t, q_deg,
                                            activation_floor=activation_floor,
                                            work_dir=work_dir, quiet=quiet)
    # Static Optimization's frames sit at the motion's times (OpenSim shifts them by
    # ~1e-7 s); interpolate onto the motion's grid.
    st = so_res.time
    tol = 1e-4 * motion.duration_s
    if st[0] > t[0] + tol or st[-1] < t[-1] - tol:
        raise ConvergenceError(f"Static Optimization covered {st[0]:.6g}–{st[-1]:.6g} s, "
                               f"not the whole motion 0–{t[-1]:.6g} s")
    acts = {m: np.clip(np.interp(t, st, so_res.activation_of(m)), 0.0, 1.0)
            for m in so_res.muscles if m in available}
    missing = [m for m in wanted if m not in acts]
    if missing:
        raise ConvergenceError(f"Static Optimization result has no column for "
                               f"{', '.join(missing)}")

    t_eq = _time.perf_counter()
    states = _equilibrium_states(osim, osim_model, coords, motion, t, q_deg, qd_deg, acts,
                                 wanted, model_name=model_path.name, quiet=quiet,
                                 progress=progress)
    t_done = _time.perf_counter()

    version = getattr(osim, "__version__", "?")
    direction = f"{start_deg:g} -> {end_deg:g}" + (f" -> {start_deg:g}" if round_trip else "")
    source = (f"OpenSim {version} Static Optimization on {model_path.name}, {coordinate} "
              f"{direction} deg in {duration_s:g} s ({shape.replace('_', ' ')}, "
              f"{rate_hz:g} Hz), other coordinates at their defaults")
    notes = (
        *(str(f) for f in fixes),
        "activation: Static Optimization (activation exponent 2, muscle physiology on, "
        "model force set only)",
        "lengths and velocities: OpenSim equilibrateMuscles at the SO activation per frame",
    )
    profiles = {m: ActivationProfile(time=t, activation=acts[m], muscle=m, coordinate=q_deg,
                                     coordinate_name=coordinate, source=source, notes=notes,
                                     **states[m])
                for m in wanted}
    return GeneratedProfiles(profiles=MappingProxyType(profiles), motion=motion,
                             static_optimization=so_res, fixes=fixes,
                             so_elapsed_s=so_res.elapsed_s,
                             equilibrium_elapsed_s=t_done - t_eq,
                             elapsed_s=t_done - t_start)


def generate_profile(model: str | os.PathLike[str], muscle: str, coordinate: str,
                     start_deg: float, end_deg: float, duration_s: float, *,
                     round_trip: bool = False, shape: str = "minimum_jerk",
                     rate_hz: float = 50.0,
                     activation_floor: float = OPENSIM_ACTIVATION_FLOOR,
                     work_dir: str | os.PathLike[str] | None = None,
                     quiet: bool = True, progress=None) -> GeneratedProfile:
    """One muscle's activation and lengths from OpenSim Static Optimization on a motion.

    :func:`generate_profiles` for the single muscle ``muscle`` (same arguments, same
    checks, same numbers); see there.
    """
    if not isinstance(muscle, str):
        raise ParameterError("muscle", muscle, "a muscle name", owner="generate_profile")
    gen = generate_profiles(model, [muscle], coordinate, start_deg, end_deg, duration_s,
                            round_trip=round_trip, shape=shape, rate_hz=rate_hz,
                            activation_floor=activation_floor, work_dir=work_dir,
                            quiet=quiet, progress=progress)
    return gen.one(muscle)
