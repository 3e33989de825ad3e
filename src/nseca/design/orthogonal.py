"""The paper's L9(3⁴) orthogonal test over k, a, b (§3.3, Table 1, Fig. 6).

Table 1's levels: k ∈ {3750, 4000, 4250} N/m, a ∈ {0.01, 0.015, 0.02} m,
b ∈ {0.02, 0.025, 0.03} m, with c = 0.01 m fixed. The nine groups are the first three
columns of the standard L9(3⁴) array (the fourth column is left empty):
(1,1,1), (1,2,2), (1,3,3), (2,1,2), (2,2,3), (2,3,1), (3,1,3), (3,2,1), (3,3,2) for (k, a, b).

Each group's curve is evaluated against the target over the fit range
(:func:`nseca.design.metrics.evaluate_fit`). The **best group** is the one with the lowest
RMSE among the groups whose stroke covers the fit range; if none covers it, the lowest RMSE
over the covered part, and :attr:`L9Result.best_covers_range` says so. The paper's stated
result (4250 N/m, 0.025 m, 0.025 m, 0.01 m — not a combination of Table 1's levels, see
docs/conventions.md, "Erratum: Table 1 and group 7") is evaluated beside the nine groups.

:meth:`L9Result.range_analysis` is the orthogonal test's classic range ("K/R") analysis:
for each factor the mean RMSE of the three groups at each level, the range R (max − min of
those means; a larger R means the factor matters more) and the level with the lowest
mean. It uses the RMSE over the covered part (``rmse_covered``), because a group that does
not cover the range has an infinite full-range RMSE; the combination of the best levels
is a prediction to check, not a result (it need not be a row of the array).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from nseca.design.metrics import DEFAULT_POINTS, FitMetrics, check_points, evaluate_fit
from nseca.design.ranges import FitRange, default_fit_range
from nseca.design.result import DesignResult
from nseca.design.target import passive_force, validate_target
from nseca.mechanism import TriangularSpringMechanism
from nseca.muscle import Muscle

#: Table 1: the three levels of each factor, SI.
TABLE1_LEVELS: dict[str, tuple[float, float, float]] = {
    "k": (3750.0, 4000.0, 4250.0),
    "a": (0.01, 0.015, 0.02),
    "b": (0.02, 0.025, 0.03),
}
#: Table 1's fixed pulley spacing c [m].
TABLE1_C = 0.01

#: The standard L9(3⁴) orthogonal array (1-based levels), rows = groups 1..9.
L9_ARRAY: tuple[tuple[int, int, int, int], ...] = (
    (1, 1, 1, 1), (1, 2, 2, 2), (1, 3, 3, 3),
    (2, 1, 2, 3), (2, 2, 3, 1), (2, 3, 1, 2),
    (3, 1, 3, 2), (3, 2, 1, 3), (3, 3, 2, 1),
)


@dataclass(frozen=True)
class L9Group:
    """One evaluated parameter set: group number (1-based; 0 for the paper's stated set)."""

    group: int
    levels: tuple[int, int, int] | None
    mechanism: TriangularSpringMechanism
    metrics: FitMetrics

    def to_dict(self) -> dict:
        m = self.mechanism
        d = {"group": self.group, "levels": self.levels,
             "k": m.k, "a": m.a, "b": m.b, "c": m.c}
        d.update(self.metrics.to_dict())
        return d


@dataclass(frozen=True)
class L9Result:
    """The L9 test of one muscle: nine groups, the best, and the paper's stated set."""

    muscle: str
    target: str
    fit_range: FitRange
    groups: tuple[L9Group, ...]
    best: int
    best_covers_range: bool
    paper_stated: L9Group
    extension: np.ndarray
    target_force: np.ndarray

    @property
    def best_group(self) -> L9Group:
        return self.groups[self.best - 1]

    def range_analysis(self) -> dict:
        """Level means K1..K3 of ``rmse_covered`` per factor, range R, best level."""
        scores = np.array([g.metrics.rmse_covered for g in self.groups])
        out: dict[str, dict] = {}
        for col, name in enumerate(("k", "a", "b")):
            levels = np.array([g.levels[col] for g in self.groups])
            means = [float(np.mean(scores[levels == lv])) for lv in (1, 2, 3)]
            out[name] = {"level_means": means, "range": max(means) - min(means),
                         "best_level": int(np.argmin(means)) + 1}
        out["order"] = sorted(("k", "a", "b"), key=lambda n: -out[n]["range"])
        return out

    def to_design(self, group: int | None = None) -> DesignResult:
        """The chosen group (default: the best) as a :class:`DesignResult` to save."""
        g = self.best_group if group is None else (
            self.paper_stated if group == 0 else self.groups[group - 1])
        method = "l9 paper stated set" if g.group == 0 else f"l9 group {g.group}"
        notes = () if g.metrics.covers_range else (
            f"stroke {g.metrics.stroke!r} m does not cover the fit range; rmse over the "
            f"covered {g.metrics.covered_fraction:.1%}: {g.metrics.rmse_covered!r} N",)
        return DesignResult.from_fit(g.mechanism, g.metrics, muscle=self.muscle, method=method,
                                     target=self.target, fit_range=self.fit_range, notes=notes)

    def to_dict(self) -> dict:
        return {
            "muscle": self.muscle, "target": self.target, "method": "l9",
            "range": list(self.fit_range.as_tuple()), "range_source": self.fit_range.source,
            "groups": [g.to_dict() for g in self.groups], "best": self.best,
            "best_covers_range": self.best_covers_range,
            "paper_stated": self.paper_stated.to_dict(),
            "range_analysis": self.range_analysis(),
            "paper_stated_vs_best": {
                "rmse_ratio": (self.paper_stated.metrics.rmse / self.best_group.metrics.rmse
                               if self.best_group.metrics.rmse > 0 else None),
                "paper_stated_covers_range": self.paper_stated.metrics.covers_range,
            },
        }


def l9_mechanisms(levels: dict[str, tuple[float, float, float]] | None = None,
                  c: float = TABLE1_C) -> tuple[TriangularSpringMechanism, ...]:
    """The nine mechanisms of the L9 array for ``levels`` (default Table 1), groups 1..9."""
    lv = TABLE1_LEVELS if levels is None else levels
    return tuple(TriangularSpringMechanism(lv["k"][i - 1], lv["a"][j - 1], lv["b"][m - 1], c)
                 for i, j, m, _ in L9_ARRAY)


def l9_test(muscle: Muscle, fit_range: FitRange | None = None, target: str = "fiber", *,
            levels: dict[str, tuple[float, float, float]] | None = None,
            c: float = TABLE1_C, n_points: int = DEFAULT_POINTS) -> L9Result:
    """Run the L9(3⁴) orthogonal test of Table 1 against ``muscle``'s passive curve."""
    validate_target(target)
    check_points(n_points)
    fr = default_fit_range(muscle, target) if fit_range is None else fit_range
    dl = fr.grid(n_points)
    f_target = passive_force(muscle, dl, target)
    groups = tuple(
        L9Group(g, tuple(L9_ARRAY[g - 1][:3]), mech, evaluate_fit(mech, dl, f_target))
        for g, mech in enumerate(l9_mechanisms(levels, c), start=1))
    covering = [g for g in groups if g.metrics.covers_range]
    if covering:
        best = min(covering, key=lambda g: g.metrics.rmse)
    else:
        best = min(groups, key=lambda g: g.metrics.rmse_covered)
    stated = TriangularSpringMechanism.paper_stated()
    paper = L9Group(0, None, stated, evaluate_fit(stated, dl, f_target))
    return L9Result(muscle=muscle.params.name, target=target, fit_range=fr, groups=groups,
                    best=best.group, best_covers_range=bool(covering), paper_stated=paper,
                    extension=dl, target_force=f_target)
