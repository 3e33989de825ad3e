"""The pulley's viscous damping from sliding ramps at two rates (nseca.identify.damping),
the unloading branch's own type (nseca.mechanism.UnloadingFriction), and their use by the
improved controller's observer and feedforward."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from nseca.control.model import ControllerModel
from nseca.control.reference import build_table, isometric_length_reference
from nseca.errors import ParameterError
from nseca.identify.damping import damping_lever, fit_pulley_damping
from nseca.identify.friction import fit_unloading_friction
from nseca.mechanism import PulleyFriction, TriangularSpringMechanism, UnloadingFriction

LEVELS = np.arange(2.0, 27.0, 2.0)
MECH = TriangularSpringMechanism.paper_group7()


def test_damping_lever_is_one_over_spring_slope_times_cos_sum():
    # closed form: a pulley sliding at ξ̇ = Ḟ_c/|dF_c/dξ| loses c_p·ξ̇/S of end tension
    xi = np.asarray(MECH.xi_from_tension(LEVELS))
    expected = 1.0 / (np.abs(MECH.dtension_dxi(xi)) * np.abs(MECH.dextension_dxi(xi)))
    np.testing.assert_allclose(MECH.damping_lever(xi), expected, rtol=1e-12)
    # and by finite differences of the mechanism's own maps: dξ per N, cos-sum at ξ
    h = 1e-3
    dxi = (np.asarray(MECH.xi_from_tension(LEVELS + h))
           - np.asarray(MECH.xi_from_tension(LEVELS - h))) / (2 * h)
    s = np.asarray(MECH.cos_alpha(xi)) + np.asarray(MECH.cos_beta(xi))
    np.testing.assert_allclose(damping_lever(MECH, LEVELS), np.abs(dxi) / s, rtol=1e-6)


def test_damping_lever_is_nan_beyond_the_peak_tension():
    lam = damping_lever(MECH, [10.0, MECH.peak_tension * 1.01])
    assert np.isfinite(lam[0]) and np.isnan(lam[1])


def test_fit_recovers_damping_and_static_branches_exactly():
    # constructed measurements: T = T_static ± c_p·λ·r on both branches, two rates
    lam = damping_lever(MECH, LEVELS)
    up_s, down_s = 1.2 * LEVELS, 1.05 * LEVELS
    rates = np.array([20.0, 10.0])
    cp = 23.0
    up = up_s[None, :] + cp * lam[None, :] * rates[:, None]
    down = down_s[None, :] - cp * lam[None, :] * rates[:, None]
    fit = fit_pulley_damping(lam, rates, up, down)
    assert fit.pulley_damping == pytest.approx(cp, rel=1e-12)
    np.testing.assert_allclose(fit.loading, up_s, atol=1e-12)
    np.testing.assert_allclose(fit.unloading, down_s, atol=1e-12)
    assert fit.rmse_n == pytest.approx(0.0, abs=1e-12) and fit.n_points == 2 * LEVELS.size


def test_fit_leaves_out_unmeasured_levels_and_never_goes_negative():
    lam = damping_lever(MECH, LEVELS)
    rates = [20.0, 10.0]
    up = np.vstack([LEVELS + 0.1, LEVELS + 0.05])
    down = np.vstack([LEVELS - 0.1, LEVELS - 0.05])
    up[1, 3] = np.nan  # level 8 N missed on the slow ramp
    fit = fit_pulley_damping(lam, rates, up, down)
    assert fit.n_points == 2 * LEVELS.size - 1
    assert np.isfinite(fit.loading[3])  # the fast ramp's value, shifted
    # a difference of the wrong sign (slower ramp above the faster) is no damping
    fit0 = fit_pulley_damping(lam, rates, up[::-1], down[::-1])
    assert fit0.pulley_damping == 0.0


@pytest.mark.parametrize("rates", [[20.0, 20.0], [20.0, -1.0], [20.0], [np.nan, 5.0]])
def test_fit_refuses_rates_that_cannot_separate_damping(rates):
    lam = damping_lever(MECH, LEVELS)
    data = np.vstack([LEVELS, LEVELS])
    with pytest.raises(ParameterError, match="rates"):
        fit_pulley_damping(lam, rates, data, data)


def test_fit_names_a_wrong_shape():
    lam = damping_lever(MECH, LEVELS)
    with pytest.raises(ParameterError, match="unloading"):
        fit_pulley_damping(lam, [20.0, 10.0], np.vstack([LEVELS, LEVELS]), LEVELS)


@pytest.mark.parametrize("cp", [5.0, 25.0, 50.0])
def test_identification_recovers_the_plants_pulley_damping(cp):
    # the sliding ramps on the nominal plant with c_p set: the fit sees only the tension
    # sensor and the KSF50; within 10 % of the plant's c_p (measured: 5.23, 23.6, 46.1 —
    # the loop's own lag behind the ramp and the sensor noise make up the rest)
    from nseca.sim.experiments.identification import sliding_branches
    from nseca.sim.experiments.setup import ExperimentSetup

    st = ExperimentSetup(plant_seed=None)
    st = replace(st, profile=st.profile.replace(**{"pulley.damping": cp}))
    _lv, fit = sliding_branches(st, st.nominal_model())
    assert fit.pulley_damping == pytest.approx(cp, rel=0.10)


# -- the unloading branch ------------------------------------------------------------

#: A plant's identified unloading branch (64 plants of seed 1, plant 44: a spring 14 %
#: stiffer than the controller's) that the loading branch's monotonicity rule refuses.
PLANT44 = (2.95e-7, 2.485, -0.1282)


def test_an_unloading_fit_the_loading_rule_refuses_is_a_valid_unloading_branch():
    u, v, w = PLANT44
    with pytest.raises(ParameterError):
        PulleyFriction(u, v, w)  # Eq. 21's inverse could not exist: not its branch
    t = LEVELS * 1.15
    fc = t * (1.0 + (u * t**v + w))  # the unloading form F_c = T·(1 + k1u(T))
    fit = fit_unloading_friction(fc, t)
    branch = fit.friction
    assert isinstance(branch, UnloadingFriction)
    np.testing.assert_allclose(branch.k1(t), u * t**v + w, rtol=1e-6, atol=1e-9)
    # the controller's model inverts it: the band's unloading edge at F_c is T again
    model = ControllerModel(mechanism=MECH, friction=PulleyFriction.paper(),
                            unloading_friction=branch)
    np.testing.assert_allclose(model.end_tension_unloading(fc), t, rtol=2e-3)


def test_unloading_friction_checks_its_fields():
    with pytest.raises(ParameterError, match="k1_max"):
        UnloadingFriction(0.1, -0.5, 0.1, k1_max=1.0)
    with pytest.raises(ParameterError, match="w"):
        UnloadingFriction(0.1, -0.5, float("nan"))
    d = UnloadingFriction(*PLANT44).to_dict()
    assert UnloadingFriction.from_dict(d) == UnloadingFriction(*PLANT44)


# -- the damping in the controller ---------------------------------------------------

def test_feedforward_asks_the_static_branch_for_the_command_less_the_damping():
    # a 40 N/s ramp: with c_p the planned spring-side tension F_c satisfies
    # T_static(F_c) + c_p·λ(F_c)·Ḟ_c = F (to the one correction's order, D·dD/dF)
    model = ControllerModel(mechanism=MECH, friction=PulleyFriction.paper(),
                            pulley_damping=25.0)
    dt = 1e-3
    f = np.clip(1.0 + 40.0 * np.arange(600) * dt, None, 20.0)
    table = np.asarray(build_table(model, f, isometric_length_reference(f.size), dt,
                                   feedforward=True))
    dl_ff = table[:, 2]
    fc = np.asarray(MECH.tension_from_extension(dl_ff - f / model.cable_stiffness))
    d = model.damping_tension(fc, np.gradient(fc, dt))
    t_dyn = model.end_tension_loading(fc) + d
    ramp = slice(50, 400)  # sliding on the loading branch, away from the ends
    assert np.all(d[ramp] > 0.05)  # ≈ 0.12 N at 40 N/s
    np.testing.assert_allclose(t_dyn[ramp], f[ramp], atol=2e-3)
    # without damping the same plan holds the static branch at F
    plain = replace(model, pulley_damping=0.0)
    t0 = np.asarray(build_table(plain, f, isometric_length_reference(f.size), dt,
                                feedforward=True))[:, 2]
    fc0 = np.asarray(MECH.tension_from_extension(t0 - f / model.cable_stiffness))
    np.testing.assert_allclose(plain.end_tension_loading(fc0)[ramp], f[ramp], atol=1e-6)


def test_improved_estimate_follows_the_true_tension_through_a_step():
    # physics of the observer on a real plant: during the step's slide (pulley at
    # ≈ 15 mm/s, its damping ≈ 0.2 N of tension) and at rest after it, the estimate
    # stays within 0.06 N of the plant's true tension (measured ≤ 0.025 N); with the
    # damping left out it is off by ≈ 0.1 N while sliding
    from nseca.sim.experiments.setup import ExperimentSetup
    from nseca.sim.experiments.step import step_response

    st = ExperimentSetup(plant_seed=None)
    assert st.identified_model("improved").pulley_damping > 10.0
    log, _m = step_response(st, "improved")
    t = log.t
    err = np.asarray(log["tension"]) - np.asarray(log["ctrl_force_est"])
    sliding = (t > 0.3) & (t < 0.6)
    rest = t > 1.0
    assert np.max(np.abs(err[sliding])) < 0.06
    assert np.max(np.abs(err[rest])) < 0.06


def _observer_run(gains, deflection):
    """The improved controller's sliding state per tick for constructed readings: the
    motor and the end still, the KSF50 reading ``deflection`` [m] per tick."""
    from nseca.control.force import ForceController, S
    from nseca.interface import SensorSample

    model = ControllerModel(mechanism=MECH, friction=PulleyFriction.paper(),
                            unloading_friction=None)
    n = deflection.size
    table = build_table(model, np.full(n, 10.0), isometric_length_reference(n), 1e-3,
                        feedforward=True)
    ctl = ForceController(model, table, gains, dt=1e-3, observer=True)
    out = np.zeros(n)
    for k in range(n):
        s = SensorSample(k * 1e-3, float(deflection[k]), 0.0, 0.0)
        if k == 0:
            ctl.reset(s)
        ctl.step(s)
        out[k] = ctl.state[S.sliding]
    return out


def test_a_slow_slide_is_caught_by_the_drift_from_the_sticking_point():
    from nseca.sim.experiments.gains import IMPROVED_GAINS

    d0 = MECH.b - float(MECH.xi_from_tension(10.0))
    n, start, rate = 400, 100, 2e-4  # 0.2 mm/s: 0.2 µm per tick, 10× below the tick test
    defl = np.full(n, d0)
    defl[start:] += rate * 1e-3 * np.arange(n - start)  # compressing: a loading slide
    sl = _observer_run(IMPROVED_GAINS, defl)
    assert np.all(sl[:start] == 0)
    first = start + int(np.flatnonzero(sl[start:] != 0)[0])
    assert sl[first] == 1
    # ξ̂ (20 ms behind the reading) must have left the sticking point by 8 µm:
    # 40 ticks of motion plus the 20-tick lag, give or take the filter's start
    assert 40 <= first - start <= 90
    # without the drift test the per-tick test (2 µm per tick) never sees this slide
    none = _observer_run(IMPROVED_GAINS.replace(slide_drift=0.0), defl)
    assert np.all(none == 0)


def test_compensation_errors_refuse_an_unloading_fit_by_name():
    from nseca.identify.friction import compensation_errors

    u, v, w = PLANT44
    t = LEVELS * 1.15
    fit = fit_unloading_friction(t * (1.0 + (u * t**v + w)), t)
    with pytest.raises(ParameterError, match="fit"):
        compensation_errors(fit, fit.command, fit.measured)


def test_a_replanned_table_is_restored_when_the_next_run_has_no_reading():
    # replan rewrites the table in place from the first reading; a later run whose first
    # reading is not finite runs on the table as given, not on the last run's replan
    from functools import partial

    from nseca.control.force import ForceController
    from nseca.interface import SensorSample
    from nseca.sim.experiments.gains import IMPROVED_GAINS

    model = ControllerModel(mechanism=MECH, friction=PulleyFriction.paper())
    f = 10.0 + 4.0 * np.arange(300) * 1e-3  # inside the stick band of F_c 9 … 11 N
    x = isometric_length_reference(f.size)
    table = build_table(model, f, x, 1e-3, feedforward=True)
    given = np.array(table)
    ctl = ForceController(model, table, IMPROVED_GAINS, dt=1e-3, observer=True,
                          replan=partial(build_table, model, f, x, 1e-3, feedforward=True))
    d = MECH.b - float(MECH.xi_from_tension(9.0))  # the spring 1 N below the command
    ctl.reset(SensorSample(0.0, d, 0.0, 0.0))
    assert not np.allclose(np.asarray(ctl.table), given)
    ctl.reset(SensorSample(0.0, float("nan"), 0.0, 0.0))
    np.testing.assert_array_equal(np.asarray(ctl.table), given)
