"""The TOML design file: layout, bad files (each a FileFormatError naming file and field)."""

from __future__ import annotations

import math
import tomllib

import pytest

from nseca.design import (
    DesignBounds,
    DesignResult,
    FitRange,
    evaluate_fit,
    load_design,
    load_mechanism,
)
from nseca.errors import FileFormatError
from nseca.mechanism import TriangularSpringMechanism

GOOD = TriangularSpringMechanism.paper_group7()


@pytest.fixture
def design():
    import numpy as np

    fr = FitRange(0.0, 0.03, "test")
    dl = fr.grid(21)
    target = GOOD.tension_from_extension(dl) * 1.01  # a known 1 % mismatch
    m = evaluate_fit(GOOD, dl, target)
    assert m.rmse == pytest.approx(0.01 * math.sqrt(np.mean(target**2)) / 1.01, rel=1e-9)
    return DesignResult.from_fit(GOOD, m, muscle="BIClong", method="optimize", target="fiber",
                                 fit_range=fr, active_constraints=("a_min",),
                                 bounds=DesignBounds.table1(), seed=3)


def test_layout(design, tmp_path):
    path = design.save(tmp_path / "d.toml")
    data = tomllib.loads(path.read_text())
    assert data["mechanism"] == {"k": 4250.0, "a": 0.01, "b": 0.03, "c": 0.01}
    assert data["design"]["muscle"] == "BIClong" and data["design"]["range"] == [0.0, 0.03]
    assert data["design"]["bounds"]["k_max"] == 4250.0
    assert data["design"]["bounds"]["height_max"] == math.inf
    loaded = load_design(path)
    assert loaded.bounds == design.bounds and loaded.seed == 3
    assert load_mechanism(path) == GOOD
    only = tmp_path / "m.toml"
    only.write_text("[mechanism]\nk = 4250\na = 0.01\nb = 0.03\nc = 0.01\n")
    assert load_mechanism(only) == GOOD


def _edit(design, tmp_path, old, new):
    path = design.save(tmp_path / "d.toml")
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize(("old", "new", "field"), [
    ("k = 4250.0", 'k = "abc"', "mechanism.k"),
    ("b = 0.03", "b = -0.03", "mechanism.b"),  # impossible geometry
    ("c = 0.01\n", "c = 0.01\nd = 1.0\n", "mechanism.d"),
    ("a = 0.01\n", "", "mechanism.a"),
    ("rmse = ", "rmse = true #", "design.rmse"),
    ('target = "fiber"', 'target = "tendon"', "design.target"),
    ('muscle = "BIClong"\n', "", "design.muscle"),
    ("seed = 3", "seed = 3.5", "design.seed"),
    ("k_max = 4250.0", 'k_max = "big"', "design.bounds.k_max"),
    ('format = "nseca-design-1"', 'format = "other"', "design.format"),
    ("[design]", "[extra]\n[design]", "[extra]"),
    ("range = [", "range = [0.02, ", "design.range"),
    ("k = 4250.0", "k = nan", "mechanism.k"),          # non-finite spring rate
    ("rmse = ", "rmse = nan #", "design.rmse"),        # a number, but not a metric
    ("stroke = ", "stroke = -1.0 #", "design.stroke"),
])
def test_bad_file(design, tmp_path, old, new, field):
    path = _edit(design, tmp_path, old, new)
    with pytest.raises(FileFormatError) as err:
        load_design(path)
    assert str(path) in str(err.value) and field in str(err.value)


def test_not_toml_and_missing(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[mechanism\nk = 1")
    with pytest.raises(FileFormatError, match="toml"):
        load_mechanism(bad)
    with pytest.raises(FileFormatError, match="cannot read"):
        load_design(tmp_path / "missing.toml")


def test_save_is_atomic(design, tmp_path):
    path = design.save(tmp_path / "d.toml")
    before = path.read_bytes()
    broken = DesignResult(**{**design.__dict__, "notes": (object(),)})  # not serializable
    with pytest.raises(TypeError):
        broken.save(path)
    assert path.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.toml"]
