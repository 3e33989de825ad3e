"""Activation inputs for the virtual muscle (paper §5.4, Fig. 14).

:class:`ActivationProfile` holds one muscle's activation φ(t) and, when known, its fiber
and musculotendon lengths and velocities. Sources: the built-in :func:`default_profile`
(any arm26 muscle of :data:`BUILTIN_PROFILE_MUSCLES`, elbow 0° → 90° → 0° in 4 s, from
one OpenSim 4.6 Static Optimization on arm26; no OpenSim needed at run time),
:func:`load_profile` (CSV or an OpenSim ``.sto``), and :func:`generate_profiles` /
:func:`generate_profile` / :func:`run_static_optimization` (OpenSim, optional extra
``pip install nseca[opensim]``). :func:`profile_for` picks: the built-in profile when it
is the one asked for, else Static Optimization of the given model and motion.
:func:`validate_stroke` checks a length trajectory against an actuator's stroke before
anything runs.
"""

from nseca.activation.builtin import (
    BUILTIN_PROFILE_FILES,
    BUILTIN_PROFILE_MODEL,
    BUILTIN_PROFILE_MOTION,
    BUILTIN_PROFILE_MUSCLES,
    DEFAULT_PROFILE_MUSCLE,
    default_profile,
    profile_for,
)
from nseca.activation.motion import SHAPES, JointMotion, shape_profile
from nseca.activation.opensim_so import (
    OPENSIM_ACTIVATION_FLOOR,
    GeneratedProfile,
    GeneratedProfiles,
    ModelFix,
    OpenSimUnavailableError,
    StaticOptimizationResult,
    fix_activation_floor,
    generate_profile,
    generate_profiles,
    import_opensim,
    load_model,
    run_static_optimization,
)
from nseca.activation.profile import (
    CSV_COLUMNS,
    ActivationProfile,
    StrokeCheck,
    load_profile,
    validate_stroke,
)

__all__ = [
    "BUILTIN_PROFILE_FILES",
    "BUILTIN_PROFILE_MODEL",
    "BUILTIN_PROFILE_MOTION",
    "BUILTIN_PROFILE_MUSCLES",
    "CSV_COLUMNS",
    "DEFAULT_PROFILE_MUSCLE",
    "OPENSIM_ACTIVATION_FLOOR",
    "SHAPES",
    "ActivationProfile",
    "GeneratedProfile",
    "GeneratedProfiles",
    "JointMotion",
    "ModelFix",
    "OpenSimUnavailableError",
    "StaticOptimizationResult",
    "StrokeCheck",
    "default_profile",
    "fix_activation_floor",
    "generate_profile",
    "generate_profiles",
    "import_opensim",
    "load_model",
    "load_profile",
    "profile_for",
    "run_static_optimization",
    "shape_profile",
    "validate_stroke",
]
