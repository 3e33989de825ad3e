"""Metrics of the force experiments against closed-form signals (no simulation)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nseca.errors import ParameterError
from nseca.sim.experiments.bode import FREQUENCIES, bandwidth
from nseca.sim.experiments.metrics import (
    fit_fundamental,
    step_metrics,
    tracking_metrics,
    whole_periods,
    wrap_lag,
)
from nseca.sim.experiments.sine import sine_command

DT = 1e-3


W = 2 * math.pi / 4.0  # the sine experiment's command frequency [rad/s]
T12 = np.arange(12001) * DT  # its three periods


@pytest.mark.parametrize("lag", [0.0, 0.0123, 0.05, 0.1, 0.2, -0.03, 1.9, -1.7])
def test_phase_lag_of_a_delayed_sine(lag):
    # The tension is the 4 s command delayed by `lag` (no noise): the fundamental's phase
    # difference over whole periods is ω·lag exactly, to rounding (1e-6 s), and so are the
    # mid-value crossings of both halves (the sine is straight at its mid value, so the
    # linear interpolation between samples is exact to O(dt³)). A lag beyond a quarter
    # period has no half-lag (the crossing is outside the ±T/4 window: NaN).
    r = sine_command(T12)
    y = sine_command(T12 - lag)
    for t_from in (0.0, 4.0, 5.3):
        m = tracking_metrics(T12, r, y, t_from=t_from, period=4.0)
        assert m["phase_lag_s"] == pytest.approx(lag, abs=1e-6)
        assert m["fundamental_gain"] == pytest.approx(1.0, abs=1e-9)
        for half in ("rising_half_lag_s", "falling_half_lag_s"):
            if abs(lag) < 1.0:
                assert m[half] == pytest.approx(lag, abs=1e-6)
            else:
                assert math.isnan(m[half])


def test_phase_lag_wraps_into_half_a_period():
    # a delay of 0.75·T reads as a lead of T/4; exactly T/2 reads as +T/2
    r = sine_command(T12)
    assert tracking_metrics(T12, r, sine_command(T12 - 3.0), 4.0, 4.0)["phase_lag_s"] \
        == pytest.approx(-1.0, abs=1e-6)
    assert tracking_metrics(T12, r, sine_command(T12 - 2.0), 4.0, 4.0)["phase_lag_s"] \
        == pytest.approx(2.0, abs=1e-6)
    assert wrap_lag(-2.0, 4.0) == 2.0 and wrap_lag(2.0, 4.0) == 2.0
    assert wrap_lag(4.1, 4.0) == pytest.approx(0.1)


def test_phase_lag_of_a_scaled_noisy_sine():
    # scaled, offset and noisy (σ = 0.05 N against a 22 N swing): the fit over 8000
    # samples averages the noise to ≈ σ/(A·ω·√(N/2)) ≈ 1e-4 s; gain 0.97 recovered
    rng = np.random.default_rng(1)
    y = 0.97 * sine_command(T12 - 0.1) + 0.3 + rng.normal(0.0, 0.05, T12.size)
    m = tracking_metrics(T12, sine_command(T12), y, t_from=4.0, period=4.0)
    assert m["phase_lag_s"] == pytest.approx(0.1, abs=5e-4)
    assert m["fundamental_gain"] == pytest.approx(0.97, abs=1e-3)


def test_hysteresis_shows_in_the_half_lags_not_in_the_fundamental():
    # The tension d below the command while it rises, on it while it falls (a one-sided
    # friction loss): y = r − d·[ṙ > 0]. The half-wave's fundamental is −(2d/π)·sin ωt
    # beside r's −A·cos ωt (A = 11 N), so the fundamental lags by atan(2d/(πA))/ω; at the
    # mid value the rising tension crosses when r = m + d, asin(d/A)/ω late, the falling
    # one on time. The rising lag is 1.6× the fundamental's (the hysteresis the
    # fundamental averages out).
    a, d = 11.0, 1.2
    r = sine_command(T12)
    s = np.sin(W * T12)
    # half weight on the samples where the half-wave switches (sin ωt = 0), as its
    # continuous fundamental has: the fitted coefficients are then the continuous ones to
    # O((π/N)²) ≈ 1e-7 relative
    rising = np.where(np.abs(s) < 1e-9, 0.5, (s > 0).astype(float))
    y = r - d * rising
    m = tracking_metrics(T12, r, y, t_from=4.0, period=4.0)
    assert m["phase_lag_s"] == pytest.approx(math.atan(2 * d / (math.pi * a)) / W, abs=1e-6)
    assert m["rising_half_lag_s"] == pytest.approx(math.asin(d / a) / W, abs=1e-6)
    assert m["falling_half_lag_s"] == pytest.approx(0.0, abs=1e-6)
    assert m["rising_half_lag_s"] > 1.5 * m["phase_lag_s"]


def test_fit_fundamental_fraction():
    # a pure sine carries all of its variance at ω; adding its third harmonic of equal
    # amplitude halves that share; a sine at another frequency has none of it
    y1 = 3.0 + 2.0 * np.cos(W * T12[:8000] - 0.4)
    f1 = fit_fundamental(T12[:8000], y1, W)
    assert f1.amplitude == pytest.approx(2.0, rel=1e-12)
    assert f1.phase == pytest.approx(0.4, abs=1e-12)
    assert f1.offset == pytest.approx(3.0, rel=1e-12)
    assert f1.fraction == pytest.approx(1.0, rel=1e-12)
    y3 = y1 + 2.0 * np.sin(3 * W * T12[:8000])
    assert fit_fundamental(T12[:8000], y3, W).fraction == pytest.approx(0.5, rel=1e-9)
    y5 = np.sin(5.5 * W * T12[:8000])
    assert fit_fundamental(T12[:8000], y5, W).fraction < 0.01


def test_whole_periods_window():
    # the latest whole periods at or after t_from: 8000 samples of the last two periods
    # (the record's last sample excluded: each phase once)
    win = whole_periods(T12, 4.0, 4.0)
    assert win.sum() == 8000 and T12[win][0] == 4.0 and T12[win][-1] == pytest.approx(11.999)
    win = whole_periods(T12, 4.0, 5.0)
    assert win.sum() == 4000 and T12[win][0] == pytest.approx(8.0)
    assert not whole_periods(T12, 4.0, 9.0).any()
    with pytest.raises(ParameterError, match="period"):
        tracking_metrics(T12, sine_command(T12), sine_command(T12), 9.0, 4.0)


def test_tracking_errors_are_raw_with_the_smoothed_peak_beside():
    # one sample 0.7 N off, at the command's mid value (t = 5 s, where the command is
    # straight and a moving average leaves it as it is): the raw peak is 0.7 N, RMS 0.7/√N;
    # the 11-sample moving average spreads it to 0.7/11 — reported only as
    # peak_error_smoothed_n
    r = sine_command(T12)
    y = r.copy()
    y[5000] += 0.7
    m = tracking_metrics(T12, r, y, t_from=4.0)
    n = T12[T12 >= 4.0].size
    assert m["peak_error_n"] == pytest.approx(0.7, abs=1e-12)
    assert m["rms_error_n"] == pytest.approx(0.7 / math.sqrt(n), rel=1e-9)
    # (1e-5 N: the moving average's own error on the curved command, r''·10·dt²)
    assert m["peak_error_smoothed_n"] == pytest.approx(0.7 / 11, abs=1e-5)
    assert "phase_lag_s" not in m  # no period given: no sine fit


def test_tracking_errors_closed_form():
    # y = r + 0.5·sin(ωt) over whole periods: peak 0.5 N, RMS 0.5/√2 N (to 1e-3 N: the
    # sampled peak falls within a sample of the maximum).
    r = sine_command(T12)
    y = r + 0.5 * np.sin(W * T12)
    m = tracking_metrics(T12, r, y, t_from=4.0)
    assert m["peak_error_n"] == pytest.approx(0.5, abs=1e-3)
    assert m["rms_error_n"] == pytest.approx(0.5 / math.sqrt(2), abs=1e-3)


def test_step_metrics_first_order_response():
    # T(t) = f0 + Δ(1 − exp(−(t − t_cmd)/τ)) after the command: rise 10→90 % = τ·ln 9,
    # 2 % band reached and settled at τ·ln(Δ/(0.02·f1)), no overshoot. Tolerance one
    # sample (1 ms).
    f0, f1, t_cmd, tau = 0.6, 20.0, 0.17, 0.1
    t = np.arange(2501) * DT
    s = np.clip(t - t_cmd, 0.0, None)
    y = np.where(t >= t_cmd, f0 + (f1 - f0) * (1 - np.exp(-s / tau)), f0)
    m = step_metrics(t, y, t_cmd, f0, f1)
    settle = tau * math.log((f1 - f0) / (0.02 * f1))
    assert m["rise_time_s"] == pytest.approx(tau * math.log(9), abs=DT)
    assert m["time_to_target_s"] == pytest.approx(settle, abs=DT)
    assert m["settling_time_s"] == pytest.approx(settle, abs=DT)
    assert m["overshoot_n"] == 0.0
    assert m["steady_state_error_n"] == pytest.approx(0.0, abs=1e-6)


# -- the Bode experiment's bandwidth on constructed gain curves -------------------------

def _low_pass(f, fc):
    """|1/(1 + j·f/fc)|: a first-order low-pass, −3 dB exactly at fc."""
    return 1 / np.sqrt(1 + (np.asarray(f) / fc) ** 2)


@pytest.mark.parametrize("fc", [0.37, 2.5, 7.3, 33.0])
def test_bandwidth_of_a_first_order_low_pass(fc):
    # on a dense log grid (400 points over 0.1–50 Hz) the dB-over-log-f interpolation
    # finds fc to 1e-4; on the experiment's coarse grid the crossing lies between the
    # grid points on either side of fc (the interpolation's error: up to 10 % where the
    # grid steps 0.2 → 0.5 Hz)
    dense = np.geomspace(0.1, 50.0, 400)
    b = bandwidth(dense, _low_pass(dense, fc))
    assert b.reached and b.hz == pytest.approx(fc, rel=1e-4)
    grid = np.array(FREQUENCIES)
    b = bandwidth(grid, _low_pass(grid, fc))
    j = int(np.searchsorted(grid, fc))
    assert b.reached and grid[j - 1] <= b.hz <= grid[j]
    assert b.hz == pytest.approx(fc, rel=0.1)
    # a grid point at fc itself: exact (its gain is the level; the next one is below)
    on = np.sort(np.append(grid, fc))
    assert bandwidth(on, _low_pass(on, fc)).hz == pytest.approx(fc, rel=1e-12)


def test_bandwidth_never_reached_is_a_number_and_a_lower_bound():
    # a gain that stays above −3 dB over the grid — including 0.70720, a hair above
    # 1/√2 = 0.70711 at the last point — gives the grid's highest frequency, flagged as
    # not reached ("> 50 Hz"): always a number, so an ensemble's statistics of it are
    # lower bounds
    grid = np.array(FREQUENCIES)
    g = np.linspace(1.0, 0.70720, grid.size)
    b = bandwidth(grid, g)
    assert b.hz == 50.0 and isinstance(b.hz, float) and not b.reached
    assert b.note.startswith("> 50 Hz")
    assert b.to_dict() == {"bandwidth_hz": 50.0, "bandwidth_reached": False,
                           "bandwidth_note": b.note}
    # a resonance (+6 dB) that falls back to −2 dB without crossing −3 dB: none either
    res = 1 / np.sqrt((1 - (grid / 10.0) ** 2) ** 2 + (0.25 * grid / 10.0) ** 2)
    res = np.maximum(res, 10 ** (-2 / 20))
    assert np.max(res) > 2.0 and not bandwidth(grid, res).reached


def test_bandwidth_lowest_crossing_and_below_at_the_start():
    grid = np.array([1.0, 2.0, 4.0, 8.0])
    # falls below at 2 Hz, recovers at 4 Hz: the lowest crossing, between 1 and 2 Hz
    # (−3.0103 dB is halfway between 0 dB and −6.0206 dB in dB: at √2 Hz in log f)
    b = bandwidth(grid, [1.0, 0.5, 0.9, 0.9])
    assert b.reached and b.hz == pytest.approx(math.sqrt(2.0), rel=1e-12)
    b = bandwidth(grid, [0.5, 0.4, 0.3, 0.2])
    assert b.reached and b.hz == 1.0 and b.note.startswith("≤ 1 Hz")
