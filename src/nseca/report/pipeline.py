"""The reproduction pipeline: named stages run in order, each isolated from the others.

A stage is a function ``stage(ctx, outdir) -> StageOutput``. It may read what earlier
stages left in ``ctx.shared`` (the design, the identified friction fit, …) and put its own
results there. A stage that raises is recorded as failed with its error; the stages after
it still run, falling back to built-in defaults for whatever the failed stage would have
provided. A stage that has nothing to do (``nseca reproduce --ensemble 0``) raises
:class:`StageSkipped` and is recorded as ``"skipped"``, with its reason as its note.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from nseca.report.figures import FigureFiles


class StageSkipped(Exception):  # noqa: N818 (a signal, not an error)
    """Raised by a stage that is not run this time; the message says why."""


@dataclass(frozen=True)
class KeyNumber:
    """One row of a stage's key-number table: a human ``label``, one value per value
    column of its :class:`KeyTable` (a number, a text such as ``"≥ 50"``, or None), the
    ``unit`` and the reference value (the paper's, or a goal: a number, a text such as
    ``"≤ 0.5"``, or None)."""

    label: str
    values: tuple[Any, ...]
    unit: str = ""
    reference: Any = None

    def to_dict(self) -> dict[str, Any]:
        return {"label": self.label, "values": list(self.values), "unit": self.unit,
                "reference": self.reference}


@dataclass(frozen=True)
class KeyTable:
    """A stage's key numbers, the short table its report section shows: the headers of
    the value ``columns`` (``("nseca",)``, or one per controller), the ``reference``
    column's header (the paper's value, or the goal) and a one-line ``legend`` under it."""

    columns: tuple[str, ...]
    rows: tuple[KeyNumber, ...]
    reference: str = "paper"
    legend: str = ""

    def __post_init__(self) -> None:
        for r in self.rows:
            if len(r.values) != len(self.columns):
                raise ValueError(f"key number {r.label!r}: {len(r.values)} values for "
                                 f"{len(self.columns)} columns")

    def to_dict(self) -> dict[str, Any]:
        return {"columns": list(self.columns), "reference": self.reference,
                "legend": self.legend, "rows": [r.to_dict() for r in self.rows]}


@dataclass
class StageOutput:
    """What a stage produced: metrics (JSON-able), figures, notes (what it did, each a
    sentence or two) and its key numbers."""

    metrics: dict[str, Any] = field(default_factory=dict)
    figures: list[FigureFiles] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    key_numbers: KeyTable | None = None
    #: other documents the stage wrote, as (label, path): linked from its section
    links: list[tuple[str, Path]] = field(default_factory=list)


@dataclass
class StageResult:
    """A stage's outcome as the report and ``summary.json`` show it."""

    name: str
    title: str
    paper_ref: str
    status: str
    seconds: float
    metrics: dict[str, Any] = field(default_factory=dict)
    figures: list[FigureFiles] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    error: str | None = None
    #: what the paper did and found there (:attr:`Stage.paper_summary`)
    paper_summary: str = ""
    key_numbers: KeyTable | None = None
    links: list[tuple[str, Path]] = field(default_factory=list)

    def to_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "title": self.title,
            "paper_ref": self.paper_ref,
            "paper_summary": self.paper_summary,
            "status": self.status,
            "seconds": self.seconds,
            "metrics": self.metrics,
            "figures": [f.to_dict() for f in self.figures],
            "notes": self.notes,
            "key_numbers": None if self.key_numbers is None else self.key_numbers.to_dict(),
            "links": [{"label": label, "path": str(path)} for label, path in self.links],
            "error": self.error,
        }


@dataclass
class Context:
    """Inputs of a reproduction run and what stages share with the ones after them."""

    muscle: str = "BIClong"
    osim: Path | None = None
    profile: Path | None = None
    seed: int = 0
    shared: dict[str, Any] = field(default_factory=dict)
    #: the design's force scale S, or "auto" (:func:`nseca.design.scale.auto_force_scale`)
    force_scale: float | str = 1.0
    #: drawn plants of the ``ensemble`` stage (0: the stage is skipped)
    ensemble: int = 16
    #: seed of the ensemble's plant draws (None: :attr:`seed`)
    ensemble_seed: int | None = None
    #: local processes a stage may use for its own batch runs (the ensemble's plants)
    workers: int = 2


@dataclass(frozen=True)
class Stage:
    """One step of the pipeline; ``paper_summary``: what the paper did and found in the
    part the stage answers (one to three sentences; the report section's first
    paragraph)."""

    name: str
    title: str
    paper_ref: str
    run: Callable[[Context, Path], StageOutput]
    paper_summary: str = ""


def run_stages(
    stages: Sequence[Stage],
    ctx: Context,
    outdir: Path,
    *,
    on_done: Callable[[StageResult], None] | None = None,
) -> list[StageResult]:
    """Run ``stages`` in order into ``outdir``; never lets a stage's exception escape."""
    results: list[StageResult] = []
    for stage in stages:
        t0 = time.perf_counter()
        try:
            out = stage.run(ctx, outdir)
            res = StageResult(
                stage.name, stage.title, stage.paper_ref, "ok",
                time.perf_counter() - t0, out.metrics, out.figures, out.notes,
                paper_summary=stage.paper_summary, key_numbers=out.key_numbers,
                links=list(out.links),
            )
        except StageSkipped as why:
            res = StageResult(stage.name, stage.title, stage.paper_ref, "skipped",
                              time.perf_counter() - t0, notes=[str(why)],
                              paper_summary=stage.paper_summary)
        except Exception as exc:  # a failed stage is reported, the others still run
            res = StageResult(
                stage.name, stage.title, stage.paper_ref, "failed",
                time.perf_counter() - t0,
                error=f"{type(exc).__name__}: {exc}",
                notes=[traceback.format_exc(limit=6)],
                paper_summary=stage.paper_summary,
            )
        results.append(res)
        if on_done is not None:
            on_done(res)
    return results
