"""The hardware profile: every physical value of the actuator's parts (paper §3.1, §5.1).

The paper names the parts (TECHSERVO CBL2453-2423F 24 V, 24 mm BLDC motor with a 100:1
planetary reducer, 6 mm winding wheel, Kevlar cable, KSF50 potentiometer, BSLS-1 load
cell, an MCU) but gives almost none of their electrical or mechanical constants. Each
field below carries its unit, its allowed range and the *reason* for its default value
(``HardwareProfile.describe()`` lists them; the default TOML written by :meth:`save`
carries them as comments). Every value can be replaced from a TOML file.

Physical limits come first (docs/conventions.md, "Physical limits"): the motor values
make the paper's step result
possible. With k_t = 0.0215 N·m/A at 24 V the motor's no-load speed is ≈ 10 570 rpm,
so the cable can move at ≈ 33 mm/s through the 100:1 reducer and the r = 3 mm wheel; the
0.6 N → 20 N step then needs ≥ ≈ 0.4–0.5 s (see :mod:`nseca.actuator.limits`), below the
paper's 0.65 s.

TOML layout: one table per group (``[motor]``, ``[reducer]``, ...), keys as the field
names. A file may give only some keys; the rest keep their defaults. Unknown tables/keys,
non-numeric and out-of-range values raise :class:`~nseca.errors.FileFormatError` naming the
file, the key as written (``group.field``), the value and the range, e.g.
``prof.toml: mcu.plant_substeps: 0 is not allowed: must be an integer in [1, 100000]``;
:meth:`HardwareProfile.replace` raises :class:`~nseca.errors.ParameterError` the same way
(``HardwareProfile.motor.resistance = -1.0 is not allowed: must be in (0.01, 100] Ω``).
Dimensionless fields have the unit ``"1"`` in their metadata; messages omit it.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import json
import math
import os
import tomllib
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import tomli_w

from nseca.errors import FileFormatError, ParameterError
from nseca.io.atomic import atomic_write

G0 = 9.80665  # standard gravity [m/s²], for the BSLS-1's ±20 kg range


def _f(default: float, unit: str, lo: float, hi: float, reason: str, *,
       lo_open: bool = False, integer: bool = False) -> Any:
    """A profile field with unit, range [lo, hi] (``lo_open``: lo excluded) and reason."""
    return field(default=default, metadata={"unit": unit, "lo": lo, "hi": hi,
                                            "lo_open": lo_open, "integer": integer,
                                            "reason": reason})


def _delay_field() -> Any:
    """A sensor's sample delay (same default and reason for every sensor)."""
    return _f(0, "samples", 0, 1000,
              "sample delay in control periods; 0: the MCU converts and reads it within "
              "the same tick (ADC/bus latency ≪ 1 ms); raise it to study latency",
              integer=True)


def _bound(x: float, integer: bool) -> str:
    """A range end as text: integers exactly, floats with ``:g``."""
    return str(int(x)) if integer and math.isfinite(x) else f"{x:g}"


def field_range(f: dataclasses.Field) -> str:
    """What a profile field allows, as an error states it: ``"in (0.01, 100] Ω"``, or
    ``"an integer in [1, 100000]"`` (a dimensionless field shows no unit)."""
    m = f.metadata
    unit = "" if m["unit"] == "1" else f" {m['unit']}"
    interval = (f"{'(' if m['lo_open'] else '['}{_bound(m['lo'], m['integer'])}, "
                f"{_bound(m['hi'], m['integer'])}]")
    return f"{'an integer ' if m['integer'] else ''}in {interval}{unit}"


def _validate(obj: Any, owner: str) -> None:
    for f in dataclasses.fields(obj):
        m = f.metadata
        v = getattr(obj, f.name)
        allowed = field_range(f)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ParameterError(f.name, v, f"a number {allowed}", owner=owner)
        lo, hi = m["lo"], m["hi"]
        try:
            x = float(v)
        except OverflowError:  # an int beyond float range
            x = math.inf
        if not (math.isfinite(x) and (x > lo if m["lo_open"] else x >= lo) and x <= hi) \
                or (m["integer"] and x != math.floor(x)):
            raise ParameterError(f.name, v, allowed, owner=owner)
        object.__setattr__(obj, f.name, int(x) if m["integer"] else x)


class _Group:
    """Mixin: validation on construction and dict conversion."""

    def __post_init__(self) -> None:
        _validate(self, type(self).__name__)

    def to_dict(self) -> dict[str, float]:
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}


@dataclass(frozen=True)
class MotorParams(_Group):
    """Motor (Eq. 22–23, Eq. 17): TECHSERVO CBL2453-2423F, 24 V, 24 mm BLDC."""

    resistance: float = _f(
        1.9, "Ω", 0.01, 100.0,
        "interphase (phase-to-phase) resistance r_a of Eq. 22; 24 V, 24 mm BLDCs of the "
        "25–40 W class measure 1–3 Ω (stall current ≈ 12.6 A at 24 V)", lo_open=True)
    inductance: float = _f(
        0.5e-3, "H", 1e-6, 0.1,
        "interphase inductance L_a of Eq. 22; slotted 24 mm BLDCs have 0.2–0.6 mH "
        "(electrical time constant L/R ≈ 0.26 ms)")
    torque_constant: float = _f(
        0.0215, "N·m/A", 1e-4, 10.0,
        "k_t of Eq. 23, equal to the back-EMF constant k_b in SI units (energy "
        "conservation); chosen so the no-load speed at 24 V is ≈ 10 000 rpm, the speed "
        "class the paper's 0.65 s step needs (docs/conventions.md: physical limits)")
    rotor_inertia: float = _f(
        1.3e-7, "kg·m²", 1e-10, 1e-3,
        "J_m of Eq. 17; 24 mm inner-rotor BLDCs have 1–2 g·cm²")
    viscous_friction: float = _f(
        1.0e-6, "N·m·s/rad", 0.0, 1e-2,
        "bearing and iron losses as viscous torque: 1 mN·m at 10 000 rpm")
    coulomb_friction: float = _f(
        1.2e-3, "N·m", 0.0, 1.0,
        "motor + gearhead no-load torque; with the viscous part it gives a no-load "
        "current ≈ 0.1 A, typical of small planetary gearmotors")
    rated_torque: float = _f(
        27.28e-3, "N·m", 1e-6, 10.0,
        "paper's 'rated output torque 27.28 Nm', read as 27.28 mN·m at the motor shaft "
        "(docs/conventions.md: rated torque erratum); rated current ≈ 1.27 A; "
        "informative (thermal), not a hard limit",
        lo_open=True)
    friction_speed: float = _f(
        7.0, "rad/s", 1e-3, 100.0,
        "regularization speed of the motor's Coulomb and gear friction: "
        "z/√(1 + z²), z = ω/ω_ε, replaces sign(ω); 7 rad/s = 67 rpm, 0.6 % of the no-load "
        "speed (0.2 mm/s of cable), keeps the friction non-stiff for the fixed-step "
        "integrator")


@dataclass(frozen=True)
class ReducerParams(_Group):
    """Planetary reducer between motor and winding wheel."""

    ratio: float = _f(100.0, "1", 1.0, 10000.0, "k_gear of Eq. 17–18: the paper's 100:1")
    efficiency: float = _f(
        0.73, "1", 0.1, 1.0,
        "3-stage planetary gearhead, ≈ 0.9 per stage; modelled as a load-dependent "
        "friction torque (1/η − 1)·F_c·r/k_gear opposing motion", lo_open=True)
    inertia: float = _f(
        1.0e-8, "kg·m²", 0.0, 1e-3, "gearhead inertia reflected to the motor shaft (0.1 g·cm²)")


@dataclass(frozen=True)
class WheelParams(_Group):
    """Winding wheel on the reducer's output shaft (J_W of Eq. 17)."""

    radius: float = _f(0.003, "m", 1e-4, 0.1, "r of Eq. 17–18: the paper's 6 mm diameter",
                       lo_open=True)
    inertia: float = _f(
        5.0e-8, "kg·m²", 0.0, 1e-2,
        "aluminium wheel Ø6 mm with a Ø12 mm flange (≈ 2 g), at the output shaft; "
        "reflected to the motor it is divided by k_gear²")


@dataclass(frozen=True)
class DriverParams(_Group):
    """Motor driver: supply, current limit and its own current loop (PI on current)."""

    supply_voltage: float = _f(24.0, "V", 1.0, 1000.0, "the motor's 24 V supply (paper §3.1)")
    current_limit: float = _f(
        3.0, "A", 1e-3, 100.0,
        "peak current of a small 24 V BLDC driver, ≈ 2.4× the rated current; "
        "commands are clamped to ±this", lo_open=True)
    current_bandwidth: float = _f(
        500.0, "Hz", 1.0, 1e5,
        "closed-loop bandwidth of the driver's current PI (pole–zero cancellation: "
        "K_p = L·ω_c, K_i = R·ω_c); small 24 V drivers sampling current at a 10–20 kHz "
        "PWM rate reach 0.3–1 kHz; 500 Hz is ≥ 50× the force-loop bandwidth")


@dataclass(frozen=True)
class CableParams(_Group):
    """Kevlar cable from the winding wheel through the pulleys to the end."""

    stiffness: float = _f(
        3.0e4, "N/m", 10.0, 1e8,
        "lumped stiffness of ≈ 0.4 m of Ø1 mm braided Kevlar (EA ≈ 12 kN incl. "
        "construction stretch), terminations and the load cell; a slack cable has none",
        lo_open=True)


@dataclass(frozen=True)
class PulleyParams(_Group):
    """Moving pulley and guide rod (quasi-static model, see :mod:`nseca.actuator.plant`)."""

    damping: float = _f(
        25.0, "N·s/m", 1e-3, 1e5,
        "viscous damping of the guide rod, bearing and spring; it regularizes the "
        "quasi-static (massless) pulley: relaxation time c_p/K ≤ 0.2 ms, force "
        "c_p·ξ' = 0.25 N on the spring at 10 mm/s (a plant effect, logged in d_pulley)",
        lo_open=True)
    coulomb_friction: float = _f(
        0.3, "N", 0.0, 1000.0,
        "constant dry friction of the guide rod in its linear bearing, NOT in the "
        "paper's fit (true plant only; issue 5)")
    friction_smoothing: float = _f(
        1e-4, "1", 1e-9, 1.0,
        "relative width δ/F_f of the smooth dead zone that regularizes stick–slip of the "
        "pulley friction: the friction is fully developed above a pulley speed of "
        "≈ δ/(2c_p) (≈ 0.014 mm/s at 7 N of friction); creep below breakaway ∝ δ²",
        lo_open=True)
    stop_stiffness: float = _f(
        5.0e4, "N/m", 0.0, 1e9,
        "stiffness of the end stop at ξ = 0 (spring fully compressed); soft enough for "
        "the fixed-step integrator, it only acts beyond the mechanism's stroke")


@dataclass(frozen=True)
class SpringSensorParams(_Group):
    """KSF50 linear potentiometer reading the spring compression b − ξ."""

    stroke: float = _f(0.05, "m", 1e-3, 1.0, "KSF50: 50 mm stroke (paper §5.1)", lo_open=True)
    linearity: float = _f(
        0.001, "1", 0.0, 0.1,
        "KSF50: 0.1 % linearity (of full scale), modelled as a fixed bow "
        "linearity·stroke·sin(π·s/stroke)")
    adc_bits: int = _f(12, "bit", 1, 32, "12-bit ADC of a small MCU over the full stroke",
                       integer=True)
    noise: float = _f(5.0e-6, "m", 0.0, 1e-2,
                      "RMS electrical noise, ≈ 0.4 LSB of the 12-bit ADC")
    offset: float = _f(
        0.002, "m", 0.0, 0.5,
        "mounting offset: wiper position at ξ = b, so small negative deflections stay "
        "on the track; readings beyond the track ends saturate (a potentiometer cannot "
        "report more)")
    delay: int = _delay_field()

    @property
    def travel(self) -> float:
        """The longest spring travel b it reads [m]: the stroke less the mounting offset."""
        return self.stroke - self.offset


@dataclass(frozen=True)
class EncoderParams(_Group):
    """Motor-shaft incremental encoder (θ_m, before the reducer)."""

    counts_per_rev: int = _f(
        4000, "counts/rev", 1, 2**31 - 1,
        "1000-line quadrature encoder (×4) on the motor shaft: 2π/4000 rad, i.e. "
        "0.047 µm of cable per count through the 100:1 reducer and the 3 mm wheel",
        integer=True)
    delay: int = _delay_field()


@dataclass(frozen=True)
class CurrentSensorParams(_Group):
    """The driver's current measurement."""

    range: float = _f(6.0, "A", 1e-3, 1000.0, "±range of the driver's current ADC, 2× limit",
                      lo_open=True)
    adc_bits: int = _f(12, "bit", 1, 32, "12-bit ADC of the driver's current sense amplifier",
                       integer=True)
    noise: float = _f(0.005, "A", 0.0, 10.0,
                      "RMS current-measurement noise: ≈ 1.7 LSB of the 12-bit ±6 A ADC, "
                      "typical of a PWM-sampled shunt amplifier")
    delay: int = _delay_field()


@dataclass(frozen=True)
class TensionSensorParams(_Group):
    """BSLS-1 load cell at the cable end (validation only, never in the force loop)."""

    range: float = _f(
        20.0 * G0, "N", 1e-3, 1e5,
        "BSLS-1: ±20 kg = ±196.1 N (paper §5.1); over-range readings are NaN (an "
        "overloaded cell gives no valid reading)", lo_open=True)
    precision: float = _f(0.0003, "1", 0.0, 0.1,
                          "BSLS-1: 0.03 % of full scale, used as the 2σ noise band")
    adc_bits: int = _f(16, "bit", 1, 32, "16-bit signal converter", integer=True)
    delay: int = _delay_field()


@dataclass(frozen=True)
class ControlRateParams(_Group):
    """The MCU running the controller, and the plant's integration step."""

    control_rate: float = _f(1000.0, "Hz", 1.0, 1e6, "1 kHz control on a small MCU",
                             lo_open=True)
    plant_substeps: int = _f(
        3, "1", 1, 100000,
        "the fewest RK4 plant steps per control period (h = 0.333 ms at 1 kHz); the plant "
        "raises it to what RK4 needs for a stiffer mechanism (Plant.stable_substeps). With "
        "the paper's mechanism the fastest plant "
        "modes (Plant.fastest_modes) are ≤ 5.9e3 /s: the step is 77 % of the stability "
        "limit with margin (|λ|·h ≤ 2.5; RK4's real-axis limit is 2.785); energy closes "
        "to ≈ 1e-4 of the input and a 10 s run takes ≈ 16 ms (≈ 600× real time)",
        integer=True)
    command_latency: float = _f(
        0.0, "s", 0.0, 1.0,
        "time from a sample to the driver applying the command computed on it, rounded "
        "up to whole plant steps, at most 5 control periods; 0: the MCU computes and "
        "applies it at once (the paper's embedded controller). A host in the loop adds "
        "its link's round trip (nseca emulate over a pty: ≈ 1.3 ms; its --json reports "
        "it as command_latency_s)")


@dataclass(frozen=True)
class RigParams(_Group):
    """The test rig: how far the cable end may travel."""

    end_travel_min: float = _f(
        -0.10, "m", -10.0, 0.0,
        "lowest cable-end position (actuator length change Δl_mt) the rig allows, from "
        "the taut, unloaded, θ_m = 0 position; ±0.1 m covers the biceps' length "
        "change over 0–90° of elbow flexion (≈ 5 cm of fibre; docs/conventions.md: "
        "physical limits) with margin")
    end_travel_max: float = _f(0.10, "m", 0.0, 10.0,
                               "highest cable-end position (see end_travel_min)")


@dataclass(frozen=True)
class CablePathParams(_Group):
    """What the cable path does to the paper's Eq. 19–21 loss: a dissipative share (pulley
    friction that reverses with sliding), a non-dissipative share (spring rate, KSF50 gain
    and zero) and an optional Bowden sheath (docs/twin.md; calibrated by ``nseca
    calibrate``). The controller never reads this group: it is the true plant's."""

    dissipative_share: float = _f(
        0.138, "1", 0.0, 1.0,
        "β: the true pulley friction is β × the Eq. 20 fit (u, w scaled; it reverses "
        "with the pulley's motion); calibrated to the paper's Fig. 9–12 (docs/twin.md; "
        "95 % interval 0.070–0.168): a ±17 % stick band (β = 1) would make the paper's "
        "1.5 N sine impossible with loading-only compensation")
    spring_rate_error: float = _f(
        0.14, "1", -0.5, 1.0,
        "e: the true spring rate is (1 + e)·k of the design (spring-rate or geometry "
        "error, non-dissipative: the same on both branches); calibrated to the paper's "
        "Fig. 9–12 with β (docs/twin.md; 95 % interval 0.119–0.166)")
    sensor_gain_error: float = _f(
        0.0, "1", -0.5, 0.5,
        "g: the KSF50 reads (1 + g)·(b − ξ) + δ; 0: ratiometric potentiometer, not "
        "separable from the spring-rate error by the paper's targets")
    sensor_offset: float = _f(
        1.39e-4, "m", -0.01, 0.01,
        "δ: zero error of the KSF50 reading (mounting); a positive δ reads the spring "
        "more compressed, the signature of the paper's k1 < 0 below 2.3 N; calibrated "
        "(docs/twin.md; 95 % interval 0.03–0.22 mm)")
    sheath_friction: float = _f(
        0.0, "1", 0.0, 1.0,
        "μ of a Bowden sheath between the winding wheel and the pulleys (capstan: the "
        "wheel-side tension is T·e^(±μ·Σθ), + winding in, − paying out); 0: no sheath, "
        "as on the paper's rig")
    sheath_angle: float = _f(
        0.0, "rad", 0.0, 100.0,
        "Σθ: the sheath's total bend angle (capstan friction T_out = T_in·e^(−μ·Σθ))")


@dataclass(frozen=True)
class ToleranceParams(_Group):
    """Datasheet tolerances the true plant is drawn within (uniform ±, seeded:
    :meth:`HardwareProfile.drawn`). A controller gets the nominal values (or identified
    ones), never the drawn plant's."""

    torque_constant: float = _f(
        0.10, "1", 0.0, 0.5, "k_t (= k_b): ±10 %, the usual BLDC datasheet tolerance")
    resistance: float = _f(
        0.10, "1", 0.0, 0.5, "terminal resistance: ±10 % at 25 °C (copper warms 0.4 %/K)")
    rotor_inertia: float = _f(
        0.10, "1", 0.0, 0.5, "rotor inertia: ±10 % (datasheets give a typical value)")
    motor_friction: float = _f(
        0.30, "1", 0.0, 1.0,
        "motor + gearhead Coulomb and viscous friction: ±30 % (no-load current scatters "
        "widely between units, and with grease temperature)")
    efficiency: float = _f(
        0.05, "1", 0.0, 0.5, "reducer efficiency η: ±5 % (relative) of the catalogue value")
    spring_rate: float = _f(
        0.05, "1", 0.0, 0.5, "compression spring rate: ±5 % (EN 13906 grade 1)")
    cable_stiffness: float = _f(
        0.20, "1", 0.0, 0.9,
        "cable + terminations stiffness: ±20 % (braid construction stretch, knot length)")
    sensor_gain: float = _f(
        0.005, "1", 0.0, 0.1, "KSF50 reading gain: ±0.5 % (ADC reference, track ends)")
    sensor_offset: float = _f(
        2.0e-4, "m", 0.0, 0.01, "KSF50 zero: ±0.2 mm (mounting, zeroed by hand)")


@dataclass(frozen=True)
class PaperControllerParams(_Group):
    """The force PI of the paper's controller (Fig. 7a) as tuned on the paper's rig, which
    the paper does not state: calibrated with the twin (``nseca calibrate``) to its step
    and sine results (Fig. 11–12). The ``paper`` configuration of the experiments uses
    them; its position loop and anti-windup are nseca's (:data:`PAPER_GAINS
    <nseca.sim.experiments.gains.PAPER_GAINS>`)."""

    kp: float = _f(5.3e-4, "m/N", 0.0, 1.0,
                   "proportional gain (force error → passive displacement); calibrated to "
                   "the paper's step (Fig. 11) and sine (Fig. 12), docs/twin.md; 95 % "
                   "interval 5.1e-4–5.6e-4")
    ki: float = _f(9.35e-3, "m/(N·s)", 0.0, 100.0,
                   "integral gain; calibrated with kp (docs/twin.md; 95 % interval "
                   "8.5e-3–1.14e-2)")


@dataclass(frozen=True)
class ThermalParams(_Group):
    """Motor winding thermal model: winding and housing, two nodes to ambient
    (:mod:`nseca.hardware.thermal`). The defaults are typical of a 24 V, 22–25 mm motor of
    the paper's size class, not the CBL2453's own (its datasheet gives none): replace them
    with your motor's datasheet values."""

    winding_housing_resistance: float = _f(
        4.0, "K/W", 0.01, 1000.0,
        "R_th1, winding to housing; 22–25 mm motors' datasheets give 2–5 K/W (typical, not "
        "the CBL2453's: replace with your motor's datasheet value)", lo_open=True)
    housing_ambient_resistance: float = _f(
        16.0, "K/W", 0.01, 1000.0,
        "R_th2, housing to ambient in still air, unmounted; 22–25 mm motors give 10–20 K/W; "
        "with R_th1 it puts the continuous current (≈ 1.37 A, hot winding) near the rated "
        "torque's 1.27 A (typical: replace with your motor's datasheet value)", lo_open=True)
    winding_time_constant: float = _f(
        12.0, "s", 0.01, 1e4,
        "τ_w = C_w·R_th1, the winding's thermal time constant; 22–25 mm motors give 5–20 s "
        "(typical: replace with your motor's datasheet value)")
    housing_time_constant: float = _f(
        700.0, "s", 1.0, 1e5,
        "τ_h = C_h·R_th2, the housing's (motor's) thermal time constant; 22–25 mm motors "
        "give 400–900 s (typical: replace with your motor's datasheet value)")
    max_winding_temperature: float = _f(
        125.0, "°C", 60.0, 250.0,
        "the winding's temperature limit: 125 °C is the usual rating of small motors' "
        "class-B insulation and magnets (typical: replace with your motor's datasheet value)")
    ambient_temperature: float = _f(
        25.0, "°C", -40.0, 55.0, "the ambient (and starting) temperature of the motor")
    resistance_temperature: float = _f(
        25.0, "°C", -40.0, 55.0,
        "the temperature at which motor.resistance is given (datasheets: 25 °C)")
    copper_coefficient: float = _f(
        0.00393, "1/K", 0.0, 0.01,
        "α of the winding resistance R(T) = R·(1 + α·(T − resistance_temperature)): copper, "
        "0.393 %/K; 0 holds the resistance at its given value")


def _build_group(gname: str, build: Any, source: str | None = None) -> Any:
    """``build()`` a group; a range error is re-raised naming ``group.field`` (the key a
    user writes in ``replace`` or in the TOML file): a ParameterError, or with a
    ``source`` (a file) a FileFormatError naming the file and the key."""
    try:
        return build()
    except ParameterError as exc:
        key = f"{gname}.{exc.field}"
        if source is not None:
            raise FileFormatError(source, key,
                                  f"{exc.value!r} is not allowed: must be {exc.allowed}") from None
        raise ParameterError(key, exc.value, exc.allowed, owner="HardwareProfile") from None


_GROUPS: dict[str, type] = {
    "motor": MotorParams,
    "reducer": ReducerParams,
    "wheel": WheelParams,
    "driver": DriverParams,
    "cable": CableParams,
    "pulley": PulleyParams,
    "spring_sensor": SpringSensorParams,
    "encoder": EncoderParams,
    "current_sensor": CurrentSensorParams,
    "tension_sensor": TensionSensorParams,
    "mcu": ControlRateParams,
    "rig": RigParams,
    "path": CablePathParams,
    "tolerance": ToleranceParams,
    "paper_controller": PaperControllerParams,
    "thermal": ThermalParams,
}


@dataclass(frozen=True)
class HardwareProfile:
    """All hardware values of one actuator build; :meth:`default` is the paper's parts as
    the calibrated twin (docs/twin.md).

    Groups (each a frozen, validated dataclass): ``motor``, ``reducer``, ``wheel``,
    ``driver``, ``cable``, ``pulley``, ``spring_sensor`` (KSF50), ``encoder``,
    ``current_sensor``, ``tension_sensor`` (BSLS-1), ``mcu``, ``rig``; ``path`` (the
    true cable path's loss split and sheath), ``tolerance`` (what the true plant is
    drawn within), ``paper_controller`` and ``thermal`` (the winding's thermal model).
    SI units, temperatures in °C.
    """

    motor: MotorParams = field(default_factory=MotorParams)
    reducer: ReducerParams = field(default_factory=ReducerParams)
    wheel: WheelParams = field(default_factory=WheelParams)
    driver: DriverParams = field(default_factory=DriverParams)
    cable: CableParams = field(default_factory=CableParams)
    pulley: PulleyParams = field(default_factory=PulleyParams)
    spring_sensor: SpringSensorParams = field(default_factory=SpringSensorParams)
    encoder: EncoderParams = field(default_factory=EncoderParams)
    current_sensor: CurrentSensorParams = field(default_factory=CurrentSensorParams)
    tension_sensor: TensionSensorParams = field(default_factory=TensionSensorParams)
    mcu: ControlRateParams = field(default_factory=ControlRateParams)
    rig: RigParams = field(default_factory=RigParams)
    path: CablePathParams = field(default_factory=CablePathParams)
    tolerance: ToleranceParams = field(default_factory=ToleranceParams)
    paper_controller: PaperControllerParams = field(default_factory=PaperControllerParams)
    thermal: ThermalParams = field(default_factory=ThermalParams)
    #: the record of ``nseca calibrate`` (``{"source", "provenance", "parameters":
    #: {key: {"value", "low", "high", "note"}}, "residuals": [...], ...}``) or None
    calibration: dict[str, Any] | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        for name, cls in _GROUPS.items():
            if not isinstance(getattr(self, name), cls):
                raise ParameterError(name, getattr(self, name), f"a {cls.__name__}",
                                     owner="HardwareProfile")
        if self.rig.end_travel_min >= self.rig.end_travel_max:
            raise ParameterError("rig.end_travel_min", self.rig.end_travel_min,
                                 f"< rig.end_travel_max = {self.rig.end_travel_max}",
                                 owner="HardwareProfile")

    # -- construction ---------------------------------------------------------------------

    @classmethod
    def default(cls) -> HardwareProfile:
        """The paper's parts with the documented choices (module docstring): the
        paper-calibrated twin (docs/twin.md), carrying its calibration record
        (:data:`TWIN_RECORD`, written by ``scripts/calibrate_twin.py``)."""
        return cls(calibration=twin_record())

    @classmethod
    def variant(cls, name: str) -> HardwareProfile:
        """A named profile of :data:`VARIANTS`: ``"twin"`` (the default) or
        ``"dissipative"`` (all of Eq. 19–21's loss as pulley friction, β = 1, and the
        controller's spring 5 % too stiff: nseca's plant before the calibration)."""
        if name not in VARIANTS:
            raise ParameterError("profile", name, f"one of {', '.join(VARIANTS)} or a TOML file",
                                 owner="HardwareProfile")
        base = cls.default()
        return base if not VARIANTS[name] else base.replace(**VARIANTS[name])

    @classmethod
    def resolve(cls, spec: str | os.PathLike[str] | None) -> HardwareProfile:
        """What a ``--profile`` names: None → :meth:`default`, a name of :data:`VARIANTS`
        → :meth:`variant`, else a TOML file (:meth:`load`)."""
        if spec is None:
            return cls.default()
        if isinstance(spec, str) and spec in VARIANTS:
            return cls.variant(spec)
        return cls.load(spec)

    def drawn(self, seed: int) -> HardwareProfile:
        """The true plant's profile: every toleranced value (:class:`ToleranceParams`)
        drawn uniformly within ± its tolerance around this (nominal) profile, from
        ``seed`` (the same seed gives the same plant). The spring rate, KSF50 gain and
        zero are drawn around the ``path`` values; the tolerances themselves are kept."""
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ParameterError("plant_seed", seed, "an integer ≥ 0", owner="HardwareProfile")
        tol = self.tolerance
        rng = np.random.default_rng([int(seed), 0x7E1A])
        d = {name: float(rng.uniform(-1.0, 1.0)) for name in _DRAWN}
        m, pth = self.motor, self.path
        rel = {"motor.torque_constant": m.torque_constant * (1 + tol.torque_constant * d["kt"]),
               "motor.resistance": m.resistance * (1 + tol.resistance * d["r"]),
               "motor.rotor_inertia": m.rotor_inertia * (1 + tol.rotor_inertia * d["j"]),
               "motor.coulomb_friction": m.coulomb_friction
               * (1 + tol.motor_friction * d["tc"]),
               "motor.viscous_friction": m.viscous_friction
               * (1 + tol.motor_friction * d["b"]),
               "reducer.efficiency": min(1.0, self.reducer.efficiency
                                         * (1 + tol.efficiency * d["eta"])),
               "cable.stiffness": self.cable.stiffness * (1 + tol.cable_stiffness * d["kc"]),
               "path.spring_rate_error": (1 + pth.spring_rate_error)
               * (1 + tol.spring_rate * d["k"]) - 1,
               "path.sensor_gain_error": pth.sensor_gain_error + tol.sensor_gain * d["g"],
               "path.sensor_offset": pth.sensor_offset + tol.sensor_offset * d["z"]}
        return self.replace(**rel)

    def replace(self, **changes: Any) -> HardwareProfile:
        """A copy with values changed, keys ``"group.field"`` (or ``group=`` objects):
        ``profile.replace(**{"motor.resistance": 2.2})``."""
        groups: dict[str, Any] = {n: getattr(self, n) for n in _GROUPS}
        per_group: dict[str, dict[str, Any]] = {}
        for key, value in changes.items():
            if key in _GROUPS:
                groups[key] = value
                continue
            gname, _, fname = key.partition(".")
            if gname not in _GROUPS or fname not in {f.name for f in
                                                     dataclasses.fields(_GROUPS[gname])}:
                raise ParameterError(key, value, "a 'group.field' name of HardwareProfile",
                                     owner="HardwareProfile")
            per_group.setdefault(gname, {})[fname] = value
        for gname, fields_ in per_group.items():
            groups[gname] = _build_group(gname, lambda g=groups[gname], f=fields_:
                                         dataclasses.replace(g, **f))
        return HardwareProfile(**groups)

    def calibrated(self, values: dict[str, float], record: dict[str, Any]) -> HardwareProfile:
        """A copy with the calibrated ``values`` (``"group.field"`` keys, as
        :meth:`replace`) and their calibration ``record`` (what ``nseca calibrate``
        writes). :meth:`replace` alone drops a record: the values no longer are its."""
        return dataclasses.replace(self.replace(**values), calibration=record)

    def to_dict(self) -> dict[str, dict[str, float]]:
        """``{group: {field: value}}``."""
        return {n: getattr(self, n).to_dict() for n in _GROUPS}

    @classmethod
    def from_dict(cls, d: dict[str, Any], *, source: str = "<dict>") -> HardwareProfile:
        """Build from ``{group: {field: value}}``; missing keys keep their defaults.

        Every problem — an unknown group or key, a non-number, a value outside its range —
        raises :class:`~nseca.errors.FileFormatError` naming ``source`` (the file) and the
        key as written, ``group.field``:
        ``prof.toml: mcu.plant_substeps: 0 is not allowed: must be an integer in [1, 100000]``.
        """
        if not isinstance(d, dict):
            raise FileFormatError(source, "<root>", "expected a table of groups")
        d = dict(d)
        calibration = d.pop("calibration", None)
        if calibration is not None and not (
                isinstance(calibration, dict)
                and isinstance(calibration.get("parameters", {}), dict)):
            raise FileFormatError(source, "calibration",
                                  "expected a table with a 'parameters' table")
        groups: dict[str, Any] = {}
        for gname, table in d.items():
            if gname not in _GROUPS:
                raise FileFormatError(source, gname,
                                      f"unknown group; expected one of {sorted(_GROUPS)}")
            if not isinstance(table, dict):
                raise FileFormatError(source, gname, "expected a table of values")
            known = {f.name: f for f in dataclasses.fields(_GROUPS[gname])}
            kwargs: dict[str, Any] = {}
            for key, value in table.items():
                if key not in known:
                    raise FileFormatError(source, f"{gname}.{key}",
                                          f"unknown key; expected one of {sorted(known)}")
                if isinstance(value, bool) or not isinstance(value, (int, float)):
                    raise FileFormatError(source, f"{gname}.{key}",
                                          f"expected a number, got {value!r}")
                kwargs[key] = value
            groups[gname] = _build_group(gname, lambda c=_GROUPS[gname], kw=kwargs: c(**kw),
                                         source)
        try:
            return cls(**groups, calibration=calibration)
        except ParameterError as exc:  # a rule across fields (rig travel)
            raise FileFormatError(source, str(exc.field),
                                  f"{exc.value!r} is not allowed: must be {exc.allowed}") from None

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> HardwareProfile:
        """Read a TOML profile (partial files allowed: missing keys keep defaults)."""
        p = Path(path)
        try:
            with p.open("rb") as fh:
                data = tomllib.load(fh)
        except tomllib.TOMLDecodeError as exc:
            raise FileFormatError(p, "<toml>", str(exc)) from exc
        except OSError as exc:
            raise FileFormatError(p, "<file>", str(exc)) from exc
        return cls.from_dict(data, source=str(p))

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the profile as TOML, atomically, each value commented with unit and reason."""
        with atomic_write(path) as fh:
            fh.write(self.to_toml())

    def to_toml(self) -> str:
        """The TOML text of :meth:`save` (floats in repr precision: lossless)."""
        lines = ["# nseca hardware profile (SI units). Each value: unit — reason.", ""]
        fitted = (self.calibration or {}).get("parameters", {})
        for gname in _GROUPS:
            group = getattr(self, gname)
            lines.append(f"[{gname}]")
            lines.append(f"# {type(group).__doc__.splitlines()[0]}")
            for f in dataclasses.fields(group):
                v = getattr(group, f.name)
                text = str(int(v)) if f.metadata["integer"] else repr(float(v))
                lines.append(f"# [{f.metadata['unit']}] {f.metadata['reason']}")
                cal = fitted.get(f"{gname}.{f.name}")
                if isinstance(cal, dict):
                    lines.append(f"# {self.calibration.get('provenance', 'calibrated')}: "
                                 f"95 % interval [{cal.get('low')}, {cal.get('high')}]")
                lines.append(f"{f.name} = {text}")
            lines.append("")
        text = "\n".join(lines)
        if self.calibration is not None:
            text += "\n" + tomli_w.dumps({"calibration": _without_none(self.calibration)})
        return text

    def describe(self) -> list[dict[str, Any]]:
        """One row per value: group, field, value, unit, range (``min``, ``max`` and
        ``allowed``, the text an error states, e.g. ``"in (0.01, 100] Ω"``), reason."""
        rows = []
        for gname in _GROUPS:
            group = getattr(self, gname)
            for f in dataclasses.fields(group):
                m = f.metadata
                rows.append({"group": gname, "field": f.name, "value": getattr(group, f.name),
                             "unit": m["unit"], "min": m["lo"], "max": m["hi"],
                             "allowed": field_range(f), "reason": m["reason"]})
        return rows

    # -- derived values -------------------------------------------------------------------

    @property
    def motor_inertia_total(self) -> float:
        """J [kg·m²] at the motor shaft: rotor + gearhead + wheel/k_gear² (Eq. 17)."""
        return (self.motor.rotor_inertia + self.reducer.inertia
                + self.wheel.inertia / self.reducer.ratio**2)

    @property
    def control_period(self) -> float:
        """Control period [s] = 1/control_rate."""
        return 1.0 / self.mcu.control_rate

    @property
    def plant_step(self) -> float:
        """Plant integration step [s] = control period / plant_substeps."""
        return self.control_period / self.mcu.plant_substeps

    @property
    def no_load_speed(self) -> float:
        """Motor no-load speed [rad/s] at the supply voltage, friction included."""
        m = self.motor
        # V = R i + k ω and k i = τ_c + b ω  →  ω = (V − R τ_c/k)/(k + R b/k)
        return max(0.0, (self.driver.supply_voltage - m.resistance * m.coulomb_friction
                         / m.torque_constant)
                   / (m.torque_constant + m.resistance * m.viscous_friction
                      / m.torque_constant))


#: The draws of :meth:`HardwareProfile.drawn`, in order (a fixed order keeps a seed's
#: plant the same when fields are added elsewhere).
_DRAWN = ("kt", "r", "j", "tc", "b", "eta", "kc", "k", "g", "z")

#: Named profiles (:meth:`HardwareProfile.variant`): changes to the default.
VARIANTS: dict[str, dict[str, float]] = {
    "twin": {},
    "dissipative": {"path.dissipative_share": 1.0,
                    "path.spring_rate_error": 1.0 / 1.05 - 1.0,
                    "path.sensor_offset": 0.0, "path.sensor_gain_error": 0.0},
}



def _without_none(v: Any) -> Any:
    """``v`` with None values left out of its tables and lists (TOML has no null)."""
    if isinstance(v, dict):
        return {str(k): _without_none(x) for k, x in v.items() if x is not None}
    if isinstance(v, (list, tuple)):
        return [_without_none(x) for x in v if x is not None]
    return v

#: The shipped calibration record of the default profile (package data).
TWIN_RECORD = "twin.json"


def twin_record() -> dict[str, Any] | None:
    """The default twin's calibration record (a fresh copy), or None if not shipped."""
    return copy.deepcopy(_twin_json()) or None


@functools.cache
def _twin_json() -> dict[str, Any]:
    """The shipped record as read once per process ({} if absent)."""
    ref = resources.files("nseca.data.calibration").joinpath(TWIN_RECORD)
    return json.loads(ref.read_text(encoding="utf-8")) if ref.is_file() else {}
