"""Experiment ``identify-rig``: what a user does on a real rig, with the BSLS-1 tension
sensor at the fixed cable end, to learn the constants a controller needs (paper §4.1,
Eq. 14, 17–23; §5.2's friction staircase, Eq. 19–21).

The plant's constants that the paper does not give — the motor's k_t, its Coulomb and
viscous friction, the inertia J at the motor shaft, the reducer's efficiency η, the cable's
stiffness k_c — and the split of the pulley's static loss into a dissipative share β and a
non-dissipative spring-rate error e (docs/twin.md, "Why the paper's friction cannot all
be friction") are measured by four phases, each one run (one
:class:`~nseca.sim.runlog.RunLog`, ``meta["phase"]`` its name), every one driven by the
sensors a rig has (encoder, KSF50, the driver's current, BSLS-1) and nominal values only:

``free-run`` (slack cable)
    From 0 N the motor pays out 20 mm of cable, so the cable is slack (the end stays fixed
    at 0), then open-loop current commands turn it freely, first paying out, then winding
    in (taking back what the paying-out half added), each direction: a fast
    ramp to breakaway, a slow ramp up to ≈ 55 % of the nominal no-load speed, a hold, a
    current step down to half the excess over breakaway and back (the accelerations after
    the steps), a slow ramp back to rest. With F = 0 Eq. 17 + 23 read
    J·ω̇ = −k_t·i − b·ω − τ_c·σ(ω): steady speeds give τ_c/k_t and b/k_t, the
    accelerations J/k_t.
``taut-ramps`` (against the fixed end)
    From a 1 N preload, a slow current ramp winds the cable in up to the top tension, a
    fast ramp crosses the motor's stick band, a slow ramp pays out down to 2 N. Winding in,
    k_t·i = F·r/(k_gear·η) + τ_c + b·|ω|; paying out, k_t·i = F·(r/k_gear)·(2 − 1/η) −
    τ_c − b·ω (the plant's reducer model, :mod:`nseca.motor_kernels`): the two slopes give
    k_t and η separately.
``stick`` (cable stiffness)
    The motor's position loop dithers the motor angle by a fraction of a radian around a
    held tension (8 N from rest, then ≈ 20 N approached while loading), small enough that
    the pulley stays inside its friction band: ξ is constant, so Eq. 18's cable stretch
    e = Δl_mt − Δl(ξ) − r·θ_m/k_gear changes with θ_m alone and T = k_c·e gives k_c.
``staircase`` (pulley-loss split)
    A held up-and-down tension staircase (1 N → 2, 4, 7, 11, 15, 19, 24 N and back down,
    as §5.2's but reached by slow open-loop current ramps that stop on the tension
    sensor, each level held by a proportional hold of the motor angle that stops the
    motor without turning it back): every level is approached monotonically, so its pair
    lies on its friction branch; after the top reversal the ramp goes on until the KSF50
    shows the pulley sliding. Per held level the KSF50 reading (the spring-side tension
    with the *nominal* mechanism) and the BSLS-1.

The current commands come from one compiled rig script (:class:`RigScript`): a list of
current ramps, holds, steps and sets, each ending on a trigger from a sensor (the speed
estimated from the encoder, the tension, the motor's or the pulley's motion) or a
timeout — what a rig's script does; the stick phase runs the motor position loop
(:class:`~nseca.control.position.MotorPositionController`, the paper configuration's
gains, a friction feedforward from the nominal values). Thresholds, rates and levels come
from the nominal values (profile and mechanism), never from the plant's true ones.
The fits are :func:`nseca.identify.rig.identify_rig`.

On a device (a setup whose runner is a :class:`~nseca.sim.realtime.DeviceRunner`) every
phase runs through the runner, each starting where the last one left the rig; the stick
phase's position reference is relative to the angle it starts at, and the runner
preloads the rig to a phase's starting tension with :func:`preload_script` (``move``
segments: the position loop at a set motor speed) where it is more than 1 N off —
after the taut ramps, whose paying-out end leaves the cable slack, before ``stick``.

Duration: ≈ 45–55 s of plant time for the paper's mechanisms (≈ 60 s for a soft
1.5 N/mm spring; each phase ends when its script does); ≈ 0.3 s of wall time in a warm
process, ≈ 5 s in a fresh one (the engine compiles its loop for each controller type).
SI units.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numba as nb
import numpy as np

from nseca.actuator import Plant
from nseca.actuator import kernels as kn
from nseca.control.pid import (
    CMD,
    PID_PARAMS,
    PID_STATE,
    CompiledController,
    M,
    output_layout,
    pid_params,
)
from nseca.control.position import (
    MotorPositionController,
    position_loop_reset,
    position_loop_step,
)
from nseca.errors import ParameterError
from nseca.hardware import HardwareProfile
from nseca.layout import Layout
from nseca.mechanism import TriangularSpringMechanism
from nseca.sim.engine import register_loop, simulate, tick_loop
from nseca.sim.experiments.gains import PAPER_GAINS
from nseca.sim.experiments.spec import Experiment, Metric, PaperRef, values
from nseca.sim.runlog import RunLog

__all__ = ["MODEL_PHASES", "PHASES", "PROTOCOL", "SCRIPT_TAIL", "Nominal", "RigPreload",
           "RigProtocolResult", "RigScript", "Segment", "plant_truth", "preload_script",
           "run_identify_rig", "run_phases", "write_rig_logs"]

#: The protocol's phases, in the order they run.
PHASES = ("free-run", "taut-ramps", "stick", "staircase")
#: The phases a controller's model constants come from (k_t, J, motor friction, η, k_c:
#: :meth:`ExperimentSetup.rig_identification
#: <nseca.sim.experiments.setup.ExperimentSetup.rig_identification>`); ``staircase``
#: gives the pulley-loss split alone, which no controller uses.
MODEL_PHASES = PHASES[:3]

# --- the rig script: a compiled interpreter of current segments ------------------------

#: Segment kinds: ramp the current at ``rate`` until the trigger (or the timeout); hold it
#: for ``timeout`` s; hold the motor angle where the segment began (the position loop,
#: paper Fig. 7b, starting bumplessly from the present current) for ``timeout`` s; set
#: the current to ``value``; remember it (mark); move it to mark + ``value``·(current −
#: mark) (a step relative to the mark); end (hold the present current); move the motor
#: at ``rate`` [rad/s] (the position loop tracking θ where the segment began + rate·t;
#: θ_m increasing pays out) until the trigger (or the timeout).
RAMP, HOLD, HOLD_ANGLE, SET, MARK, FRACTION, END, MOVE = range(8)
#: Triggers of a ramp: none (timeout only); the speed in the ramp's direction ≥ threshold
#: (|ω̂| for a zero rate) and |ω̂| ≤ threshold [rad/s]; T ≥ / ≤ threshold [N]; the motor
#: moved by ≥ threshold [rad] in the ramp's direction (a positive current winds in,
#: θ_m decreasing) from its extreme since the segment began; the KSF50 reading moved by ≥
#: threshold [m] the way the ramp drives the spring (winding in compresses it) from its
#: extreme since the segment began (the pulley slides).
NEVER, SPEED_ABOVE, SPEED_BELOW, TENSION_ABOVE, TENSION_BELOW, MOVED, SPRING_MOVED = range(7)
_KINDS = {"ramp": RAMP, "hold": HOLD, "hold_angle": HOLD_ANGLE, "set": SET, "mark": MARK,
          "fraction": FRACTION, "end": END, "move": MOVE}
_TRIGGERS = {None: NEVER, "speed_above": SPEED_ABOVE, "speed_below": SPEED_BELOW,
             "tension_above": TENSION_ABOVE, "tension_below": TENSION_BELOW,
             "moved": MOVED, "spring_moved": SPRING_MOVED}

#: One row of the script table.
SCRIPT_TABLE = Layout("RigScriptTable", ["kind", "rate", "value", "trigger", "threshold",
                                         "timeout"])
#: The script's constants: current clamp [A], tension guard [N] (above it the script
#: ends at 0 A), the speed estimate's window [ticks], the control period [s], the
#: position loop of ``hold_angle``.
SCRIPT_PARAMS = Layout("RigScriptParams", ["current_max", "tension_max", "window", "dt",
                                           ("pid", PID_PARAMS)])
_WINDOW_MAX = 64
#: Seconds a script's run goes on after its end (``done``).
SCRIPT_TAIL = 0.05
#: Its memory: the current, the segment, its start (tick, angle) and the extremes of the
#: angle and the KSF50 reading since, the mark, the speed estimate, done, the encoder ring
#: buffer, the position loop.
SCRIPT_STATE = Layout("RigScriptState", [
    "current", "segment", "seg_tick", "seg_theta", "theta_min", "theta_max", "spring_min",
    "spring_max", "mark", "speed", "done", "filled", "ring_pos", ("ring", _WINDOW_MAX),
    ("pid", PID_STATE)])
#: Its outputs: the command, the segment index, the speed estimate [rad/s], done (1/0).
SCRIPT_OUTPUT = output_layout("RigScriptOutput", ["segment", "speed", "done"])
ST = SCRIPT_TABLE.index
SP = SCRIPT_PARAMS.index
SS = SCRIPT_STATE.index
SO = SCRIPT_OUTPUT.index
_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}


@nb.njit(**_JIT)
def _begin(state, params, table, k, meas):
    """Enter segment ``state.segment`` at tick ``k``."""
    th = meas[M.motor_angle]
    s = meas[M.spring_deflection]
    state[SS.seg_tick] = k
    state[SS.seg_theta] = th
    state[SS.theta_min] = th
    state[SS.theta_max] = th
    state[SS.spring_min] = s
    state[SS.spring_max] = s
    j = int(state[SS.segment])
    if j < table.shape[0] and (table[j, ST.kind] == HOLD_ANGLE or table[j, ST.kind] == MOVE):
        position_loop_reset(state, SS.pid, params, SP.pid, th, th, state[SS.current])


@nb.njit(**_JIT)
def _fired(state, params, table, j, k, meas):
    """Whether ramp/hold segment ``j`` ends at tick ``k``."""
    elapsed = (k - state[SS.seg_tick]) * params[SP.dt]
    if elapsed >= table[j, ST.timeout] - 1e-12:
        return True
    if table[j, ST.kind] != RAMP and table[j, ST.kind] != MOVE:
        return False
    trig = table[j, ST.trigger]
    thr = table[j, ST.threshold]
    rate = table[j, ST.rate]
    # direction of θ_m the segment drives: a rising current winds in (θ_m decreasing); a
    # move's rate is dθ_m/dt itself
    d = -1.0 if rate > 0.0 else (1.0 if rate < 0.0 else 0.0)
    if table[j, ST.kind] == MOVE:
        d = -d
    th = meas[M.motor_angle]
    s = meas[M.spring_deflection]
    tension = meas[M.tension]
    w = params[SP.window]
    speed = state[SS.speed] if state[SS.filled] >= w else math.nan
    if trig == SPEED_ABOVE:
        return (d * speed if d != 0.0 else abs(speed)) >= thr
    if trig == SPEED_BELOW:
        return abs(speed) <= thr
    if trig == TENSION_ABOVE:
        return tension >= thr
    if trig == TENSION_BELOW:
        return tension <= thr
    if trig == MOVED:
        if d > 0.0:
            return th - state[SS.theta_min] >= thr
        if d < 0.0:
            return state[SS.theta_max] - th >= thr
        return abs(th - state[SS.seg_theta]) >= thr
    if trig == SPRING_MOVED:  # winding in (d < 0) compresses the spring: the reading grows
        if d < 0.0:
            return s - state[SS.spring_min] >= thr
        return state[SS.spring_max] - s >= thr
    return False


@nb.njit(**_JIT)
def _script_kernel(t, k, meas, state, params, table, out):
    theta = meas[M.motor_angle]
    s = meas[M.spring_deflection]
    # speed estimate: the encoder's change over the window
    w = int(params[SP.window])
    pos = int(state[SS.ring_pos])
    if state[SS.filled] >= w:
        state[SS.speed] = (theta - state[SS.ring + pos]) / (w * params[SP.dt])
    state[SS.ring + pos] = theta
    state[SS.ring_pos] = (pos + 1) % w
    if state[SS.filled] < w:
        state[SS.filled] += 1
    state[SS.theta_min] = min(state[SS.theta_min], theta)
    state[SS.theta_max] = max(state[SS.theta_max], theta)
    if s == s:
        state[SS.spring_min] = min(state[SS.spring_min], s)
        state[SS.spring_max] = max(state[SS.spring_max], s)
    n = table.shape[0]
    if meas[M.tension] > params[SP.tension_max]:  # the guard: stop driving
        state[SS.done] = 1.0
        state[SS.current] = 0.0
    while state[SS.done] < 0.5:
        j = int(state[SS.segment])
        if j >= n:
            state[SS.done] = 1.0
            break
        kind = table[j, ST.kind]
        if kind == SET:
            state[SS.current] = table[j, ST.value]
        elif kind == MARK:
            state[SS.mark] = state[SS.current]
        elif kind == FRACTION:
            state[SS.current] = state[SS.mark] + table[j, ST.value] * (
                state[SS.current] - state[SS.mark])
        elif kind == END:
            state[SS.done] = 1.0
            break
        elif not _fired(state, params, table, j, k, meas):
            if kind == RAMP:
                state[SS.current] += table[j, ST.rate] * params[SP.dt]
            elif kind == HOLD_ANGLE:
                state[SS.current] = position_loop_step(state, SS.pid, params, SP.pid,
                                                       state[SS.seg_theta], theta, 0.0)
            elif kind == MOVE:
                target = state[SS.seg_theta] + table[j, ST.rate] * (
                    k - state[SS.seg_tick]) * params[SP.dt]
                state[SS.current] = position_loop_step(state, SS.pid, params, SP.pid,
                                                       target, theta, 0.0)
            break
        state[SS.segment] = j + 1
        _begin(state, params, table, k, meas)
    lim = params[SP.current_max]
    i = min(max(state[SS.current], -lim), lim)
    state[SS.current] = i
    out[CMD.current] = i
    out[CMD.enabled] = 1.0
    out[SO.segment] = state[SS.segment]
    out[SO.speed] = state[SS.speed]
    out[SO.done] = state[SS.done]


@nb.njit(**_JIT)
def _script_reset(t, k, meas, state, params, table):
    state[SS.current] = 0.0
    state[SS.segment] = 0.0
    _begin(state, params, table, k, meas)


@nb.njit(cache=True, nogil=True)
def _script_loop(plant, control, logs, n_ticks):
    """The engine's tick loop for :class:`RigScript` (cached:
    :func:`nseca.sim.engine.register_loop`)."""
    return tick_loop(_script_kernel, _script_reset, plant, control, logs, n_ticks)


register_loop(_script_kernel, _script_reset, _script_loop)


@dataclass(frozen=True)
class Segment:
    """One step of a :class:`RigScript`: ``kind`` (``ramp``, ``hold``, ``hold_angle``,
    ``set``, ``mark``, ``fraction``, ``end``, ``move``), ``rate`` [A/s] of a ramp
    ([rad/s] of a move), ``value`` (the current [A] of ``set``, the factor of
    ``fraction``), the ``trigger`` that ends a ramp or a move (``speed_above``/
    ``speed_below`` [rad/s], ``tension_above``/``tension_below`` [N], ``moved`` [rad],
    ``spring_moved`` [m], or None) with its ``threshold``, and ``timeout`` [s] (a hold's
    duration; a ramp or move that does not trigger ends there). ``label``: what the
    segment is for (kept in the log's meta)."""

    kind: str
    rate: float = 0.0
    value: float = 0.0
    trigger: str | None = None
    threshold: float = 0.0
    timeout: float = math.inf
    label: str = ""

    def __post_init__(self) -> None:
        if self.kind not in _KINDS:
            raise ParameterError("kind", self.kind, f"one of {sorted(_KINDS)}", owner="Segment")
        if self.trigger not in _TRIGGERS:
            raise ParameterError("trigger", self.trigger,
                                 f"one of {sorted(k for k in _TRIGGERS if k)} or None",
                                 owner="Segment")
        for name in ("rate", "value", "threshold"):
            if not math.isfinite(getattr(self, name)):
                raise ParameterError(name, getattr(self, name), "finite", owner="Segment")
        if not self.timeout > 0:
            raise ParameterError("timeout", self.timeout, "> 0 s", owner="Segment")
        if self.kind in ("ramp", "move") and self.trigger is None and \
                math.isinf(self.timeout):
            raise ParameterError("timeout", self.timeout, f"finite for a {self.kind} "
                                 "without a trigger", owner="Segment")
        if self.kind in ("hold", "hold_angle") and math.isinf(self.timeout):
            raise ParameterError("timeout", self.timeout, "finite for a hold (its duration)",
                                 owner="Segment")

    @property
    def max_duration(self) -> float:
        return self.timeout if self.kind in ("ramp", "hold", "hold_angle", "move") else 0.0

    def row(self) -> np.ndarray:
        return SCRIPT_TABLE.pack({"kind": _KINDS[self.kind], "rate": self.rate,
                                  "value": self.value, "trigger": _TRIGGERS[self.trigger],
                                  "threshold": self.threshold,
                                  "timeout": min(self.timeout, 1e9)}, owner="Segment")

    def to_dict(self) -> dict[str, Any]:
        return {"kind": self.kind, "rate": self.rate, "value": self.value,
                "trigger": self.trigger, "threshold": self.threshold,
                "timeout": self.timeout if math.isfinite(self.timeout) else None,
                "label": self.label}


class RigScript(CompiledController):
    """Current commands as a rig script: the :class:`Segment` list run in order, each
    ending on its sensor trigger or its timeout; after the last one the current is held
    (when the tension exceeds ``tension_max`` it is set to 0 A). The speed is estimated
    from the encoder over ``window`` ticks. ``hold_angle`` and ``move`` run the position
    loop with ``position_gains`` (k_p, k_i, k_d, the derivative on the error; default
    the paper configuration's k_p alone: a proportional hold stops the motor without
    pulling it back, so a held level is approached monotonically and stays on its
    friction branch); the other segments are open-loop currents. Logs ``ctrl_segment``,
    ``ctrl_speed`` and ``ctrl_done``."""

    def __init__(self, segments: list[Segment], dt: float, *, current_max: float,
                 tension_max: float, window: int = 10,
                 position_gains: tuple[float, float, float] | None = None) -> None:
        if not segments:
            raise ParameterError("segments", segments, "at least one Segment",
                                 owner="RigScript")
        if not (isinstance(window, int) and 1 <= window <= _WINDOW_MAX):
            raise ParameterError("window", window, f"an integer in [1, {_WINDOW_MAX}]",
                                 owner="RigScript")
        if not (math.isfinite(current_max) and current_max > 0):
            raise ParameterError("current_max", current_max, "finite and > 0 A",
                                 owner="RigScript")
        self.segments = tuple(segments)
        table = np.array([s.row() for s in self.segments])
        kp, ki, kd = position_gains or (PAPER_GAINS.pos_kp, 0.0, 0.0)
        pid = pid_params(kp, ki, kd, dt=dt, output_limits=(-current_max, current_max),
                         derivative_on="error", owner="RigScript")
        params = SCRIPT_PARAMS.pack({"current_max": current_max, "tension_max": tension_max,
                                     "window": window, "dt": dt, "pid": pid},
                                    owner="RigScript")
        super().__init__(_script_kernel, _script_reset, params, SCRIPT_STATE, dt, table,
                         output_names=SCRIPT_OUTPUT)
        # a run ends SCRIPT_TAIL s after the script's end (no plant time is spent on the
        # timeouts it did not use)
        self.end_output = "done"
        self.end_delay = round(SCRIPT_TAIL / dt)

    @property
    def max_duration(self) -> float:
        """The longest the script can run [s]: the sum of its timeouts."""
        return float(sum(s.max_duration for s in self.segments))


# --- the protocol ------------------------------------------------------------------------

#: Fraction of the nominal no-load speed the free run reaches.
FREE_RUN_SPEED = 0.55
#: Speed [rad/s] that counts as "turning" (breakaway) and as "stopped" in the free run.
BREAKAWAY_SPEED = 20.0
#: Slack [m] the free run pays out first (its paying-out half adds as much as its
#: winding-in half takes back).
INITIAL_SLACK = 0.02
#: Tension rate [N/s] of the slow ramps (taut-ramps; the staircase between levels).
RAMP_TENSION_RATE = 5.0
STAIR_TENSION_RATE = 8.0
#: Current rate [A/s] while crossing the motor's stick band, and the motion [rad] that
#: ends the crossing.
BAND_RATE = 0.1
#: Current rate [A/s] that slows the motor before a held level.
DECEL_RATE = 0.2
#: The staircase: levels [N] up (and back down), each held HOLD s.
STAIR_LEVELS = (2.0, 4.0, 7.0, 11.0, 15.0, 19.0, 24.0)
STAIR_HOLD = 0.4
#: The last WINDOW s of every hold are the level's pair.
STAIR_WINDOW = 0.2
#: KSF50 travel [m] after the top reversal that shows the pulley slides (unloading).
SLIDE_TRAVEL = 3e-4
#: Preload [N] the taut phases start from.
PRELOAD = 1.0
#: The stick phase: start tension [N], second level [N], dither amplitude [rad], period
#: [s] and cycles, the position loop's ramp speed [rad/s] between the levels.
STICK_START = 8.0
STICK_LEVEL = 20.0
STICK_DITHER = 0.3
STICK_PERIOD = 1.0
STICK_CYCLES = 2
STICK_SPEED = 150.0


@dataclass(frozen=True)
class Nominal:
    """The nominal values the protocol is designed from (a datasheet and the design;
    never the plant's true values)."""

    profile: HardwareProfile
    mechanism: TriangularSpringMechanism

    @property
    def rn(self) -> float:
        """r/k_gear [m/rad]."""
        return self.profile.wheel.radius / self.profile.reducer.ratio

    @property
    def kt(self) -> float:
        return self.profile.motor.torque_constant

    @property
    def eta(self) -> float:
        return self.profile.reducer.efficiency

    @property
    def moving_speed(self) -> float:
        """Speed [rad/s] that shows the motor turning: 2·ω_ε (the friction's regularization
        speed), at least 10 rad/s."""
        return max(10.0, 2.0 * self.profile.motor.friction_speed)

    def band(self, tension: Any) -> tuple[Any, Any]:
        """The motor's stick band at ``tension`` [N] (a number or an array), nominal: the
        currents [A] at which it starts paying out and winding in (Eq. 17 + 23 with the
        reducer model)."""
        t = tension * self.rn
        c = self.profile.motor.coulomb_friction
        return ((t * (2.0 - 1.0 / self.eta) - c) / self.kt, (t / self.eta + c) / self.kt)

    def band_width(self, tension: float) -> float:
        """Width [A] of the motor's nominal stick band at ``tension`` [N]."""
        lo, hi = self.band(tension)
        return hi - lo

    @property
    def breakaway_current(self) -> float:
        """τ_c/k_t [A]: the free motor's breakaway current."""
        return self.profile.motor.coulomb_friction / self.kt

    def slope_in(self) -> float:
        """dI/dT winding in [A/N]: r/(k_gear·η·k_t)."""
        return self.rn / (self.eta * self.kt)

    def slope_out(self) -> float:
        """dI/dT paying out [A/N]: (r/k_gear)(2 − 1/η)/k_t (at least 0.2·r/(k_gear·k_t))."""
        return self.rn * max(2.0 - 1.0 / self.eta, 0.2) / self.kt

    @property
    def top_tension(self) -> float:
        """The protocol's top tension [N]: 24 N, less for a weak mechanism or sensor."""
        return float(min(24.0, 0.4 * self.mechanism.peak_tension,
                         0.5 * self.profile.tension_sensor.range))

    @property
    def tension_guard(self) -> float:
        return float(min(1.5 * self.top_tension + 2.0, 0.8 * self.mechanism.peak_tension,
                         0.9 * self.profile.tension_sensor.range))

    def cable_taken(self, tension: float) -> float:
        """Cable [m] the motor winds in from 0 N to ``tension`` [N] at a fixed end (Eq. 18
        with the nominal mechanism and cable): Δl(ξ(T)) + T/k_c (0 for T ≤ 0)."""
        f = max(float(tension), 0.0)
        m = self.mechanism
        return float(m.extension(m.xi_from_tension(f))) + f / self.profile.cable.stiffness

    def holding_current(self, tension: float) -> float:
        """Frictionless holding current [A] of ``tension``: F·r/(k_gear·k_t)."""
        return tension * self.rn / self.kt


def _script(nominal: Nominal, segments: list[Segment],
            position_gains: tuple[float, float, float] | None = None) -> RigScript:
    return RigScript(segments, nominal.profile.control_period,
                     current_max=nominal.profile.driver.current_limit,
                     tension_max=nominal.tension_guard, position_gains=position_gains)


def free_run_script(nominal: Nominal) -> list[Segment]:
    """Phase ``free-run`` (module docstring): paying out first (it adds slack), then
    winding in, each direction: breakaway, slow ramp to ``FREE_RUN_SPEED``·ω_nl, hold,
    a step to half the excess current over breakaway and back, slow ramp to rest."""
    c0 = nominal.breakaway_current
    top = FREE_RUN_SPEED * nominal.profile.no_load_speed
    slow = max(0.02, 0.4 * c0)  # A/s
    # timeouts: twice what the nominal motor needs, + 0.5 s
    t_break = 1.5 * c0 / BAND_RATE + 0.5
    t_ramp = 2.0 * nominal.profile.motor.viscous_friction * top / nominal.kt / slow + 0.5
    # first pay out the slack the winding-in half will take back (from 0 N: taut, unloaded)
    segs = [Segment("set", value=-0.5 * c0, label="slack: start"),
            Segment("ramp", rate=-BAND_RATE, trigger="speed_above", threshold=0.5 * top,
                    timeout=t_break + 0.5 * top * nominal.profile.motor.viscous_friction
                    / nominal.kt / BAND_RATE, label="slack: breakaway"),
            Segment("ramp", rate=0.0, trigger="moved", threshold=INITIAL_SLACK / nominal.rn,
                    timeout=4.0 * INITIAL_SLACK / nominal.rn / top + 1.0,
                    label="slack: pay out"),
            Segment("set", value=0.0),
            Segment("hold", timeout=0.3, label="slack: stop")]
    for d, name in ((-1.0, "paying out"), (1.0, "winding in")):
        segs += [
            Segment("set", value=0.5 * d * c0, label=f"{name}: start"),
            Segment("ramp", rate=d * BAND_RATE, trigger="speed_above",
                    threshold=BREAKAWAY_SPEED, timeout=t_break, label=f"{name}: breakaway"),
            Segment("mark"),
            Segment("ramp", rate=d * slow, trigger="speed_above", threshold=top,
                    timeout=t_ramp, label=f"{name}: ramp up"),
            Segment("hold", timeout=0.6, label=f"{name}: steady"),
            Segment("fraction", value=0.5),
            Segment("hold", timeout=0.6, label=f"{name}: step down"),
            Segment("fraction", value=2.0),
            Segment("hold", timeout=0.6, label=f"{name}: step up"),
            Segment("ramp", rate=-d * slow, trigger="speed_below",
                    threshold=BREAKAWAY_SPEED, timeout=t_ramp, label=f"{name}: ramp down"),
            Segment("set", value=0.0),
            Segment("hold", timeout=0.3, label=f"{name}: stop"),
        ]
    return [*segs, Segment("end")]


def taut_ramps_script(nominal: Nominal) -> list[Segment]:
    """Phase ``taut-ramps``: from the preload, wind in slowly to the top tension, cross the
    motor's stick band, pay out slowly to 2 N (``RAMP_TENSION_RATE`` N/s, nominal)."""
    top, low = nominal.top_tension, min(2.0, 0.1 * nominal.top_tension)
    r_in = RAMP_TENSION_RATE * nominal.slope_in()
    r_out = RAMP_TENSION_RATE * nominal.slope_out()
    t_band = 1.5 * nominal.band_width(top) / BAND_RATE + 0.5
    t_ramp = 2.0 * top / RAMP_TENSION_RATE + 1.0
    moving = nominal.moving_speed
    return [
        Segment("set", value=nominal.holding_current(PRELOAD), label="preload"),
        Segment("ramp", rate=BAND_RATE, trigger="speed_above", threshold=moving,
                timeout=t_band, label="winding in: breakaway"),
        Segment("ramp", rate=r_in, trigger="tension_above", threshold=top,
                timeout=t_ramp, label="winding in"),
        Segment("ramp", rate=-BAND_RATE, trigger="speed_above", threshold=moving,
                timeout=t_band, label="reversal"),
        Segment("ramp", rate=-r_out, trigger="tension_below", threshold=low,
                timeout=t_ramp, label="paying out"),
        Segment("end"),
    ]


def staircase_script(nominal: Nominal) -> list[Segment]:
    """Phase ``staircase``: the levels of ``STAIR_LEVELS`` (below the top tension) reached
    by slow current ramps that stop on the tension sensor, each held ``STAIR_HOLD`` s by
    a proportional angle hold (the motor stops without turning back), up then down; after
    each hold the ramp resumes from the current it had reached; after the top reversal the
    ramp goes on until the KSF50 shows the pulley sliding (``SLIDE_TRAVEL``), so that
    every unloading level lies on its branch."""
    top = nominal.top_tension
    levels = [lv for lv in STAIR_LEVELS if lv < top - 1e-9] + [top]
    r_in = STAIR_TENSION_RATE * nominal.slope_in()
    r_out = STAIR_TENSION_RATE * nominal.slope_out()
    t_band = 1.5 * nominal.band_width(top) / BAND_RATE + 0.5
    moving = nominal.moving_speed

    def t_step(gap: float) -> float:
        return 2.0 * gap / STAIR_TENSION_RATE + 1.0

    segs = [Segment("set", value=nominal.holding_current(PRELOAD), label="preload"),
            Segment("ramp", rate=BAND_RATE, trigger="speed_above", threshold=moving,
                    timeout=t_band, label="breakaway")]
    for lv, prev in zip(levels, [PRELOAD, *levels[:-1]], strict=True):
        segs += [Segment("ramp", rate=r_in, trigger="tension_above", threshold=lv,
                         timeout=t_step(lv - prev), label=f"to {lv:g} N"),
                 Segment("mark"),
                 Segment("ramp", rate=-DECEL_RATE, trigger="speed_below", threshold=moving,
                         timeout=0.5, label="slow down"),
                 Segment("hold_angle", timeout=STAIR_HOLD, label=f"loading {lv:g}"),
                 Segment("fraction", value=0.0)]
    segs += [Segment("ramp", rate=-BAND_RATE, trigger="speed_above", threshold=moving,
                     timeout=t_band, label="reversal"),
             Segment("ramp", rate=-r_out, trigger="spring_moved", threshold=SLIDE_TRAVEL,
                     timeout=t_step(top), label="until the pulley slides")]
    for lv, prev in zip(levels[-2::-1], levels[:0:-1], strict=True):
        segs += [Segment("ramp", rate=-r_out, trigger="tension_below", threshold=lv,
                         timeout=t_step(prev - lv), label=f"to {lv:g} N"),
                 Segment("mark"),
                 Segment("ramp", rate=DECEL_RATE, trigger="speed_below", threshold=moving,
                         timeout=0.5, label="slow down"),
                 Segment("hold_angle", timeout=STAIR_HOLD, label=f"unloading {lv:g}"),
                 Segment("fraction", value=0.0)]
    return [*segs, Segment("end")]


#: Tension [N] below which the cable counts as slack for a preload (the BSLS-1's reading
#: of a slack cable is noise around 0 N, which a "below 0 N" trigger might never see).
PRELOAD_FLOOR = 0.3
#: Motor speeds [rad/s] of a preload: taking up slack, and approaching the tension.
TAKE_UP_SPEED = 300.0
APPROACH_SPEED = 60.0
#: Seconds a preload holds its tension (position hold) before its run's controller starts.
PRELOAD_HOLD = 0.3


def preload_script(nominal: Nominal, tension: float, target: float) -> list[Segment]:
    """A rig script that brings the cable from ``tension`` [N] (the BSLS-1's reading now)
    to ``target`` [N] at a fixed end, as a rig's operator would before a run: the motor
    position loop moves the motor at a set speed — a slack cable taken up at
    ``TAKE_UP_SPEED`` until the tension sensor reads ``PRELOAD_FLOOR``, then
    ``APPROACH_SPEED`` winding in until it reads ``target`` (or paying out until it
    reads max(``target``, ``PRELOAD_FLOOR``)) — and holds the angle ``PRELOAD_HOLD`` s.
    A speed, not a current, so that a slack cable does not let the motor run away and
    hit the spring at speed. Timeouts from the nominal Eq. 18 (twice the angle, + 1 s)."""
    for name, v in (("tension", tension), ("target", target)):
        if not math.isfinite(v):
            raise ParameterError(name, v, "a finite tension in N", owner="preload_script")
    if not 0.0 <= target <= nominal.tension_guard:
        raise ParameterError("target", target, f"in [0, {nominal.tension_guard:.4g}] N (the "
                             "protocol's tension guard)", owner="preload_script")
    length = nominal.cable_taken

    def timeout(gap_m: float, speed: float) -> float:
        return 2.0 * abs(gap_m) / nominal.rn / speed + 1.0

    segs = [Segment("set", value=0.0, label="preload")]
    if target > tension:
        if tension < PRELOAD_FLOOR:
            segs.append(Segment("move", rate=-TAKE_UP_SPEED, trigger="tension_above",
                                threshold=PRELOAD_FLOOR, label="taking up slack",
                                timeout=timeout(2.0 * INITIAL_SLACK, TAKE_UP_SPEED)))
        segs.append(Segment("move", rate=-APPROACH_SPEED, trigger="tension_above",
                            threshold=target, label=f"winding in to {target:g} N",
                            timeout=timeout(length(target) - length(tension),
                                            APPROACH_SPEED)))
    else:
        segs.append(Segment("move", rate=APPROACH_SPEED, trigger="tension_below",
                            threshold=max(target, PRELOAD_FLOOR),
                            label=f"paying out to {target:g} N",
                            timeout=timeout(length(tension) - length(target),
                                            APPROACH_SPEED)))
    return [*segs, Segment("hold_angle", timeout=PRELOAD_HOLD, label=f"hold {target:g} N"),
            Segment("end")]


@dataclass(frozen=True)
class RigPreload:
    """What :class:`~nseca.sim.realtime.DeviceRunner` calls to preload a rig at a fixed
    end: ``preload(tension, target)`` is the :class:`RigScript` of
    :func:`preload_script` with these nominal values."""

    nominal: Nominal

    def __call__(self, tension: float, target: float) -> RigScript:
        # a P loop on the free motor is an undamped oscillator (ω_n = √(k_p·k_t/J) ≈
        # 300 rad/s, ζ ≈ 0.01 from the viscous friction): the paper's k_d on the error
        # damps it (ζ ≈ 0.7) without a lag at the move's constant speed
        return _script(self.nominal, preload_script(self.nominal, tension, target),
                       position_gains=(PAPER_GAINS.pos_kp, 0.0, PAPER_GAINS.pos_kd))


def _run_script(run: Any, plant: Plant, nominal: Nominal, segments: list[Segment],
                phase: str, seed: int, state: np.ndarray) -> RunLog:
    script = _script(nominal, segments)
    meta = {"protocol": "identify-rig", "phase": phase, "end_position": 0.0,
            "script": [s.to_dict() for s in segments]}
    return run(plant, script, script.max_duration + 0.1, initial_state=state, seed=seed,
               meta=meta)


def _windows(log: RunLog, segments: list[Segment]) -> list[list[Any]]:
    """(t_begin, t_end, branch, level) of every staircase hold that ran (its last
    ``STAIR_WINDOW`` s)."""
    seg = np.asarray(log["ctrl_segment"])
    t = log.t
    out: list[list[Any]] = []
    for j, s in enumerate(segments):
        if s.kind != "hold_angle" or not s.label.startswith(("loading", "unloading")):
            continue
        rows = np.flatnonzero(seg == j)
        if rows.size < 2:
            continue
        t1 = float(t[rows[-1]])
        branch, level = s.label.split()
        out.append([max(float(t[rows[0]]), t1 - STAIR_WINDOW), t1, branch, float(level)])
    return out


def stick_reference(nominal: Nominal, theta0: float, dt: float
                    ) -> tuple[np.ndarray, np.ndarray]:
    """(θ_ref, i_ff) per tick of phase ``stick``: a settle, a triangle dither of
    ±``STICK_DITHER``/2 around θ0 (the pulley at rest inside its band), a ramp winding in
    to ``STICK_LEVEL`` (nominal), a settle and a dither paying out from there (into the
    band, away from the loading edge). The feedforward is 80 % of the way from the middle
    of the motor's nominal stick band to its edge in the direction of motion (the
    position loop then needs to supply little more than the tracking)."""
    rn = nominal.rn
    lv1 = min(STICK_START, 0.4 * nominal.top_tension)
    lv2 = min(STICK_LEVEL, 0.85 * nominal.top_tension)

    def theta_of(tension: float) -> float:  # Eq. 18 with the nominal cable, end at 0
        return -nominal.cable_taken(tension) / rn

    d_theta = theta_of(lv2) - theta_of(lv1)
    n_settle = round(0.3 / dt)
    n_dither = round(STICK_PERIOD * STICK_CYCLES / dt)
    # a cosine ramp (mean speed STICK_SPEED): no overshoot at its end, which would pull
    # the tension back across the pulley's band
    n_ramp = round(abs(d_theta) / STICK_SPEED / dt)
    x = (np.arange(n_dither) * dt / STICK_PERIOD) % 1.0
    tri = 1.0 - np.abs(2.0 * x - 1.0)  # 0 → 1 → 0
    th2 = theta0 + d_theta
    ref = np.concatenate([np.full(n_settle, theta0), theta0 + STICK_DITHER * (tri - 0.5),
                          theta0 + d_theta * 0.5 * (1.0 - np.cos(np.linspace(0.0, np.pi,
                                                                            n_ramp))),
                          np.full(n_settle, th2), th2 + 0.05 + STICK_DITHER * tri,
                          np.full(n_settle, th2 + 0.05)])
    tension = np.concatenate([np.full(n_settle + n_dither, lv1),
                              np.linspace(lv1, lv2, n_ramp),
                              np.full(2 * n_settle + n_dither, lv2)])
    lo, hi = nominal.band(tension)  # linear in the tension: arrays work
    mid = 0.5 * (lo + hi)
    slope = np.gradient(ref)
    ff = np.where(slope < -1e-12, mid + 0.8 * (hi - mid),
                  np.where(slope > 1e-12, mid + 0.8 * (lo - mid), mid))
    return ref, ff


@dataclass(frozen=True)
class RigProtocolResult:
    """The ``identify-rig`` experiment's result: the phases' logs (``meta["phase"]``), the
    identification from them with the nominal values
    (:class:`~nseca.identify.rig.RigIdentification`), the simulated plant's true values
    of the same quantities (for validation only: no controller reads them), the
    protocol's plant time [s] (per phase and in all) and wall time [s] (simulation and
    fits)."""

    logs: tuple[RunLog, ...] = field(repr=False)
    identification: Any
    truth: dict[str, float]
    duration_s: float
    wall_time_s: float
    phase_durations_s: dict[str, float]

    @property
    def metrics(self) -> dict[str, float]:
        return {**self.identification.values(), "duration_s": self.duration_s,
                "wall_time_s": self.wall_time_s}

    def errors(self) -> dict[str, float]:
        """Identified − true per quantity (NaN where not identified)."""
        vals = self.identification.values()
        return {k: vals[k] - v for k, v in self.truth.items() if k in vals}

    def format(self) -> str:
        """The identification as text, with the simulated truth beside it."""
        lines = [f"experiment identify-rig — {self.duration_s:.1f} s of plant time "
                 f"({', '.join(f'{k} {v:.1f} s' for k, v in self.phase_durations_s.items())})"
                 f", {self.wall_time_s:.2f} s wall", self.identification.format(),
                 "simulated truth (validation only; no controller reads it):"]
        lines += [f"  {k:24s} {v:.6g}" for k, v in self.truth.items()]
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        return {"experiment": "identify-rig", "duration_s": self.duration_s,
                "wall_time_s": self.wall_time_s,
                "phase_durations_s": dict(self.phase_durations_s),
                "identification": self.identification.to_dict(),
                "simulated_truth": dict(self.truth), "error": self.errors()}


def plant_truth(plant: Plant, nominal: Nominal) -> dict[str, float]:
    """The simulated plant's true values of the identified quantities: β relative to the
    paper's Eq. 20 fit; the spring-rate error as the pairs see it, (1 + e)/(1 + g) − 1
    with e relative to the nominal mechanism and g the KSF50's gain error (for a
    near-linear mechanism the two act alike; g itself is ``sensor_gain_error``)."""
    from nseca.mechanism import PulleyFriction

    pr = plant.profile
    eta = pr.reducer.efficiency
    ref = PulleyFriction.paper()
    f = plant.friction
    path = getattr(pr, "path", None)
    g = 0.0 if path is None else float(path.sensor_gain_error)
    e = plant.mechanism.k / nominal.mechanism.k - 1.0
    return {"torque_constant": pr.motor.torque_constant, "efficiency": eta,
            "efficiency_winding_in": eta, "efficiency_paying_out": 2.0 - 1.0 / eta,
            "coulomb_friction": pr.motor.coulomb_friction,
            "viscous_friction": pr.motor.viscous_friction,
            "inertia": pr.motor_inertia_total, "cable_stiffness": pr.cable.stiffness,
            "spring_rate_error": (1.0 + e) / (1.0 + g) - 1.0,
            "dissipative_share": 0.0 if f is None else f.u / ref.u,
            "rod_friction": pr.pulley.coulomb_friction,
            "sensor_offset": 0.0 if path is None else float(path.sensor_offset),
            "sensor_gain_error": g}


def _nominal_and_plant(setup_or_plant: Any, nominal: Nominal | None
                       ) -> tuple[Plant, Nominal, int]:
    # (no default setup here: the setup module imports this one for its rig
    # identification, ExperimentSetup.rig_identification)
    if isinstance(setup_or_plant, Plant):
        plant, seed = setup_or_plant, 0
        nom = nominal or Nominal(plant.profile, plant.design)  # the design, not the true k
    elif hasattr(setup_or_plant, "plant") and hasattr(setup_or_plant, "profile"):
        plant, seed = setup_or_plant.plant(), int(setup_or_plant.seed)
        nom = nominal or Nominal(setup_or_plant.profile, setup_or_plant.mechanism)
    else:
        raise ParameterError("setup_or_plant", setup_or_plant,
                             "an ExperimentSetup or a Plant", owner="run_identify_rig")
    return plant, nom, seed


def run_phases(setup_or_plant: Any = None, *, seed: int | None = None,
               nominal: Nominal | None = None, phases: tuple[str, ...] = PHASES
               ) -> tuple[RunLog, ...]:
    """Run the protocol's ``phases`` (module docstring) on the plant of a setup (its
    profile and mechanism are the nominal values) or on a :class:`Plant` (nominal values:
    ``nominal``, default the plant's own profile and mechanism); one log per phase. The
    cable end is fixed at 0 (the rig's tension sensor), whatever the plant's load. A
    setup's runs go through :meth:`ExperimentSetup.run
    <nseca.sim.experiments.setup.ExperimentSetup.run>`: on the device of its runner
    (:class:`~nseca.sim.realtime.DeviceRunner`) when it has one."""
    from nseca.actuator.loads import FixedEnd

    plant, nom, seed0 = _nominal_and_plant(setup_or_plant, nominal)
    plant = plant.with_load(FixedEnd())
    # a setup's runs go where its runner sends them (the simulation, or its device)
    run = (simulate if isinstance(setup_or_plant, Plant)
           else getattr(setup_or_plant, "run", simulate))
    seed0 = seed0 if seed is None else int(seed)
    for ph in phases:
        if ph not in PHASES:
            raise ParameterError("phases", ph, f"one of {', '.join(PHASES)}",
                                 owner="run_identify_rig")
    logs = []
    for j, ph in enumerate(PHASES):
        if ph not in phases:
            continue
        s = seed0 + j
        if ph == "free-run":
            logs.append(_run_script(run, plant, nom, free_run_script(nom), ph, s,
                                    plant.initial_state(0.0)))
        elif ph == "taut-ramps":
            logs.append(_run_script(run, plant, nom, taut_ramps_script(nom), ph, s,
                                    plant.initial_state(PRELOAD)))
        elif ph == "staircase":
            segs = staircase_script(nom)
            log = _run_script(run, plant, nom, segs, ph, s, plant.initial_state(PRELOAD))
            log.meta["windows"] = _windows(log, segs)
            logs.append(log)
        else:  # stick
            dt = nom.profile.control_period
            y0 = plant.initial_state(min(STICK_START, 0.4 * nom.top_tension))
            ref, ff = stick_reference(nom, float(y0[kn.Y.theta]), dt)
            g = PAPER_GAINS
            ctl = MotorPositionController(g.pos_kp, g.pos_ki, g.pos_kd, dt=dt,
                                          current_limit=nom.profile.driver.current_limit,
                                          reference=ref, feedforward=ff,
                                          start_from_measured_current=False, relative=True)
            meta = {"protocol": "identify-rig", "phase": ph, "end_position": 0.0}
            logs.append(run(plant, ctl, (ref.size - 1) * dt, initial_state=y0, seed=s,
                            meta=meta))
    return tuple(logs)


def run_identify_rig(setup_or_plant: Any = None, *, seed: int | None = None,
                     nominal: Nominal | None = None, phases: tuple[str, ...] = PHASES
                     ) -> RigProtocolResult:
    """Run the protocol's ``phases`` (default the whole protocol; :func:`run_phases`) and
    identify the rig from their logs with the nominal values
    (:func:`nseca.identify.rig.identify_rig`; what a left-out phase gives is reported as
    not identified)."""
    from nseca.identify.rig import identify_rig

    plant, nom, _ = _nominal_and_plant(setup_or_plant, nominal)
    wall0 = time.perf_counter()
    logs = run_phases(setup_or_plant, seed=seed, nominal=nom, phases=phases)
    ident = identify_rig(logs, nom.profile, nom.mechanism)
    wall = time.perf_counter() - wall0
    durations = {str(log.meta["phase"]): float(log.t[-1]) for log in logs}
    return RigProtocolResult(logs=logs, identification=ident, truth=plant_truth(plant, nom),
                             duration_s=float(sum(durations.values())), wall_time_s=wall,
                             phase_durations_s=durations)


def write_rig_logs(result: RigProtocolResult, directory: str | Path) -> list[Path]:
    """The protocol's logs as RunLog CSV files ``identify-rig_<phase>.csv`` and the result
    as ``identify-rig.json`` in ``directory`` (each file atomically)."""
    from nseca.io.atomic import atomic_write
    from nseca.io.jsonout import dumps

    directory = Path(directory)
    paths = []
    for log in result.logs:
        p = directory / f"identify-rig_{log.meta['phase']}.csv"
        log.to_csv(p)
        paths.append(p)
    p = directory / "identify-rig.json"
    with atomic_write(p) as fh:
        fh.write(dumps(result.to_dict()))
    paths.append(p)
    return paths


PROTOCOL = Experiment(
    name="identify-rig",
    title="Rig identification: motor, reducer, cable and the pulley-loss split",
    runner=run_identify_rig, result=RigProtocolResult,
    paper=PaperRef("§4.1, §5.2, Eq. 14, 17–23", answers="the constants a controller "
                   "needs, identified on the rig with its tension sensor"),
    metrics=(
        *values(
        Metric("torque_constant", "N·m/A", "k_t (Eq. 23) from the taut current ramps"),
        Metric("efficiency", "", "the reducer's efficiency η (the plant's symmetric model)"),
        Metric("efficiency_winding_in", "", "η driving the load"),
        Metric("efficiency_paying_out", "", "back-driven efficiency (the model: 2 − 1/η)"),
        Metric("coulomb_friction", "N·m", "motor + gearhead Coulomb friction τ_c"),
        Metric("viscous_friction", "N·m·s/rad", "motor viscous friction b"),
        Metric("inertia", "kg·m²", "J at the motor shaft (Eq. 17), from the free run"),
        Metric("cable_stiffness", "N/m", "k_c from Eq. 18 while the pulley sticks"),
        Metric("spring_rate_error", "", "e: the true spring rate is (1 + e)·k nominal"),
        Metric("dissipative_share", "", "β: the pulley friction is β × the Eq. 20 fit"),
        Metric("rod_friction", "N", "the guide rod's Coulomb friction"),
        Metric("sensor_offset", "m", "the KSF50's zero error δ"),
        ),
        Metric("duration_s", "s", "plant time of the protocol (all phases)"),
        Metric("wall_time_s", "s", "wall time of the simulation and the fits"),
    ),
    controlled=False)
