"""``nseca simulate``: profile writing, the demo run, and bad input handling."""

from __future__ import annotations

import json

from nseca.actuator import HardwareProfile, Plant, SimulatedActuator
from nseca.actuator.kernels import Y
from nseca.cli import main
from nseca.interface import Actuator, MotorCommand
from nseca.sim.runlog import RunLog


def test_write_profile_round_trip(tmp_path, capsys):
    path = tmp_path / "p.toml"
    assert main(["simulate", "--write-profile", str(path)]) == 0
    assert HardwareProfile.load(path) == HardwareProfile.default()


def test_simulate_json_and_csv(tmp_path, capsys):
    csv = tmp_path / "run.csv"
    assert main(["simulate", "--duration", "0.5", "--step-mm", "5", "--json",
                 "--csv", str(csv)]) == 0
    out = json.loads(capsys.readouterr().out)
    log = RunLog.from_csv(csv)
    assert out["final_tension"] == log["tension"][-1]
    assert abs(out["energy"]["relative_residual"]) < 1e-3
    assert out["limits"]["min_step_time"] < 0.65


def test_bad_option_is_a_clean_error(capsys, tmp_path):
    assert main(["simulate", "--step-mm", "nan"]) == 2
    assert "--step-mm" in capsys.readouterr().err
    # an output path in a missing directory is refused before the run
    bad = tmp_path / "missing" / "run.csv"
    assert main(["simulate", "--csv", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "--csv" in err and str(bad) in err
    assert main(["simulate", "--write-profile", str(tmp_path)]) == 2
    assert "--write-profile" in capsys.readouterr().err


def test_simulated_actuator_is_an_actuator():
    act = SimulatedActuator(Plant(), initial_tension=1.0, seed=3)
    assert isinstance(act, Actuator)
    s0 = act.read()
    assert s0.t == 0.0 and act.time() == 0.0
    act.command(MotorCommand(0.5))  # wind in hard for 20 ms
    for _ in range(20):
        act.advance()
    s1 = act.read()
    assert abs(act.time() - 0.02) < 1e-15
    assert s1.motor_angle < s0.motor_angle  # positive current winds in (θ_m decreases)
    assert s1.spring_deflection > s0.spring_deflection
    i_on = act.state[Y.current]
    act.command(MotorCommand(0.5, enabled=False))
    for _ in range(3):
        act.advance()
    # released: the bridge stops driving, the current decays with L/R ≈ 0.26 ms
    assert i_on > 0.1 and abs(act.state[Y.current]) < 0.01 * i_on
