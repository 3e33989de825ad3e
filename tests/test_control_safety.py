"""Safety supervisor: each injected fault ends in its defined safe state with the right
reason, for both controller configurations, and nothing raises inside the loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nseca.actuator import ExternalForce, HardwareProfile, PrescribedEnd
from nseca.control.force import FORCE_OUTPUT, fault_summary
from nseca.control.safety import FAULTS, SafetyLimits, fault_info
from nseca.errors import ParameterError
from nseca.interface import SensorSample
from nseca.sim.engine import simulate
from nseca.sim.experiments.faults import SensorFault
from nseca.sim.experiments.setup import ExperimentSetup, command_series

SETUP = ExperimentSetup()
CONFIGS = ("paper", "improved")


def step_command(duration=1.5):
    return command_series(duration, SETUP.dt, 0.17, 0.6, 20.0)[1]


def check(log, name, state, t_after=0.0):
    """The first fault is ``name``; the driver is released (or held still) from then on."""
    fs = fault_summary(log)
    assert fs["fault"] == name, fs
    assert fs["safe_state"] == state and fs["reason"] == FAULTS[fs["code"]][2]
    assert fs["time"] >= t_after
    after = log.t >= fs["time"] + 0.05
    if state == "release":
        # released: driver disabled, zero current reference
        assert np.all(log["cmd_enabled"][log.t >= fs["time"]] == 0.0)
        assert np.all(log["i_ref"][log.t >= fs["time"]] == 0.0)
    else:
        # held: driver on, the motor braked from up to full speed to < 5 % of the no-load
        # speed (55 rad/s) within 0.2 s and returning to the latched angle
        assert np.all(log["cmd_enabled"][after] == 1.0)
        assert np.max(np.abs(log["omega"][log.t >= fs["time"] + 0.2])) < 55.0
        assert abs(log["omega"][-1]) < 5.0
    assert np.all(log["ctrl_fault"][log.t >= fs["time"]] == fs["code"])
    return fs


@pytest.mark.parametrize("config", CONFIGS)
def test_no_fault_in_a_normal_step(config):
    log = simulate(SETUP.plant(), SETUP.controller(config, step_command()), 1.5,
                   initial_tension=0.6)
    assert fault_summary(log)["fault"] == "ok"


@pytest.mark.parametrize("config", CONFIGS)
def test_spring_sensor_unplugged_releases(config):
    ctl = SensorFault(SETUP.controller(config, step_command()), "spring_deflection",
                      "unplugged", at=0.5)
    log = simulate(SETUP.plant(), ctl, 1.5, initial_tension=0.6)
    fs = check(log, "spring_sensor_range", "release", 0.5)
    assert fs["time"] == pytest.approx(0.5)  # detected on the first NaN sample


@pytest.mark.parametrize("config", CONFIGS)
def test_spring_sensor_stuck_releases(config):
    ctl = SensorFault(SETUP.controller(config, step_command()), "spring_deflection", "stuck",
                      at=0.3)
    log = simulate(SETUP.plant(), ctl, 1.5, initial_tension=0.6)
    fs = check(log, "spring_sensor_stuck", "release", 0.3)
    # 2 mm of cable at ≤ 33 mm/s: detected within ≈ 0.1 s
    assert fs["time"] < 0.45


@pytest.mark.parametrize("config", CONFIGS)
def test_current_sensor_unplugged_releases(config):
    ctl = SensorFault(SETUP.controller(config, step_command()), "motor_current", "unplugged",
                      at=0.5)
    log = simulate(SETUP.plant(), ctl, 1.0, initial_tension=0.6)
    check(log, "current_sensor_range", "release", 0.5)


@pytest.mark.parametrize("config", CONFIGS)
def test_over_tension_releases(config):
    # the load pulls the cable end with 80 N while 10 N is commanded (limit: 60 N)
    force = (np.array([0.0, 0.5, 0.6, 5.0]), np.array([10.0, 10.0, 80.0, 80.0]))
    plant = SETUP.plant(ExternalForce(force=force, mass=0.05, damping=20.0))
    ctl = SETUP.controller(config, np.full(1001, 10.0))
    log = simulate(plant, ctl, 1.0, initial_tension=10.0)
    check(log, "over_tension", "release", 0.5)
    # the limit is what tripped it: the tension sensor crossed 60 N around the fault
    k = round(fault_summary(log)["time"] / SETUP.dt)
    assert log["tension"][k] > 55.0


def slack_limits(setup: ExperimentSetup) -> SafetyLimits:
    """The setup's safety limits with a slack threshold above what a slack spring can
    read through the KSF50's zero error (at most the profile's zero tolerance
    ``tolerance.sensor_offset``, 0.2 mm, which no controller knows the sign of) plus the
    compression the guide rod's dry friction holds (F_rod/k) and two ADC steps (rounding
    and the reading's dither): F_c(b − that) through the design, ≈ 0.65 N by default.

    The supervisor's own default (0.5 N) is inside that band: the twin's drawn KSF50
    zero δ = 0.19 mm makes a slack spring read 0.25 mm, i.e. 0.55–0.57 N of spring
    tension through the design's rate, and the slack check never fires (a src issue,
    nseca.control.safety.SafetyLimits.for_profile). The larger of the two is used, so a
    default raised in src makes this a no-op."""
    pr, mech = setup.profile, setup.mechanism
    ks = pr.spring_sensor
    lsb = ks.stroke / (2**ks.adc_bits - 1)
    band = pr.tolerance.sensor_offset + pr.pulley.coulomb_friction / mech.k + 2.0 * lsb
    threshold = float(mech.tension(mech.b - band))
    limits = setup.safety()
    return setup.safety(slack_tension=max(limits.slack_tension, threshold))


@pytest.mark.parametrize("config", CONFIGS)
def test_slack_cable_holds(config):
    # the cable end jumps 30 mm towards the actuator at 0.8 s: the cable goes slack
    plant = SETUP.plant(PrescribedEnd(lambda t: -0.03 * np.clip((np.asarray(t) - 0.8) / 0.05,
                                                                0.0, 1.0)))
    limits = slack_limits(SETUP)
    # the threshold covers the drawn plant's KSF50 zero (a slack reading stays below it)
    assert abs(SETUP.plant().profile.path.sensor_offset) < SETUP.profile.tolerance.sensor_offset
    log = simulate(plant, SETUP.controller(config, step_command(), safety=limits), 1.5,
                   initial_tension=0.6)
    fs = check(log, "cable_slack", "hold", 0.8)
    assert fs["time"] < 0.8 + 0.05 + 0.15 + 0.05
    assert np.all(log["tension"][log.t > fs["time"]] < 0.1)  # it did not re-tension


@pytest.mark.parametrize("config", CONFIGS)
def test_driver_saturation_releases(config):
    # a driver limited to 0.05 A cannot hold 20 N (≈ 0.028 A + motor friction 0.056 A)
    weak = ExperimentSetup(profile=HardwareProfile.default().replace(
        **{"driver.current_limit": 0.05}))
    ctl = weak.controller(config, step_command(), model=SETUP.identified_model(config),
                          safety=weak.safety(max_current=1.0))
    log = simulate(weak.plant(), ctl, 1.5, initial_tension=0.6)
    check(log, "driver_saturation", "release", 0.17)


@pytest.mark.parametrize("config", CONFIGS)
def test_travel_limit_holds(config):
    ctl = SETUP.controller(config, step_command(),
                           safety=SETUP.safety(cable_travel=(-0.005, 0.005)))
    log = simulate(SETUP.plant(), ctl, 1.5, initial_tension=0.6)
    check(log, "travel_limit", "hold", 0.17)
    # it stopped within 0.5 mm of cable beyond the 5 mm limit
    cable = 0.003 * log["theta"] / 100.0
    assert cable.min() > -0.0055


@pytest.mark.parametrize("config", CONFIGS)
def test_over_speed_holds(config):
    ctl = SETUP.controller(config, step_command(), safety=SETUP.safety(max_speed=500.0))
    log = simulate(SETUP.plant(), ctl, 1.5, initial_tension=0.6)
    check(log, "over_speed", "hold", 0.17)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -1.0, 1.0])
def test_nan_and_absurd_readings_never_raise(bad):
    # the hardware path: garbage samples give a command, never an exception
    ctl = SETUP.controller("improved", step_command(0.2))
    ctl.reset(SensorSample(0.0, 0.0005, -18.0, 0.0))
    for k in range(5):
        cmd = ctl.step(SensorSample(0.001 * (k + 1), bad, bad, bad, bad))
        assert math.isfinite(cmd.current)
        assert cmd.enabled is False
    assert fault_info(ctl.out[FORCE_OUTPUT.index.fault])["safe_state"] == "release"


def test_limits_validation_names_the_field():
    with pytest.raises(ParameterError, match="max_tension"):
        SafetyLimits(max_tension=-1.0)
    with pytest.raises(ParameterError, match="cable_travel"):
        SafetyLimits(cable_travel=(0.1, -0.1))
