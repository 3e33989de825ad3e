"""Safety supervisor of the force controller: limits, faults and safe states.

Every tick, before the force loop computes a command, :func:`supervise` checks the
sensor sample and the controller's own estimates. A fault latches (until the controller
is reset) and puts the actuator in a defined **safe state**:

* ``release`` — driver disabled (``MotorCommand.enabled = False``): zero current, motor
  free, the cable pays out under its own tension. Used whenever the force can no longer be
  known or the motor can no longer be trusted to win (sensor faults, over-tension,
  over-current, driver stalled at its limit): a released cable cannot pull on anyone.
* ``hold`` — the position loop holds the motor angle latched at the fault: used when the
  sensors are sound but the motion must stop (slack cable, travel or speed limit).

The fault code and its reason are logged every tick (diagnostic ``fault``; names in
:data:`FAULTS`); nothing raises inside the loop (a NaN reading is a fault, not an
exception). All values SI.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numba as nb
import numpy as np

from nseca.errors import ParameterError

_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}

# fault codes ------------------------------------------------------------------------
OK = 0
SPRING_SENSOR_RANGE = 1
SPRING_SENSOR_STUCK = 2
CURRENT_SENSOR_RANGE = 3
ENCODER_INVALID = 4
OVER_TENSION = 5
OVER_CURRENT = 6
DRIVER_SATURATION = 7
CABLE_SLACK = 8
TRAVEL_LIMIT = 9
OVER_SPEED = 10

#: code → (name, safe state, reason)
FAULTS: dict[int, tuple[str, str, str]] = {
    OK: ("ok", "run", "no fault"),
    SPRING_SENSOR_RANGE: ("spring_sensor_range", "release",
                          "displacement sensor (KSF50) reading missing or at its track end "
                          "(unplugged or out of range): tension unknown"),
    SPRING_SENSOR_STUCK: ("spring_sensor_stuck", "release",
                          "displacement sensor reading frozen while the motor moved the "
                          "cable: tension unknown"),
    CURRENT_SENSOR_RANGE: ("current_sensor_range", "release",
                           "motor current reading missing or at the sensor's range"),
    ENCODER_INVALID: ("encoder_invalid", "release", "motor angle reading missing"),
    OVER_TENSION: ("over_tension", "release", "estimated cable tension above the limit"),
    OVER_CURRENT: ("over_current", "release", "measured motor current above the limit"),
    DRIVER_SATURATION: ("driver_saturation", "release",
                        "current command at the driver limit with the motor stalled"),
    CABLE_SLACK: ("cable_slack", "hold",
                  "no tension while tension is commanded: the cable is slack"),
    TRAVEL_LIMIT: ("travel_limit", "hold", "motor travel (cable wound) beyond its limit"),
    OVER_SPEED: ("over_speed", "hold", "motor speed above the limit"),
}

# parameter slice layout -------------------------------------------------------------
SP_ON, SP_FMAX, SP_IMAX, SP_ILIM, SP_THMIN, SP_THMAX, SP_WMAX = 0, 1, 2, 3, 4, 5, 6
SP_SLACK_F, SP_SLACK_T, SP_STUCK_DTH, SP_SAT_T, SP_SAT_W, SP_S_LO, SP_S_HI = 7, 8, 9, 10, 11, 12, 13
SP_CUR_RANGE, SP_DT = 14, 15
SAFETY_NPARAM = 16
# state slice layout
SS_FAULT, SS_THHOLD, SS_SLACK, SS_SAT, SS_SLAST, SS_THANCHOR, SS_TFAULT, SS_WF, SS_THPREV = (
    0, 1, 2, 3, 4, 5, 6, 7, 8)
SAFETY_NSTATE = 9


@dataclass(frozen=True)
class SafetyLimits:
    """Limits of the safety supervisor (module docstring).

    Parameters
    ----------
    max_tension:
        estimated cable tension above which the actuator releases [N].
    max_current:
        measured |current| above which it releases [A].
    cable_travel:
        (min, max) cable reeled by the motor, r·θ_m/k_gear [m] (Eq. 18 sense: negative
        winds in); outside it holds.
    max_speed:
        |motor speed| above which it holds [rad/s].
    slack_tension, slack_time:
        a tension estimate below ``slack_tension`` [N] while at least twice that is
        commanded, for ``slack_time`` [s], is a slack cable (hold).
    stuck_travel:
        cable travel [m] the motor may make while the displacement reading stays
        bit-identical before the sensor counts as stuck (release).
    saturation_time, stall_speed:
        current command at the driver limit with |speed| < ``stall_speed`` [rad/s] for
        ``saturation_time`` [s] is driver saturation (release).
    spring_reading:
        (lo, hi) valid displacement readings [m]; at or beyond them the sensor is out of
        range (its track ends) — release.
    current_range:
        the current sensor's range [A]; a reading at it is out of range.
    enabled:
        False switches the supervisor off (it still reports NaN readings).
    """

    max_tension: float = 60.0
    max_current: float = 3.3
    cable_travel: tuple[float, float] = (-0.08, 0.08)
    max_speed: float = 1300.0
    slack_tension: float = 0.5
    slack_time: float = 0.15
    stuck_travel: float = 0.002
    saturation_time: float = 0.25
    stall_speed: float = 20.0
    spring_reading: tuple[float, float] = (-0.0019, 0.0479)
    current_range: float = 6.0
    enabled: bool = True

    def __post_init__(self) -> None:
        for name in ("max_tension", "max_current", "max_speed", "slack_tension", "slack_time",
                     "stuck_travel", "saturation_time", "stall_speed", "current_range"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (
                    math.isfinite(v) and v > 0):
                raise ParameterError(name, v, "finite and > 0", owner="SafetyLimits")
        for name in ("cable_travel", "spring_reading"):
            lo, hi = getattr(self, name)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ParameterError(name, (lo, hi), "(lo, hi) finite with lo < hi",
                                     owner="SafetyLimits")

    @classmethod
    def for_profile(cls, profile: Any, mechanism: Any, **changes: Any) -> SafetyLimits:
        """Defaults from a hardware profile and the mechanism: tension limit 1/3 of the
        peak tension (capped at 0.9 of the load-cell range), 1.1× the driver limit, 1.2×
        the no-load speed, the displacement sensor's track ends (minus one count), the
        rig's end travel plus the stroke as cable travel."""
        ks = profile.spring_sensor
        lsb = ks.stroke / (2**ks.adc_bits - 1)
        travel = max(abs(profile.rig.end_travel_min), profile.rig.end_travel_max) \
            + mechanism.stroke + 0.01
        d = dict(max_tension=min(mechanism.peak_tension / 3.0,
                                 0.9 * profile.tension_sensor.range),
                 max_current=1.1 * profile.driver.current_limit,
                 cable_travel=(-travel, travel), max_speed=1.2 * profile.no_load_speed,
                 spring_reading=(-ks.offset + 0.5 * lsb, ks.stroke - ks.offset - 0.5 * lsb),
                 current_range=profile.current_sensor.range)
        d.update(changes)
        return cls(**d)

    def params(self, dt: float, gear_ratio: float, wheel_radius: float,
               current_limit: float) -> np.ndarray:
        """The supervisor's parameter slice (SP_* layout)."""
        p = np.zeros(SAFETY_NPARAM)
        p[SP_ON] = 1.0 if self.enabled else 0.0
        p[SP_FMAX] = self.max_tension
        p[SP_IMAX] = self.max_current
        p[SP_ILIM] = current_limit
        p[SP_THMIN] = self.cable_travel[0] * gear_ratio / wheel_radius
        p[SP_THMAX] = self.cable_travel[1] * gear_ratio / wheel_radius
        p[SP_WMAX] = self.max_speed
        p[SP_SLACK_F] = self.slack_tension
        p[SP_SLACK_T] = self.slack_time
        p[SP_STUCK_DTH] = self.stuck_travel * gear_ratio / wheel_radius
        p[SP_SAT_T] = self.saturation_time
        p[SP_SAT_W] = self.stall_speed
        p[SP_S_LO], p[SP_S_HI] = self.spring_reading
        p[SP_CUR_RANGE] = self.current_range
        p[SP_DT] = dt
        return p

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def fault_name(code: float) -> str:
    """Name of a fault code (``"ok"`` for 0)."""
    c = round(float(code)) if math.isfinite(code) else -1
    return FAULTS.get(c, ("unknown", "release", ""))[0]


def fault_info(code: float) -> dict[str, str]:
    """``{"fault", "safe_state", "reason"}`` of a fault code."""
    c = round(float(code)) if math.isfinite(code) else -1
    name, state, reason = FAULTS.get(c, ("unknown", "release", "unknown fault code"))
    return {"fault": name, "safe_state": state, "reason": reason}


@nb.njit(**_JIT)
def is_release(code):
    """True if fault ``code`` puts the actuator in the release state."""
    return code >= 1 and code <= 7


@nb.njit(**_JIT)
def safety_reset(s, s0, spring, theta):
    """Clear the supervisor's state at the first sample."""
    for q in range(SAFETY_NSTATE):
        s[s0 + q] = 0.0
    s[s0 + SS_SLAST] = spring
    s[s0 + SS_THANCHOR] = theta
    s[s0 + SS_THPREV] = theta
    s[s0 + SS_THHOLD] = theta


@nb.njit(**_JIT)
def supervise(s, s0, p, p0, t, spring, theta, current, tension_est, tension_reading,
              force_ref, i_cmd_prev):
    """Check one sample; return the (latched) fault code (0: none).

    ``spring``, ``theta``, ``current`` are the raw readings; ``tension_est`` the largest
    tension the controller thinks possible [N] (over-tension check); ``tension_reading``
    the tension the displacement reading alone implies [N] (slack check: no model
    assumption about a taut cable); ``force_ref`` the commanded tension [N];
    ``i_cmd_prev`` the current commanded in the previous tick [A].
    """
    code = int(s[s0 + SS_FAULT])
    if code != 0:
        return code
    dt = p[p0 + SP_DT]
    # sensor validity (always checked: a NaN must never reach the loops)
    if theta != theta:
        code = ENCODER_INVALID
    elif spring != spring or spring <= p[p0 + SP_S_LO] or spring >= p[p0 + SP_S_HI]:
        code = SPRING_SENSOR_RANGE
    elif current != current or abs(current) >= p[p0 + SP_CUR_RANGE]:
        code = CURRENT_SENSOR_RANGE
    elif p[p0 + SP_ON] > 0.5:
        # speed estimate (filtered encoder difference)
        w = (theta - s[s0 + SS_THPREV]) / dt
        s[s0 + SS_WF] += 0.2 * (w - s[s0 + SS_WF])
        # stuck displacement sensor: bit-identical reading while the cable moved
        if spring != s[s0 + SS_SLAST]:
            s[s0 + SS_SLAST] = spring
            s[s0 + SS_THANCHOR] = theta
        elif abs(theta - s[s0 + SS_THANCHOR]) > p[p0 + SP_STUCK_DTH]:
            code = SPRING_SENSOR_STUCK
        if code == 0:
            if tension_est > p[p0 + SP_FMAX]:
                code = OVER_TENSION
            elif abs(current) > p[p0 + SP_IMAX]:
                code = OVER_CURRENT
        if code == 0:
            if abs(i_cmd_prev) >= 0.999 * p[p0 + SP_ILIM] and abs(s[s0 + SS_WF]) < p[p0 + SP_SAT_W]:
                s[s0 + SS_SAT] += dt
            else:
                s[s0 + SS_SAT] = 0.0
            if s[s0 + SS_SAT] >= p[p0 + SP_SAT_T]:
                code = DRIVER_SATURATION
        if code == 0:
            if tension_reading < p[p0 + SP_SLACK_F] and force_ref >= 2.0 * p[p0 + SP_SLACK_F]:
                s[s0 + SS_SLACK] += dt
            else:
                s[s0 + SS_SLACK] = 0.0
            if s[s0 + SS_SLACK] >= p[p0 + SP_SLACK_T]:
                code = CABLE_SLACK
            elif theta < p[p0 + SP_THMIN] or theta > p[p0 + SP_THMAX]:
                code = TRAVEL_LIMIT
            elif abs(s[s0 + SS_WF]) > p[p0 + SP_WMAX]:
                code = OVER_SPEED
    s[s0 + SS_THPREV] = theta
    if code != 0:
        s[s0 + SS_FAULT] = code
        s[s0 + SS_TFAULT] = t
        s[s0 + SS_THHOLD] = theta if theta == theta else 0.0
    return code
