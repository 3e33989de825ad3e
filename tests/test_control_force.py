"""The cascaded force controller: its model's maps, references, and the seam (it sees
only SensorSample; the compiled and the Python/hardware paths agree bit for bit)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from nseca.actuator import HardwareProfile
from nseca.control.force import FORCE_OUTPUT, FORCE_STATE, ForceController, ForceGains
from nseca.control.kernels import braking_curve_limiter, interp_uniform, play_operator
from nseca.control.model import ControllerModel
from nseca.control.pid import PID_STATE
from nseca.control.reference import build_table, loading_path, shape_reference
from nseca.errors import ParameterError
from nseca.interface import MotorCommand, SensorSample
from nseca.mechanism import PulleyFriction, TriangularSpringMechanism
from nseca.sim.engine import simulate
from nseca.sim.experiments.setup import ExperimentSetup, command_series

PROFILE = HardwareProfile.default()
MECH = TriangularSpringMechanism.paper_group7()


PAPER_FIT = PulleyFriction.paper()


def model(err=0.05, friction=PAPER_FIT):
    return ControllerModel.from_profile(PROFILE, MECH, friction, spring_rate_error=err)


def test_model_spring_rate_error_and_nominal_constants():
    m = model(0.05)
    assert m.mechanism.k == pytest.approx(1.05 * MECH.k, rel=1e-15)
    assert (m.mechanism.a, m.mechanism.b, m.mechanism.c) == (MECH.a, MECH.b, MECH.c)
    assert m.inertia == PROFILE.motor_inertia_total
    # holding current F·r/(k_gear·k_t), closed form
    assert float(m.holding_current(20.0)) == pytest.approx(20 * 0.003 / (100 * 0.0215))


@settings(deadline=None, max_examples=30)
@given(f=st.floats(0.0, 150.0))
def test_branches_are_inverse_pairs(f):
    # loading: Eq. 21 is the exact inverse of Eq. 19–20 (PulleyFriction, ≤ 1e-9 N);
    # unloading: inverse by interpolation on an 8193-point grid (≤ 1e-4 N)
    m = model()
    assert float(m.end_tension_loading(m.load_spring_side(f))) == pytest.approx(f, abs=1e-9)
    assert float(m.end_tension_unloading(m.unload_spring_side(f))) == pytest.approx(f, abs=1e-4)
    # the stick band contains the spring-side tension
    fc = float(m.load_spring_side(f))
    assert float(m.end_tension_unloading(fc)) <= fc + 1e-9 <= float(
        m.end_tension_loading(fc)) + 2e-9


def test_interp_uniform_matches_numpy():
    x = np.linspace(0, 10, 101)
    table = np.sin(x)
    for q in (0.0, 0.37, 5.55, 9.99, 10.0):
        assert interp_uniform(table, 0, 101, 10.0, q) == pytest.approx(np.interp(q, x, table),
                                                                       abs=1e-15)


@settings(deadline=None, max_examples=30)
@given(st.lists(st.floats(-5, 5), min_size=2, max_size=60), st.floats(0.0, 3.0))
def test_play_operator_is_the_clip_recursion(vals, width):
    lo = np.array(vals) - width
    hi = np.array(vals) + width
    y = play_operator(lo, hi, 0.0)
    prev = 0.0
    for k in range(len(vals)):
        prev = min(max(prev, lo[k]), hi[k])
        assert y[k] == prev


@settings(deadline=None, max_examples=20)
@given(target=st.floats(-0.05, 0.05), vmax=st.floats(0.001, 0.05), amax=st.floats(0.1, 20))
def test_braking_curve_never_overshoots_and_respects_limits(target, vmax, amax):
    dt = 1e-3
    tgt = np.full(3000, target)
    s = braking_curve_limiter(tgt, dt, vmax, amax, 0.0)
    v = np.diff(np.concatenate([[0.0], s])) / dt
    # speed within vmax (+ rounding), no crossing of the target, converges exactly
    assert np.max(np.abs(v)) <= vmax * (1 + 1e-9) + 1e-12
    if target >= 0:
        assert np.max(s) <= target + 1e-15
    else:
        assert np.min(s) >= target - 1e-15
    if abs(target) / vmax + vmax / amax < 2.5:
        assert s[-1] == pytest.approx(target, abs=1e-12)


def test_shaped_step_follows_the_motor_speed_and_ends_at_the_command():
    m = model()
    dt = 1e-3
    t = np.arange(1500) * dt
    f = np.where(t >= 0.1, 20.0, 0.6)
    shaped = shape_reference(m, f, dt, speed_fraction=0.9, accel_fraction=0.05)
    assert shaped[-1] == pytest.approx(20.0, abs=1e-9)
    assert np.all(np.diff(shaped) >= -1e-9) and np.max(shaped) <= 20.0 + 1e-9
    # cable speed along the loading path ≤ 0.9·no-load speed·r/k_gear (1 %: the shaping
    # maps cable travel back to tension by linear interpolation on a 4001-point grid)
    s = loading_path(m, shaped)
    vmax = 0.9 * m.max_motor_speed * m.wheel_radius / m.gear_ratio
    assert np.max(np.diff(s)) / dt <= vmax * 1.01


def test_table_feedforward_follows_the_stick_band():
    m = model()
    # a static start is the frictionless equilibrium (F_c = F, as Plant.initial_state);
    # after a rising ramp the spring side is on the loading branch (Eq. 19–20), and the
    # feedforward is Δl_ff = Δl(ξ(F_c)) + F/k_c (Eq. 14, 18), i_ff the holding current
    f = np.concatenate([np.full(50, 0.6), np.linspace(0.6, 20.0, 400), np.full(100, 20.0)])
    tab = build_table(m, f, np.zeros(f.size), 1e-3, feedforward=True)

    def dl(fc):
        return float(MECH.extension(m.mechanism.xi_from_tension(fc)))

    assert tab[0, 2] == pytest.approx(dl(0.6) + 0.6 / 3e4, rel=1e-9)
    fc = float(m.load_spring_side(20.0))
    assert tab[-1, 2] == pytest.approx(dl(fc) + 20.0 / 3e4, rel=1e-9)
    assert tab[-20, 3] == pytest.approx(float(m.holding_current(20.0)), rel=1e-9)
    paper = build_table(m, f, np.zeros(f.size), 1e-3, feedforward=False)
    assert np.all(paper[:, 2:] == 0.0)
    with pytest.raises(ParameterError, match="force"):
        build_table(m, -f, np.zeros(f.size), 1e-3, feedforward=True)


def test_gains_validation_names_the_field():
    with pytest.raises(ParameterError, match="ki"):
        ForceGains(ki=-1.0)
    with pytest.raises(ParameterError, match="table"):
        ForceController(model(), np.zeros((10, 3)), ForceGains(), dt=1e-3)


@pytest.mark.parametrize("config", ["paper", "improved"])
def test_compiled_and_python_paths_are_identical(config):
    # the same kernel runs in the compiled loop and through Controller.step (the hardware
    # path): the logs must agree exactly
    s = ExperimentSetup()
    _, f = command_series(0.6, s.dt, 0.1, 0.6, 10.0)
    a = simulate(s.plant(), s.controller(config, f), 0.6, initial_tension=0.6, seed=3)
    b = simulate(s.plant(), s.controller(config, f), 0.6, initial_tension=0.6, seed=3,
                 compiled=False)
    for col in ("cmd_current", "ctrl_force_est", "tension", "theta"):
        np.testing.assert_array_equal(a[col], b[col])


class ReplayActuator:
    """A stand-in hardware backend: it only has the recorded sensor samples."""

    def __init__(self, log):
        self.rows = np.column_stack([log.t, log["meas_spring_deflection"],
                                     log["meas_motor_angle"], log["meas_motor_current"],
                                     log["meas_tension"]])
        self.k = 0
        self.commands: list[MotorCommand] = []

    def read(self) -> SensorSample:
        return SensorSample(*(float(x) for x in self.rows[self.k]))

    def command(self, cmd: MotorCommand) -> None:
        self.commands.append(cmd)

    def time(self) -> float:
        return float(self.rows[self.k, 0])


@pytest.mark.parametrize("config", ["paper", "improved"])
def test_controller_sees_only_sensor_samples(config):
    # Replaying the recorded SensorSamples (and nothing else) through a fresh controller
    # object reproduces every command of the simulated run: the controller reads no
    # plant state. Also: blanking the tension sensor (NaN) changes nothing — it is never
    # in the loop.
    s = ExperimentSetup()
    _, f = command_series(0.5, s.dt, 0.1, 0.6, 15.0)
    log = simulate(s.plant(), s.controller(config, f), 0.5, initial_tension=0.6, seed=1)
    act = ReplayActuator(log)
    act.rows[:, 4] = math.nan
    ctl = s.controller(config, f)
    ctl.reset(act.read())
    for k in range(len(log)):
        act.k = k
        act.command(ctl.step(act.read()))
    np.testing.assert_array_equal([c.current for c in act.commands], log["cmd_current"])


def test_bumpless_force_gain_change():
    # hardware path: change the force PID's gains mid-run; the passive-displacement
    # reference (PID output) must not jump (< 1 µm, vs ≈ 15 µm per tick of normal motion)
    s = ExperimentSetup()
    _, f = command_series(0.4, s.dt, 0.05, 0.6, 10.0)
    log = simulate(s.plant(), s.controller("paper", f), 0.4, initial_tension=0.6, seed=2)
    ctl = s.controller("paper", f)
    rows = np.column_stack([log.t, log["meas_spring_deflection"], log["meas_motor_angle"],
                            log["meas_motor_current"], log["meas_tension"]])
    ctl.reset(SensorSample(*rows[0]))
    out = []
    integral = FORCE_STATE.index.force_pid + PID_STATE.index.integral  # the force PID's I
    for k in range(len(log)):
        if k == 200:
            before = float(ctl.state[integral])
            ctl.set_force_gains(4 * ctl.gains.kp, 0.5 * ctl.gains.ki)
            assert float(ctl.state[integral]) != before
        ctl.step(SensorSample(*rows[k]))
        out.append(float(ctl.out[FORCE_OUTPUT.index.dl_ref]))
    jump = abs(out[200] - out[199])
    typical = np.median(np.abs(np.diff(out[150:199])))
    assert jump < max(1e-6, 5 * typical)
