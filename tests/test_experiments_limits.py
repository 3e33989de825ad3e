"""Physical limits first (docs/conventions.md, "Physical limits"): the bounds from the
hardware profile and the design."""

from __future__ import annotations

import json

import pytest

from nseca.actuator import HardwareProfile
from nseca.cli import main
from nseca.sim.experiments.limits import run_limits
from nseca.sim.experiments.setup import ExperimentSetup


def test_limits_against_closed_forms():
    setup = ExperimentSetup()
    r = run_limits(setup)
    # the bounds are the true (drawn) plant's, not the nominal profile's the controllers get
    pr = setup.plant().profile
    assert setup.bound_inputs()[0] == pr
    assert pr.motor.torque_constant != HardwareProfile.default().motor.torque_constant
    # no-load speed: V = R·i + k·ω with k·i = τ_c + b·ω (closed form, the true plant's)
    m = pr.motor
    k = m.torque_constant
    omega = (pr.driver.supply_voltage - m.resistance * m.coulomb_friction / k) \
        / (k + m.resistance * m.viscous_friction / k)
    assert omega == pytest.approx(pr.no_load_speed, rel=1e-12)
    assert r.max_motor_speed_rad_s == pytest.approx(omega, rel=1e-12)
    # cable speed = ω·r/k_gear (Eq. 18)
    assert r.max_cable_speed_m_s == pytest.approx(omega * pr.wheel.radius / pr.reducer.ratio,
                                                  rel=1e-12)
    assert pr.wheel.radius == 0.003 and pr.reducer.ratio == 100.0
    # the step can never be faster than the travel at full no-load cable speed (a strict
    # lower bound: acceleration takes time); and the bound must be below the paper's
    assert r.min_step_time_s > r.travel_m / r.max_cable_speed_m_s
    assert r.min_step_time_s < 1.1 * r.travel_m / r.max_cable_speed_m_s  # accel ≪ cruise
    assert r.paper_step_possible and r.paper_step_time_s == pytest.approx(0.65)
    # friction shortens the travel (end tension > spring side while loading)
    assert r.min_step_time_frictionless_s > r.min_step_time_s


def test_a_slow_motor_makes_the_papers_step_impossible():
    slow = HardwareProfile.default().replace(**{"motor.torque_constant": 0.06})
    r = run_limits(ExperimentSetup(profile=slow))
    assert not r.paper_step_possible
    assert r.paper_step_ratio_to_bound < 1.0


def test_cli_limits_json(capsys):
    assert main(["experiment", "limits", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    for key in ("max_cable_speed_m_s", "max_tension_rate_n_s", "min_step_time_s",
                "paper_step_possible"):
        assert key in d
    assert d["paper_step_possible"] is True
