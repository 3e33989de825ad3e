"""Compiled (numba) kernels of the actuator plant: the plant's equations in compiled form
(the mechanism's compiled formulas are in :mod:`nseca.mechanism.kernels`, the motor
friction in :mod:`nseca.motor_kernels`).

Tested against :mod:`nseca.mechanism` (tests/test_actuator_kernels.py). SI units.

Every vector is declared once as a :class:`~nseca.layout.Layout` (its ``index``
namedtuple gives the slots inside the kernels):

* :data:`PLANT_STATE` ``y`` (``Y``): motor angle θ_m [rad] (Eq. 18 sense: positive pays
  cable out), speed [rad/s], armature current i [A] (positive winds the cable in,
  Eq. 22–23), driver current-PI integral [A·s], spring state ξ [m] (ξ = b unloaded, 0
  fully compressed), cable-end position Δl_mt [m] and velocity [m/s] (dynamic loads),
  then the energy bookkeeping :data:`PLANT_ENERGY` [J]: ∫u_a·i dt, the work on the load
  ∫−F·v_end dt, ∫R·i² dt, the motor friction, reducer and pulley (friction + guide-rod
  damping) losses. Its names are the RunLog's column names.
* :data:`PLANT_PARAMS` ``p`` (``P``): the plant's constants :data:`PLANT_INPUTS` (packed
  by :class:`~nseca.actuator.plant.Plant`), then :data:`PLANT_DERIVED`, precomputed from
  them by :func:`finish_params`.
* :data:`SENSOR_PARAMS` ``sp`` (``S``): the sensor models (:func:`sense`);
  :data:`SENSOR_NOISE`: the standard-normal draws of one tick.
* the sensors' readings :data:`nseca.interface.SENSOR_CHANNELS` (``CH``: the clean values,
  the history and the delays) and the sample :data:`nseca.interface.MEASUREMENT` (``M``).
* :data:`DERIVED_COLUMNS`: the logged quantities computed from the states afterwards
  (:func:`derived_columns`); :data:`RK4_WORK`: the integrator's scratch rows.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from nseca.actuator.loads import LOAD_SAMPLE
from nseca.interface import MEASUREMENT, SENSOR_CHANNELS
from nseca.layout import Layout

# The mechanism's compiled formulas (Eq. 9–14, 19–20) live in the mechanism layer, so the
# plant and the controllers share one copy; re-exported here for the plant's kernels.
from nseca.mechanism.kernels import (
    friction_loss,
    mech_cos_sum,  # noqa: F401  (re-exported)
    mech_dcos_sum,  # noqa: F401  (re-exported)
    mech_extension,
    mech_tension,
)
from nseca.motor_kernels import ALGEBRAIC, motor_friction

# --- state -----------------------------------------------------------------------------
PLANT_ENERGY = Layout("PlantEnergy", ["e_in", "w_out", "d_copper", "d_motor", "d_gear",
                                      "d_pulley"])
PLANT_STATE = Layout("PlantState", ["theta", "omega", "current", "drv_int", "xi", "x_end",
                                    "v_end", PLANT_ENERGY])
Y = PLANT_STATE.index
_NY = PLANT_STATE.size

# --- parameters ------------------------------------------------------------------------
#: Constants computed from the others by :func:`finish_params`.
PLANT_DERIVED = Layout("PlantDerived", [
    "l0",          # √(a² + b²) + √(a² + (b + c)²): Δl(ξ) = l0 − ρ_α − ρ_β (Eq. 14)
    "a2",          # a²
    "inv_l", "inv_j", "inv_cp",
    "rn",          # r/k_gear [m/rad]
    "gear_loss",   # 1/η − 1
    "inv_weps", "inv_kpi",
])
#: The plant's constants as built from a profile, a mechanism, a friction fit and a load.
PLANT_INPUTS = Layout("PlantInputs", [
    # motor (Eq. 17, 22–23): R [Ω], L [H], k_t = k_b [N·m/A], J at the shaft [kg·m²],
    # viscous b [N·m·s/rad] and Coulomb τ_c [N·m] friction, its smooth sign's ω_ε [rad/s]
    "resistance", "inductance", "torque_constant", "inertia", "viscous", "coulomb",
    "friction_speed",
    # reducer k_gear, efficiency η, winding wheel radius r [m]
    "gear_ratio", "efficiency", "wheel_radius",
    # driver: supply [V], current limit [A], current-PI gains K_p = L·ω_c, K_i = R·ω_c
    "supply", "current_limit", "kp_i", "ki_i",
    # cable stiffness k_c [N/m]; mechanism k [N/m], a, b, c [m] (Eq. 9–14)
    "cable_stiffness", "k", "a", "b", "c",
    # pulley: guide-rod damping c_p [N·s/m] and Coulomb friction [N], the dead zone's
    # smoothing, end-stop stiffness [N/m]; the friction fit u, v, w, k1_max (Eq. 19–20)
    # and whether it is on (1/0)
    "pulley_damping", "rod_friction", "friction_smoothing", "stop_stiffness",
    "fric_u", "fric_v", "fric_w", "friction_on", "k1_max",
    # Bowden sheath between the wheel and the pulleys (capstan, docs/twin.md): the
    # wheel-side tension is T·(1 + sheath_in) winding in, T·(1 − sheath_out) paying out,
    # sheath_in = e^(μΣθ) − 1, sheath_out = 1 − e^(−μΣθ)
    "sheath_in", "sheath_out",
    # load: LOAD_KINEMATIC/LOAD_DYNAMIC, mass [kg], spring [N/m], damper [N·s/m], rest [m]
    "load_kind", "load_mass", "load_stiffness", "load_damping", "load_rest",
    # the command's latency [s]: a tick's command reaches the driver this long after its
    # sample (the previous one held until then; stepper.plant_integrate)
    "command_latency",
])
PLANT_PARAMS = Layout("PlantParams", [PLANT_INPUTS, PLANT_DERIVED])
P = PLANT_PARAMS.index

LOAD_KINEMATIC = 0  # end position prescribed (fixed or trajectory)
LOAD_DYNAMIC = 1  # end is a mass (with spring, damper and external force)

# --- sensors ---------------------------------------------------------------------------
SENSOR_PARAMS = Layout("SensorParams", [
    # KSF50 displacement sensor: stroke [m], bow (linearity) error, ADC step, noise [m],
    # offset of b − ξ on its track [m], its gain 1 + g and zero error δ [m] (docs/twin.md)
    "spring_stroke", "spring_bow", "spring_lsb", "spring_noise", "spring_offset",
    "spring_gain", "spring_zero",
    # encoder counts per motor revolution (0: exact)
    "encoder_cpr",
    # current measurement: range [A], ADC step, noise [A]
    "current_range", "current_lsb", "current_noise",
    # BSLS-1 tension sensor: range [N], ADC step, noise [N]
    "tension_range", "tension_lsb", "tension_noise",
    # sensors switched on (1/0; off reads NaN)
    "spring_on", "tension_on",
])
S = SENSOR_PARAMS.index
#: One tick's standard-normal draws (the encoder has no noise).
SENSOR_NOISE = Layout("SensorNoise", ["spring", "current", "tension"])
NZ = SENSOR_NOISE.index
M = MEASUREMENT.index
CH = SENSOR_CHANNELS.index
_M_CH = MEASUREMENT.start_of(SENSOR_CHANNELS)  # first sensor slot of a sample
_NCH = SENSOR_CHANNELS.size
LS = LOAD_SAMPLE.index

# --- logged and scratch ----------------------------------------------------------------
#: Quantities of a logged state computed afterwards (RunLog column names).
DERIVED_COLUMNS = Layout("DerivedColumns", ["spring_tension", "extension", "cable_stretch",
                                            "stored", "tension", "voltage"])
DC = DERIVED_COLUMNS.index
#: The RK4 stages k1..k4 and the stage state (rows of a (size, PLANT_STATE.size) array).
#: RK4's stages and scratch state, and ``held``: the driver's reference until a latent
#: command reaches it (``held[0]`` current [A], ``held[1]`` enabled 1/0).
RK4_WORK = Layout("Rk4Work", ["k1", "k2", "k3", "k4", "stage", "held"])
W = RK4_WORK.index

_JIT = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}
_JIT_INLINE = dict(_JIT, inline="always")


# ===================================================================================
# Plant equations
# ===================================================================================

def finish_params(p):
    """Fill the :data:`PLANT_DERIVED` constants of a parameter vector (in place) and
    return it."""
    a, b, c = p[P.a], p[P.b], p[P.c]
    p[P.l0] = math.sqrt(a * a + b * b) + math.sqrt(a * a + (b + c) * (b + c))
    p[P.a2] = a * a
    p[P.inv_l] = 1.0 / p[P.inductance]
    p[P.inv_j] = 1.0 / p[P.inertia]
    p[P.inv_cp] = 1.0 / p[P.pulley_damping]
    p[P.rn] = p[P.wheel_radius] / p[P.gear_ratio]
    p[P.gear_loss] = 1.0 / p[P.efficiency] - 1.0
    p[P.inv_weps] = 1.0 / p[P.friction_speed]
    p[P.inv_kpi] = 1.0 / p[P.kp_i]
    return p


@nb.njit(**_JIT_INLINE)
def spring_geometry(xi, p):
    """(Δl(ξ), cos α + cos β) at spring state ξ (Eq. 10–11, 14) from the precomputed
    constants l0 and a² (:data:`PLANT_DERIVED`): the same numbers, bit for bit, as
    :func:`~nseca.mechanism.kernels.mech_extension` and
    :func:`~nseca.mechanism.kernels.mech_cos_sum`, with the two roots computed once."""
    ra = math.sqrt(p[P.a2] + xi * xi)
    xc = xi + p[P.c]
    rc = math.sqrt(p[P.a2] + xc * xc)
    return p[P.l0] - ra - rc, xc / rc + xi / ra


@nb.njit(**_JIT_INLINE)
def cable_stretch(y, p, x_end):
    """e = Δl_mt − Δl(ξ) − r·θ_m/k_gear [m] (Eq. 18 with an elastic cable)."""
    dl, _cs = spring_geometry(y[Y.xi], p)
    return x_end - dl - p[P.rn] * y[Y.theta]


@nb.njit(**_JIT_INLINE)
def tension_of_stretch(e, p):
    """Cable tension k_c·max(e, 0) [N]: a slack cable transmits nothing."""
    return p[P.cable_stiffness] * e if e > 0.0 else 0.0


@nb.njit(**_JIT_INLINE)
def driver_output(p, current, omega, integral, iref, enabled):
    """The driver's output voltage before the supply clamp [V] (Eq. 22): its current PI
    K_p·(i_ref − i) + K_i·∫, or −k_b·ω when released (``enabled`` < 0.5, :func:`rhs`)."""
    if enabled >= 0.5:
        return p[P.kp_i] * (iref - current) + p[P.ki_i] * integral
    return -p[P.torque_constant] * omega


@nb.njit(**_JIT_INLINE)
def supply_clamp(p, u):
    """A driver voltage clamped to ±supply [V]."""
    if u > p[P.supply]:
        return p[P.supply]
    if u < -p[P.supply]:
        return -p[P.supply]
    return u


@nb.njit(**_JIT_INLINE)
def driver_voltage(y, p, iref, enabled=1.0):
    """Driver output before and after the supply clamp: (u_unsat, u) [V] for state ``y``
    (:func:`driver_output`, :func:`supply_clamp`; scalar helpers, so that :func:`rhs`
    inlines them without cost)."""
    u_un = driver_output(p, y[Y.current], y[Y.omega], y[Y.drv_int], iref, enabled)
    return u_un, supply_clamp(p, u_un)


@nb.njit(**_JIT)
def _pulley(xi, cs, tension, p):
    """Quasi-static pulley: (dξ/dt, g) from c_p·ξ' + fr(g) = g, with the net force
    g = k(b − ξ) − (cos α + cos β)·T + stop force and fr the smooth dead-zone friction
    of magnitude F_f = (cos α + cos β)·ΔT(T) + F_rod (module docstring of plant.py)."""
    g = p[P.k] * (p[P.b] - xi) - cs * tension
    if xi < 0.0:
        g -= p[P.stop_stiffness] * xi
    ff = p[P.rod_friction]
    if p[P.friction_on] > 0.5:
        ff += cs * friction_loss(tension, p[P.fric_u], p[P.fric_v], p[P.fric_w], p[P.k1_max])
    fr = 0.0
    if ff > 0.0:
        d2 = (p[P.friction_smoothing] * ff) ** 2
        fr = 2.0 * g * ff / (math.sqrt((g + ff) ** 2 + d2) + math.sqrt((g - ff) ** 2 + d2))
    return (g - fr) * p[P.inv_cp], g


@nb.njit(**_JIT)
def pulley_rate(xi, tension, p):
    """(dξ/dt, g) of the quasi-static pulley at spring state ``xi`` and tension [N]."""
    _dl, cs = spring_geometry(xi, p)
    return _pulley(xi, cs, tension, p)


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
    if p[P.load_kind] == LOAD_DYNAMIC:
        x_end = y[Y.x_end]
        v_end = y[Y.v_end]
    xi = y[Y.xi]
    # cable (Eq. 18) and the pulley's cos α + cos β: the same roots (merged once inlined)
    tension = tension_of_stretch(cable_stretch(y, p, x_end), p)
    _dl, cs = spring_geometry(xi, p)
    # driver + armature (Eq. 22): u = R i + L di/dt − k_b dθ/dt
    i = y[Y.current]
    om = y[Y.omega]
    u_un = driver_output(p, i, om, y[Y.drv_int], iref, enabled)
    u = supply_clamp(p, u_un)
    dy[Y.current] = (u - p[P.resistance] * i + p[P.torque_constant] * om) * p[P.inv_l]
    if enabled >= 0.5:
        dy[Y.drv_int] = (iref - i) + (u - u_un) * p[P.inv_kpi]
    else:
        dy[Y.drv_int] = -p[P.ki_i] / p[P.resistance] * y[Y.drv_int]
    # motor + reducer + wheel (Eq. 17, 23): torque k_t·i winds the cable in (−θ)
    tau_load = tension * p[P.rn]
    tau_fric, tau_gear, s = motor_friction(om, om * p[P.inv_weps], tau_load, p[P.viscous],
                                           p[P.coulomb], p[P.gear_loss], ALGEBRAIC)
    # sheath capstan friction on the load torque, opposing the motion (ω > 0 pays out)
    tau_gear += tau_load * s * (p[P.sheath_out] if om > 0.0 else p[P.sheath_in])
    dy[Y.theta] = om
    dy[Y.omega] = (-p[P.torque_constant] * i + tau_load - tau_fric - tau_gear) * p[P.inv_j]
    # pulley (quasi-static)
    xid, g = _pulley(xi, cs, tension, p)
    dy[Y.xi] = xid
    # load
    if p[P.load_kind] == LOAD_DYNAMIC:
        dy[Y.x_end] = v_end
        dy[Y.v_end] = (f_ext - tension + p[P.load_stiffness] * (p[P.load_rest] - x_end)
                       - p[P.load_damping] * v_end) / p[P.load_mass]
    else:
        dy[Y.x_end] = 0.0
        dy[Y.v_end] = 0.0
    # energy bookkeeping
    dy[Y.e_in] = u * i
    dy[Y.w_out] = -tension * v_end
    dy[Y.d_copper] = p[P.resistance] * i * i
    dy[Y.d_motor] = tau_fric * om
    dy[Y.d_gear] = tau_gear * om
    dy[Y.d_pulley] = g * xid
    return tension


@nb.njit(**_JIT)
def tension_of(y, p, x_end):
    """Cable tension [N] ≥ 0 for state ``y`` (x_end used for kinematic loads)."""
    if p[P.load_kind] == LOAD_DYNAMIC:
        x_end = y[Y.x_end]
    return tension_of_stretch(cable_stretch(y, p, x_end), p)


@nb.njit(**_JIT)
def stored_energy(y, p, x_end):
    """½L i² + ½J ω² + ½k_c e₊² + ½k(b − ξ)² + ½k_stop ξ₋² [J]."""
    if p[P.load_kind] == LOAD_DYNAMIC:
        x_end = y[Y.x_end]
    e = cable_stretch(y, p, x_end)
    ep = e if e > 0.0 else 0.0
    xm = -y[Y.xi] if y[Y.xi] < 0.0 else 0.0
    db = p[P.b] - y[Y.xi]
    return (0.5 * p[P.inductance] * y[Y.current] ** 2 + 0.5 * p[P.inertia] * y[Y.omega] ** 2
            + 0.5 * p[P.cable_stiffness] * ep * ep + 0.5 * p[P.k] * db * db
            + 0.5 * p[P.stop_stiffness] * xm * xm)


@nb.njit(**_JIT)
def rk4_steps(y, p, iref, traj, j0, h, nsteps, work, enabled=1.0):
    """Advance ``y`` in place by ``nsteps`` classical RK4 steps of ``h`` [s] (driver
    ``enabled`` as in :func:`rhs`).

    ``traj[j]`` = the load's (x_end, v_end, f_ext) (:data:`~nseca.actuator.loads.LOAD_SAMPLE`)
    at time j·h/2; step n uses rows j0+2n, +1, +2. ``work``: a (:data:`RK4_WORK`.size,
    :data:`PLANT_STATE`.size) scratch array.
    """
    k1 = work[W.k1]
    k2 = work[W.k2]
    k3 = work[W.k3]
    k4 = work[W.k4]
    yt = work[W.stage]
    n = _NY  # a compile-time trip count: the loops unroll
    for s in range(nsteps):
        j = j0 + 2 * s
        rhs(y, p, iref, traj[j, LS.x_end], traj[j, LS.v_end], traj[j, LS.f_ext], k1, enabled)
        for q in range(n):
            yt[q] = y[q] + 0.5 * h * k1[q]
        rhs(yt, p, iref, traj[j + 1, LS.x_end], traj[j + 1, LS.v_end], traj[j + 1, LS.f_ext],
            k2, enabled)
        for q in range(n):
            yt[q] = y[q] + 0.5 * h * k2[q]
        rhs(yt, p, iref, traj[j + 1, LS.x_end], traj[j + 1, LS.v_end], traj[j + 1, LS.f_ext],
            k3, enabled)
        for q in range(n):
            yt[q] = y[q] + h * k3[q]
        rhs(yt, p, iref, traj[j + 2, LS.x_end], traj[j + 2, LS.v_end], traj[j + 2, LS.f_ext],
            k4, enabled)
        for q in range(n):
            y[q] += h / 6.0 * (k1[q] + 2.0 * k2[q] + 2.0 * k3[q] + k4[q])


# ===================================================================================
# Sensors
# ===================================================================================

@nb.njit(**_JIT_INLINE)
def true_readings(y, p, x_end, out):
    """Noise-free sensor quantities of state ``y``, as :data:`SENSOR_CHANNELS` in ``out``:
    (b − ξ, θ_m, i, T)."""
    out[CH.spring_deflection] = p[P.b] - y[Y.xi]
    out[CH.motor_angle] = y[Y.theta]
    out[CH.motor_current] = y[Y.current]
    out[CH.tension] = tension_of(y, p, x_end)


@nb.njit(**_JIT_INLINE)
def _quantize(x, lsb):
    if lsb <= 0.0:
        return x
    return lsb * math.floor(x / lsb + 0.5)


@nb.njit(**_JIT_INLINE)
def sense(t, clean, sp, noise, meas):
    """Turn (delayed) noise-free quantities into what the controller sees.

    ``clean``: :data:`SENSOR_CHANNELS` (b − ξ, θ_m, i, T); ``noise``: one
    :data:`SENSOR_NOISE` row of standard-normal draws (KSF50, current, BSLS-1). Fills the
    :data:`~nseca.interface.MEASUREMENT` ``meas`` (``clean`` may be its own sensor slots):

    * KSF50: wiper = offset + δ + (1 + g)·(b − ξ) + bow error + noise (δ, g: the
      reading's zero and gain errors, ``path.sensor_offset``, ``sensor_gain_error``),
      clipped to [0, stroke]
      (a potentiometer saturates at its track ends), 2^bits ADC levels, minus offset.
    * encoder: floor to whole counts (no noise, no range limit).
    * current: + noise, clipped to ±range, ADC levels.
    * BSLS-1: + noise, NaN beyond ±range, ADC levels.
    A sensor switched off (``spring_on`` / ``tension_on`` = 0) reads NaN.
    """
    meas[M.t] = t
    if sp[S.spring_on] > 0.5:
        stroke = sp[S.spring_stroke]
        w = sp[S.spring_offset] + sp[S.spring_zero] \
            + sp[S.spring_gain] * clean[CH.spring_deflection]
        w += sp[S.spring_bow] * stroke * math.sin(math.pi * min(max(w, 0.0), stroke) / stroke)
        w += sp[S.spring_noise] * noise[NZ.spring]
        w = min(max(w, 0.0), stroke)
        w = min(_quantize(w, sp[S.spring_lsb]), stroke)
        meas[M.spring_deflection] = w - sp[S.spring_offset]
    else:
        meas[M.spring_deflection] = np.nan
    cpr = sp[S.encoder_cpr]
    if cpr > 0.0:
        step = 2.0 * math.pi / cpr
        meas[M.motor_angle] = step * math.floor(clean[CH.motor_angle] / step)
    else:
        meas[M.motor_angle] = clean[CH.motor_angle]
    ci = clean[CH.motor_current] + sp[S.current_noise] * noise[NZ.current]
    ci = min(max(ci, -sp[S.current_range]), sp[S.current_range])
    meas[M.motor_current] = _quantize(ci, sp[S.current_lsb])
    if sp[S.tension_on] > 0.5:
        ft = clean[CH.tension] + sp[S.tension_noise] * noise[NZ.tension]
        if abs(ft) > sp[S.tension_range]:
            meas[M.tension] = np.nan
        else:
            meas[M.tension] = _quantize(ft, sp[S.tension_lsb])
    else:
        meas[M.tension] = np.nan


@nb.njit(**_JIT)
def derived_columns(ys, p, x_end, iref, enabled, out):
    """Per row of states ``ys`` (n, :data:`PLANT_STATE`.size): the :data:`DERIVED_COLUMNS`
    F_c(ξ), Δl(ξ), cable stretch e, stored energy, tension, driver voltage in ``out``;
    ``x_end`` the end position per row (kinematic loads), ``iref`` the applied current
    reference and ``enabled`` the driver state per row."""
    for r in range(ys.shape[0]):
        y = ys[r]
        xi = y[Y.xi]
        out[r, DC.spring_tension] = mech_tension(xi, p[P.k], p[P.a], p[P.b], p[P.c])
        out[r, DC.extension] = mech_extension(xi, p[P.a], p[P.b], p[P.c])
        xe = y[Y.x_end] if p[P.load_kind] == LOAD_DYNAMIC else x_end[r]
        e = cable_stretch(y, p, xe)
        out[r, DC.cable_stretch] = e
        out[r, DC.stored] = stored_energy(y, p, xe)
        out[r, DC.tension] = tension_of_stretch(e, p)
        _u_un, u = driver_voltage(y, p, iref[r], enabled[r])
        out[r, DC.voltage] = u


@nb.njit(**_JIT_INLINE)
def measure_tick(y, p, sp, traj, noise, hist, delays, k, jtraj, dt, meas):
    """Sensor sample at tick ``k``: store the clean readings of ``y`` in hist[k] (columns
    :data:`SENSOR_CHANNELS`), take each sensor's delayed value hist[k − delays[channel]]
    and apply :func:`sense` with noise[k]."""
    clean = hist[k]
    true_readings(y, p, traj[jtraj, LS.x_end], clean)
    # the delayed readings are staged in meas's sensor slots and sensed in place
    for q in range(_NCH):
        kk = k - delays[q]
        if kk < 0:
            kk = 0
        meas[_M_CH + q] = hist[kk, q]
    sense(k * dt, meas[_M_CH:], sp, noise[k], meas)


@nb.njit(**_JIT)
def applied_current(p, current, enabled):
    """The driver's current reference: the command clamped to ±limit; 0 when released."""
    if enabled < 0.5 or current != current:
        return 0.0
    return min(max(current, -p[P.current_limit]), p[P.current_limit])
