"""The datasheet as ``datasheet.html`` (beside its PNG figures and CSV data) and
``datasheet.pdf`` (matplotlib's PDF backend, :class:`~matplotlib.backends.backend_pdf.PdfPages`;
no LaTeX): the same sections, tables and figures on both.

The HTML carries :data:`nseca.report.page_check.PAGE_CHECK_SCRIPT` (a headless browser
reads back whether every image loaded and whether anything is wider than the window);
each section is a ``<section class="stage">`` whose first table is its key numbers
(``table.key-numbers``). Tables wrap their cells, figures scale to the page: the page fits
windows 900 px wide and up.
"""

from __future__ import annotations

import html
import math
import textwrap
from pathlib import Path
from typing import Any

import matplotlib.image as mpimg
from matplotlib.backends.backend_pdf import PdfPages

from nseca.datasheet.sheet import Datasheet, Table
from nseca.io.atomic import atomic_write
from nseca.report.figures import FigureFiles
from nseca.report.page_check import PAGE_CHECK_SCRIPT

import matplotlib.pyplot as plt  # isort: skip

__all__ = ["fmt", "write_html", "write_pdf"]

_STYLE = """
body{font-family:system-ui,sans-serif;max-width:1100px;margin:1.5em auto;padding:0 1em;
color:#222;line-height:1.4}
h1{margin-bottom:.2em} h2{border-bottom:1px solid #ccc;padding-bottom:.2em;margin-top:1.8em}
.subject{color:#444;margin-top:0} nav{font-size:.95em}
table{border-collapse:collapse;margin:.8em 0;max-width:100%}
caption{text-align:left;font-weight:600;padding:.2em 0}
td,th{border:1px solid #bbb;padding:.25em .5em;overflow-wrap:break-word;vertical-align:top}
th{background:#f0f0f0;text-align:left} td.num{text-align:right;font-variant-numeric:tabular-nums}
figure{margin:1em 0} figure img{max-width:100%;height:auto;border:1px solid #eee}
figcaption{font-size:.95em;color:#444} .note{font-size:.9em;color:#444}
"""


def fmt(value: Any) -> str:
    """A table cell as text: numbers to 4 significant digits, ∞ for unlimited, — for none."""
    if value is None:
        return "—"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value):
            return "—"
        if math.isinf(value):
            return "∞ (unlimited)" if value > 0 else "−∞"
        if 1e4 <= abs(value) < 1e9:  # 4 significant digits without an exponent
            return f"{float(f'{value:.4g}'):.0f}"
        return f"{value:.4g}"
    return str(value)


def _table_html(t: Table, key: bool) -> str:
    cls = " class='key-numbers'" if key else ""
    head = "".join(f"<th>{html.escape(c.header)}</th>" for c in t.columns)
    body = []
    for row in t.rows:
        cells = []
        for v in row:
            num = isinstance(v, (int, float)) and not isinstance(v, bool)
            cells.append(f"<td{' class=num' if num else ''}>{html.escape(fmt(v))}</td>")
        body.append("<tr>" + "".join(cells) + "</tr>")
    note = f"<p class='note'>{html.escape(t.note)}</p>" if t.note else ""
    return (f"<table{cls}><caption>{html.escape(t.title)}</caption><thead><tr>{head}</tr>"
            f"</thead><tbody>{''.join(body)}</tbody></table>{note}")


def write_html(ds: Datasheet, out: Path, figures: dict[str, FigureFiles],
               pdf_name: str = "datasheet.pdf") -> Path:
    """``out/datasheet.html`` (module docstring); figures by section key."""
    parts = ["<!DOCTYPE html><html lang='en'><head><meta charset='utf-8'>",
             "<meta name='viewport' content='width=device-width, initial-scale=1'>",
             f"<title>{html.escape(ds.title)}</title><style>{_STYLE}</style></head><body>",
             f"<h1>{html.escape(ds.title)}</h1>",
             f"<p class='subject'>{html.escape(ds.subject)}</p>",
             f"<p>The same datasheet as a PDF: <a href='{html.escape(pdf_name)}'>"
             f"{html.escape(pdf_name)}</a>. Every figure's data is in the CSV file beside its "
             "image; every number on this page is in <code>nseca datasheet --json</code>. "
             "See docs/datasheet.md for what each part means.</p>",
             "<nav>Contents: " + " · ".join(
                 f"<a href='#{s.key}'>{html.escape(s.title)}</a>" for s in ds.sections)
             + "</nav>"]
    for s in ds.sections:
        parts.append(f"<section class='stage' id='{s.key}'><h2>{html.escape(s.title)}</h2>")
        parts.append(f"<p>{html.escape(s.text)}</p>")
        for j, t in enumerate(s.tables):
            parts.append(_table_html(t, key=j == 0))
        fig = figures.get(s.key)
        if fig is not None:
            png = Path(fig.files["png"]).name
            csv = Path(fig.files["csv"]).name if "csv" in fig.files else None
            data = f" Data: <a href='{html.escape(csv)}'>{html.escape(csv)}</a>." if csv else ""
            parts.append(f"<figure><img src='{html.escape(png)}' alt='{html.escape(s.title)}'>"
                         f"<figcaption>{html.escape(fig.caption)}{data}</figcaption></figure>")
        parts.append("</section>")
    parts.append(PAGE_CHECK_SCRIPT)
    parts.append("</body></html>")
    path = out / "datasheet.html"
    with atomic_write(path) as fh:
        fh.write("\n".join(parts))
    return path


# -- PDF ---------------------------------------------------------------------------------

_PAGE = (8.27, 11.69)  # A4 portrait [in]
_MARGIN = 0.06
_LINE = 0.0155  # a text line [page fraction]
_ROW = 0.0185  # a table row


class _Pages:
    """A simple top-down layout over A4 pages of a :class:`PdfPages`."""

    def __init__(self, pdf: PdfPages, title: str) -> None:
        self.pdf, self.title = pdf, title
        self.fig: plt.Figure | None = None
        self.y = 0.0
        self.n = 0

    def _new(self) -> None:
        self.close()
        self.fig = plt.figure(figsize=_PAGE)
        self.n += 1
        self.fig.text(_MARGIN, 0.025, f"{self.title} — page {self.n}", fontsize=7, color="0.4")
        self.y = 1.0 - _MARGIN

    def close(self) -> None:
        if self.fig is not None:
            self.pdf.savefig(self.fig)
            plt.close(self.fig)
            self.fig = None

    def need(self, height: float) -> plt.Figure:
        if self.fig is None or self.y - height < _MARGIN:
            self._new()
        assert self.fig is not None
        return self.fig

    def text(self, text: str, size: float = 9.0, weight: str = "normal",
             width: int = 100, gap: float = 0.004) -> None:
        lines = textwrap.wrap(text, width) or [""]
        h = len(lines) * _LINE * size / 9.0 + gap
        fig = self.need(h)
        fig.text(_MARGIN, self.y, "\n".join(lines), fontsize=size, weight=weight, va="top",
                 linespacing=1.35)
        self.y -= h

    def table(self, t: Table) -> None:
        key = len(t.columns) == 3
        widths = (0.55, 0.33, 0.12) if key else None
        wrap = (62, 36, 10) if key else None
        n = len(t.columns)
        head = [textwrap.fill(c.header, 18) for c in t.columns]
        rows = [[textwrap.fill(fmt(v), wrap[j] if wrap else (40 if j == 0 else 16))
                 for j, v in enumerate(r)] for r in t.rows]
        lines = [max(c.count("\n") + 1 for c in r) for r in [head, *rows]]
        h = _ROW * (sum(lines) + 0.3 * len(lines)) * 0.75 + 0.025
        fig = self.need(h + (_LINE if t.note else 0.0))
        fig.text(_MARGIN, self.y, t.title, fontsize=9, weight="bold", va="top")
        ax = fig.add_axes((_MARGIN, self.y - h, 1 - 2 * _MARGIN, h - 0.02))
        ax.axis("off")
        if widths is None:
            first = 0.3
            widths = (first, *([(1.0 - first) / max(1, n - 1)] * (n - 1)))
        tab = ax.table(cellText=rows, colLabels=head, loc="upper left", colWidths=list(widths),
                       cellLoc="left")
        tab.auto_set_font_size(False)
        tab.set_fontsize(7)
        total = sum(lines)
        for (r, _c), cell in tab.get_celld().items():
            cell.set_height(lines[r] / total * 0.98)
            if r == 0:
                cell.set_facecolor("#eeeeee")
        self.y -= h + 0.008
        if t.note:
            self.text(t.note, size=7.5, width=125, gap=0.008)

    def image(self, png: Path, caption: str) -> None:
        img = mpimg.imread(png)
        w = 1 - 2 * _MARGIN
        h_in = w * _PAGE[0] * img.shape[0] / img.shape[1]
        h = min(0.42, h_in / _PAGE[1])
        fig = self.need(h + 0.06)
        ax = fig.add_axes((_MARGIN, self.y - h, w, h))
        ax.imshow(img)
        ax.axis("off")
        self.y -= h + 0.006
        self.text(caption, size=7.5, width=125, gap=0.01)


def write_pdf(ds: Datasheet, out: Path, figures: dict[str, FigureFiles]) -> Path:
    """``out/datasheet.pdf``: title, then each section with its tables and figure."""
    path = out / "datasheet.pdf"
    meta = {"Title": ds.title, "Creator": "nseca"}
    with atomic_write(path, "wb") as fh, PdfPages(fh, metadata=meta) as pdf:
        pages = _Pages(pdf, ds.title)
        pages.text(ds.title, size=15, weight="bold", width=70, gap=0.01)
        pages.text(ds.subject, size=8.5, width=110, gap=0.012)
        for s in ds.sections:
            pages.text(s.title, size=12, weight="bold", width=80, gap=0.006)
            pages.text(s.text, size=8.5, width=110, gap=0.008)
            for t in s.tables:
                pages.table(t)
            fig = figures.get(s.key)
            if fig is not None:
                pages.image(Path(fig.files["png"]), fig.caption)
            pages.y -= 0.012
        pages.close()
    return path
