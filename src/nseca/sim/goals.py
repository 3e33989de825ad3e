"""The goals of issue 13 for the ``improved`` controller: one place for the numbers.

Each :class:`Goal` bounds a statistic (the ensemble's nearest-rank ``p95``,
:mod:`nseca.sim.ensemble`) of one experiment metric over plants drawn from the default
tolerances: the improved controller must keep its lead there. The report's front table
(:func:`nseca.report.stages.paper_table`), the ensemble figures and the tests read them
from :data:`GOALS`.

============  ======================  =========  ==========================================
experiment    metric                  goal       meaning
============  ======================  =========  ==========================================
step          settling_over_bound     ≤ 1.2      settling time over the plant's own bound
step          overshoot_pct_of_step   ≤ 1 %      overshoot against the command, % of step
step          steady_state_error_pct  ≤ 0.5 %    |steady-state error|, % of the command
sine          peak_error_n            ≤ 0.5 N    largest |tension − command|
contraction   rmse_n                  ≤ 1 N      RMS against the Hill reference
isometric     rmse_n                  ≤ 0.2 N    RMS of the held tensions
============  ======================  =========  ==========================================
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType


@dataclass(frozen=True)
class Goal:
    """``statistic`` of ``experiment``'s ``metric`` for ``controller`` must be ≤ ``limit``
    (in the metric's ``unit``)."""

    experiment: str
    metric: str
    limit: float
    unit: str = ""
    controller: str = "improved"
    statistic: str = "p95"

    @property
    def label(self) -> str:
        """The goal as text: ``"≤ 1.2"``, ``"≤ 0.5 N"``."""
        return f"≤ {self.limit:g}" + (f" {self.unit}" if self.unit else "")

    def met(self, value: float | None, unmeasured: int = 0) -> bool | None:
        """Whether ``value`` meets the goal. No finite value: False when plants were
        ``unmeasured`` (the ensemble counts them as the worst values, so the statistic
        lies beyond any limit), else None (nothing was measured)."""
        if value is None or not math.isfinite(value):
            return False if unmeasured > 0 else None
        return bool(value <= self.limit)


_GOALS = (
    Goal("step", "settling_over_bound", 1.2),
    Goal("step", "overshoot_pct_of_step", 1.0, "%"),
    Goal("step", "steady_state_error_pct", 0.5, "%"),
    Goal("sine", "peak_error_n", 0.5, "N"),
    Goal("contraction", "rmse_n", 1.0, "N"),
    Goal("isometric", "rmse_n", 0.2, "N"),
)
#: (experiment, metric) → :class:`Goal` (module docstring).
GOALS: Mapping[tuple[str, str], Goal] = MappingProxyType(
    {(g.experiment, g.metric): g for g in _GOALS})


def goal_for(experiment: str, metric: str) -> Goal | None:
    """The goal of ``experiment``'s ``metric``, or None where issue 13 sets none."""
    return GOALS.get((experiment, metric))
