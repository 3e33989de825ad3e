"""``nseca experiment identify-rig --plot DIR`` writes the protocol's logs as RunLog CSV
files; ``nseca identify rig LOGS... --json`` identifies the rig from them (the same numbers
as the experiment's own identification), and names the file of a bad log."""

from __future__ import annotations

import json

import pytest

from nseca.cli import main
from nseca.identify.rig import NOT_IDENTIFIABLE, QUANTITIES
from nseca.sim.experiments.identify_rig import PHASES
from nseca.sim.runlog import RunLog


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = tmp_path_factory.mktemp("rig") / "logs"
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(["experiment", "identify-rig", "--seed", "4", "--json", "--plot",
                     str(out)]) == 0
    return out, json.loads(buf.getvalue())


def test_the_experiment_writes_one_runlog_per_phase(written):
    out, d = written
    assert d["experiment"] == "identify-rig" and d["duration_s"] <= 60.0
    for phase in PHASES:
        log = RunLog.from_csv(out / f"identify-rig_{phase}.csv")
        assert log.meta["phase"] == phase and log.meta["protocol"] == "identify-rig"
        assert {"t", "i_ref", "meas_motor_angle", "meas_tension"} <= set(log.names)
    assert json.loads((out / "identify-rig.json").read_text())["identification"] == \
        d["identification"]
    assert (out / ".nseca-output").exists()


def test_identify_rig_from_the_csv_files(written, capsys):
    out, d = written
    files = [str(out / f"identify-rig_{phase}.csv") for phase in PHASES]
    assert main(["identify", "rig", *files, "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["files"] == files and got["phases"] == list(PHASES)
    for name in QUANTITIES:
        assert got[name]["value"] == pytest.approx(d["identification"][name]["value"],
                                                   rel=1e-12), name
        assert isinstance(got[name]["value"], float)
    truth = d["simulated_truth"]
    assert got["torque_constant"]["value"] == pytest.approx(truth["torque_constant"],
                                                            rel=0.02)
    assert got["dissipative_share"]["value"] == pytest.approx(
        truth["dissipative_share"], abs=0.05)
    # text form
    assert main(["identify", "rig", *files]) == 0
    text = capsys.readouterr().out
    assert "torque_constant" in text and "N·m/A" in text


def test_a_missing_phase_is_reported_not_an_error(written, capsys):
    out, _ = written
    assert main(["identify", "rig", str(out / "identify-rig_staircase.csv"), "--json"]) == 0
    got = json.loads(capsys.readouterr().out)
    assert got["torque_constant"]["value"].startswith(f"{NOT_IDENTIFIABLE}: no taut-ramps")
    assert isinstance(got["dissipative_share"]["value"], float)


def test_bad_inputs_name_the_file(written, tmp_path, capsys):
    out, _ = written
    assert main(["identify", "rig", str(out / "identify-rig.json")]) == 2
    err = capsys.readouterr().err
    assert "identify-rig.json" in err and "nseca-runlog" in err
    log = RunLog.from_csv(out / "identify-rig_stick.csv")
    bad = tmp_path / "nophase.csv"
    RunLog({k: log[k][:100] for k in log.names}, {"dt": 1e-3}).to_csv(bad)
    assert main(["identify", "rig", str(bad)]) == 2
    err = capsys.readouterr().err
    assert str(bad) in err and "phase" in err and err.count("\n") == 1
    prof = tmp_path / "bad.toml"
    prof.write_text("[motor]\ntorque_constant = -1.0\n")
    assert main(["identify", "rig", str(out / "identify-rig_stick.csv"), "--profile",
                 str(prof)]) == 2
    err = capsys.readouterr().err
    assert "bad.toml" in err and "motor.torque_constant" in err
    assert main(["identify", "rig", str(out / "identify-rig_stick.csv"), "--reference",
                 "1,2"]) == 2
    assert "--reference" in capsys.readouterr().err


def test_identify_friction_keeps_its_one_file(tmp_path, capsys):
    p = tmp_path / "pairs.csv"
    p.write_text("command,measured\n2,2.1\n6,6.9\n10,11.6\n14,16.1\n18,20.7\n")
    assert main(["identify", "friction", str(p), "--json"]) == 0
    assert "u" in json.loads(capsys.readouterr().out)
    assert main(["identify", "friction", str(p), str(p)]) == 2
    assert "one CSV file" in capsys.readouterr().err
    assert main(["identify", "friction", str(p), "--design", "x.toml"]) == 2
    assert "given only with 'rig'" in capsys.readouterr().err
