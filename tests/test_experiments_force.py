"""The paper's force experiments on the imperfect plant, both controllers.

Independent references: the paper's numbers (docs/conventions.md, "Paper numbers"), the
profile's physical bound (min step time), and the true plant tension (never seen by the
controllers) beside the tension-sensor metrics.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from nseca.sim.experiments import REGISTRY
from nseca.sim.experiments.bode import run_bode
from nseca.sim.experiments.friction import LEVELS, run_friction
from nseca.sim.experiments.passive import run_passive
from nseca.sim.experiments.setup import ExperimentSetup
from nseca.sim.experiments.sine import run_sine, sine_command
from nseca.sim.experiments.step import run_step
from nseca.sim.experiments.table import comparison_table

SETUP = ExperimentSetup()


@pytest.fixture(scope="module")
def steps():
    return {c: run_step(SETUP, c) for c in ("paper", "improved")}


@pytest.fixture(scope="module")
def sines():
    return {c: run_sine(SETUP, c) for c in ("paper", "improved")}


def _declared(result) -> bool:
    """The result's metrics are the ones its experiment declares in the registry."""
    return list(result.metrics) == list(REGISTRY.for_result(result).metric_names)


def test_results_carry_their_declared_metrics(steps, sines):
    assert all(_declared(r) for r in (*steps.values(), *sines.values()))


def test_improved_step_near_the_physical_bound_without_overshoot(steps):
    d = steps["improved"].to_dict()
    # brief: settling (2 % band, from the command) ≤ 1.2 × minimum step time, overshoot
    # ≤ 1 % of the step; it cannot beat physics (≥ the bound)
    assert d["settling_over_bound"] <= 1.2
    assert d["time_to_target_over_bound"] >= 1.0
    assert d["overshoot_pct_of_step"] <= 1.0
    assert abs(d["steady_state_error_n"]) <= 0.4
    # the true tension (not the sensor) agrees: peak within 1 % of the step too
    true = steps["improved"].log["tension"]
    assert true.max() - 20.0 <= 0.01 * 19.4 + 0.05  # + sensor-smoothing allowance


def test_paper_step_is_like_the_papers(steps):
    d = steps["paper"].to_dict()
    # paper (Fig. 11): 20 N reached 0.65 s after the command, settling ≈ 0.7 s, overshoot
    # 0.166 N; the calibrated twin (docs/twin.md) reproduces them within the acceptance
    # of issue 12: first reach ±15 %, settling ±20 %, raw overshoot ≤ 0.3 N
    assert d["first_reach_s"] == pytest.approx(0.65, rel=0.15)
    assert d["settling_time_s"] == pytest.approx(0.7, rel=0.2)
    assert d["overshoot_n"] <= 0.3
    assert d["fault"]["fault"] == "ok"


def test_improved_sine_peak_error(sines):
    m = sines["improved"].metrics
    assert m["peak_error_n"] <= 0.5  # brief (paper: 1.5 N), raw record
    d = sines["improved"].to_dict()
    assert "2.5 N + 22 N" in d["command"]  # the reading is stated in the output
    # the command is within the motor's tension-rate bound (else no controller could)
    assert d["max_command_rate_n_s"] < d["tension_rate_bound_n_s"]


@pytest.mark.parametrize("ctl", ["paper", "improved"])
def test_sine_metrics_of_the_sensor_record_are_the_true_tensions_plus_noise(sines, ctl):
    # The metrics are those of the raw BSLS-1 record: the true tension's (never seen by a
    # controller) plus the sensor's white noise, σ = precision·range/2 ≈ 0.03 N. The raw
    # peak exceeds the true one by at most ≈ 4σ over 8000 samples; the RMS adds σ in
    # quadrature; the lags move by less than the noise's timing jitter at the mid value
    # (σ over the 17 N/s slope, ≈ 2 ms, averaged over two crossings).
    from nseca.sim.experiments.metrics import tracking_metrics

    r = sines[ctl]
    prof = SETUP.profile.tension_sensor
    sigma = prof.precision * prof.range / 2
    log = r.log
    true = tracking_metrics(log.t, sine_command(log.t), log["tension"], t_from=4.0,
                            period=4.0)
    m = r.metrics
    assert -sigma <= m["peak_error_n"] - true["peak_error_n"] <= 5 * sigma
    assert m["rms_error_n"] ** 2 == pytest.approx(true["rms_error_n"] ** 2 + sigma**2,
                                                  abs=0.1 * sigma**2 + 0.01 * true[
                                                      "rms_error_n"] ** 2)
    for k in ("phase_lag_s", "rising_half_lag_s", "falling_half_lag_s"):
        assert m[k] == pytest.approx(true[k], abs=2e-3), k
    assert m["fundamental_gain"] == pytest.approx(true["fundamental_gain"], abs=1e-3)
    # the smoothed peak is reported beside the raw one, and is the smaller
    assert m["peak_error_smoothed_n"] <= m["peak_error_n"]
    assert r.fault["fault"] == "ok"


def test_paper_sine_is_within_the_papers(sines):
    # Fig. 12: the paper's controller tracked the 4 s sine within 1.5 N (a raw record); on
    # the twin only β ≈ 0.15 of Eq. 19–21's loss reverses with the pulley, so its
    # loading-only Eq. 21 stays within that too (on the dissipative variant it could not:
    # docs/twin.md) — the twin's calibration target, not a property of the controller
    assert sines["paper"].metrics["peak_error_n"] <= 1.5
    assert sines["paper"].fault["fault"] == "ok"


def test_friction_experiment(tmp_path):
    r = run_friction(SETUP, "improved")
    # before compensation: the same order as the paper's 4.46 N (17 %)
    assert 3.0 < r.max_error_before_n < 6.0
    assert 10.0 < r.max_error_before_pct < 25.0
    # brief: friction-compensated static error ≤ 0.5 N over 2–26 N (both branches here)
    assert r.max_error_after_n <= 0.5
    assert r.max_error_after_unloading_n <= 0.5
    assert r.after.loading.shape == (len(LEVELS),)
    p = run_friction(SETUP, "paper")
    assert p.max_error_after_n <= 0.5  # paper: within 0.5 N (loading)
    assert (p.u, p.v, p.w) == (r.u, r.v, r.w)  # one identification, shared
    d = r.to_dict()
    for k in ("u", "v", "w", "max_error_before_n", "max_error_after_n"):
        assert np.isfinite(d[k])
    assert _declared(r) and _declared(p)


def test_passive_experiment():
    from nseca.mechanism import PulleyFriction
    from nseca.sim.experiments.passive import IDENTIFIED_RANGE_N

    r = run_passive(SETUP)
    # the measured points lie on the loading side of the frictionless mechanism curve:
    # friction adds tension while the spring compresses (Eq. 19–21)
    assert np.all(r.measured_n[1:] >= r.mechanism_n[1:] - 0.1)
    # applied and measured forces agree (static: the tension sensor reads the load)
    np.testing.assert_allclose(r.measured_n, r.applied_n, atol=0.2)
    assert _declared(r)
    m, d = r.metrics, r.to_dict()
    # the identified range is the friction staircase's (2–26 N spring side); a point is
    # within it when its spring-side tension is, or when it is unloaded
    assert IDENTIFIED_RANGE_N == (2.0, 26.0) and d["identified_range_n"] == [2.0, 26.0]
    np.testing.assert_array_equal(r.within_identified,
                                  (r.mechanism_n <= 26.0) | (r.applied_n == 0.0))
    assert r.within_identified[0] and not r.within_identified[-1]  # 0 … 60 N: both sides
    np.testing.assert_array_equal(d["beyond_identified_applied_n"],
                                  r.applied_n[~r.within_identified])
    # the split RMS errors recombine to the whole: n·rms² = n_w·rms_w² + n_b·rms_b²
    n_w, n_b = int(r.within_identified.sum()), int((~r.within_identified).sum())
    for ref in ("mechanism", "eq21"):
        whole = m[f"rmse_vs_{ref}_n"] ** 2 * (n_w + n_b)
        parts = n_w * m[f"rmse_vs_{ref}_within_n"] ** 2 + n_b * m[f"rmse_vs_{ref}_beyond_n"] ** 2
        assert parts == pytest.approx(whole, rel=1e-12)
    # the Eq. 21 curve is the paper's fit on the mechanism's spring-side tension: its
    # forward map F_c1·(1 − k1_eff(F_c1)) gives that tension back
    fc1 = r.eq21_n
    np.testing.assert_allclose(fc1 * (1 - PulleyFriction.paper().effective_k1(fc1)),
                               np.maximum(r.mechanism_n, 0.0), rtol=1e-9, atol=1e-9)
    assert m["rmse_vs_mechanism_n"] == pytest.approx(
        float(np.sqrt(np.mean((r.measured_n - r.mechanism_n) ** 2))), rel=1e-12)


@pytest.fixture(scope="module")
def bodes():
    grid = (0.5, 5.0, 50.0)
    return {c: run_bode(SETUP, c, frequencies=grid) for c in ("paper", "improved")}


@pytest.mark.parametrize("ctl", ["paper", "improved"])
def test_bode_declares_both_sweeps(bodes, ctl):
    from nseca.actuator.limits import max_tension_rate
    from nseca.sim.experiments.bode import (
        BIAS,
        LARGE_BIAS,
        LINEAR_FRACTION,
        STILL_SPRING,
        bandwidth,
    )

    r = bodes[ctl]
    assert _declared(r)
    d = r.to_dict()
    m = r.metrics
    for sweep, key in ((r.small, "bandwidth"), (r.large, "large_signal_bandwidth")):
        # the bandwidth is the bandwidth() of the sweep's gains: always a number, with
        # its flag (a lower bound at the grid's end when not reached)
        b = bandwidth(sweep.frequencies_hz, sweep.gain)
        assert isinstance(m[f"{key}_hz"], float) and np.isfinite(m[f"{key}_hz"])
        assert (m[f"{key}_hz"], m[f"{key}_reached"]) == (b.hz, b.reached)
        assert d[f"{key}_note"] == b.note
        if not b.reached:
            assert m[f"{key}_hz"] == 50.0 and d[f"{key}_note"].startswith("> 50 Hz")
        # per frequency: the linearity flag is the fraction's threshold, the spring's
        # peak to peak is reported (µm-scale where the pulley sticks)
        sd = d["small_signal" if sweep is r.small else "large_signal"]
        assert len(sd["spring_deflection_pp_m"]) == len(sd["frequencies_hz"]) == 3
        assert np.all(np.asarray(sd["spring_deflection_pp_m"]) >= 0)
        np.testing.assert_array_equal(sd["linear"], sweep.fundamental_fraction
                                      >= LINEAR_FRACTION)
        np.testing.assert_array_equal(
            sd["spring_still_frequencies_hz"],
            sweep.frequencies_hz[sweep.spring_deflection_pp_m < STILL_SPRING])
        assert np.all((sweep.fundamental_fraction >= 0) & (sweep.fundamental_fraction
                                                           <= 1 + 1e-6))
    assert m["fundamental_fraction_min"] == float(np.min(r.small.fundamental_fraction))
    # the amplitudes: small ≤ 1 N and 40 % of the tension-rate bound, large ≤ 11 N and
    # 80 % of it (the command's peak rate 2πf·A), both planned on the nominal values
    for sweep, bias, cap, share in ((r.small, BIAS, 1.0, 0.4), (r.large, LARGE_BIAS, 11.0,
                                                                0.8)):
        rate = max_tension_rate(SETUP.profile, SETUP.mechanism, bias, SETUP.true_friction,
                                SETUP.profile.pulley.coulomb_friction)
        f = sweep.frequencies_hz
        np.testing.assert_allclose(sweep.amplitude_n,
                                   np.minimum(cap, share * rate / (2 * np.pi * f)),
                                   rtol=1e-12)
        assert sweep.bias_n == bias
    # physics: at 0.5 Hz the ±11 N sine moves the spring more than the ±1 N one
    assert r.large.spring_deflection_pp_m[0] > r.small.spring_deflection_pp_m[0]


@pytest.mark.parametrize("dk, df", [(-0.10, 0.7), (-0.10, 1.3), (0.10, 0.7), (0.10, 1.3)])
def test_robustness_to_model_errors(dk, df):
    # the controller's spring rate off by ±10 % and its friction model by ±30 % (no
    # re-identification): stable, no fault, overshoot ≤ 5 % (vs its own final value —
    # a wrong model settles off the command, reported as steady-state error)
    base = SETUP.identified_model("improved")
    m = replace(base, mechanism=replace(base.mechanism, k=SETUP.mechanism.k * (1 + dk)))
    r = run_step(SETUP, "improved", model=m.scaled_friction(df))
    d = r.to_dict()
    assert d["fault"]["fault"] == "ok"
    assert d["overshoot_vs_final_pct"] <= 5.0
    tail = r.log["tension"][r.log.t > 1.5]
    assert np.std(tail) < 0.2  # no sustained oscillation


def test_comparison_table_lists_paper_beside_both_controllers():
    t = comparison_table(SETUP, experiments=("limits", "step", "sine"))
    rows = {(r.experiment, r.metric): r for r in t.rows}
    st = rows[("step", "settling_time_s")]
    assert st.paper == pytest.approx(0.7)
    assert st.bound == pytest.approx(rows[("limits", "min_step_time_s")].bound)
    assert st.ratio("improved") <= 1.2
    assert st.ratio("paper") == pytest.approx(st.values["paper"] / st.bound)
    assert rows[("sine", "peak_error_n")].paper == 1.5
    text = t.format()
    assert "improved" in text and "settling_time_s" in text and "2.5 N + 22 N" in text


def test_friction_compensates_with_the_fit_it_reports():
    # With repeats ≠ the default, the "after" staircase must use the identification it
    # reports (one identification, with these repeats), not a second one run with the
    # default repeats.
    from nseca.sim.experiments.identification import IDENTIFICATIONS

    setup = replace(SETUP, seed=7)
    r = run_friction(setup, "paper", repeats=3)
    keys = [k for k in IDENTIFICATIONS if k[0] == setup.key]
    assert keys == [(setup.key, 3)]
    assert (r.u, r.v, r.w) == (r.identification.loading.u, r.identification.loading.v,
                               r.identification.loading.w)
    assert r.max_error_after_n <= 1.0  # 3 repeats only: looser than the 0.5 N of 10
