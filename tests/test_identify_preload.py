"""The rig's preload between device runs (nseca.sim.experiments.identify_rig.preload_script)
and the rig script's ``move`` segment, in simulation on the true plant: a preload must
leave the cable where the next run's check wants it (DeviceRunner: within 1 N of the run's
preload) from wherever the last run left it, a slack cable included, without hitting the
spring at speed."""

from __future__ import annotations

import numpy as np
import pytest

from nseca.actuator import kernels as kn
from nseca.errors import ParameterError
from nseca.sim.engine import simulate
from nseca.sim.experiments import identify_rig as ir
from nseca.sim.experiments.identify_rig import Nominal, RigPreload, Segment
from nseca.sim.experiments.setup import load_setup

#: |final − target| [N]: the trigger fires at the target on the BSLS-1 (noise ≈ 0.03 N);
#: the stop and the pulley relaxing inside its stick band during the hold move the held
#: tension by a few tenths of a newton; the DeviceRunner checks 1 N after the release
#: between the runs, in which the tension falls by up to ≈ 0.3 N.
HELD = 0.7


@pytest.fixture(scope="module")
def setup():
    return load_setup()


@pytest.fixture(scope="module")
def nominal(setup):
    return Nominal(setup.profile, setup.mechanism)


def _final_state(log) -> np.ndarray:
    return np.array([float(np.asarray(log[name])[-1]) for name in kn.PLANT_STATE.names])


def _preload(setup, nominal, y0, target):
    plant = setup.plant()
    start = float(plant.mechanism.tension(y0[kn.Y.xi]))
    ctl = RigPreload(nominal)(start, target)
    log = simulate(plant, ctl, ctl.max_duration + 0.1, initial_state=y0, seed=3)
    ten = np.asarray(log["tension"])
    return log, float(ten[-50:].mean()), float(ten.max())


@pytest.mark.parametrize(("start", "target"), [(2.0, 8.0), (20.0, 0.6), (0.6, 12.0),
                                               (8.0, 1.0)])
def test_preload_holds_the_target_from_a_taut_cable(setup, nominal, start, target):
    y0 = setup.plant().initial_state(start)
    log, final, peak = _preload(setup, nominal, y0, target)
    assert abs(final - target) <= HELD
    assert peak <= max(start, target) + HELD
    # the run ended on the script's end (SCRIPT_TAIL after it), not on its timeouts
    assert log.t[-1] < RigPreload(nominal)(start, target).max_duration - 1.0


def test_preload_takes_up_a_slack_cable_at_a_set_speed(setup, nominal):
    # the free run ends with the cable slack (its winding-in half takes back about what
    # its paying-out half gave): from there a current ramp would let the motor run away
    # and hit the spring at hundreds of rad/s (on the emulator: 8 → 11.4 N); the move
    # takes up the slack at TAKE_UP_SPEED and approaches at APPROACH_SPEED
    plant = setup.plant()
    free = simulate(plant, ir._script(nominal, ir.free_run_script(nominal)), 40.0,
                    initial_state=plant.initial_state(0.0), seed=1)
    y0 = _final_state(free)
    assert abs(float(np.asarray(free["tension"])[-1])) < ir.PRELOAD_FLOOR
    log, final, peak = _preload(setup, nominal, y0, 8.0)
    assert abs(final - 8.0) <= HELD and peak <= 8.0 + HELD
    # a speed step into the damped position loop, from the motor's stiction, overshoots
    # by ≈ 40 % at the start; a current ramp ran away to 588 rad/s on the emulator
    omega = np.asarray(log["omega"])
    assert np.max(np.abs(omega)) <= 1.5 * ir.TAKE_UP_SPEED


def test_paying_out_to_zero_stops_at_the_floor(setup, nominal):
    # a slack cable reads noise around 0 N: paying out to 0 N stops at PRELOAD_FLOOR
    y0 = setup.plant().initial_state(3.0)
    _, final, _ = _preload(setup, nominal, y0, 0.0)
    assert 0.0 <= final <= ir.PRELOAD_FLOOR + HELD


def test_move_segment_tracks_its_speed(setup, nominal):
    # paying out from 0 N slackens the cable: the motor turns freely, and the position
    # loop holds it at the move's speed (θ_m increasing pays out)
    plant = setup.plant()
    ctl = ir._script(nominal, [Segment("move", rate=100.0, timeout=1.0), Segment("end")])
    log = simulate(plant, ctl, 1.0, initial_state=plant.initial_state(0.0), seed=2)
    t, theta = log.t, np.asarray(log["theta"])
    late = t >= 0.5
    speed = np.polyfit(t[late], theta[late], 1)[0]
    assert speed == pytest.approx(100.0, rel=0.03)
    lag = (theta[0] + 100.0 * t[late]) - theta[late]
    assert np.all(np.abs(lag) < 1.5)  # a P loop lags by the current it needs / k_p


@pytest.mark.parametrize("rate", [100.0, -100.0])
def test_move_triggers_see_its_direction(setup, nominal, rate):
    # a move's rate is dθ_m/dt itself (θ_m increasing pays out): ``moved`` counts motion
    # in that direction and ends the move after 20 rad, ≈ 0.2 s plus the loop's lag;
    # ``speed_above`` sees the speed in that direction
    plant = setup.plant()
    for trig, thr in (("moved", 20.0), ("speed_above", 50.0)):
        ctl = ir._script(nominal, [Segment("move", rate=rate, trigger=trig, threshold=thr,
                                           timeout=2.0), Segment("hold", timeout=0.5),
                                   Segment("end")])
        log = simulate(plant, ctl, 2.0, initial_state=plant.initial_state(2.0), seed=2)
        seg = np.asarray(log["ctrl_segment"])
        t_end = float(log.t[np.argmax(seg >= 1)])
        theta = np.asarray(log["theta"])
        k = int(np.argmax(seg >= 1))
        assert 0.0 < t_end < 1.0, (trig, rate)  # triggered, not timed out
        assert np.sign(theta[k] - theta[0]) == np.sign(rate)
        if trig == "moved":
            assert abs(theta[k] - theta[0]) == pytest.approx(20.0, abs=2.0)


def test_bad_preload_targets(nominal):
    with pytest.raises(ParameterError, match="target"):
        ir.preload_script(nominal, 1.0, -1.0)
    with pytest.raises(ParameterError, match="target"):
        ir.preload_script(nominal, 1.0, 1e4)
    with pytest.raises(ParameterError, match="tension"):
        ir.preload_script(nominal, float("nan"), 1.0)
    with pytest.raises(ParameterError, match="timeout"):
        Segment("move", rate=10.0)
