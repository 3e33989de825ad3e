"""References and feedforward of the force controller (paper Fig. 7a and §5.2's
suggestion "adding feedforward to make the controller phase synchronization or advance").

* :func:`isometric_length_reference` — Δl_mt,ref of the paper's force experiments: the
  cable end is fixed, so the Hill model's force–position relation is evaluated at a
  constant musculotendon length (isometric), Δl_mt,ref = the fixed end position.
* :func:`hill_length_for_force` — the muscle's length (beyond its rest length) at which
  the Hill model gives a force: passive curve plus activation-scaled active curve (Eq. 3,
  5, 8 rigid tendon, zero velocity) — the force–position relation of Fig. 7a.
* :func:`shape_reference` — a time-optimal-ish reference: the tension command is mapped to
  cable reeled in along the loading path, s(F) = Δl(ξ(F_c(F))) + F/k_c (Eq. 14, 18, 21),
  and followed as fast as a fraction of the motor's speed and acceleration allow with the
  braking curve v = √(2·a·|e|): no overshoot by construction.
* :func:`build_table` — the controller's per-tick table (F_ref, Δl_mt,ref, Δl_ff, i_ff):
  ``paper`` has no feedforward; ``improved`` feeds forward the passive displacement from
  the inverse mechanism with the friction stick band (play operator on the spring-side
  tension), and the motor current (holding torque F·r/k_gear, inertia J·θ̈, nominal
  motor and reducer friction, Eq. 17, 23).
SI units.
"""

from __future__ import annotations

import math

import numpy as np

from nseca.control.force import FORCE_TABLE
from nseca.control.kernels import braking_curve_limiter, play_operator
from nseca.control.model import ControllerModel
from nseca.control.rates import SampledTable, check_period
from nseca.errors import ParameterError
from nseca.motor_kernels import TANH, motor_friction

#: Speed regularization ω_ε of the nominal motor friction in the current feedforward
#: [rad/s] (this module's and the virtual muscle's online feedforward).
FRICTION_SPEED = 5.0
#: The smooth sign of the feedforward's motor friction (:mod:`nseca.motor_kernels`). The
#: feedforward's model of the motor differs from the plant's (and the end observer's):
#: tanh with ω_ε = :data:`FRICTION_SPEED` instead of z/√(1 + z²) with the profile's
#: ``motor.friction_speed`` (7 rad/s) — kept as it was, so the numbers do not change.
FEEDFORWARD_SIGN = TANH
T = FORCE_TABLE.index


def isometric_length_reference(n_ticks: int, position: float = 0.0) -> np.ndarray:
    """Δl_mt,ref [m] per tick for a fixed cable end at ``position`` (isometric muscle)."""
    if not (math.isfinite(position)):
        raise ParameterError("position", position, "a finite end position in m")
    return np.full(int(n_ticks), float(position))


def hill_length_for_force(muscle, force, activation: float = 0.0) -> np.ndarray:
    """Fiber length change Δl [m] beyond l_opt at which the Hill model (rigid tendon,
    zero velocity, no pennation) gives ``force`` [N]: F = F0·(a·f_l + f_PE) solved on
    the ascending-passive branch l ≥ l_opt (monotone there for a ≤ 1)."""
    f = np.atleast_1d(np.asarray(force, dtype=float))
    if np.any(~np.isfinite(f)) or np.any(f < 0):
        raise ParameterError("force", force, "finite forces ≥ 0 N")
    if not (0.0 <= activation <= 1.0):
        raise ParameterError("activation", activation, "in [0, 1]")
    p = muscle.params
    l_opt = float(p.optimal_fiber_length)
    f0 = float(p.max_isometric_force)
    grid = np.linspace(1.0, 1.8, 4001)
    total = f0 * (activation * np.asarray(muscle.active_force_length(grid), dtype=float)
                  + np.asarray(muscle.passive_force_length(grid), dtype=float))
    total = np.maximum.accumulate(total)  # non-decreasing for the inverse
    out = (np.interp(f, total, grid) - 1.0) * l_opt
    return out if np.ndim(force) else out[:1]


def loading_path(model: ControllerModel, end_tension: np.ndarray) -> np.ndarray:
    """Cable reeled in s(F) [m] at a fixed end along the loading branch (model's view):
    Δl(ξ(F_c(F))) + F/k_c."""
    f = np.clip(np.asarray(end_tension, dtype=float), 0.0, None)
    fc = np.clip(model.load_spring_side(f), 0.0, model.max_spring_tension)
    return model.extension_for_spring_tension(fc) + f / model.cable_stiffness


def shape_reference(model: ControllerModel, force: np.ndarray, dt: float, *,
                    speed_fraction: float = 0.9, accel_fraction: float = 0.5) -> np.ndarray:
    """Time-optimal-ish version of the tension command ``force`` [N per tick] (module
    docstring): cable speed ≤ speed_fraction·(no-load speed)·r/k_gear, cable acceleration
    ≤ accel_fraction·k_t·i_max/J·r/k_gear."""
    if not (math.isfinite(speed_fraction) and 0 < speed_fraction <= 2):
        raise ParameterError("speed_fraction", speed_fraction, "in (0, 2] (above 1 the plan "
                             "outruns the motor: for a loop whose plan waits for it, "
                             "ForceGains.plan_hold)", owner="shape_reference")
    if not (math.isfinite(accel_fraction) and 0 < accel_fraction <= 1):
        raise ParameterError("accel_fraction", accel_fraction, "in (0, 1]",
                             owner="shape_reference")
    f = np.asarray(force, dtype=float)
    fmax = float(np.max(f)) * 1.05 + 1.0
    fg = np.linspace(0.0, fmax, 4001)
    sg = loading_path(model, fg)
    s_target = np.interp(f, fg, sg)
    vmax = speed_fraction * model.max_motor_speed * model.wheel_radius / model.gear_ratio
    amax = (accel_fraction * (model.torque_constant * model.current_limit - model.motor_coulomb)
            / model.inertia * model.wheel_radius / model.gear_ratio)
    s = braking_curve_limiter(np.ascontiguousarray(s_target), float(dt), vmax, amax,
                              float(s_target[0]))
    return np.interp(s, sg, fg)


def _spring_side_plan(model: ControllerModel, static: np.ndarray, start: float
                      ) -> np.ndarray:
    """The spring-side tension F_c per tick that holds the end tension ``static`` on the
    model's static friction band (the play operator on the band's spring-side edges),
    starting at F_c = ``start``."""
    end = np.clip(static, 0.0, None)
    lo = np.clip(model.load_spring_side(end), 0.0, model.max_spring_tension)
    hi = np.clip(model.unload_spring_side(end), 0.0, model.max_spring_tension)
    return play_operator(np.ascontiguousarray(lo), np.ascontiguousarray(hi), float(start))


def build_table(model: ControllerModel, force: np.ndarray, dl_mt_ref: np.ndarray, dt: float,
                *, feedforward: bool, spring_start: float | None = None) -> SampledTable:
    """The force controller's table (n, :data:`~nseca.control.force.FORCE_TABLE`): F_ref,
    Δl_mt,ref, Δl_ff, i_ff (module docstring). ``force`` and ``dl_mt_ref`` per tick of
    period ``dt`` [s]; the table declares that period
    (:class:`~nseca.control.rates.SampledTable`), so a controller or a plant ticking at
    another period refuses it (:func:`nseca.control.rates.check_rates`).
    ``spring_start``: the spring-side tension F_c [N] the play operator starts from (the
    pulley's state at the start, e.g. what the first KSF50 reading says; None: ``force[0]``,
    as if the start were frictionless) — a start inside the stick band that the plan
    misplaces would add Δl(F_c,true) − Δl(F_c,plan) of cable to the whole move.
    """
    dt = check_period("dt", dt, "build_table")
    f = np.asarray(force, dtype=float)
    x = np.asarray(dl_mt_ref, dtype=float)
    if f.ndim != 1 or x.shape != f.shape or f.size < 1:
        raise ParameterError("force", f.shape, "1-D per-tick arrays of equal length")
    if np.any(~np.isfinite(f)) or np.any(f < 0):
        raise ParameterError("force", "negative or non-finite values",
                             "finite tensions ≥ 0 N (a cable cannot push)")
    table = np.zeros((f.size, FORCE_TABLE.size))
    table[:, T.force_ref] = f
    table[:, T.dl_mt_ref] = x
    if not feedforward:
        return SampledTable(table, dt)
    f0 = float(f[0]) if spring_start is None else float(spring_start)
    fc = _spring_side_plan(model, f, f0)
    if model.pulley_damping > 0.0 and f.size >= 3:
        # sliding at Ḟ_c the pulley damping adds D = c_p·λ·Ḟ_c to the end tension: the
        # static branch is asked for F − D (one correction: D is a small share)
        fc = _spring_side_plan(model, f - model.damping_tension(fc, np.gradient(fc, dt)),
                               f0)
    dl_ff = model.extension_for_spring_tension(fc) + f / model.cable_stiffness
    theta = model.gear_ratio * (x - dl_ff) / model.wheel_radius
    if f.size >= 3:
        om = np.gradient(theta, dt)
        al = np.gradient(om, dt)
    else:
        om = np.zeros_like(theta)
        al = np.zeros_like(theta)
    tau_load = f * model.wheel_radius / model.gear_ratio
    # the compiled friction law's own source, run by NumPy on the arrays
    tau_fric, tau_gear, _s = motor_friction.py_func(
        om, om / FRICTION_SPEED, tau_load, model.motor_viscous, model.motor_coulomb,
        1.0 / model.gear_efficiency - 1.0, FEEDFORWARD_SIGN)
    table[:, T.dl_ff] = dl_ff
    table[:, T.i_ff] = (tau_load - tau_fric - tau_gear - model.inertia * al) / model.torque_constant
    return SampledTable(table, dt)
