"""``nseca calibrate --logs``: a rig whose values nseca is not told (its profile file is
used only to simulate it) → the identify-rig protocol's logs → a calibrated profile that
recovers the rig's loss split (β within 0.05, spring-rate error within 1 %) and its motor
constants, each with a 95 % interval and provenance (issue 12 acceptance)."""

from __future__ import annotations

import contextlib
import io
import json

import pytest

from nseca.cli import main
from nseca.hardware import HardwareProfile
from nseca.sim.experiments.identify_rig import PHASES


def _run(argv: list[str]) -> dict:
    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        assert main(argv) == 0
    return json.loads(buf.getvalue())


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    base = tmp_path_factory.mktemp("rig")
    # the rig: off nominal in its split and its motor (what nseca calibrate must find)
    prof = HardwareProfile.default().replace(**{
        "path.dissipative_share": 0.35, "path.spring_rate_error": 0.06,
        "motor.torque_constant": 0.0236, "motor.coulomb_friction": 1.5e-3,
        "reducer.efficiency": 0.7})
    prof.save(base / "rig.toml")
    logs = base / "logs"
    d = _run(["experiment", "identify-rig", "--profile", str(base / "rig.toml"),
              "--seed", "2", "--json", "--plot", str(logs)])
    files = [str(logs / f"identify-rig_{p}.csv") for p in PHASES]
    return base, files, d["simulated_truth"]


def test_calibrate_recovers_the_split_from_logs_it_was_not_told(rig):
    base, files, truth = rig
    out = base / "calibrated.toml"
    rec = _run(["calibrate", "--logs", *files, "--out", str(out), "--json"])
    par = rec["parameters"]
    assert par["path.dissipative_share"]["value"] == pytest.approx(
        truth["dissipative_share"], abs=0.05)
    assert par["path.spring_rate_error"]["value"] == pytest.approx(
        truth["spring_rate_error"], abs=0.01)
    assert par["motor.torque_constant"]["value"] == pytest.approx(
        truth["torque_constant"], rel=0.02)
    assert par["reducer.efficiency"]["value"] == pytest.approx(truth["efficiency"], abs=0.02)
    for key, p in par.items():  # each value inside its own interval
        assert p["low"] <= p["value"] <= p["high"], key
    assert rec["provenance"].startswith("calibrated to rig logs")
    # the written profile holds the values and the record, and reads back
    prof = HardwareProfile.load(out)
    assert prof.path.dissipative_share == par["path.dissipative_share"]["value"]
    assert prof.calibration["provenance"] == rec["provenance"]
    text = out.read_text()
    assert "95 % interval" in text


def test_calibrate_logs_refuses_target_options(rig, capsys):
    _base, files, _truth = rig
    assert main(["calibrate", "--logs", *files, "--param", "path.dissipative_share"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--param" in err[0]
