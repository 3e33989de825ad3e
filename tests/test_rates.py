"""Rates checked where a controller meets a plant (nseca.control.rates): a controller or a
per-tick table built for another period than the plant's control period is refused before
the run, naming both periods; matching ones run."""

from __future__ import annotations

import pickle
import re

import numpy as np
import pytest

from nseca.actuator import Plant
from nseca.control.force import ForceController, ForceGains
from nseca.control.model import ControllerModel
from nseca.control.position import MotorPositionController
from nseca.control.rates import SampledTable, check_rates, controller_period, table_period
from nseca.control.reference import build_table, isometric_length_reference
from nseca.errors import ParameterError
from nseca.hardware import HardwareProfile
from nseca.interface import Controller
from nseca.mechanism import PulleyFriction, TriangularSpringMechanism
from nseca.sim.engine import simulate
from nseca.sim.experiments.faults import SensorFault

PROFILE = HardwareProfile.default()
MECH = TriangularSpringMechanism.paper_group7()
MODEL = ControllerModel.from_profile(PROFILE, MECH, PulleyFriction.paper())


def _force_controller(dt: float, table_dt: float | None = None, n: int = 200):
    f = np.full(n, 2.0)
    table = build_table(MODEL, f, isometric_length_reference(n),
                        dt if table_dt is None else table_dt, feedforward=False)
    return ForceController(MODEL, table, ForceGains(), dt=dt)


def _plant() -> Plant:
    return Plant(PROFILE, MECH, PulleyFriction.paper())


def test_the_default_plant_ticks_every_millisecond():
    assert PROFILE.control_period == pytest.approx(0.001, rel=1e-15)


@pytest.mark.parametrize("compiled", [True, False])
def test_a_2ms_force_controller_on_the_1ms_plant_is_refused(compiled):
    ctl = _force_controller(0.002)
    with pytest.raises(ParameterError) as e:
        simulate(_plant(), ctl, 0.1, compiled=compiled)
    msg = str(e.value)
    assert re.search(r"\b0\.002\b", msg) and re.search(r"\b0\.001\b", msg), msg
    assert "controller.dt" in msg and "ForceController" in msg
    assert e.value.value == pytest.approx(0.002)


def test_a_matching_force_controller_runs():
    log = simulate(_plant(), _force_controller(0.001), 0.05)
    assert log.meta["dt"] == pytest.approx(0.001)
    assert np.all(np.isfinite(log["cmd_current"]))


def test_the_2ms_controller_runs_on_a_2ms_plant():
    # the same controller is fine where the plant ticks at its period
    log = simulate(_plant(), _force_controller(0.002), 0.05, dt=0.002, substeps=6)
    assert log.meta["dt"] == pytest.approx(0.002)


def test_a_table_sampled_at_another_rate_is_refused():
    ctl = _force_controller(0.001, table_dt=0.002)
    assert table_period(ctl.table) == pytest.approx(0.002)  # found through the view
    with pytest.raises(ParameterError) as e:
        simulate(_plant(), ctl, 0.05)
    msg = str(e.value)
    assert "table.dt" in msg and "0.002" in msg and "0.001" in msg, msg


def test_a_wrapped_controller_is_checked_through_the_wrapper():
    wrapped = SensorFault(_force_controller(0.002), "tension", "offset", at=0.01, value=1.0)
    assert controller_period(wrapped) == pytest.approx(0.002)
    with pytest.raises(ParameterError, match=r"0\.002.*0\.001"):
        simulate(_plant(), wrapped, 0.05)


def test_a_position_controller_at_another_rate_is_refused():
    ctl = MotorPositionController(1.0, 0.0, 0.0, dt=0.0005, current_limit=1.0,
                                  reference=np.zeros(10))
    with pytest.raises(ParameterError, match=r"0\.0005.*0\.001"):
        simulate(_plant(), ctl, 0.01)


def test_a_controller_that_declares_no_period_is_not_checked():
    from nseca.interface import MotorCommand

    class Hold:
        def reset(self, sample):
            pass

        def step(self, sample):
            return MotorCommand(0.0)

    assert isinstance(Hold(), Controller) and controller_period(Hold()) is None
    check_rates(Hold(), 0.001)
    simulate(_plant(), Hold(), 0.01)


def test_sampled_table_keeps_its_period():
    t = build_table(MODEL, np.full(5, 1.0), np.zeros(5), 0.004, feedforward=True)
    assert isinstance(t, SampledTable) and t.dt == 0.004
    assert t[1:].dt == 0.004 and table_period(np.ascontiguousarray(t)) == 0.004
    back = pickle.loads(pickle.dumps(t))
    assert back.dt == 0.004 and np.array_equal(back, t)
    assert table_period(np.zeros((5, 4))) is None
    # equal to 1e-9: 1/1000 and 0.001 are one period
    check_rates(_force_controller(1.0 / 1000.0), 0.001)
    with pytest.raises(ParameterError, match="dt"):
        build_table(MODEL, np.full(5, 1.0), np.zeros(5), 0.0, feedforward=False)
