"""The winding's two-node thermal model (nseca.hardware.thermal): closed forms against a
numerical integration and against their own definitions, and the profile's thermal group.

Tolerances: scipy's ``solve_ivp`` (DOP853) run at rtol 1e-12, atol 1e-12 K agrees with
the closed-form step response to rtol 1e-9 (on the temperatures in °C, atol 1e-9 K) and
reaches T_max at the closed form's hold time to rtol 1e-9 (its event, located on the
dense-output interpolant, to 1e-6); identities (steady state, inverses) hold to 1e-9
relative or better.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from nseca.errors import FileFormatError, ParameterError
from nseca.hardware import HardwareProfile
from nseca.hardware.thermal import ThermalModel

PROFILE = HardwareProfile.default()
MODEL = ThermalModel.from_profile(PROFILE)
#: α = 0: the resistance held at its 25 °C value
COLD = dataclasses.replace(MODEL, alpha=0.0)


def _integrate(model: ThermalModel, current: float, t_end: float, **kw):
    y0 = [model.t_ambient, model.t_ambient]
    return solve_ivp(model.derivatives, (0.0, t_end), y0, args=(current,), method="DOP853",
                     rtol=1e-12, atol=1e-12, **kw)


@pytest.mark.parametrize("model", [MODEL, COLD], ids=["copper", "alpha0"])
@pytest.mark.parametrize("current", [0.5, 1.5, 3.0, 8.0])
def test_step_response_matches_solve_ivp(model, current):
    # 8 A with copper's coefficient runs away (no steady state): the same closed form
    t = np.array([0.0, 0.1, 1.0, 5.0, 12.0, 60.0, 300.0, 2000.0])
    sol = _integrate(model, current, float(t[-1]), t_eval=t)
    tw, th = model.step_response(current, t)
    np.testing.assert_allclose(tw, sol.y[0], rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(th, sol.y[1], rtol=1e-9, atol=1e-9)
    assert tw[0] == model.t_ambient and th[0] == model.t_ambient


@pytest.mark.parametrize("model", [MODEL, COLD], ids=["copper", "alpha0"])
@pytest.mark.parametrize("current", [1.8, 3.0, 6.0])
def test_hold_time_matches_the_integrators_event(model, current):
    t_hold = model.hold_time(current)
    assert math.isfinite(t_hold)

    def reach(t, y, i):
        return y[0] - model.t_max
    reach.terminal = True
    # the integrator at the hold time reaches T_max (the root, to the state tolerance)
    sol = _integrate(model, current, t_hold, t_eval=[0.999 * t_hold, t_hold])
    assert sol.y[0, -1] == pytest.approx(model.t_max, rel=1e-9)
    assert sol.y[0, 0] < model.t_max
    # its event, located on the dense-output interpolant (less accurate: 1e-6)
    sol = _integrate(model, current, 10 * t_hold + 100, events=reach)
    assert sol.t_events[0].size == 1
    assert t_hold == pytest.approx(float(sol.t_events[0][0]), rel=1e-6)
    assert float(model.winding_temperature(current, t_hold)) == pytest.approx(model.t_max,
                                                                               rel=1e-12)


def test_continuous_current_is_the_steady_state_identity():
    for model in (MODEL, COLD):
        i = model.continuous_current
        assert model.steady_temperature(i) == pytest.approx(model.t_max, rel=1e-12)
        r = model.hot_resistance
        assert i == pytest.approx(math.sqrt((model.t_max - model.t_ambient)
                                            / (r * (model.r_th1 + model.r_th2))), rel=1e-15)
        assert model.hold_time(i) == math.inf and model.hold_time(0.9 * i) == math.inf
        assert math.isfinite(model.hold_time(1.01 * i))
    # α = 0: the resistance at 25 °C, the plain formula
    c = COLD
    assert c.continuous_current == pytest.approx(
        math.sqrt((c.t_max - c.t_ambient) / (c.resistance * (c.r_th1 + c.r_th2))), rel=1e-15)
    assert MODEL.continuous_current < COLD.continuous_current  # a hot winding heats more


def test_steady_state_is_the_long_time_limit():
    for i in (0.5, 1.0, MODEL.continuous_current):
        t_inf = 200 * MODEL.tau_h
        assert float(MODEL.winding_temperature(i, t_inf)) == pytest.approx(
            MODEL.steady_temperature(i), rel=1e-9)
        # the closed form's steady state: θ_w = p0·ΣR/(1 − g·ΣR)
        rs = MODEL.r_th1 + MODEL.r_th2
        p0 = MODEL.resistance_at(MODEL.t_ambient) * i * i
        g = MODEL.alpha * MODEL.resistance * i * i
        assert MODEL.steady_temperature(i) - MODEL.t_ambient == pytest.approx(
            p0 * rs / (1 - g * rs), rel=1e-12)


def test_runaway_and_monotone_response():
    # above g·ΣR = 1 the copper runs away: no steady state, a finite hold time
    rs = MODEL.r_th1 + MODEL.r_th2
    i_run = math.sqrt(1.0 / (MODEL.alpha * MODEL.resistance * rs))
    assert MODEL.steady_temperature(1.01 * i_run) == math.inf
    assert math.isfinite(MODEL.hold_time(1.01 * i_run))
    # the step response rises monotonically (A is Metzler, b ≥ 0)
    t = np.linspace(0, 5000, 2001)
    for i in (0.5, 2.0, 1.01 * i_run):
        tw, th = MODEL.step_response(i, t)
        assert np.all(np.diff(tw) >= 0) and np.all(np.diff(th) >= 0)


def test_current_for_duration_inverts_hold_time():
    prev = math.inf
    for d in (0.5, 1.0, 10.0, 60.0, 600.0, 3600.0):
        i = MODEL.current_for_duration(d)
        assert MODEL.continuous_current < i < prev
        assert MODEL.hold_time(i) == pytest.approx(d, rel=1e-9)
        prev = i
    # short pulses: nearly adiabatic winding, i² ≈ C_w·ΔT/(R·t) (the housing barely warms)
    d = 1e-3
    i = COLD.current_for_duration(d)
    adiabatic = math.sqrt(COLD.c_w * (COLD.t_max - COLD.t_ambient) / (COLD.resistance * d))
    assert i == pytest.approx(adiabatic, rel=1e-3)
    with pytest.raises(ParameterError):
        MODEL.current_for_duration(0.0)


def test_profile_thermal_group_has_units_ranges_and_reasons(tmp_path):
    rows = [r for r in PROFILE.describe() if r["group"] == "thermal"]
    assert {r["field"] for r in rows} == {
        "winding_housing_resistance", "housing_ambient_resistance", "winding_time_constant",
        "housing_time_constant", "max_winding_temperature", "ambient_temperature",
        "resistance_temperature", "copper_coefficient"}
    units = {r["field"]: r["unit"] for r in rows}
    assert units["winding_housing_resistance"] == "K/W" and units["winding_time_constant"] == "s"
    assert units["max_winding_temperature"] == "°C"
    assert all("datasheet" in r["reason"] for r in rows
               if r["field"].endswith(("resistance", "constant", "max_winding_temperature")))
    # the ranges keep T_max above the ambient: any valid profile has a continuous current
    lo_max = next(r["min"] for r in rows if r["field"] == "max_winding_temperature")
    hi_amb = next(r["max"] for r in rows if r["field"] == "ambient_temperature")
    assert lo_max > hi_amb
    # a file's bad value names the key and the range
    path = tmp_path / "p.toml"
    path.write_text("[thermal]\nhousing_ambient_resistance = 0\n")
    with pytest.raises(FileFormatError) as exc:
        HardwareProfile.load(path)
    assert exc.value.element == "thermal.housing_ambient_resistance"
    assert "K/W" in str(exc.value)
    # a datasheet's values replace the defaults
    path.write_text("[thermal]\nwinding_housing_resistance = 2.5\nmax_winding_temperature = 155\n")
    p = HardwareProfile.load(path)
    m = ThermalModel.from_profile(p)
    assert (m.r_th1, m.t_max) == (2.5, 155.0)
    assert m.continuous_current > MODEL.continuous_current


def test_default_continuous_current_is_near_the_rated_current():
    rated = PROFILE.motor.rated_torque / PROFILE.motor.torque_constant
    assert MODEL.continuous_current == pytest.approx(rated, rel=0.15)
