"""The virtual muscle's length and velocity from the sensors (Eq. 14, Eq. 18).

The controller sees only :class:`~nseca.interface.SensorSample`. Its actuator length
(the cable end position, Δl_mt) follows from Eq. 18 solved for Δl_mt, with the
**controller's** mechanism (Eq. 14) and nominal constants, plus the cable stretch:

    Δl_mt = r·θ_m/k_gear + Δl(ξ) + F/k_c,     ξ = b − (KSF50 reading),

where F is the force the loop is rendering (the previous tick's reference — the tension
the loop holds; the tension sensor is never read). Sign conventions: nseca.actuator
(positive θ_m pays cable out; Δl_mt grows when the cable is pulled out).

Filters (discrete, one update per control tick dt):

* **length**: first-order low-pass of time constant ``length_time`` (default 2 ms) on the
  raw Eq. 18 value: lag ≈ ``length_time`` + dt/2 (the zero-order hold); it removes the
  KSF50's sample noise (≈ 6 µm RMS on b − ξ, ≈ 10 µm on Δl) from f_l and f_PE.
* **velocity**: a third-order tracking filter (state-variable differentiator) on the raw
  length, all three poles at −ω0 (ω0 = 2π·``velocity_bandwidth``):

      e = Δl_raw − x̂;  x̂' = v̂ + 3ω0·e;  v̂' = â + 3ω0²·e;  â' = ω0³·e

  (forward Euler per tick). It is a type-3 loop: for a motion of constant acceleration
  (and even constant jerk) its velocity has **no steady lag** in continuous time; the
  forward-Euler discretization leaves a delay of ≈ 1.5 ticks (1.5 ms); the transfer from length
  to velocity is s·(3ω0s² + 3ω0²s + ω0³)/(s + ω0)³, i.e. the derivative with an error
  ≈ −(s/ω0)³ (3 % phase-free amplitude error at ω0/3). A first-order filtered difference
  of the same noise level would lag by its time constant (≈ 20 ms), which the force–
  velocity curve turns into several newtons at BIClong's slopes. Its noise is ≈
  σ_x·√(dt·I·ω0³) with I ≈ 2.3 (computed in the tests).
  The velocity is taken from Eq. 18 **without** the cable-stretch term: with the
  reference force in it, dF_ref/dt/k_c would feed the force–velocity slope straight back
  into the reference (an unstable algebraic loop, pole at +k_c/(dF/dv)); the price is an
  error −Ṫ/k_c (≈ 0.7 mm/s at 20 N/s).
* **motor speed** θ̇_m: first-order filtered encoder difference (``motor_speed_time``),
  used only for the friction part of the current feedforward.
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

_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}

#: The estimator's parameters (:meth:`EstimatorSettings.params`): control period [s],
#: r/k_gear [m/rad], the controller's mechanism a, b, c [m], cable stiffness k_c [N/m],
#: the length filter's gain, the velocity filter's ω0 [rad/s], the motor-speed filter's
#: gain, the cable stretch on (1/0).
ESTIMATOR_PARAMS = Layout("EstimatorParams", [
    "dt", "rn", "a", "b", "c", "cable_stiffness", "alpha_length", "w0", "alpha_speed",
    "stretch"])
#: Its state: the filtered length [m], the tracking filter's (x̂, v̂, â), the previous
#: motor angle [rad], the filtered motor speed [rad/s].
ESTIMATOR_STATE = Layout("EstimatorState", [
    "length", "x_hat", "v_hat", "a_hat", "theta_prev", "motor_speed"])
#: Outputs of :func:`estimator_update` (see there).
ESTIMATOR_OUTPUT = Layout("EstimatorOutput", [
    "length", "velocity", "acceleration", "motor_speed", "raw_length", "length_filtered"])
EP = ESTIMATOR_PARAMS.index
ES = ESTIMATOR_STATE.index
EO = ESTIMATOR_OUTPUT.index
_NES = ESTIMATOR_STATE.size
_NEO = ESTIMATOR_OUTPUT.size


@nb.njit(**_JIT)
def raw_length(p, defl, theta, force):
    """Eq. 18 solved for Δl_mt [m] from the KSF50 reading ``defl`` [m], the encoder angle
    ``theta`` [rad] and the rendered force [N] (cable stretch F/k_c if enabled)."""
    x = kn.sensed_mt_length(defl, theta, p[EP.rn], p[EP.a], p[EP.b], p[EP.c])
    if force > 0.0:
        x += force / p[EP.cable_stiffness]
    return x


@nb.njit(**_JIT)
def estimator_update(s, p, defl, theta, force, x_known, init, out):
    """One tick of the estimator (module docstring); ``init`` = 1 starts it at rest.

    ``x_known``: the end position if the controller is told it (NaN: Eq. 18 on the
    sensors). ``out``: (length with the cable stretch ``force``/k_c — what the Hill model
    sees —, velocity, acceleration, motor speed, raw Eq. 18 length without the stretch,
    filtered length without the stretch — what Eq. 18's reference uses)."""
    known = x_known == x_known
    x0 = x_known if known else raw_length(p, defl, theta, 0.0)
    if init == 1:
        s[ES.length] = x0
        s[ES.x_hat] = x0
        s[ES.v_hat] = 0.0
        s[ES.a_hat] = 0.0
        s[ES.theta_prev] = theta
        s[ES.motor_speed] = 0.0
    else:
        dt = p[EP.dt]
        if known:
            s[ES.length] = x0
        else:
            s[ES.length] += p[EP.alpha_length] * (x0 - s[ES.length])
        w0 = p[EP.w0]
        e = x0 - s[ES.x_hat]
        xh = s[ES.x_hat] + dt * (s[ES.v_hat] + 3.0 * w0 * e)
        vh = s[ES.v_hat] + dt * (s[ES.a_hat] + 3.0 * w0 * w0 * e)
        ah = s[ES.a_hat] + dt * (w0 * w0 * w0 * e)
        s[ES.x_hat], s[ES.v_hat], s[ES.a_hat] = xh, vh, ah
        w = (theta - s[ES.theta_prev]) / dt
        s[ES.motor_speed] += p[EP.alpha_speed] * (w - s[ES.motor_speed])
        s[ES.theta_prev] = theta
    stretch = 0.0
    if (not known) and p[EP.stretch] > 0.5 and force > 0.0:
        stretch = force / p[EP.cable_stiffness]
    out[EO.length] = s[ES.length] + stretch
    out[EO.velocity] = s[ES.v_hat]
    out[EO.acceleration] = s[ES.a_hat]
    out[EO.motor_speed] = s[ES.motor_speed]
    out[EO.raw_length] = x0
    out[EO.length_filtered] = s[ES.length]


@nb.njit(**_JIT)
def _series(p, defl, theta, force, out):
    s = np.zeros(_NES)
    o = np.zeros(_NEO)
    for k in range(defl.shape[0]):
        estimator_update(s, p, defl[k], theta[k], force[k], math.nan, 1 if k == 0 else 0, o)
        for q in range(o.shape[0]):
            out[k, q] = o[q]


@dataclass(frozen=True)
class EstimatorSettings:
    """Filter settings (module docstring): ``length_time`` [s], ``velocity_bandwidth``
    [Hz], ``motor_speed_time`` [s], ``cable_stretch`` (add F/k_c in Eq. 18)."""

    length_time: float = 0.002
    velocity_bandwidth: float = 8.0
    motor_speed_time: float = 0.005
    cable_stretch: bool = True

    def __post_init__(self) -> None:
        own = "EstimatorSettings"
        for name in ("length_time", "motor_speed_time"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (
                    math.isfinite(v) and 0 <= v <= 1.0):
                raise ParameterError(name, v, "a time constant in [0, 1] s", owner=own)
        v = self.velocity_bandwidth
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (
                math.isfinite(v) and 0 < v <= 100.0):
            raise ParameterError("velocity_bandwidth", v, "in (0, 100] Hz", owner=own)
        if not isinstance(self.cable_stretch, bool):
            raise ParameterError("cable_stretch", self.cable_stretch, "True or False",
                                 owner=own)

    def params(self, model: ControllerModel, dt: float) -> np.ndarray:
        """The estimator's parameter array for ``model`` at control period ``dt``."""
        w0 = 2 * math.pi * self.velocity_bandwidth
        if w0 * dt > 0.3:
            raise ParameterError("velocity_bandwidth", self.velocity_bandwidth,
                                 f"≤ {0.3 / (2 * math.pi * dt):.4g} Hz at dt = {dt} s "
                                 "(forward-Euler tracking filter)", owner="EstimatorSettings")
        m = model.mechanism
        return ESTIMATOR_PARAMS.pack({
            "dt": dt, "rn": model.wheel_radius / model.gear_ratio, "a": m.a, "b": m.b,
            "c": m.c, "cable_stiffness": model.cable_stiffness,
            "alpha_length": dt / (self.length_time + dt), "w0": w0,
            "alpha_speed": dt / (self.motor_speed_time + dt), "stretch": self.cable_stretch},
            owner="EstimatorSettings")

    def to_dict(self) -> dict[str, Any]:
        d = asdict(self)
        d["length_lag_s"] = self.length_time
        d["velocity_filter"] = ("third-order tracking differentiator, poles at "
                                f"−2π·{self.velocity_bandwidth:g} Hz (no steady lag for "
                                "constant acceleration)")
        return d


def estimate_series(model: ControllerModel, settings: EstimatorSettings, dt: float,
                    spring_deflection: np.ndarray, motor_angle: np.ndarray,
                    force: np.ndarray) -> dict[str, np.ndarray]:
    """The estimator run over recorded sensor series (same kernel as the controller):
    ``length`` [m] (with the stretch), ``velocity`` [m/s], ``acceleration`` [m/s²],
    ``motor_speed`` [rad/s], ``raw_length`` [m] (Eq. 18 without the stretch, unfiltered)
    per sample. ``force`` is the rendered force per sample; the
    estimator uses the previous sample's (as the controller does)."""
    d = np.ascontiguousarray(spring_deflection, dtype=float)
    th = np.ascontiguousarray(motor_angle, dtype=float)
    f = np.ascontiguousarray(force, dtype=float)
    if not (d.shape == th.shape == f.shape) or d.ndim != 1:
        raise ParameterError("spring_deflection/motor_angle/force", (d.shape, th.shape, f.shape),
                             "1-D arrays of equal length", owner="estimate_series")
    fp = np.concatenate([f[:1], f[:-1]])
    out = np.zeros((d.size, ESTIMATOR_OUTPUT.size))
    _series(settings.params(model, dt), d, th, fp, out)
    return {name: out[:, ESTIMATOR_OUTPUT.offset(name)]
            for name in ("length", "velocity", "acceleration", "motor_speed", "raw_length")}
