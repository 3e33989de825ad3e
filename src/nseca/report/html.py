"""The HTML report: every figure with its caption and data, every metric, the paper table."""

from __future__ import annotations

import html
import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from nseca.report.page_check import PAGE_CHECK_SCRIPT
from nseca.report.pipeline import StageResult

_STYLE = """
body{font-family:system-ui,sans-serif;max-width:1100px;margin:2em auto;padding:0 1em;color:#222}
h1{margin-bottom:.2em} h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:2em}
table{border-collapse:collapse;margin:1em 0} td,th{border:1px solid #bbb;padding:.3em .6em}
th{background:#f0f0f0} td.num{text-align:right;font-variant-numeric:tabular-nums}
figure{margin:1em 0} figure img{max-width:100%;border:1px solid #eee}
figcaption{font-size:.95em;color:#444} .failed{color:#b00020;font-weight:bold}
.ok{color:#176f2c} .skipped{color:#666} .goal-no{color:#b00020} .goal-yes{color:#176f2c}
#paper-table{font-size:.9em} pre{background:#f7f7f7;padding:.6em;overflow-x:auto;font-size:.85em}
"""


def _fmt(value: Any) -> str:
    if value is None:
        return "—"
    if isinstance(value, float):
        return f"{value:.4g}"
    if isinstance(value, (list, tuple)) and all(isinstance(v, (int, float)) for v in value):
        return "[" + ", ".join(_fmt(float(v)) for v in value) + "]"
    if isinstance(value, (dict, list, tuple)):
        return html.escape(json.dumps(value)[:200])
    return html.escape(str(value))


def _scalar_metrics(metrics: dict[str, Any], prefix: str = "") -> list[tuple[str, Any]]:
    rows: list[tuple[str, Any]] = []
    for key, value in metrics.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            rows.extend(_scalar_metrics(value, f"{name}."))
        elif value is None or isinstance(value, (int, float, str, bool)) or (
            isinstance(value, (list, tuple)) and len(value) <= 4
        ):
            rows.append((name, value))
    return rows


def _goal_cell(r: dict[str, Any]) -> str:
    if r.get("goal") is None:
        return "<td></td>"
    met = r.get("goal_met")
    mark, cls = {True: ("✓", "goal-yes"), False: ("✗", "goal-no")}.get(met, ("?", ""))
    unit = f" {r['goal_unit']}" if r.get("goal_unit") else ""
    return f"<td class='num {cls}'>≤ {r['goal']:g}{html.escape(unit)} {mark}</td>"


def comparison_table_html(rows: Sequence[dict[str, Any]]) -> str:
    """The paper-versus-nseca table as HTML; with the ensemble's columns
    (:func:`nseca.report.stages.paper_table`) when its rows have them."""
    ens = any("paper_p95" in r for r in rows)
    if not ens:
        head = ("<tr><th>quantity</th><th>paper</th><th>nseca, <code>paper</code> "
                "controller</th><th>nseca, <code>improved</code> controller</th>"
                "<th>physical bound</th><th>unit</th><th>paper section</th></tr>")
    else:
        n = next((r["ensemble_n"] for r in rows if r.get("ensemble_n")), None)
        head = ("<tr><th rowspan='2'>quantity</th><th rowspan='2'>paper</th>"
                "<th colspan='3'>nseca, <code>paper</code> controller</th>"
                "<th colspan='3'>nseca, <code>improved</code> controller</th>"
                "<th rowspan='2'>goal (issue 13): improved p95</th>"
                "<th rowspan='2'>physical bound</th><th rowspan='2'>unit</th>"
                "<th rowspan='2'>paper section</th></tr><tr>"
                + "<th>this run's plant</th><th>nominal plant</th>"
                f"<th>p95 of {n} drawn</th>" * 2 + "</tr>")
    body = []
    for r in rows:
        quantity = html.escape(r["quantity"])
        if r.get("abs"):
            quantity += " <small>(nominal and p95 of |x|)</small>"
        cells = [f"<td>{quantity}</td>", f"<td class='num'>{_fmt(r.get('paper'))}</td>"]
        for c in ("paper", "improved"):
            cells.append(f"<td class='num'>{_fmt(r.get(f'nseca_{c}'))}</td>")
            if ens:
                p95, lost = r.get(f"{c}_p95"), r.get(f"{c}_unmeasured")
                p95_text = (f"not measured ({lost} plants unmeasured)" if p95 is None and lost
                            else _fmt(p95))
                cells += [f"<td class='num'>{_fmt(r.get(f'{c}_nominal'))}</td>",
                          f"<td class='num'>{p95_text}</td>"]
        if ens:
            cells.append(_goal_cell(r))
        cells += [f"<td class='num'>{_fmt(r.get('bound'))}</td>",
                  f"<td>{html.escape(r.get('unit', ''))}</td>",
                  f"<td>{html.escape(r.get('section', ''))}</td>"]
        body.append("<tr>" + "".join(cells) + "</tr>")
    return f"<table id='paper-table'>{head}{''.join(body)}</table>"


def build_index(
    results: Sequence[StageResult],
    table: Sequence[dict[str, Any]],
    outdir: Path,
    *,
    title: str,
    header_notes: Sequence[str] = (),
) -> str:
    """Return the text of ``index.html`` for ``results`` whose files lie under ``outdir``."""
    parts = [
        "<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
        f"<title>{html.escape(title)}</title><style>{_STYLE}</style></head><body>",
        f"<h1>{html.escape(title)}</h1>",
    ]
    parts += [f"<p>{html.escape(n)}</p>" for n in header_notes]
    parts.append("<h2 id='summary'>Paper versus nseca</h2>")
    parts.append(comparison_table_html(table))
    parts.append("<h2>Stages</h2><table id='stages'><tr><th>stage</th><th>paper</th>"
                 "<th>status</th><th>time [s]</th></tr>")
    for r in results:
        cls = r.status if r.status in ("ok", "skipped") else "failed"
        parts.append(f"<tr><td><a href='#{r.name}'>{html.escape(r.title)}</a></td>"
                     f"<td>{html.escape(r.paper_ref)}</td><td class='{cls}'>{r.status}</td>"
                     f"<td class='num'>{r.seconds:.2f}</td></tr>")
    parts.append("</table>")
    for r in results:
        parts.append(f"<h2 id='{r.name}'>{html.escape(r.title)} "
                     f"<small>({html.escape(r.paper_ref)})</small></h2>")
        if r.status == "skipped":
            parts += [f"<p class='skipped'>{html.escape(n)}</p>" for n in r.notes]
            continue
        if r.status != "ok":
            parts.append(f"<p class='failed'>Stage failed: {html.escape(r.error or '')}</p>")
            parts += [f"<pre>{html.escape(n)}</pre>" for n in r.notes]
            continue
        parts += [f"<p>{html.escape(n)}</p>" for n in r.notes]
        rows = _scalar_metrics(r.metrics)
        if rows:
            parts.append(f"<table class='metrics' id='metrics-{r.name}'>"
                         "<tr><th>metric</th><th>value</th></tr>")
            parts += [f"<tr><td><code>{html.escape(k)}</code></td><td class='num'>{_fmt(v)}</td>"
                      "</tr>" for k, v in rows]
            parts.append("</table>")
        for fig in r.figures:
            rel = {k: os.path.relpath(p, outdir) for k, p in fig.files.items()}
            links = " · ".join(f"<a href='{html.escape(v)}'>{k.upper()}</a>"
                               for k, v in rel.items())
            img = rel.get("png") or rel.get("svg")
            parts.append(f"<figure><img src='{html.escape(img or '')}' "
                         f"alt='{html.escape(fig.caption)}'>"
                         f"<figcaption><b>{html.escape(fig.paper_figure or fig.stem)}.</b> "
                         f"{html.escape(fig.caption)} [{links}]</figcaption></figure>")
    parts.append(PAGE_CHECK_SCRIPT)
    parts.append("</body></html>")
    return "\n".join(parts)
