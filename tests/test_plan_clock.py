"""The force controller's plan clock (ForceGains.plan_hold) and the position loop's
current tracking (ForceGains.current_track), on constructed sensor samples."""

from __future__ import annotations

import numpy as np

from nseca.control.force import ForceController, ForceGains, S
from nseca.control.model import ControllerModel
from nseca.control.reference import build_table, isometric_length_reference
from nseca.interface import SensorSample
from nseca.mechanism import PulleyFriction, TriangularSpringMechanism

MECH = TriangularSpringMechanism.paper_group7()
MODEL = ControllerModel(mechanism=MECH, friction=PulleyFriction.paper())
#: No force PI: θ_ref is the feedforward's alone (the constructed samples keep the spring
#: still, which a force loop would read as a tension it must correct).
GAINS = ForceGains(kp=0.0, ki=0.0, pos_kp=0.411, pos_ki=10.3, pos_kd=2.29e-3,
                   filter_time=0.02, plan_hold=0.3, current_track=0.2)


def _controller(gains: ForceGains, n: int = 400) -> ForceController:
    force = 1.0 + 4.0 * np.arange(n) * 1e-3  # a 4 N/s ramp: ≈ 0.1 rad of motor per tick
    table = build_table(MODEL, force, isometric_length_reference(n), 1e-3, feedforward=True)
    return ForceController(MODEL, table, gains, dt=1e-3, observer=True)


def _run(ctl: ForceController, theta_of, current_of, n: int) -> tuple[np.ndarray, ...]:
    d0 = MECH.b - float(MECH.xi_from_tension(1.0))
    plan = np.zeros(n)
    theta_ref = np.zeros(n)
    cmd = np.zeros(n)
    theta = 0.0
    for k in range(n):
        s = SensorSample(k * 1e-3, d0, theta, current_of(k, cmd[k - 1] if k else 0.0))
        if k == 0:
            ctl.reset(s)
        c = ctl.step(s)
        plan[k] = ctl.state[S.plan_k]
        theta_ref[k] = ctl.last_diagnostics()[2]
        cmd[k] = c.current
        theta = theta_of(k, theta_ref[k])
    return plan, theta_ref, cmd


def test_the_plan_clock_keeps_real_time_for_a_motor_that_follows():
    ctl = _controller(GAINS)
    plan, _ref, _cmd = _run(ctl, lambda k, ref: ref, lambda k, i: i, 300)
    np.testing.assert_allclose(np.diff(plan), 1.0)


def test_the_plan_waits_for_a_motor_that_cannot_follow():
    # a stalled motor: the lag grows until the clock stops at twice the hold
    ctl = _controller(GAINS)
    plan, ref, _cmd = _run(ctl, lambda k, ref: 0.0, lambda k, i: i, 300)
    assert np.all(np.diff(plan) >= 0.0) and np.all(np.diff(plan) <= 1.0 + 1e-12)
    stopped = np.flatnonzero(np.diff(plan) == 0.0)
    assert stopped.size > 100  # it stopped and stays stopped
    lag = np.abs(ref[stopped[0]:])  # θ = 0: the lag is |θ_ref|
    assert np.max(lag) <= 2 * GAINS.plan_hold + 0.05
    # without the clock the reference runs on with the table (the whole ramp's angle)
    free = _controller(GAINS.replace(plan_hold=0.0))
    _p, ref0, _c = _run(free, lambda k, ref: 0.0, lambda k, i: i, 300)
    assert np.max(np.abs(ref0)) > 10 * 2 * GAINS.plan_hold


def test_the_position_integral_tracks_the_current_the_driver_realizes():
    # a driver at its voltage limit delivers 0.05 A whatever is asked: with current
    # tracking the command stays within 0.2 A of it plus the P and D terms of a bounded
    # lag; without it the integral winds up and the command runs to the current limit
    def saturated(k, i):
        return 0.05

    ctl = _controller(GAINS)
    _p, _r, cmd = _run(ctl, lambda k, ref: 0.0, saturated, 300)
    assert np.max(np.abs(cmd[100:])) < 0.05 + 0.2 + GAINS.pos_kp * 2 * GAINS.plan_hold + 0.1
    wound = _controller(GAINS.replace(current_track=0.0))
    _p, _r, cmd0 = _run(wound, lambda k, ref: 0.0, saturated, 300)
    assert np.max(np.abs(cmd0)) > 2 * np.max(np.abs(cmd[100:]))
