"""Metrics of the force experiments against closed-form signals (no simulation)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from nseca.sim.experiments.metrics import step_metrics, tracking_metrics
from nseca.sim.experiments.sine import sine_command

DT = 1e-3


@pytest.mark.parametrize("lag", [0.0, 0.0123, 0.05, 0.1, 0.2, -0.03])
def test_phase_lag_of_a_delayed_sine(lag):
    # The tension is the 4 s command delayed by `lag`, scaled, offset and noisy; the
    # estimate must recover the delay. Tolerance 1 ms (one sample): the parabola refines
    # below a sample, the noise (σ = 0.05 N against a 22 N swing) moves it by < 0.1 ms.
    t = np.arange(12001) * DT
    rng = np.random.default_rng(1)
    y = 0.97 * sine_command(t - lag) + 0.3 + rng.normal(0.0, 0.05, t.size)
    for t_from in (0.0, 4.0):
        m = tracking_metrics(t, sine_command(t), y, t_from=t_from)
        assert m["phase_lag_s"] == pytest.approx(lag, abs=1e-3)


def test_tracking_errors_closed_form():
    # y = r + 0.5·sin(ωt) over whole periods: peak 0.5 N, RMS 0.5/√2 N (to 1e-3 N: the
    # sampled peak falls within a sample of the maximum).
    t = np.arange(12001) * DT
    r = sine_command(t)
    y = r + 0.5 * np.sin(2 * np.pi * t / 4.0)
    m = tracking_metrics(t, r, y, t_from=4.0)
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
