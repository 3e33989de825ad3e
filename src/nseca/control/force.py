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
     ξ̂ with a low-pass gain (time constant ``filter_time``), the cable stretch following
     with the weight ``stuck_coupling`` (1: as before; 0: a stuck estimate moves with the
     motor alone, ξ̂'s noise kept out of it). With an identified pulley damping c_p
     (:attr:`ControllerModel.pulley_damping
     <nseca.control.model.ControllerModel.pulley_damping>`) the sliding edge is the static
     branch plus c_p·|ξ̇|/(cos α + cos β) (the damping's share at the predicted slide
     speed; the pulley loses it when it stops). A slide too slow for the per-tick test
     (below) is caught when ξ̂ leaves the point where the pulley stuck by more than
     ``slide_drift``.
     The noisy reading never drives T̂ directly, which keeps its noise from ratcheting the
     estimate along the band edges (a play operator rectifies noise), and the motion
     itself is tracked without the filter's lag. Optionally (``ForceGains.fusion_time``
     > 0, for a Δl_mt,ref that is an independent estimate of the end — the virtual
     muscle's current-based end observer — rather than a plan), the stuck estimate
     relaxes towards the absolute T = k_c·(Δl_mt,ref − r·θ_m/k_gear − Δl(ξ̂)). The
     sliding state (+1 loading, −1 unloading, 0 stuck) is kept in the state (``sliding``).
2. **Force loop**: a PID on F_ref − F̂ gives the passive displacement reference
   Δl_ref = Δl_ff + PID (Δl_ff = 0 in ``paper``; the inverse mechanism with the
   friction band in ``improved``, see :mod:`nseca.control.reference`). Its integrator
   back-calculates at the fixed output limits and, with ``ForceGains.tracking_margin``
   m > 0, also tracks what the inner loop realizes (*tracking anti-windup*): with the
   realized passive displacement Δl_real = Δl_mt,ref − r·θ_m/k_gear (Eq. 18 on the
   encoder, the controller's nominal r and k_gear), a Δl_ref outside
   [Δl_real − m, Δl_real + m] back-calculates the integral by
   (T_s/T_t)·(clip(Δl_ref) − Δl_ref) (:func:`nseca.control.pid.pid_track`). The window,
   not Δl_real itself: a moving reference always leads the position loop a little (its
   normal tracking lag, the encoder's quantization), and tracking that lag would change
   the unsaturated loop; with m above it the loop is untouched until the motor falls
   behind — at its current, voltage/speed limit, or blocked. The encoder, not a model of
   the inner loop, so that every one of those limits is seen. With T_t = T_i (the
   default for a PI) the integral of a saturated rising step settles near
   Δl_real + m − T_t·(dΔl_real/dt): the P term still drives the motor at its limit, the
   integral holds no more than m of excess to unwind. m = 0: off (the loop of before,
   bit for bit); no integral (k_i = 0): off.
3. **Eq. 18**: θ_ref = k_gear·(Δl_mt,ref − Δl_ref)/r, with Δl_mt,ref the total-displacement
   reference the Hill model provides (per tick, in the table).
4. **Inner loops** (Fig. 7b): the motor position PID over the driver's current loop
   (:func:`nseca.control.position.position_loop_step`), with a current feedforward
   (``improved``: holding current + inertia + nominal motor friction).
5. **Plan clock** (``ForceGains.plan_hold``, optional): the table's force, feedforward and
   current rows are read at a fractional tick of their own that slows while the motor
   lags its reference (a plan shaped faster than the motor is then followed at the
   supply's limit, its braking intact), with the position PI's integral tracking the
   measured current (``ForceGains.current_track``) so the saturated run winds nothing up.
   Δl_mt,ref stays on the control tick.
6. **Safety** (:mod:`nseca.control.safety`) before all of it: a fault latches the
   release or hold state.

Diagnostics (RunLog ``ctrl_*`` columns): ``force_est`` [N], ``force_ref`` [N],
``theta_ref`` [rad], ``dl_ref`` [m], ``fault`` (code, :data:`nseca.control.safety.FAULTS`).
Table columns per tick: F_ref [N], Δl_mt,ref [m], Δl_ff [m], i_ff [A].
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

import numba as nb
import numpy as np

from nseca.control.kernels import interp_uniform
from nseca.control.model import BRANCH_POINTS, ControllerModel
from nseca.control.pid import (
    CMD,
    PID_PARAMS,
    PID_STATE,
    PP,
    CompiledController,
    M,
    output_layout,
    pid_params,
    pid_reset,
    pid_set_gains,
    pid_track,
    pid_update,
    table_row,
)
from nseca.control.position import position_loop_reset, position_loop_step
from nseca.control.safety import (
    SAFETY_PARAMS,
    SAFETY_STATE,
    SS,
    SafetyLimits,
    fault_info,
    is_release,
    safety_reset,
    supervise,
)
from nseca.errors import ParameterError
from nseca.interface import COMMAND
from nseca.layout import Layout
from nseca.mechanism import kernels as kn

_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}

#: The force controller's parameters: the controller's mechanism k [N/m], a, b, c [m],
#: cable stiffness k_c [N/m], gear ratio, wheel radius r [m]; the observer on (1/0), its
#: correction gain α, the pulley damping per control period c_p/T_s [N/m], the stuck
#: estimate's coupling to the ξ̂ correction, the slow-slide drift [m], the friction
#: tables' largest spring-side tension [N], the sliding detection threshold [m], the
#: fusion gain, the force PID's tracking margin m [m] (0: no tracking anti-windup), the
#: plan clock's hold [rad] and the position PI's current-tracking window [A] (0: off);
#: then its blocks: the force PID, the
#: position PID, the safety supervisor, and the end tension on the loading and the
#: unloading branch at BRANCH_POINTS spring-side tensions
#: (:meth:`~nseca.control.model.ControllerModel.branch_table`).
FORCE_PARAMS = Layout("ForceParams", [
    "k", "a", "b", "c", "cable_stiffness", "gear_ratio", "wheel_radius",
    "observer", "alpha", "damping_rate", "coupling", "slide_drift", "grid_max",
    "slide_detect", "fusion", "tracking_margin", "plan_hold", "current_track",
    ("force_pid", PID_PARAMS), ("position_pid", PID_PARAMS), ("safety", SAFETY_PARAMS),
    ("t_load", BRANCH_POINTS), ("t_unload", BRANCH_POINTS)])
#: Its state: the two PIDs, the tension estimate T̂ [N] and the observer's spring state ξ̂
#: [m], the motor angle [rad] and Δl_mt,ref [m] of the previous tick, the current
#: commanded in the previous tick [A], the observer's sliding state (+1 loading, −1
#: unloading, 0 stuck), ξ̂ where the pulley stuck [m] (NaN while sliding), the plan
#: clock's fractional tick, the supervisor.
FORCE_STATE = Layout("ForceState", [
    ("force_pid", PID_STATE), ("position_pid", PID_STATE), "tension_est", "xi_est",
    "theta_prev", "x_prev", "i_cmd", "sliding", "xi_anchor", "plan_k",
    ("safety", SAFETY_STATE)])
#: Its per-tick table (:func:`nseca.control.reference.build_table`).
FORCE_TABLE = Layout("ForceTable", ["force_ref", "dl_mt_ref", "dl_ff", "i_ff"])
#: Its outputs: the command, then the diagnostics (module docstring).
FORCE_OUTPUT = output_layout("ForceOutput", ["force_est", "force_ref", "theta_ref", "dl_ref",
                                             "fault"])
C = FORCE_PARAMS.index
S = FORCE_STATE.index
T = FORCE_TABLE.index
O = FORCE_OUTPUT.index
_NGRID = BRANCH_POINTS

#: Observer correction of ξ̂ per tick [m] above which the spring is taken to be sliding
#: (≈ 10× the correction noise of the KSF50 at the default 20 ms correction time).
SLIDE_DETECT = 2.0e-6

OUTPUT_NAMES = FORCE_OUTPUT.fields[COMMAND.size:]
TABLE_COLUMNS = FORCE_TABLE.fields


@nb.njit(**_JIT)
def _band(params, xi):
    """(F_c(ξ), T_unload, T_load) [N] at spring state ξ (the model's stick band)."""
    fc = kn.mech_tension(xi, params[C.k], params[C.a], params[C.b], params[C.c])
    lo = interp_uniform(params, C.t_unload, _NGRID, params[C.grid_max], fc)
    hi = interp_uniform(params, C.t_load, _NGRID, params[C.grid_max], fc)
    return fc, lo, hi


@nb.njit(**_JIT)
def _estimate(state, params, defl, theta, x_ref, init):
    """Tension estimate [N] (module docstring, step 1); updates the observer state."""
    b = params[C.b]
    xi_m = kn.xi_from_reading(defl, b)
    if params[C.observer] < 0.5:  # paper: Eq. 21 on the measured ξ
        fc = kn.mech_tension(xi_m, params[C.k], params[C.a], b, params[C.c])
        est = interp_uniform(params, C.t_load, _NGRID, params[C.grid_max], fc)
        state[S.tension_est] = est
        return est
    kc = params[C.cable_stiffness]
    if init == 1:
        state[S.xi_est] = xi_m
        state[S.xi_anchor] = math.nan
        fc, lo, hi = _band(params, xi_m)
        state[S.tension_est] = fc
        state[S.theta_prev] = theta
        state[S.x_prev] = x_ref
        return fc
    xi = state[S.xi_est]
    # 1. predict with the motor motion: stick (ξ fixed, T moves with the cable stretch) ...
    t_try = state[S.tension_est] + kc * (
        (x_ref - state[S.x_prev])
        - params[C.wheel_radius] * (theta - state[S.theta_prev]) / params[C.gear_ratio])
    state[S.theta_prev] = theta
    state[S.x_prev] = x_ref
    fc, lo, hi = _band(params, xi)
    sliding = 0
    damp = 0.0
    if t_try > hi or t_try < lo:
        # ... or slide along the band edge: T = E(F_c(ξ)) + D and T = t_try + k_c·S·dξ,
        # D = −c_p·dξ/(S·T_s) the pulley damping's share at the slide's speed (S = cos α
        # + cos β; D > 0 loading, dξ < 0; D < 0 unloading), linearized in dξ
        sliding = 1 if t_try > hi else -1
        edge = hi if sliding > 0 else lo
        h = 1e-6 if xi > 1e-6 else -1e-6
        _fc2, lo2, hi2 = _band(params, xi - h)
        edge2 = hi2 if sliding > 0 else lo2
        de = (edge2 - edge) / (-h)
        cs = kn.mech_cos_sum(xi, params[C.a], params[C.c])
        cd = params[C.damping_rate] / cs
        den = de - kc * cs - cd
        dxi = (t_try - edge) / den if den < 0.0 else 0.0
        damp = -cd * dxi
        xi = kn.clip_xi(xi + dxi, b)
    # 2. correct ξ towards the reading (low-pass, gain α): while sliding T stays on the
    #    edge; while stuck the cable stretch follows the corrected ξ
    alpha = params[C.alpha] if params[C.alpha] > 0.0 else 1.0
    dxc = alpha * (xi_m - xi)
    # 3. a spring that visibly moves is sliding whatever the prediction said (an end
    #    pulled or released by the load): compressing → loading edge, extending → unloading
    if sliding == 0 and params[C.slide_detect] > 0.0:
        if dxc < -params[C.slide_detect]:
            sliding = 1
        elif dxc > params[C.slide_detect]:
            sliding = -1
    if sliding == 0 and params[C.slide_drift] > 0.0:
        # ... or a slow slide: ξ̂ has left the point where the pulley stuck by more than
        # its noise (a slide too slow for the per-tick test, e.g. on a band edge the
        # model puts a little off the true one)
        anchor = state[S.xi_anchor]
        if anchor != anchor:
            anchor = xi
            state[S.xi_anchor] = xi
        drift = xi + dxc - anchor
        if drift < -params[C.slide_drift]:
            sliding = 1
        elif drift > params[C.slide_drift]:
            sliding = -1
    if sliding != 0:
        state[S.xi_anchor] = math.nan
    cs = kn.mech_cos_sum(xi, params[C.a], params[C.c])
    xi = kn.clip_xi(xi + dxc, b)
    fc, lo, hi = _band(params, xi)
    if sliding > 0:
        est = hi + damp
    elif sliding < 0:
        est = lo + damp
    else:
        est = t_try + params[C.coupling] * kc * cs * dxc
        if params[C.fusion] > 0.0:
            # 4. (optional) pull the stuck estimate towards the absolute tension that
            #    Δl_mt,ref implies, T = k_c·(Δl_mt,ref − r·θ_m/k_gear − Δl(ξ̂)), when
            #    Δl_mt,ref is an independent estimate of the end (ForceGains.fusion_time)
            t_abs = kc * (x_ref - params[C.wheel_radius] * theta / params[C.gear_ratio]
                          - kn.mech_extension(xi, params[C.a], b, params[C.c]))
            est += params[C.fusion] * (t_abs - est)
    if est < lo + min(damp, 0.0):
        est = lo + min(damp, 0.0)
    if est > hi + max(damp, 0.0):
        est = hi + max(damp, 0.0)
    if est < 0.0:
        est = 0.0
    state[S.xi_est] = xi
    state[S.tension_est] = est
    state[S.sliding] = sliding
    return est


@nb.njit(**_JIT)
def force_kernel(t, k, meas, state, params, table, out):
    """One tick of the cascaded force controller (module docstring)."""
    hold = params[C.plan_hold]
    row = table_row(table, k)
    x_ref = table[row, T.dl_mt_ref]
    if hold > 0.0:
        # the plan's own clock (it waits for a motor at its limit, below): the rows
        # interpolated at its fractional tick
        pk = state[S.plan_k]
        kp_ = int(pk)
        frac = pk - kp_
        r0 = table_row(table, kp_)
        r1 = table_row(table, kp_ + 1)
        f_ref = table[r0, T.force_ref] + frac * (table[r1, T.force_ref] - table[r0, T.force_ref])
        dl_ff = table[r0, T.dl_ff] + frac * (table[r1, T.dl_ff] - table[r0, T.dl_ff])
        i_ff = table[r0, T.i_ff] + frac * (table[r1, T.i_ff] - table[r0, T.i_ff])
    else:
        r0 = r1 = row
        f_ref = table[row, T.force_ref]
        dl_ff = table[row, T.dl_ff]
        i_ff = table[row, T.i_ff]
    defl = meas[M.spring_deflection]
    theta = meas[M.motor_angle]
    cur = meas[M.motor_current]
    est = state[S.tension_est]
    upper = est
    reading = est
    valid = defl == defl and theta == theta
    if valid:
        est = _estimate(state, params, defl, theta, x_ref, 0)
        # the over-tension check uses the largest tension consistent with the reading
        # (the loading edge of the band), the slack check the smallest (the unloading
        # edge), whatever the observer believes
        fc = kn.mech_tension(kn.xi_from_reading(defl, params[C.b]), params[C.k],
                            params[C.a], params[C.b], params[C.c])
        upper = max(est, interp_uniform(params, C.t_load, _NGRID, params[C.grid_max], fc))
        reading = interp_uniform(params, C.t_unload, _NGRID, params[C.grid_max], fc)
    code = supervise(state, S.safety, params, C.safety, t, defl, theta, cur, upper, reading,
                     f_ref, state[S.i_cmd])
    out[O.force_est] = est
    out[O.force_ref] = f_ref
    out[O.fault] = code
    if code != 0:
        out[O.theta_ref] = state[S.safety + SS.theta_hold]
        out[O.dl_ref] = math.nan
        if is_release(code):
            out[CMD.current] = 0.0
            out[CMD.enabled] = 0.0
        else:
            out[CMD.current] = position_loop_step(state, S.position_pid, params,
                                                  C.position_pid,
                                                  state[S.safety + SS.theta_hold], theta, 0.0)
            out[CMD.enabled] = 1.0
        state[S.i_cmd] = out[CMD.current]
        return
    dl_ref = pid_update(state, S.force_pid, params, C.force_pid, f_ref, est, dl_ff)
    margin = params[C.tracking_margin]
    if margin > 0.0 and theta == theta and params[C.force_pid + PP.ki] > 0.0:
        # tracking anti-windup (module docstring, step 2): Δl_real from the encoder
        dl_real = x_ref - params[C.wheel_radius] * theta / params[C.gear_ratio]
        pid_track(state, S.force_pid, params, C.force_pid, dl_real - margin,
                  dl_real + margin)
    theta_ref = params[C.gear_ratio] * (x_ref - dl_ref) / params[C.wheel_radius]
    i = position_loop_step(state, S.position_pid, params, C.position_pid, theta_ref, theta, i_ff)
    track = params[C.current_track]
    if track > 0.0 and cur == cur:
        # the driver realizes only the current its supply allows: the position PI's
        # integral tracks a window around the measured current (u = −i)
        pid_track(state, S.position_pid, params, C.position_pid, -cur - track, -cur + track)
    if hold > 0.0:
        # the plan waits while the motor lags its reference by more than the hold in
        # the plan's direction of motion (it runs at the voltage limit)
        d = table[r1, T.dl_ff] - table[r0, T.dl_ff]
        lag = (theta - theta_ref) if d > 0.0 else (theta_ref - theta) if d < 0.0 else 0.0
        rate = 1.0 if lag <= hold else max(0.0, 2.0 - lag / hold)
        state[S.plan_k] += rate
    out[CMD.current] = i
    out[CMD.enabled] = 1.0
    out[O.theta_ref] = theta_ref
    out[O.dl_ref] = dl_ref
    state[S.i_cmd] = i


@nb.njit(**_JIT)
def force_reset(t, k, meas, state, params, table):
    """Bumpless start: the force PID outputs the current Δl_ref = Δl_mt,ref − r·θ_m/k_gear
    and the position loop starts from the measured current."""
    row = table_row(table, k)
    f_ref = table[row, T.force_ref]
    x_ref = table[row, T.dl_mt_ref]
    dl_ff = table[row, T.dl_ff]
    defl = meas[M.spring_deflection]
    theta = meas[M.motor_angle]
    cur = meas[M.motor_current]
    safety_reset(state, S.safety, defl, theta)
    state[S.plan_k] = k
    state[S.xi_anchor] = math.nan
    if not (defl == defl and theta == theta):
        state[S.tension_est] = 0.0
        return
    est = _estimate(state, params, defl, theta, x_ref, 1)
    state[S.plan_k] = k
    dl0 = x_ref - params[C.wheel_radius] * theta / params[C.gear_ratio]
    pid_reset(state, S.force_pid, params, C.force_pid, f_ref, est, dl0 - dl_ff)
    i0 = cur if cur == cur else 0.0
    position_loop_reset(state, S.position_pid, params, C.position_pid,
                        params[C.gear_ratio] * (x_ref - dl0) / params[C.wheel_radius], theta, i0)
    state[S.i_cmd] = i0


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
    0: off — for a Δl_mt,ref that is an independent end estimate, not a plan);
    ``tracking_margin`` [m]: the force PID's tracking anti-windup window m around the
    realized passive displacement (module docstring, step 2; 0: off; it should exceed
    the position loop's normal lag, e.g. 1e-3 m); ``tracking_time`` [s]: the force PID's
    back-calculation time T_t, at its fixed output limits and in that window (0: the
    default of :func:`nseca.control.pid.pid_params`, √(T_i·T_d), or T_i for a PI; else
    ≥ the control period); ``stuck_coupling`` (0–1): how much of the ξ̂ correction moves
    a stuck estimate, through the cable stretch k_c·(cos α + cos β)·Δξ̂ (module
    docstring); ``slide_drift`` [m]: ξ̂ farther than this from where the pulley stuck
    means a slow slide (0: no such test; it must exceed ξ̂'s noise, ≈ 1 µm with the
    KSF50 and a 20 ms correction); ``plan_hold`` [rad]: the table runs on a plan clock
    of its own (rows interpolated at a fractional tick) that slows down — to a stop at
    twice this lag — while the motor lags θ_ref by more than this in the plan's
    direction, so a plan faster than the motor is followed at the motor's limit and its
    braking curve kept (0: the table at the control tick; a table written online, as
    the virtual muscle's, needs 0); ``current_track`` [A]: the position PI's integral
    tracks a window of ± this around the measured current (what the driver realizes at
    its voltage limit, :func:`nseca.control.pid.pid_track`; 0: off).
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
    tracking_margin: float = 0.0
    tracking_time: float = 0.0
    stuck_coupling: float = 1.0
    slide_drift: float = 0.0
    plan_hold: float = 0.0
    current_track: float = 0.0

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
        if self.stuck_coupling > 1.0:
            raise ParameterError("stuck_coupling", self.stuck_coupling, "in [0, 1]",
                                 owner="ForceGains")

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
    replan:
        ``replan(spring_start=F_c)`` → the table again with its feedforward started at
        the spring-side tension F_c [N] of the first sample's KSF50 reading (the
        controller's mechanism): :meth:`prepare` calls it when the observer is on (e.g.
        ``functools.partial(build_table, model, force, dl_mt_ref, dt, feedforward=True)``,
        :func:`nseca.control.reference.build_table`). None: the table as given.
    """

    def __init__(self, model: ControllerModel, table: np.ndarray, gains: ForceGains, *,
                 dt: float, observer: bool = False, safety: SafetyLimits | None = None,
                 name: str = "force", replan: Callable[..., np.ndarray] | None = None
                 ) -> None:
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
        fmax, t_load, t_unload = model.branch_table(BRANCH_POINTS)
        dl_max = mech.stroke + mech.peak_tension / model.cable_stiffness
        fpid = pid_params(gains.kp, gains.ki, gains.kd, dt=dt, output_limits=(-0.005, dl_max),
                          tracking_time=gains.tracking_time or None, owner="ForceController")
        ppid = pid_params(gains.pos_kp, gains.pos_ki, gains.pos_kd, dt=dt,
                          output_limits=(-model.current_limit, model.current_limit),
                          derivative_on="error" if gains.pos_derivative_on_error
                          else "measurement", owner="ForceController.position")
        params = FORCE_PARAMS.pack({
            "k": mech.k, "a": mech.a, "b": mech.b, "c": mech.c,
            "cable_stiffness": model.cable_stiffness, "gear_ratio": model.gear_ratio,
            "wheel_radius": model.wheel_radius, "observer": bool(observer),
            "alpha": dt / (gains.filter_time + dt) if gains.filter_time > 0 else 0.0,
            "slide_drift": gains.slide_drift,
            "plan_hold": gains.plan_hold, "current_track": gains.current_track,
            "damping_rate": model.pulley_damping / dt,
            "coupling": gains.stuck_coupling,
            "grid_max": fmax, "slide_detect": SLIDE_DETECT,
            "fusion": dt / (gains.fusion_time + dt) if gains.fusion_time > 0 else 0.0,
            "tracking_margin": gains.tracking_margin,
            "force_pid": fpid, "position_pid": ppid,
            "safety": self.safety.params(dt, model.gear_ratio, model.wheel_radius,
                                         model.current_limit),
            "t_load": t_load, "t_unload": t_unload}, owner="ForceController")
        super().__init__(force_kernel, force_reset, params, FORCE_STATE, dt, table,
                         output_names=FORCE_OUTPUT)
        self.replan = replan
        self._given_table = self.table.copy() if replan is not None else None

    def prepare(self, meas: np.ndarray) -> None:
        """With ``replan`` and the observer: the feedforward restarted from where the
        first reading puts the spring (its spring-side tension F_c, which the stick band
        lets differ from the end tension the command starts at)."""
        if self.replan is None or not self.observer:
            return
        defl = float(meas[M.spring_deflection])
        if not math.isfinite(defl):  # no reading to start from: the table as given
            self.table[...] = self._given_table
            return
        mech = self.model.mechanism
        xi = min(max(mech.b - defl, 0.0), mech.b)
        fc0 = min(max(float(mech.tension(xi)), 0.0), float(mech.peak_tension))
        table = np.asarray(self.replan(spring_start=fc0), dtype=float)
        if table.shape != self.table.shape:
            raise ParameterError("replan", table.shape, f"a table of {self.table.shape}",
                                 owner="ForceController")
        self.table[...] = table

    def set_force_gains(self, kp: float, ki: float, kd: float = 0.0) -> None:
        """Change the force PID's gains between ticks without a jump of its output
        (bumpless: the integral absorbs the change, :func:`nseca.control.pid.pid_set_gains`)."""
        g = self.gains.replace(kp=kp, ki=ki, kd=kd)  # validates
        pid_set_gains(self.state, S.force_pid, self.params, C.force_pid, g.kp, g.ki, g.kd)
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
