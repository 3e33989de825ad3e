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
from nseca.mechanism import kernels as kn

_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}

# parameter layout
E_DT, E_RN, E_A, E_B, E_C, E_KC, E_ALPHA_X, E_W0, E_ALPHA_W, E_STRETCH = range(10)
E_NPARAM = 10
# state layout
S_X, S_XH, S_VH, S_AH, S_THPREV, S_W = range(6)
E_NSTATE = 6
#: Outputs of :func:`estimator_update` (see there).
E_NOUT = 6


@nb.njit(**_JIT)
def raw_length(p, defl, theta, force):
    """Eq. 18 solved for Δl_mt [m] from the KSF50 reading ``defl`` [m], the encoder angle
    ``theta`` [rad] and the rendered force [N] (cable stretch F/k_c if enabled)."""
    x = kn.sensed_mt_length(defl, theta, p[E_RN], p[E_A], p[E_B], p[E_C])
    if force > 0.0:
        x += force / p[E_KC]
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
        s[S_X] = x0
        s[S_XH] = x0
        s[S_VH] = 0.0
        s[S_AH] = 0.0
        s[S_THPREV] = theta
        s[S_W] = 0.0
    else:
        dt = p[E_DT]
        if known:
            s[S_X] = x0
        else:
            s[S_X] += p[E_ALPHA_X] * (x0 - s[S_X])
        w0 = p[E_W0]
        e = x0 - s[S_XH]
        xh = s[S_XH] + dt * (s[S_VH] + 3.0 * w0 * e)
        vh = s[S_VH] + dt * (s[S_AH] + 3.0 * w0 * w0 * e)
        ah = s[S_AH] + dt * (w0 * w0 * w0 * e)
        s[S_XH], s[S_VH], s[S_AH] = xh, vh, ah
        w = (theta - s[S_THPREV]) / dt
        s[S_W] += p[E_ALPHA_W] * (w - s[S_W])
        s[S_THPREV] = theta
    stretch = 0.0
    if (not known) and p[E_STRETCH] > 0.5 and force > 0.0:
        stretch = force / p[E_KC]
    out[0] = s[S_X] + stretch
    out[1] = s[S_VH]
    out[2] = s[S_AH]
    out[3] = s[S_W]
    out[4] = x0
    out[5] = s[S_X]


@nb.njit(**_JIT)
def _series(p, defl, theta, force, out):
    s = np.zeros(E_NSTATE)
    o = np.zeros(E_NOUT)
    for k in range(defl.shape[0]):
        estimator_update(s, p, defl[k], theta[k], force[k], math.nan, 1 if k == 0 else 0, o)
        for q in range(E_NOUT):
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
        p = np.zeros(E_NPARAM)
        p[E_DT] = dt
        p[E_RN] = model.wheel_radius / model.gear_ratio
        p[E_A], p[E_B], p[E_C] = m.a, m.b, m.c
        p[E_KC] = model.cable_stiffness
        p[E_ALPHA_X] = dt / (self.length_time + dt)
        p[E_W0] = w0
        p[E_ALPHA_W] = dt / (self.motor_speed_time + dt)
        p[E_STRETCH] = 1.0 if self.cable_stretch else 0.0
        return p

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
    out = np.zeros((d.size, E_NOUT))
    _series(settings.params(model, dt), d, th, fp, out)
    return {"length": out[:, 0], "velocity": out[:, 1], "acceleration": out[:, 2],
            "motor_speed": out[:, 3], "raw_length": out[:, 4]}
