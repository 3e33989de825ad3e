"""The report's calibration section (issue 12, docs/twin.md): what the twin was fitted to,
what it got, and how it compares with nseca's plant before the calibration.

The stage ``calibration`` of ``nseca reproduce`` (after the design, before the
experiments) shows

1. the calibration record of the run's nominal profile (``profile.calibration``, written
   by ``nseca calibrate``: :meth:`Calibration.to_dict
   <nseca.calibrate.fit.Calibration.to_dict>`): the targets (the paper's §5.2 results of
   Fig. 9–12 for the shipped set ``paper``), each fitted value with its 95 %
   profile-likelihood interval, the model's value and residual on each target and χ².
   A profile without a record is said to be not calibrated; the shipped ``paper``
   targets are then the ones compared below;
2. the twin (the run's profile) beside the ``dissipative`` variant (all of Eq. 19–21's
   loss as pulley friction, :data:`VARIANTS <nseca.hardware.profile.VARIANTS>`), both
   controllers on each, same mechanism, muscle, noise seed and plant draw: the friction
   experiment's largest errors before and after compensation (Fig. 9) and the loading
   loss against Eq. 20 (Fig. 10), the step's first reach, settling time and overshoot
   (Fig. 11), the sine's peak error (Fig. 12).

The twin's runs are those of the ``friction``, ``step`` and ``sine`` stages (same setup,
same seeds, the experiments' ten staircase repeats: its identification, cached per setup,
is the one those stages then use); the variant runs three staircase repeats
(:data:`VARIANT_REPEATS`) to keep the stage's cost modest.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

from nseca.calibrate.twin import k1_rms_to_eq20
from nseca.report.pipeline import StageOutput

#: Where the stage belongs in the paper (and in docs/twin.md).
PAPER_REF = "§5.2, Fig. 9–12 (calibration, docs/twin.md)"
TITLE = "Calibrated twin: targets, fitted values, residuals; twin versus dissipative variant"
#: The named variant shown beside the twin (:meth:`HardwareProfile.variant
#: <nseca.hardware.HardwareProfile.variant>`).
VARIANT = "dissipative"
#: Staircase repeats of the variant's friction runs (the twin's: the experiments' ten).
VARIANT_REPEATS = 3
#: The compared metrics, ``experiment.metric`` (the names of
#: :data:`nseca.calibrate.twin.METRICS`), in the paper's order.
COMPARED: tuple[str, ...] = (
    "friction.max_error_before_n", "friction.max_error_after_n", "friction.k1_rms_to_eq20",
    "step.first_reach_s", "step.settling_time_s", "step.overshoot_n", "sine.peak_error_n")


def paper_figure(name: str) -> str:
    """The paper figure a metric ``experiment.metric`` answers (Fig. 9–12)."""
    if name == "friction.k1_rms_to_eq20":
        return "Fig. 10"
    return {"friction": "Fig. 9", "step": "Fig. 11", "sine": "Fig. 12"}.get(
        name.split(".")[0], "")


def unit_of(name: str) -> str:
    """The unit of a calibration metric (the text before ``:`` in
    :data:`~nseca.calibrate.twin.METRICS`; ``""`` for a name it does not know)."""
    from nseca.calibrate.twin import METRICS

    text = METRICS.get(name, "")
    return text.split(":", 1)[0].strip() if ":" in text else ""


def _num(v: Any) -> float | None:
    """``v`` as a float, None when it is not a number (a hand-edited record)."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return None
    return float(v)


def record_targets(record: Mapping[str, Any] | None) -> list[dict[str, Any]]:
    """The targets of a calibration record (its ``residuals``: name, target, kind, scale,
    model, residual, source), or, without a record, the shipped ``paper`` set's (§5.2,
    Fig. 9–12; model and residual None); each with its ``unit`` and paper ``figure``."""
    if record is not None and record.get("residuals"):
        out = []
        for r in record["residuals"]:
            if not isinstance(r, Mapping) or "name" not in r:
                continue
            name = str(r["name"])
            out.append({"name": name, "target": _num(r.get("target")),
                        "kind": str(r.get("kind", "equal")), "scale": _num(r.get("scale")),
                        "model": _num(r.get("model")), "residual": _num(r.get("residual")),
                        "source": str(r.get("source", "")), "unit": unit_of(name),
                        "figure": paper_figure(name)})
        return out
    from nseca.calibrate import load_targets

    return [{"name": t.name, "target": t.value, "kind": t.kind, "scale": t.scale,
             "model": None, "residual": None, "source": t.source, "unit": unit_of(t.name),
             "figure": paper_figure(t.name)} for t in load_targets("paper").targets]


def _profile_value(profile: Any, key: str) -> float | None:
    group, _, name = key.partition(".")
    return _num(getattr(getattr(profile, group, None), name, None))


def record_metrics(profile: Any, record: Mapping[str, Any] | None,
                   targets: Sequence[Mapping[str, Any]]) -> tuple[dict[str, Any], list[str]]:
    """Part 1 (module docstring): the record's metrics — ``calibration.*`` (source,
    targets file, provenance, χ², evaluations), ``parameter.KEY.value|low|high|note``
    (and the profile's current value: a profile edited after its calibration differs)
    and ``target.NAME.value|kind|scale|model|residual`` — with the notes that state them."""
    m: dict[str, Any] = {"calibrated": record is not None}
    for t in targets:
        n = t["name"]
        m.update({f"target.{n}.value": t["target"], f"target.{n}.kind": t["kind"],
                  f"target.{n}.scale": t["scale"]})
        if record is not None:
            m.update({f"target.{n}.model": t["model"], f"target.{n}.residual": t["residual"]})
    if record is None:
        return m, ["This profile is not calibrated: it carries no calibration record "
                   "(nseca calibrate --out FILE writes one; docs/twin.md). The targets "
                   "compared below are the shipped set 'paper' (the paper's reported "
                   "results, §5.2, Fig. 9–12)."]
    m.update({"calibration.source": str(record.get("source", "")),
              "calibration.targets_file": str(record.get("targets_file", "")),
              "calibration.provenance": str(record.get("provenance", "")),
              "calibration.chi2": _num(record.get("chi2")),
              "calibration.evaluations": _num(record.get("evaluations"))})
    params = record.get("parameters") or {}
    fitted, edited = [], []
    for key, p in params.items():
        p = p if isinstance(p, Mapping) else {}
        value, lo, hi = _num(p.get("value")), _num(p.get("low")), _num(p.get("high"))
        now = _profile_value(profile, key)
        m.update({f"parameter.{key}.value": value, f"parameter.{key}.low": lo,
                  f"parameter.{key}.high": hi, f"parameter.{key}.note": str(p.get("note", "")),
                  f"parameter.{key}.profile_value": now})
        fitted.append(f"{key} = {_g(value)} (95 % interval {_g(lo)} … {_g(hi)})"
                      + (f" [{p['note']}]" if p.get("note") else ""))
        if value is not None and now is not None and not math.isclose(
                value, now, rel_tol=1e-9, abs_tol=1e-15):
            edited.append(f"{key} is {_g(now)} in the profile, fitted {_g(value)}")
    chi2 = _num(record.get("chi2"))
    notes = [f"Calibrated to {record.get('source', '?')} ({record.get('targets_file', '?')}): "
             f"{record.get('provenance', '')}; χ² = {_g(chi2)} after "
             f"{_g(_num(record.get('evaluations')))} evaluations (the calibration's own runs: "
             "its setup, its staircase repeats)."]
    if fitted:
        notes.append("Fitted values: " + "; ".join(fitted) + ".")
    res = [f"{t['name']}: target {'≤ ' if t['kind'] == 'upper' else ''}{_g(t['target'])}"
           f"{_unit(t['name'])} (scale {_g(t['scale'])}), model {_g(t['model'])}, "
           f"residual {_g(t['residual'], '+.3g')}" for t in targets]
    if res:
        notes.append("Residuals ((model − target)/scale; an upper bound counts only above "
                     "it): " + "; ".join(res) + ".")
    if edited:
        notes.append("The profile differs from its record: " + "; ".join(edited) + ".")
    return m, notes


def _unit(name: str) -> str:
    """`` UNIT`` after a value of metric ``name`` ("" for a dimensionless one)."""
    u = unit_of(name)
    return f" {u}" if u and u != "1" else ""


def _g(v: float | None, fmt: str = ".4g") -> str:
    if v is None:
        return "—"
    return "NaN" if not math.isfinite(v) else format(v, fmt)


def variant_setup(setup: Any, name: str = VARIANT) -> Any:
    """``setup`` with the named variant's plant (:data:`~nseca.hardware.profile.VARIANTS`)
    applied to its profile: same mechanism, muscle, seeds and hardware otherwise. For the
    default profile this is :meth:`HardwareProfile.variant("dissipative")
    <nseca.hardware.HardwareProfile.variant>` itself; a ``--profile`` with other parts
    (a spring sensor sized for the design, another motor) keeps them, so the two plants
    differ only in what the variant changes. The variant carries no calibration record."""
    from nseca.hardware.profile import VARIANTS

    return replace(setup, profile=setup.profile.replace(**VARIANTS[name])).check()


def run_profile(setup: Any, repeats: int) -> dict[str, dict[str, float]]:
    """Part 2 on one plant: ``{controller: {experiment.metric: value}}`` (the metrics of
    :data:`COMPARED`) of the friction (Fig. 9–10, ``repeats`` staircase repeats), step
    (Fig. 11) and sine (Fig. 12) experiments, both controllers, each with the friction
    identified on this plant with those repeats (the experiments' own model)."""
    from nseca.sim.experiments.friction import LEVELS, run_friction
    from nseca.sim.experiments.setup import CONTROLLERS
    from nseca.sim.experiments.sine import run_sine
    from nseca.sim.experiments.step import run_step

    out: dict[str, dict[str, float]] = {}
    for ctl in CONTROLLERS:
        fr = run_friction(setup, ctl, repeats=repeats)
        model = setup.model_for(ctl, fr.identification)
        st = run_step(setup, ctl, model=model).metrics
        sn = run_sine(setup, ctl, model=model).metrics
        out[ctl] = {
            "friction.max_error_before_n": float(fr.max_error_before_n),
            "friction.max_error_after_n": float(fr.max_error_after_n),
            "friction.k1_rms_to_eq20": k1_rms_to_eq20(LEVELS, fr.identification.before.loading),
            "step.first_reach_s": float(st["first_reach_s"]),
            "step.settling_time_s": float(st["settling_time_s"]),
            "step.overshoot_n": float(st["overshoot_n"]),
            "sine.peak_error_n": float(sn["peak_error_n"]),
        }
    return out


def chi2_to_targets(targets: Sequence[Mapping[str, Any]], values: Mapping[str, float]
                    ) -> float | None:
    """χ² of ``values`` (``{experiment.metric: value}``) on ``targets`` (the calibration's
    objective, :meth:`Target.residual <nseca.calibrate.targets.Target.residual>`); None
    when a target has no value or no scale here."""
    from nseca.calibrate.targets import Target

    total = 0.0
    for t in targets:
        v = values.get(t["name"])
        if v is None or t["target"] is None or not t["scale"]:
            return None
        total += Target(t["name"], t["target"], t["scale"], t["kind"]).residual(v) ** 2
    return total


def comparison_rows(runs: Mapping[str, Mapping[str, Mapping[str, float]]],
                    targets: Sequence[Mapping[str, Any]], plant: str = VARIANT
                    ) -> list[dict[str, Any]]:
    """The ``plant``'s rows of the paper-versus-nseca table (the ``table_rows`` format of
    :meth:`TableRow.to_dict <nseca.sim.experiments.table.TableRow.to_dict>`): per compared
    metric the paper's value (an ``equal`` target's; None for an upper bound, given in the
    metric's name) and both controllers' values. The twin's rows are the ``friction``,
    ``step`` and ``sine`` stages' own (the same runs)."""
    from nseca.sim.experiments.setup import CONTROLLERS

    paper = {t["name"]: t for t in targets}
    rows = []
    for name in COMPARED:
        exp, _, metric = name.partition(".")
        t = paper.get(name)
        reported = t["target"] if t is not None and t["kind"] == "equal" else None
        if t is not None and t["kind"] == "upper":
            metric = f"{metric} (paper: ≤ {_g(t['target'])})"
        row: dict[str, Any] = {"experiment": f"{exp} ({plant} variant)", "metric": metric,
                               "unit": unit_of(name), "paper_reported": reported,
                               "bound": None, "bound_name": ""}
        for c in CONTROLLERS:
            v = runs[plant][c].get(name)
            row[c] = None if v is None or not math.isfinite(v) else v
            row[f"{c}_ratio_to_bound"] = None
        rows.append(row)
    return rows


def comparison_notes(runs: Mapping[str, Mapping[str, Mapping[str, float]]],
                     targets: Sequence[Mapping[str, Any]], twin_repeats: int,
                     variant_repeats: int) -> list[str]:
    """The compact twin-versus-variant table as notes, one line per compared metric:
    the paper's value, then twin and variant, each ``paper ctl / improved ctl``."""
    paper = {t["name"]: t for t in targets}
    lines = [f"Twin (this run's profile) versus the {VARIANT} variant (β = 1: all of "
             "Eq. 19–21's loss as pulley friction, nseca's plant before the calibration), "
             "on this run's mechanism (the design stage's; a calibration record's model "
             "values are on the calibration's own setup), same muscle, noise seed and "
             "plant draw; each value `paper` / "
             f"`improved` controller. Twin: the friction, step and sine stages' runs "
             f"({twin_repeats} staircase repeats); {VARIANT}: {variant_repeats} staircase "
             "repeats (seeded runs: the difference is the tension sensor's noise averaged "
             "over fewer samples)."]
    for name in COMPARED:
        t = paper.get(name)
        ref = ("—" if t is None else
               f"{'≤ ' if t['kind'] == 'upper' else ''}{_g(t['target'])}")
        unit = unit_of(name)
        cells = [f"{p}: " + " / ".join(_g(runs[p][c].get(name)) for c in ("paper", "improved"))
                 for p in ("twin", VARIANT)]
        lines.append(f"{paper_figure(name)} {name} [{unit}]: paper {ref} · " + " · ".join(cells))
    return lines


def stage_calibration(setup: Any, out: Path, *, subject: str = "") -> StageOutput:
    """§5.2, Fig. 9–12 (docs/twin.md): the calibration record of ``setup``'s nominal
    profile (targets, fitted values with 95 % intervals, residuals, χ²) and the twin
    beside the ``dissipative`` variant on both controllers (module docstring), with the
    per-target figure (:func:`nseca.report.fig_calibration.plot_calibration`) in
    ``out/figures``. ``setup``: the run's :class:`~nseca.sim.experiments.setup.
    ExperimentSetup` (the report's stage passes its shared one); ``subject``: what the run
    emulates on what (the first note, and the line under the figure)."""
    from nseca.report.fig_calibration import plot_calibration
    from nseca.report.figures import subject as subject_of
    from nseca.sim.experiments.identification import REPEATS

    record = setup.profile.calibration
    targets = record_targets(record)
    metrics, notes = record_metrics(setup.profile, record, targets)
    runs = {"twin": run_profile(setup, REPEATS),
            VARIANT: run_profile(variant_setup(setup), VARIANT_REPEATS)}
    metrics.update({"twin.repeats": REPEATS, f"{VARIANT}.repeats": VARIANT_REPEATS})
    for plant, by_ctl in runs.items():
        for ctl, values in by_ctl.items():
            metrics.update({f"{plant}.{ctl}.{k}": v for k, v in values.items()})
        metrics[f"{plant}.paper.chi2_to_targets"] = chi2_to_targets(targets, by_ctl["paper"])
    metrics["table_rows"] = comparison_rows(runs, targets)
    notes += comparison_notes(runs, targets, REPEATS, VARIANT_REPEATS)
    with subject_of(subject):
        fig = plot_calibration(targets, runs["twin"]["paper"], runs[VARIANT]["paper"],
                               out / "figures", twin_repeats=REPEATS,
                               variant_repeats=VARIANT_REPEATS, variant=VARIANT)
    return StageOutput(metrics, [fig], [subject, *notes] if subject else notes)
