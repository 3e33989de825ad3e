"""Built-in activation profiles, and a profile for any muscle of any model (paper §5.4, Fig. 14).

The paper drives its virtual biceps long head with OpenSim's activation of the elbow
moving 0° → 90° → 0° in 4 s (§5.4, Fig. 14). nseca ships that motion's profile for every
muscle of OpenSim's arm26 model (:data:`BUILTIN_PROFILE_MUSCLES`), made by ONE OpenSim 4.6
Static Optimization (:func:`nseca.activation.opensim_so.generate_profiles`, script
``scripts/make_default_activation.py``) and stored as package data
(:data:`BUILTIN_PROFILE_FILES`), so :func:`default_profile` needs no OpenSim.
:func:`profile_for` gives the built-in profile when it is the one asked for and runs
Static Optimization (OpenSim needed) for anything else: another model, another muscle,
another motion.
"""

from __future__ import annotations

import functools
import os
from collections.abc import Mapping
from importlib import resources
from types import MappingProxyType

from nseca.activation.motion import JointMotion
from nseca.activation.opensim_so import (
    OpenSimUnavailableError,
    generate_profiles,
    import_opensim,
)
from nseca.activation.profile import ActivationProfile, load_profile
from nseca.errors import DomainError, FileFormatError, ParameterError
from nseca.muscle.osim import BUILTIN_MODELS, missing_model_hint, resolve_model

__all__ = [
    "BUILTIN_PROFILE_FILES",
    "BUILTIN_PROFILE_MODEL",
    "BUILTIN_PROFILE_MOTION",
    "BUILTIN_PROFILE_MUSCLES",
    "DEFAULT_PROFILE_MUSCLE",
    "default_profile",
    "profile_for",
]

#: The model the built-in profiles come from (a name of :data:`nseca.muscle.osim.BUILTIN_MODELS`).
BUILTIN_PROFILE_MODEL = "arm26"
#: The muscles with a built-in profile: every muscle of arm26, in the model's order.
BUILTIN_PROFILE_MUSCLES: tuple[str, ...] = ("TRIlong", "TRIlat", "TRImed", "BIClong",
                                            "BICshort", "BRA")
#: The muscle the paper emulates, and :func:`default_profile`'s default.
DEFAULT_PROFILE_MUSCLE = "BIClong"
#: The built-in profiles' motion (paper §5.4): elbow 0° → 90° → 0° in 4 s, minimum jerk,
#: sampled at 50 Hz; the shoulder at its default (0).
BUILTIN_PROFILE_MOTION = JointMotion(coordinate="r_elbow_flex", start_deg=0.0, end_deg=90.0,
                                     duration_s=4.0, round_trip=True, shape="minimum_jerk",
                                     rate_hz=50.0)
#: Muscle → its built-in profile, a CSV file relative to the ``nseca`` package.
BUILTIN_PROFILE_FILES: Mapping[str, str] = MappingProxyType({
    m: f"data/activation/{BUILTIN_PROFILE_MODEL}_{m}_elbow.csv" for m in BUILTIN_PROFILE_MUSCLES})


def _check_builtin_muscle(muscle: object, owner: str) -> str:
    if not isinstance(muscle, str) or muscle not in BUILTIN_PROFILE_MUSCLES:
        raise ParameterError("muscle", muscle, "the name of a muscle with a built-in profile "
                             f"(arm26: {', '.join(BUILTIN_PROFILE_MUSCLES)})", owner=owner)
    return muscle


@functools.lru_cache(maxsize=len(BUILTIN_PROFILE_MUSCLES))
def _builtin_profile(muscle: str) -> ActivationProfile:
    ref = resources.files("nseca").joinpath(*BUILTIN_PROFILE_FILES[muscle].split("/"))
    with resources.as_file(ref) as f:
        return load_profile(f, muscle=muscle)


def default_profile(muscle: str = DEFAULT_PROFILE_MUSCLE) -> ActivationProfile:
    """A built-in profile: ``muscle`` of arm26, elbow 0° → 90° → 0° in 4 s (§5.4, Fig. 14).

    ``muscle`` is one of :data:`BUILTIN_PROFILE_MUSCLES` (default BIClong, the paper's
    muscle); any other name raises :class:`~nseca.errors.ParameterError` (field
    ``muscle``) listing them. Made by OpenSim 4.6 Static Optimization on arm26
    (:data:`BUILTIN_PROFILE_MOTION`, shoulder at 0) with
    ``scripts/make_default_activation.py``; needs no OpenSim at run time. Each file is
    read once and cached (profiles are immutable).
    """
    return _builtin_profile(_check_builtin_muscle(muscle, "default_profile"))


def _is_builtin_model(osim: str | os.PathLike[str]) -> bool:
    """Whether ``osim`` is the built-in profiles' model: its name, the packaged file, or a
    byte-identical copy of it (Static Optimization is deterministic: same numbers)."""
    path = resolve_model(osim)
    if not path.is_file():
        raise FileFormatError(str(path), "file", "does not exist" + missing_model_hint(path))
    packaged = BUILTIN_MODELS[BUILTIN_PROFILE_MODEL]
    if path.resolve() == packaged.resolve():
        return True
    return (path.stat().st_size == packaged.stat().st_size
            and path.read_bytes() == packaged.read_bytes())


def profile_for(muscle: str, osim: str | os.PathLike[str] | None = None, *,
                coordinate: str = "r_elbow_flex", start_deg: float = 0.0,
                end_deg: float = 90.0, duration_s: float = 4.0,
                round_trip: bool = True) -> ActivationProfile:
    """The activation profile of ``muscle`` for a joint motion (paper §5.4, Fig. 14).

    ``muscle`` is the muscle's name in the model; ``osim`` an ``.osim`` file or a built-in
    model's name (``None``: the built-in arm26). The motion moves ``coordinate`` from
    ``start_deg`` to ``end_deg`` (and back with ``round_trip``) in ``duration_s``, minimum
    jerk, sampled at 50 Hz; the defaults are the paper's elbow 0° → 90° → 0° in 4 s.

    - arm26 (``None``, ``"arm26"``, the packaged file or an identical copy) with the
      built-in motion (:data:`BUILTIN_PROFILE_MOTION`) and one of
      :data:`BUILTIN_PROFILE_MUSCLES`: the built-in profile (:func:`default_profile`, no
      OpenSim needed).
    - arm26 with a name that is not one of its muscles:
      :class:`~nseca.errors.ParameterError` (field ``muscle``), without running anything.
    - anything else: OpenSim Static Optimization of that model's motion
      (:func:`nseca.activation.opensim_so.generate_profiles`), which checks the muscle and
      coordinate names and the angles against the coordinate's range
      (:class:`~nseca.errors.ParameterError` naming ``start_deg``/``end_deg``) before it
      runs. Without the ``opensim`` package this raises :class:`~nseca.errors.DomainError`:
      that activation needs OpenSim (``pip install 'nseca[opensim]'``) or an activation
      file (:func:`nseca.activation.load_profile`).

    A missing model file raises :class:`~nseca.errors.FileFormatError` in every case.
    """
    own = "profile_for"
    if not isinstance(muscle, str) or not muscle.strip():
        raise ParameterError("muscle", muscle, "a muscle name", owner=own)
    base = BUILTIN_PROFILE_MOTION
    motion = JointMotion(coordinate=coordinate, start_deg=start_deg, end_deg=end_deg,
                         duration_s=duration_s, round_trip=bool(round_trip), shape=base.shape,
                         rate_hz=base.rate_hz)
    model = BUILTIN_PROFILE_MODEL if osim is None else osim
    if _is_builtin_model(model):
        _check_builtin_muscle(muscle, own)
        if motion == base:
            return default_profile(muscle)
    try:
        import_opensim()
    except OpenSimUnavailableError as exc:
        name = resolve_model(model).name
        raise DomainError(
            f"profile_for: the activation of {muscle} on {name} ({motion.coordinate} "
            f"{motion.start_deg:g} -> {motion.end_deg:g}"
            + (f" -> {motion.start_deg:g}" if motion.round_trip else "")
            + f" deg in {motion.duration_s:g} s) is not built in and needs OpenSim's Static "
            "Optimization, which is not installed: pip install 'nseca[opensim]' — or give "
            "an activation file (.sto or .csv, nseca.activation.load_profile)") from exc
    gen = generate_profiles(model, [muscle], motion.coordinate, motion.start_deg,
                            motion.end_deg, motion.duration_s, round_trip=motion.round_trip,
                            shape=motion.shape, rate_hz=motion.rate_hz)
    return gen.profiles[muscle]
