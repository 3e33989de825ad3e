"""Design every muscle of a model: one row per muscle, whatever happens to the others.

A real musculoskeletal model has muscles the actuator cannot emulate: a fit range longer
than any stroke the bounds allow (a sartorius), a muscle type nseca does not model (a
Millard2012EquilibriumMuscle). :func:`design_rows` designs each muscle on its own and
returns a :class:`DesignRow` for every one — the design, or why there is none — so one
infeasible muscle never hides the others. Only a mistake in the options (a bad envelope,
a bad force scale) raises: it would fail every row alike.

The designs run on :func:`nseca.executor.run_batch`, the runner of every batch: in
``workers`` local processes, or on a Dask cluster with ``scheduler`` (the same rows either
way: a design is deterministic in its options). The fit ranges are computed first, in this
process: they need the model loaded once, in OpenSim when it is not built in, so the
workers need nseca but not OpenSim.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from nseca.design.ranges import FitRange
from nseca.errors import NsecaError
from nseca.executor import run_batch

#: Row statuses.
DESIGNED, INFEASIBLE, SKIPPED = "designed", "infeasible", "skipped"


@dataclass(frozen=True)
class DesignRow:
    """One muscle of a model: its design (``status`` "designed"), or the reason it has
    none ("infeasible": the fit range, the bounds or the accuracy; "skipped": a muscle
    type nseca does not model, named in ``muscle_type``)."""

    muscle: str
    status: str
    result: Any = None
    fit_range: FitRange | None = None
    reason: str = ""
    muscle_type: str = "Thelen2003Muscle"
    #: the scaled target's peak over the fit range, S·F_PE(hi) [N] (designed rows)
    target_peak: float | None = None

    @property
    def design(self) -> Any:
        """The row's :class:`~nseca.design.DesignResult` (an L9 test's best group), or None."""
        r = self.result
        return r.to_design() if hasattr(r, "to_design") else r

    def to_dict(self) -> dict[str, Any]:
        d: dict[str, Any] = {"muscle": self.muscle, "status": self.status,
                             "type": self.muscle_type}
        design = self.design
        if design is not None:
            d.update(self.result.to_dict() if design is self.result else
                     {**design.to_dict(), "method_result": self.result.to_dict()})
            peak = self.target_peak
            d["target_peak_n"] = peak
            d["rmse_percent_of_peak"] = (100.0 * design.rmse / peak) if peak else None
        elif self.fit_range is not None:
            d.update({"range": list(self.fit_range.as_tuple()),
                      "range_source": self.fit_range.source})
        if self.reason:
            d["reason"] = self.reason
        return d


def _design_one(job: tuple, seed: int = 0) -> tuple[str, Any, str, float | None]:
    """One muscle's design as (name, result or None, reason, target peak); ``seed`` (the
    batch runner's) is unused: the design's options carry their own."""
    name, muscle, fit_range, design = job
    try:
        result = design(muscle, fit_range)
    except NsecaError as exc:
        return name, None, " ".join(str(exc).split()), None
    return name, result, "", target_peak(muscle, result)


def target_peak(muscle: Any, result: Any) -> float | None:
    """S·max F_PE over the design's fit range [N]: what its RMSE is a fraction of."""
    from nseca.design.target import passive_force

    d = result.to_design() if hasattr(result, "to_design") else result
    if not hasattr(d, "fit_range"):
        return None
    grid = d.fit_range.grid()
    return float(np.max(passive_force(muscle, grid, d.target, d.force_scale)))


def design_rows(muscles: Mapping[str, Any], design: Callable[[Any, FitRange], Any],
                fit_range: Callable[[Any], FitRange], *,
                skipped: Iterable[tuple[str, str]] = (), workers: int = 1,
                progress: bool = False, scheduler: Any = None) -> list[DesignRow]:
    """A row per muscle of ``muscles`` (name → Muscle), in order, then one per ``skipped``
    (name, type). ``fit_range(muscle)`` gives each muscle's range and ``design(muscle,
    range)`` its design (a picklable callable when ``workers`` > 1 or with ``scheduler``);
    a :class:`~nseca.errors.NsecaError` from either makes that muscle's row infeasible with
    the error's message as the reason. The designs run in ``workers`` local processes, or
    on the Dask cluster of ``scheduler`` (an address or a ``distributed.Client``, see
    :func:`~nseca.executor.run_batch`); ``progress`` shows a bar on a terminal."""
    ranges: dict[str, FitRange | None] = {}
    reasons: dict[str, str] = {}
    for name, m in muscles.items():
        try:
            ranges[name] = fit_range(m)
        except NsecaError as exc:
            ranges[name] = None
            reasons[name] = " ".join(str(exc).split())
    jobs = [(n, m, ranges[n], design) for n, m in muscles.items() if ranges[n] is not None]
    done = run_batch(_design_one, jobs, workers=workers, progress=progress, desc="designing",
                     scheduler=scheduler)
    results = {name: (result, reason, peak) for name, result, reason, peak in done}
    rows = []
    for name in muscles:
        if name in reasons:
            rows.append(DesignRow(name, INFEASIBLE, reason=reasons[name]))
            continue
        result, reason, peak = results[name]
        rows.append(DesignRow(name, DESIGNED if result is not None else INFEASIBLE, result,
                              ranges[name], reason, target_peak=peak))
    rows += [DesignRow(n, SKIPPED, reason=f"{t} is not modelled (only Thelen2003Muscle)",
                       muscle_type=t) for n, t in skipped]
    return rows


def default_workers() -> int:
    """Worker processes for a model's designs: the machine's cores, at most 2 (nseca's
    target machine has two)."""
    return max(1, min(2, os.cpu_count() or 1))
