"""Plausible values only (issue 10, part 5): every implausible value is refused before any
work, with one-line errors naming the field (or file and key), the value and the range."""

from __future__ import annotations

import math
import runpy
import warnings
from pathlib import Path

import numpy as np
import pytest

from nseca.actuator import HardwareProfile
from nseca.cli import main
from nseca.design import (
    DesignBounds,
    DesignResult,
    FitRange,
    evaluate_fit,
    fit_mechanism,
    load_design,
    optimize_design,
    parse_envelope,
    passive_force,
    size_tradeoff,
)
from nseca.design.result import HEADER
from nseca.design.tradeoff import envelope_bounds, smallest_size
from nseca.errors import DomainError, FileFormatError, ParameterError
from nseca.identify.friction import (
    compensation_errors,
    fit_friction,
    read_pairs_csv,
)
from nseca.mechanism import TriangularSpringMechanism
from nseca.muscle import ARM26_MUSCLES, MuscleParameters, get_muscle, load_osim
from nseca.muscle.parameters import RANGES
from shared_data import ARM26

ROOT = Path(__file__).resolve().parents[1]


def one_line(exc: BaseException) -> str:
    msg = str(exc)
    assert "\n" not in msg, msg
    return msg


# -- muscle ----------------------------------------------------------------------------

def test_f0_1e308_is_refused_with_the_range():
    with pytest.raises(ParameterError) as exc:
        MuscleParameters(name="BIClong", max_isometric_force=1e308)
    msg = one_line(exc.value)
    assert exc.value.field == "max_isometric_force"
    assert "1e+308" in msg and "(0, 100000] N" in msg


def test_f0_1e308_in_an_osim_names_the_element(tmp_path):
    text = ARM26.read_text().replace("<max_isometric_force>624.3</max_isometric_force>",
                                     "<max_isometric_force>1e308</max_isometric_force>", 1)
    path = tmp_path / "big.osim"
    path.write_text(text)
    with pytest.raises(FileFormatError) as exc:
        load_osim(path)
    msg = one_line(exc.value)
    assert "big.osim" in msg and "max_isometric_force" in exc.value.element
    assert "1e+308" in msg and "(0, 100000] N" in msg


def test_every_builtin_muscle_and_the_opensim_defaults_are_valid():
    for name in ARM26_MUSCLES:
        p = get_muscle(name).params
        for field, rng in RANGES.items():
            assert getattr(p, field) in rng, (name, field)
    default = MuscleParameters(name="default")
    for field, rng in RANGES.items():
        assert getattr(default, field) in rng, field
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the file's old minimum_activation (reported)
        assert set(load_osim(ARM26)) == set(ARM26_MUSCLES)


@pytest.mark.parametrize("values", [
    # gait2392 / Rajagopal-like extremes (soleus F0 ≈ 6.2 kN, sartorius l_opt ≈ 0.5 m,
    # gastrocnemius tendon ≈ 0.4 m), a mouse muscle, OpenSim's Thelen2003Muscle() C++ defaults
    {"max_isometric_force": 6194.84, "optimal_fiber_length": 0.044,
     "tendon_slack_length": 0.277, "pennation_angle_at_optimal": 0.4363},
    {"max_isometric_force": 156.0, "optimal_fiber_length": 0.52, "tendon_slack_length": 0.1},
    {"max_isometric_force": 1407.0, "optimal_fiber_length": 0.06, "tendon_slack_length": 0.41,
     "fmax_tendon_strain": 0.1, "max_contraction_velocity": 15.0},
    {"max_isometric_force": 0.3, "optimal_fiber_length": 0.005, "tendon_slack_length": 0.008,
     "activation_time_constant": 0.005, "deactivation_time_constant": 0.02},
    {"fmax_tendon_strain": 0.033, "flen": 1.8, "kshape_active": 0.45, "kshape_passive": 5.0,
     "af": 0.25, "fmax_muscle_strain": 0.6, "minimum_activation": 0.0, "min_control": 0.0},
])
def test_real_models_are_accepted(values):
    MuscleParameters(name="m", **values)


@pytest.mark.parametrize(("field", "value", "allowed"), [
    ("optimal_fiber_length", 5.0, "[0.001, 1] m"),
    ("tendon_slack_length", 0.0, "(0, 2] m"),
    ("max_contraction_velocity", 100.0, "[1, 50] l_opt/s"),
    ("activation_time_constant", 10.0, "[0.0001, 1] s"),
    ("fmax_tendon_strain", 5.0, "[0.001, 1]"),
    ("kshape_passive", 100.0, "[0.1, 20]"),
    ("flen", 10.0, "(1, 3]"),
    ("minimum_activation", 0.9, "[0, 0.5]"),
])
def test_implausible_muscle_values_state_the_range(field, value, allowed):
    with pytest.raises(ParameterError) as exc:
        MuscleParameters(name="m", **{field: value})
    msg = one_line(exc.value)
    assert field in msg and repr(value) in msg and allowed in msg


# -- design envelope, runs and trade-off -------------------------------------------------

@pytest.mark.parametrize(("text", "field"), [
    ("a_max=1000", "a_max"), ("height_max=1000", "height_max"), ("b_max=1000", "b_max"),
    ("c=1000", "c_min"), ("k_max=1e9", "k_max"), ("capacity=1e6", "capacity"),
    ("max_deflection=1000", "max_deflection"),
])
def test_a_1_km_envelope_is_refused(text, field):
    with pytest.raises(ParameterError) as exc:
        parse_envelope(text)
    msg = one_line(exc.value)
    assert exc.value.field == field
    assert ("[0.001, 0.5] m" in msg or "[10, 1e+06] N/m" in msg or "(0, 100000] N" in msg)


def test_presets_and_no_constraint_stay_valid():
    for b in (DesignBounds.realistic(), DesignBounds.table1(),
              parse_envelope("capacity=inf,height_max=inf,max_deflection=inf")):
        assert b.k_min >= 10 and b.a_max <= 0.5


@pytest.fixture
def no_optimizer(monkeypatch):
    """Any call of the optimizer fails the test: a refusal must come before any work."""
    import nseca.design.optimize as optimize_mod

    def refuse(*args, **kwargs):
        raise AssertionError("the optimizer ran before the input was refused")
    monkeypatch.setattr(optimize_mod, "minimize", refuse)


def test_tradeoff_with_every_size_infeasible_raises_naming_the_smallest_size(no_optimizer,
                                                                            monkeypatch):
    bic = get_muscle("BIClong")
    with pytest.raises(ParameterError) as exc:  # refused before any optimization
        size_tradeoff(bic, sizes=(0.03,))
    msg = one_line(exc.value)
    assert exc.value.field == "sizes" and "0.03" in msg
    fr = get_fit_range(bic)
    need = smallest_size(fr.hi, DesignBounds.realistic())
    assert f"{need:.4g}" in msg and "smallest" in msg
    # the size named is the smallest that reaches the range (to its 1e-6 m bisection)
    assert envelope_bounds(need, DesignBounds.realistic()).max_stroke()[0] >= fr.hi
    assert envelope_bounds(need - 2e-6, DesignBounds.realistic()).max_stroke()[0] < fr.hi
    # one size above it suffices: the trade-off runs
    monkeypatch.undo()  # the optimizer back
    r = size_tradeoff(bic, sizes=(0.03, round(need + 1e-4, 4)), n_starts=1)
    assert not r.rows[0].feasible and r.rows[1].feasible


def get_fit_range(muscle) -> FitRange:
    from nseca.design import default_fit_range

    return default_fit_range(muscle)


def test_tradeoff_with_no_size_up_to_half_a_metre_says_so():
    with pytest.raises(ParameterError, match=r"no size up to 0\.5 m"):
        size_tradeoff(get_muscle("BIClong"), sizes=(0.05,), fit_range=FitRange(0.0, 0.99))


def test_tradeoff_whose_reachable_sizes_all_fail_a_constraint_raises():
    base = DesignBounds.realistic(max_deflection=0.001)  # cannot deflect 30 mm
    with pytest.raises(DomainError, match="no envelope size"):
        size_tradeoff(get_muscle("BIClong"), sizes=(0.05,), fit_range=FitRange(0.0, 0.03),
                      base=base, n_starts=1)


@pytest.mark.parametrize("sizes", [(1000.0,), (0.0005,), (0.04, math.nan), (), ("x",)])
def test_implausible_sizes_are_refused_first(sizes):
    with pytest.raises(ParameterError) as exc:
        size_tradeoff(get_muscle("BIClong"), sizes=sizes)
    assert exc.value.field == "sizes"
    one_line(exc.value)


@pytest.mark.parametrize("n_starts", [100000, 0, 65, 2.5, True])
def test_n_starts_outside_1_64_is_refused_instantly(n_starts, no_optimizer):
    bic = get_muscle("BIClong")
    dl = np.linspace(0.0, 0.03, 11)
    for call in (lambda: optimize_design(bic, n_starts=n_starts),
                 lambda: size_tradeoff(bic, n_starts=n_starts),
                 lambda: fit_mechanism(dl, passive_force(bic, dl), n_starts=n_starts)):
        with pytest.raises(ParameterError) as exc:
            call()
        assert exc.value.field == "n_starts" and "[1, 64]" in one_line(exc.value)


# -- design file -------------------------------------------------------------------------

@pytest.fixture
def design_file(tmp_path):
    mech = TriangularSpringMechanism.paper_group7()
    fr = FitRange(0.0, 0.03, "test")
    dl = fr.grid(21)
    m = evaluate_fit(mech, dl, mech.tension_from_extension(dl) * 1.01)
    d = DesignResult.from_fit(mech, m, muscle="BIClong", method="optimize", target="fiber",
                              fit_range=fr)
    return d.save(tmp_path / "d.toml")


def test_design_file_starts_with_its_header_and_loads(design_file):
    text = design_file.read_text()
    first = text.splitlines()[0]
    assert first == HEADER and first.startswith("# nseca design file (written by nseca ")
    assert load_design(design_file).muscle == "BIClong"


def _edit(path: Path, old: str, new: str) -> Path:
    text = path.read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))
    return path


@pytest.mark.parametrize("name", ["Nope!", "", "two words", "1st", "a/b"])
def test_design_muscle_of_bad_form_is_refused_naming_the_key(design_file, name):
    _edit(design_file, 'muscle = "BIClong"', f'muscle = "{name}"')
    with pytest.raises(FileFormatError) as exc:
        load_design(design_file)
    msg = one_line(exc.value)
    assert exc.value.element == "design.muscle" and str(design_file) in msg
    assert repr(name) in msg and "identifier-like" in msg


@pytest.mark.parametrize("name", ["Nope", "glut_med1_r", "ECU_pre-surgery", "my.muscle"])
def test_a_well_formed_unknown_muscle_name_is_accepted(design_file, name):
    _edit(design_file, 'muscle = "BIClong"', f'muscle = "{name}"')
    assert load_design(design_file).muscle == name


@pytest.mark.parametrize(("old", "new", "key", "allowed"), [
    ("k = 4250.0", "k = 1e12", "mechanism.k", "[10, 1e+06] N/m"),
    ("a = 0.01", "a = 1000.0", "mechanism.a", "[0.001, 0.5] m"),
    ("peak_force = ", "peak_force = 1e300 #", "design.peak_force", "[0, 1e+09] N"),
    ("stroke = ", "stroke = 1e3 #", "design.stroke", "[0, 2] m"),
    ("r_squared = ", "r_squared = 7.0 #", "design.r_squared", "<= 1"),
    ('method = "optimize"', 'method = ""', "design.method", "non-empty"),
])
def test_implausible_numbers_in_a_design_file_name_the_key(design_file, old, new, key, allowed):
    _edit(design_file, old, new)
    with pytest.raises(FileFormatError) as exc:
        load_design(design_file)
    msg = one_line(exc.value)
    assert exc.value.element == key and allowed in msg and str(design_file) in msg


def test_saving_a_name_load_design_would_refuse_is_refused_first(tmp_path, design_file):
    d = load_design(design_file)
    bad = DesignResult(**{**d.__dict__, "muscle": "Nope!"})
    with pytest.raises(ParameterError, match="muscle"):
        bad.save(tmp_path / "bad.toml")
    assert not (tmp_path / "bad.toml").exists()


# -- hardware profile --------------------------------------------------------------------

def test_profile_message_has_no_unit_1_and_names_the_key():
    with pytest.raises(ParameterError) as exc:
        HardwareProfile.default().replace(**{"mcu.plant_substeps": 0})
    msg = one_line(exc.value)
    assert msg.endswith("mcu.plant_substeps = 0 is not allowed: must be an integer in "
                        "[1, 100000]")
    with pytest.raises(ParameterError) as exc:
        HardwareProfile.default().replace(**{"reducer.efficiency": 1.5})
    assert one_line(exc.value).endswith("must be in (0.1, 1]")  # no " 1" unit
    with pytest.raises(ParameterError) as exc:
        HardwareProfile.default().replace(**{"cable.stiffness": 1.0})
    assert one_line(exc.value).endswith("must be in (10, 1e+08] N/m")  # units kept


def test_profile_file_error_names_the_file_and_the_key(tmp_path):
    path = tmp_path / "prof.toml"
    for text, key, tail in [
        ("[mcu]\nplant_substeps = 0\n", "mcu.plant_substeps",
         "0 is not allowed: must be an integer in [1, 100000]"),
        ("[motor]\ntorque_constant = 1e9\n", "motor.torque_constant",
         "1000000000.0 is not allowed: must be in [0.0001, 10] N·m/A"),
        ("[rig]\nend_travel_min = 0.0\nend_travel_max = 0.0\n", "rig.end_travel_min",
         "must be < rig.end_travel_max"),
        ("[motor]\nresistnce = 2\n", "motor.resistnce", "unknown key"),
        ("[engine]\nx = 1\n", "engine", "unknown group"),
    ]:
        path.write_text(text)
        with pytest.raises(FileFormatError) as exc:
            HardwareProfile.load(path)
        msg = one_line(exc.value)
        assert exc.value.element == key and str(path) in msg and tail in msg
        assert " 1 " not in msg and not msg.endswith(" 1")


# -- friction identification -------------------------------------------------------------

def _csv(tmp_path, rows) -> Path:
    p = tmp_path / "pairs.csv"
    p.write_text("command,measured\n" + "".join(f"{c},{m}\n" for c, m in rows))
    return p


def test_identical_rows_are_refused(tmp_path, capsys):
    p = _csv(tmp_path, [(5.0, 5.2)] * 4)
    with pytest.raises(FileFormatError) as exc:
        read_pairs_csv(p)
    msg = one_line(exc.value)
    assert exc.value.element == "column command" and "no variation" in msg
    assert "u, v, w" in msg and ">= 4" in msg
    with pytest.raises(ParameterError, match="command levels"):
        fit_friction([5.0] * 4, [5.2] * 4)
    assert main(["identify", "friction", str(p)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and "pairs.csv: column command: no variation" in err


def test_three_levels_are_refused_they_always_fit_exactly(tmp_path):
    p = _csv(tmp_path, [(1.0, 1.1), (2.0, 2.3), (3.0, 3.4), (3.0, 3.5)])
    with pytest.raises(FileFormatError, match="only 3 distinct values"):
        read_pairs_csv(p)


def test_a_1e300_row_is_refused_without_any_warning(tmp_path, capsys):
    p = _csv(tmp_path, [(1.0, 1.2), (2.0, 2.4), (3.0, 1e300), (4.0, 4.8), (5.0, 6.0)])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(FileFormatError) as exc:
            read_pairs_csv(p)
        with pytest.raises(ParameterError, match=r"measured\[2\] = 1e\+300"):
            fit_friction([1.0, 2.0, 3.0, 4.0, 5.0], [1.2, 2.4, 1e300, 4.8, 6.0])
    msg = one_line(exc.value)
    assert exc.value.element == "line 4, column measured" and "[0.001, 100000] N" in msg
    assert main(["identify", "friction", str(p)]) == 2
    err = capsys.readouterr().err
    assert "Warning" not in err and "note:" not in err and "line 4" in err


@pytest.mark.parametrize("row", [(0.0, 1.0), (-1.0, 1.0), (1.0, 2e5), (1e-9, 1.0)])
def test_tensions_outside_the_plausible_range_name_line_and_column(tmp_path, row):
    p = _csv(tmp_path, [(1.0, 1.2), (2.0, 2.4), row, (4.0, 4.8), (5.0, 6.0)])
    with pytest.raises(FileFormatError) as exc:
        read_pairs_csv(p)
    assert exc.value.element.startswith("line 4, column ")


def test_valid_data_fits_without_any_warning():
    f1 = np.arange(2.0, 27.0, 2.0)
    fc = f1 * (1.0 - (-0.4077 * f1**-0.603 + 0.247))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        fit = fit_friction(fc, f1)
        compensation_errors(fit, fc, f1)
    assert fit.compensation_problem() is None


def test_text_mode_says_when_the_fit_cannot_compensate(tmp_path, capsys):
    # measured tension rising while the command falls: Eq. 20 fits exactly, but its
    # forward map decreases, so Eq. 21 has no inverse (compensation_errors raises)
    rows = [(5.0, 2.0), (4.0, 4.0), (3.0, 6.0), (2.0, 8.0), (1.0, 10.0)]
    cmd, meas = np.array(rows).T
    fit = fit_friction(cmd, meas)
    with pytest.raises(ParameterError):
        compensation_errors(fit, cmd, meas)
    assert fit.compensation_problem()
    p = _csv(tmp_path, rows)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert main(["identify", "friction", str(p)]) == 0
    out, err = capsys.readouterr()
    lines = [ln for ln in out.splitlines() if ln.startswith("compensation:")]
    assert len(lines) == 1 and lines[0].startswith("compensation: not possible: ")
    assert "strictly increasing" in lines[0] and err == ""


# -- the document ------------------------------------------------------------------------

def test_docs_plausibility_holds_the_generated_tables():
    script = runpy.run_path(str(ROOT / "scripts" / "plausibility_table.py"))
    doc = (ROOT / "docs" / "plausibility.md").read_text(encoding="utf-8")
    begin, end = script["BEGIN"], script["END"]
    generated = doc.split(begin, 1)[1].split(end, 1)[0]
    assert generated.strip() == script["markdown"]().strip(), (
        "docs/plausibility.md is stale: run scripts/plausibility_table.py --write")
    for field in RANGES:
        assert f"`{field}`" in generated
    for row in HardwareProfile.default().describe():
        assert f"`{row['group']}.{row['field']}`" in generated
