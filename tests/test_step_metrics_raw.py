"""Step metrics (issue 12 item 5) against constructed signals with known answers: the
first reach of the command, the 2 % band entry and settling, the raw overshoot — no
simulation, no controller."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nseca.errors import ParameterError
from nseca.sim.experiments.metrics import smooth, step_metrics

DT = 1e-3
F0, F1, T_CMD = 0.6, 20.0, 0.17
t = np.arange(2501) * DT


def second_order(s: np.ndarray, zeta: float, wn: float) -> np.ndarray:
    """Unit step response of ωn²/(s² + 2ζωn s + ωn²) at times s ≥ 0 (0 before)."""
    wd = wn * math.sqrt(1 - zeta**2)
    s = np.clip(s, 0.0, None)
    return 1 - np.exp(-zeta * wn * s) * (np.cos(wd * s)
                                         + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * s))


def test_ramp_first_reach_band_entry_and_rise():
    # T rises at 30 N/s from the command and holds at 20 N: it crosses 20 N at
    # 19.4/30 = 0.64667 s and enters the 2 % band (19.6 N) at 19.0/30 = 0.63333 s, the
    # 10 → 90 % rise is 0.8·19.4/30 s. A sampled record meets each level at the first
    # sample at or after the crossing: within one sample, never before it.
    rate = 30.0
    y = np.clip(F0 + rate * np.clip(t - T_CMD, 0.0, None), None, F1)
    m = step_metrics(t, y, T_CMD, F0, F1)
    cross, band = (F1 - F0) / rate, (0.98 * F1 - F0) / rate
    assert cross <= m["first_reach_s"] <= cross + DT
    assert band <= m["time_to_target_s"] <= band + DT
    assert m["settling_time_s"] == m["time_to_target_s"]  # monotone: in the band for good
    assert m["rise_time_s"] == pytest.approx(0.8 * (F1 - F0) / rate, abs=DT)
    assert m["overshoot_n"] == 0.0
    assert m["peak_n"] == F1


def test_noisy_plateau_is_measured_raw():
    # The ramp, then a plateau at 20 N with σ = 0.03 N sensor noise and one 1 N spike at
    # 1.5 s. Raw: the overshoot is the largest noisy sample minus 20 N (≈ 3.5σ plus the
    # spike), and the spike leaves the 2 % band (0.4 N), so the tension settles only at the
    # sample after it. Smoothing over 11 samples would hide the spike (1/11 N) and damp the
    # noise: the raw metrics must not be those of the smoothed record.
    rng = np.random.default_rng(3)
    y = np.clip(F0 + 30.0 * np.clip(t - T_CMD, 0.0, None), None, F1)
    y = y + np.where(t >= T_CMD, rng.normal(0.0, 0.03, t.size), 0.0)
    k_spike = round(1.5 / DT)
    y[k_spike] += 1.0
    m = step_metrics(t, y, T_CMD, F0, F1)
    after = t >= T_CMD
    assert m["overshoot_n"] == pytest.approx(np.max(y[after]) - F1, abs=1e-12)
    assert m["overshoot_n"] == pytest.approx(y[k_spike] - F1, abs=1e-12)  # the spike
    assert m["settling_time_s"] == pytest.approx(t[k_spike + 1] - T_CMD, abs=1e-9)
    assert m["peak_n"] == np.max(y[after])
    # the noise crosses 20 N first somewhere on the last samples of the ramp, the first
    # sample at or above 20 N by definition
    k = np.flatnonzero(after & (y >= F1))[0]
    assert m["first_reach_s"] == pytest.approx(t[k] - T_CMD, abs=1e-12)
    ms = step_metrics(t, smooth(y), T_CMD, F0, F1)
    assert ms["settling_time_s"] < m["settling_time_s"]
    assert ms["overshoot_n"] < m["overshoot_n"]


@pytest.mark.parametrize("zeta", [0.3, 0.6])
def test_second_order_overshoot_and_first_reach_closed_form(zeta):
    # Underdamped second order (ωn = 10 rad/s), 5 s so that it has settled: the peak at
    # π/ωd is Δ·exp(−πζ/√(1 − ζ²)) above the command, the command is first reached at
    # (π − arccos ζ)/ωd. Tolerances: the sampled peak is within ½|T''|(Δt/2)² ≈ 3e-4 N of
    # the true one; times within one sample.
    wn = 10.0
    tt = np.arange(5001) * DT
    y = F0 + (F1 - F0) * second_order(tt - T_CMD, zeta, wn)
    m = step_metrics(tt, y, T_CMD, F0, F1)
    wd = wn * math.sqrt(1 - zeta**2)
    ratio = math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
    assert m["overshoot_n"] == pytest.approx((F1 - F0) * ratio, abs=1e-3)
    assert m["peak_n"] == pytest.approx(F1 + (F1 - F0) * ratio, abs=1e-3)
    assert m["overshoot_vs_final_pct"] == pytest.approx(100 * ratio, abs=0.01)
    tr = (math.pi - math.acos(zeta)) / wd
    assert tr <= m["first_reach_s"] <= tr + DT
    assert m["time_to_target_s"] < m["first_reach_s"]  # the band comes before 20 N
    # settling: the last sample outside ±0.4 N, found independently
    s = tt - T_CMD
    out = np.flatnonzero((s >= 0) & (np.abs(y - F1) > 0.02 * F1))
    assert m["settling_time_s"] == pytest.approx(s[out[-1] + 1], abs=1e-9)
    # the tail still rings by Δ·exp(−ζωn·4.5 s) ≤ 3e-5 N
    assert m["steady_state_error_n"] == pytest.approx(0.0, abs=1e-4)


def test_falling_step():
    # 20 N → 5 N as the mirrored second order (ζ = 0.3): T ≤ 5 N first at (π − arccos ζ)/ωd,
    # the overshoot is the undershoot below 5 N, Δ·exp(−πζ/√(1 − ζ²)); the peak is the
    # smallest tension; the rise 10 → 90 % of the fall.
    zeta, wn, f0, f1 = 0.3, 10.0, 20.0, 5.0
    tt = np.arange(5001) * DT
    u = second_order(tt - T_CMD, zeta, wn)
    y = f0 + (f1 - f0) * u
    m = step_metrics(tt, y, T_CMD, f0, f1)
    wd = wn * math.sqrt(1 - zeta**2)
    ratio = math.exp(-math.pi * zeta / math.sqrt(1 - zeta**2))
    tr = (math.pi - math.acos(zeta)) / wd
    assert tr <= m["first_reach_s"] <= tr + DT
    assert m["overshoot_n"] == pytest.approx((f0 - f1) * ratio, abs=1e-3)
    assert m["peak_n"] == pytest.approx(f1 - (f0 - f1) * ratio, abs=1e-3)
    s = tt - T_CMD
    k10 = np.flatnonzero((s >= 0) & (u >= 0.1))[0]
    k90 = np.flatnonzero((s >= 0) & (u >= 0.9))[0]
    assert m["rise_time_s"] == pytest.approx(s[k90] - s[k10], abs=DT)
    assert m["rise_time_s"] > 0.05  # not the instant "below f0 + 10 % of a negative step"


def test_response_that_never_reaches_the_command():
    # First order towards 19.8 N (inside the 2 % band, never at 20 N) and towards 19 N
    # (outside the band): first reach NaN in both, band entry and settling only in the first.
    tau = 0.1
    s = np.clip(t - T_CMD, 0.0, None)
    for final, in_band in ((19.8, True), (19.0, False)):
        y = F0 + (final - F0) * (1 - np.exp(-s / tau))
        m = step_metrics(t, y, T_CMD, F0, F1)
        assert math.isnan(m["first_reach_s"])
        assert m["overshoot_n"] == 0.0
        assert m["steady_state_error_n"] == pytest.approx(final - F1, abs=1e-6)
        if in_band:
            entry = tau * math.log((final - F0) / (final - 0.98 * F1))
            assert m["time_to_target_s"] == pytest.approx(entry, abs=DT)
            assert m["settling_time_s"] == m["time_to_target_s"]
        else:
            assert math.isnan(m["time_to_target_s"]) and math.isnan(m["settling_time_s"])


def test_not_a_step_is_refused():
    with pytest.raises(ParameterError, match="f1"):
        step_metrics(t, np.full(t.size, 5.0), T_CMD, 5.0, 5.0)
    with pytest.raises(ParameterError, match="t_cmd"):
        step_metrics(t, np.full(t.size, 5.0), 10.0, 0.6, 20.0)
