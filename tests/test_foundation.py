"""The foundation: the CLI entry point, strict JSON and atomic file writing."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from nseca.cli import build_parser
from nseca.cli.common import to_jsonable
from nseca.errors import ParameterError
from nseca.io.atomic import atomic_directory, atomic_write
from nseca.io.outguard import MARKER


def test_parser_has_help(capsys):
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args(["--help"])
    assert exc.value.code == 0
    assert "nseca" in capsys.readouterr().out


def test_json_is_strict():
    out = to_jsonable({"a": np.float64(1.5), "b": math.nan, "c": np.arange(3)})
    assert json.loads(json.dumps(out, allow_nan=False)) == {"a": 1.5, "b": None, "c": [0, 1, 2]}


def test_parameter_error_names_field_value_range():
    err = ParameterError("k", -1.0, "> 0 N/m", owner="TriangularSpringMechanism")
    assert "TriangularSpringMechanism.k" in str(err)
    assert "-1.0" in str(err)
    assert "> 0 N/m" in str(err)


def test_atomic_write_leaves_nothing_on_error(tmp_path):
    target = tmp_path / "out.txt"
    with pytest.raises(RuntimeError), atomic_write(target) as fh:
        fh.write("half")
        raise RuntimeError("interrupted")
    assert not target.exists()
    assert list(tmp_path.iterdir()) == []
    with atomic_write(target) as fh:
        fh.write("whole")
    assert target.read_text() == "whole"


def test_atomic_directory_replaces_whole(tmp_path):
    target = tmp_path / "report"
    with atomic_directory(target) as d:
        (d / "a.txt").write_text("1")
    with pytest.raises(KeyboardInterrupt), atomic_directory(target) as d:
        (d / "b.txt").write_text("2")
        raise KeyboardInterrupt
    assert sorted(p.name for p in target.iterdir()) == [MARKER, "a.txt"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]


def test_cli_reports_unwritable_output_cleanly(tmp_path, capsys):
    from nseca.cli import main

    blocker = tmp_path / "file"
    blocker.write_text("x")
    # a path below a regular file cannot be created: a clean error, exit code 2
    code = main(["muscle", "BIClong", "--plot", str(blocker / "sub" / "fig.png")])
    assert code == 2
    err = capsys.readouterr().err
    assert err.startswith("nseca muscle: error:")
    assert "Traceback" not in err


def test_errors_survive_pickling():
    import pickle

    from nseca.errors import FileFormatError

    e = pickle.loads(pickle.dumps(ParameterError("k", -1.0, "> 0 N/m", owner="Spring")))
    assert str(e) == "Spring.k = -1.0 is not allowed: must be > 0 N/m" and e.field == "k"
    f = pickle.loads(pickle.dumps(FileFormatError("a.toml", "mechanism.k", "not a number")))
    assert str(f) == "a.toml: mechanism.k: not a number"
