"""Discrete PID (nseca.control.pid): each property checked numerically against a
closed-form expectation, plus the compiled-controller mechanism and the position loop."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nseca.control.pid import PID, CompiledController
from nseca.control.position import MotorPositionController, gains_for_bandwidth
from nseca.errors import ParameterError
from nseca.interface import Controller, SensorSample


def test_pi_matches_closed_form_sum():
    # Unsaturated PI on a constant error e: u_n = kp·e + ki·T·e·n exactly (forward Euler).
    pid = PID(kp=2.0, ki=5.0, dt=0.01, antiwindup="none")
    u = [pid.update(1.0, 0.25) for _ in range(50)]
    expected = [2.0 * 0.75 + 5.0 * 0.01 * 0.75 * n for n in range(50)]
    np.testing.assert_allclose(u, expected, rtol=0, atol=1e-13)  # rounding only


def test_filtered_derivative_is_first_order_lag_of_the_slope():
    # Measurement ramp y = r·t: the derivative term tends to −kd·r with the filter's
    # discrete pole a = Tf/(Tf+T): D_n = −kd·r·(1 − a^n) (first sample has no slope).
    kd, tf, dt, rate = 0.5, 0.02, 0.001, 3.0
    pid = PID(kp=0.0, kd=kd, dt=dt, tf=tf)
    a = tf / (tf + dt)
    out = np.array([pid.update(0.0, rate * n * dt) for n in range(200)])
    n = np.arange(200)
    expected = -kd * rate * (1 - a ** n)
    np.testing.assert_allclose(out, expected, rtol=0, atol=1e-12)
    # and it is filtered: a one-sample measurement spike moves D by at most kd·(1−a)·Δy/T
    pid2 = PID(kp=0.0, kd=kd, dt=dt, tf=tf)
    pid2.update(0.0, 0.0)
    spike = pid2.update(0.0, 1e-3)
    assert abs(spike) == pytest.approx(kd * (1 - a) * 1e-3 / dt, rel=1e-12)


def test_output_limits_are_respected():
    pid = PID(kp=100.0, ki=10.0, dt=0.01, output_limits=(-1.0, 2.0))
    for r in (10.0, -10.0, 0.5):
        for _ in range(20):
            u = pid.update(r, 0.0)
            assert -1.0 <= u <= 2.0


@pytest.mark.parametrize("mode", ["backcalc", "clamp"])
def test_antiwindup_limits_integral_and_recovers_fast(mode):
    # Saturate for 2 s with a large error, then reverse the error: with anti-windup the
    # output leaves the upper limit within a few periods; without, the integral has
    # wound up to ki·e·t ≈ 2·1·2 = 4 and takes ~ hundreds of periods to unwind.
    def run(aw):
        pid = PID(kp=0.5, ki=2.0, dt=0.01, output_limits=(-1.0, 1.0), antiwindup=aw)
        for _ in range(200):
            pid.update(1.0, 0.0)
        wound = pid.integral
        for n in range(1000):
            if pid.update(-0.2, 0.0) < 1.0:
                return n, wound
        return 1000, wound

    n_aw, wound_aw = run(mode)
    n_none, wound_none = run("none")
    assert wound_none == pytest.approx(2.0 * 1.0 * 0.01 * 200, rel=1e-12)  # ki·e·T·n
    assert wound_aw < 1.0  # kept near the limit (u_max − kp·e = 0.5 ± one period)
    assert n_aw <= 2
    assert n_none > 100


def test_bumpless_gain_change():
    pid = PID(kp=1.0, ki=2.0, kd=0.05, dt=0.001, tf=0.01)
    for n in range(100):
        u_before = pid.update(1.0, 0.3 + 0.001 * n)
    pid.set_gains(kp=3.0, kd=0.2, ki=4.0)
    u_after = pid.update(1.0, 0.3 + 0.001 * 100)
    # without bumpless transfer the output would jump by Δkp·e ≈ 2·0.6 = 1.2
    # continuity: the next output differs only by one period of integration and slope
    assert abs(u_after - u_before) < 0.01
    assert pid.kp == 3.0 and pid.ki == 4.0 and pid.kd == 0.2


def test_bumpless_start():
    pid = PID(kp=2.0, ki=1.0, dt=0.01, output_limits=(-5, 5))
    pid.reset(setpoint=1.0, measurement=0.2, output=0.7)
    assert pid.update(1.0, 0.2) == pytest.approx(0.7, abs=1e-12)


@settings(deadline=None, max_examples=30)
@given(kp=st.floats(0, 10), ki=st.floats(0, 10), e=st.floats(-5, 5))
def test_unsaturated_backcalc_equals_plain_pi(kp, ki, e):
    # Inside the limits anti-windup must not change anything.
    a = PID(kp=kp, ki=ki, dt=0.01, antiwindup="backcalc", output_limits=(-1e9, 1e9))
    b = PID(kp=kp, ki=ki, dt=0.01, antiwindup="none")
    for _ in range(10):
        assert a.update(e, 0.0) == b.update(e, 0.0)


@pytest.mark.parametrize(("kwargs", "field"), [
    ({"kp": -1.0, "dt": 0.01}, "kp"),
    ({"kp": 1.0, "dt": 0.0}, "dt"),
    ({"kp": 1.0, "dt": 0.01, "output_limits": (1.0, -1.0)}, "output_limits"),
    ({"kp": 1.0, "dt": 0.01, "antiwindup": "magic"}, "antiwindup"),
    ({"kp": 1.0, "ki": math.nan, "dt": 0.01}, "ki"),
])
def test_bad_pid_inputs(kwargs, field):
    with pytest.raises(ParameterError, match=field):
        PID(**kwargs)


def test_position_controller_is_a_compiled_controller_with_sign_convention():
    # θ_ref above θ: the motor must pay cable out (θ up) → negative current (a positive
    # current winds the cable in); kp·error·(−1) on the first sample, no derivative kick.
    c = MotorPositionController(0.2, 0.0, 0.001, dt=0.001, current_limit=3.0, reference=10.0,
                                start_from_measured_current=False)
    assert isinstance(c, Controller) and isinstance(c, CompiledController)
    s = SensorSample(t=0.0, spring_deflection=0.0, motor_angle=0.0, motor_current=0.0)
    c.reset(s)
    cmd = c.step(s)
    assert cmd.enabled
    # bumpless start at 0 A absorbs P into I, so the first output is 0; then
    # the integral is the only change: next step at θ = 0 keeps 0 (ki = 0)
    assert cmd.current == pytest.approx(0.0, abs=1e-15)
    c2 = MotorPositionController(0.2, 0.0, 0.0, dt=0.001, current_limit=1.0, reference=10.0)
    c2.state[:] = 0.0
    cmd2 = c2.step(s)  # no reset: plain P on a 10 rad error → −2 A, clamped to −1 A
    assert cmd2.current == -1.0
    assert c2.last_diagnostics() == (10.0,)


def test_relative_position_reference_is_a_motion_from_the_start_angle():
    # An incremental encoder's zero is wherever the board powered up: a relative
    # reference [0, 0.1, 0.2, ...] started at θ_m = 5 rad tracks 5, 5.1, 5.2, ... and
    # commands exactly what the absolute reference [5, 5.1, ...] does from that start.
    ref = 0.1 * np.arange(20)
    rel = MotorPositionController(0.2, 1.0, 0.001, dt=0.001, current_limit=3.0,
                                  reference=ref, relative=True)
    ab = MotorPositionController(0.2, 1.0, 0.001, dt=0.001, current_limit=3.0,
                                 reference=ref + 5.0)
    s = SensorSample(t=0.0, spring_deflection=0.0, motor_angle=5.0, motor_current=0.0)
    rel.reset(s)
    ab.reset(s)
    for k in range(20):
        s = SensorSample(t=k * 0.001, spring_deflection=0.0, motor_angle=5.0 + 0.05 * k,
                         motor_current=0.0)
        assert rel.step(s).current == ab.step(s).current
        assert rel.last_diagnostics() == pytest.approx((5.0 + 0.1 * k,), abs=1e-12)
    # absolute by default: the same start gives the reference itself
    absolute = MotorPositionController(0.2, dt=0.001, current_limit=3.0, reference=ref)
    s = SensorSample(t=0.0, spring_deflection=0.0, motor_angle=5.0, motor_current=0.0)
    absolute.reset(s)
    absolute.step(s)
    assert absolute.last_diagnostics() == (0.0,)


def test_gains_for_bandwidth_give_the_requested_closed_loop():
    # For a pure inertia J with PD (kp, kd): s² + kd·kt/J·s + kp·kt/J → ωn, ζ.
    j, kt = 1.4e-7, 0.0215
    kp, _, kd = gains_for_bandwidth(j, kt, 30.0, damping=0.7)
    wn = math.sqrt(kp * kt / j)
    zeta = kd * kt / j / (2 * wn)
    assert wn == pytest.approx(2 * math.pi * 30.0, rel=1e-12)
    assert zeta == pytest.approx(0.7, rel=1e-12)


def test_position_controller_rejects_mismatched_tables():
    # A per-tick reference and a per-tick feedforward of different lengths would be
    # silently replaced by their first value: refused, naming both lengths.
    with pytest.raises(ParameterError) as exc:
        MotorPositionController(0.2, dt=0.001, current_limit=3.0, reference=np.zeros(10),
                                feedforward=np.zeros(9))
    assert "feedforward" in str(exc.value) and "10 values" in str(exc.value)
    c = MotorPositionController(0.2, dt=0.001, current_limit=3.0, reference=np.arange(4.0),
                                feedforward=0.5)
    np.testing.assert_array_equal(c.table, [[0, 0.5], [1, 0.5], [2, 0.5], [3, 0.5]])
