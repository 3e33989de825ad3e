"""The HTML report, ``index.html``: a front page that answers on one screen how close
nseca comes to the paper and to the hardware's limits, then one section per stage.

The page, top to bottom:

1. the title and one sentence on what was run (muscle, mechanism, plant, ensemble);
2. the **at-a-glance table** (``#glance``): one row per headline quantity
   (:data:`nseca.report.stages.HEADLINE`, the paper's order) with its unit, the paper's
   value, both controllers' nominal value and p95 (this run's value where no ensemble
   ran), the physical bound and the goal with ✓/✗, and a legend for every mark;
3. what the numbers are (the ``header_notes``), the full paper-versus-nseca table
   folded in a ``<details>`` (``#paper-table``), and the list of stages (``#stages``);
4. per stage a ``<section class="stage" id="NAME">``: the paper reference, what the
   paper did and found, what nseca did (the stage's notes, each note once on the page;
   the run's subject is said once, at the top), the key-number table
   (``table.key-numbers``), the figures with their captions, and every metric folded
   in ``<details>`` (``#metrics-NAME``).

Raw metric keys appear only inside ``<details>``, in ``<code>``; the notes' keys are
shown by their labels (:func:`humanize`).
"""

from __future__ import annotations

import html
import math
import os
import re
from collections.abc import Iterable, Sequence
from functools import lru_cache
from pathlib import Path
from typing import Any

from nseca.report.page_check import PAGE_CHECK_SCRIPT
from nseca.report.pipeline import KeyTable, StageResult

_STYLE = """
body{font-family:system-ui,sans-serif;max-width:1100px;margin:1em auto;padding:0 1em;
 color:#222;line-height:1.35;overflow-wrap:break-word}
h1{font-size:1.45em;margin:.2em 0 .3em} h2{font-size:1.25em;border-bottom:1px solid #ccc;
 padding-bottom:.2em;margin:1.6em 0 .5em} h3{font-size:1em;margin:1em 0 .3em;color:#333}
h2 small,h1 small{font-weight:normal;color:#555;font-size:.75em}
p.lede{margin:.2em 0 .6em;font-size:.98em}
table{border-collapse:collapse;margin:.5em 0} td,th{border:1px solid #bbb;padding:.2em .45em}
th{background:#f0f0f0;font-weight:600} td.num{text-align:right;
 font-variant-numeric:tabular-nums;white-space:nowrap}
#glance-table{font-size:.86em;width:100%} #glance-table td.q{overflow-wrap:normal}
#glance-table th{font-size:.95em} a.ref{font-size:.8em;color:#46a;margin-left:.3em;
 white-space:nowrap} td.span{text-align:center;color:#333}
p.legend{font-size:.78em;color:#444;margin:.2em 0 .8em}
table.key-numbers{font-size:.9em} table.metrics{font-size:.82em}
table.metrics code{overflow-wrap:anywhere}
figure{margin:1em 0} figure img{max-width:100%;border:1px solid #eee}
figcaption{font-size:.92em;color:#444} .failed{color:#b00020;font-weight:bold}
.ok{color:#176f2c} .skipped{color:#666} .goal-no{color:#b00020} .goal-yes{color:#176f2c}
#paper-table{font-size:.82em} .scroll{max-width:100%;overflow-x:auto}
pre{background:#f7f7f7;padding:.6em;overflow-x:auto;font-size:.82em;white-space:pre-wrap}
details{margin:.5em 0} summary{cursor:pointer;color:#345}
section.stage ul{margin:.2em 0;padding-left:1.3em} section.stage li{margin:.15em 0}
"""

#: What the value of a controller-independent row is (its stage → the words of its cell).
_NO_CONTROLLER = {"design": "mechanism alone, no controller",
                  "passive": "motor held, no controller",
                  "limits": "the hardware's bound, no controller"}


def _is_number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _fmt(value: Any) -> str:
    """A value as a table cell shows it (escaped): ``—`` for none or not a number,
    4 significant digits, numbers of a short list joined, yes/no for a flag."""
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return "—" if not math.isfinite(value) else f"{value:.4g}"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, (list, tuple)):
        if all(_is_number(v) or v is None for v in value):
            return ", ".join(_fmt(v) for v in value)
        return f"{len(value)} items (summary.json)"
    if isinstance(value, dict):
        return f"{len(value)} entries (summary.json)"
    return html.escape(str(value))


def _unit(unit: str | None) -> str:
    """A unit as a table shows it ("" for a dimensionless one)."""
    return "" if not unit or unit == "1" else html.escape(unit)


@lru_cache(maxsize=1)
def _key_labels() -> tuple[dict[str, str], dict[str, dict[str, str]]]:
    """(qualified, bare): ``"experiment.metric"`` → ``"step: settling time …"`` and per
    experiment ``metric`` → its label, for every declared metric whose key has an
    underscore (and the calibration's own names)."""
    from nseca.report.stages import CALIBRATION_LABELS, EXPERIMENT_LABELS
    from nseca.sim.experiments.registry import REGISTRY

    qualified: dict[str, str] = {}
    bare: dict[str, dict[str, str]] = {}
    for e in REGISTRY:
        head = EXPERIMENT_LABELS.get(e.name, e.name).lower()
        for m in e.metrics:
            label = _lower_first(m.label)
            qualified[f"{e.name}.{m.name}"] = f"{head}: {label}"
            if "_" in m.name:
                bare.setdefault(e.name, {})[m.name] = label
    for key, label in CALIBRATION_LABELS.items():
        qualified[key] = _lower_first(label)
    qualified.update({
        "path.dissipative_share": "β (the pulley loss's dissipative share)",
        "path.spring_rate_error": "the spring-rate error",
        "path.sensor_offset": "the spring sensor's zero offset",
        "paper_controller.kp": "the paper controller's kp",
        "paper_controller.ki": "the paper controller's ki",
    })
    return qualified, bare


def _lower_first(label: str) -> str:
    """``label`` with a lower-case first letter, unless it starts an acronym (RMSE)."""
    return label if label[:2].isupper() else label[:1].lower() + label[1:]


#: A word that may be a key: ``experiment.metric`` or ``snake_case``.
_TOKEN = re.compile(r"(?<![\w./-])([a-z][a-z0-9_-]*(?:\.[a-z][a-z0-9_]*)+"
                    r"|[a-z][a-z0-9]*(?:_[a-z0-9]+)+)(?![\w/])")


def humanize(text: str, stage: str = "") -> str:
    """``text`` (plain) with the metric keys it names replaced by their labels:
    ``experiment.metric`` anywhere, a bare ``metric`` of ``stage``'s experiment (or of any
    experiment), the calibration's parameter keys. Other words are left as they are."""
    qualified, bare = _key_labels()

    def sub(m: re.Match[str]) -> str:
        word = m.group(1)
        if word in qualified:
            return qualified[word]
        if word in bare.get(stage, {}):
            return bare[stage][word]
        for labels in bare.values():
            if word in labels:
                return labels[word]
        return word

    return _TOKEN.sub(sub, text)


def _inline(text: str, stage: str = "") -> str:
    """A note or caption as HTML: keys humanized, escaped, ```x``` as ``<code>``."""
    escaped = html.escape(humanize(text, stage))
    return re.sub(r"`([^`]+)`", r"<code>\1</code>", escaped)


# ----------------------------------------------------------------------------- front page


def _stage(results: Sequence[StageResult], name: str) -> StageResult | None:
    return next((r for r in results if r.name == name), None)


def _subjects(results: Sequence[StageResult]) -> list[str]:
    """The run's subject lines (what is emulated on what), as the experiment stages keep
    them in their runs' metrics; each once."""
    out: dict[str, None] = {}
    for r in results:
        for v in r.metrics.values():
            if isinstance(v, dict) and isinstance(v.get("subject"), str):
                out[v["subject"]] = None
    return list(out)


def run_sentence(results: Sequence[StageResult]) -> str:
    """One sentence (HTML) on what was run: the muscle, the mechanism, the plant, the
    controllers and the ensemble, from the stages' metrics."""
    design = _stage(results, "design")
    dm = design.metrics if design is not None and design.status == "ok" else {}
    opt = dm.get("optimized") or {}
    who = "The paper's stages"
    if dm.get("muscle"):
        who = f"<b>{html.escape(str(dm['muscle']))}</b> (Thelen 2003 Hill model)"
        if _is_number(dm.get("force_scale")) and dm["force_scale"] != 1:
            who += f" at force scale {dm['force_scale']:.4g}"
    mech = ""
    if all(_is_number(opt.get(k)) for k in "kabc"):
        mech = (f" emulated on nseca's optimized mechanism (k = {opt['k']:.4g} N/m, "
                f"a = {opt['a']:.3g} m, b = {opt['b']:.3g} m, c = {opt['c']:.3g} m)")
    cal = _stage(results, "calibration")
    plant = "a simulated, imperfect plant"
    if cal is not None and cal.status == "ok" and cal.metrics.get("calibrated"):
        plant += " calibrated to " + html.escape(
            str(cal.metrics.get("calibration.source") or "its targets"))
    ens = _stage(results, "ensemble")
    both = "both controllers (the paper's and nseca's improved one)"
    if ens is not None and ens.status == "ok" and _is_number(ens.metrics.get("n")):
        tail = (f"{both} on one drawn plant, the headline experiments also on the nominal "
                f"plant and <b>{ens.metrics['n']} plants drawn</b> within the datasheet "
                "tolerances")
    else:
        tail = (f"{both} on one plant drawn within the datasheet tolerances; no ensemble "
                "of drawn plants this run")
    failed = [r.title for r in results if r.status == "failed"]
    end = (f" <span class='failed'>{len(failed)} of {len(results)} stages failed</span> "
           "(their sections say why)." if failed else "")
    return f"{who}{mech} on {plant}: {tail}.{end}"


def _cell(value: Any, at_least: bool = False, star: bool = False) -> str:
    text = _fmt(value)
    if at_least and text != "—":
        text = f"&gt; {text}"
    if star and text != "—":
        text += "*"
    return f"<td class='num'>{text}</td>"


def _goal_text(r: dict[str, Any]) -> tuple[str, str]:
    """(text, class) of a row's goal cell: ``≤ 1.2 ✓``; a goal that no ensemble
    assessed is ``≤ 1.2 ?``; no goal: ``""``."""
    goal = r.get("goal")
    met = r.get("goal_met")
    if goal is None:
        from nseca.sim.goals import goal_for

        g = goal_for(str(r.get("experiment", "")), str(r.get("metric", "")))
        if g is None:
            return "", ""
        goal, met = g.limit, None
    mark, cls = {True: ("✓", "goal-yes"), False: ("✗", "goal-no")}.get(met, ("?", ""))
    return f"≤ {goal:g} {mark}", cls


def _p95(r: dict[str, Any], c: str) -> str:
    p95, lost = r.get(f"{c}_p95"), r.get(f"{c}_unmeasured")
    if p95 is None and lost:
        return "<td class='num'>n/m</td>"
    return _cell(p95)


def _paper_cell(r: dict[str, Any]) -> str:
    text = r.get("paper_text")
    if text is None:
        text = None if r.get("paper") is None else f"{r['paper']:.4g}"
    cell = "—" if text is None else html.escape(str(text))
    if r.get("paper_caveat") and text is not None:
        cell += "†"
    return f"<td class='num'>{cell}</td>"


def _label_cell(r: dict[str, Any], *, key: bool = False) -> str:
    label = html.escape(str(r.get("label") or r.get("quantity", "")))
    if r.get("abs"):
        label += " <small>(|x|)</small>"
    ref = r.get("ref")
    if ref and r.get("stage"):
        label += (f" <a class='ref' href='#{html.escape(str(r['stage']))}'>"
                  f"{html.escape(str(ref))}</a>")
    if key:
        label += f" <code>{html.escape(str(r.get('quantity', '')))}</code>"
    return f"<td class='q'>{label}</td>"


def _controller_cells(r: dict[str, Any], ens: bool) -> list[str]:
    """The cells of both controllers: nominal and p95 per controller (``ens``), or this
    run's value; one spanning cell for a row without a controller."""
    width = 4 if ens else 2
    if r.get("controller_independent"):
        v = r.get("nseca_paper") if r.get("nseca_paper") is not None else r.get(
            "nseca_improved")
        why = _NO_CONTROLLER.get(str(r.get("stage")), "no controller")
        text = "—" if v is None else f"{_fmt(v)} <small>· {html.escape(why)}</small>"
        return [f"<td class='span' colspan='{width}'>{text}</td>"]
    cells = []
    for c in ("paper", "improved"):
        at_least = bool(r.get(f"nseca_{c}_at_least"))
        if not ens:
            cells.append(_cell(r.get(f"nseca_{c}"), at_least))
        elif r.get("ensemble_n") is not None:
            cells += [_cell(r.get(f"{c}_nominal")), _p95(r, c)]
        else:
            cells += [_cell(r.get(f"nseca_{c}"), at_least, star=True),
                      "<td class='num'>—</td>"]
    return cells


def glance_html(rows: Sequence[dict[str, Any]]) -> str:
    """The at-a-glance table (``#glance``): the headline rows of the paper table
    (:func:`nseca.report.stages.headline_rows`) and a legend for every mark in it."""
    ens = any(r.get("ensemble_n") is not None for r in rows)
    n = next((r["ensemble_n"] for r in rows if r.get("ensemble_n")), None)
    if ens:
        head = ("<tr><th rowspan='2'>Quantity <small>(paper ref.)</small></th>"
                "<th rowspan='2'>Unit</th><th rowspan='2'>Paper</th>"
                "<th colspan='2'>nseca, paper ctl</th><th colspan='2'>nseca, improved ctl</th>"
                "<th rowspan='2'>Bound</th><th rowspan='2'>Goal</th></tr>"
                "<tr><th>nominal</th><th>p95</th><th>nominal</th><th>p95</th></tr>")
    else:
        head = ("<tr><th>Quantity <small>(paper ref.)</small></th><th>Unit</th>"
                "<th>Paper</th><th>nseca, paper ctl</th><th>nseca, improved ctl</th>"
                "<th>Bound</th><th>Goal</th></tr>")
    body = []
    for r in rows:
        goal, cls = _goal_text(r)
        body.append("<tr>" + _label_cell(r) + f"<td>{_unit(r.get('unit'))}</td>"
                    + _paper_cell(r) + "".join(_controller_cells(r, ens))
                    + _cell(r.get("bound")) + f"<td class='num {cls}'>{goal}</td></tr>")
    legend = ["ctl: controller — <i>paper</i>: the paper's cascaded force control; "
              "<i>improved</i>: nseca's."]
    if ens:
        legend.append(f"nominal: the hardware profile's own plant; p95: nearest-rank 95th "
                      f"percentile over {n} drawn plants, in the metric's bad direction.")
        if any(r.get("ensemble_n") is None and not r.get("controller_independent")
               for r in rows):
            legend.append("*: this run's plant (one drawn plant; no ensemble for this row).")
        if any(r.get("abs") for r in rows):
            legend.append("|x|: of the magnitude.")
        if any(r.get(f"{c}_p95") is None and r.get(f"{c}_unmeasured") for r in rows
               for c in ("paper", "improved")):
            legend.append("n/m: the p95 falls on a plant where it could not be measured.")
    else:
        legend.append("Values: this run's plant (one drawn plant; no ensemble ran).")
    if any(str(r.get("paper_text") or "").startswith("≤") for r in rows):
        legend.append("≤ (paper): the paper gives an upper bound.")
    if any(r.get("nseca_paper_at_least") or r.get("nseca_improved_at_least") for r in rows):
        legend.append("&gt; x: a lower bound (the gain never fell below −3 dB up to x).")
    if any("÷" in str(r.get("label")) for r in rows):
        legend.append("÷ min step time: a ratio to the plant's own minimum 0.6 → 20 N "
                      "step time.")
    legend.append("Bound: the plant's physical limit (the minimum step time under the "
                  "motor's speed, voltage and current limits).")
    legend.append("Goal: issue 13's bound on the improved controller's p95 — ✓ met, "
                  "✗ not, ? not assessed (no ensemble).")
    legend.append("—: no value (not applicable, not measured, or its stage failed).")
    for r in rows:
        if r.get("paper_caveat") and (r.get("paper_text") or r.get("paper") is not None):
            legend.append(f"† {html.escape(str(r.get('label')))}: not like-for-like — "
                          f"{html.escape(str(r['paper_caveat']))}.")
    legend.append("Each link goes to its section; every row: the full table below.")
    return (f"<div id='glance'><table id='glance-table'>{head}{''.join(body)}</table>"
            f"<p class='legend'>{' '.join(x for x in legend if x)}</p></div>")


def comparison_table_html(rows: Sequence[dict[str, Any]]) -> str:
    """The full paper-versus-nseca table (``#paper-table``): every row of
    :func:`nseca.report.stages.paper_table`, with the ensemble's columns when its rows
    have them; labels first, the raw key in ``<code>``."""
    ens = any("paper_p95" in r for r in rows)
    if not ens:
        head = ("<tr><th>quantity</th><th>paper</th><th>nseca, paper ctl</th>"
                "<th>nseca, improved ctl</th><th>physical bound</th><th>unit</th>"
                "<th>paper section</th></tr>")
    else:
        n = next((r["ensemble_n"] for r in rows if r.get("ensemble_n")), None)
        head = ("<tr><th rowspan='2'>quantity</th><th rowspan='2'>paper</th>"
                "<th colspan='3'>nseca, paper controller</th>"
                "<th colspan='3'>nseca, improved controller</th>"
                "<th rowspan='2'>goal (issue 13): improved p95</th>"
                "<th rowspan='2'>physical bound</th><th rowspan='2'>unit</th>"
                "<th rowspan='2'>paper section</th></tr><tr>"
                + "<th>this run's plant</th><th>nominal plant</th>"
                f"<th>p95 of {n} drawn</th>" * 2 + "</tr>")
    body = []
    for r in rows:
        cells = [_label_cell(r, key=True), _paper_cell(r)]
        width = 6 if ens else 2
        if r.get("controller_independent"):
            v = r.get("nseca_paper") if r.get("nseca_paper") is not None else r.get(
                "nseca_improved")
            why = _NO_CONTROLLER.get(str(r.get("stage")), "no controller")
            cells.append(f"<td class='span' colspan='{width}'>"
                         + ("—" if v is None else f"{_fmt(v)} <small>· {why}</small>")
                         + "</td>")
        else:
            for c in ("paper", "improved"):
                cells.append(_cell(r.get(f"nseca_{c}"), bool(r.get(f"nseca_{c}_at_least"))))
                if ens:
                    cells += [_cell(r.get(f"{c}_nominal")), _p95(r, c)]
        if ens:
            goal, cls = _goal_text(r)
            cells.append(f"<td class='num {cls}'>{goal}</td>")
        cells += [_cell(r.get("bound")), f"<td>{_unit(r.get('unit'))}</td>",
                  f"<td>{html.escape(str(r.get('section', '')))}</td>"]
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table id='paper-table'>{head}{''.join(body)}</table>"


# ----------------------------------------------------------------------------- sections


def key_numbers_html(keys: KeyTable) -> str:
    """A stage's key-number table (``table.key-numbers``) and its legend."""
    head = ("<tr><th>quantity</th>" + "".join(f"<th>{html.escape(c)}</th>"
                                             for c in keys.columns)
            + f"<th>unit</th><th>{html.escape(keys.reference)}</th></tr>")
    body = []
    for k in keys.rows:
        ref = "—" if k.reference is None else (
            _fmt(k.reference) if not isinstance(k.reference, str)
            else html.escape(k.reference))
        body.append(f"<tr><td>{html.escape(k.label)}</td>"
                    + "".join(_cell(v) for v in k.values)
                    + f"<td>{_unit(k.unit)}</td><td class='num'>{ref}</td></tr>")
    legend = "—: no value (not applicable, not measured)." + (
        f" {html.escape(keys.legend)}" if keys.legend else "")
    return (f"<table class='key-numbers'>{head}{''.join(body)}</table>"
            f"<p class='legend'>{legend}</p>")


def _scalar_metrics(metrics: dict[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    rows: list[tuple[str, Any]] = []
    for key, value in metrics.items():
        name = f"{prefix}{key}"
        if key == "table_rows" and not prefix:
            continue  # the full paper table shows them
        if isinstance(value, dict):
            rows.extend(_scalar_metrics(value, f"{name}."))
        elif value is None or isinstance(value, (int, float, str, bool)) or (
            isinstance(value, (list, tuple)) and len(value) <= 9
        ):
            rows.append((name, value))
    return rows


def _metric_info(stage: str, key: str) -> tuple[str, str]:
    """(label, unit) of a metrics key of ``stage`` (``"paper.rise_time_s"``) when its
    experiment declares it, else ("", "")."""
    from nseca.sim.experiments.registry import REGISTRY

    if stage not in REGISTRY:
        return "", ""
    try:
        m = REGISTRY[stage].metric(key.rsplit(".", 1)[-1])
    except KeyError:
        return "", ""
    return m.label, m.unit


def _metrics_html(r: StageResult) -> str:
    rows = _scalar_metrics(r.metrics)
    if not rows:
        return ""
    body = []
    for k, v in rows:
        label, unit = _metric_info(r.name, k)
        body.append(f"<tr><td>{html.escape(label)}</td><td><code>{html.escape(k)}</code></td>"
                    f"<td class='num'>{_fmt(v)}</td><td>{_unit(unit)}</td></tr>")
    return (f"<details><summary>All metrics ({len(rows)})</summary>"
            f"<table class='metrics' id='metrics-{html.escape(r.name)}'><tr><th>metric</th>"
            f"<th>key</th><th>value</th><th>unit</th></tr>{''.join(body)}</table></details>")


def _figures_html(r: StageResult, outdir: Path) -> list[str]:
    parts = []
    for fig in r.figures:
        rel = {k: os.path.relpath(p, outdir) for k, p in fig.files.items()}
        links = " · ".join(f"<a href='{html.escape(v)}'>{k.upper()}</a>"
                           for k, v in rel.items())
        img = rel.get("png") or rel.get("svg")
        parts.append(f"<figure><img src='{html.escape(img or '')}' "
                     f"alt='{html.escape(humanize(fig.caption, r.name))}'>"
                     f"<figcaption><b>{html.escape(fig.paper_figure or fig.stem)}.</b> "
                     f"{_inline(fig.caption, r.name)} [{links}]</figcaption></figure>")
    return parts


def _notes_html(notes: Iterable[str], stage: str) -> str:
    items = [f"<li>{_inline(n, stage)}</li>" for n in notes]
    if not items:
        return "<p>The key numbers and figures below.</p>"
    return "<ul>" + "".join(items) + "</ul>"


def section_html(r: StageResult, outdir: Path, shown: set[str]) -> str:
    """One stage's ``<section class="stage">`` (module docstring); ``shown``: the notes
    already on the page (and the run's subject), which it does not repeat, and to which
    it adds its own."""
    name = html.escape(r.name)
    parts = [f"<section class='stage' id='{name}'>",
             f"<h2>{html.escape(r.title)} <small>{html.escape(r.paper_ref)}</small></h2>",
             "<h3>What the paper did and found</h3>",
             f"<p>{_inline(r.paper_summary, r.name) if r.paper_summary else '—'}</p>"]
    if r.status == "skipped":
        parts.append("<h3>What nseca did</h3>")
        parts += [f"<p class='skipped'>Skipped: {_inline(n, r.name)}</p>" for n in r.notes]
        parts.append("</section>")
        return "\n".join(parts)
    if r.status != "ok":
        parts.append("<h3>What nseca did</h3>")
        parts.append(f"<p class='failed'>Stage failed: {html.escape(r.error or '')}</p>")
        if r.notes:
            parts.append("<details><summary>Traceback</summary>"
                         + "".join(f"<pre>{html.escape(n)}</pre>" for n in r.notes)
                         + "</details>")
        parts.append("</section>")
        return "\n".join(parts)
    notes = [n for n in dict.fromkeys(r.notes) if n not in shown]
    shown.update(notes)
    parts += ["<h3>What nseca did</h3>", _notes_html(notes, r.name)]
    if r.key_numbers is not None and r.key_numbers.rows:
        parts += ["<h3>Key numbers</h3>", key_numbers_html(r.key_numbers)]
    if r.links:
        parts.append("<p class='links'>" + " · ".join(
            f"<a href='{html.escape(os.path.relpath(path, outdir))}'>{html.escape(label)}</a>"
            for label, path in r.links) + "</p>")
    parts += _figures_html(r, outdir)
    parts.append(_metrics_html(r))
    parts.append("</section>")
    return "\n".join(parts)


def build_index(
    results: Sequence[StageResult],
    table: Sequence[dict[str, Any]],
    outdir: Path,
    *,
    title: str,
    header_notes: Sequence[str] = (),
) -> str:
    """Return the text of ``index.html`` (module docstring) for ``results`` whose files
    lie under ``outdir``, with ``table`` (:func:`nseca.report.stages.paper_table`);
    ``header_notes``: what the numbers are, under the at-a-glance table."""
    from nseca.report.stages import headline_rows

    subjects = _subjects(results)
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        "<meta name='viewport' content='width=device-width, initial-scale=1'>",
        f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
        f"<p class='lede'>{run_sentence(results)}</p>",
    ]
    glance = headline_rows(table)
    if glance:
        parts.append(glance_html(glance))
    parts += [f"<p>{_inline(n)}</p>" for n in header_notes]
    parts.append(f"<details id='full-table'><summary>The full paper-versus-nseca table "
                 f"({len(table)} rows: every metric compared, the limits, the calibration's "
                 f"dissipative variant)</summary><div class='scroll'>"
                 f"{comparison_table_html(table)}</div></details>")
    parts.append("<h2 id='contents'>Stages</h2><table id='stages'><tr><th>stage</th>"
                 "<th>paper</th><th>status</th><th>time [s]</th></tr>")
    for r in results:
        cls = r.status if r.status in ("ok", "skipped") else "failed"
        parts.append(f"<tr><td><a href='#{html.escape(r.name)}'>{html.escape(r.title)}</a>"
                     f"</td><td>{html.escape(r.paper_ref)}</td><td class='{cls}'>{r.status}"
                     f"</td><td class='num'>{r.seconds:.2f}</td></tr>")
    parts.append("</table>")
    shown = set(subjects)
    for r in results:
        parts.append(section_html(r, outdir, shown))
    parts.append(PAGE_CHECK_SCRIPT)
    parts.append("</body></html>")
    return "\n".join(parts)
