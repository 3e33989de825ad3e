"""Tracking anti-windup of the force loop (issue 12 item 1): the force PI's integral is
held within ``tracking_margin`` of the passive displacement the inner loop realizes
(Δl_real = Δl_mt,ref − r·θ_m/k_gear, Eq. 18 on the encoder) while the motor cannot
follow; with the margin 0 the controller is the one of before, bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nseca.actuator import HardwareProfile
from nseca.control.force import FORCE_STATE, ForceController, ForceGains
from nseca.control.model import ControllerModel
from nseca.control.pid import PID, PID_STATE, pid_track
from nseca.errors import ParameterError
from nseca.interface import SensorSample
from nseca.mechanism import PulleyFriction
from nseca.sim.engine import simulate
from nseca.sim.experiments.gains import PAPER_GAINS
from nseca.sim.experiments.setup import ExperimentSetup, command_series

LIMIT = 0.3  # A: a driver current limit low enough that a 0.6 → 20 N step saturates it
DURATION, T_CMD = 0.8, 0.05
GAINS = PAPER_GAINS.replace(kp=2e-4, ki=1.2e-2)
INTEGRAL = FORCE_STATE.index.force_pid + PID_STATE.index.integral


@pytest.fixture(scope="module")
def weak():
    """The default setup with the low current limit and its nominal controller model
    (the paper's friction fit; no identification needed), and a 0.6 → 20 N command."""
    setup = ExperimentSetup(profile=HardwareProfile.default().replace(
        **{"driver.current_limit": LIMIT}))
    model = ControllerModel.from_profile(setup.profile, setup.mechanism,
                                         PulleyFriction.paper(), spring_rate_error=0.05)
    _, f = command_series(DURATION, setup.dt, T_CMD, 0.6, 20.0)
    return setup, model, f


def replay(setup, model, f, gains):
    """Simulate, then replay the recorded samples through a fresh controller (the
    compiled and the Python paths agree bit for bit) to read the force integral I per
    tick. Returns the log, I [m] and Δl_real [m]."""
    log = simulate(setup.plant(), setup.controller("paper", f, model=model, gains=gains),
                   DURATION, initial_tension=0.6, seed=1)
    ctl = setup.controller("paper", f, model=model, gains=gains)
    rows = np.column_stack([log.t, log["meas_spring_deflection"], log["meas_motor_angle"],
                            log["meas_motor_current"], log["meas_tension"]])
    ctl.reset(SensorSample(*rows[0]))
    integral, current = [], []
    for k in range(len(log)):
        current.append(ctl.step(SensorSample(*rows[k])).current)
        integral.append(float(ctl.state[INTEGRAL]))
    np.testing.assert_array_equal(current, log["cmd_current"])
    # fixed end: Δl_mt,ref = 0
    real = -model.wheel_radius * log["meas_motor_angle"] / model.gear_ratio
    return log, np.array(integral), real


@pytest.mark.parametrize("margin", [5e-4, 1e-3, 2e-3])
def test_integral_tracks_the_realized_displacement_while_saturated(weak, margin):
    setup, model, f = weak
    log_on, i_on, real_on = replay(setup, model, f, GAINS.replace(tracking_margin=margin))
    log_off, i_off, real_off = replay(setup, model, f, GAINS)
    # the saturated phase: from the command, the driver's current at its limit (both runs
    # saturate the same way at first: the P term alone asks for mm of Δl at once)
    k0 = round(T_CMD / setup.dt)
    sat = np.abs(log_on["cmd_current"][k0:]) >= 0.999 * LIMIT
    n = int(np.argmin(sat)) if not sat.all() else sat.size
    assert n * setup.dt > 0.2  # a long saturation, not a blip
    sel = slice(k0, k0 + n)
    assert np.all(np.abs(log_off["cmd_current"][sel]) >= 0.999 * LIMIT)
    windup_on = i_on[sel] - real_on[sel]
    windup_off = i_off[sel] - real_off[sel]
    # on: the integral stays within the margin of Δl_real (with T_t = T_i it settles at
    # Δl_real + m − T_t·dΔl_real/dt, i.e. below the window's top)
    assert np.max(np.abs(windup_on)) <= margin + 1e-7
    # off: it integrates the whole force error, tens of mm beyond what the motor realized
    assert np.max(windup_off) > 10 * margin
    assert np.max(windup_off) > 0.01


def test_reset_is_bumpless_and_unchanged(weak):
    # force_reset does not look at the margin: the same state after reset, the same first
    # command (the tracking acts on the integral after the output is computed)
    setup, model, f = weak
    s0 = SensorSample(0.0, 2.8e-4, -17.97, 0.0, 0.6)
    states = []
    for g in (GAINS, GAINS.replace(tracking_margin=1e-3)):
        ctl = setup.controller("paper", f, model=model, gains=g)
        ctl.reset(s0)
        states.append(ctl.state.copy())
        states.append(np.array([ctl.step(s0).current]))
    np.testing.assert_array_equal(states[0], states[2])
    np.testing.assert_array_equal(states[1], states[3])


def test_margin_zero_is_bit_identical(weak):
    # tracking_margin = 0 (explicit), the default gains, the default T_t given explicitly
    # (T_i = k_p/k_i for a PI), and a margin so wide the window never binds all give the
    # same log bit for bit — on the default plant and on the saturating one
    setup, model, f = weak
    default = ExperimentSetup()
    dmodel = ControllerModel.from_profile(default.profile, default.mechanism,
                                          PulleyFriction.paper(), spring_rate_error=0.05)
    for s, m in ((setup, model), (default, dmodel)):
        logs = [simulate(s.plant(), s.controller("paper", f, model=m, gains=g), DURATION,
                         initial_tension=0.6, seed=1)
                for g in (GAINS, GAINS.replace(tracking_margin=0.0),
                          GAINS.replace(tracking_time=GAINS.kp / GAINS.ki),
                          GAINS.replace(tracking_margin=1.0))]
        for other in logs[1:]:
            for col in ("cmd_current", "ctrl_dl_ref", "ctrl_force_est", "tension"):
                np.testing.assert_array_equal(other[col], logs[0][col])
    # a binding margin does change it (the comparison above is not vacuous)
    ref = simulate(setup.plant(), setup.controller("paper", f, model=model, gains=GAINS),
                   DURATION, initial_tension=0.6, seed=1)
    on = simulate(setup.plant(), setup.controller(
        "paper", f, model=model, gains=GAINS.replace(tracking_margin=1e-3)), DURATION,
        initial_tension=0.6, seed=1)
    assert not np.array_equal(on["ctrl_dl_ref"], ref["ctrl_dl_ref"])


def test_pid_track_back_calculates_by_the_excess():
    pid = PID(kp=2.0, ki=4.0, dt=0.01, tracking_time=0.05)
    u = pid.update(1.0, 0.0)  # u = 2 (P) + 0 (I before this period)
    i0 = pid.integral
    assert pid_track(pid.state, 0, pid.params, 0, u - 1.0, u + 1.0) == 0.0  # inside
    assert pid.integral == i0
    du = pid_track(pid.state, 0, pid.params, 0, 0.0, 0.5)
    assert du == pytest.approx(0.5 - u)
    assert pid.integral == pytest.approx(i0 + 0.01 / 0.05 * (0.5 - u))


@pytest.mark.parametrize("field, value", [("tracking_margin", -1e-3),
                                          ("tracking_margin", math.inf),
                                          ("tracking_time", -0.1),
                                          ("tracking_time", math.nan)])
def test_gains_validated(field, value):
    with pytest.raises(ParameterError, match=field):
        ForceGains(**{field: value})


def test_tracking_time_below_the_period_refused(weak):
    setup, model, f = weak
    with pytest.raises(ParameterError, match="tracking_time"):
        ForceController(model, setup.controller("paper", f, model=model).table,
                        GAINS.replace(tracking_time=0.1 * setup.dt), dt=setup.dt)
