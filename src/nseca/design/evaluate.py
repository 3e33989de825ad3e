"""Evaluate a given mechanism (e.g. from a design file) against a muscle's passive curve."""

from __future__ import annotations

from nseca.design.metrics import DEFAULT_POINTS, check_points, evaluate_fit
from nseca.design.ranges import FitRange, default_fit_range
from nseca.design.result import DesignResult
from nseca.design.target import passive_force, validate_target
from nseca.mechanism import TriangularSpringMechanism
from nseca.muscle import Muscle


def evaluate_design(mechanism: TriangularSpringMechanism, muscle: Muscle,
                    fit_range: FitRange | None = None, target: str = "fiber", *,
                    method: str = "evaluated", n_points: int = DEFAULT_POINTS) -> DesignResult:
    """A :class:`DesignResult` for ``mechanism`` matched to ``muscle`` (no optimization):
    the same exact metrics as every design (:func:`nseca.design.metrics.evaluate_fit`)."""
    validate_target(target)
    check_points(n_points)
    fr = default_fit_range(muscle, target) if fit_range is None else fit_range
    dl = fr.grid(n_points)
    metrics = evaluate_fit(mechanism, dl, passive_force(muscle, dl, target))
    notes = () if metrics.covers_range else (
        f"stroke {metrics.stroke!r} m does not cover the fit range; rmse over the covered "
        f"{metrics.covered_fraction:.1%}: {metrics.rmse_covered!r} N",)
    return DesignResult.from_fit(mechanism, metrics, muscle=muscle.params.name, method=method,
                                 target=target, fit_range=fr, notes=notes)
