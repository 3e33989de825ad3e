"""Activation inputs for the virtual muscle (paper §5.4, Fig. 14).

:class:`ActivationProfile` holds one muscle's activation φ(t) and, when known, its fiber
and musculotendon lengths and velocities. Sources: the built-in :func:`default_profile`
(BIClong, elbow 0° → 90° → 0° in 4 s, from OpenSim 4.6 Static Optimization on arm26; no
OpenSim needed at run time), :func:`load_profile` (CSV or an OpenSim ``.sto``), and
:func:`generate_profile` / :func:`run_static_optimization` (OpenSim, optional extra
``pip install nseca[opensim]``). :func:`validate_stroke` checks a length trajectory
against an actuator's stroke before anything runs.
"""

from nseca.activation.motion import SHAPES, JointMotion, shape_profile
from nseca.activation.opensim_so import (
    OPENSIM_ACTIVATION_FLOOR,
    GeneratedProfile,
    ModelFix,
    OpenSimUnavailableError,
    StaticOptimizationResult,
    fix_activation_floor,
    generate_profile,
    import_opensim,
    load_model,
    run_static_optimization,
)
from nseca.activation.profile import (
    CSV_COLUMNS,
    DEFAULT_PROFILE_FILE,
    ActivationProfile,
    StrokeCheck,
    default_profile,
    load_profile,
    validate_stroke,
)

__all__ = [
    "CSV_COLUMNS",
    "DEFAULT_PROFILE_FILE",
    "OPENSIM_ACTIVATION_FLOOR",
    "SHAPES",
    "ActivationProfile",
    "GeneratedProfile",
    "JointMotion",
    "ModelFix",
    "OpenSimUnavailableError",
    "StaticOptimizationResult",
    "StrokeCheck",
    "default_profile",
    "fix_activation_floor",
    "generate_profile",
    "import_opensim",
    "load_model",
    "load_profile",
    "run_static_optimization",
    "shape_profile",
    "validate_stroke",
]
