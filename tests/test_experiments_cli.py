"""``nseca experiment``: JSON fields, figures + CSV + logs, and clean input errors."""

from __future__ import annotations

import json

import pytest

from nseca.cli import main
from nseca.sim.runlog import RunLog


def test_step_json_and_plot(tmp_path, capsys):
    out = tmp_path / "figs"
    assert main(["experiment", "step", "--controller", "improved", "--json",
                 "--plot", str(out)]) == 0
    d = json.loads(capsys.readouterr().out)
    for k in ("rise_time_s", "time_to_target_s", "settling_time_s", "overshoot_n",
              "steady_state_error_n"):
        assert k in d
    assert d["controller"] == "improved"
    assert d["table"][0]["paper_reported"] == pytest.approx(0.65)  # paper: 0.82 − 0.17 s
    for ext in ("png", "svg", "csv", "json"):
        assert (out / f"step_improved.{ext}").stat().st_size > 0
    log = RunLog.from_csv(out / "step_improved_log0.csv")
    assert "ctrl_force_est" in log.names and len(log) == 2501


def test_sine_text_states_the_reading(capsys):
    assert main(["experiment", "sine", "--controller", "paper"]) == 0
    out = capsys.readouterr().out
    assert "peak_error_n" in out and "2.5 N + 22 N" in out and "paper" in out


def test_friction_json_fields(capsys):
    assert main(["experiment", "friction", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    for k in ("u", "v", "w", "max_error_before_n", "max_error_after_n"):
        assert isinstance(d[k], float)


def test_bad_profile_is_a_clean_error(tmp_path, capsys):
    p = tmp_path / "bad.toml"
    p.write_text("[motor]\nresistance = -1.0\n")
    assert main(["experiment", "step", "--profile", str(p)]) == 2
    err = capsys.readouterr().err
    assert "nseca experiment: error:" in err and "resistance" in err


def test_negative_seed_is_a_clean_error(capsys):
    assert main(["experiment", "limits", "--seed", "-1"]) == 2
    assert "--seed" in capsys.readouterr().err


def test_unknown_experiment_is_rejected(capsys):
    assert main(["experiment", "nope"]) == 2
    err = capsys.readouterr().err
    assert "invalid choice" in err and err.count("\n") == 1
