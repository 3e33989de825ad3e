"""The stages of ``nseca reproduce``, in the paper's order, and the paper-versus-nseca table.

Each stage answers one part of the paper (section and figure in its ``paper_ref``) and
leaves in ``ctx.shared`` what later stages need: the muscle, the designs, the identified
friction fit. A stage whose inputs are missing (an earlier stage failed) falls back to
the built-in defaults and says so in its notes.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from nseca.report.pipeline import Context, Stage, StageOutput, StageResult


def _muscle(ctx: Context):
    """The muscle of the run: from ``--osim`` when given, else the built-in library."""
    if "muscle" not in ctx.shared:
        from nseca.muscle import get_muscle, load_osim

        if ctx.osim is not None:
            muscles = load_osim(ctx.osim)
            if ctx.muscle not in muscles:
                from nseca.errors import ParameterError

                raise ParameterError("muscle", ctx.muscle, f"one of {sorted(muscles)}")
            ctx.shared["muscle"] = muscles[ctx.muscle]
        else:
            ctx.shared["muscle"] = get_muscle(ctx.muscle)
    return ctx.shared["muscle"]


def stage_muscle(ctx: Context, out: Path) -> StageOutput:
    """§2, Fig. 2: the Hill model's force composition."""
    from nseca.muscle.composition import force_composition
    from nseca.report.fig_muscle import save_force_composition

    m = _muscle(ctx)
    comp = force_composition(m, points=261)
    p = m.params
    i = int(comp.total_force.argmax())
    metrics = {
        "max_isometric_force_n": p.max_isometric_force,
        "optimal_fiber_length_m": p.optimal_fiber_length,
        "tendon_slack_length_m": p.tendon_slack_length,
        "peak_active_force_n": float(comp.active_force.max()),
        "passive_force_at_1_5_lopt_n": float(m.passive_force_length(1.5) * p.max_isometric_force),
        "peak_total_force_n": float(comp.total_force[i]),
        "peak_total_at_l_norm": float(comp.normalized_length[i]),
    }
    return StageOutput(metrics, [save_force_composition(comp, out / "figures")])


def stage_design(ctx: Context, out: Path) -> StageOutput:
    """§3.3, Table 1, Fig. 6 and 13: the L9 orthogonal test and the constrained optimizer."""
    from nseca.design import DesignBounds, l9_test, optimize_design, size_tradeoff
    from nseca.report.fig_design import plot_design, plot_l9, plot_tradeoff

    m = _muscle(ctx)
    l9 = l9_test(m)
    table1 = optimize_design(m, bounds=DesignBounds.table1(), seed=ctx.seed)
    best = optimize_design(m, seed=ctx.seed)
    trade = size_tradeoff(m, seed=ctx.seed)
    best_l9 = l9.groups[l9.best - 1]
    ctx.shared["design_optimized"] = best
    figs = [
        plot_l9(l9, out / "figures", muscle=m),
        plot_design(best, m, out / "figures", stem="fig13_passive_design_optimized"),
        _captioned(plot_tradeoff(trade, out / "figures"), "tradeoff", ""),
    ]
    best.save(out / "data" / "design_optimized.toml")
    g7 = l9.groups[6]
    metrics = {
        "fit_range_m": list(l9.fit_range.as_tuple()),
        "l9_rmse_n": [g.metrics.rmse for g in l9.groups],
        "l9_best_group": l9.best,
        "l9_best_rmse_n": best_l9.metrics.rmse,
        "group7_rmse_n": g7.metrics.rmse,
        "paper_stated_covers_range": l9.paper_stated.metrics.covers_range,
        "paper_stated_rmse_covered_n": l9.paper_stated.metrics.rmse_covered,
        "optimized_table1_bounds": table1.to_dict(),
        "optimized": best.to_dict(),
        "improvement_vs_best_l9": best_l9.metrics.rmse / best.rmse,
        "tradeoff": trade.to_dict(),
    }
    notes = [
        f"Best L9 group: {l9.best}; the standard array's group 7 (4250 N/m, 0.01 m, 0.03 m) "
        f"has RMSE {g7.metrics.rmse:.3g} N. The paper's stated set (4250 N/m, 0.025 m, "
        f"0.025 m) has a stroke of {l9.paper_stated.metrics.stroke * 1e3:.1f} mm, "
        + ("which covers" if l9.paper_stated.metrics.covers_range else "short of")
        + f" the fit range ({l9.fit_range.hi * 1e3:.1f} mm).",
    ]
    return StageOutput(metrics, figs, notes)


def _setup(ctx: Context):
    """The imperfect plant shared by the experiments (built once per run)."""
    if "setup" not in ctx.shared:
        from nseca.sim.experiments.setup import load_setup

        setup = load_setup(profile=str(ctx.profile) if ctx.profile else None, seed=ctx.seed)
        if setup.muscle != ctx.muscle:
            from dataclasses import replace

            setup = replace(setup, muscle=ctx.muscle)
        ctx.shared["setup"] = setup
    return ctx.shared["setup"]


#: What each experiment's figure answers in the paper, where it has no figure number.
_ANSWERS = {"limits": "docs/conventions.md: physical limits (no paper figure)",
            "bode": "§5.2's bandwidth remark (no paper figure)",
            "isometric": "§6, future work (no paper figure)",
            "tradeoff": "§3.3's size remark (no paper figure)",
            "quick-release": "§6, future work (no paper figure)"}


def _captioned(fig: Any, name: str, controller: str) -> Any:
    """``fig`` with a caption naming its controller and what in the paper it answers."""
    from dataclasses import replace

    who = f"`{controller}` controller. " if controller else ""
    answers = fig.paper_figure or _ANSWERS.get(name, "")
    return replace(fig, paper_figure=answers, caption=f"{who}{fig.caption}")


def _experiment(name: str, *, both: bool = True):
    """A stage running experiment ``name`` for both controllers (or once)."""

    def run(ctx: Context, out: Path) -> StageOutput:
        from nseca.report.fig_control import plot_function
        from nseca.sim.experiments import run_experiment
        from nseca.sim.experiments.limits import run_limits
        from nseca.sim.experiments.setup import CONTROLLERS
        from nseca.sim.experiments.table import NOTES, rows_for

        setup = _setup(ctx)
        if "limits" not in ctx.shared:  # once per run (setdefault would compute it each time)
            ctx.shared["limits"] = run_limits(setup)
        lim = ctx.shared["limits"]
        if name == "limits":
            results: dict[str, Any] = {}
            runs = {"": lim}
        elif both:
            results = {c: run_experiment(name, setup, c) for c in CONTROLLERS}
            runs = results
        else:
            r = run_experiment(name, setup)
            results = {c: r for c in CONTROLLERS}
            runs = {"": r}
        figs, metrics = [], {}
        for ctl, res in runs.items():
            stem = f"{name}_{ctl}" if ctl else name
            fig = plot_function(name)(res, out / "figures", stem)
            figs.append(_captioned(fig, name, ctl))
            for j, log in enumerate(getattr(res, "logs", ()) or ()):
                log.to_csv(out / "data" / f"{stem}_log{j}.csv")
            d = res.to_dict()
            metrics[ctl or name] = {k: v for k, v in d.items()
                                    if isinstance(v, (int, float, str, bool)) or v is None}
        rows = rows_for(name, results, setup, lim)
        metrics["table_rows"] = [r.to_dict() for r in rows]
        notes = [n for n in NOTES if n.split(":")[0].split()[0] in (name, "paper")]
        if name == "contraction":
            notes += _contraction_extra(setup, results, metrics)
        return StageOutput(metrics, figs, notes)

    return run


def _contraction_extra(setup: Any, results: dict[str, Any], metrics: dict[str, Any]
                       ) -> list[str]:
    """The virtual muscle's other length sources beside its default (sensors + observer):
    told the planned length (the paper's Fig. 7a), and Eq. 18 alone (no end observer)."""
    from nseca.sim.experiments.contraction import run_contraction

    told = run_contraction(setup, "improved", length_source="reference")
    eq18 = run_contraction(setup, "improved", end_observer=False)
    for key, res, label in (("improved_reference_length", told,
                             "rmse_n, told the planned length (Fig. 7a)"),
                            ("improved_eq18_only", eq18,
                             "rmse_n, Eq. 18 only (no end observer)")):
        metrics[key] = {"rmse_n": res.metrics["rmse_n"],
                        "max_error_n": res.metrics["max_error_n"]}
        metrics["table_rows"].append({
            "experiment": "contraction", "metric": label, "unit": "N",
            "paper_reported": None, "paper": None, "improved": res.metrics["rmse_n"],
            "bound": None})
    d = results["improved"].to_dict()
    return [
        f"Muscle force scaled by {d['force_scale']:.3g} (peak {d['peak_reference_n']:.0f} N, "
        "the actuator's ~50 N design force) and the motion played "
        f"{d['time_scale']:.3g}× slower (the motor's cable speed cannot follow the 4 s "
        "motion; the muscle's v_max is scaled alike, so the forces are unchanged).",
        "The virtual muscle renders the Hill force at its measured length and velocity: "
        "length by Eq. 18 from encoder and spring sensor, with an end observer that reads "
        "the tension from the motor current (Eq. 17, 23) while the pulley sticks. Told the "
        f"planned length instead (the paper's Fig. 7a): {told.metrics['rmse_n']:.3g} N; "
        f"Eq. 18 alone: {eq18.metrics['rmse_n']:.3g} N. The observer needs the motor's "
        "constants to about 2 % (a 10 % error in its Coulomb friction gives ≈ 3.5 N).",
        f"Reference force: {d['reference']}; measured by the {d['metric_source']}.",
    ]


STAGES: tuple[Stage, ...] = (
    Stage("muscle", "Hill muscle model: force composition", "§2, Eq. 1–8, Fig. 2",
          stage_muscle),
    Stage("design", "Spring mechanism design: L9 test and optimizer",
          "§3.2–3.3, Eq. 9–16, Table 1, Fig. 6, Fig. 13", stage_design),
    Stage("limits", "Physical limits of the hardware profile",
          "§3.1, §4.1 (docs/conventions.md: physical limits)", _experiment("limits")),
    Stage("friction", "Friction identification and compensation", "§4.1, §5.2, Eq. 19–21, "
          "Fig. 9–10", _experiment("friction")),
    Stage("step", "Force step response", "§5.2, Fig. 11", _experiment("step")),
    Stage("sine", "Sinusoidal force tracking", "§5.2, Fig. 12", _experiment("sine")),
    Stage("bode", "Closed-loop force frequency response", "§5.2 (bandwidth)",
          _experiment("bode")),
    Stage("passive", "Passive elasticity, motor held", "§5.3, Fig. 13",
          _experiment("passive", both=False)),
    Stage("contraction", "Active contraction: OpenSim activation in, muscle-like force out",
          "§5.4, Fig. 14–15", _experiment("contraction")),
    Stage("isometric", "Isometric contractions against the force–length curve",
          "§6 (future work)", _experiment("isometric")),
    Stage("quick-release", "Quick release against the force–velocity curve",
          "§6 (future work)", _experiment("quick-release")),
)


def _metric(results: Sequence[StageResult], stage: str, *path: str) -> Any:
    for r in results:
        if r.name == stage and r.status == "ok":
            value: Any = r.metrics
            for key in path:
                if not isinstance(value, dict) or key not in value:
                    return None
                value = value[key]
            return value
    return None


def paper_table(results: Sequence[StageResult]) -> list[dict[str, Any]]:
    """The paper's reported numbers beside nseca's (``None`` where a stage failed)."""
    m = lambda *p: _metric(results, *p)  # noqa: E731
    rows = [
        {"quantity": "design: RMSE vs the muscle's passive curve (paper ctl column: best "
                     "L9 group; improved: optimizer)",
         "paper": None, "nseca_paper": m("design", "l9_best_rmse_n"),
         "nseca_improved": m("design", "optimized", "rmse"), "bound": None, "unit": "N",
         "section": "§3.3, Table 1, Fig. 6"},
    ]
    sections = {s.name: s.paper_ref for s in STAGES}
    for r in results:
        if r.status != "ok":
            continue
        for t in r.metrics.get("table_rows", ()):
            rows.append({
                "quantity": f"{t['experiment']}: {t['metric']}",
                "paper": t["paper_reported"], "nseca_paper": t["paper"],
                "nseca_improved": t["improved"],
                "bound": t["bound"], "unit": t["unit"], "section": sections.get(r.name, ""),
            })
    return rows
