"""Force-loop gain tuning on the simulated plant."""

from __future__ import annotations

import math

import pytest

from nseca.errors import ParameterError
from nseca.sim.engine import simulate
from nseca.sim.experiments.setup import ExperimentSetup
from nseca.sim.tuning import evaluate_step, tune_force_gains

SETUP = ExperimentSetup()


def test_tuning_meets_target_bandwidth_and_overshoot():
    r = tune_force_gains(SETUP, "paper", target_bandwidth_hz=1.0, max_overshoot_pct=5.0,
                         ki0=1e-3, n_ki=4, kp_ratios=(0.0, 0.02))
    assert r.met
    assert r.overshoot_pct <= 5.0
    # within a factor 1.5 of the target (the tuner's own acceptance), and the choice is
    # the admissible candidate closest to it
    assert abs(math.log(r.bandwidth_hz / 1.0)) < math.log(1.5)
    ok = [c for c in r.candidates if c.overshoot_pct <= 5.0 and c.fault == "ok"
          and c.bandwidth_hz > 0]
    best = min(abs(math.log(c.bandwidth_hz)) for c in ok)
    assert abs(math.log(r.bandwidth_hz)) == best
    # an independent re-run (another noise seed) of the tuned gains reproduces the
    # bandwidth within 20 % and keeps the overshoot limit
    other = ExperimentSetup(seed=7)
    model = SETUP.identified_model("paper")

    def run(f, g=r.gains):
        ctl = other.controller("paper", f, model=model, gains=g)
        return simulate(other.plant(), ctl, float((f.size - 1) * other.dt),
                        initial_tension=2.0, seed=7)

    bw, ov, _, fault = evaluate_step(run, other.dt, 2.0, 10.0)
    assert fault == "ok" and ov <= 5.0
    assert bw == pytest.approx(r.bandwidth_hz, rel=0.2)


def test_tuning_validates_its_targets():
    with pytest.raises(ParameterError, match="target_bandwidth_hz"):
        tune_force_gains(SETUP, "paper", target_bandwidth_hz=0.0)
    with pytest.raises(ParameterError, match="max_overshoot_pct"):
        tune_force_gains(SETUP, "paper", max_overshoot_pct=-1.0)
