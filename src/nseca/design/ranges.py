"""The fit range: the actuator extensions [m] over which a mechanism must match a muscle.

The actuator's rest length is the muscle's rest state (l_opt for the fiber target, the
slack state l_opt·cos φ0 + l_ts for the musculotendon target, see
:mod:`nseca.design.target`); the fit range is measured as extension beyond it.

The default range comes from the muscle's own model moving (:func:`default_fit_range`):

1. **the model's motion** — :func:`nseca.design.motion.sweep_muscle` moves one coordinate
   of the model the muscle belongs to (by default the one that changes its length most,
   over its whole range; or ``coordinate``, ``from_deg``, ``to_deg``), its musculotendon
   length from OpenSim's path geometry and its fiber in equilibrium at activation 0.01
   (nseca's :meth:`~nseca.muscle.Muscle.equilibrium`, which agrees with OpenSim's to
   ~1e-9 m; the shipped arm26 table holds OpenSim's own). The range is ``[0, x_max]`` with x_max
   the largest extension in the motion: for the fiber target the actuator's image of the
   longest fiber, :func:`nseca.muscle.actuator_map.extension_from_fiber` (``l_m − l_opt``
   without pennation), for the musculotendon target ``max l_mt − (l_opt·cos φ0 + l_ts)``.
   BIClong of arm26 (default coordinate r_elbow_flex, 0–130°): fiber 0.1157 → 0.1486 m at
   0°, 0–32.9 mm.
2. **passive-force fallback**, only for a muscle that the motion never extends beyond its
   rest state (by more than :data:`MIN_EXTENSION`; TRIlat and TRImed over the elbow
   0–90°: their fibers stay shorter than l_opt, their passive force is zero over the
   whole motion and there is nothing to fit): ``[0, Δl*]`` where Δl* is the extension at
   which the target passive force reaches ``FALLBACK_PASSIVE_FORCE`` = 0.1·F0. For
   Thelen's curve with k_PE = 4, ε0 = 0.6 that is 0.278·l_opt of fiber extension.

Which rule gave the range, and from what, is recorded in :attr:`FitRange.source` and
printed by the CLI. A user can always pass an explicit range (``--range LO:HI``).
"""

from __future__ import annotations

import functools
import math
import os
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

from nseca.design.motion import MotionSweep, sweep_muscle
from nseca.design.target import TARGETS, passive_force, rest_length, validate_target
from nseca.errors import DomainError, ParameterError
from nseca.muscle import Muscle
from nseca.muscle.actuator_map import extension_from_fiber
from nseca.muscle.osim import OsimCompatibilityWarning, load_osim, resolve_model

#: Target passive force (normalized to F0) at the end of the fallback range.
FALLBACK_PASSIVE_FORCE = 0.1

#: A motion that extends the muscle by no more than this beyond its rest state [m] leaves
#: nothing to fit (0.1 mm): the passive-force fallback applies.
MIN_EXTENSION = 1e-4

#: The parameters that set a muscle's fiber length in the sweep's equilibrium (its rest
#: state and its curves; F0 scales both sides of the balance and drops out, the time
#: constants and activation bounds do not enter at activation 0.01 and rest).
SWEEP_FIELDS = ("optimal_fiber_length", "tendon_slack_length", "pennation_angle_at_optimal",
                "fmax_tendon_strain", "fmax_muscle_strain", "kshape_active", "kshape_passive",
                "maximum_pennation_angle")

#: Relative tolerance for recognizing a muscle as the model's (its SWEEP_FIELDS).
_MATCH_RTOL = 1e-9


@dataclass(frozen=True)
class FitRange:
    """Closed extension interval ``[lo, hi]`` [m] with ``0 ≤ lo < hi``, and where it came from."""

    lo: float
    hi: float
    source: str = "user"

    def __post_init__(self) -> None:
        for name in ("lo", "hi"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) \
                    or not math.isfinite(float(value)):
                raise ParameterError(name, value, "a finite number of metres", "FitRange")
            object.__setattr__(self, name, float(value))
        if self.lo < 0.0:
            raise ParameterError("lo", self.lo, ">= 0 m (extension beyond the rest length)",
                                 "FitRange")
        if self.hi <= self.lo:
            raise ParameterError("hi", self.hi, f"> lo = {self.lo!r} m", "FitRange")
        if self.hi > 1.0:
            raise ParameterError("hi", self.hi, "<= 1 m (an actuator extension)", "FitRange")

    def grid(self, n: int = 201) -> np.ndarray:
        """``n`` evenly spaced extensions from lo to hi inclusive [m]."""
        return np.linspace(self.lo, self.hi, int(n))

    def as_tuple(self) -> tuple[float, float]:
        return (self.lo, self.hi)

    def to_dict(self) -> dict:
        return {"lo": self.lo, "hi": self.hi, "source": self.source}


def parse_range(text: str) -> FitRange:
    """Parse ``"LO:HI"`` (metres) into a :class:`FitRange`; ParameterError if malformed."""
    allowed = "'LO:HI' in metres with 0 <= LO < HI, e.g. '0:0.033'"
    if not isinstance(text, str) or text.count(":") != 1:
        raise ParameterError("range", text, allowed)
    lo_s, hi_s = (p.strip() for p in text.split(":"))
    try:
        lo, hi = float(lo_s), float(hi_s)
    except ValueError:
        raise ParameterError("range", text, allowed) from None
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo < 0.0 or hi <= lo or hi > 1.0:
        raise ParameterError("range", text, allowed + " and HI <= 1")
    return FitRange(lo, hi, source="user (--range)")


def fallback_extension(muscle: Muscle, target: str = "fiber",
                       force_fraction: float = FALLBACK_PASSIVE_FORCE) -> float:
    """Extension [m] beyond the rest state where the passive target force = fraction·F0."""
    validate_target(target)
    if not (0.0 < force_fraction < 1.0):
        raise ParameterError("force_fraction", force_fraction, "in (0, 1)")
    f_goal = force_fraction * muscle.params.max_isometric_force

    def gap(dl: float) -> float:
        return float(passive_force(muscle, np.array([dl]), target)[0]) - f_goal

    hi = 0.05 * rest_length(muscle, target)
    while gap(hi) < 0.0:
        hi *= 2.0
        if hi > 2.0 * rest_length(muscle, target):
            raise DomainError(f"{muscle.params.name}: the passive {target} force never "
                              f"reaches {force_fraction}·F0; pass an explicit range")
    return float(brentq(gap, 0.0, hi, xtol=1e-12, rtol=1e-12))


def _model_of(muscle: Muscle, osim: str | os.PathLike[str] | None):
    """The model whose motion sets ``muscle``'s range: ``osim`` when given, else the file
    the muscle was read from (:attr:`Muscle.source` of :func:`~nseca.muscle.load_osim`)
    when it exists, else None (the built-in arm26)."""
    if osim is not None:
        return osim
    src = muscle.source
    try:
        if src and Path(src).suffix and Path(src).is_file():
            return src
    except (OSError, ValueError):  # not a usable path (too long, a NUL byte)
        pass
    return None


@functools.lru_cache(maxsize=8)
def _model_params(path: str, mtime_ns: int, size: int) -> dict:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", OsimCompatibilityWarning)  # the file's old floors
        return {n: m.params for n, m in load_osim(path).items()}


def _check_same_muscle(muscle: Muscle, osim) -> None:
    """ParameterError unless ``muscle`` is the model's muscle of its name (SWEEP_FIELDS):
    otherwise the model's fiber lengths are another muscle's."""
    p = muscle.params
    path = resolve_model("arm26" if osim is None else osim)
    if not path.is_file():
        return  # the sweep reports the missing file
    st = path.stat()
    params = _model_params(str(path.resolve()), st.st_mtime_ns, st.st_size)
    where = "arm26" if osim is None else str(osim)
    if p.name not in params:
        raise ParameterError("muscle", p.name, f"a Thelen2003Muscle of {where}, whose motion "
                             f"gives the default fit range: {', '.join(params)} (or pass "
                             "the model the muscle comes from, or an explicit fit range, "
                             "--range LO:HI)", owner="default_fit_range")
    q = params[p.name]
    diffs = [f"{f} {getattr(p, f)!r} (the model's: {getattr(q, f)!r})" for f in SWEEP_FIELDS
             if not math.isclose(getattr(p, f), getattr(q, f), rel_tol=_MATCH_RTOL,
                                 abs_tol=1e-15)]
    if diffs:
        raise ParameterError(
            "muscle", p.name, f"the same muscle as {p.name} of {where}, whose motion gives "
            f"the default fit range; its parameters differ ({'; '.join(diffs)}), so the "
            "model's fiber lengths are not this muscle's: pass the model the muscle comes "
            "from, or an explicit fit range (--range LO:HI)", owner="default_fit_range")


def _motion_range(muscle: Muscle, target: str, sweep: MotionSweep) -> FitRange:
    """The range from ``sweep`` (module docstring, rule 1), or the fallback (rule 2)."""
    p = muscle.params
    rest = rest_length(muscle, target)
    if target == "fiber":
        lengths = sweep.fiber_length
        x = np.asarray(extension_from_fiber(p, lengths), dtype=float)
        rest_name = "l_opt"
    else:
        lengths = sweep.mt_length
        x = lengths - rest
        rest_name = "slack length l_opt·cos φ0 + l_ts"
    k = int(np.argmax(x))
    hi, at, longest = float(x[k]), float(sweep.angle_deg[k]), float(lengths[k])
    where = f"{sweep.coordinate} {at:g}°".replace("-", "−")
    if hi > MIN_EXTENSION:
        pen = "" if target != "fiber" or p.pennation_angle_at_optimal == 0.0 else \
            " (projected on the tendon, nseca.muscle.actuator_map)"
        return FitRange(0.0, hi, source=f"{sweep.model} motion: {target} {rest:.4f} -> "
                                        f"{longest:.4f} m at {where}{pen}; {sweep.source}")
    name = p.name
    if hi <= 0.0:
        how = (f"never extends beyond its rest length ({rest_name} = {rest:.4f} m) in the "
               f"motion: at most {longest:.4f} m, at {where}; its passive force is zero "
               "over the whole motion")
    else:
        how = (f"extends only {hi * 1e3:.3f} mm (at most {MIN_EXTENSION * 1e3:g} mm) beyond "
               f"its rest length ({rest_name} = {rest:.4f} m) in the motion, at {where}; its "
               "passive force is negligible over the whole motion")
    return FitRange(0.0, fallback_extension(muscle, target), source=(
        f"fallback: {name}'s {target} {how}, so the range ends where the passive force "
        f"reaches {FALLBACK_PASSIVE_FORCE}·F0; motion: {sweep.source}"))


def default_fit_range(muscle: Muscle, target: str = "fiber", *,
                      osim: str | os.PathLike[str] | None = None,
                      coordinate: str | None = None, from_deg: float | None = None,
                      to_deg: float | None = None) -> FitRange:
    """The default fit range of ``muscle`` for ``target`` (see the module docstring).

    The motion is that of the muscle (by its name) in ``osim`` — an ``.osim`` path or a
    built-in model's name; None: the file the muscle was read from
    (:attr:`Muscle.source`) if it exists, else the built-in arm26 — moving
    ``coordinate`` from ``from_deg`` to ``to_deg``
    (:func:`~nseca.design.motion.sweep_muscle`; None: the default coordinate and its whole
    range). For the fiber target the muscle must be the model's: parameters that set the
    fiber length (:data:`SWEEP_FIELDS`) that differ from the model's raise ParameterError
    (field ``muscle``). The musculotendon length is the model's geometry, so the
    musculotendon target needs only the name. Errors of the sweep (unknown muscle or
    coordinate, angles outside the range, a user's model without OpenSim) are
    :func:`~nseca.design.motion.sweep_muscle`'s.
    """
    validate_target(target)
    if not isinstance(muscle, Muscle):
        raise ParameterError("muscle", muscle, "a Muscle", owner="default_fit_range")
    model = _model_of(muscle, osim)
    if target == "fiber":
        _check_same_muscle(muscle, model)
    sweep = sweep_muscle(muscle.params.name, model, coordinate, from_deg, to_deg)
    return _motion_range(muscle, target, sweep)


__all__ = ["FALLBACK_PASSIVE_FORCE", "MIN_EXTENSION", "SWEEP_FIELDS", "TARGETS", "FitRange",
           "default_fit_range", "fallback_extension", "parse_range"]
