"""Compiled (numba) kernels of the actuator plant: the plant's equations in compiled form
(the mechanism's compiled formulas are in :mod:`nseca.mechanism.kernels`).

Tested against :mod:`nseca.mechanism` (tests/test_actuator_kernels.py). SI units.

State vector ``y`` (length :data:`NY`):

====  =========  =======================================================================
idx   name       meaning
====  =========  =======================================================================
0     theta      motor angle θ_m [rad] (Eq. 18 sense: positive pays cable out)
1     omega      motor speed dθ_m/dt [rad/s]
2     current    armature current i [A] (positive winds the cable in, Eq. 22–23)
3     drv_int    driver current-PI integral [A·s]
4     xi         spring state ξ [m] (ξ = b unloaded, ξ = 0 fully compressed)
5     x_end      cable-end position Δl_mt [m] (actuator length change, out positive)
6     v_end      cable-end velocity [m/s]
7     e_in       electrical energy into the motor ∫u_a·i dt [J]
8     w_out      work done on the load by the cable ∫−F·v_end dt [J]
9     d_copper   ∫R·i² dt [J]
10    d_motor    motor viscous + Coulomb friction loss [J]
11    d_gear     reducer (efficiency) loss [J]
12    d_pulley   pulley friction + guide-rod damping loss [J]
====  =========  =======================================================================

Parameter vector ``p`` (length :data:`NP`): see the ``P_*`` indices.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

# The mechanism's compiled formulas (Eq. 9–14, 19–20) live in the mechanism layer, so the
# plant and the controllers share one copy; re-exported here for the plant's kernels.
from nseca.mechanism.kernels import (
    friction_loss,
    mech_cos_sum,
    mech_dcos_sum,  # noqa: F401  (re-exported)
    mech_extension,
    mech_tension,
)

# --- state indices -------------------------------------------------------------------
Y_THETA, Y_OMEGA, Y_I, Y_Z, Y_XI, Y_X, Y_V = 0, 1, 2, 3, 4, 5, 6
Y_EIN, Y_WOUT, Y_DCU, Y_DMOT, Y_DGEAR, Y_DPUL = 7, 8, 9, 10, 11, 12
NY = 13
STATE_NAMES = ("theta", "omega", "current", "drv_int", "xi", "x_end", "v_end", "e_in",
               "w_out", "d_copper", "d_motor", "d_gear", "d_pulley")

# --- parameter indices ---------------------------------------------------------------
P_R, P_L, P_KT, P_J, P_BM, P_TC, P_WEPS = 0, 1, 2, 3, 4, 5, 6
P_N, P_ETA, P_RW, P_VBUS, P_IMAX, P_KPI, P_KII = 7, 8, 9, 10, 11, 12, 13
P_KC, P_K, P_A, P_B, P_C, P_CP, P_FCOUL, P_FSM, P_KSTOP = 14, 15, 16, 17, 18, 19, 20, 21, 22
P_FU, P_FV, P_FW, P_FON, P_K1MAX = 23, 24, 25, 26, 27
P_LOAD, P_LM, P_LK, P_LC, P_LX0 = 28, 29, 30, 31, 32
# precomputed constants (filled by :func:`finish_params`)
P_L0, P_A2, P_INVL, P_INVJ, P_INVCP, P_RN, P_GEARLOSS, P_INVWEPS, P_INVKPI = (
    33, 34, 35, 36, 37, 38, 39, 40, 41)
NP = 42

LOAD_KINEMATIC = 0  # end position prescribed (fixed or trajectory)
LOAD_DYNAMIC = 1  # end is a mass (with spring, damper and external force)

# --- sensor parameter indices (array ``sp``) ------------------------------------------
S_B, S_KS_STROKE, S_KS_LIN, S_KS_LSB, S_KS_NOISE, S_KS_OFF = 0, 1, 2, 3, 4, 5
S_ENC_CPR, S_CUR_RANGE, S_CUR_LSB, S_CUR_NOISE = 6, 7, 8, 9
S_TEN_RANGE, S_TEN_LSB, S_TEN_NOISE, S_KC = 10, 11, 12, 13
S_KS_ON, S_TEN_ON = 14, 15
NSP = 16

# meas layout: t, spring_deflection, motor_angle, motor_current, tension
NMEAS = 5

_JIT = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}
_JIT_INLINE = dict(_JIT, inline="always")



# ===================================================================================
# Plant equations
# ===================================================================================

def finish_params(p):
    """Fill the precomputed constants of a parameter vector (in place) and return it."""
    a, b, c = p[P_A], p[P_B], p[P_C]
    p[P_L0] = math.sqrt(a * a + b * b) + math.sqrt(a * a + (b + c) * (b + c))
    p[P_A2] = a * a
    p[P_INVL] = 1.0 / p[P_L]
    p[P_INVJ] = 1.0 / p[P_J]
    p[P_INVCP] = 1.0 / p[P_CP]
    p[P_RN] = p[P_RW] / p[P_N]
    p[P_GEARLOSS] = 1.0 / p[P_ETA] - 1.0
    p[P_INVWEPS] = 1.0 / p[P_WEPS]
    p[P_INVKPI] = 1.0 / p[P_KPI]
    return p


@nb.njit(**_JIT)
def cable_stretch(y, p, x_end):
    """e = Δl_mt − Δl(ξ) − r·θ_m/k_gear [m] (Eq. 18 with an elastic cable)."""
    return x_end - mech_extension(y[Y_XI], p[P_A], p[P_B], p[P_C]) - p[P_RN] * y[Y_THETA]


@nb.njit(**_JIT)
def driver_voltage(y, p, iref, enabled=1.0):
    """Driver output before and after the supply clamp: (u_unsat, u) [V] (:func:`rhs`)."""
    if enabled >= 0.5:
        u_un = p[P_KPI] * (iref - y[Y_I]) + p[P_KII] * y[Y_Z]
    else:
        u_un = -p[P_KT] * y[Y_OMEGA]
    u = u_un
    if u > p[P_VBUS]:
        u = p[P_VBUS]
    elif u < -p[P_VBUS]:
        u = -p[P_VBUS]
    return u_un, u


@nb.njit(**_JIT)
def _pulley(xi, cs, tension, p):
    """Quasi-static pulley: (dξ/dt, g) from c_p·ξ' + fr(g) = g, with the net force
    g = k(b − ξ) − (cos α + cos β)·T + stop force and fr the smooth dead-zone friction
    of magnitude F_f = (cos α + cos β)·ΔT(T) + F_rod (module docstring of plant.py)."""
    g = p[P_K] * (p[P_B] - xi) - cs * tension
    if xi < 0.0:
        g -= p[P_KSTOP] * xi
    ff = p[P_FCOUL]
    if p[P_FON] > 0.5:
        ff += cs * friction_loss(tension, p[P_FU], p[P_FV], p[P_FW], p[P_K1MAX])
    fr = 0.0
    if ff > 0.0:
        d2 = (p[P_FSM] * ff) ** 2
        fr = 2.0 * g * ff / (math.sqrt((g + ff) ** 2 + d2) + math.sqrt((g - ff) ** 2 + d2))
    return (g - fr) * p[P_INVCP], g


@nb.njit(**_JIT)
def pulley_rate(xi, tension, p):
    """(dξ/dt, g) of the quasi-static pulley at spring state ``xi`` and tension [N]."""
    return _pulley(xi, mech_cos_sum(xi, p[P_A], p[P_C]), tension, p)


@nb.njit(**_JIT)
def rhs(y, p, iref, x_end, v_end, f_ext, dy, enabled=1.0):
    """dy/dt of the plant (Eq. 17, 18, 22, 23 + cable, pulley, friction, load).

    ``iref`` is the driver's (clamped) current reference [A]; ``x_end, v_end`` the
    prescribed end motion (kinematic loads) and ``f_ext`` the external force on a
    dynamic load [N]; ``enabled`` < 0.5 is the driver's released state: the bridge
    stops driving, u_a = −k_b·ω cancels the back-EMF (clamped to ±supply: beyond it the
    freewheel diodes conduct and brake), so the current decays with L/R to 0 and the
    PI integral relaxes at ω_c. Returns the cable tension [N].
    """
    dynamic = p[P_LOAD] == LOAD_DYNAMIC
    if dynamic:
        x_end = y[Y_X]
        v_end = y[Y_V]
    xi = y[Y_XI]
    a2 = p[P_A2]
    ra = math.sqrt(a2 + xi * xi)
    xc = xi + p[P_C]
    rc = math.sqrt(a2 + xc * xc)
    e = x_end - (p[P_L0] - ra - rc) - p[P_RN] * y[Y_THETA]
    tension = p[P_KC] * e if e > 0.0 else 0.0
    # driver + armature (Eq. 22): u = R i + L di/dt − k_b dθ/dt
    i = y[Y_I]
    om = y[Y_OMEGA]
    u_un = p[P_KPI] * (iref - i) + p[P_KII] * y[Y_Z] if enabled >= 0.5 else -p[P_KT] * om
    u = u_un
    if u > p[P_VBUS]:
        u = p[P_VBUS]
    elif u < -p[P_VBUS]:
        u = -p[P_VBUS]
    dy[Y_I] = (u - p[P_R] * i + p[P_KT] * om) * p[P_INVL]
    if enabled >= 0.5:
        dy[Y_Z] = (iref - i) + (u - u_un) * p[P_INVKPI]
    else:
        dy[Y_Z] = -p[P_KII] / p[P_R] * y[Y_Z]
    # motor + reducer + wheel (Eq. 17, 23): torque k_t·i winds the cable in (−θ)
    zs = om * p[P_INVWEPS]
    s = zs / math.sqrt(1.0 + zs * zs)  # smooth sign(ω) (algebraic sigmoid)
    tau_load = tension * p[P_RN]
    tau_fric = p[P_BM] * om + p[P_TC] * s
    tau_gear = p[P_GEARLOSS] * tau_load * s
    dy[Y_THETA] = om
    dy[Y_OMEGA] = (-p[P_KT] * i + tau_load - tau_fric - tau_gear) * p[P_INVJ]
    # pulley (quasi-static)
    xid, g = _pulley(xi, xc / rc + xi / ra, tension, p)
    dy[Y_XI] = xid
    # load
    if dynamic:
        dy[Y_X] = v_end
        dy[Y_V] = (f_ext - tension + p[P_LK] * (p[P_LX0] - x_end) - p[P_LC] * v_end) / p[P_LM]
    else:
        dy[Y_X] = 0.0
        dy[Y_V] = 0.0
    # energy bookkeeping
    dy[Y_EIN] = u * i
    dy[Y_WOUT] = -tension * v_end
    dy[Y_DCU] = p[P_R] * i * i
    dy[Y_DMOT] = tau_fric * om
    dy[Y_DGEAR] = tau_gear * om
    dy[Y_DPUL] = g * xid
    return tension


@nb.njit(**_JIT)
def tension_of(y, p, x_end):
    """Cable tension [N] ≥ 0 for state ``y`` (x_end used for kinematic loads)."""
    if p[P_LOAD] == LOAD_DYNAMIC:
        x_end = y[Y_X]
    e = cable_stretch(y, p, x_end)
    return p[P_KC] * e if e > 0.0 else 0.0


@nb.njit(**_JIT)
def stored_energy(y, p, x_end):
    """½L i² + ½J ω² + ½k_c e₊² + ½k(b − ξ)² + ½k_stop ξ₋² [J]."""
    if p[P_LOAD] == LOAD_DYNAMIC:
        x_end = y[Y_X]
    e = cable_stretch(y, p, x_end)
    ep = e if e > 0.0 else 0.0
    xm = -y[Y_XI] if y[Y_XI] < 0.0 else 0.0
    db = p[P_B] - y[Y_XI]
    return (0.5 * p[P_L] * y[Y_I] ** 2 + 0.5 * p[P_J] * y[Y_OMEGA] ** 2
            + 0.5 * p[P_KC] * ep * ep + 0.5 * p[P_K] * db * db + 0.5 * p[P_KSTOP] * xm * xm)


@nb.njit(**_JIT)
def rk4_steps(y, p, iref, traj, j0, h, nsteps, work, enabled=1.0):
    """Advance ``y`` in place by ``nsteps`` classical RK4 steps of ``h`` [s] (driver
    ``enabled`` as in :func:`rhs`).

    ``traj[j]`` = (x_end, v_end, f_ext) at time j·h/2; step n uses rows j0+2n, +1, +2.
    ``work`` is a (≥5, NY) scratch array.
    """
    k1 = work[0]
    k2 = work[1]
    k3 = work[2]
    k4 = work[3]
    yt = work[4]
    for s in range(nsteps):
        j = j0 + 2 * s
        rhs(y, p, iref, traj[j, 0], traj[j, 1], traj[j, 2], k1, enabled)
        for q in range(NY):
            yt[q] = y[q] + 0.5 * h * k1[q]
        rhs(yt, p, iref, traj[j + 1, 0], traj[j + 1, 1], traj[j + 1, 2], k2, enabled)
        for q in range(NY):
            yt[q] = y[q] + 0.5 * h * k2[q]
        rhs(yt, p, iref, traj[j + 1, 0], traj[j + 1, 1], traj[j + 1, 2], k3, enabled)
        for q in range(NY):
            yt[q] = y[q] + h * k3[q]
        rhs(yt, p, iref, traj[j + 2, 0], traj[j + 2, 1], traj[j + 2, 2], k4, enabled)
        for q in range(NY):
            y[q] += h / 6.0 * (k1[q] + 2.0 * k2[q] + 2.0 * k3[q] + k4[q])


# ===================================================================================
# Sensors
# ===================================================================================

@nb.njit(**_JIT_INLINE)
def true_readings(y, p, x_end, out):
    """Noise-free sensor quantities: out = (b − ξ, θ_m, i, T) for state ``y``."""
    out[0] = p[P_B] - y[Y_XI]
    out[1] = y[Y_THETA]
    out[2] = y[Y_I]
    out[3] = tension_of(y, p, x_end)


@nb.njit(**_JIT_INLINE)
def _quantize(x, lsb):
    if lsb <= 0.0:
        return x
    return lsb * math.floor(x / lsb + 0.5)


@nb.njit(**_JIT_INLINE)
def sense(t, clean, sp, noise, meas):
    """Turn (delayed) noise-free quantities into what the controller sees.

    ``clean`` = (b − ξ, θ_m, i, T); ``noise`` = 3 standard-normal draws (KSF50, current,
    BSLS-1). Fills ``meas`` = (t, spring_deflection, motor_angle, motor_current, tension):

    * KSF50: wiper = offset + (b − ξ) + bow error + noise, clipped to [0, stroke]
      (a potentiometer saturates at its track ends), 2^bits ADC levels, minus offset.
    * encoder: floor to whole counts (no noise, no range limit).
    * current: + noise, clipped to ±range, ADC levels.
    * BSLS-1: + noise, NaN beyond ±range, ADC levels.
    A sensor switched off (S_KS_ON / S_TEN_ON = 0) reads NaN.
    """
    meas[0] = t
    if sp[S_KS_ON] > 0.5:
        stroke = sp[S_KS_STROKE]
        w = sp[S_KS_OFF] + clean[0]
        w += sp[S_KS_LIN] * stroke * math.sin(math.pi * min(max(w, 0.0), stroke) / stroke)
        w += sp[S_KS_NOISE] * noise[0]
        w = min(max(w, 0.0), stroke)
        w = min(_quantize(w, sp[S_KS_LSB]), stroke)
        meas[1] = w - sp[S_KS_OFF]
    else:
        meas[1] = np.nan
    cpr = sp[S_ENC_CPR]
    if cpr > 0.0:
        step = 2.0 * math.pi / cpr
        meas[2] = step * math.floor(clean[1] / step)
    else:
        meas[2] = clean[1]
    ci = clean[2] + sp[S_CUR_NOISE] * noise[1]
    ci = min(max(ci, -sp[S_CUR_RANGE]), sp[S_CUR_RANGE])
    meas[3] = _quantize(ci, sp[S_CUR_LSB])
    if sp[S_TEN_ON] > 0.5:
        ft = clean[3] + sp[S_TEN_NOISE] * noise[2]
        if abs(ft) > sp[S_TEN_RANGE]:
            meas[4] = np.nan
        else:
            meas[4] = _quantize(ft, sp[S_TEN_LSB])
    else:
        meas[4] = np.nan


@nb.njit(**_JIT)
def derived_columns(ys, p, x_end, iref, enabled, out):
    """Per row of states ``ys`` (n, NY): out[:, 0..5] = F_c(ξ), Δl(ξ), cable stretch e,
    stored energy, tension, driver voltage; ``x_end`` the end position per row
    (kinematic loads), ``iref`` the applied current reference and ``enabled`` the driver
    state per row."""
    for r in range(ys.shape[0]):
        y = ys[r]
        xi = y[Y_XI]
        out[r, 0] = mech_tension(xi, p[P_K], p[P_A], p[P_B], p[P_C])
        out[r, 1] = mech_extension(xi, p[P_A], p[P_B], p[P_C])
        xe = y[Y_X] if p[P_LOAD] == LOAD_DYNAMIC else x_end[r]
        e = cable_stretch(y, p, xe)
        out[r, 2] = e
        out[r, 3] = stored_energy(y, p, xe)
        out[r, 4] = p[P_KC] * e if e > 0.0 else 0.0
        out[r, 5] = driver_voltage(y, p, iref[r], enabled[r])[1]


@nb.njit(**_JIT_INLINE)
def measure_tick(y, p, sp, traj, noise, hist, delays, k, jtraj, dt, meas):
    """Sensor sample at tick ``k``: store the clean readings of ``y`` in hist[k], take each
    sensor's delayed value hist[k − delay] and apply :func:`sense` with noise[k]."""
    clean = hist[k]
    true_readings(y, p, traj[jtraj, 0], clean)
    # the delayed readings are staged in meas[1:5] and sensed in place
    for q in range(4):
        kk = k - delays[q]
        if kk < 0:
            kk = 0
        meas[1 + q] = hist[kk, q]
    sense(k * dt, meas[1:], sp, noise[k], meas)


@nb.njit(**_JIT)
def applied_current(p, current, enabled):
    """The driver's current reference: the command clamped to ±limit; 0 when released."""
    if enabled < 0.5 or current != current:
        return 0.0
    return min(max(current, -p[P_IMAX]), p[P_IMAX])
