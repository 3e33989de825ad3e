"""The command latency of the plant model (``mcu.command_latency``,
:func:`nseca.actuator.stepper.plant_integrate`): the command computed on tick k's sample
reaches the driver d = ⌈latency/h⌉ plant steps after it, the previous ones held until
then — checked against an independent replay of the same commands with the plant's RK4
steps, and against the emulated rig's substeps driven the same way. (The emulated
board's queue, which produces that timing from MOTOR_COMMAND.sample_seq, is checked end
to end in tests/test_realtime.py.)"""

from __future__ import annotations

import math

import numpy as np
import pytest

from nseca.actuator import HardwareProfile, Plant
from nseca.actuator import kernels as kn
from nseca.actuator.stepper import PlantStepper, plant_actuate
from nseca.control.position import MotorPositionController
from nseca.emulator.rig import Rig
from nseca.errors import ParameterError
from nseca.sim import simulate

STATE = ("theta", "omega", "current", "drv_int", "xi")


def _controller(prof: HardwareProfile) -> MotorPositionController:
    return MotorPositionController(0.8, 0.0, 0.02, dt=prof.control_period,
                                   current_limit=prof.driver.current_limit, reference=2.0)


def _run(latency: float, duration: float = 0.15):
    prof = HardwareProfile.default().replace(**{"mcu.command_latency": latency})
    plant = Plant(prof)
    return plant, simulate(plant, _controller(prof), duration, initial_tension=5.0, seed=0)


@pytest.mark.parametrize("latency", [0.0, 1e-4, 0.0005, 0.001, 0.0013, 0.0042])
def test_latency_is_a_zero_order_hold_delayed_by_whole_plant_steps(latency):
    """Replay the logged commands on a fresh stepper, RK4 step by step: absolute step s
    is driven by the command of tick ⌊(s − d)/n_sub⌋ (the holding current before the
    first). The states agree to rounding (the same RK4 code, called in pieces of other
    lengths: ≤ 1e-9 relative)."""
    plant, log = _run(latency)
    st = PlantStepper(plant, initial_tension=5.0, seed=0, duration_hint=0.2)
    d = math.ceil(latency / st.h - 1e-9) if latency > 0 else 0
    cmd, en = np.asarray(log["cmd_current"]), np.asarray(log["cmd_enabled"])
    hold = float(st.y[kn.Y.current])
    irefs = [float(plant_actuate(st.p, c, e)) for c, e in zip(cmd, en, strict=True)]
    for k in range(len(cmd) - 1):
        for name in STATE:
            ref = np.asarray(log[name])[k]
            assert st.y[getattr(kn.Y, name)] == pytest.approx(ref, rel=1e-9, abs=1e-12), (
                k, name)
        for j in range(st.n_sub):
            c = (k * st.n_sub + j - d) // st.n_sub
            i, e = (hold, 1.0) if c < 0 else (irefs[c], float(en[c]))
            kn.rk4_steps(st.y, st.p, i, st.traj, 2 * st.n_sub * k + 2 * j, st.h, 1, st.work,
                         e)
    # and the latency matters: the trajectories differ once d > 0
    if d:
        _, log0 = _run(0.0)
        assert np.max(np.abs(np.asarray(log["theta"]) - np.asarray(log0["theta"]))) > 1e-3


def test_the_emulated_rig_with_fixed_phase_commands_is_the_same_plant():
    """The rig's substeps with the previous command up to step d (d < n_sub) equal
    plant_integrate with mcu.command_latency = d·h (bit for bit: the same kernel, the
    same rows)."""
    prof = HardwareProfile.default().replace(**{"mcu.command_latency": 0.0006})
    plant = Plant(prof)
    rig = Rig(plant, initial_tension=5.0, duration_hint=0.1)
    rig.start_motion()
    st = PlantStepper(plant, initial_tension=5.0, duration_hint=0.1)
    d = math.ceil(0.0006 / st.h - 1e-9)
    prev = float(rig.state[kn.Y.current])
    currents = np.linspace(-1.0, 1.5, 40)
    for k, c in enumerate(currents):
        iref = rig.actuate(c, True)
        for j in range(rig.n_sub):
            rig.integrate_substep(j, prev if j < d else iref, True)
        rig.end_period()
        st.advance(c, True)
        prev = iref
        np.testing.assert_array_equal(rig.state, st.y, err_msg=f"tick {k}")


def test_a_latency_beyond_the_modelled_history_is_refused():
    prof = HardwareProfile.default().replace(**{"mcu.command_latency": 0.0051})
    with pytest.raises(ParameterError) as exc:
        simulate(Plant(prof), _controller(prof), 0.01)
    assert exc.value.field == "mcu.command_latency" and "at most 5 control periods" in str(
        exc.value)
