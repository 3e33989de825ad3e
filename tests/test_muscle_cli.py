"""``nseca muscle``: table, JSON with the same fields, the Fig. 2 PNG and clean errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from nseca.cli import main
from nseca.muscle import get_muscle
from shared_data import ARM26


def test_table_has_fig2_columns_and_numbers(capsys):
    assert main(["muscle", "BIClong"]) == 0
    out = capsys.readouterr().out
    assert "624.3" in out and "0.1157" in out and "minimum_activation" in out
    header = next(line for line in out.splitlines() if line.strip().startswith("l/l_opt"))
    assert header.split()[:3] == ["l/l_opt", "f_l", "f_v"] and "total" in header
    rows = [line.split() for line in out.splitlines()
            if line.strip() and line.strip()[0].isdigit() and len(line.split()) == 6]
    assert len(rows) == 27
    first = [float(x) for x in rows[0]]
    assert first[0] == 0.5
    # F_CE at l = 0.5 l_opt from Eq. 3, 5, 6 with a = 1, v_n = −0.01
    expect = 624.3 * np.exp(-0.25 / 0.5) * 0.99 / (1 + 0.01 / 0.3)
    assert first[3] == pytest.approx(expect, abs=0.006)


def test_json_has_the_same_fields_and_plot_is_written(tmp_path, capsys):
    png = tmp_path / "fig" / "fig2.png"
    assert main(["muscle", "BIClong", "--json", "--plot", str(png)]) == 0
    d = json.loads(capsys.readouterr().out)
    fc = d["force_composition"]
    assert fc["columns"] == ["l/l_opt", "f_l", "f_v", "F_CE_N", "F_PE_N", "total_N"]
    assert fc["activation"] == 1.0 and fc["normalized_velocity"] == -0.01
    assert len(fc["l_norm"]) == 27 and fc["l_norm"][-1] == pytest.approx(1.8)
    m = get_muscle("BIClong")
    assert np.allclose(fc["F_PE_N"], m.passive_force_length(np.array(fc["l_norm"])) * 624.3)
    assert np.allclose(fc["total_N"], np.add(fc["F_CE_N"], fc["F_PE_N"]))
    assert d["muscle"]["optimal_fiber_length"] == 0.1157 and d["notes"]
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and d["plot"] == str(png)
    assert [p.name for p in png.parent.iterdir()] == ["fig2.png"]  # atomic: no temp left


def test_osim_option_and_errors(capsys):
    assert main(["muscle", "TRIlong", "--osim", str(ARM26), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["muscle"]["pennation_angle_at_optimal"] == 0.20943951
    assert main(["muscle", "biceps"]) == 2
    err = capsys.readouterr().err
    assert "nseca muscle: error" in err and "BIClong" in err
    assert main(["muscle", "XYZ", "--osim", str(ARM26)]) == 2
    err = capsys.readouterr().err
    assert "XYZ" in err and "TRIlong" in err


@pytest.mark.parametrize(("argv", "field", "value"), [
    (["--plot", "{tmp}"], "--plot", "{tmp}"),                # a directory, not a PNG file
    (["--plot", "{tmp}/fig2.txt"], "--plot", "fig2.txt"),    # not a .png
    (["--points", "1"], "--points", "1"),
    (["--points", "100000000"], "--points", "100000000"),    # would exhaust memory
])
def test_bad_options_are_errors_before_any_work(capsys, tmp_path, argv, field, value):
    argv = [a.replace("{tmp}", str(tmp_path)) for a in argv]
    assert main(["muscle", "BIClong", *argv]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.startswith("nseca muscle: error:")
    assert field in err and value.replace("{tmp}", str(tmp_path)) in err
    assert "[2, 10001]" in err or ".png" in err
    assert list(tmp_path.iterdir()) == []  # nothing written
