"""Shared figure plumbing: one way to save a figure as PNG + SVG with its data as CSV.

Every figure nseca writes is a :class:`FigureFiles`: the picture in two formats and the
numbers it shows beside it, each file written atomically (whole or not at all).

Inside ``with subject("BRA · mechanism k = …")`` every figure saved carries that line (what
was emulated on what: the muscle and the design) under its plot, and its CSV starts with
it as a ``#`` comment line, so a figure or its data taken out of the report still says
which muscle and which mechanism it shows.
"""

from __future__ import annotations

import contextlib
import contextvars
import csv
import io
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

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


def save_figure(
    fig: plt.Figure,
    directory: str | Path,
    stem: str,
    *,
    caption: str,
    paper_figure: str = "",
    data: Mapping[str, Sequence[float] | np.ndarray] | None = None,
    dpi: int = 120,
) -> FigureFiles:
    """Save ``fig`` as ``stem.png`` and ``stem.svg`` (and ``data`` as ``stem.csv``).

    Each file is written atomically; the figure is closed afterwards.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    files: dict[str, Path] = {}
    if current_subject():
        fig.text(0.5, 0.0, current_subject(), ha="center", va="top", fontsize=8,
                 color="0.3")
    try:
        for ext in ("png", "svg"):
            path = directory / f"{stem}.{ext}"
            with atomic_write(path, "wb") as fh:
                fig.savefig(fh, format=ext, dpi=dpi, bbox_inches="tight")
            files[ext] = path
    finally:
        plt.close(fig)
    if data is not None:
        files["csv"] = write_csv(directory / f"{stem}.csv", data)
    return FigureFiles(stem=stem, caption=caption, paper_figure=paper_figure, files=files)
