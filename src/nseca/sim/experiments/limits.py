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
from nseca.sim.experiments.spec import Bound, Experiment, Metric, PaperRef, Row, values

PAPER_STEP_TIME = 0.82 - 0.17
#: The step the bounds are computed for [N]: the paper's Fig. 11 step, preload → command.
STEP_F0, STEP_F1 = 0.6, 20.0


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
    prof, mech, fric, rod = setup.bound_inputs()
    lim = physical_limits(prof, mech, friction=fric, coulomb=rod, f0=STEP_F0, f1=STEP_F1)
    free = physical_limits(prof, mech, f0=STEP_F0, f1=STEP_F1)
    return LimitsResult(
        max_motor_speed_rad_s=lim.max_motor_speed, max_cable_speed_m_s=lim.max_cable_speed,
        max_tension_rate_n_s=lim.max_tension_rate_f1,
        max_tension_rate_f0_n_s=lim.max_tension_rate_f0,
        min_step_time_s=lim.min_step_time, min_step_time_frictionless_s=free.min_step_time,
        travel_m=lim.travel, paper_step_time_s=PAPER_STEP_TIME,
        paper_step_possible=bool(lim.min_step_time <= PAPER_STEP_TIME),
        paper_step_ratio_to_bound=PAPER_STEP_TIME / lim.min_step_time)


#: The bound of step times: the profile's minimum 0.6 → 20 N step time, true friction.
MIN_STEP_TIME = Bound("min step time", lambda lim: lim.min_step_time_s)


def paper_step_note(min_step_time_s: float | None = None) -> str:
    """The note on the paper's step time beside the physical bound (``min_step_time_s``:
    the bound computed in the run, when known)."""
    here = "" if min_step_time_s is None else f" ({min_step_time_s:.3g} s here)"
    return (f"paper step: {STEP_F1:g} N reached {PAPER_STEP_TIME:.2g} s after the command; "
            f"the bound is the profile's minimum {STEP_F0:g} → {STEP_F1:g} N step time with "
            f"the true plant's friction{here}")


def _notes(runs):
    run = runs.get("limits")
    return [paper_step_note(None if run is None else run["min_step_time_s"])]


EXPERIMENT = Experiment(
    name="limits", title="Physical limits of the hardware profile", runner=run_limits,
    result=LimitsResult, controlled=False,  # the bounds: one result, no controller
    paper=PaperRef("§3.1, §4.1 (docs/conventions.md: physical limits)",
                   answers="docs/conventions.md: physical limits",
                   summary="The paper gives no limits of its rig (motor speed, voltage, "
                   "current). Its fastest reported move is the step of Fig. 11: 20 N "
                   "reached 0.65 s after the command."),
    metrics=values(  # the bounds: values, not qualities
        Metric("max_motor_speed_rad_s", "rad/s", "the motor's no-load speed at the driver's "
               "supply voltage",
               label="Max motor speed"),
        Metric("max_cable_speed_m_s", "m/s", "the cable speed at that motor speed",
               label="Max cable speed"),
        Metric("max_tension_rate_n_s", "N/s", "the largest tension rate at 20 N, fixed end, "
               "true friction",
               label="Max tension rate at 20 N"),
        Metric("max_tension_rate_f0_n_s", "N/s", "the largest tension rate at the 0.6 N "
               "preload",
               label="Max tension rate at the 0.6 N preload"),
        Metric("min_step_time_s", "s", "the shortest 0.6 → 20 N step at a fixed end under the "
               "motor's speed, voltage and current limits, true friction",
               label="Min 0.6 → 20 N step time"),
        Metric("min_step_time_frictionless_s", "s", "the same without the pulley and "
               "guide-rod friction",
               label="Min step time without friction"),
        Metric("travel_m", "m", "the cable the motor reels in during that step",
               label="Cable reeled in during that step"),
        Metric("paper_step_time_s", "s", f"the paper's step: 20 N reached {PAPER_STEP_TIME:.2g} "
               "s after the command (Fig. 11)",
               label="Paper's step time"),
        Metric("paper_step_possible", "", "whether the paper's step time is at least the "
               "minimum one",
               label="Paper's step time physically possible"),
        Metric("paper_step_ratio_to_bound", "", "the paper's step time over the minimum one",
               label="Paper's step time ÷ min step time"),
    ),
    rows=(Row("max_cable_speed_m_s", bound=Bound("profile", lambda lim: lim.max_cable_speed_m_s),
              controllers=False),
          Row("max_tension_rate_n_s",
              bound=Bound("profile", lambda lim: lim.max_tension_rate_n_s), controllers=False),
          Row("min_step_time_s", paper=PAPER_STEP_TIME,
              bound=Bound("profile", lambda lim: lim.min_step_time_s), controllers=False)),
    notes=_notes)
