"""Shared figure plumbing: one way to save a figure as PNG + SVG with its data as CSV.

Every figure nseca writes is a :class:`FigureFiles`: the picture in two formats and the
numbers it shows beside it, each file written atomically (whole or not at all).

Inside ``with subject("BRA · mechanism k = …")`` every figure saved carries that line (what
was emulated on what: the muscle and the design) under its plot, and its CSV starts with
it as a ``#`` comment line, so a figure or its data taken out of the report still says
which muscle and which mechanism it shows.

**One style** (issue 15): every figure is drawn inside :func:`style` (the rc settings of
:data:`STYLE`: fonts, line widths, grid, no top/right spines) on a
:func:`new_figure` of the page's width (:data:`WIDTH` inches at :data:`DPI`, about
1080 px: the report shows figures at max-width 100 % of ~1100 px, so at their own size).
Each role has one colour, in every figure (:data:`COLORS`): the ``paper`` and the
``improved`` controller, the reference the actuator renders (the muscle, the Hill
model), the command, a number the paper reports (:func:`paper_hline`,
:func:`paper_point`: purple, dashed or a star, labelled "paper: …") and a physical bound
of the hardware profile (:func:`bound_vline`: green, dash-dot). Legends sit outside the
axes (:func:`legend_right`, :func:`legend_below`) and every axis is labelled
"quantity [unit]" (``[-]`` for a dimensionless one); :func:`figure_problems` checks both
on a drawn figure, and inside ``with watch() as seen`` :func:`save_figure` records each
saved figure's problems (the tests run it over every figure the report makes).
"""

from __future__ import annotations

import contextlib
import contextvars
import csv
import functools
import io
import re
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ParamSpec, TypeVar

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.category import StrCategoryFormatter
from matplotlib.figure import Figure
from matplotlib.legend import Legend
from matplotlib.ticker import FixedFormatter
from matplotlib.transforms import Bbox

from nseca.io.atomic import atomic_write


@dataclass(frozen=True)
class FigureFiles:
    """The files of one saved figure.

    Attributes
    ----------
    stem:
        Base name shared by the files.
    caption:
        What the figure shows, naming the paper figure it answers.
    paper_figure:
        The paper's figure label (e.g. ``"Fig. 2"``), empty when it answers none.
    files:
        Mapping of extension (``"png"``, ``"svg"``, ``"csv"``) to path.
    """

    stem: str
    caption: str
    paper_figure: str = ""
    files: dict[str, Path] = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {
            "stem": self.stem,
            "caption": self.caption,
            "paper_figure": self.paper_figure,
            "files": {k: str(v) for k, v in self.files.items()},
        }


_SUBJECT: contextvars.ContextVar[str] = contextvars.ContextVar("nseca_figure_subject",
                                                              default="")


@contextlib.contextmanager
def subject(text: str) -> Iterator[None]:
    """Label every figure saved inside the block with ``text`` (module docstring)."""
    token = _SUBJECT.set(" ".join(str(text).split()))
    try:
        yield
    finally:
        _SUBJECT.reset(token)


def current_subject() -> str:
    """The label of the enclosing :func:`subject` block ("" outside one)."""
    return _SUBJECT.get()


# --- the one style ---------------------------------------------------------------------

#: Width of every figure [in] and the PNG's resolution [dpi]: 9 in × 120 dpi ≈ 1080 px,
#: the width of the report's page (figures shown at max-width 100 % of ~1100 px).
WIDTH = 9.0
DPI = 120

#: The rc settings every figure is drawn with (:func:`style`).
STYLE: dict[str, Any] = {
    "font.size": 9.0,
    "axes.titlesize": 9.5,
    "axes.labelsize": 9.0,
    "xtick.labelsize": 8.5,
    "ytick.labelsize": 8.5,
    "legend.fontsize": 8.0,
    "legend.frameon": False,
    "legend.handlelength": 2.4,
    "figure.titlesize": 10.5,
    "lines.linewidth": 1.3,
    "lines.markersize": 5.0,
    "axes.linewidth": 0.8,
    "axes.grid": True,
    "grid.color": "0.88",
    "grid.linewidth": 0.6,
    "axes.axisbelow": True,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "axes.titlelocation": "left",
    "figure.dpi": DPI,
    "savefig.dpi": DPI,
}

#: One colour per role, the same in every figure.
COLORS: dict[str, str] = {
    "paper": "#1f6fb4",        # the `paper` controller's run
    "improved": "#e0700b",     # the `improved` controller's run
    "reference": "#c62828",    # what the actuator renders: the muscle, the Hill model
    "command": "#000000",      # the force command
    "paper_value": "#7b2cbf",  # a number the paper reports
    "bound": "#2e7d32",        # a physical bound of the hardware profile
    "measured": "#00838f",     # a measurement no controller made (the passive test)
    "goal": "#b8860b",         # a goal nseca sets itself (issue 13), not the paper's
    "secondary": "#7f7f7f",    # estimates, fits, other series
}

#: How a paper value and a physical bound are drawn (with :data:`COLORS`).
PAPER_LINE: dict[str, Any] = {"color": COLORS["paper_value"], "ls": (0, (5, 2)), "lw": 1.4}
PAPER_MARK: dict[str, Any] = {"color": COLORS["paper_value"], "marker": "*", "ms": 13,
                              "mec": "white", "mew": 0.6, "ls": "none", "zorder": 6}
BOUND_LINE: dict[str, Any] = {"color": COLORS["bound"], "ls": "-.", "lw": 1.3}

#: The Hill model's forces, drawn alike wherever they appear (Fig. 2, Fig. 15): the total
#: solid, the active part dashed, the passive part dotted, all in the reference colour.
HILL: dict[str, dict[str, Any]] = {
    "total": {"color": COLORS["reference"], "ls": "-", "lw": 1.8},
    "active": {"color": COLORS["reference"], "ls": (0, (5, 2)), "lw": 1.1},
    "passive": {"color": COLORS["reference"], "ls": (0, (1, 1.5)), "lw": 1.5},
}


def controller_color(controller: str | None) -> str:
    """The colour of a controller's run (:data:`COLORS`; ``secondary`` for another)."""
    return COLORS[controller] if controller in ("paper", "improved") else COLORS["secondary"]


def style() -> contextlib.AbstractContextManager[Any]:
    """The rc context of :data:`STYLE` (draw and save a figure inside it)."""
    return matplotlib.rc_context(STYLE)


P = ParamSpec("P")
R = TypeVar("R")


def styled(fn: Callable[P, R]) -> Callable[P, R]:
    """Decorator: run a figure function inside :func:`style` (every ``fig_*`` function)."""

    @functools.wraps(fn)
    def wrapper(*args: P.args, **kwargs: P.kwargs) -> R:
        with style():
            return fn(*args, **kwargs)

    return wrapper


def new_figure(nrows: int = 1, ncols: int = 1, *, height: float = 4.0,
               width: float = WIDTH, **subplots: Any) -> tuple[Figure, Any]:
    """A figure of the page's width (:data:`WIDTH`) with constrained layout and an Agg
    canvas (no pyplot state), and its axes (``Figure.subplots(nrows, ncols, **subplots)``:
    one Axes, or an array). Call it inside :func:`style` (a :func:`styled` function)."""
    fig = Figure(figsize=(width, height), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.subplots(nrows, ncols, **subplots)


def new_mosaic(layout: Sequence[Sequence[str]], *, height: float = 4.0,
               width: float = WIDTH, **mosaic: Any) -> tuple[Figure, dict[str, Axes]]:
    """:func:`new_figure` with named axes laid out as ``layout``
    (``Figure.subplot_mosaic(layout, **mosaic)``)."""
    fig = Figure(figsize=(width, height), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig, fig.subplot_mosaic([list(row) for row in layout], **mosaic)


def legend_right(ax: Axes, **kw: Any) -> Legend:
    """``ax``'s legend outside the axes, to the right of its top corner."""
    return ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, **kw)


def legend_below(fig: Figure, handles: Sequence[Any] | None = None,
                 labels: Sequence[str] | None = None, *, ncol: int = 3, **kw: Any) -> Legend:
    """One legend for the whole figure, below the canvas (every axes' labelled artists,
    the first of each label, unless ``handles`` and ``labels`` are given). It is placed in
    figure coordinates under the figure's bottom edge (the saved picture's tight box takes
    it in, and :func:`save_figure` puts the subject line under it): the constrained
    layout's "outside lower" legend would sit where the subject line goes."""
    if handles is None or labels is None:
        seen: dict[str, Any] = {}
        for ax in fig.axes:
            for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
                seen.setdefault(lab, h)
        handles, labels = list(seen.values()), list(seen)
    return fig.legend(list(handles), list(labels), loc="upper center",
                      bbox_to_anchor=(0.5, 0.0), bbox_transform=fig.transFigure, ncol=ncol,
                      **kw)


def _paper_label(label: str | None) -> str:
    """``paper: <label>``, or no legend entry for ``None`` (a second line of a band)."""
    return "_nolegend_" if label is None else f"paper: {label}"


def paper_hline(ax: Axes, y: float, label: str | None, **kw: Any) -> Any:
    """A number the paper reports as a horizontal line, labelled ``paper: <label>``
    (``None``: no legend entry)."""
    return ax.axhline(y, label=_paper_label(label), **{**PAPER_LINE, **kw})


def paper_vline(ax: Axes, x: float, label: str | None, **kw: Any) -> Any:
    """A number the paper reports as a vertical line, labelled ``paper: <label>``
    (``None``: no legend entry)."""
    return ax.axvline(x, label=_paper_label(label), **{**PAPER_LINE, **kw})


def paper_point(ax: Axes, x: float, y: float, label: str, **kw: Any) -> Any:
    """A point the paper reports as a star, labelled ``paper: <label>``."""
    (line,) = ax.plot([x], [y], label=f"paper: {label}", **{**PAPER_MARK, **kw})
    return line


def bound_vline(ax: Axes, x: float, label: str, **kw: Any) -> Any:
    """A physical bound of the hardware profile as a vertical line."""
    return ax.axvline(x, label=label, **{**BOUND_LINE, **kw})


def bound_hline(ax: Axes, y: float, label: str, **kw: Any) -> Any:
    """A physical bound of the hardware profile as a horizontal line."""
    return ax.axhline(y, label=label, **{**BOUND_LINE, **kw})


#: Unit suffixes of metric keys (``settling_time_s``) and the unit each stands for.
_SUFFIXES = {"_n": "N", "_s": "s", "_pct": "%", "_hz": "Hz", "_db": "dB", "_m": "m",
             "_deg": "°", "_m_s": "m/s", "_n_s": "N/s"}


#: Words of metric keys written as acronyms in a label.
_ACRONYMS = {"rmse": "RMSE", "rms": "RMS", "p95": "p95"}


def declared_label(key: str) -> str | None:
    """The declared label (:attr:`~nseca.sim.experiments.spec.Metric.label`) of an
    ``experiment.metric`` key of the experiment registry; None for any other key."""
    from nseca.sim.experiments.registry import REGISTRY

    experiment, _, metric = key.partition(".")
    if not metric or experiment not in REGISTRY.names:
        return None
    try:
        return REGISTRY[experiment].metric(metric).label
    except KeyError:
        return None


def quantity_label(metric: str, unit: str = "") -> str:
    """An axis label "quantity [unit]" for a metric key: ``experiment.`` prefix and unit
    suffix dropped, underscores as spaces (``step.settling_time_s``, ``s`` → "settling
    time [s]"); ``[-]`` for a dimensionless one. ``|key|`` (a magnitude) keeps its bars."""
    bars = metric.startswith("|") and metric.endswith("|")
    declared = declared_label(metric.strip("|"))
    if declared is not None:
        return f"{f'|{declared}|' if bars else declared} [{unit or '-'}]"
    name = metric.strip("|").rsplit(".", 1)[-1]
    for suffix in sorted(_SUFFIXES, key=len, reverse=True):
        if name.endswith(suffix) and len(name) > len(suffix):
            name = name[: -len(suffix)]
            break
    words = name.replace("_pct_of_", "_of_the_").split("_")
    name = " ".join(_ACRONYMS.get(w, w) for w in words)
    return f"{f'|{name}|' if bars else name} [{unit or '-'}]"


# --- checks of a drawn figure ------------------------------------------------------------

#: An axis label naming a quantity, then its unit in brackets: "tension [N]", "gain [dB]",
#: "k1 [-]" (a remark may follow: "time [s] (motion played 2.5× slower)").
UNIT_LABEL = re.compile(r"^\s*[^\s\[][^\[]*\[[^\[\]]+\]")

#: Display-space spacing [px] of the points along a drawn segment (so a legend over the
#: middle of a long straight segment is found, not only one over its ends).
_STEP_PX = 2.0


def _segment_points(xy: np.ndarray, joined: bool) -> np.ndarray:
    """``xy`` (display coordinates, NaN where the line breaks), and along each drawn
    segment points every :data:`_STEP_PX` pixels when ``joined``."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    finite = np.all(np.isfinite(xy), axis=1)
    if not joined or len(xy) < 2:
        return xy[finite]
    parts = [xy[finite]]
    a, b = xy[:-1], xy[1:]
    ok = finite[:-1] & finite[1:]
    a, b = a[ok], b[ok]
    n = np.ceil(np.hypot(*(b - a).T) / _STEP_PX).astype(int)
    for k in np.flatnonzero(n > 1):
        s = np.linspace(0.0, 1.0, min(int(n[k]), 5000) + 1)[1:-1, None]
        parts.append(a[k] + s * (b[k] - a[k]))
    return np.concatenate(parts)


def _box_points(e: Bbox) -> np.ndarray:
    """A box's corners, edge midpoints and centre (a text's window extent)."""
    xs, ys = (e.x0, (e.x0 + e.x1) / 2, e.x1), (e.y0, (e.y0 + e.y1) / 2, e.y1)
    return np.array([(x, y) for x in xs for y in ys])


def _artist_points(ax: Axes) -> list[tuple[str, np.ndarray]]:
    """Display-space points of what ``ax`` draws: its lines (their segments sampled), the
    offsets and segments of its collections, the corners and centres of its bars, the
    boxes of its texts; only those inside the axes (where they are visible)."""
    out: list[tuple[str, np.ndarray]] = []
    for line in ax.lines:
        if not line.get_visible():
            continue
        xy = line.get_transform().transform(np.asarray(line.get_xydata(), dtype=float))
        joined = line.get_linestyle() not in ("None", "none", "", " ")
        out.append((f"line {line.get_label()!r}", _segment_points(xy, joined)))
    for coll in ax.collections:
        if not coll.get_visible():
            continue
        pts = []
        offsets = np.asarray(coll.get_offsets(), dtype=float).reshape(-1, 2)
        if len(offsets) and hasattr(coll, "get_sizes") and len(coll.get_sizes()):
            pts.append(coll.get_offset_transform().transform(offsets))
        for seg in getattr(coll, "get_segments", lambda: [])():
            pts.append(_segment_points(coll.get_transform().transform(seg), True))
        if pts:
            out.append((f"collection {coll.get_label()!r}", np.concatenate(pts)))
    for container in ax.containers:
        for patch in getattr(container, "patches", ()) or ():
            if patch is None or not patch.get_visible():
                continue
            e = patch.get_window_extent()
            xs, ys = np.linspace(e.x0, e.x1, 9), np.linspace(e.y0, e.y1, 9)
            out.append(("bar", np.array([(x, y) for x in xs for y in ys])))
    for text in ax.texts:
        if text.get_visible() and text.get_text().strip():
            out.append((f"text {text.get_text()!r}", _box_points(text.get_window_extent())))
    box = ax.bbox
    kept = []
    for name, p in out:
        p = p[np.all(np.isfinite(p), axis=1)] if len(p) else p.reshape(0, 2)
        inside = ((p[:, 0] >= box.x0 - 0.5) & (p[:, 0] <= box.x1 + 0.5)
                  & (p[:, 1] >= box.y0 - 0.5) & (p[:, 1] <= box.y1 + 0.5))
        kept.append((name, p[inside]))
    return kept


def legends_of(fig: Figure) -> list[Legend]:
    """Every legend of ``fig``: the axes' and the figure's."""
    found = [ax.get_legend() for ax in fig.axes]
    return [leg for leg in [*found, *fig.legends] if leg is not None and leg.get_visible()]


def legend_overlaps(fig: Figure) -> list[str]:
    """Where a legend of ``fig`` covers what it plots: one line per (legend, artist) with
    the number of the artist's display points inside the legend's window extent (line
    points with their segments sampled every 2 px, scatter points, bars, texts; only
    points inside their axes; and the figure's own texts, e.g. the subject line). Draws the
    figure first. Empty: every legend is clear."""
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    problems = []
    texts = [(f"figure text {t.get_text()!r}", _box_points(t.get_window_extent(renderer)))
             for t in fig.texts if t.get_visible() and t.get_text().strip()]
    for leg in legends_of(fig):
        box: Bbox = leg.get_window_extent(renderer)
        for k, ax in [*enumerate(fig.axes), (-1, None)]:
            for name, p in (_artist_points(ax) if ax is not None else texts):
                n = int(np.count_nonzero((p[:, 0] > box.x0) & (p[:, 0] < box.x1)
                                         & (p[:, 1] > box.y0) & (p[:, 1] < box.y1)))
                if n:
                    title = _title(ax) if ax is not None else "the figure"
                    problems.append(f"legend {[t.get_text() for t in leg.get_texts()][:2]}… "
                                    f"covers {n} points of {name} in axes {k} ({title!r})")
    return problems


def _title(ax: Axes) -> str:
    """What names ``ax`` in a problem: its title (any location), else its y label."""
    return (ax.get_title("left") or ax.get_title() or ax.get_title("right")
            or ax.get_ylabel())


def _number(text: str) -> bool:
    """Whether a tick label reads as a number (mathtext, e.g. a log axis's 10^0, does)."""
    text = text.strip().replace("\N{MINUS SIGN}", "-")
    if text.startswith("$") or not text:
        return True
    try:
        float(text)
    except ValueError:
        return False
    return True


def _categorical(axis: Any) -> bool:
    """Whether ``axis`` names categories (its tick labels are words, not numbers)."""
    if isinstance(axis.get_major_formatter(), (FixedFormatter, StrCategoryFormatter)):
        return True
    return any(t.get_visible() and not _number(t.get_text()) for t in axis.get_ticklabels())


def axis_label_problems(fig: Figure) -> list[str]:
    """Axes of ``fig`` whose axis has no label with a unit in brackets
    (:data:`UNIT_LABEL`). An axis whose tick labels are hidden (the upper panels of a
    shared x-axis, a twin's x-axis) needs none, nor does a categorical one (its ticks name
    the categories, e.g. the controllers: no quantity, no unit). Draws the figure first."""
    fig.canvas.draw()
    problems = []
    for k, ax in enumerate(fig.axes):
        if not (ax.get_visible() and ax.axison):
            continue
        for which, axis in (("x", ax.xaxis), ("y", ax.yaxis)):
            ticks = axis.get_ticklabels(which="both")
            if not axis.get_visible() or not any(t.get_visible() and t.get_text()
                                                 for t in ticks):
                continue
            label = axis.get_label_text().strip()
            where = f"axes {k} ({_title(ax)!r}) {which}-axis"
            if not _categorical(axis) and not UNIT_LABEL.match(label):
                problems.append(f"{where}: label {label!r} has no unit in brackets")
    return problems


def figure_problems(fig: Figure) -> list[str]:
    """Everything :func:`legend_overlaps` and :func:`axis_label_problems` find."""
    return legend_overlaps(fig) + axis_label_problems(fig)


@dataclass
class Seen:
    """A figure saved inside :func:`watch`: its files and what :func:`figure_problems`
    found on it (checked as saved), its legends' texts and its axis labels."""

    files: FigureFiles
    problems: list[str]
    legend_texts: list[str]
    axis_labels: list[str]


_WATCH: contextvars.ContextVar[list[Seen] | None] = contextvars.ContextVar(
    "nseca_figure_watch", default=None)


@contextlib.contextmanager
def watch() -> Iterator[list[Seen]]:
    """Inside the block, every figure :func:`save_figure` saves is checked (in this
    process) and recorded in the list yielded, a :class:`Seen` each."""
    seen: list[Seen] = []
    token = _WATCH.set(seen)
    try:
        yield seen
    finally:
        _WATCH.reset(token)


def write_csv(path: str | Path, columns: Mapping[str, Sequence[float] | np.ndarray]) -> Path:
    """Write equal-length columns to ``path`` as CSV (repr precision), atomically.

    Columns of different lengths are padded with empty cells. Inside a :func:`subject`
    block the first line is ``# <subject>``.
    """
    names = list(columns)
    arrays = [np.asarray(columns[n]).ravel() for n in names]
    n = max((a.size for a in arrays), default=0)
    buf = io.StringIO()
    if current_subject():
        buf.write(f"# {current_subject()}\n")
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(names)
    for i in range(n):
        writer.writerow([repr(float(a[i])) if i < a.size else "" for a in arrays])
    with atomic_write(path) as fh:
        fh.write(buf.getvalue())
    return Path(path)


def _below_legends(fig: Figure) -> float:
    """The figure-fraction height just under the figure and its figure legends (those of
    :func:`legend_below` hang under the canvas): where the subject line goes."""
    fig.canvas.draw()
    height = fig.bbox.height
    bottom = min([0.0, *(leg.get_window_extent().y0 / height for leg in fig.legends)])
    return bottom - (2.0 / height if bottom < 0.0 else 0.0)


def save_figure(
    fig: Figure,
    directory: str | Path,
    stem: str,
    *,
    caption: str,
    paper_figure: str = "",
    data: Mapping[str, Sequence[float] | np.ndarray] | None = None,
    dpi: int = DPI,
) -> FigureFiles:
    """Save ``fig`` as ``stem.png`` and ``stem.svg`` (and ``data`` as ``stem.csv``), in
    :func:`style`. Inside :func:`watch` the figure is checked first
    (:func:`figure_problems`).

    Each file is written atomically; the figure is closed afterwards.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    files: dict[str, Path] = {}
    watching = _WATCH.get()
    try:
        with style():
            if current_subject():
                fig.text(0.5, _below_legends(fig), current_subject(), ha="center", va="top",
                         fontsize=7.5, color="0.35")
            checked = None
            if watching is not None:
                checked = (figure_problems(fig),
                           [t.get_text() for leg in legends_of(fig) for t in leg.get_texts()],
                           [a.get_label_text() for ax in fig.axes
                            for a in (ax.xaxis, ax.yaxis)])
            for ext in ("png", "svg"):
                path = directory / f"{stem}.{ext}"
                with atomic_write(path, "wb") as fh:
                    fig.savefig(fh, format=ext, dpi=dpi, bbox_inches="tight",
                                pad_inches=0.06)
                files[ext] = path
    finally:
        plt.close(fig)
    if data is not None:
        files["csv"] = write_csv(directory / f"{stem}.csv", data)
    saved = FigureFiles(stem=stem, caption=caption, paper_figure=paper_figure, files=files)
    if watching is not None and checked is not None:
        watching.append(Seen(saved, *checked))
    return saved
