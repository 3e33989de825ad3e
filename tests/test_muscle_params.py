"""MuscleParameters validation, the arm26 library and the .osim reader."""

from __future__ import annotations

import math
import warnings

import pytest

from nseca.errors import FileFormatError, ParameterError
from nseca.muscle import (
    ARM26_MUSCLES,
    Muscle,
    MuscleParameters,
    OsimCompatibilityWarning,
    get_muscle,
    load_osim,
)
from shared_data import ARM26


def test_opensim_defaults_for_absent_values():
    p = MuscleParameters(name="m")
    # OpenSim 4.6's Thelen2003Muscle() defaults (read from opensim 4.6 when this was written)
    assert (p.max_isometric_force, p.optimal_fiber_length, p.tendon_slack_length) == (
        1000.0, 0.1, 0.2)
    assert (p.fmax_tendon_strain, p.fmax_muscle_strain, p.kshape_active, p.kshape_passive,
            p.af, p.flen, p.fv_linear_extrap_threshold) == (0.04, 0.6, 0.45, 5.0, 0.25, 1.4, 0.95)
    assert (p.activation_time_constant, p.deactivation_time_constant, p.minimum_activation,
            p.min_control) == (0.015, 0.05, 0.01, 0.01)
    assert p.maximum_pennation_angle == math.acos(0.1)
    assert MuscleParameters.from_dict(p.to_dict()) == p
    assert p.opensim_issues() == ()


@pytest.mark.parametrize(
    ("field", "value", "allowed"),
    [
        ("max_isometric_force", -624.3, "in (0, 100000] N"),
        ("max_isometric_force", 1e308, "in (0, 100000] N"),
        ("max_isometric_force", float("nan"), "finite"),
        ("optimal_fiber_length", 0.0, "in [0.001, 1] m"),
        ("tendon_slack_length", -1.0, "in (0, 2] m"),
        ("tendon_slack_length", 0.0, "in (0, 2] m"),
        ("pennation_angle_at_optimal", math.pi / 2, "π/2"),
        ("max_contraction_velocity", 0.0, "in [1, 50] l_opt/s"),
        ("deactivation_time_constant", 0.0, "in [0.0001, 1] s"),
        ("flen", 1.0, "in (1, 3]"),
        ("fv_linear_extrap_threshold", 0.5, "1/flen"),
        ("minimum_activation", 1.0, "in [0, 0.5]"),
        ("kshape_passive", True, "real number"),
        ("af", "0.3", "real number"),
    ],
)
def test_bad_parameters_name_field_value_and_range(field, value, allowed):
    with pytest.raises(ParameterError) as exc:
        MuscleParameters(name="BIClong", **{field: value})
    msg = str(exc.value)
    assert exc.value.field == field and field in msg and allowed in msg
    assert repr(value)[:6] in msg or str(value)[:6] in msg


def test_parameters_are_frozen_and_from_dict_checks_keys():
    p = get_muscle("BIClong").params
    with pytest.raises(AttributeError):
        p.max_isometric_force = 1.0  # type: ignore[misc]
    with pytest.raises(ParameterError, match="Vmax"):
        MuscleParameters.from_dict({"name": "x", "Vmax": 10})
    with pytest.raises(ParameterError, match="name"):
        MuscleParameters(name="")
    with pytest.raises(ParameterError, match="params"):
        Muscle("BIClong")  # type: ignore[arg-type]


def test_library_has_the_six_arm26_muscles_equal_to_the_file():
    assert ARM26_MUSCLES == ("BIClong", "BICshort", "BRA", "TRIlong", "TRIlat", "TRImed")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        from_file = load_osim(ARM26)
    assert set(from_file) == set(ARM26_MUSCLES)
    for name in ARM26_MUSCLES:
        m = get_muscle(name)
        assert m.params == from_file[name].params
        assert m.notes  # minimum_activation 0 and min_control 1e-5 are reported
    b = get_muscle("BIClong").params
    assert (b.max_isometric_force, b.optimal_fiber_length, b.tendon_slack_length) == (
        624.3, 0.1157, 0.2723)


def test_unknown_muscle_lists_the_names():
    with pytest.raises(ParameterError) as exc:
        get_muscle("biceps")
    msg = str(exc.value)
    assert "'biceps'" in msg and all(n in msg for n in ARM26_MUSCLES)


def test_load_osim_reports_what_opensim_rejects_without_changing_it():
    with pytest.warns(OsimCompatibilityWarning) as rec:
        muscles = load_osim(ARM26)
    text = " ".join(str(w.message) for w in rec)
    assert "minimum_activation < 0.01" in text and "min_control" in text and "BIClong=0" in text
    for m in muscles.values():
        assert m.params.minimum_activation == 0.0 and m.params.min_control == 1e-5
        assert len(m.notes) == 2 and m.source.endswith("arm26.osim")


def _write(tmp_path, text, name="m.osim"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_truncated_and_malformed_files(tmp_path):
    full = ARM26.read_text()
    cut = _write(tmp_path, full[: len(full) // 2], "cut.osim")
    with pytest.raises(FileFormatError) as exc:
        load_osim(cut)
    assert "cut.osim" in str(exc.value) and "line" in exc.value.element
    assert "truncated" in str(exc.value)
    with pytest.raises(FileFormatError, match="no such file"):
        load_osim(tmp_path / "absent.osim")
    with pytest.raises(FileFormatError, match="OpenSimDocument"):
        load_osim(_write(tmp_path, "<Model/>"))
    with pytest.raises(FileFormatError, match="no Model"):
        load_osim(_write(tmp_path, "<OpenSimDocument/>"))
    with pytest.raises(FileFormatError, match="Millard2012EquilibriumMuscle"):
        load_osim(_write(tmp_path, "<OpenSimDocument><Model><ForceSet><objects>"
                         "<Millard2012EquilibriumMuscle name='x'/></objects></ForceSet>"
                         "</Model></OpenSimDocument>"))


def test_bad_property_values_name_the_element(tmp_path):
    bad = ARM26.read_text().replace("<max_isometric_force>624.3</max_isometric_force>",
                                    "<max_isometric_force>-624.3</max_isometric_force>", 1)
    with pytest.raises(FileFormatError) as exc:
        load_osim(_write(tmp_path, bad))
    msg = str(exc.value)
    assert "max_isometric_force" in exc.value.element and "-624.3" in msg
    assert "(0, 100000] N" in msg
    nan = ARM26.read_text().replace("<optimal_fiber_length>0.1157</optimal_fiber_length>",
                                    "<optimal_fiber_length>abc</optimal_fiber_length>", 1)
    with pytest.raises(FileFormatError, match="'abc' is not a number"):
        load_osim(_write(tmp_path, nan))


def test_absent_properties_take_defaults_section_then_opensim_defaults(tmp_path):
    text = """<OpenSimDocument Version="40000"><Model name="t">
      <defaults><Thelen2003Muscle name="default"><Af>0.3</Af></Thelen2003Muscle></defaults>
      <ForceSet><objects>
        <Thelen2003Muscle name="a"><max_isometric_force>100</max_isometric_force>
          <minimum_activation>0.02</minimum_activation><min_control>0.02</min_control>
        </Thelen2003Muscle>
      </objects></ForceSet></Model></OpenSimDocument>"""
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing to report for this file
        muscles = load_osim(_write(tmp_path, text))
    assert list(muscles) == ["a"]
    p = muscles["a"].params
    assert p.max_isometric_force == 100.0 and p.af == 0.3 and p.flen == 1.4
    assert muscles["a"].notes == ()
