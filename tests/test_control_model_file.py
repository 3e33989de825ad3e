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


@pytest.mark.parametrize(("change", "field"), [
    (lambda d: d.pop("friction"), "friction"),
    (lambda d: d.update(torque_constant="0.02"), "torque_constant"),
    (lambda d: d.update(torque_constant=-1.0), "torque_constant"),
    (lambda d: d.update(colour="red"), "colour"),
    (lambda d: d.update(unloading_form="mirror"), "unloading_form"),
    (lambda d: d["mechanism"].pop("k"), "k"),
    (lambda d: d.update(notes="identified"), "notes"),
])
def test_a_bad_model_names_its_field(setup, change, field):
    d = json.loads(json.dumps(setup.identified_model("improved").to_dict()))
    change(d)
    with pytest.raises(ParameterError, match=field):
        ControllerModel.from_dict(d)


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


def test_run_refuses_a_malformed_model_file(tmp_path):
    path = tmp_path / "broken.json"
    path.write_text('{"mechanism": ')
    proc = _run_cli("--model", str(path))
    assert proc.returncode != 0 and "--model" in proc.stderr and "JSON" in proc.stderr
    proc = _run_cli("--model", "identified")
    assert proc.returncode != 0 and "FILE.json" in proc.stderr
