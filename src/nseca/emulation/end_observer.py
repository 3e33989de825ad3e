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
tension per sample) leaves ≈ 0.5 N at τ_q = 20 ms (measured against the true tension).

**2. Kalman filter on the end motion.** State (x_e, v_e, a_e): end position, velocity and
acceleration, driven by white jerk of density q_j (``jerk_density``). The same Q applied
to the sensor part m = r·θ_m/k_gear + Δl(ξ_meas) gives the measurement
z = T_d/k_c + Q[m] = Q[x_e] + noise: the motor's own motion cancels exactly (it is in
both terms), only the end's remains. For the discrete two-stage filter and the one-tick
alignment, Q[x](t − dt) = x − (2τ_q + dt)·ẋ + (3τ_q² + 3τ_q·dt + dt²/2)·ẍ + … (Taylor
expansion at s = 0), which is the measurement row H: the lag is part of the model and
x̂_e, v̂_e have none. Noise σ_z (``measurement_noise``).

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

Measured (``contraction``, improved, default settings, seeds 0–3): RMSE 0.64–0.68 N
(Eq. 18 alone: 5.8–6.2 N; without the fusion step: 1.05–2.7 N; without the bias
calibration: 0.62–0.68 N; told the trajectory: 0.48–0.67 N). **Limit**: the current
path is only as good as the nominal motor model — τ_c·k_gear/r ≈ 40 N of tension, the
gearmotor's friction is comparable to its load torque. Seed 0 with the controller's
model off (the plant unchanged): τ_c ±3 % → 1.24–1.33 N, ±10 % → 3.5–3.6 N; k_t ±5 % →
1.8–2.6 N; η ±3 % → 1.6–1.9 N; J +10 % → 0.68 N, −10 % → 1.19 N; ω_ε 5 instead of
7 rad/s → 0.76 N; k_c +10 % → 0.63 N. On hardware the motor's current-to-torque map
would have to be identified on the rig (with the tension sensor, as the paper does for
the pulley friction) to ≈ 2 %.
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
from nseca.mechanism import kernels as kn

_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}

# parameter layout
(O_DT, O_RN, O_KT, O_J, O_TC, O_BV, O_G, O_WEPS, O_KC, O_ALPHA, O_TAU, O_A, O_B, O_C,
 O_QJ, O_R, O_GB, O_NRUN, O_JGATE) = range(19)
O_NPARAM = 19
# state layout
(Q_TH, Q_W, Q_Y1, Q_Y2, Q_M1, Q_M2, Q_X, Q_V, Q_A) = range(9)
Q_P = 9            # 3×3 covariance, row-major (9 values)
Q_TD = 18          # current-path tension T_d [N]
Q_IPREV = 19       # previous current sample [A]
Q_MPREV = 20       # previous sensor length m [m]
Q_O1, Q_O2 = 21, 22  # the force observer's estimate through Q [N]
Q_BP, Q_BN = 23, 24  # current-path bias while the motor pays out / winds in [N]
Q_RUN = 25           # ticks the pulley has been sliding
Q_J1, Q_J2 = 26, 27  # the inertia term J·θ̈_m/(1 − (1/η − 1)σ) through Q [N·m]
O_NSTATE = 28
#: outputs of :func:`end_observer_update`: x̂_e, v̂_e, â_e, T_d, raw length m
O_NOUT = 5


@nb.njit(**_JIT)
def _sigma(w, weps):
    z = w / weps
    return z / math.sqrt(1.0 + z * z)


@nb.njit(**_JIT)
def end_observer_update(s, p, defl, theta, current, t_init, init, out, t_obs=math.nan,
                        sliding=0.0):
    """One tick (module docstring). ``t_init``: the tension to start from at ``init`` = 1
    (the controller's first estimate) [N]; ``t_obs``, ``sliding``: the force controller's
    stick-band estimate [N] and sliding state (±1, 0: stuck) of the previous tick (bias
    calibration; NaN: none). ``out`` = (x̂_e, v̂_e, â_e, T_d, m)."""
    m = kn.sensed_mt_length(defl, theta, p[O_RN], p[O_A], p[O_B], p[O_C])
    dt = p[O_DT]
    if init == 1:
        for q in range(O_NSTATE):
            s[q] = 0.0
        s[Q_TH] = theta
        s[Q_Y1] = t_init * p[O_RN]  # filtered load torque τ_L [N·m]
        s[Q_Y2] = s[Q_Y1]
        s[Q_M1] = m
        s[Q_M2] = m
        s[Q_MPREV] = m
        s[Q_IPREV] = current
        s[Q_X] = m + t_init / p[O_KC]
        s[Q_P + 0] = (1.0 / p[O_KC]) ** 2          # (1 N of tension)²
        s[Q_P + 4] = 1e-6                          # (1 mm/s)²
        s[Q_P + 8] = 1e-4                          # (10 mm/s²)²
        s[Q_TD] = t_init
        s[Q_O1] = t_init
        s[Q_O2] = t_init
        out[0] = s[Q_X]
        out[1] = 0.0
        out[2] = 0.0
        out[3] = t_init
        out[4] = m
        return
    # 1. disturbance observer at tick k−1 (the acceleration (w_k − w_{k−1})/dt is
    #    centred there, with the mean speed (w_k + w_{k−1})/2, that tick's current and m)
    w = (theta - s[Q_TH]) / dt
    acc = (w - s[Q_W]) / dt
    wc = 0.5 * (w + s[Q_W])
    s[Q_TH] = theta
    s[Q_W] = w
    sg = _sigma(wc, p[O_WEPS])
    den = 1.0 - p[O_G] * sg
    tja = p[O_J] * acc / den
    tau_l = (p[O_KT] * s[Q_IPREV] + p[O_BV] * wc + p[O_TC] * sg) / den + tja
    # the calibrated bias of the motor model, per direction of motion (step 3)
    wp = 0.5 * (1.0 + sg)
    tau_l -= (wp * s[Q_BP] + (1.0 - wp) * s[Q_BN]) * p[O_RN]
    s[Q_IPREV] = current
    al = p[O_ALPHA]
    s[Q_Y1] += al * (tau_l - s[Q_Y1])
    s[Q_Y2] += al * (s[Q_Y1] - s[Q_Y2])
    s[Q_M1] += al * (s[Q_MPREV] - s[Q_M1])
    s[Q_M2] += al * (s[Q_M1] - s[Q_M2])
    s[Q_J1] += al * (tja - s[Q_J1])
    s[Q_J2] += al * (s[Q_J1] - s[Q_J2])
    s[Q_MPREV] = m
    t_d = s[Q_Y2] / p[O_RN]
    # 3. bias calibration: while the pulley slides the force observer's tension is the
    #    identified band edge, independent of the current; after 3τ_q of sliding (Q's
    #    window inside the slide) the residual T_d − Q[T̂_obs] is integrated into the
    #    bias of the current direction of motion
    if t_obs == t_obs:
        s[Q_O1] += al * (t_obs - s[Q_O1])
        s[Q_O2] += al * (s[Q_O1] - s[Q_O2])
        if sliding != 0.0:
            s[Q_RUN] += 1.0
        else:
            s[Q_RUN] = 0.0
        if p[O_GB] > 0.0 and s[Q_RUN] >= p[O_NRUN] and \
                abs(s[Q_J2]) / p[O_RN] <= p[O_JGATE]:
            r = t_d - s[Q_O2]
            s[Q_BP] += p[O_GB] * wp * r
            s[Q_BN] += p[O_GB] * (1.0 - wp) * r
    z = t_d / p[O_KC] + s[Q_M2]
    # 2. Kalman filter: predict (constant acceleration, white jerk of density q_j) ...
    x = s[Q_X] + dt * s[Q_V] + 0.5 * dt * dt * s[Q_A]
    v = s[Q_V] + dt * s[Q_A]
    a = s[Q_A]
    p00, p01, p02 = s[Q_P + 0], s[Q_P + 1], s[Q_P + 2]
    p11, p12, p22 = s[Q_P + 4], s[Q_P + 5], s[Q_P + 8]
    h2 = 0.5 * dt * dt
    # P ← F P Fᵀ + Q, F = [[1, dt, dt²/2], [0, 1, dt], [0, 0, 1]] (symmetric parts)
    n00 = (p00 + 2 * dt * p01 + 2 * h2 * p02 + dt * dt * p11 + 2 * dt * h2 * p12
           + h2 * h2 * p22)
    n01 = p01 + dt * p02 + dt * p11 + (dt * dt + h2) * p12 + dt * h2 * p22
    n02 = p02 + dt * p12 + h2 * p22
    n11 = p11 + 2 * dt * p12 + dt * dt * p22
    n12 = p12 + dt * p22
    n22 = p22
    qj = p[O_QJ]
    n00 += qj * dt**5 / 20.0
    n01 += qj * dt**4 / 8.0
    n02 += qj * dt**3 / 6.0
    n11 += qj * dt**3 / 3.0
    n12 += qj * dt**2 / 2.0
    n22 += qj * dt
    # ... update with the lag-aware row: Q[x](t − dt) ≈ x − (2τ + dt)·ẋ
    #     + (3τ² + 3τ·dt + dt²/2)·ẍ (module docstring)
    tau = p[O_TAU]
    h0 = 1.0
    h1 = -(2.0 * tau + dt)
    hh = 3.0 * tau * tau + 3.0 * tau * dt + 0.5 * dt * dt
    ph0 = n00 * h0 + n01 * h1 + n02 * hh
    ph1 = n01 * h0 + n11 * h1 + n12 * hh
    ph2 = n02 * h0 + n12 * h1 + n22 * hh
    sv = h0 * ph0 + h1 * ph1 + hh * ph2 + p[O_R]
    innov = z - (h0 * x + h1 * v + hh * a)
    k0, k1, k2 = ph0 / sv, ph1 / sv, ph2 / sv
    x += k0 * innov
    v += k1 * innov
    a += k2 * innov
    s[Q_P + 0] = n00 - k0 * ph0
    s[Q_P + 1] = s[Q_P + 3] = n01 - k0 * ph1
    s[Q_P + 2] = s[Q_P + 6] = n02 - k0 * ph2
    s[Q_P + 4] = n11 - k1 * ph1
    s[Q_P + 5] = s[Q_P + 7] = n12 - k1 * ph2
    s[Q_P + 8] = n22 - k2 * ph2
    s[Q_X], s[Q_V], s[Q_A] = x, v, a
    s[Q_TD] = t_d
    out[0] = x
    out[1] = v
    out[2] = a
    out[3] = t_d
    out[4] = m


@dataclass(frozen=True)
class EndObserverSettings:
    """Settings of the end observer (module docstring): ``dob_time`` τ_q [s] of the
    current path's two-stage low-pass, ``jerk_density`` q_j [m²/s⁵] of the end-motion
    model, ``measurement_noise`` σ_z [m]; ``fusion_time`` [s]: the force controller's
    stuck-pulley estimate relaxes towards the tension this end estimate implies with
    this time constant (:class:`nseca.control.force.ForceGains` ``fusion_time``);
    ``bias_time`` [s]: time constant of the bias calibration while the pulley slides
    (0: off)."""

    dob_time: float = 0.02
    jerk_density: float = 3.0e-6
    measurement_noise: float = 3.0e-5
    fusion_time: float = 0.1
    bias_time: float = 0.3
    bias_gate: float = 1.0

    def __post_init__(self) -> None:
        own = "EndObserverSettings"
        for name, lo, hi in (("dob_time", 1e-4, 1.0), ("jerk_density", 1e-12, 1e6),
                             ("measurement_noise", 1e-9, 1e-1),
                             ("fusion_time", 0.0, 100.0),
                             ("bias_time", 0.0, 100.0), ("bias_gate", 0.0, 1e6)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (
                    math.isfinite(v) and lo <= v <= hi):
                raise ParameterError(name, v, f"in [{lo:g}, {hi:g}]", owner=own)

    def params(self, model: ControllerModel, dt: float) -> np.ndarray:
        """The kernel's parameter array for ``model`` at control period ``dt`` [s]."""
        m = model.mechanism
        p = np.zeros(O_NPARAM)
        p[O_DT] = dt
        p[O_RN] = model.wheel_radius / model.gear_ratio
        p[O_KT] = model.torque_constant
        p[O_J] = model.inertia
        p[O_TC] = model.motor_coulomb
        p[O_BV] = model.motor_viscous
        p[O_G] = 1.0 / model.gear_efficiency - 1.0
        p[O_WEPS] = model.motor_friction_speed
        p[O_KC] = model.cable_stiffness
        p[O_ALPHA] = dt / (self.dob_time + dt)
        p[O_TAU] = self.dob_time
        p[O_A], p[O_B], p[O_C] = m.a, m.b, m.c
        p[O_QJ] = self.jerk_density
        p[O_R] = self.measurement_noise ** 2
        p[O_GB] = dt / (self.bias_time + dt) if self.bias_time > 0 else 0.0
        p[O_NRUN] = math.ceil(3.0 * self.dob_time / dt)
        p[O_JGATE] = self.bias_gate
        return p

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


@nb.njit(**_JIT)
def _series(p, defl, theta, current, t0, out):
    s = np.zeros(O_NSTATE)
    o = np.zeros(O_NOUT)
    for k in range(defl.shape[0]):
        end_observer_update(s, p, defl[k], theta[k], current[k], t0, 1 if k == 0 else 0, o)
        for q in range(O_NOUT):
            out[k, q] = o[q]


def observe_series(model: ControllerModel, settings: EndObserverSettings, dt: float,
                   spring_deflection: Any, motor_angle: Any, motor_current: Any,
                   initial_tension: float) -> dict[str, np.ndarray]:
    """The end observer run over recorded sensor series (same kernel as the controller):
    ``position`` x̂_e [m], ``velocity`` v̂_e [m/s], ``acceleration`` [m/s²],
    ``current_tension`` T_d [N] (lagged by Q) and ``raw_length`` m [m] per sample."""
    d = np.ascontiguousarray(spring_deflection, dtype=float)
    th = np.ascontiguousarray(motor_angle, dtype=float)
    cur = np.ascontiguousarray(motor_current, dtype=float)
    if not (d.shape == th.shape == cur.shape) or d.ndim != 1:
        raise ParameterError("spring_deflection/motor_angle/motor_current",
                             (d.shape, th.shape, cur.shape), "1-D arrays of equal length",
                             owner="observe_series")
    out = np.zeros((d.size, O_NOUT))
    _series(settings.params(model, dt), d, th, cur, float(initial_tension), out)
    return {"position": out[:, 0], "velocity": out[:, 1], "acceleration": out[:, 2],
            "current_tension": out[:, 3], "raw_length": out[:, 4]}
