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
from nseca.hardware.limits import SAFETY_FRACTION
from nseca.layout import Layout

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

#: The supervisor's parameter slice (:meth:`SafetyLimits.params`): on (1/0), tension limit
#: [N], current limit [A], the driver's limit [A], motor-angle travel [rad], speed limit
#: [rad/s], slack tension [N] and time [s], stuck-sensor motor travel [rad], saturation
#: time [s], stall speed [rad/s] and current shortfall [A], valid spring readings [m],
#: current-sensor range [A], control period [s].
SAFETY_PARAMS = Layout("SafetyParams", [
    "enabled", "max_tension", "max_current", "current_limit", "theta_min", "theta_max",
    "max_speed", "slack_tension", "slack_time", "stuck_angle", "saturation_time",
    "stall_speed", "saturation_shortfall", "spring_lo", "spring_hi", "current_range", "dt"])
#: The supervisor's state slice: the latched fault code, the angle held in the hold state
#: [rad], the slack and saturation timers [s], the last spring reading [m] and the motor
#: angle when it last changed [rad], the fault's time [s], the filtered motor speed
#: [rad/s], the previous motor angle [rad].
SAFETY_STATE = Layout("SafetyState", [
    "fault", "theta_hold", "slack_timer", "saturation_timer", "spring_last", "theta_anchor",
    "t_fault", "speed", "theta_prev"])
SP = SAFETY_PARAMS.index
SS = SAFETY_STATE.index
_NSS = SAFETY_STATE.size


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
    saturation_time, stall_speed, saturation_shortfall:
        a current command at the driver limit — or a measured current more than
        ``saturation_shortfall`` [A] short of the command (a driver that limits below the
        model's limit, while the position loop's current tracking keeps the command off
        it, ``ForceGains.current_track``) — with |speed| < ``stall_speed`` [rad/s] for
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
    saturation_shortfall: float = 0.15
    spring_reading: tuple[float, float] = (-0.0019, 0.0479)
    current_range: float = 6.0
    enabled: bool = True

    def __post_init__(self) -> None:
        for name in ("max_tension", "max_current", "max_speed", "slack_tension", "slack_time",
                     "stuck_travel", "saturation_time", "stall_speed", "current_range",
                     "saturation_shortfall"):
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
        # a slack cable reads as the deflection the guide rod's friction holds, plus the
        # KSF50's zero error (up to twice its datasheet tolerance: a unit's own zero and
        # the spread around it) and two ADC steps: the slack threshold sits above the
        # tension that reading implies (nominal values: the controller's knowledge)
        slack_defl = (2.0 * profile.tolerance.sensor_offset
                      + profile.pulley.coulomb_friction / mechanism.k + 2.0 * lsb)
        slack = float(mechanism.tension(max(mechanism.b - slack_defl, 0.0)))
        travel = max(abs(profile.rig.end_travel_min), profile.rig.end_travel_max) \
            + mechanism.stroke + 0.01
        d = dict(max_tension=min(mechanism.peak_tension * SAFETY_FRACTION,
                                 0.9 * profile.tension_sensor.range),
                 max_current=1.1 * profile.driver.current_limit,
                 cable_travel=(-travel, travel), max_speed=1.2 * profile.no_load_speed,
                 spring_reading=(-ks.offset + 0.5 * lsb, ks.travel - 0.5 * lsb),
                 current_range=profile.current_sensor.range,
                 slack_tension=max(cls.slack_tension, slack))
        d.update(changes)
        return cls(**d)

    def params(self, dt: float, gear_ratio: float, wheel_radius: float,
               current_limit: float) -> np.ndarray:
        """The supervisor's parameter slice (:data:`SAFETY_PARAMS`)."""
        return SAFETY_PARAMS.pack({
            "enabled": self.enabled, "max_tension": self.max_tension,
            "max_current": self.max_current, "current_limit": current_limit,
            "theta_min": self.cable_travel[0] * gear_ratio / wheel_radius,
            "theta_max": self.cable_travel[1] * gear_ratio / wheel_radius,
            "max_speed": self.max_speed, "slack_tension": self.slack_tension,
            "slack_time": self.slack_time,
            "stuck_angle": self.stuck_travel * gear_ratio / wheel_radius,
            "saturation_time": self.saturation_time, "stall_speed": self.stall_speed,
            "saturation_shortfall": self.saturation_shortfall,
            "spring_lo": self.spring_reading[0], "spring_hi": self.spring_reading[1],
            "current_range": self.current_range, "dt": dt}, owner="SafetyLimits")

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
    for q in range(_NSS):
        s[s0 + q] = 0.0
    s[s0 + SS.spring_last] = spring
    s[s0 + SS.theta_anchor] = theta
    s[s0 + SS.theta_prev] = theta
    s[s0 + SS.theta_hold] = theta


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
    code = int(s[s0 + SS.fault])
    if code != 0:
        return code
    dt = p[p0 + SP.dt]
    # sensor validity (always checked: a NaN must never reach the loops)
    if theta != theta:
        code = ENCODER_INVALID
    elif spring != spring or spring <= p[p0 + SP.spring_lo] or spring >= p[p0 + SP.spring_hi]:
        code = SPRING_SENSOR_RANGE
    elif current != current or abs(current) >= p[p0 + SP.current_range]:
        code = CURRENT_SENSOR_RANGE
    elif p[p0 + SP.enabled] > 0.5:
        # speed estimate (filtered encoder difference)
        w = (theta - s[s0 + SS.theta_prev]) / dt
        s[s0 + SS.speed] += 0.2 * (w - s[s0 + SS.speed])
        # stuck displacement sensor: bit-identical reading while the cable moved
        if spring != s[s0 + SS.spring_last]:
            s[s0 + SS.spring_last] = spring
            s[s0 + SS.theta_anchor] = theta
        elif abs(theta - s[s0 + SS.theta_anchor]) > p[p0 + SP.stuck_angle]:
            code = SPRING_SENSOR_STUCK
        if code == 0:
            if tension_est > p[p0 + SP.max_tension]:
                code = OVER_TENSION
            elif abs(current) > p[p0 + SP.max_current]:
                code = OVER_CURRENT
        if code == 0:
            short = current == current and \
                abs(i_cmd_prev) - abs(current) > p[p0 + SP.saturation_shortfall]
            if (abs(i_cmd_prev) >= 0.999 * p[p0 + SP.current_limit] or short) \
                    and abs(s[s0 + SS.speed]) < p[p0 + SP.stall_speed]:
                s[s0 + SS.saturation_timer] += dt
            else:
                s[s0 + SS.saturation_timer] = 0.0
            if s[s0 + SS.saturation_timer] >= p[p0 + SP.saturation_time]:
                code = DRIVER_SATURATION
        if code == 0:
            # a slack cable lets the motor wind freely: a motor stalled at the current
            # limit is the saturation check's case, not a slack cable
            if tension_reading < p[p0 + SP.slack_tension] \
                    and force_ref >= 2.0 * p[p0 + SP.slack_tension] \
                    and s[s0 + SS.saturation_timer] == 0.0:
                s[s0 + SS.slack_timer] += dt
            else:
                s[s0 + SS.slack_timer] = 0.0
            if s[s0 + SS.slack_timer] >= p[p0 + SP.slack_time]:
                code = CABLE_SLACK
            elif theta < p[p0 + SP.theta_min] or theta > p[p0 + SP.theta_max]:
                code = TRAVEL_LIMIT
            elif abs(s[s0 + SS.speed]) > p[p0 + SP.max_speed]:
                code = OVER_SPEED
    s[s0 + SS.theta_prev] = theta
    if code != 0:
        s[s0 + SS.fault] = code
        s[s0 + SS.t_fault] = t
        s[s0 + SS.theta_hold] = theta if theta == theta else 0.0
    return code
