"""Hardware profile (TOML round trip, validation) and the physical limits it implies."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nseca.actuator import HardwareProfile
from nseca.actuator.limits import (
    max_cable_speed,
    max_motor_speed,
    min_step_time,
    physical_limits,
)
from nseca.errors import FileFormatError, ParameterError
from nseca.mechanism import PulleyFriction, TriangularSpringMechanism


def test_default_is_the_papers_parts():
    p = HardwareProfile.default()
    assert p.reducer.ratio == 100.0  # paper §3.1
    assert p.wheel.radius == 0.003  # 6 mm diameter
    assert p.driver.supply_voltage == 24.0
    # mN·m, not N·m: docs/conventions.md, "Erratum: rated torque"
    assert p.motor.rated_torque == pytest.approx(27.28e-3)
    assert p.spring_sensor.stroke == 0.05 and p.spring_sensor.linearity == 0.001  # KSF50
    assert p.tension_sensor.range == pytest.approx(20 * 9.80665)  # BSLS-1 ±20 kg
    assert p.tension_sensor.precision == 0.0003
    assert p.mcu.control_rate == 1000.0
    # every field has a reason written down
    assert all(len(row["reason"]) > 20 for row in p.describe())


def test_toml_round_trip_is_exact(tmp_path):
    p = HardwareProfile.default().replace(**{"motor.resistance": 2.0 / 3.0,
                                             "cable.stiffness": 12345.678901234567})
    path = tmp_path / "prof.toml"
    p.save(path)
    text = path.read_text()
    assert "# [Ω] interphase" in text  # unit and reason written beside each value
    assert HardwareProfile.load(path) == p  # repr floats: lossless


def test_partial_toml_keeps_defaults(tmp_path):
    path = tmp_path / "partial.toml"
    path.write_text("[motor]\nresistance = 2.5\n[driver]\ncurrent_limit = 2\n")
    p = HardwareProfile.load(path)
    assert p.motor.resistance == 2.5 and p.driver.current_limit == 2.0
    assert p.motor.inductance == HardwareProfile.default().motor.inductance


@pytest.mark.parametrize(("text", "element"), [
    ("[motor]\nresistance = 'abc'\n", "motor.resistance"),
    ("[motor]\nresistnce = 2.0\n", "motor.resistnce"),
    ("[engine]\nx = 1\n", "engine"),
    ("[motor\nresistance = 2\n", "<toml>"),
])
def test_bad_toml_names_file_and_key(tmp_path, text, element):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(FileFormatError) as exc:
        HardwareProfile.load(path)
    assert str(path) in str(exc.value) and element in str(exc.value)


@pytest.mark.parametrize(("key", "value"), [
    ("motor.resistance", -1.0), ("motor.inductance", 0.0), ("reducer.efficiency", 1.5),
    ("cable.stiffness", math.inf), ("spring_sensor.adc_bits", 12.5),
    ("driver.current_limit", math.nan), ("spring_sensor.adc_bits", math.inf),
    ("encoder.counts_per_rev", math.nan), ("tension_sensor.adc_bits", 1e300),
])
def test_non_physical_values_are_rejected(key, value):
    with pytest.raises(ParameterError) as exc:
        HardwareProfile.default().replace(**{key: value})
    msg = str(exc.value)
    assert key.split(".")[1] in msg  # names the field ...
    assert repr(value) in msg  # ... and the value


def test_out_of_range_value_from_toml(tmp_path):
    path = tmp_path / "neg.toml"
    path.write_text("[motor]\nresistance = -2.0\n")
    with pytest.raises(FileFormatError) as exc:
        HardwareProfile.load(path)
    msg = str(exc.value)
    # names the key as written in the file, the value, the allowed range and the file
    assert exc.value.element == "motor.resistance"
    assert "-2.0" in msg and "(0.01, 100] Ω" in msg
    assert str(path) in msg


def test_every_field_survives_a_toml_round_trip(tmp_path):
    # Every field set to an arbitrary in-range value (17 significant digits, log-uniform
    # over its allowed range): save → load gives back exactly the same profile.
    rng = np.random.default_rng(7)
    changes = {}
    for row in HardwareProfile.default().describe():
        lo, hi = float(row["min"]), float(row["max"])
        if row["group"] == "rig":  # keep min < 0 < max
            lo, hi = (lo, -1e-3) if row["field"] == "end_travel_min" else (1e-3, hi)
        if isinstance(row["value"], int):
            v = int(rng.integers(int(lo) + 1, min(int(hi), 2**20) + 1))
        elif lo > 0:
            v = float(np.exp(rng.uniform(np.log(lo), np.log(hi))))
        else:
            v = float(rng.uniform(lo, hi)) * (1 - 1e-9)
        changes[f"{row['group']}.{row['field']}"] = v
    p = HardwareProfile.default().replace(**changes)
    assert all(p.to_dict()[k.split(".")[0]][k.split(".")[1]] == v for k, v in changes.items())
    path = tmp_path / "all.toml"
    p.save(path)
    assert HardwareProfile.load(path) == p
    assert HardwareProfile.from_dict(p.to_dict()) == p


def test_speed_limits_closed_form():
    p = HardwareProfile.default()
    m = p.motor
    # no load: V = R·i + k·ω, k·i = τ_c + b·ω  (independent algebra)
    w = (p.driver.supply_voltage - m.resistance * m.coulomb_friction / m.torque_constant) / (
        m.torque_constant + m.resistance * m.viscous_friction / m.torque_constant)
    assert max_motor_speed(p) == pytest.approx(w, rel=1e-12)
    assert p.no_load_speed == pytest.approx(w, rel=1e-12)
    assert max_cable_speed(p) == pytest.approx(w * 0.003 / 100, rel=1e-12)
    # the paper's motor class: ≥ 8000 rpm no-load (docs/conventions.md, "Physical limits")
    assert w * 60 / (2 * math.pi) > 8000


@pytest.mark.parametrize("mech", [TriangularSpringMechanism.paper_group7(),
                                  TriangularSpringMechanism.paper_stated()])
def test_paper_step_is_physically_possible(mech):
    # docs/conventions.md, "Physical limits": 0.6 → 20 N needs ≈ 9–17 mm of cable
    # (mechanism extension, depending on the mechanism), and the paper reached 20 N 0.65 s
    # after the command: the profile must allow that (bound < 0.65 s), with or without
    # the paper's friction.
    p = HardwareProfile.default()
    for fr in (None, PulleyFriction.paper()):
        b = min_step_time(p, mech, 0.6, 20.0, friction=fr)
        assert b.min_step_time < 0.65
        assert 0.004 < b.travel < 0.018
    lim = physical_limits(p, mech)
    dl = mech.extension(mech.xi_from_tension(20.0)) - mech.extension(mech.xi_from_tension(0.6))
    assert 0.009 <= dl + (20.0 - 0.6) / p.cable.stiffness <= 0.018
    # the bound can't beat pure travel at top speed, and is close to it (accel ≈ ms)
    assert lim.min_step_time >= lim.travel / lim.max_cable_speed
    assert lim.min_step_time < 1.1 * lim.travel / max_cable_speed(p, 20.0)


def test_min_step_time_against_constant_speed_integral():
    # Independent reference: with negligible inertia the time-optimal motion runs at
    # the load-dependent top speed: t = ∫ ds / v_max(F(s)).
    p = HardwareProfile.default().replace(**{"motor.rotor_inertia": 1e-10,
                                             "reducer.inertia": 0.0, "wheel.inertia": 0.0})
    mech = TriangularSpringMechanism.paper_group7()
    b = min_step_time(p, mech, 0.6, 20.0)
    import numpy as np

    f = np.linspace(0.6, 20.0, 4001)
    s = mech.extension(mech.xi_from_tension(f)) + f / p.cable.stiffness
    v = np.array([max_cable_speed(p, x) for x in f])
    t_ref = np.trapezoid(1.0 / v, s)
    assert b.min_step_time == pytest.approx(t_ref, rel=1e-3)  # grid/accel ≪ 0.1 %


def test_bad_step_request():
    with pytest.raises(ParameterError, match="f0"):
        min_step_time(HardwareProfile.default(), TriangularSpringMechanism.paper_group7(),
                      20.0, 0.6)
