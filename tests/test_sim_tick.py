"""The plant's one tick (nseca.actuator.stepper): the engine's compiled loop, its Python
loop and a hand-written SimulatedActuator loop give bit-identical runs; the vectors the
tick exchanges are the seam's records."""

from __future__ import annotations

import dataclasses

import numpy as np

from nseca.actuator import MassSpringLoad, Plant, SimulatedActuator
from nseca.actuator import kernels as kn
from nseca.control.force import FORCE_OUTPUT, ForceController, ForceGains
from nseca.control.model import ControllerModel
from nseca.control.position import MotorPositionController, gains_for_bandwidth
from nseca.control.reference import build_table
from nseca.control.safety import SafetyLimits, fault_info
from nseca.interface import COMMAND, MEASUREMENT, SENSOR_CHANNELS, MotorCommand, SensorSample
from nseca.sim.engine import MEAS_COLUMNS, simulate

DT = 1e-3


def _force_controller(plant: Plant, n: int, max_tension: float = 60.0) -> ForceController:
    model = ControllerModel.from_profile(plant.profile, plant.mechanism, plant.friction,
                                         spring_rate_error=0.05)
    f = np.where(np.arange(n) * DT < 0.05, 1.0, 12.0)
    table = build_table(model, f, np.zeros(n), DT, feedforward=True)
    gains = ForceGains(filter_time=0.02)
    safety = SafetyLimits.for_profile(plant.profile, plant.mechanism, max_tension=max_tension)
    return ForceController(model, table, gains, dt=DT, observer=True, safety=safety)


def _position_controller(plant: Plant, n: int) -> MotorPositionController:
    pr = plant.profile
    kp, ki, kd = gains_for_bandwidth(pr.motor_inertia_total, pr.motor.torque_constant, 30.0)
    ref = np.full(n, plant.initial_state(2.0)[kn.Y.theta])
    ref[n // 4:] -= 80.0
    return MotorPositionController(kp, ki, kd, dt=DT, current_limit=3.0, reference=ref)


def _actuator_loop(plant: Plant, controller, duration: float, seed: int, tension: float):
    """The hardware-style loop by hand: read → step → command → advance."""
    n = round(duration / DT)
    act = SimulatedActuator(plant, dt=DT, initial_tension=tension, seed=seed,
                            duration_hint=duration)
    states, samples, commands = [], [], []
    for k in range(n + 1):
        s = act.read()
        if k == 0:
            controller.reset(s)
        cmd = controller.step(s)
        act.command(cmd)
        states.append(act.state)
        samples.append(s)
        commands.append(cmd)
        if k < n:
            act.advance()
    return np.array(states), samples, commands


def _assert_same_log(a, b):
    assert a.names == b.names
    for name in a.names:
        np.testing.assert_array_equal(a[name], b[name], err_msg=name, strict=True)


def _check_three_paths(plant: Plant, make, duration: float, seed: int, tension: float):
    compiled = simulate(plant, make(), duration, initial_tension=tension, seed=seed,
                        compiled=True)
    python = simulate(plant, make(), duration, initial_tension=tension, seed=seed,
                      compiled=False)
    _assert_same_log(compiled, python)
    states, samples, commands = _actuator_loop(plant, make(), duration, seed, tension)
    for q, name in enumerate(kn.PLANT_STATE.names):
        np.testing.assert_array_equal(compiled[name], states[:, q], err_msg=name)
    for name, column in zip(SENSOR_CHANNELS.fields, MEAS_COLUMNS, strict=True):
        np.testing.assert_array_equal(compiled[column],
                                      [getattr(s, name) for s in samples], err_msg=column)
    np.testing.assert_array_equal(compiled["t"], [s.t for s in samples])
    np.testing.assert_array_equal(compiled["cmd_current"], [c.current for c in commands])
    np.testing.assert_array_equal(compiled["cmd_enabled"],
                                  [1.0 if c.enabled else 0.0 for c in commands])
    return compiled


def test_engine_python_loop_and_actuator_are_bit_identical_force_controller():
    plant = Plant()
    log = _check_three_paths(plant, lambda: _force_controller(plant, 301), 0.3, 5, 1.0)
    assert np.ptp(log["tension"]) > 5.0  # the step happened


def test_bit_identical_through_a_release():
    # a low tension limit trips the supervisor: the driver is released (enabled = 0) mid-run
    plant = Plant()
    log = _check_three_paths(plant, lambda: _force_controller(plant, 201, max_tension=6.0),
                             0.2, 1, 1.0)
    codes = log[f"ctrl_{FORCE_OUTPUT.fields[-1]}"]
    assert fault_info(codes[-1])["safe_state"] == "release"
    assert log["cmd_enabled"][0] == 1.0 and log["cmd_enabled"][-1] == 0.0


def test_bit_identical_with_a_dynamic_load():
    plant = Plant(load=MassSpringLoad(mass=0.2, stiffness=200.0, damping=2.0))
    _check_three_paths(plant, lambda: _position_controller(plant, 201), 0.2, 3, 2.0)


def test_the_tick_exchanges_the_seams_records():
    fields = [f.name for f in dataclasses.fields(SensorSample)]
    assert list(MEASUREMENT.fields) == fields
    assert list(MEASUREMENT.fields[MEASUREMENT.start_of(SENSOR_CHANNELS):]) == \
        list(SENSOR_CHANNELS.fields)
    assert list(COMMAND.fields) == [f.name for f in dataclasses.fields(MotorCommand)]
    # the sensor delays and the history follow the sensor channels
    assert len(Plant().sensor_delays) == SENSOR_CHANNELS.size
    # the plant's state names are the RunLog's columns
    log = simulate(Plant(), _position_controller(Plant(), 11), 0.01)
    assert set(kn.PLANT_STATE.names) <= set(log.names)
