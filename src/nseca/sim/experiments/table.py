"""The paper's numbers beside the ``paper`` and ``improved`` controllers on the same
imperfect plant, each as a ratio to its physical bound where physics gives one (times:
the minimum step time of the hardware profile). Errors have no physical bound but 0, and
the bandwidth is measured with amplitudes kept under the slew-rate bound (ratio None);
the ``limits`` rows give the bounds themselves (and the paper's step time beside the
minimum one).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from nseca.sim.experiments.setup import CONTROLLERS, ExperimentSetup


@dataclass(frozen=True)
class TableRow:
    """One metric: the paper's reported value (``paper``; ``paper_reported`` in
    :meth:`to_dict`), both controllers' values (keys ``"paper"``, ``"improved"``), the
    bound and the ratios."""

    experiment: str
    metric: str
    unit: str
    paper: float | None
    values: dict[str, float | None]
    bound: float | None = None
    bound_name: str = ""

    def ratio(self, controller: str) -> float | None:
        v = self.values.get(controller)
        if v is None or self.bound is None or not math.isfinite(v) or self.bound == 0:
            return None
        return float(v / self.bound)

    def to_dict(self) -> dict[str, Any]:
        d = {"experiment": self.experiment, "metric": self.metric, "unit": self.unit,
             "paper_reported": self.paper, "bound": self.bound, "bound_name": self.bound_name}
        for c in CONTROLLERS:
            d[c] = self.values.get(c)
            d[f"{c}_ratio_to_bound"] = self.ratio(c)
        return d


def _fmt(v: Any) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return str(v)
    if isinstance(v, float) and not math.isfinite(v):
        return "nan"
    return f"{v:.4g}"


@dataclass(frozen=True)
class ComparisonTable:
    """Rows of :class:`TableRow`; :meth:`format` gives the text the CLI prints."""

    rows: tuple[TableRow, ...]
    notes: tuple[str, ...] = field(default=())

    def to_dict(self) -> dict[str, Any]:
        return {"rows": [r.to_dict() for r in self.rows], "notes": list(self.notes)}

    def format(self) -> str:
        head = ["experiment", "metric", "unit", "paper", "paper-ctl", "ratio", "improved",
                "ratio", "bound"]
        lines = [head]
        for r in self.rows:
            lines.append([r.experiment, r.metric, r.unit, _fmt(r.paper),
                          _fmt(r.values.get("paper")), _fmt(r.ratio("paper")),
                          _fmt(r.values.get("improved")), _fmt(r.ratio("improved")),
                          f"{_fmt(r.bound)} {r.bound_name}".strip()])
        width = [max(len(x[j]) for x in lines) for j in range(len(head))]
        out = ["  ".join(c.ljust(w) for c, w in zip(row, width, strict=True)) for row in lines]
        out.insert(1, "  ".join("-" * w for w in width))
        return "\n".join(out + [f"note: {n}" for n in self.notes])


def rows_for(experiment: str, results: dict[str, Any], setup: ExperimentSetup,
             limits: Any) -> list[TableRow]:
    """Table rows of one experiment from ``{controller: result}`` (a controller may be
    missing)."""
    def val(c: str, key: str) -> float | None:
        r = results.get(c)
        if r is None:
            return None
        d = r.to_dict()
        v = d.get(key)
        return None if v is None else float(v)

    vals = lambda key: {c: val(c, key) for c in CONTROLLERS}  # noqa: E731
    t_min = limits.min_step_time_s
    if experiment == "friction":
        from nseca.sim.experiments.friction import PAPER
        return [TableRow("friction", "max_error_before_n", "N", PAPER["max_error_before_n"],
                         vals("max_error_before_n")),
                TableRow("friction", "max_error_after_n", "N", PAPER["max_error_after_n"],
                         vals("max_error_after_n")),
                TableRow("friction", "max_error_after_unloading_n", "N", None,
                         vals("max_error_after_unloading_n"))]
    if experiment == "step":
        from nseca.sim.experiments.step import PAPER
        return [TableRow("step", "time_to_target_s", "s", PAPER["time_to_target_s"],
                         vals("time_to_target_s"), t_min, "min step time"),
                TableRow("step", "settling_time_s", "s", PAPER["settling_time_s"],
                         vals("settling_time_s"), t_min, "min step time"),
                TableRow("step", "rise_time_s", "s", None, vals("rise_time_s"), t_min,
                         "min step time"),
                TableRow("step", "overshoot_n", "N", PAPER["overshoot_n"],
                         vals("overshoot_n")),
                TableRow("step", "steady_state_error_n", "N", None,
                         vals("steady_state_error_n"))]
    if experiment == "sine":
        from nseca.sim.experiments.sine import PAPER
        return [TableRow("sine", "peak_error_n", "N", PAPER["peak_error_n"],
                         vals("peak_error_n")),
                TableRow("sine", "rms_error_n", "N", None, vals("rms_error_n")),
                TableRow("sine", "phase_lag_s", "s", None, vals("phase_lag_s"))]
    if experiment == "passive":
        return [TableRow("passive", "rmse_vs_mechanism_n", "N", None,
                         vals("rmse_vs_mechanism_n")),
                TableRow("passive", "rmse_vs_muscle_n", "N", None, vals("rmse_vs_muscle_n"))]
    if experiment == "bode":
        return [TableRow("bode", "bandwidth_hz", "Hz", None, vals("bandwidth_hz")),
                TableRow("bode", "peak_gain_db", "dB", None, vals("peak_gain_db"))]
    if experiment == "contraction":
        return [TableRow("contraction", "rmse_n", "N", 3.3483, vals("rmse_n")),
                TableRow("contraction", "max_error_n", "N", None, vals("max_error_n"))]
    if experiment in ("isometric", "quick-release"):
        return [TableRow(experiment, "rmse_n", "N", None, vals("rmse_n"))]
    if experiment == "limits":
        return [TableRow("limits", k, u, p, {}, float(getattr(limits, k)), "profile")
                for k, u, p in (("max_cable_speed_m_s", "m/s", None),
                                ("max_tension_rate_n_s", "N/s", None),
                                ("min_step_time_s", "s", limits.paper_step_time_s))]
    raise KeyError(experiment)


NOTES = ("sine command read as F(t) = 2.5 N + 22 N·(1 − cos(2πt/4 s))/2 "
         "(docs/conventions.md: sine offset)",
         "paper step: 20 N reached 0.65 s after the command; the bound is the profile's "
         "minimum 0.6 → 20 N step time with the true plant's friction",
         "passive: motor held, controller-independent")


def comparison_table(setup: ExperimentSetup | None = None,
                     experiments: tuple[str, ...] = ("limits", "friction", "step", "sine",
                                                     "passive", "bode")) -> ComparisonTable:
    """Run the experiments for both controllers and tabulate (module docstring)."""
    from nseca.sim.experiments import run_experiment
    from nseca.sim.experiments.limits import run_limits

    setup = ExperimentSetup() if setup is None else setup
    lim = run_limits(setup)
    rows: list[TableRow] = []
    for name in experiments:
        if name == "limits":
            rows += rows_for("limits", {}, setup, lim)
            continue
        if name == "passive":
            r = run_experiment("passive", setup)
            res = {c: r for c in CONTROLLERS}
        else:
            res = {c: run_experiment(name, setup, c) for c in CONTROLLERS}
        rows += rows_for(name, res, setup, lim)
    return ComparisonTable(rows=tuple(rows), notes=NOTES)
