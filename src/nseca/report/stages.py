"""The stages of ``nseca reproduce``, in the paper's order, and the paper-versus-nseca table.

Each stage answers one part of the paper (section and figure in its ``paper_ref``) and
leaves in ``ctx.shared`` what later stages need: the muscle, the designs, the setup and
its physical limits. A stage whose inputs are missing (an earlier stage failed) falls
back to the built-in defaults and says so in its notes.

After the muscle and the design comes the calibration of the twin (its record and the
twin beside the ``dissipative`` variant: :mod:`nseca.report.calibration_stage`), then one
stage per entry of the experiment registry
(:data:`nseca.sim.experiments.REGISTRY`): its title, paper reference, runs, table rows,
variants and notes all come from the entry, its figures from the report's figure
registry (:mod:`nseca.report.experiment_figures`). Last, the ``ensemble`` stage
(:mod:`nseca.report.ensemble_stage`) runs step, sine, contraction and isometric for both
controllers over plants drawn from the tolerances; when it ran, the table's rows of those
experiments carry each controller's nominal value and p95 and the issue-13 goals.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from nseca.report.calibration_stage import PAPER_REF as CALIBRATION_REF
from nseca.report.calibration_stage import TITLE as CALIBRATION_TITLE
from nseca.report.ensemble_stage import PAPER_REF as ENSEMBLE_REF
from nseca.report.ensemble_stage import TITLE as ENSEMBLE_TITLE
from nseca.report.pipeline import (
    Context,
    KeyNumber,
    KeyTable,
    Stage,
    StageOutput,
    StageResult,
    StageSkipped,
)
from nseca.sim.experiments.registry import REGISTRY
from nseca.sim.experiments.spec import Experiment

#: What the paper did and found in the parts answered by the stages that are not
#: experiments (the experiments' own are their ``paper.summary``).
PAPER_SUMMARIES = {
    "datasheet": ("The paper names the parts (a CBL2453-2423f motor with a 100:1 reducer, "
                  "27.28 N·m rated output torque, the KSF50 sensor's 50 mm stroke and "
                  "0.1 % linearity, the BSLS-1's ±20 kg range) but gives no datasheet of "
                  "the actuator as a whole."),
    "muscle": "The paper models the long head of the biceps brachii with an improved Hill "
              "model (series and parallel elastic elements, a contraction element, "
              "pennation; Eq. 1–8) and shows its active, passive and total force against "
              "the fiber length (Fig. 2).",
    "design": "Three factors of the spring mechanism (k, a, b; c fixed at 0.01 m) at three "
              "levels (Table 1) were compared in an L9 orthogonal test (Fig. 6). The "
              "paper picked group 7 as closest to the biceps' passive curve and states it "
              "as k = 4250 N/m, a = 0.025 m, b = 0.025 m — not group 7 of the standard "
              "array (docs/conventions.md); its fit is shown in Fig. 13.",
    "calibration": "The paper reports its rig's results only (§5.2: the friction errors of "
                   "Fig. 9, the loss law of Fig. 10, the step of Fig. 11, the sine's peak "
                   "error of Fig. 12); it identifies nothing of the rig beyond Eq. 20's "
                   "loss law.",
    "ensemble": "The paper tested one rig, each experiment once; it reports no spread "
                "between rigs or runs.",
}


def _muscle(ctx: Context):
    """The muscle of the run: from ``--osim`` when given, else the built-in library."""
    if "muscle" not in ctx.shared:
        from nseca.muscle import find_muscle

        ctx.shared["muscle"] = find_muscle(ctx.muscle, ctx.osim)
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
    keys = KeyTable(("nseca",), (
        KeyNumber("Max isometric force F0", (p.max_isometric_force,), "N"),
        KeyNumber("Optimal fiber length", (p.optimal_fiber_length,), "m"),
        KeyNumber("Tendon slack length", (p.tendon_slack_length,), "m"),
        KeyNumber("Peak active force", (metrics["peak_active_force_n"],), "N"),
        KeyNumber("Passive force at 1.5 × optimal length",
                  (metrics["passive_force_at_1_5_lopt_n"],), "N"),
    ), legend=f"{m.name}'s Thelen 2003 parameters; the paper states none of them.")
    return StageOutput(metrics, [save_force_composition(comp, out / "figures")],
                       key_numbers=keys)


#: What the design stage's size trade-off answers (it has no paper figure).
TRADEOFF_ANSWERS = "§3.3's size remark (no paper figure)"


def _kab(m: Any) -> str:
    """A mechanism's k, a and b as the notes name them."""
    return f"{m.k:g} N/m, {m.a:g} m, {m.b:g} m"


def _answering(fig: Any, answers: str) -> Any:
    """``fig`` labelled with what it answers in the paper when it names no figure."""
    from dataclasses import replace

    return fig if fig.paper_figure else replace(fig, paper_figure=answers)


#: The motion of the reproduction (paper §5.4, Fig. 14): the elbow 0° → 90° → 0° in 4 s.
#: The design's fit range is the muscle's span over it and the contraction plays it.
PAPER_MOTION = ("r_elbow_flex", 0.0, 90.0)


def _motion(ctx: Context) -> tuple[str | None, float | None, float | None]:
    """(coordinate, from, to) of the run's motion: the paper's elbow motion when the model
    has that coordinate, else the muscle's default coordinate over its range (None)."""
    from nseca.design.motion import coordinate_names

    if ctx.osim is None or PAPER_MOTION[0] in coordinate_names(ctx.osim):
        return PAPER_MOTION
    return (None, None, None)


def _sweep(ctx: Context) -> Any:
    """The muscle's length over the run's motion (:func:`nseca.design.motion.sweep_muscle`)."""
    if "sweep" not in ctx.shared:
        from nseca.design.motion import sweep_muscle

        coordinate, lo, hi = _motion(ctx)
        ctx.shared["sweep"] = sweep_muscle(_muscle(ctx).name, ctx.osim, coordinate, lo, hi)
    return ctx.shared["sweep"]


def _fit_range(ctx: Context) -> Any:
    """The design's fit range: the muscle's fiber span over the run's motion."""
    from nseca.design.ranges import default_fit_range

    sw = _sweep(ctx)
    return default_fit_range(_muscle(ctx), osim=ctx.osim, coordinate=sw.coordinate,
                             from_deg=sw.from_deg, to_deg=sw.to_deg)


def _hardware(ctx: Context) -> Any:
    from nseca.hardware import HardwareProfile

    return HardwareProfile.default() if ctx.profile is None else HardwareProfile.load(
        ctx.profile)


def _design(ctx: Context) -> Any:
    """The muscle's optimized design on the run's hardware at the run's force scale
    (computed once per worker; the optimizer is deterministic per seed, so both workers get
    the same design)."""
    if "design_optimized" not in ctx.shared:
        from nseca.design import DesignBounds, optimize_design
        from nseca.design.scale import auto_force_scale

        bounds = DesignBounds.realistic().for_hardware(_hardware(ctx))
        if ctx.force_scale == "auto":
            design = auto_force_scale(_muscle(ctx), _fit_range(ctx), bounds=bounds,
                                      seed=ctx.seed)
        else:
            design = optimize_design(_muscle(ctx), _fit_range(ctx), bounds=bounds,
                                     seed=ctx.seed, force_scale=float(ctx.force_scale))
        ctx.shared["design_optimized"] = design
    return ctx.shared["design_optimized"]


def stage_datasheet(ctx: Context, out: Path) -> StageOutput:
    """§3.1, Fig. 4: the datasheet of the actuator the experiments ran on — the run's
    hardware profile with the muscle's optimized design (:mod:`nseca.datasheet`), as
    ``datasheet/datasheet.html`` and ``.pdf``, linked from the section."""
    from nseca.datasheet import write_datasheet

    done = write_datasheet(_design(ctx), _hardware(ctx), out / "datasheet", osim=ctx.osim)
    notes = ["The datasheet of the actuator every later stage runs on (the muscle's "
             "optimized design on this run's hardware profile): passive curve, stiffness, "
             "force–speed envelope with the winding's thermal limit, bandwidth against "
             "amplitude, step times, stroke, friction band, sensor resolutions "
             "(docs/datasheet.md)."]
    metrics = {k: v for k, v in done["datasheet"]["headline"].items()
               if isinstance(v, (int, float)) or v is None}
    rows = [KeyNumber(label, (metrics.get(key) * scale if isinstance(metrics.get(key), float)
                              else metrics.get(key),), unit)
            for key, label, unit, scale in DATASHEET_KEYS if key in metrics]
    return StageOutput(metrics, [], notes,
                       key_numbers=KeyTable(("nseca",), tuple(rows), reference="paper",
                                            legend="The paper gives none of these."),
                       links=[("Datasheet (HTML)", Path(done["html"])),
                              ("Datasheet (PDF)", Path(done["pdf"]))])


#: The datasheet's key numbers in its report section: (headline key, label, unit, scale).
DATASHEET_KEYS = (
    ("continuous_force_n", "Continuous cable force of the motor", "N", 1.0),
    ("peak_force_n", "Peak cable force of the motor", "N", 1.0),
    ("safety_limit_n", "Largest force rendered (safety limit)", "N", 1.0),
    ("no_load_cable_speed_m_s", "No-load cable speed", "mm/s", 1e3),
    ("small_signal_bandwidth_hz", "Small-signal force bandwidth (improved)", "Hz", 1.0),
    ("min_step_time_s", "Minimum 0.6 → 20 N step time", "s", 1.0),
    ("stroke_m", "Cable stroke to the hard stop", "mm", 1e3),
)


def _activation(ctx: Context) -> Any:
    """The muscle's activation and fiber trajectory over the run's motion."""
    if "activation" not in ctx.shared:
        from nseca.activation import profile_for

        sw = _sweep(ctx)
        ctx.shared["activation"] = profile_for(sw.muscle, ctx.osim, coordinate=sw.coordinate,
                                               start_deg=sw.from_deg, end_deg=sw.to_deg)
    return ctx.shared["activation"]


def stage_design(ctx: Context, out: Path) -> StageOutput:
    """§3.3, Table 1, Fig. 6 and 13: the L9 orthogonal test and the constrained optimizer."""
    from nseca.design import DesignBounds, l9_test, optimize_design, size_tradeoff
    from nseca.report.fig_design import plot_design, plot_l9, plot_tradeoff

    m = _muscle(ctx)
    fr = _fit_range(ctx)
    l9 = l9_test(m, fr)
    table1 = optimize_design(m, fr, bounds=DesignBounds.table1(), seed=ctx.seed)
    best = _design(ctx)
    trade = size_tradeoff(m, fit_range=fr, seed=ctx.seed)
    best_l9 = l9.groups[l9.best - 1]
    from nseca.report.figures import subject

    with subject(_subject(ctx)):
        figs = [
            plot_l9(l9, out / "figures", muscle=m),
            plot_design(best, m, out / "figures", stem="fig13_passive_design_optimized"),
            _answering(plot_tradeoff(trade, out / "figures"), TRADEOFF_ANSWERS),
        ]
    best.save(out / "data" / "design_optimized.toml")
    g7 = l9.groups[6]
    stated = l9.paper_stated
    metrics = {
        "muscle": m.name,
        "force_scale": best.force_scale,
        "fit_range_m": list(l9.fit_range.as_tuple()),
        "fit_range_source": fr.source,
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
        f"{m.name}'s fit range 0–{fr.hi * 1e3:.1f} mm ({fr.source}). Optimized design at "
        f"force scale S = {best.force_scale:.4g} (the mechanism matches S·F_PE; every later "
        f"stage emulates the muscle S times as strong), used "
        f"by every later stage: {_kab(best.mechanism)}, c = {best.mechanism.c:g} m, RMSE "
        f"{best.rmse:.3g} N, within the hardware (b ≤ the spring sensor's travel, peak tension "
        "≥ 180 N to render the rated 50 N within the safety limit).",
        f"Best L9 group: {l9.best}; the standard array's group 7 ({_kab(g7.mechanism)}) "
        f"has RMSE {g7.metrics.rmse:.3g} N. The paper's stated set ({_kab(stated.mechanism)}) "
        f"has a stroke of {stated.metrics.stroke * 1e3:.1f} mm, "
        + ("which covers" if stated.metrics.covers_range else "short of")
        + f" the fit range ({l9.fit_range.hi * 1e3:.1f} mm).",
    ]
    return StageOutput(metrics, figs, notes, key_numbers=design_key_numbers(metrics))


def design_key_numbers(metrics: dict[str, Any]) -> KeyTable:
    """The design stage's key numbers from its ``metrics`` (:func:`stage_design`)."""
    opt = metrics.get("optimized") or {}
    fit = metrics.get("fit_range_m") or [None, None]

    def mech(d: dict[str, Any]) -> str | None:
        if not all(isinstance(d.get(k), (int, float)) for k in "kabc"):
            return None
        return f"{d['k']:.4g} N/m, {d['a']:.3g} m, {d['b']:.3g} m, {d['c']:.3g} m"

    hi = fit[1] if isinstance(fit, (list, tuple)) and len(fit) > 1 else None
    return KeyTable(("nseca",), (
        KeyNumber("Fit range (the muscle's fiber span)",
                  (None if hi is None else 1e3 * hi,), "mm"),
        KeyNumber("Best L9 group", (metrics.get("l9_best_group"),), "", 7),
        KeyNumber("Passive-curve RMSE, best L9 group", (metrics.get("l9_best_rmse_n"),), "N"),
        KeyNumber("Passive-curve RMSE, L9 group 7", (metrics.get("group7_rmse_n"),), "N"),
        KeyNumber("Passive-curve RMSE, optimizer", (opt.get("rmse"),), "N"),
        KeyNumber("Optimizer's RMSE gain over the best L9 group",
                  (metrics.get("improvement_vs_best_l9"),), "×"),
        KeyNumber("Mechanism k, a, b, c (optimizer)", (mech(opt),), "",
                  "4250 N/m, 0.025 m, 0.025 m, 0.01 m"),
        KeyNumber("Force scale S", (metrics.get("force_scale"),), ""),
    ), legend="Passive-curve RMSE: the mechanism's tension against the muscle's passive "
       "force over the fit range. The paper's mechanism is its stated set; it gives no "
       "RMSE.")


def _setup(ctx: Context):
    """The imperfect plant shared by the experiments (built once per run): the run's
    hardware profile and the muscle's own optimized design (the experiments that play the
    muscle's activation profile get it added: :func:`_experiment`)."""
    if "setup" not in ctx.shared:
        from nseca.sim.experiments.setup import ExperimentSetup

        ctx.shared["setup"] = ExperimentSetup(
            profile=_hardware(ctx), mechanism=_design(ctx).mechanism, seed=ctx.seed,
            muscle=_muscle(ctx), osim=None if ctx.osim is None else str(ctx.osim),
            force_scale=_design(ctx).force_scale).check()
    return ctx.shared["setup"]


def _limits(ctx: Context, setup: Any) -> Any:
    """The physical limits of the run's setup (computed once per run: every experiment's
    table rows are measured against them)."""
    if "limits" not in ctx.shared:  # setdefault would compute them each time
        from nseca.sim.experiments.limits import run_limits

        ctx.shared["limits"] = run_limits(setup)
    return ctx.shared["limits"]


def _scalars(doc: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in doc.items() if isinstance(v, (int, float, str, bool)) or v is None}


def _experiment(entry: Experiment) -> Callable[[Context, Path], StageOutput]:
    """The stage of a registered experiment: its runs (both controllers, or the one run
    that serves both), their figures and logs, the metrics, its table rows and its
    variants, and its notes built from those runs' values."""

    def run(ctx: Context, out: Path) -> StageOutput:
        from nseca.report.figures import subject

        setup = _setup(ctx)
        if entry.activation:  # the muscle's trajectory, only where it is played
            from dataclasses import replace

            setup = replace(setup, activation=_activation(ctx))
        with subject(_subject(ctx)):
            return _run_experiment(entry, ctx, setup, out)

    return run


def _subject(ctx: Context) -> str:
    """What the run emulates on what: the muscle (and its model) and the design."""
    d = _design(ctx)
    m = d.mechanism
    where = f" of {Path(str(ctx.osim)).name}" if ctx.osim is not None else ""
    return (f"{_muscle(ctx).name}{where} at force scale {d.force_scale:.4g} · mechanism "
            f"k = {m.k:.6g} N/m, a = {m.a:.6g} m, b = {m.b:.6g} m, c = {m.c:.6g} m")


def _run_experiment(entry: Experiment, ctx: Context, setup: Any, out: Path) -> StageOutput:
    from nseca.report.experiment_figures import figures_for
    from nseca.sim.experiments.limits import EXPERIMENT as LIMITS
    from nseca.sim.experiments.setup import CONTROLLERS
    from nseca.sim.experiments.table import rows_for, variant_row

    lim = _limits(ctx, setup)
    if entry.controlled:
        results = {c: entry.run(setup, c) for c in CONTROLLERS}
        runs: dict[str, Any] = dict(results)
    else:
        r = lim if entry is LIMITS else entry.run(setup)
        results = {c: r for c in CONTROLLERS}
        runs = {"": r}
    figs, metrics, docs = [], {}, {}
    for ctl, res in runs.items():
        key = ctl or entry.name
        stem = f"{entry.name}_{ctl}" if ctl else entry.name
        figs += [_captioned(f, ctl) for f in figures_for(res, out / "figures", stem)]
        for j, log in enumerate(getattr(res, "logs", ()) or ()):
            log.to_csv(out / "data" / f"{stem}_log{j}.csv")
        docs[key] = {**res.to_dict(), "subject": _subject(ctx)}
        metrics[key] = _scalars(docs[key])
    rows = rows_for(entry, results, setup, lim)
    variants = {}
    for v in entry.variants:
        res = v.run(setup)
        docs[v.key] = res.to_dict()
        variants[v.key] = {k: res.metrics[k] for k in v.keep}
        if v.row:
            rows.append(variant_row(entry, v, res))
    metrics["table_rows"] = [r.to_dict() for r in rows]
    metrics.update(variants)
    return StageOutput(metrics, figs, [_subject(ctx), *entry.notes(docs)],
                       key_numbers=experiment_key_numbers(entry, docs, variants))


#: Display names of the experiments in table labels ("Step: settling time (2 % band)").
EXPERIMENT_LABELS = {"limits": "Limits", "friction": "Friction", "step": "Step",
                     "sine": "Sine", "bode": "Frequency response", "passive": "Passive",
                     "contraction": "Contraction", "isometric": "Isometric",
                     "quick-release": "Quick release"}
#: Metrics whose paper value is an upper bound (the paper's "within 0.5 N", "within 1.5 N").
PAPER_WITHIN = frozenset({("friction", "max_error_after_n"), ("sine", "peak_error_n")})
#: Paper values that are not like-for-like with nseca's, and why (a table marks them).
PAPER_CAVEATS = {
    ("contraction", "rmse_n"): "the paper's reference leaves force–velocity out and its "
                               "motion ran at full speed with an unstated force scale",
}
#: Metrics that are a lower bound where a flag says the sweep never crossed −3 dB.
AT_LEAST = {("bode", "bandwidth_hz"): "bandwidth_reached",
            ("bode", "large_signal_bandwidth_hz"): "large_signal_bandwidth_reached"}
#: The key numbers of a stage's section, where they are not its table rows' metrics.
KEY_METRICS = {
    "limits": ("max_motor_speed_rad_s", "max_cable_speed_m_s", "max_tension_rate_n_s",
               "min_step_time_s", "min_step_time_frictionless_s",
               "paper_step_ratio_to_bound"),
    "friction": ("max_error_before_n", "max_error_before_pct", "max_error_after_n",
                 "max_error_after_unloading_n", "u", "v", "w"),
    "step": ("first_reach_s", "settling_time_s", "rise_time_s", "overshoot_n",
             "overshoot_pct_of_step", "steady_state_error_n", "steady_state_error_pct",
             "settling_over_bound"),
    "sine": ("peak_error_n", "peak_error_smoothed_n", "rms_error_n", "phase_lag_s",
             "rising_half_lag_s", "falling_half_lag_s"),
    "contraction": ("rmse_n", "max_error_n", "estimate_rmse_n", "peak_reference_n",
                    "reference_force_velocity_rms_n"),
    "isometric": ("rmse_n", "max_error_n", "peak_reference_n"),
    "quick-release": ("rmse_n", "max_error_n", "velocity_rmse_m_s", "isometric_rmse_n"),
}
#: Most rows a key-number table shows.
MAX_KEY_NUMBERS = 8


def paper_value(experiment: str, metric: str) -> float | None:
    """The paper's value of ``experiment``'s ``metric``: its table row's, else the
    experiment module's ``PAPER`` table's (friction's Eq. 20 fit), else None."""
    import importlib

    if experiment not in REGISTRY:
        return None
    entry = REGISTRY[experiment]
    for row in entry.rows:
        if row.metric == metric and row.paper is not None:
            return float(row.paper)
    table = getattr(importlib.import_module(entry.runner.__module__), "PAPER", {})
    value = table.get(metric) if isinstance(table, dict) else None
    return None if value is None else float(value)


def paper_text(experiment: str, metric: str, value: float | None) -> str | None:
    """The paper's ``value`` as a table shows it: ``"≤ 0.5"`` for an upper bound
    (:data:`PAPER_WITHIN`), None without one."""
    if value is None:
        return None
    return f"≤ {value:g}" if (experiment, metric) in PAPER_WITHIN else f"{value:.4g}"


def metric_label(experiment: str, metric: str) -> str:
    """``metric``'s label within ``experiment`` (its declared
    :attr:`~nseca.sim.experiments.spec.Metric.label`; the key made readable when it is not
    a declared metric)."""
    from nseca.sim.experiments.spec import default_label

    if experiment in REGISTRY:
        try:
            return REGISTRY[experiment].metric(metric).label
        except KeyError:
            pass
    return default_label(metric)


def row_label(experiment: str, metric: str) -> str:
    """A table row's label: ``"Step: settling time (2 % band)"``."""
    label = metric_label(experiment, metric)
    head = EXPERIMENT_LABELS.get(experiment, experiment.capitalize())
    return f"{head}: {label[:1].lower() + label[1:] if not label[:2].isupper() else label}"


def _value(doc: dict[str, Any] | None, experiment: str, metric: str) -> Any:
    """``metric``'s value in a run's ``doc``, as ``"> 50"`` where it is a lower bound
    (:data:`AT_LEAST`)."""
    if doc is None:
        return None
    v = doc.get(metric)
    flag = AT_LEAST.get((experiment, metric))
    if flag is not None and isinstance(v, (int, float)) and doc.get(flag) in (0, False):
        return f"> {v:.4g}"
    return v


def experiment_key_numbers(entry: Experiment, docs: dict[str, dict[str, Any]],
                           variants: dict[str, dict[str, Any]] | None = None) -> KeyTable:
    """An experiment stage's key numbers: :data:`KEY_METRICS` (else its table rows'
    metrics), one column per controller (one when a run serves both), the paper's value,
    and the variants' table rows (their controller's column)."""
    from nseca.sim.experiments.setup import CONTROLLERS

    names = KEY_METRICS.get(entry.name) or tuple(dict.fromkeys(r.metric for r in entry.rows))
    if entry.controlled:
        columns = tuple(f"{c} controller" for c in CONTROLLERS)
        runs = [docs.get(c) for c in CONTROLLERS]
    else:
        columns, runs = ("nseca",), [docs.get(entry.name)]
    rows = []
    for name in names[:MAX_KEY_NUMBERS]:
        m = entry.metric(name)
        rows.append(KeyNumber(m.label, tuple(_value(d, entry.name, name) for d in runs),
                              m.unit, paper_text(entry.name, name,
                                                 paper_value(entry.name, name))))
    for v in entry.variants:
        if not v.row or len(rows) >= MAX_KEY_NUMBERS or v.key not in (variants or {}):
            continue
        value = (variants or {})[v.key].get(v.keep[0])
        cells = tuple(value if col == f"{v.controller} controller" else None
                      for col in columns)
        rows.append(KeyNumber(v.label, cells, entry.metric(v.keep[0]).unit))
    caveat = [f"Paper's {metric_label(e, m).lower()}: {why}." for (e, m), why
              in PAPER_CAVEATS.items() if e == entry.name]
    legend = " ".join([*caveat, "≤: the paper gives an upper bound."
                       if any((entry.name, n) in PAPER_WITHIN for n in names) else "",
                       "> x: a lower bound (the gain never fell below −3 dB up to x)."
                       if any(isinstance(c, str) for r in rows for c in r.values) else ""])
    return KeyTable(columns, tuple(rows), legend=legend.strip())


#: The calibration's compared metrics that are not an experiment's declared metric.
CALIBRATION_LABELS = {"friction.k1_rms_to_eq20": "Friction: loading loss k1 against "
                                                 "Eq. 20 (RMS)"}


def calibration_key_numbers(metrics: dict[str, Any]) -> KeyTable:
    """The calibration stage's key numbers: per compared metric the twin's and the
    dissipative variant's values for both controllers and the paper's target, then χ²."""
    from nseca.report.calibration_stage import COMPARED, VARIANT, unit_of

    plants = ("twin", VARIANT)
    ctls = ("paper", "improved")
    rows = []
    for name in COMPARED:
        exp, _, metric = name.partition(".")
        kind = metrics.get(f"target.{name}.kind")
        target = metrics.get(f"target.{name}.value")
        ref = None if target is None else (f"≤ {target:g}" if kind == "upper"
                                           else f"{target:.4g}")
        rows.append(KeyNumber(CALIBRATION_LABELS.get(name) or row_label(exp, metric),
                              tuple(metrics.get(f"{p}.{c}.{name}") for p in plants
                                    for c in ctls), unit_of(name), ref))
    rows.append(KeyNumber("χ² to the paper's targets (paper controller)",
                          (metrics.get("twin.paper.chi2_to_targets"), None,
                           metrics.get(f"{VARIANT}.paper.chi2_to_targets"), None), ""))
    return KeyTable(tuple(f"{p}, {c[0].upper()}" for p in plants for c in ctls),
                    tuple(rows), legend=f"twin: this run's calibrated profile; {VARIANT}: "
                    "all of the pulley loss as friction (β = 1). P, I: the paper and "
                    "improved controllers. ≤: the paper gives an upper bound.")


def ensemble_key_numbers(metrics: dict[str, Any]) -> KeyTable:
    """The ensemble stage's key numbers: every goal's metric, both controllers' nominal
    value and p95, the goal and whether it is met."""
    headline = metrics.get("headline") or {}
    rows = []
    for key, g in (metrics.get("goals") or {}).items():
        exp, _, metric = key.partition(".")
        stats = headline.get(exp, {}).get(metric, {})
        mark = {True: "✓", False: "✗"}.get(g.get("met"), "?")
        rows.append(KeyNumber(row_label(exp, metric),
                              tuple(stats.get(c, {}).get(s) for c in ("paper", "improved")
                                    for s in ("nominal", "p95")),
                              g.get("unit") or "", f"≤ {g['goal']:g} {mark}"))
    n = metrics.get("n")
    return KeyTable(("P nominal", "P p95", "I nominal", "I p95"), tuple(rows),
                    reference="goal (I p95)",
                    legend=f"P, I: the paper and improved controllers. nominal: the "
                    f"profile's own plant; p95: nearest-rank 95th percentile over {n} "
                    "drawn plants in the metric's bad direction. ✓ met, ✗ not, ? not "
                    "measured.")


def _captioned(fig: Any, controller: str) -> Any:
    """``fig`` with a caption naming its controller."""
    from dataclasses import replace

    who = f"{controller.capitalize()} controller. " if controller else ""
    return replace(fig, caption=f"{who}{fig.caption}")


def stage_calibration(ctx: Context, out: Path) -> StageOutput:
    """§5.2, Fig. 9–12: the twin's calibration record and the twin beside the dissipative
    variant, on the run's setup (:func:`nseca.report.calibration_stage.stage_calibration`)."""
    from nseca.report.calibration_stage import stage_calibration as run

    res = run(_setup(ctx), out, subject=_subject(ctx))
    res.key_numbers = calibration_key_numbers(res.metrics)
    return res


def stage_ensemble(ctx: Context, out: Path) -> StageOutput:
    """Issue 13: the headline metrics of step, sine, contraction and isometric for both
    controllers, nominal and p95 over ``ctx.ensemble`` drawn plants
    (:mod:`nseca.report.ensemble_stage`); skipped when ``ctx.ensemble`` is 0."""
    from dataclasses import replace

    from nseca.report.ensemble_stage import run_stage
    from nseca.report.figures import subject

    if not ctx.ensemble:
        raise StageSkipped("skipped: --ensemble 0 (no drawn plants); the table shows this "
                           "run's plant only")
    setup = replace(_setup(ctx), activation=_activation(ctx))
    seed = ctx.seed if ctx.ensemble_seed is None else ctx.ensemble_seed
    with subject(_subject(ctx)):
        res = run_stage(setup, out, n=int(ctx.ensemble), seed=int(seed),
                        workers=int(ctx.workers))
    res.key_numbers = ensemble_key_numbers(res.metrics)
    return res


def _experiment_stage(entry: Experiment) -> Stage:
    return Stage(entry.name, entry.title, entry.paper.ref, _experiment(entry),
                 paper_summary=entry.paper.summary)


#: The stages of ``nseca reproduce``: the muscle and the design, the calibration of the
#: twin (:mod:`nseca.report.calibration_stage`), then every registered experiment in the
#: registry's (the paper's) order.
STAGES: tuple[Stage, ...] = (
    Stage("muscle", "Hill muscle model: force composition", "§2, Eq. 1–8, Fig. 2",
          stage_muscle, PAPER_SUMMARIES["muscle"]),
    Stage("design", "Spring mechanism design: L9 test and optimizer",
          "§3.2–3.3, Eq. 9–16, Table 1, Fig. 6, Fig. 13", stage_design,
          PAPER_SUMMARIES["design"]),
    Stage("calibration", CALIBRATION_TITLE, CALIBRATION_REF, stage_calibration,
          PAPER_SUMMARIES["calibration"]),
    Stage("datasheet", "Datasheet of the actuator", "§3.1, Fig. 4", stage_datasheet,
          PAPER_SUMMARIES["datasheet"]),
    *(_experiment_stage(e) for e in REGISTRY),
    Stage("ensemble", ENSEMBLE_TITLE, ENSEMBLE_REF, stage_ensemble,
          PAPER_SUMMARIES["ensemble"]),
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


#: Keys an ``ensemble`` stage adds to every row of the paper table (:func:`paper_table`).
ENSEMBLE_KEYS = ("paper_nominal", "paper_p95", "paper_unmeasured", "improved_nominal",
                 "improved_p95", "improved_unmeasured", "abs", "ensemble_n", "goal",
                 "goal_unit", "goal_met")


def _ensemble_columns(headline: dict[str, Any] | None, n: int | None, experiment: str,
                      metric: str) -> dict[str, Any]:
    """The ensemble's columns of one row (all None where it has none of that metric)."""
    from nseca.sim.goals import goal_for

    row: dict[str, Any] = dict.fromkeys(ENSEMBLE_KEYS)
    row["abs"] = False
    stats = (headline or {}).get(experiment, {}).get(metric)
    if not stats:
        return row
    for c in ("paper", "improved"):
        row[f"{c}_nominal"] = stats.get(c, {}).get("nominal")
        row[f"{c}_p95"] = stats.get(c, {}).get("p95")
        row[f"{c}_unmeasured"] = stats.get(c, {}).get("unmeasured")
    row["abs"] = any(v.get("abs", False) for v in stats.values())
    row["ensemble_n"] = n
    goal = goal_for(experiment, metric)
    if goal is not None:
        row["goal"], row["goal_unit"] = goal.limit, goal.unit
        row["goal_met"] = goal.met(row[f"{goal.controller}_{goal.statistic}"],
                                   row[f"{goal.controller}_unmeasured"] or 0)
    return row


#: The rows of the front page's at-a-glance table (and of the terminal's table), in the
#: paper's order: ``(stage, metric)`` of :func:`paper_table`'s rows (``metric`` as in its
#: ``metric`` key).
HEADLINE: tuple[tuple[str, str], ...] = (
    ("design", "l9_best_rmse_n"), ("design", "optimized_rmse_n"),
    ("friction", "max_error_after_n"),
    ("step", "first_reach_s"), ("step", "settling_time_s"), ("step", "settling_over_bound"),
    ("step", "overshoot_n"), ("step", "overshoot_pct_of_step"),
    ("step", "steady_state_error_pct"),
    ("sine", "peak_error_n"), ("bode", "bandwidth_hz"), ("passive", "rmse_vs_muscle_n"),
    ("contraction", "rmse_n"), ("isometric", "rmse_n"), ("quick-release", "rmse_n"),
)
#: The design's rows: (metric, quantity, label, the design stage's metric path).
_DESIGN_ROWS = (
    ("l9_best_rmse_n", "design: passive-curve RMSE, best L9 group",
     "Design: passive-curve RMSE, best L9 group", ("l9_best_rmse_n",)),
    ("optimized_rmse_n", "design: passive-curve RMSE, optimizer",
     "Design: passive-curve RMSE, optimizer", ("optimized", "rmse")),
)


def _short_ref(stage: str) -> str:
    """The shortest paper reference of a stage, for a table's link to its section."""
    if stage in REGISTRY:
        return REGISTRY[stage].paper.short
    return {"design": "Fig. 6", "calibration": "Fig. 9–12", "muscle": "Fig. 2"}.get(stage, "")


def _at_least(results: Sequence[StageResult], stage: str, controller: str,
              metric: str) -> bool:
    """Whether ``metric`` of ``stage``'s ``controller`` run is a lower bound
    (:data:`AT_LEAST`)."""
    flag = AT_LEAST.get((stage, metric))
    return flag is not None and _metric(results, stage, controller, flag) in (0, False)


def _calibration_label(experiment: str, metric: str) -> tuple[str, str]:
    """(label, base metric) of a calibration row (``experiment``: ``"step (dissipative
    variant)"``, ``metric``: ``"peak_error_n (paper: ≤ 1.5)"``)."""
    exp, _, plant = experiment.partition(" (")
    base = metric.split(" (")[0]
    label = CALIBRATION_LABELS.get(f"{exp}.{base}") or row_label(exp, base)
    return f"{plant.rstrip(')').capitalize()}, {label[:1].lower()}{label[1:]}", base


def paper_table(results: Sequence[StageResult]) -> list[dict[str, Any]]:
    """The paper's reported numbers beside nseca's (``None`` where a stage failed).

    Every row: ``quantity`` (``"experiment: metric"``), ``paper``, ``nseca_paper``,
    ``nseca_improved``, ``bound``, ``unit``, ``section``, and for the report's pages:
    ``stage`` (the section it links to), ``experiment`` and ``metric`` (the keys),
    ``label`` (human: ``"Step: settling time (2 % band)"``), ``ref`` (the shortest paper
    reference), ``paper_text`` (the paper's value as shown: ``"≤ 0.5"`` for an upper
    bound), ``paper_caveat`` (why the paper's value is not like-for-like, or None),
    ``controller_independent`` (one value serves both controllers: the design, the passive
    test, the limits), ``nseca_paper_at_least`` / ``nseca_improved_at_least`` (the value
    is a lower bound), ``bound_name`` and ``headline`` (a row of :data:`HEADLINE`).

    When the ``ensemble`` stage ran, every row also has :data:`ENSEMBLE_KEYS`: for the
    headline metrics of its experiments each controller's value on the nominal plant and
    its p95 over the drawn plants (``abs``: of the magnitude |x| of a signed metric;
    ``CONTROLLER_unmeasured``: drawn plants where it could not be measured, the worst: a
    p95 of None with some is one of them), the
    issue-13 goal (``goal``, ``goal_unit``: the improved controller's p95 must be ≤ it) and
    ``goal_met``; None elsewhere. Without it the rows are those of a run without an
    ensemble.
    """
    m = lambda *p: _metric(results, *p)  # noqa: E731
    headline = m("ensemble", "headline")
    n = m("ensemble", "n")
    extra = (lambda exp, metric: _ensemble_columns(headline, n, exp, metric)) \
        if headline is not None else (lambda exp, metric: {})
    heads = set(HEADLINE)
    rows = []
    for metric, quantity, label, path in _DESIGN_ROWS:
        value = m("design", *path)
        rows.append({
            "quantity": quantity, "paper": None, "nseca_paper": value,
            "nseca_improved": value, "bound": None, "unit": "N",
            "section": "§3.3, Table 1, Fig. 6", "stage": "design", "experiment": "design",
            "metric": metric, "label": label, "ref": "Table 1, Fig. 6", "paper_text": None,
            "paper_caveat": None, "controller_independent": True,
            "nseca_paper_at_least": False, "nseca_improved_at_least": False,
            "bound_name": "", "headline": ("design", metric) in heads,
            **extra("design", "")})
    sections = {s.name: s.paper_ref for s in STAGES}
    for r in results:
        if r.status != "ok":
            continue
        for t in r.metrics.get("table_rows", ()):
            exp, metric = t["experiment"], t["metric"]
            if r.name == "calibration":
                label, base = _calibration_label(exp, metric)
                upper = "(paper: ≤" in metric
                independent = False
            else:
                label, base, upper = row_label(exp, metric), metric, False
                independent = exp in REGISTRY and not REGISTRY[exp].controlled
            ptext = paper_text(exp, base, t["paper_reported"])
            if upper:
                ptext = metric.split("(paper: ", 1)[1].rstrip(")")
            rows.append({
                "quantity": f"{exp}: {metric}",
                "paper": t["paper_reported"], "nseca_paper": t["paper"],
                "nseca_improved": t["improved"],
                "bound": t["bound"], "unit": t["unit"], "section": sections.get(r.name, ""),
                "stage": r.name, "experiment": exp, "metric": metric, "label": label,
                "ref": _short_ref(r.name), "paper_text": ptext,
                "paper_caveat": PAPER_CAVEATS.get((exp, metric)),
                "controller_independent": independent,
                "nseca_paper_at_least": _at_least(results, r.name, "paper", metric),
                "nseca_improved_at_least": _at_least(results, r.name, "improved", metric),
                "bound_name": t.get("bound_name", ""),
                "headline": (r.name, metric) in heads,
                **extra(exp, metric),
            })
    return rows


def headline_rows(table: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """The rows of :data:`HEADLINE` in ``table`` (:func:`paper_table`), in its order
    (a row whose stage failed is left out)."""
    by = {(r.get("stage"), r.get("metric")): r for r in table}
    return [by[k] for k in HEADLINE if k in by]
