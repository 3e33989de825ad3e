"""The actuator plant (paper §4.1, Fig. 4, Eq. 14, 17–23) and its simulated
:class:`~nseca.interface.Actuator`.

Model (equations in :mod:`nseca.actuator.kernels`, SI units):

* **Driver + armature** (Eq. 22): a PI on current (bandwidth ω_c, K_p = L·ω_c,
  K_i = R·ω_c, back-calculation anti-windup) outputs u_a clamped to ±supply;
  L di/dt = u_a − R i + k_b dθ_m/dt. Commands are clamped to ±current_limit.
* **Motor + reducer + wheel** (Eq. 17, 23): J θ̈_m = −k_t i + F·r/k_gear − b ω −
  τ_c σ(ω) − (1/η − 1)(F r/k_gear) σ(ω), σ(ω) = z/√(1 + z²), z = ω/ω_ε (a smooth
  sign: both frictions oppose the motion and dissipate). Signs: θ_m follows Eq. 18
  (positive pays cable out); a positive current winds the cable in and raises tension
  (Eq. 22's −k_b dθ/dt). Eq. 17 is written in the winding-in sense (θ = −θ_m).
  J = J_rotor + J_gear + J_wheel/k_gear². The reducer efficiency η enters as a
  load-dependent friction: driving the load at speed the motor supplies F r/(k_gear η).
* **Cable** (Eq. 18 with an elastic cable): stretch e = Δl_mt − Δl(ξ) − r θ_m/k_gear,
  tension F = k_c·max(e, 0): never negative, a slack cable transmits nothing (the max is
  continuous, so going slack and taut again needs no event handling).
* **Moving pulley and guide rod — quasi-static.** The pulley and rod weigh a few grams;
  with the spring and cable their local mode is ≈ √(K/m) ≈ 4000 rad/s (650 Hz), far
  above the control bandwidth (≤ 10 Hz) and the 1 kHz loop. It is therefore massless:
  c_p ξ' + fr(g) = g with the net force g = k(b − ξ) − (cos α + cos β)F + stop force
  (Eq. 9, 12). c_p (guide-rod damping, 25 N·s/m) regularizes the balance with
  relaxation time c_p/K ≤ 0.2 ms (K = k + C²k_c ≈ 1.2e5 N/m); the balance holds to
  within c_p·|ξ'| (0.25 N on the spring, ≈ 0.13 N of tension, at 10 mm/s of pulley
  speed). Limit of validity: the neglected inertia m_p·ξ̈ (a few grams) must stay below
  the tolerated force error, i.e. motion slower than a few hundred Hz; a snap-back after
  a sudden release is modelled as an over-damped return (time constant c_p/k ≈ 6 ms;
  the real ≈ 650 Hz mass would swing back in ≈ 2.5 ms and ring) — the slack/taut
  transition is therefore smoothed, not resolved.
* **Pulley friction** (Eq. 19–20) plus the guide rod's Coulomb friction, both acting
  on the pulley's motion: magnitude F_f = (cos α + cos β)·ΔT(F) + F_rod with
  ΔT = F·clip(u F^v + w, 0, k1_max) (the rule of
  :class:`nseca.mechanism.PulleyFriction`), as a smooth dead zone
  fr(g) = 2gF_f/(√((g+F_f)²+δ²) + √((g−F_f)²+δ²)), δ = smoothing·F_f: |fr| < F_f, fr has
  the sign of g and of ξ', so fr·ξ' ≥ 0: it always opposes sliding and dissipates.
  While the spring is being compressed (loading) the quasi-static balance gives exactly
  Eq. 19–21 plus the rod friction: F = F_c(ξ) + ΔT(F) + F_rod/(cos α + cos β); while it
  extends the friction reverses (hysteresis). The regularization has a velocity scale
  δ/(2c_p) (speed at the breakaway force; ≈ 0.014 mm/s at 7 N of friction); below
  breakaway the pulley creeps at ≈ (δ/F_f)²·g/c_p (≈ 0). It adds no stiffness:
  |dξ'/dg| ≤ 1/c_p.
* **The twin's cable path** (``profile.path``, docs/twin.md): of the loss Eq. 19–21
  measure, only the share β is pulley friction (the fit's u, w scaled by β); the rest is
  non-dissipative — the true spring rate (1 + e)·k of the design and the KSF50's gain and
  zero errors (the reading (1 + g)·(b − ξ) + δ). An optional Bowden sheath between the
  winding wheel and the pulleys adds capstan friction on the motor side: the wheel-side
  tension is T·e^(μΣθ) winding in and T·e^(−μΣθ) paying out, i.e. a load-dependent
  friction torque T·r/k_gear·(e^(μΣθ) − 1 or 1 − e^(−μΣθ))·σ(ω) (booked with the
  reducer's loss).
* **End stop** at ξ = 0 (spring fully compressed): force k_stop·max(−ξ, 0).
* **Load** (:mod:`nseca.actuator.loads`): kinematic (fixed, prescribed trajectory) or a
  mass with spring, damper and external force.

Energy bookkeeping (states 7–12): electrical input ∫u_a i, work on the load ∫−F v_end,
copper, motor-friction, reducer and pulley losses, and the stored energy
½Li² + ½Jω² + ½k_c e₊² + ½k(b − ξ)² + ½k_stop ξ₋² close the balance exactly in
continuous time (:meth:`Plant.energy`).

The plant is stepped tick by tick, and put behind the
:class:`~nseca.interface.Actuator` seam, by :mod:`nseca.actuator.stepper`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from nseca.actuator import kernels as kn
from nseca.actuator.loads import FixedEnd, Load
from nseca.errors import ParameterError
from nseca.hardware.profile import HardwareProfile
from nseca.interface import SENSOR_CHANNELS
from nseca.mechanism import PulleyFriction, TriangularSpringMechanism

P = kn.P
Y = kn.Y

#: RK4's stability limit on the negative real axis is |λh| ≤ 2.785. The engine requires
#: every plant eigenvalue λ to lie inside RK4's stability region shrunk by the margin
#: 2.5/2.785: |R(κ·h·λ)| ≤ 1 with κ = 2.785/2.5, R(z) = 1 + z + z²/2 + z³/6 + z⁴/24 the
#: RK4 amplification factor. For a real mode that is |λ|·h ≤ 2.5; complex modes get the
#: exact region boundary with the same margin.
RK4_STABILITY_LIMIT = 2.5
RK4_REAL_AXIS_LIMIT = 2.785293563405282
RK4_MARGIN = RK4_REAL_AXIS_LIMIT / RK4_STABILITY_LIMIT


def rk4_amplification(z: complex) -> float:
    """|R(z)| of classical RK4 (z = h·λ)."""
    return abs(1 + z + z * z / 2 + z**3 / 6 + z**4 / 24)


@dataclass(frozen=True)
class PlantMode:
    """A fast plant mode: name, rate |λ| [1/s], time constant 1/|λ| [s] and the
    eigenvalue(s) λ [1/s] it stands for (real modes: −rate)."""

    name: str
    rate: float
    eigenvalues: tuple[complex, ...] = ()

    def __post_init__(self) -> None:
        if not self.eigenvalues:
            object.__setattr__(self, "eigenvalues", (complex(-self.rate),))

    @property
    def time_constant(self) -> float:
        return 1.0 / self.rate if self.rate > 0 else math.inf

    def amplification(self, h: float) -> float:
        """Largest RK4 amplification |R(κ·h·λ)| over this mode's eigenvalues, κ the
        stability margin (:data:`RK4_MARGIN`): > 1 means too close to instability."""
        return max(rk4_amplification(RK4_MARGIN * h * lam) for lam in self.eigenvalues)

    def to_dict(self) -> dict[str, Any]:
        return {"name": self.name, "rate": self.rate, "time_constant": self.time_constant}


#: :meth:`Plant.fastest_modes` by :meth:`Plant._modes_key`, and
#: :meth:`Plant.max_stable_step` by ("max_step", key) (the same plant is built once per
#: simulation; they are computed once per process), at most ``_MODES_MAX`` entries.
_MODES: dict[tuple[Any, ...], Any] = {}
_MODES_MAX = 256


class Plant:
    """The true actuator plant: hardware profile + mechanism + friction + load.

    Parameters
    ----------
    profile:
        :class:`HardwareProfile` (default: the paper's parts, the calibrated twin).
    mechanism:
        :class:`~nseca.mechanism.TriangularSpringMechanism` (default: L9 group 7).
    friction:
        The reference pulley friction fit (Eq. 19–20), default
        :meth:`PulleyFriction.paper`; ``None`` switches it off. The true pulley friction
        is ``profile.path.dissipative_share`` (β) times it (:attr:`friction`), the true
        spring rate ``(1 + profile.path.spring_rate_error)·k`` (:attr:`mechanism`; the
        given mechanism is :attr:`design`). The guide rod's Coulomb friction is
        ``profile.pulley.coulomb_friction`` (set it to 0 for none).
    load:
        :class:`~nseca.actuator.loads.Load` at the cable end (default: fixed at 0).
    """

    def __init__(self, profile: HardwareProfile | None = None,
                 mechanism: TriangularSpringMechanism | None = None,
                 friction: PulleyFriction | str | None = "paper",
                 load: Load | None = None) -> None:
        self.profile = HardwareProfile.default() if profile is None else profile
        if not isinstance(self.profile, HardwareProfile):
            raise ParameterError("profile", profile, "a HardwareProfile", owner="Plant")
        self.mechanism = (TriangularSpringMechanism.paper_group7() if mechanism is None
                          else mechanism)
        if not isinstance(self.mechanism, TriangularSpringMechanism):
            raise ParameterError("mechanism", mechanism, "a TriangularSpringMechanism",
                                 owner="Plant")
        if isinstance(friction, str):
            if friction != "paper":
                raise ParameterError("friction", friction, "'paper', a PulleyFriction or None",
                                     owner="Plant")
            friction = PulleyFriction.paper()
        if friction is not None and not isinstance(friction, PulleyFriction):
            raise ParameterError("friction", friction, "a PulleyFriction or None", owner="Plant")
        #: what the plant was built from: the design and the reference friction fit
        self.design = self.mechanism
        self.reference_friction = friction
        path = self.profile.path
        # the true plant (docs/twin.md): spring rate (1 + e)·k, friction β × the fit
        self.mechanism = dataclasses.replace(self.design,
                                             k=self.design.k * (1.0 + path.spring_rate_error))
        self.friction = None if friction is None else friction.scaled(path.dissipative_share)
        self.load = FixedEnd() if load is None else load
        if not isinstance(self.load, Load):
            raise ParameterError("load", load, "a Load (FixedEnd, PrescribedEnd, "
                                 "MassSpringLoad, ExternalForce)", owner="Plant")
        if self.mechanism.b > self.profile.spring_sensor.travel:
            raise ParameterError(
                "spring_sensor.stroke", self.profile.spring_sensor.stroke,
                f"≥ b + offset = {self.mechanism.b + self.profile.spring_sensor.offset:g} m "
                "(the KSF50 must cover the spring's travel)", owner="Plant")
        self.params = self._build_params()
        self.sensor_params = self._build_sensor_params()
        self._modes: tuple[PlantMode, ...] | None = None
        self._max_step: float | None = None

    # -- parameter vectors --------------------------------------------------------------

    def _build_params(self) -> np.ndarray:
        """The :data:`~nseca.actuator.kernels.PLANT_PARAMS` vector of this plant."""
        pr = self.profile
        m = self.mechanism
        f = self.friction
        wc = 2.0 * math.pi * pr.driver.current_bandwidth
        mass, stiffness, damping, rest = self.load.mass_spring()
        p = kn.PLANT_PARAMS.zeros()
        inputs = {
            "resistance": pr.motor.resistance, "inductance": pr.motor.inductance,
            "torque_constant": pr.motor.torque_constant, "inertia": pr.motor_inertia_total,
            "viscous": pr.motor.viscous_friction, "coulomb": pr.motor.coulomb_friction,
            "friction_speed": pr.motor.friction_speed,
            "gear_ratio": pr.reducer.ratio, "efficiency": pr.reducer.efficiency,
            "wheel_radius": pr.wheel.radius,
            "supply": pr.driver.supply_voltage, "current_limit": pr.driver.current_limit,
            "kp_i": pr.motor.inductance * wc, "ki_i": pr.motor.resistance * wc,
            "cable_stiffness": pr.cable.stiffness, "k": m.k, "a": m.a, "b": m.b, "c": m.c,
            "pulley_damping": pr.pulley.damping, "rod_friction": pr.pulley.coulomb_friction,
            "friction_smoothing": pr.pulley.friction_smoothing,
            "stop_stiffness": pr.pulley.stop_stiffness,
            "fric_u": 0.0 if f is None else f.u, "fric_v": 0.0 if f is None else f.v,
            "fric_w": 0.0 if f is None else f.w, "friction_on": f is not None,
            "k1_max": 0.0 if f is None else f.k1_max,
            "sheath_in": math.expm1(pr.path.sheath_friction * pr.path.sheath_angle),
            "sheath_out": -math.expm1(-pr.path.sheath_friction * pr.path.sheath_angle),
            "load_kind": kn.LOAD_DYNAMIC if self.load.dynamic else kn.LOAD_KINEMATIC,
            "load_mass": mass, "load_stiffness": stiffness, "load_damping": damping,
            "load_rest": rest, "command_latency": pr.mcu.command_latency,
        }
        kn.PLANT_INPUTS.pack(inputs, out=p[:kn.PLANT_INPUTS.size], owner="Plant.params")
        return kn.finish_params(p)

    def _build_sensor_params(self) -> np.ndarray:
        """The :data:`~nseca.actuator.kernels.SENSOR_PARAMS` vector of this plant."""
        pr = self.profile
        ks, cs, ts = pr.spring_sensor, pr.current_sensor, pr.tension_sensor
        return kn.SENSOR_PARAMS.pack({
            "spring_stroke": ks.stroke, "spring_bow": ks.linearity,
            "spring_lsb": ks.stroke / (2**ks.adc_bits - 1), "spring_noise": ks.noise,
            "spring_offset": ks.offset, "spring_gain": 1.0 + pr.path.sensor_gain_error,
            "spring_zero": pr.path.sensor_offset,
            "encoder_cpr": pr.encoder.counts_per_rev,
            "current_range": cs.range, "current_lsb": 2.0 * cs.range / (2**cs.adc_bits - 1),
            "current_noise": cs.noise,
            "tension_range": ts.range, "tension_lsb": 2.0 * ts.range / (2**ts.adc_bits - 1),
            "tension_noise": 0.5 * ts.precision * ts.range,
            "spring_on": 1.0, "tension_on": 1.0,
        }, owner="Plant.sensor_params")

    @property
    def sensor_delays(self) -> tuple[int, int, int, int]:
        """Sample delays [control periods] of the sensors, in the order of
        :data:`~nseca.interface.SENSOR_CHANNELS` (KSF50, encoder, current, BSLS-1)."""
        pr = self.profile
        delays = {"spring_deflection": pr.spring_sensor.delay, "motor_angle": pr.encoder.delay,
                  "motor_current": pr.current_sensor.delay, "tension": pr.tension_sensor.delay}
        return tuple(delays[name] for name in SENSOR_CHANNELS.fields)

    def ideal_sensors(self) -> Plant:
        """A copy whose sensors are exact (no noise, quantization, bow or delay)."""
        pr = self.profile.replace(**{
            "spring_sensor.linearity": 0.0, "spring_sensor.noise": 0.0,
            "spring_sensor.adc_bits": 32, "spring_sensor.delay": 0,
            "encoder.counts_per_rev": 2**31 - 1, "encoder.delay": 0,
            "current_sensor.noise": 0.0, "current_sensor.adc_bits": 32,
            "current_sensor.range": 1000.0, "current_sensor.delay": 0,
            "tension_sensor.precision": 0.0, "tension_sensor.adc_bits": 32,
            "tension_sensor.delay": 0, "tension_sensor.range": 1e5,
            "path.sensor_gain_error": 0.0, "path.sensor_offset": 0.0})
        new = Plant(pr, self.design, self.reference_friction, self.load)
        for name in ("encoder_cpr", "spring_lsb", "current_lsb", "tension_lsb"):
            new.sensor_params[kn.SENSOR_PARAMS.offset(name)] = 0.0
        return new

    def with_load(self, load: Load) -> Plant:
        """The same plant with another load."""
        return Plant(self.profile, self.design, self.reference_friction, load)

    # -- states ---------------------------------------------------------------------------

    def initial_state(self, tension: float = 0.0, end_position: float | None = None) -> np.ndarray:
        """A static state: cable at ``tension`` [N] (frictionless equilibrium of the spring,
        ξ = ξ(F_c = tension)), the end at ``end_position`` (default: the load's), motor at
        rest with the holding current i = F·r/(k_gear·k_t) and the driver integral at
        its steady value. θ_m follows from Eq. 18."""
        m = self.mechanism
        if not (math.isfinite(tension) and 0.0 <= tension <= m.peak_tension):
            raise ParameterError("tension", tension, f"in [0, {m.peak_tension:.6g}] N",
                                 owner="Plant.initial_state")
        x0 = self.load.initial_position() if end_position is None else float(end_position)
        p = self.params
        y = kn.PLANT_STATE.zeros()
        xi = float(m.xi_from_tension(tension)) if tension > 0 else m.b
        e = tension / p[P.cable_stiffness]
        y[Y.xi] = xi
        y[Y.theta] = p[P.gear_ratio] * (x0 - float(m.extension(xi)) - e) / p[P.wheel_radius]
        i0 = tension * p[P.wheel_radius] / (p[P.gear_ratio] * p[P.torque_constant])
        y[Y.current] = i0
        y[Y.drv_int] = p[P.resistance] * i0 / p[P.ki_i]
        y[Y.x_end] = x0
        return y

    def holding_current(self, tension: float) -> float:
        """Current [A] that holds ``tension`` [N] statically: F·r/(k_gear·k_t)."""
        p = self.params
        return float(tension) * p[P.wheel_radius] / (p[P.gear_ratio] * p[P.torque_constant])

    def energy(self, y: np.ndarray, x_end: float | None = None) -> dict[str, float]:
        """Energy terms [J] of state ``y``: the integrated ones and ``stored``."""
        xe = float(y[Y.x_end]) if x_end is None else float(x_end)
        energy = kn.PLANT_STATE.start_of(kn.PLANT_ENERGY)
        out = {name: float(y[energy + i]) for i, name in enumerate(kn.PLANT_ENERGY.names)}
        out["stored"] = float(kn.stored_energy(y, self.params, xe))
        return out

    # -- stability of the fixed-step integrator ------------------------------------------

    def fastest_modes(self) -> list[PlantMode]:
        """Upper estimates of the plant's fastest rates |λ| [1/s], by mode.

        * armature–driver–rotor: the eigenvalues of the linearized current loop
          (armature L, R; driver PI closed, or open when the voltage clamps), coupled to
          the rotor inertia by the back-EMF k_t and damped by the friction slope at
          ω = 0 — the fastest mode of the default plant (complex, |λ| ≈ 5.5–6.3e3 /s);
        * electrical: R/L (with the PI's pole–zero cancellation, the uncoupled loop has
          poles R/L and ω_c);
        * driver current loop: ω_c = 2π·bandwidth, and the anti-windup tracking (R/L);
        * pulley relaxation: max over ξ ∈ [0, b] of
          (k + C²·k_c·(1 + max dΔT/dF) + C'·F(ξ)·(1 + k1))/c_p with C = cos α + cos β,
          F(ξ) the end tension at that spring state (friction at its bound, +20 %) and
          ΔT the friction loss, plus k_stop/c_p at ξ = 0 (the stop acts beyond the stroke);
        * motor friction regularization: (τ_c + (1/η − 1)·F_peak·r/k_gear)/(ω_ε·J) + b/J;
        * end mass on the cable: √(k_c/m) (dynamic loads).
        """
        if self._modes is not None:
            return list(self._modes)
        key = self._modes_key()
        cached = _MODES.get(key)
        if cached is not None:
            self._modes = cached
            return list(cached)
        p = self.params
        m = self.mechanism
        xi = np.linspace(0.0, m.b, 301)
        cs = np.array([kn.mech_cos_sum(x, m.a, m.c) for x in xi])
        dcs = np.array([kn.mech_dcos_sum(x, m.a, m.c) for x in xi])
        # tension at the cable end for a spring state, friction at its bound (k1 ≤ w
        # for u < 0, else ≤ k1_max), with a 20 % dynamic margin
        k1b = 0.0
        if self.friction is not None:
            f = self.friction
            k1b = min(f.k1_max, max(0.0, f.w)) if f.u <= 0 else f.k1_max
        f_end = 1.2 * (np.asarray(m.tension(xi)) + p[P.rod_friction] / cs) / (1.0 - k1b)
        f_peak = float(f_end.max())
        # slope of the friction loss dΔT/dF (it stiffens the unloading branch)
        dloss = 0.0
        if self.friction is not None:
            fg = np.linspace(0.0, f_peak, 2001)
            dloss = float(np.max(1.0 - np.asarray(self.friction.dspring_side_tension(fg))))
        pulley = (p[P.k] + cs**2 * p[P.cable_stiffness] * (1.0 + dloss)
                  + dcs * f_end * (1.0 + k1b)) / p[P.pulley_damping]
        stop = pulley[0] + p[P.stop_stiffness] / p[P.pulley_damping]  # only beyond ξ = 0
        # armature + driver PI + rotor (+ friction slope at ω = 0) are coupled through the
        # back-EMF (k_t/√(L·J) ≈ 3000 /s): eigenvalues of their linearization, driver
        # closed (unsaturated) and open (voltage clamped), over the tension range
        r_, l_, kt, j_ = p[P.resistance], p[P.inductance], p[P.torque_constant], p[P.inertia]
        kpi, kii = p[P.kp_i], p[P.ki_i]
        em: list[complex] = []
        for f in (0.0, f_peak):
            cf = (p[P.coulomb] + (p[P.gear_loss] + p[P.sheath_in]) * f * p[P.rn]) \
                / p[P.friction_speed] + p[P.viscous]
            closed = np.array([[-(r_ + kpi) / l_, kii / l_, kt / l_],
                               [-1.0, 0.0, 0.0],
                               [-kt / j_, 0.0, -cf / j_]])
            opened = np.array([[-r_ / l_, kt / l_], [-kt / j_, -cf / j_]])
            em.extend(complex(x) for x in np.linalg.eigvals(closed))
            em.extend(complex(x) for x in np.linalg.eigvals(opened))
        modes = [
            PlantMode("armature–driver–rotor (coupled by back-EMF)",
                      max(abs(x) for x in em), tuple(em)),
            PlantMode("electrical L/R", p[P.resistance] / p[P.inductance]),
            PlantMode("driver current loop", 2 * math.pi * self.profile.driver.current_bandwidth),
            PlantMode("pulley relaxation (spring, cable, stop)/c_p",
                      float(max(pulley.max(), stop))),
            PlantMode("motor friction regularization",
                      (p[P.coulomb] + (p[P.gear_loss] + p[P.sheath_in]) * f_peak
                       * p[P.wheel_radius]
                       / p[P.gear_ratio]) / (p[P.friction_speed] * p[P.inertia])
                      + p[P.viscous] / p[P.inertia]),
        ]
        if self.load.dynamic:
            modes.append(PlantMode("end mass on the cable",
                                   math.sqrt(p[P.cable_stiffness] / p[P.load_mass])))
        self._modes = tuple(sorted(modes, key=lambda md: -md.rate))
        if len(_MODES) >= _MODES_MAX:
            _MODES.clear()
        _MODES[key] = self._modes
        return list(self._modes)

    def _modes_key(self) -> tuple[Any, ...]:
        """Everything :meth:`fastest_modes` reads: the plant's parameter vector, the
        mechanism, the friction, the driver's bandwidth and whether the load is dynamic."""
        f = self.friction
        return (self.params.tobytes(), tuple(self.mechanism.to_dict().items()),
                None if f is None else tuple(sorted(f.to_dict().items())),
                self.profile.driver.current_bandwidth, bool(self.load.dynamic))

    def max_stable_step(self) -> float:
        """Largest plant step [s] that keeps every mode inside RK4's stability region with
        the margin (:meth:`check_step`; first crossing, to 0.01 %)."""
        if self._max_step is not None:
            return self._max_step
        modes = self.fastest_modes()
        key = ("max_step", *self._modes_key())
        if key in _MODES:
            self._max_step = _MODES[key]
            return self._max_step

        def ok(h: float) -> bool:
            return max(m.amplification(h) for m in modes) <= 1.0 + 1e-12

        lo = RK4_STABILITY_LIMIT / modes[0].rate / 4
        hi = lo * 1.05
        while ok(hi):  # bracket the first crossing, then bisect
            lo, hi = hi, hi * 1.05
        while hi - lo > 1e-4 * lo:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if ok(mid) else (lo, mid)
        self._max_step = _MODES[key] = lo
        return lo

    def stable_substeps(self, dt: float | None = None) -> int:
        """Smallest number of RK4 steps per control period ``dt`` (default the profile's)
        that passes :meth:`check_step`, and at least the profile's ``plant_substeps``."""
        dt = self.profile.control_period if dt is None else dt
        n = max(self.profile.mcu.plant_substeps, math.ceil(dt / self.max_stable_step()))
        while True:
            try:
                self.check_step(dt / n)
                return n
            except ParameterError:
                n += 1

    def check_step(self, h: float) -> None:
        """Raise :class:`ParameterError` if RK4 with step ``h`` [s] would be unstable (or
        within the stability margin) for some plant mode."""
        if not (math.isfinite(h) and h > 0):
            raise ParameterError("dt_plant", h, "a finite step > 0 s")
        modes = self.fastest_modes()
        worst = max(modes, key=lambda m: m.amplification(h))
        if worst.amplification(h) > 1.0 + 1e-12:
            raise ParameterError(
                "dt_plant", h,
                f"≤ {self.max_stable_step():.4g} s for RK4 stability with margin "
                f"(|λ|·h ≤ {RK4_STABILITY_LIMIT} for a real mode, the region's boundary "
                f"scaled by {1 / RK4_MARGIN:.3f} for complex ones); limiting plant mode: "
                f"{worst.name}, |λ| = {worst.rate:.4g} 1/s (τ = {worst.time_constant:.3g} s); "
                "raise mcu.plant_substeps")

    def check_load(self, duration: float) -> None:
        """Raise before a run if the load leaves the rig's stroke or cannot be evaluated."""
        self.load.validate(duration)
        self._check_travel(duration)

    def _check_travel(self, duration: float) -> None:
        lo, hi = self.load.position_range(duration)
        rig = self.profile.rig
        if lo < rig.end_travel_min or hi > rig.end_travel_max:
            bad = lo if lo < rig.end_travel_min else hi
            raise ParameterError(
                "load.trajectory", bad,
                f"within the actuator's end stroke [{rig.end_travel_min:g}, "
                f"{rig.end_travel_max:g}] m (rig.end_travel_min/max)", owner="Plant")

    def to_dict(self) -> dict[str, Any]:
        return {"profile": self.profile.to_dict(), "mechanism": self.mechanism.to_dict(),
                "friction": None if self.friction is None else self.friction.to_dict(),
                "design": self.design.to_dict(),
                "reference_friction": (None if self.reference_friction is None
                                       else self.reference_friction.to_dict()),
                "load": self.load.to_dict()}
