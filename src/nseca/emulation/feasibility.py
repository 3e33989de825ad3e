"""Can the actuator follow a muscle's length trajectory? Checked before anything runs.

For a length trajectory x(t) (actuator extension, m: the one that stands for the fiber
length l_m(t), :meth:`VirtualMuscle.extension <nseca.emulation.VirtualMuscle.extension>`,
l_m(t) − l_rest without pennation) and the force F(t) the virtual muscle will render along
it [N]:

* **rig travel**: x within the rig's end travel [end_travel_min, end_travel_max];
* **stroke**: x ≤ the mechanism's stroke Δl(0) — beyond it the spring alone could not hold
  the passive part (the paper's mapping: at motor rest the spring gives F_c(x)); below
  rest (x < 0) the motor takes up the cable, down to the rig's minimum;
* **force**: F ≤ the force limit (the safety supervisor's tension limit);
* **speed**: the cable speed the motor must make, |d/dt (x − Δl(ξ(F)) − F/k_c)|
  (Eq. 18 with the frictionless inverse mechanism), ≤ ``speed_fraction`` × the no-load
  cable speed (:func:`nseca.actuator.limits.max_cable_speed` at the peak force).

Each failure raises :class:`~nseca.errors.DomainError` naming the time, the value and the
limit. :func:`required_time_scale` gives the smallest slow-down σ that passes the speed
check (and, on request, keeps the rendered force's rate within what the force loop
tracks, :data:`TRACKING_FORCE_RATE`). SI units.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from nseca.errors import DomainError
from nseca.hardware.limits import max_cable_speed
from nseca.hardware.profile import HardwareProfile
from nseca.mechanism import TriangularSpringMechanism

#: Fraction of the no-load cable speed a trajectory may ask of the motor (margin for the
#: loop's corrections and the friction).
SPEED_FRACTION = 0.9
#: Slow-downs tried by :func:`required_time_scale`.
TIME_SCALES = (1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 12.0, 16.0, 20.0)
#: The fastest change of the rendered force [N/s] a slow-down lets through when asked
#: (``max_force_rate``): the improved loop follows a force ramp with a lag of ≈ 30 ms (its
#: step response), so 25 N/s keeps the lag error near 0.75 N, half of 3 % of the rated
#: 50 N. BIClong's default contraction changes its scaled force at ≤ 25 N/s; the
#: brachialis' and the short head's (scaled up from ≈ 20 N) reach 115–125 N/s at real speed.
TRACKING_FORCE_RATE = 25.0


@dataclass(frozen=True)
class Feasibility:
    """The outcome of :func:`check_trajectory` (m, N, m/s)."""

    x_min: float
    x_max: float
    travel: tuple[float, float]
    stroke: float
    force_max: float
    force_limit: float
    cable_speed_required: float
    cable_speed_limit: float

    def to_dict(self) -> dict[str, Any]:
        return dict(self.__dict__)


def motor_cable_path(mechanism: TriangularSpringMechanism, cable_stiffness: float,
                     x: np.ndarray, force: np.ndarray) -> np.ndarray:
    """Cable the motor has paid out, r·θ_m/k_gear = x − Δl(ξ(F)) − F/k_c [m] (Eq. 18,
    frictionless), per sample."""
    f = np.clip(np.asarray(force, dtype=float), 0.0, 0.999 * mechanism.peak_tension)
    return np.asarray(x, dtype=float) - np.asarray(mechanism.extension_from_tension(f)) \
        - f / cable_stiffness


def required_speed(mechanism: TriangularSpringMechanism, cable_stiffness: float,
                   t: np.ndarray, x: np.ndarray, force: np.ndarray) -> float:
    """max |d/dt r·θ_m/k_gear| [m/s] along the trajectory."""
    s = motor_cable_path(mechanism, cable_stiffness, x, force)
    return float(np.max(np.abs(np.gradient(s, np.asarray(t, dtype=float)))))


def check_trajectory(profile: HardwareProfile, mechanism: TriangularSpringMechanism,
                     t: np.ndarray, x: np.ndarray, force: np.ndarray, *,
                     force_limit: float, speed_fraction: float = SPEED_FRACTION,
                     what: str = "length trajectory", check_speed: bool = True
                     ) -> Feasibility:
    """All checks of the module docstring; :class:`DomainError` on the first failure
    (``check_speed=False``: positions only, e.g. a set of fixed lengths)."""
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    f = np.asarray(force, dtype=float)
    lo, hi = profile.rig.end_travel_min, profile.rig.end_travel_max
    stroke = float(mechanism.stroke)
    i, j = int(np.argmin(x)), int(np.argmax(x))
    if x[i] < lo:
        raise DomainError(f"{what}: actuator extension x = {x[i]:.6g} m at t = {t[i]:.6g} s "
                          f"is below the rig's end travel minimum {lo:.6g} m")
    if x[j] > min(hi, stroke):
        lim = "mechanism stroke Δl(0)" if stroke <= hi else "rig's end travel maximum"
        raise DomainError(f"{what}: actuator extension x = {x[j]:.6g} m at t = {t[j]:.6g} s "
                          f"is beyond the {lim} {min(hi, stroke):.6g} m (allowed x in "
                          f"[{lo:.6g}, {min(hi, stroke):.6g}] m)")
    k = int(np.argmax(f))
    if not (f[k] <= force_limit):
        raise DomainError(f"{what}: the virtual muscle's force {f[k]:.6g} N at t = "
                          f"{t[k]:.6g} s exceeds the actuator's force limit "
                          f"{force_limit:.6g} N (lower force_scale)")
    kc = profile.cable.stiffness
    v_req = required_speed(mechanism, kc, t, x, f) if check_speed and x.size > 1 else 0.0
    v_lim = speed_fraction * max_cable_speed(profile, float(f[k]))
    if v_req > v_lim:
        raise DomainError(f"{what}: the motor would have to move the cable at "
                          f"{v_req * 1e3:.4g} mm/s, above {speed_fraction:g} × its no-load "
                          f"cable speed = {v_lim * 1e3:.4g} mm/s (slow the motion down: "
                          "time_scale)")
    return Feasibility(x_min=float(x[i]), x_max=float(x[j]), travel=(lo, hi), stroke=stroke,
                       force_max=float(f[k]), force_limit=float(force_limit),
                       cable_speed_required=v_req, cable_speed_limit=v_lim)


def required_time_scale(profile: HardwareProfile, mechanism: TriangularSpringMechanism,
                        t: np.ndarray, x: np.ndarray, force: np.ndarray, *,
                        speed_fraction: float = SPEED_FRACTION,
                        max_force_rate: float | None = None) -> float:
    """The smallest σ of :data:`TIME_SCALES` for which the trajectory played σ times
    slower (same forces, dynamic similarity) passes the speed check and, with
    ``max_force_rate`` [N/s], at which the force changes at most that fast (the largest σ
    when none is slow enough for the rate: the speed alone is a hard limit)."""
    f = np.asarray(force, dtype=float)
    v_req = required_speed(mechanism, profile.cable.stiffness, t, x, f)
    v_lim = speed_fraction * max_cable_speed(profile, float(np.max(f)))
    for i, s in enumerate(TIME_SCALES):
        if v_req / s <= v_lim:
            if max_force_rate is None:
                return s
            rate = float(np.max(np.abs(np.gradient(f, t))))
            return next((r for r in TIME_SCALES[i:] if rate / r <= max_force_rate),
                        TIME_SCALES[-1])
    raise DomainError(f"the trajectory needs a cable speed of {v_req * 1e3:.4g} mm/s, more "
                      f"than {TIME_SCALES[-1]:g}× the actuator's {v_lim * 1e3:.4g} mm/s")
