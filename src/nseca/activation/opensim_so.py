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
3. :func:`generate_profile` builds a smooth motion of one coordinate
   (:class:`~nseca.activation.motion.JointMotion`; other coordinates at their defaults),
   writes it as a ``.mot``, writes an AnalyzeTool setup for it and runs step 2; then, per
   frame, it sets OpenSim's state (coordinates, speeds, the Static Optimization
   activations), calls ``equilibrateMuscles`` and reads the muscle's fiber and
   musculotendon lengths and velocities, so those numbers are OpenSim's own.
"""

from __future__ import annotations

import contextlib
import math
import os
import shutil
import tempfile
import time as _time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import numpy as np

from nseca.activation.motion import JointMotion
from nseca.activation.profile import ActivationProfile
from nseca.errors import ConvergenceError, FileFormatError, NsecaError, ParameterError
from nseca.io.sto import StoTable, read_sto, write_sto
from nseca.muscle.osim import missing_model_hint, resolve_model

__all__ = [
    "OPENSIM_ACTIVATION_FLOOR",
    "GeneratedProfile",
    "ModelFix",
    "OpenSimUnavailableError",
    "StaticOptimizationResult",
    "fix_activation_floor",
    "generate_profile",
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
    """The result of :func:`generate_profile`.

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


def generate_profile(model: str | os.PathLike[str], muscle: str, coordinate: str,
                     start_deg: float, end_deg: float, duration_s: float, *,
                     round_trip: bool = False, shape: str = "minimum_jerk",
                     rate_hz: float = 50.0,
                     activation_floor: float = OPENSIM_ACTIVATION_FLOOR,
                     work_dir: str | os.PathLike[str] | None = None,
                     quiet: bool = True, progress=None) -> GeneratedProfile:
    """A muscle's activation and lengths from OpenSim Static Optimization on a motion.

    ``model`` is an ``.osim`` file or a built-in model's name (``"arm26"``;
    :func:`nseca.muscle.osim.resolve_model`); ``coordinate`` (rotational) moves from ``start_deg``
    to ``end_deg`` (and back with ``round_trip``) over ``duration_s`` with a smooth
    ``shape`` sampled at ``rate_hz``; every other coordinate stays at its default value.
    Static Optimization (activation exponent 2, muscle physiology on, the model's force
    set) gives the activations; then, per frame, OpenSim's own ``equilibrateMuscles``
    at that activation gives the fiber and musculotendon lengths and velocities.
    ``progress`` optionally wraps the frame loop (e.g. :func:`nseca.cli.common.progress`).
    """
    motion = JointMotion(coordinate=coordinate, start_deg=float(start_deg),
                         end_deg=float(end_deg), duration_s=float(duration_s),
                         round_trip=bool(round_trip), shape=shape, rate_hz=float(rate_hz))
    osim = import_opensim()
    t_start = _time.perf_counter()
    model_path = resolve_model(model).resolve()
    osim_model, fixes = load_model(model_path, activation_floor=activation_floor, quiet=quiet)
    own = "generate_profile"
    forces = osim_model.getForceSet()
    muscles = [forces.get(i).getName() for i in range(forces.getSize())
               if osim.Muscle.safeDownCast(forces.get(i)) is not None]
    if muscle not in muscles:
        raise ParameterError("muscle", muscle, f"a muscle of {model_path.name}: {muscles}",
                             owner=own)
    cs = osim_model.getCoordinateSet()
    coords = [cs.get(i) for i in range(cs.getSize())]
    names = [c.getName() for c in coords]
    if coordinate not in names:
        raise ParameterError("coordinate", coordinate,
                             f"a coordinate of {model_path.name}: {names}", owner=own)
    driven = coords[names.index(coordinate)]
    if driven.getMotionType() != osim.Coordinate.Rotational:
        raise ParameterError("coordinate", coordinate, "a rotational coordinate (angles in "
                             "degrees)", owner=own)
    lo, hi = math.degrees(driven.getRangeMin()), math.degrees(driven.getRangeMax())
    for fname, v in (("start_deg", start_deg), ("end_deg", end_deg)):
        if not lo - 1e-9 <= v <= hi + 1e-9:
            raise ParameterError(fname, v, f"within {coordinate}'s range [{lo:.6g}, {hi:.6g}] "
                                 "deg", owner=own)

    t, q_deg, qd_deg = motion.sample()
    # Motion file: every coordinate, rotational ones in degrees (inDegrees=yes).
    cols, labels = [t], ["time"]
    defaults = []
    for c in coords:
        rot = c.getMotionType() == osim.Coordinate.Rotational
        d = c.getDefaultValue()
        defaults.append(d)
        labels.append(c.getName())
        cols.append(q_deg if c is driven or c.getName() == coordinate
                    else np.full_like(t, math.degrees(d) if rot else d))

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
        so_res = run_static_optimization(setup, activation_floor=activation_floor,
                                         work_dir=tmp / "so", quiet=quiet)

    # Static Optimization's frames sit at the motion's times (OpenSim shifts them by
    # ~1e-7 s); interpolate onto the motion's grid.
    st = so_res.time
    tol = 1e-4 * motion.duration_s
    if st[0] > t[0] + tol or st[-1] < t[-1] - tol:
        raise ConvergenceError(f"Static Optimization covered {st[0]:.6g}–{st[-1]:.6g} s, "
                               f"not the whole motion 0–{t[-1]:.6g} s")
    acts = {m: np.clip(np.interp(t, st, so_res.activation_of(m)), 0.0, 1.0)
            for m in so_res.muscles if m in muscles}
    if muscle not in acts:
        raise ConvergenceError(f"Static Optimization result has no column for {muscle}")

    t_eq = _time.perf_counter()
    n = t.shape[0]
    out = {k: np.empty(n) for k in ("fiber_length", "mt_length", "fiber_velocity",
                                    "mt_velocity")}
    q_rad = np.radians(q_deg)
    qd_rad = np.radians(qd_deg)
    with _quiet_opensim(osim, quiet):
        state = osim_model.initSystem()
        m_obj = osim.Muscle.safeDownCast(osim_model.getForceSet().get(muscle))
        others = {m: osim.Muscle.safeDownCast(osim_model.getForceSet().get(m)) for m in acts}
        frames = range(n) if progress is None else progress(range(n), total=n,
                                                             desc="muscle equilibrium")
        try:
            for k in frames:
                for c, d in zip(coords, defaults, strict=True):
                    if c.getName() == coordinate:
                        c.setValue(state, float(q_rad[k]), False)
                        c.setSpeedValue(state, float(qd_rad[k]))
                    else:
                        c.setValue(state, float(d), False)
                        c.setSpeedValue(state, 0.0)
                for m, obj in others.items():
                    obj.setActivation(state, float(acts[m][k]))
                osim_model.equilibrateMuscles(state)
                osim_model.realizeVelocity(state)
                out["fiber_length"][k] = m_obj.getFiberLength(state)
                out["mt_length"][k] = m_obj.getLength(state)
                out["fiber_velocity"][k] = m_obj.getFiberVelocity(state)
                out["mt_velocity"][k] = m_obj.getLengtheningSpeed(state)
        except Exception as exc:
            raise ConvergenceError(f"OpenSim muscle equilibrium failed for {muscle} at "
                                   f"t = {t[k]:.6g} s ({coordinate} = {q_deg[k]:.6g} deg): "
                                   f"{exc}") from None
    t_done = _time.perf_counter()

    version = getattr(osim, "__version__", "?")
    direction = f"{start_deg:g} -> {end_deg:g}" + (f" -> {start_deg:g}" if round_trip else "")
    profile = ActivationProfile(
        time=t, activation=acts[muscle], muscle=muscle, coordinate=q_deg,
        coordinate_name=coordinate, source=(
            f"OpenSim {version} Static Optimization on {model_path.name}, {coordinate} "
            f"{direction} deg in {duration_s:g} s ({shape.replace('_', ' ')}, "
            f"{rate_hz:g} Hz), other coordinates at their defaults"),
        notes=(
            *(str(f) for f in fixes),
            "activation: Static Optimization (activation exponent 2, muscle physiology on, "
            "model force set only)",
            "lengths and velocities: OpenSim equilibrateMuscles at the SO activation per frame",
        ),
        **out)
    return GeneratedProfile(profile=profile, motion=motion, static_optimization=so_res,
                            fixes=fixes, so_elapsed_s=so_res.elapsed_s,
                            equilibrium_elapsed_s=t_done - t_eq,
                            elapsed_s=t_done - t_start)
