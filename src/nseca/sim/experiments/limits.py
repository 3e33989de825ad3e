"""Experiment ``limits``: the physical bounds first (docs/conventions.md, "Physical limits").

From the hardware profile and the design (:mod:`nseca.actuator.limits`, true plant's
friction included): maximum cable speed, maximum tension rate at 20 N, minimum step time
0.6 → 20 N at a fixed end, and whether the paper's reported step (20 N reached 0.65 s
after the command) is physically possible with this profile.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any

from nseca.actuator.limits import physical_limits
from nseca.sim.experiments.setup import ExperimentSetup

PAPER_STEP_TIME = 0.82 - 0.17


@dataclass(frozen=True)
class LimitsResult:
    """The bounds of a setup."""

    max_motor_speed_rad_s: float
    max_cable_speed_m_s: float
    max_tension_rate_n_s: float
    max_tension_rate_f0_n_s: float
    min_step_time_s: float
    min_step_time_frictionless_s: float
    travel_m: float
    paper_step_time_s: float
    paper_step_possible: bool
    paper_step_ratio_to_bound: float

    @property
    def metrics(self) -> dict[str, Any]:
        return asdict(self)

    @property
    def logs(self) -> tuple:
        return ()

    def to_dict(self) -> dict[str, Any]:
        return {"experiment": "limits", **asdict(self),
                "note": "fixed end, step 0.6 → 20 N; bounds under the motor's speed, "
                        "voltage and current limits with the true plant's friction"}


def run_limits(setup: ExperimentSetup | None = None) -> LimitsResult:
    """The ``limits`` experiment (module docstring)."""
    setup = ExperimentSetup() if setup is None else setup
    lim = physical_limits(setup.profile, setup.mechanism, friction=setup.true_friction,
                          coulomb=setup.profile.pulley.coulomb_friction)
    free = physical_limits(setup.profile, setup.mechanism)
    return LimitsResult(
        max_motor_speed_rad_s=lim.max_motor_speed, max_cable_speed_m_s=lim.max_cable_speed,
        max_tension_rate_n_s=lim.max_tension_rate_f1,
        max_tension_rate_f0_n_s=lim.max_tension_rate_f0,
        min_step_time_s=lim.min_step_time, min_step_time_frictionless_s=free.min_step_time,
        travel_m=lim.travel, paper_step_time_s=PAPER_STEP_TIME,
        paper_step_possible=bool(lim.min_step_time <= PAPER_STEP_TIME),
        paper_step_ratio_to_bound=PAPER_STEP_TIME / lim.min_step_time)
