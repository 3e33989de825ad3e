"""Cascaded force control of the NSECA (paper §4.2, Fig. 7a–b) as a compiled controller.

Per control tick (sensor sample only — the tension sensor is never read):

1. **Tension estimate** from the displacement sensor: ξ = b − reading, spring-side
   tension F_c(ξ) (Eq. 9–12, not the misprinted Eq. 13; with the controller's own k, a,
   b, c) and the friction compensation of Eq. 21.
   * ``paper``: F_c1 = compensate(F_c) — the loading branch, as in the paper.
   * ``improved``: a stick-band observer with state (T̂, ξ̂). The identified loading
     (Eq. 21) and unloading branches bound the band T_unload(F_c(ξ)) ≤ T ≤ T_load(F_c(ξ)).
     Each tick the motor's motion (encoder; Δl_mt,ref for the end) predicts the cable
     stretch (Eq. 18 with an elastic cable, T = k_c·(Δl_mt − Δl(ξ) − r·θ_m/k_gear)):
     inside the band the pulley sticks (ξ̂ fixed, T̂ += k_c·(ΔΔl_mt − r·Δθ_m/k_gear));
     beyond it the pulley slides along the band edge E (solve T = E(F_c(ξ̂ + dξ)) =
     T_try + k_c·(cos α + cos β)·dξ, linearized). The displacement reading then corrects
     ξ̂ with a low-pass gain (time constant ``filter_time``), the cable stretch following.
     The noisy reading never drives T̂ directly, which keeps its noise from ratcheting the
     estimate along the band edges (a play operator rectifies noise), and the motion
     itself is tracked without the filter's lag. Optionally (``ForceGains.fusion_time``
     > 0, for a Δl_mt,ref that is an independent estimate of the end — the virtual
     muscle's current-based end observer — rather than a plan), the stuck estimate
     relaxes towards the absolute T = k_c·(Δl_mt,ref − r·θ_m/k_gear − Δl(ξ̂)). The
     sliding state (+1 loading, −1 unloading, 0 stuck) is kept in the state (``S_SLIDE``).
2. **Force loop**: a PID on F_ref − F̂ gives the passive displacement reference
   Δl_ref = Δl_ff + PID (Δl_ff = 0 in ``paper``; the inverse mechanism with the
   friction band in ``improved``, see :mod:`nseca.control.reference`).
3. **Eq. 18**: θ_ref = k_gear·(Δl_mt,ref − Δl_ref)/r, with Δl_mt,ref the total-displacement
   reference the Hill model provides (per tick, in the table).
4. **Inner loops** (Fig. 7b): the motor position PID over the driver's current loop
   (:func:`nseca.control.position.position_loop_step`), with a current feedforward
   (``improved``: holding current + inertia + nominal motor friction).
5. **Safety** (:mod:`nseca.control.safety`) before all of it: a fault latches the
   release or hold state.

Diagnostics (RunLog ``ctrl_*`` columns): ``force_est`` [N], ``force_ref`` [N],
``theta_ref`` [rad], ``dl_ref`` [m], ``fault`` (code, :data:`nseca.control.safety.FAULTS`).
Table columns per tick: F_ref [N], Δl_mt,ref [m], Δl_ff [m], i_ff [A].
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numba as nb
import numpy as np

from nseca.control.kernels import interp_uniform
from nseca.control.model import BRANCH_POINTS, ControllerModel
from nseca.control.pid import (
    MEAS_ANGLE,
    MEAS_CURRENT,
    MEAS_SPRING,
    PID_NPARAM,
    PID_NSTATE,
    CompiledController,
    pid_params,
    pid_reset,
    pid_set_gains,
    pid_update,
    table_row,
)
from nseca.control.position import position_loop_reset, position_loop_step
from nseca.control.safety import (
    SAFETY_NPARAM,
    SAFETY_NSTATE,
    SS_THHOLD,
    SafetyLimits,
    fault_info,
    is_release,
    safety_reset,
    supervise,
)
from nseca.errors import ParameterError
from nseca.mechanism import kernels as kn

_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}

# parameter layout ---------------------------------------------------------------------
C_DT, C_K, C_A, C_B, C_C, C_KC, C_N, C_RW = 0, 1, 2, 3, 4, 5, 6, 7
C_OBS, C_ALPHA, C_GMAX, C_GN, C_DLMIN, C_DLMAX, C_SLIDE, C_FUSE = 8, 9, 10, 11, 12, 13, 14, 15
C_NHEAD = 16
C_FPID = C_NHEAD
C_PPID = C_FPID + PID_NPARAM
C_SAFE = C_PPID + PID_NPARAM
C_GRID = C_SAFE + SAFETY_NPARAM
# state layout
S_FPID = 0
S_PPID = S_FPID + PID_NSTATE
S_TEST = S_PPID + PID_NSTATE
S_DEFL, S_THPREV, S_DLPREV, S_XPREV, S_ICMD = S_TEST + 1, S_TEST + 2, S_TEST + 3, S_TEST + 4, \
    S_TEST + 5
S_SLIDE = S_TEST + 6   # the observer's last sliding state: +1 loading, −1 unloading, 0 stuck
S_SAFE = S_TEST + 7
NSTATE = S_SAFE + SAFETY_NSTATE

#: Observer correction of ξ̂ per tick [m] above which the spring is taken to be sliding
#: (≈ 10× the correction noise of the KSF50 at the default 20 ms correction time).
SLIDE_DETECT = 2.0e-6

OUTPUT_NAMES = ("force_est", "force_ref", "theta_ref", "dl_ref", "fault")
TABLE_COLUMNS = ("force_ref", "dl_mt_ref", "dl_ff", "i_ff")


@nb.njit(**_JIT)
def _band(params, xi):
    """(F_c(ξ), T_unload, T_load) [N] at spring state ξ (the model's stick band)."""
    fc = kn.mech_tension(xi, params[C_K], params[C_A], params[C_B], params[C_C])
    n = int(params[C_GN])
    lo = interp_uniform(params, C_GRID + n, n, params[C_GMAX], fc)
    hi = interp_uniform(params, C_GRID, n, params[C_GMAX], fc)
    return fc, lo, hi


@nb.njit(**_JIT)
def _estimate(state, params, defl, theta, x_ref, init):
    """Tension estimate [N] (module docstring, step 1); updates the observer state."""
    b = params[C_B]
    xi_m = kn.xi_from_reading(defl, b)
    if params[C_OBS] < 0.5:  # paper: Eq. 21 on the measured ξ
        fc = kn.mech_tension(xi_m, params[C_K], params[C_A], b, params[C_C])
        est = interp_uniform(params, C_GRID, int(params[C_GN]), params[C_GMAX], fc)
        state[S_TEST] = est
        return est
    kc = params[C_KC]
    if init == 1:
        state[S_DEFL] = xi_m
        fc, lo, hi = _band(params, xi_m)
        state[S_TEST] = fc
        state[S_THPREV] = theta
        state[S_XPREV] = x_ref
        return fc
    xi = state[S_DEFL]
    # 1. predict with the motor motion: stick (ξ fixed, T moves with the cable stretch) ...
    t_try = state[S_TEST] + kc * ((x_ref - state[S_XPREV])
                                  - params[C_RW] * (theta - state[S_THPREV]) / params[C_N])
    state[S_THPREV] = theta
    state[S_XPREV] = x_ref
    fc, lo, hi = _band(params, xi)
    sliding = 0
    if t_try > hi or t_try < lo:
        # ... or slide along the band edge: T = E(F_c(ξ)) and T = t_try + k_c·S·dξ
        sliding = 1 if t_try > hi else -1
        edge = hi if sliding > 0 else lo
        h = 1e-6 if xi > 1e-6 else -1e-6
        _fc2, lo2, hi2 = _band(params, xi - h)
        edge2 = hi2 if sliding > 0 else lo2
        de = (edge2 - edge) / (-h)
        cs = kn.mech_cos_sum(xi, params[C_A], params[C_C])
        den = de - kc * cs
        dxi = (t_try - edge) / den if den < 0.0 else 0.0
        xi = kn.clip_xi(xi + dxi, b)
    # 2. correct ξ towards the reading (low-pass, gain α): while sliding T stays on the
    #    edge; while stuck the cable stretch follows the corrected ξ
    cs = kn.mech_cos_sum(xi, params[C_A], params[C_C])
    alpha = params[C_ALPHA] if params[C_ALPHA] > 0.0 else 1.0
    dxc = alpha * (xi_m - xi)
    xi = kn.clip_xi(xi + dxc, b)
    fc, lo, hi = _band(params, xi)
    # 3. a spring that visibly moves is sliding whatever the prediction said (an end
    #    pulled or released by the load): compressing → loading edge, extending → unloading
    if sliding == 0 and params[C_SLIDE] > 0.0:
        if dxc < -params[C_SLIDE]:
            sliding = 1
        elif dxc > params[C_SLIDE]:
            sliding = -1
    if sliding > 0:
        est = hi
    elif sliding < 0:
        est = lo
    else:
        est = t_try + kc * cs * dxc
        if params[C_FUSE] > 0.0:
            # 4. (optional) pull the stuck estimate towards the absolute tension that
            #    Δl_mt,ref implies, T = k_c·(Δl_mt,ref − r·θ_m/k_gear − Δl(ξ̂)), when
            #    Δl_mt,ref is an independent estimate of the end (ForceGains.fusion_time)
            t_abs = kc * (x_ref - params[C_RW] * theta / params[C_N]
                          - kn.mech_extension(xi, params[C_A], b, params[C_C]))
            est += params[C_FUSE] * (t_abs - est)
    if est < lo:
        est = lo
    if est > hi:
        est = hi
    if est < 0.0:
        est = 0.0
    state[S_DEFL] = xi
    state[S_TEST] = est
    state[S_SLIDE] = sliding
    return est


@nb.njit(**_JIT)
def force_kernel(t, k, meas, state, params, table, out):
    """One tick of the cascaded force controller (module docstring)."""
    row = table_row(table, k)
    f_ref = table[row, 0]
    x_ref = table[row, 1]
    dl_ff = table[row, 2]
    i_ff = table[row, 3]
    defl = meas[MEAS_SPRING]
    theta = meas[MEAS_ANGLE]
    cur = meas[MEAS_CURRENT]
    est = state[S_TEST]
    upper = est
    reading = est
    valid = defl == defl and theta == theta
    if valid:
        est = _estimate(state, params, defl, theta, x_ref, 0)
        # the safety check uses the largest tension consistent with the reading (the
        # loading edge of the band), whatever the observer believes
        fc = kn.mech_tension(kn.xi_from_reading(defl, params[C_B]), params[C_K],
                            params[C_A], params[C_B], params[C_C])
        reading = interp_uniform(params, C_GRID, int(params[C_GN]), params[C_GMAX], fc)
        upper = max(est, reading)
    code = supervise(state, S_SAFE, params, C_SAFE, t, defl, theta, cur, upper, reading,
                     f_ref, state[S_ICMD])
    out[2] = est
    out[3] = f_ref
    out[6] = code
    if code != 0:
        out[4] = state[S_SAFE + SS_THHOLD]
        out[5] = math.nan
        if is_release(code):
            out[0] = 0.0
            out[1] = 0.0
        else:
            out[0] = position_loop_step(state, S_PPID, params, C_PPID,
                                        state[S_SAFE + SS_THHOLD], theta, 0.0)
            out[1] = 1.0
        state[S_ICMD] = out[0]
        return
    dl_ref = pid_update(state, S_FPID, params, C_FPID, f_ref, est, dl_ff)
    theta_ref = params[C_N] * (x_ref - dl_ref) / params[C_RW]
    i = position_loop_step(state, S_PPID, params, C_PPID, theta_ref, theta, i_ff)
    out[0] = i
    out[1] = 1.0
    out[4] = theta_ref
    out[5] = dl_ref
    state[S_ICMD] = i


@nb.njit(**_JIT)
def force_reset(t, k, meas, state, params, table):
    """Bumpless start: the force PID outputs the current Δl_ref = Δl_mt,ref − r·θ_m/k_gear
    and the position loop starts from the measured current."""
    row = table_row(table, k)
    f_ref = table[row, 0]
    x_ref = table[row, 1]
    dl_ff = table[row, 2]
    defl = meas[MEAS_SPRING]
    theta = meas[MEAS_ANGLE]
    cur = meas[MEAS_CURRENT]
    safety_reset(state, S_SAFE, defl, theta)
    if not (defl == defl and theta == theta):
        state[S_TEST] = 0.0
        return
    est = _estimate(state, params, defl, theta, x_ref, 1)
    dl0 = x_ref - params[C_RW] * theta / params[C_N]
    pid_reset(state, S_FPID, params, C_FPID, f_ref, est, dl0 - dl_ff)
    i0 = cur if cur == cur else 0.0
    position_loop_reset(state, S_PPID, params, C_PPID,
                        params[C_N] * (x_ref - dl0) / params[C_RW], theta, i0)
    state[S_ICMD] = i0


@dataclass(frozen=True)
class ForceGains:
    """Gains of the cascade.

    ``kp`` [m/N], ``ki`` [m/(N·s)], ``kd`` [m·s/N]: force PID (force error → passive
    displacement); ``pos_kp`` [A/rad], ``pos_ki`` [A/(rad·s)], ``pos_kd`` [A·s/rad]:
    motor position PID; ``filter_time`` [s]: observer correction time constant (0: none);
    ``pos_derivative_on_error``: the position PID's D acts on the error (tracks a moving
    reference without the D term fighting the reference speed) instead of the measurement;
    ``fusion_time`` [s]: while the pulley sticks, the observer's estimate relaxes with
    this time constant towards the tension Δl_mt,ref implies (step 4 of the observer;
    0: off — for a Δl_mt,ref that is an independent end estimate, not a plan).
    """

    kp: float = 2.0e-4
    ki: float = 6.0e-3
    kd: float = 0.0
    pos_kp: float = 0.6
    pos_ki: float = 10.0
    pos_kd: float = 3.0e-3
    filter_time: float = 0.0
    pos_derivative_on_error: bool = False
    fusion_time: float = 0.0

    def __post_init__(self) -> None:
        if not isinstance(self.pos_derivative_on_error, bool):
            raise ParameterError("pos_derivative_on_error", self.pos_derivative_on_error,
                                 "True or False", owner="ForceGains")
        for name, v in asdict(self).items():
            if name == "pos_derivative_on_error":
                continue
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (
                    math.isfinite(v) and v >= 0):
                raise ParameterError(name, v, "finite and ≥ 0", owner="ForceGains")

    def replace(self, **changes: Any) -> ForceGains:
        d = asdict(self)
        d.update(changes)
        return ForceGains(**d)

    def to_dict(self) -> dict[str, float]:
        return asdict(self)


class ForceController(CompiledController):
    """The cascaded force controller (module docstring) as a compiled
    :class:`~nseca.interface.Controller`.

    Parameters
    ----------
    model:
        the controller's :class:`ControllerModel` (never the plant's values).
    table:
        per-tick (F_ref [N], Δl_mt,ref [m], Δl_ff [m], i_ff [A]) — see
        :func:`nseca.control.reference.build_table`.
    gains:
        :class:`ForceGains`.
    dt:
        control period [s].
    observer:
        False: the paper's Eq. 21 estimate; True: the stick-band observer.
    safety:
        :class:`~nseca.control.safety.SafetyLimits` (default: generous limits).
    """

    def __init__(self, model: ControllerModel, table: np.ndarray, gains: ForceGains, *,
                 dt: float, observer: bool = False, safety: SafetyLimits | None = None,
                 name: str = "force") -> None:
        if not isinstance(model, ControllerModel):
            raise ParameterError("model", model, "a ControllerModel", owner="ForceController")
        table = np.ascontiguousarray(table, dtype=float)
        if table.ndim != 2 or table.shape[1] != len(TABLE_COLUMNS) or table.shape[0] < 1:
            raise ParameterError("table", table.shape,
                                 f"(ticks, {len(TABLE_COLUMNS)}) columns {TABLE_COLUMNS}",
                                 owner="ForceController")
        if not np.all(np.isfinite(table)):
            raise ParameterError("table", "non-finite values", "finite references",
                                 owner="ForceController")
        self.model = model
        self.gains = gains
        self.observer = bool(observer)
        self.safety = SafetyLimits() if safety is None else safety
        self.name = name
        mech = model.mechanism
        head = np.zeros(C_NHEAD)
        head[C_DT] = dt
        head[C_K], head[C_A], head[C_B], head[C_C] = mech.k, mech.a, mech.b, mech.c
        head[C_KC] = model.cable_stiffness
        head[C_N] = model.gear_ratio
        head[C_RW] = model.wheel_radius
        head[C_OBS] = 1.0 if observer else 0.0
        head[C_ALPHA] = dt / (gains.filter_time + dt) if gains.filter_time > 0 else 0.0
        fmax, t_load, t_unload = model.branch_table(BRANCH_POINTS)
        head[C_GMAX] = fmax
        head[C_GN] = BRANCH_POINTS
        dl_max = mech.stroke + mech.peak_tension / model.cable_stiffness
        head[C_DLMIN], head[C_DLMAX] = -0.005, dl_max
        head[C_SLIDE] = SLIDE_DETECT
        head[C_FUSE] = dt / (gains.fusion_time + dt) if gains.fusion_time > 0 else 0.0
        fpid = pid_params(gains.kp, gains.ki, gains.kd, dt=dt, output_limits=(-0.005, dl_max),
                          owner="ForceController")
        ppid = pid_params(gains.pos_kp, gains.pos_ki, gains.pos_kd, dt=dt,
                          output_limits=(-model.current_limit, model.current_limit),
                          derivative_on="error" if gains.pos_derivative_on_error
                          else "measurement", owner="ForceController.position")
        sp = self.safety.params(dt, model.gear_ratio, model.wheel_radius, model.current_limit)
        params = np.concatenate([head, fpid, ppid, sp, t_load, t_unload])
        super().__init__(force_kernel, force_reset, params, NSTATE, dt, table,
                         output_names=OUTPUT_NAMES)

    def set_force_gains(self, kp: float, ki: float, kd: float = 0.0) -> None:
        """Change the force PID's gains between ticks without a jump of its output
        (bumpless: the integral absorbs the change, :func:`nseca.control.pid.pid_set_gains`)."""
        g = self.gains.replace(kp=kp, ki=ki, kd=kd)  # validates
        pid_set_gains(self.state, S_FPID, self.params, C_FPID, g.kp, g.ki, g.kd)
        self.gains = g

    def describe(self) -> dict[str, Any]:
        return {"name": self.name, "observer": self.observer, "gains": self.gains.to_dict(),
                "safety": self.safety.to_dict(), "model": self.model.to_dict()}


def fault_summary(log: Any) -> dict[str, Any]:
    """First fault in a RunLog of a :class:`ForceController`: code, name, safe state,
    reason and time (``fault = "ok"`` if none)."""
    codes = np.asarray(log["ctrl_fault"])
    hit = np.flatnonzero(codes > 0.5)
    if hit.size == 0:
        return {"code": 0, **fault_info(0), "time": None}
    k = int(hit[0])
    return {"code": round(codes[k]), **fault_info(codes[k]), "time": float(log.t[k])}
