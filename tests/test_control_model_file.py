"""A controller's model as a file (ControllerModel.to_dict / from_dict; nseca run --model
FILE.json, --model-out): an exact round trip through JSON for every model a run may use,
and a bad file refused naming the field before any port is opened."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from nseca.control.model import ControllerModel
from nseca.errors import ParameterError
from nseca.mechanism import PulleyFriction
from nseca.sim.experiments.setup import load_setup

CLI = [sys.executable, "-c", "import sys; from nseca.cli import main; sys.exit(main())"]


@pytest.fixture(scope="module")
def setup():
    return load_setup()


def _models(setup):
    return {"nominal": setup.nominal_model(), "paper": setup.identified_model("paper"),
            "improved": setup.identified_model("improved")}


def test_every_model_round_trips_through_json_exactly(setup):
    for name, m in _models(setup).items():
        back = ControllerModel.from_dict(json.loads(json.dumps(m.to_dict())))
        assert back == m, name  # every field, the friction fits by value
        assert back.notes == m.notes
        assert type(back.unloading_friction) is type(m.unloading_friction), name


def test_the_eq20_unloading_form_round_trips(setup):
    # an unloading branch of the loading branch's Eq. 20 shape (a PulleyFriction) comes
    # back as one, not as the signed UnloadingFriction of the same numbers
    m = setup.identified_model("paper")
    m = m.with_friction(m.friction, PulleyFriction(u=-0.3, v=-1.0, w=0.15))
    back = ControllerModel.from_dict(json.loads(json.dumps(m.to_dict())))
    assert back == m and type(back.unloading_friction) is PulleyFriction


@pytest.mark.parametrize(("change", "field"), [
    (lambda d: d.pop("friction"), "friction"),
    (lambda d: d.pop("torque_constant"), "torque_constant"),  # no silent default
    (lambda d: d.update(torque_constant="0.02"), "torque_constant"),
    (lambda d: d.update(torque_constant=True), "torque_constant"),
    (lambda d: d.update(torque_constant=-1.0), "torque_constant"),
    (lambda d: d.update(motor_coulomb=float("nan")), "motor_coulomb"),
    (lambda d: d.update(colour="red"), "colour"),
    (lambda d: d.update(unloading_form="mirror"), "unloading_form"),
    (lambda d: d.update(unloading_friction=None), "unloading_form"),  # form without one
    (lambda d: d["mechanism"].pop("k"), "k"),
    (lambda d: d["friction"].update(u="x"), "u"),
    (lambda d: d.update(notes="identified"), "notes"),
])
def test_a_bad_model_names_its_field(setup, change, field):
    d = json.loads(json.dumps(setup.identified_model("improved").to_dict()))
    change(d)
    with pytest.raises(ParameterError) as exc:
        ControllerModel.from_dict(d)
    assert exc.value.field == field


def _run_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*CLI, "run", "step", "--port", "/dev/null", *args],
                          capture_output=True, text=True, timeout=120)


def test_run_refuses_a_model_file_of_another_design(setup, tmp_path):
    d = setup.identified_model("improved").to_dict()
    d["mechanism"]["b"] *= 1.1
    path = tmp_path / "other.json"
    path.write_text(json.dumps(d))
    proc = _run_cli("--controller", "improved", "--model", str(path))
    assert proc.returncode != 0
    assert "--model" in proc.stderr and "mechanism's b" in proc.stderr
    assert "Traceback" not in proc.stderr
    d = setup.identified_model("improved").to_dict()
    d["gear_ratio"] *= 2.0  # another profile's reducer
    path.write_text(json.dumps(d))
    proc = _run_cli("--controller", "improved", "--model", str(path))
    assert proc.returncode != 0 and "gear_ratio" in proc.stderr and "--profile" in proc.stderr


def test_model_out_marks_its_file_as_nseca_s(setup, tmp_path):
    # a second run may replace what --model-out wrote (io.outguard's signature), and
    # --model reads it back; the port is never reached without --arm's device
    out = tmp_path / "m.json"
    for _ in range(2):
        proc = _run_cli("--model-out", str(out))
        assert "model written" in proc.stderr, proc.stderr
    assert out.read_text().startswith('{\n  "nseca_version"')
    proc = _run_cli("--model", str(out), "--model-out", str(tmp_path / "again.json"))
    assert "model written" in proc.stderr
    assert json.loads((tmp_path / "again.json").read_text()) == json.loads(out.read_text())


def test_run_refuses_a_malformed_model_file(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text('{"mechanism": ')
    proc = _run_cli("--model", str(path))
    assert proc.returncode != 0 and "--model" in proc.stderr and "JSON" in proc.stderr
    proc = _run_cli("--model", "identified")
    assert proc.returncode != 0 and "FILE.json" in proc.stderr


def test_run_refuses_another_controller_s_model_file(tmp_path):
    # a paper model has no identified motor and cable constants for the improved one
    out = tmp_path / "paper.json"
    _run_cli("--controller", "paper", "--model-out", str(out))
    assert json.loads(out.read_text())["controller"] == "paper"
    proc = _run_cli("--controller", "improved", "--model", str(out))
    assert proc.returncode != 0
    assert "--model" in proc.stderr and "identified for 'paper'" in proc.stderr
