"""Built-in muscles: the six Thelen2003Muscle actuators of OpenSim's arm26 model.

The values were read once from arm26.osim (OpenSim test resources, Apache-2.0; shipped as
``nseca/data/models/arm26.osim``) with :func:`nseca.muscle.load_osim` and are written here as
literal data, so no OpenSim and no file are needed at run time. A test checks that they
still equal what ``load_osim`` reads from the file. Properties absent from the file
(``fv_linear_extrap_threshold``, ``maximum_pennation_angle``, ``max_control``) carry
OpenSim 4.6's defaults, as OpenSim itself would.

The file's ``minimum_activation`` = 0 and ``min_control`` = 1e-5 are kept (OpenSim 4.6
rejects both below 0.01; each muscle's ``notes`` say so): with them an activation of 0
means a purely passive muscle.
"""

from __future__ import annotations

import math

from nseca.errors import ParameterError
from nseca.muscle.model import Muscle
from nseca.muscle.parameters import MuscleParameters

#: Names of the built-in arm26 muscles.
ARM26_MUSCLES: tuple[str, ...] = ("BIClong", "BICshort", "BRA", "TRIlong", "TRIlat", "TRImed")

#: (max_isometric_force [N], optimal_fiber_length [m], tendon_slack_length [m],
#: pennation_angle_at_optimal [rad]) of each arm26 muscle, as in arm26.osim.
_ARM26_GEOMETRY: dict[str, tuple[float, float, float, float]] = {
    "BIClong": (624.3, 0.1157, 0.2723, 0.0),
    "BICshort": (435.56, 0.1321, 0.1923, 0.0),
    "BRA": (987.26, 0.0858, 0.0535, 0.0),
    "TRIlong": (798.52, 0.134, 0.143, 0.20943951),
    "TRIlat": (624.3, 0.1138, 0.098, 0.15707963),
    "TRImed": (624.3, 0.1138, 0.0908, 0.15707963),
}

#: The properties the six arm26 muscles share, as in arm26.osim (and OpenSim 4.6 defaults
#: for the three the file does not give).
_ARM26_COMMON: dict[str, float] = {
    "max_contraction_velocity": 10.0,
    "activation_time_constant": 0.01,
    "deactivation_time_constant": 0.04,
    "fmax_tendon_strain": 0.033,
    "fmax_muscle_strain": 0.6,
    "kshape_active": 0.5,
    "kshape_passive": 4.0,
    "af": 0.3,
    "flen": 1.8,
    "minimum_activation": 0.0,
    "min_control": 1e-05,
    "max_control": 1.0,
    # absent from arm26.osim: OpenSim 4.6 defaults
    "fv_linear_extrap_threshold": 0.95,
    "maximum_pennation_angle": math.acos(0.1),
}

_SOURCE = "nseca built-in: OpenSim arm26.osim (Thelen2003Muscle)"


def arm26_parameters(name: str) -> MuscleParameters:
    """The :class:`MuscleParameters` of arm26 muscle ``name``."""
    _check_name(name)
    f0, lopt, lts, phi0 = _ARM26_GEOMETRY[name]
    return MuscleParameters(name=name, max_isometric_force=f0, optimal_fiber_length=lopt,
                            tendon_slack_length=lts, pennation_angle_at_optimal=phi0,
                            **_ARM26_COMMON)


def _check_name(name: object) -> None:
    if not isinstance(name, str) or name not in _ARM26_GEOMETRY:
        raise ParameterError("name", name, f"one of the built-in muscles {', '.join(ARM26_MUSCLES)}"
                             " (or load your own with nseca.muscle.load_osim)",
                             owner="get_muscle")


def get_muscle(name: str) -> Muscle:
    """The built-in muscle ``name`` (one of :data:`ARM26_MUSCLES`), e.g. ``"BIClong"``.

    An unknown name raises :class:`~nseca.errors.ParameterError` listing the names.
    """
    params = arm26_parameters(name)
    return Muscle(params, notes=tuple(f"{n} (kept as in arm26.osim)"
                                      for n in params.opensim_issues()), source=_SOURCE)
