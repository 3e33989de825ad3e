"""The cable end's position and velocity from the sensors, through the motor current
(Eq. 17–18, 22–23): the virtual muscle's length when nothing tells the controller where
the end is.

Why: while the pulley sticks (a ±≈20 % band between the loading and unloading friction
branches) the displacement sensor does not move, so Eq. 18 on the encoder and the KSF50,
Δl_mt = r·θ_m/k_gear + Δl(ξ) + T/k_c, leaves the end position and the tension T
unobservable together: an end motion changes T = k_c·(Δl_mt − r·θ_m/k_gear − Δl(ξ))
(k_c ≈ 3e4 N/m: 33 µm is 1 N) and nothing in (ξ, θ_m) shows it. The one sensor that sees
T then is the motor current.

**1. Disturbance observer (load torque from the current).** The motor equation (Eq. 17,
23 with the nominal constants of the controller's model; sign conventions of
plant_api.md: a positive current winds the cable in, positive θ_m pays it out):

    J·θ̈_m = −k_t·i + τ_L − b·θ̇_m − τ_c·σ(θ̇_m) − (1/η − 1)·τ_L·σ(θ̇_m),  τ_L = T·r/k_gear,

σ(ω) = z/√(1 + z²), z = ω/ω_ε (the model's smooth sign, ``motor_friction_speed``), solved
for τ_L at tick k−1: θ̈_m = (w_k − w_{k−1})/dt from the encoder's mean speeds
w_k = (θ_k − θ_{k−1})/dt is centred there, with ω = (w_k + w_{k−1})/2 and that tick's
current sample (this alignment halves the error of the naive one in fast transients),

    τ_L = (k_t·i + b·ω + τ_c·σ(ω) + J·θ̈_m) / (1 − (1/η − 1)·σ(ω)),

then low-passed by two first-order stages of time constant τ_q (``dob_time``):
T_d = (k_gear/r)·Q[τ_L], Q = 1/(1 + τ_q s)² (discrete). The current noise (5 mA ≈ 3.6 N of
tension per sample) leaves ≈ 0.5 N at τ_q = 20 ms (measured against the true tension;
∝ 1/√τ_q for white current noise).

**2. Kalman filter on the end motion.** State (x_e, v_e, a_e): end position, velocity and
acceleration, driven by white jerk of density q_j (``jerk_density``). The same Q applied
to the sensor part m = r·θ_m/k_gear + Δl(ξ_meas) gives the measurement
z = T_d/k_c + Q[m] = Q[x_e] + noise: the motor's own motion cancels exactly (it is in
both terms), only the end's remains. For the discrete two-stage filter and the one-tick
alignment, Q[x](t − dt) = x − (2τ_q + dt)·ẋ + (3τ_q² + 3τ_q·dt + dt²/2)·ẍ + … (Taylor
expansion at s = 0), which is the measurement row H: the lag is part of the model and
x̂_e, v̂_e have none. Noise σ_z (``measurement_noise``).

**2b. The Eq. 18 velocity as a second measurement.** Differentiating Eq. 18,
v_e = ṁ + Ṫ/k_c: the sensor part's rate (a third-order tracking filter on m, as the
paper's estimator, ``velocity_bandwidth``) plus the tension's rate, for which the
controller has the force it renders (the previous tick's reference, its rate through a
first-order filter of ``rate_time``). It has no lag to speak of, but the KSF50's and the
encoder's quantization make it noisy and its Ṫ is the reference's, not the cable's —
the noise σ_v (``velocity_noise``) weights it against the current path's position
measurement, whose filter (Q and the jerk model) lags: alone, that left a low-frequency
velocity error (0.44–0.46 mm/s at p95 over 64 plants against Eq. 18's 0.34). A scalar
update with row H = [0, 1, 0] after the position update. It is a measurement of the
filter, not the Hill model's input: the reference's rate reaches the Hill model only
through the filter (the direct sum, ṁ + Ḟ_ref/k_c, is an algebraic loop through the
force–velocity slope and unstable).

**3. Bias calibration.** While the pulley slides, the force controller's stick-band
observer puts T on the identified band edge, independently of the current. After 3τ_q of
continuous sliding, and while the inertia term Q[J·θ̈_m] stays below ``bias_gate`` (in N
of tension: a wrong J must not be learnt as friction), the residual T_d − Q[T̂_obs] is
integrated (time constant ``bias_time``) into a bias of the current path for the
direction the motor turns (paying out / winding in — where a wrong τ_c or η shows),
subtracted before Q. One contraction slides too little for it to converge (measured:
it recovers < 1/2 of a 10 % τ_c error), so it helps only marginally (below).

**Use** (:class:`~nseca.emulation.controller.VirtualMuscleController` with
``end_observer``): x̂_e is the Δl_mt,ref of the force controller (its stuck-pulley
prediction then sees the end move) and the Hill model's length, v̂_e its velocity; the
force controller's stuck estimate relaxes towards k_c·(x̂_e − r·θ_m/k_gear − Δl(ξ̂)) with
``fusion_time`` (:class:`~nseca.control.force.ForceGains`).

Measured (``contraction``, improved, the nominal twin, noise seeds 0–3): RMSE
0.37–0.44 N, end-velocity RMSE 0.39–0.42 mm/s (Eq. 18 alone: 1.13–1.19 N and
1.02–1.07 mm/s; without the fusion step: 0.49–0.75 N; without the bias calibration:
0.38–0.42 N). Tuned over drawn plants, not the nominal one (``nseca ensemble
contraction --n 64``, p95, seeds 0/1/2). Without step 2b: τ_q = 30 ms gives RMSE
0.55/0.58/0.58 N, largest error 2.07/2.08/2.25 N, velocity 0.46/0.44/0.46 mm/s, against
0.55/0.61/0.65 N, 2.04/2.43/4.06 N at 20 ms (slightly better on the nominal plant);
25, 35 and 40 ms, and q_j 2e-6 or 5e-6, are worse; ≤ 15 ms destabilizes plants whose
friction is far from the model's. With step 2b (σ_v 1 mm/s, 8 Hz, 5 ms): velocity
0.34/0.32/0.33 mm/s, RMSE 0.55/0.56/0.56 N, largest error 2.24/2.43/2.45 N; σ_v 0.7 mm/s
→ 0.32 mm/s but 2.43–2.73 N; 0.3 mm/s → 0.67 mm/s and 0.76 N; 2 mm/s → 0.39–0.41 mm/s.
**Limit**: the current path is only as good as the nominal motor model — τ_c·k_gear/r ≈
40 N of tension, the gearmotor's friction is comparable to its load torque. Seed 0 with
the controller's model off and the plant unchanged (measured when the observer was
introduced, τ_q = 20 ms, from a 0.66 N baseline): τ_c ±3 % → 1.24–1.33 N, ±10 % →
3.5–3.6 N; k_t ±5 % → 1.8–2.6 N; η ±3 % → 1.6–1.9 N; J +10 % → 0.68 N, −10 % → 1.19 N;
ω_ε 5 instead of 7 rad/s → 0.76 N; k_c +10 % → 0.63 N. On hardware the motor's current-
to-torque map would have to be identified on the rig (with the tension sensor, as the
paper does for the pulley friction) to ≈ 2 %.
SI units.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numba as nb
import numpy as np

from nseca.control.model import ControllerModel
from nseca.errors import ParameterError
from nseca.layout import Layout
from nseca.mechanism import kernels as kn
from nseca.motor_kernels import ALGEBRAIC, motor_load_torque

_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}

#: The observer's parameters (:meth:`EndObserverSettings.params`): control period [s],
#: r/k_gear [m/rad], the model's k_t [N·m/A], J [kg·m²], Coulomb τ_c [N·m] and viscous b
#: [N·m·s/rad] friction, reducer loss 1/η − 1, friction speed ω_ε [rad/s], cable stiffness
#: k_c [N/m]; the low-pass gain and time constant τ_q [s], the mechanism a, b, c [m], the
#: jerk density q_j, the measurement variance σ_z² [m²], the bias gain, the sliding ticks
#: before calibrating, the inertia gate [N]; the velocity measurement's tracking-filter ω0
#: [rad/s], its variance σ_v² [m²/s²] (0: off) and the force-rate filter's gain.
OBSERVER_PARAMS = Layout("EndObserverParams", [
    "dt", "rn", "torque_constant", "inertia", "coulomb", "viscous", "gear_loss",
    "friction_speed", "cable_stiffness", "alpha", "tau", "a", "b", "c", "jerk_density",
    "noise_var", "bias_gain", "bias_run", "bias_gate", "velocity_w0", "velocity_var",
    "rate_alpha"])
#: The Kalman filter's 3×3 covariance, row-major.
COVARIANCE = Layout("Covariance3", ["p00", "p01", "p02", "p10", "p11", "p12", "p20", "p21",
                                    "p22"])
#: The observer's state: the previous motor angle [rad] and mean speed [rad/s], the two
#: low-pass stages of the load torque τ_L [N·m] and of the sensor length m [m], the end's
#: (x̂_e, v̂_e, â_e), the covariance, the current-path tension T_d [N], the previous current
#: sample [A] and sensor length [m], the force observer's estimate through Q [N], the
#: current-path bias while the motor pays out / winds in [N], the ticks the pulley has been
#: sliding, the inertia term J·θ̈_m/(1 − (1/η − 1)σ) through Q [N·m]; the tracking
#: filter on m (m̂ [m], ṁ [m/s], m̈ [m/s²]), the previous rendered force [N] and its
#: filtered rate [N/s].
OBSERVER_STATE = Layout("EndObserverState", [
    "theta", "speed", "tau1", "tau2", "m1", "m2", "x", "v", "a", ("cov", COVARIANCE),
    "t_d", "i_prev", "m_prev", "obs1", "obs2", "bias_out", "bias_in", "run", "j1", "j2",
    "mx", "mv", "ma", "f_prev", "f_rate"])
#: Outputs of :func:`end_observer_update` (the keys of :func:`observe_series`).
OBSERVER_OUTPUT = Layout("EndObserverOutput", [
    "position", "velocity", "acceleration", "current_tension", "raw_length"])
OP = OBSERVER_PARAMS.index
Q = OBSERVER_STATE.index
CV = COVARIANCE.index
OO = OBSERVER_OUTPUT.index
_NQ = OBSERVER_STATE.size
_NOO = OBSERVER_OUTPUT.size


@nb.njit(**_JIT)
def _measure(s, x, v, a, h0, h1, h2, innov, r):
    """Kalman update of the end state (x, v, a) with one scalar measurement of row
    h = [h0, h1, h2], innovation ``innov`` and variance r: P·h, s = hᵀPh + r, K = Ph/s,
    P ← P − K·(Ph)ᵀ on the symmetric covariance in ``s``; returns the updated state."""
    p00, p01, p02 = s[Q.cov + CV.p00], s[Q.cov + CV.p01], s[Q.cov + CV.p02]
    p11, p12, p22 = s[Q.cov + CV.p11], s[Q.cov + CV.p12], s[Q.cov + CV.p22]
    ph0 = p00 * h0 + p01 * h1 + p02 * h2
    ph1 = p01 * h0 + p11 * h1 + p12 * h2
    ph2 = p02 * h0 + p12 * h1 + p22 * h2
    sv = h0 * ph0 + h1 * ph1 + h2 * ph2 + r
    k0, k1, k2 = ph0 / sv, ph1 / sv, ph2 / sv
    s[Q.cov + CV.p00] = p00 - k0 * ph0
    s[Q.cov + CV.p01] = s[Q.cov + CV.p10] = p01 - k0 * ph1
    s[Q.cov + CV.p02] = s[Q.cov + CV.p20] = p02 - k0 * ph2
    s[Q.cov + CV.p11] = p11 - k1 * ph1
    s[Q.cov + CV.p12] = s[Q.cov + CV.p21] = p12 - k1 * ph2
    s[Q.cov + CV.p22] = p22 - k2 * ph2
    return x + k0 * innov, v + k1 * innov, a + k2 * innov


@nb.njit(**_JIT)
def end_observer_update(s, p, defl, theta, current, t_init, init, out, t_obs=math.nan,
                        sliding=0.0, force=math.nan):
    """One tick (module docstring). ``t_init``: the tension to start from at ``init`` = 1
    (the controller's first estimate) [N]; ``t_obs``, ``sliding``: the force controller's
    stick-band estimate [N] and sliding state (±1, 0: stuck) of the previous tick (bias
    calibration; NaN: none); ``force``: the force rendered, the previous tick's
    reference [N] (step 2b; NaN: no velocity measurement). ``out``:
    :data:`OBSERVER_OUTPUT` (x̂_e, v̂_e, â_e, T_d, m)."""
    m = kn.sensed_mt_length(defl, theta, p[OP.rn], p[OP.a], p[OP.b], p[OP.c])
    dt = p[OP.dt]
    if init == 1:
        for q in range(_NQ):
            s[q] = 0.0
        s[Q.theta] = theta
        s[Q.tau1] = t_init * p[OP.rn]  # filtered load torque τ_L [N·m]
        s[Q.tau2] = s[Q.tau1]
        s[Q.m1] = m
        s[Q.m2] = m
        s[Q.m_prev] = m
        s[Q.i_prev] = current
        s[Q.x] = m + t_init / p[OP.cable_stiffness]
        s[Q.mx] = m
        s[Q.f_prev] = t_init
        s[Q.cov + CV.p00] = (1.0 / p[OP.cable_stiffness]) ** 2  # (1 N of tension)²
        s[Q.cov + CV.p11] = 1e-6                                # (1 mm/s)²
        s[Q.cov + CV.p22] = 1e-4                                # (10 mm/s²)²
        s[Q.t_d] = t_init
        s[Q.obs1] = t_init
        s[Q.obs2] = t_init
        out[OO.position] = s[Q.x]
        out[OO.velocity] = 0.0
        out[OO.acceleration] = 0.0
        out[OO.current_tension] = t_init
        out[OO.raw_length] = m
        return
    # 1. disturbance observer at tick k−1 (the acceleration (w_k − w_{k−1})/dt is
    #    centred there, with the mean speed (w_k + w_{k−1})/2, that tick's current and m)
    w = (theta - s[Q.theta]) / dt
    acc = (w - s[Q.speed]) / dt
    wc = 0.5 * (w + s[Q.speed])
    s[Q.theta] = theta
    s[Q.speed] = w
    tau_l, tja, sg = motor_load_torque(wc, wc / p[OP.friction_speed],
                                       p[OP.torque_constant] * s[Q.i_prev],
                                       p[OP.inertia] * acc, p[OP.viscous], p[OP.coulomb],
                                       p[OP.gear_loss], ALGEBRAIC)
    # the calibrated bias of the motor model, per direction of motion (step 3)
    wp = 0.5 * (1.0 + sg)
    tau_l -= (wp * s[Q.bias_out] + (1.0 - wp) * s[Q.bias_in]) * p[OP.rn]
    s[Q.i_prev] = current
    al = p[OP.alpha]
    s[Q.tau1] += al * (tau_l - s[Q.tau1])
    s[Q.tau2] += al * (s[Q.tau1] - s[Q.tau2])
    s[Q.m1] += al * (s[Q.m_prev] - s[Q.m1])
    s[Q.m2] += al * (s[Q.m1] - s[Q.m2])
    s[Q.j1] += al * (tja - s[Q.j1])
    s[Q.j2] += al * (s[Q.j1] - s[Q.j2])
    s[Q.m_prev] = m
    t_d = s[Q.tau2] / p[OP.rn]
    # 3. bias calibration: while the pulley slides the force observer's tension is the
    #    identified band edge, independent of the current; after 3τ_q of sliding (Q's
    #    window inside the slide) the residual T_d − Q[T̂_obs] is integrated into the
    #    bias of the current direction of motion
    if t_obs == t_obs:
        s[Q.obs1] += al * (t_obs - s[Q.obs1])
        s[Q.obs2] += al * (s[Q.obs1] - s[Q.obs2])
        if sliding != 0.0:
            s[Q.run] += 1.0
        else:
            s[Q.run] = 0.0
        if p[OP.bias_gain] > 0.0 and s[Q.run] >= p[OP.bias_run] and \
                abs(s[Q.j2]) / p[OP.rn] <= p[OP.bias_gate]:
            r = t_d - s[Q.obs2]
            s[Q.bias_out] += p[OP.bias_gain] * wp * r
            s[Q.bias_in] += p[OP.bias_gain] * (1.0 - wp) * r
    z = t_d / p[OP.cable_stiffness] + s[Q.m2]
    # 2. Kalman filter: predict (constant acceleration, white jerk of density q_j) ...
    x = s[Q.x] + dt * s[Q.v] + 0.5 * dt * dt * s[Q.a]
    v = s[Q.v] + dt * s[Q.a]
    a = s[Q.a]
    p00, p01, p02 = s[Q.cov + CV.p00], s[Q.cov + CV.p01], s[Q.cov + CV.p02]
    p11, p12, p22 = s[Q.cov + CV.p11], s[Q.cov + CV.p12], s[Q.cov + CV.p22]
    h2 = 0.5 * dt * dt
    # P ← F P Fᵀ + Q, F = [[1, dt, dt²/2], [0, 1, dt], [0, 0, 1]] (symmetric parts)
    n00 = (p00 + 2 * dt * p01 + 2 * h2 * p02 + dt * dt * p11 + 2 * dt * h2 * p12
           + h2 * h2 * p22)
    n01 = p01 + dt * p02 + dt * p11 + (dt * dt + h2) * p12 + dt * h2 * p22
    n02 = p02 + dt * p12 + h2 * p22
    n11 = p11 + 2 * dt * p12 + dt * dt * p22
    n12 = p12 + dt * p22
    n22 = p22
    qj = p[OP.jerk_density]
    n00 += qj * dt**5 / 20.0
    n01 += qj * dt**4 / 8.0
    n02 += qj * dt**3 / 6.0
    n11 += qj * dt**3 / 3.0
    n12 += qj * dt**2 / 2.0
    n22 += qj * dt
    # ... update with the lag-aware row: Q[x](t − dt) ≈ x − (2τ + dt)·ẋ
    #     + (3τ² + 3τ·dt + dt²/2)·ẍ (module docstring)
    tau = p[OP.tau]
    h0 = 1.0
    h1 = -(2.0 * tau + dt)
    hh = 3.0 * tau * tau + 3.0 * tau * dt + 0.5 * dt * dt
    s[Q.cov + CV.p00], s[Q.cov + CV.p01], s[Q.cov + CV.p02] = n00, n01, n02
    s[Q.cov + CV.p11], s[Q.cov + CV.p12], s[Q.cov + CV.p22] = n11, n12, n22
    x, v, a = _measure(s, x, v, a, h0, h1, hh, z - (h0 * x + h1 * v + hh * a),
                       p[OP.noise_var])
    # ... and with the rendered force's Eq. 18 velocity (step 2b): ṁ from a tracking
    #     filter on m plus the force's rate / k_c, a measurement of v_e (row H = [0, 1, 0])
    if p[OP.velocity_var] > 0.0 and force == force:
        w0 = p[OP.velocity_w0]
        e = m - s[Q.mx]
        mv = s[Q.mv]
        s[Q.mx] += dt * (mv + 3.0 * w0 * e)
        s[Q.mv] += dt * (s[Q.ma] + 3.0 * w0 * w0 * e)
        s[Q.ma] += dt * (w0 * w0 * w0 * e)
        s[Q.f_rate] += p[OP.rate_alpha] * ((force - s[Q.f_prev]) / dt - s[Q.f_rate])
        s[Q.f_prev] = force
        x, v, a = _measure(s, x, v, a, 0.0, 1.0, 0.0,
                           s[Q.mv] + s[Q.f_rate] / p[OP.cable_stiffness] - v,
                           p[OP.velocity_var])
    s[Q.x], s[Q.v], s[Q.a] = x, v, a
    s[Q.t_d] = t_d
    out[OO.position] = x
    out[OO.velocity] = v
    out[OO.acceleration] = a
    out[OO.current_tension] = t_d
    out[OO.raw_length] = m


@dataclass(frozen=True)
class EndObserverSettings:
    """Settings of the end observer (module docstring): ``dob_time`` τ_q [s] of the
    current path's two-stage low-pass, ``jerk_density`` q_j [m²/s⁵] of the end-motion
    model, ``measurement_noise`` σ_z [m]; ``fusion_time`` [s]: the force controller's
    stuck-pulley estimate relaxes towards the tension this end estimate implies with
    this time constant (:class:`nseca.control.force.ForceGains` ``fusion_time``);
    ``bias_time`` [s]: time constant of the bias calibration while the pulley slides
    (0: off); ``velocity_noise`` σ_v [m/s] of the Eq. 18 velocity measurement (step 2b;
    0: off), ``velocity_bandwidth`` [Hz] of its tracking filter on m, ``rate_time`` [s]
    of the first-order filter on the rendered force's rate."""

    dob_time: float = 0.03
    jerk_density: float = 3.0e-6
    measurement_noise: float = 3.0e-5
    fusion_time: float = 0.1
    bias_time: float = 0.3
    bias_gate: float = 1.0
    velocity_noise: float = 1.0e-3
    velocity_bandwidth: float = 8.0
    rate_time: float = 0.005

    def __post_init__(self) -> None:
        own = "EndObserverSettings"
        for name, lo, hi in (("dob_time", 1e-4, 1.0), ("jerk_density", 1e-12, 1e6),
                             ("measurement_noise", 1e-9, 1e-1),
                             ("fusion_time", 0.0, 100.0),
                             ("bias_time", 0.0, 100.0), ("bias_gate", 0.0, 1e6),
                             ("velocity_noise", 0.0, 1.0), ("velocity_bandwidth", 1e-3, 100.0),
                             ("rate_time", 0.0, 1.0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (
                    math.isfinite(v) and lo <= v <= hi):
                raise ParameterError(name, v, f"in [{lo:g}, {hi:g}]", owner=own)

    def params(self, model: ControllerModel, dt: float) -> np.ndarray:
        """The kernel's parameter array for ``model`` at control period ``dt`` [s]."""
        w0 = 2 * math.pi * self.velocity_bandwidth
        if w0 * dt > 0.3:
            raise ParameterError("velocity_bandwidth", self.velocity_bandwidth,
                                 f"≤ {0.3 / (2 * math.pi * dt):.4g} Hz at dt = {dt} s "
                                 "(forward-Euler tracking filter)", owner="EndObserverSettings")
        m = model.mechanism
        return OBSERVER_PARAMS.pack({
            "dt": dt, "rn": model.wheel_radius / model.gear_ratio,
            "torque_constant": model.torque_constant, "inertia": model.inertia,
            "coulomb": model.motor_coulomb, "viscous": model.motor_viscous,
            "gear_loss": 1.0 / model.gear_efficiency - 1.0,
            "friction_speed": model.motor_friction_speed,
            "cable_stiffness": model.cable_stiffness, "alpha": dt / (self.dob_time + dt),
            "tau": self.dob_time, "a": m.a, "b": m.b, "c": m.c,
            "jerk_density": self.jerk_density, "noise_var": self.measurement_noise ** 2,
            "bias_gain": dt / (self.bias_time + dt) if self.bias_time > 0 else 0.0,
            "bias_run": math.ceil(3.0 * self.dob_time / dt), "bias_gate": self.bias_gate,
            "velocity_w0": w0,
            "velocity_var": self.velocity_noise ** 2,
            "rate_alpha": dt / (self.rate_time + dt)},
            owner="EndObserverSettings")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@nb.njit(**_JIT)
def _series(p, defl, theta, current, force, t0, out):
    s = np.zeros(_NQ)
    o = np.zeros(_NOO)
    for k in range(defl.shape[0]):
        end_observer_update(s, p, defl[k], theta[k], current[k], t0, 1 if k == 0 else 0, o,
                            math.nan, 0.0, force[k - 1] if k > 0 else math.nan)
        for q in range(o.shape[0]):
            out[k, q] = o[q]


def observe_series(model: ControllerModel, settings: EndObserverSettings, dt: float,
                   spring_deflection: Any, motor_angle: Any, motor_current: Any,
                   initial_tension: float, force: Any = None) -> dict[str, np.ndarray]:
    """The end observer run over recorded sensor series (same kernel as the controller):
    ``position`` x̂_e [m], ``velocity`` v̂_e [m/s], ``acceleration`` [m/s²],
    ``current_tension`` T_d [N] (lagged by Q) and ``raw_length`` m [m] per sample.
    ``force``: the rendered force per sample [N] for the velocity measurement (step 2b;
    the observer uses the previous sample's, as the controller does); None: without it."""
    d = np.ascontiguousarray(spring_deflection, dtype=float)
    th = np.ascontiguousarray(motor_angle, dtype=float)
    cur = np.ascontiguousarray(motor_current, dtype=float)
    f = np.full(d.shape, math.nan) if force is None else np.ascontiguousarray(force,
                                                                               dtype=float)
    if not (d.shape == th.shape == cur.shape == f.shape) or d.ndim != 1:
        raise ParameterError("spring_deflection/motor_angle/motor_current/force",
                             (d.shape, th.shape, cur.shape, f.shape),
                             "1-D arrays of equal length", owner="observe_series")
    out = np.zeros((d.size, OBSERVER_OUTPUT.size))
    _series(settings.params(model, dt), d, th, cur, f, float(initial_tension), out)
    return {name: out[:, OBSERVER_OUTPUT.offset(name)] for name in OBSERVER_OUTPUT.fields}
