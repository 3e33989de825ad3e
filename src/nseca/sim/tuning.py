"""Gain tuning of the force loop on the simulated plant.

:func:`tune_force_gains` searches the force PI gains (k_p, k_i) of a configuration for a
target closed-loop force bandwidth and a maximum overshoot. Each candidate runs a step
``f_base`` → ``f_base + step`` on the plant (default 2 → 12 N: large enough to leave the
pulley's stick band, inside which a small step mostly measures the friction hysteresis);
its bandwidth is estimated from the 10–90 % rise time, f_bw ≈ 0.35/t_r (first-order
rule; a rise limited by the motor's speed reports that slew-rate bound instead), and its
overshoot is measured against the command, both from the tension sensor. Among the
candidates within the overshoot limit and without a safety fault, the one whose bandwidth
is closest to the target (in log ratio) wins; ties go to the lower gains. The grid is
k_i = k_i0·2^j and k_p = ρ·k_i with ρ ∈ ``kp_ratios`` [s] (PI zero at 1/ρ). For the
``improved`` configuration the shaped feedforward does most of the work, so the PI mainly
sets the correction of model errors. SI units.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nseca.control.force import ForceGains, fault_summary
from nseca.errors import ParameterError
from nseca.sim.engine import simulate


@dataclass(frozen=True)
class TuningCandidate:
    """One evaluated gain set."""

    kp: float
    ki: float
    bandwidth_hz: float
    overshoot_pct: float
    settling_time_s: float
    fault: str

    def to_dict(self) -> dict[str, Any]:
        return {"kp": self.kp, "ki": self.ki, "bandwidth_hz": self.bandwidth_hz,
                "overshoot_pct": self.overshoot_pct, "settling_time_s": self.settling_time_s,
                "fault": self.fault}


@dataclass(frozen=True)
class TuningResult:
    """The chosen gains, their measured bandwidth and overshoot, and all candidates."""

    gains: ForceGains
    bandwidth_hz: float
    overshoot_pct: float
    target_bandwidth_hz: float
    max_overshoot_pct: float
    met: bool
    candidates: tuple[TuningCandidate, ...] = field(repr=False)

    def to_dict(self) -> dict[str, Any]:
        return {"gains": self.gains.to_dict(), "bandwidth_hz": self.bandwidth_hz,
                "overshoot_pct": self.overshoot_pct,
                "target_bandwidth_hz": self.target_bandwidth_hz,
                "max_overshoot_pct": self.max_overshoot_pct, "met": self.met,
                "candidates": [c.to_dict() for c in self.candidates]}


def evaluate_step(run: Callable[[np.ndarray], Any], dt: float, f_base: float, step: float,
                  t_step: float = 0.1, duration: float = 1.5) -> tuple[float, float, float, str]:
    """(bandwidth_hz, overshoot_pct, settling_s, fault) of ``run(force_per_tick) -> RunLog``
    for a small step (module docstring)."""
    from nseca.sim.experiments.metrics import smooth, step_metrics

    n = round(duration / dt) + 1
    t = np.arange(n) * dt
    f = np.where(t >= t_step, f_base + step, f_base)
    log = run(f)
    m = step_metrics(log.t, smooth(log["meas_tension"]), t_step, f_base, f_base + step,
                     band=0.02 * step / (f_base + step))
    tr = m["rise_time_s"]
    bw = 0.35 / tr if math.isfinite(tr) and tr > 0 else 0.0
    return bw, 100 * m["overshoot_n"] / step, m["settling_time_s"], fault_summary(log)["fault"]


def tune_force_gains(setup: Any, config: str = "paper", *, target_bandwidth_hz: float = 1.0,
                     max_overshoot_pct: float = 5.0, base: ForceGains | None = None,
                     ki0: float = 2.5e-4, n_ki: int = 7,
                     kp_ratios: Sequence[float] = (0.0, 0.02, 0.05),
                     f_base: float = 2.0, step: float = 10.0) -> TuningResult:
    """Tune the force PI of ``config`` on ``setup``'s plant (module docstring)."""
    from nseca.sim.experiments.setup import IMPROVED_GAINS, PAPER_GAINS

    if not (math.isfinite(target_bandwidth_hz) and target_bandwidth_hz > 0):
        raise ParameterError("target_bandwidth_hz", target_bandwidth_hz, "finite and > 0 Hz",
                             owner="tune_force_gains")
    if not (math.isfinite(max_overshoot_pct) and max_overshoot_pct >= 0):
        raise ParameterError("max_overshoot_pct", max_overshoot_pct, "finite and ≥ 0 %",
                             owner="tune_force_gains")
    if base is None:
        base = IMPROVED_GAINS if config == "improved" else PAPER_GAINS
    model = setup.identified_model(config)
    plant = setup.plant()
    cands: list[TuningCandidate] = []
    for j in range(n_ki):
        ki = ki0 * 2.0**j
        for rho in kp_ratios:
            g = base.replace(kp=rho * ki, ki=ki)

            def run(f: np.ndarray, g: ForceGains = g) -> Any:
                ctl = setup.controller(config, f, model=model, gains=g)
                return simulate(plant, ctl, float((f.size - 1) * setup.dt),
                                initial_tension=f_base, seed=int(setup.seed))

            bw, ov, st, fault = evaluate_step(run, setup.dt, f_base, step)
            cands.append(TuningCandidate(kp=g.kp, ki=g.ki, bandwidth_hz=bw, overshoot_pct=ov,
                                         settling_time_s=st, fault=fault))
    ok = [c for c in cands if c.overshoot_pct <= max_overshoot_pct and c.fault == "ok"
          and c.bandwidth_hz > 0]
    pool = ok if ok else cands
    best = min(pool, key=lambda c: (abs(math.log(max(c.bandwidth_hz, 1e-6)
                                                     / target_bandwidth_hz)), c.ki, c.kp))
    met = bool(ok) and abs(math.log(max(best.bandwidth_hz, 1e-6) / target_bandwidth_hz)) \
        < math.log(1.5)
    return TuningResult(gains=base.replace(kp=best.kp, ki=best.ki),
                        bandwidth_hz=best.bandwidth_hz, overshoot_pct=best.overshoot_pct,
                        target_bandwidth_hz=target_bandwidth_hz,
                        max_overshoot_pct=max_overshoot_pct, met=met,
                        candidates=tuple(cands))
