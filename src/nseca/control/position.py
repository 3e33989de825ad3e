"""Motor position loop over the driver's current loop (paper Fig. 7b).

The motor driver closes the current loop (it is part of the plant); this module closes
the position loop on the encoder angle θ_m with a :mod:`PID <nseca.control.pid>` and
sends the current reference.

Sign convention (see :mod:`nseca.actuator.plant`): θ_m follows Eq. 18 (positive pays
cable out) and a positive current winds the cable in (θ_m decreasing). So the current is
``i = −u + i_ff`` with u = PID(θ_ref, θ_m) computed with positive gains and i_ff a
current feedforward (e.g. the holding current F·r/(k_gear·k_t) of an expected tension).
The output is clamped to ±``current_limit`` inside the PID (anti-windup sees the clamp).

:func:`position_loop_step` / :func:`position_loop_reset` are the numba kernels, usable
inside other compiled controllers (the force loops put their θ_ref here).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from nseca.control.pid import (
    CMD,
    PID_PARAMS,
    PID_STATE,
    CompiledController,
    M,
    output_layout,
    pid_params,
    pid_reset,
    pid_update,
    table_row,
)
from nseca.errors import ParameterError
from nseca.layout import Layout

_JIT = {"cache": True, "nogil": True, "error_model": "numpy"}

#: :class:`MotorPositionController`'s parameters: its PID, whether it starts from the
#: measured current (1) or from the feedforward (0), and whether its reference is
#: relative to the angle it starts at (1) or absolute (0).
POSITION_PARAMS = Layout("PositionParams", [("pid", PID_PARAMS), "start_from_measured",
                                            "relative"])
#: Its state: one :data:`~nseca.control.pid.PID_STATE`, then the reference's offset [rad]
#: (θ_m at the start − θ_ref's first value with a relative reference, else 0).
POSITION_STATE = Layout("PositionState", [("pid", PID_STATE), "offset"])
#: Its per-tick table: θ_ref [rad], current feedforward i_ff [A].
POSITION_TABLE = Layout("PositionTable", ["theta_ref", "i_ff"])
#: Its outputs: the command, then θ_ref.
POSITION_OUTPUT = output_layout("PositionOutput", ["theta_ref"])
PM = POSITION_PARAMS.index
PS = POSITION_STATE.index
PT = POSITION_TABLE.index
PO = POSITION_OUTPUT.index


@nb.njit(**_JIT)
def position_loop_step(s, s0, p, p0, theta_ref, theta, i_ff):
    """Current command [A] of the position loop: i = −PID(θ_ref, θ) + i_ff, clamped by
    the PID's limits (a :data:`~nseca.control.pid.PID_STATE` slice at s[s0:], a
    :data:`~nseca.control.pid.PID_PARAMS` slice at p[p0:])."""
    return -pid_update(s, s0, p, p0, theta_ref, theta, -i_ff)


@nb.njit(**_JIT)
def position_loop_reset(s, s0, p, p0, theta_ref, theta, i0):
    """Bumpless start of the position loop at current ``i0`` [A]."""
    pid_reset(s, s0, p, p0, theta_ref, theta, -i0)


@nb.njit(**_JIT)
def _kernel(t, k, meas, state, params, table, out):
    row = table_row(table, k)
    theta_ref = table[row, PT.theta_ref] + state[PS.offset]
    i_ff = table[row, PT.i_ff] if table.shape[1] > PT.i_ff else 0.0
    out[CMD.current] = position_loop_step(state, PS.pid, params, PM.pid, theta_ref,
                                          meas[M.motor_angle], i_ff)
    out[CMD.enabled] = 1.0
    out[PO.theta_ref] = theta_ref


@nb.njit(**_JIT)
def _reset(t, k, meas, state, params, table):
    row = table_row(table, k)
    i_ff = table[row, PT.i_ff] if table.shape[1] > PT.i_ff else 0.0
    i0 = meas[M.motor_current] if params[PM.start_from_measured] > 0.5 else i_ff
    theta = meas[M.motor_angle]
    relative = params[PM.relative] > 0.5 and theta == theta
    state[PS.offset] = theta - table[row, PT.theta_ref] if relative else 0.0
    position_loop_reset(state, PS.pid, params, PM.pid,
                        table[row, PT.theta_ref] + state[PS.offset], theta, i0)


def gains_for_bandwidth(inertia: float, torque_constant: float, bandwidth: float, *,
                        damping: float = 0.7, integral_ratio: float = 0.1
                        ) -> tuple[float, float, float]:
    """PID gains (k_p [A/rad], k_i [A/(rad·s)], k_d [A·s/rad]) for a motor of ``inertia``
    J [kg·m²] and k_t [N·m/A], closed-loop natural frequency ``bandwidth`` [Hz] and damping
    ζ: k_p = J ω²/k_t, k_d = 2ζωJ/k_t, k_i = k_p·integral_ratio·ω."""
    for name, v in (("inertia", inertia), ("torque_constant", torque_constant),
                    ("bandwidth", bandwidth), ("damping", damping)):
        if not (math.isfinite(v) and v > 0):
            raise ParameterError(name, v, "finite and > 0", owner="gains_for_bandwidth")
    w = 2 * math.pi * bandwidth
    kp = inertia * w * w / torque_constant
    kd = 2 * damping * w * inertia / torque_constant
    return kp, kp * integral_ratio * w, kd


class MotorPositionController(CompiledController):
    """Position loop on θ_m (Fig. 7b) as a compiled controller.

    Parameters
    ----------
    kp, ki, kd:
        PID gains on the angle error [A/rad, A/(rad·s), A·s/rad].
    dt:
        control period [s].
    current_limit:
        |i| limit [A] (the PID's output clamp).
    reference:
        θ_ref [rad]: a constant or an array per control tick (held after its end).
    feedforward:
        optional current feedforward [A] per tick (or constant).
    start_from_measured_current:
        bumpless start from the measured current (else from the feedforward).
    relative:
        the reference is a motion from the angle the run starts at: θ_ref + (θ_m at the
        start − θ_ref's first value), for an encoder whose zero is wherever the board
        powered up (else θ_ref is absolute).
    **pid_options:
        ``tf``, ``antiwindup``, ``tracking_time``, ``setpoint_weight``, ``derivative_on``.
    """

    def __init__(self, kp: float, ki: float = 0.0, kd: float = 0.0, *, dt: float,
                 current_limit: float, reference: float | np.ndarray = 0.0,
                 feedforward: float | np.ndarray = 0.0,
                 start_from_measured_current: bool = True, relative: bool = False,
                 **pid_options) -> None:
        if not (math.isfinite(current_limit) and current_limit > 0):
            raise ParameterError("current_limit", current_limit, "finite and > 0 A",
                                 owner="MotorPositionController")
        pp = pid_params(kp, ki, kd, dt=dt, output_limits=(-current_limit, current_limit),
                        owner="MotorPositionController", **pid_options)
        params = POSITION_PARAMS.pack({"pid": pp,
                                       "start_from_measured": start_from_measured_current,
                                       "relative": relative},
                                      owner="MotorPositionController")
        ref = np.atleast_1d(np.asarray(reference, dtype=float))
        ff = np.atleast_1d(np.asarray(feedforward, dtype=float))
        n = max(ref.size, ff.size)
        if ref.size > 1 and ff.size > 1 and ref.size != ff.size:
            raise ParameterError("feedforward", f"{ff.size} values",
                                 f"a constant or one value per tick like reference "
                                 f"({ref.size} values)", owner="MotorPositionController")
        table = np.zeros((n, POSITION_TABLE.size))
        table[:, PT.theta_ref] = ref if ref.size == n else ref[0]
        table[:, PT.i_ff] = ff if ff.size == n else ff[0]
        if not np.all(np.isfinite(table)):
            raise ParameterError("reference", "non-finite values", "finite angles in rad",
                                 owner="MotorPositionController")
        super().__init__(_kernel, _reset, params, POSITION_STATE, dt, table,
                         output_names=POSITION_OUTPUT)
