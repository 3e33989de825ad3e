"""How an experiment declares itself to the registry (:mod:`nseca.sim.experiments.registry`).

Each experiment module ends with one :class:`Experiment`, ``EXPERIMENT``, that says once
everything the rest of nseca needs to know about it: its name, title and runner, the
type of its result, its metrics (:class:`Metric`: name, unit, meaning), where in the
paper it belongs (:class:`PaperRef`), its rows of the paper-versus-nseca comparison
table (:class:`Row`, with the physical :class:`Bound` a row is measured against), the
extra runs a report shows beside it (:class:`Variant`) and the notes that explain its
numbers, built from the run's own values. The registry, ``run_experiment``, the command
line, the comparison table and the report all read these declarations; none keeps its
own list of experiment names.

This module imports nothing of nseca: the experiment modules import it, the registry
imports them.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field, replace
from typing import Any

#: The notes of one run of an experiment: ``{run: result.to_dict()}`` → sentences. The
#: runs are keyed by controller (``"paper"``, ``"improved"``), by the experiment's name
#: when one run serves both controllers, and by :attr:`Variant.key`; a note whose run is
#: missing is left out.
Notes = Callable[[Mapping[str, Mapping[str, Any]]], list[str]]


def no_notes(runs: Mapping[str, Mapping[str, Any]]) -> list[str]:
    """The notes of an experiment that needs none."""
    return []


#: What :attr:`Metric.better` may be: smaller is better, larger is better, nearer zero is
#: better (a signed error), or no ranking (a value, not a quality).
SENSES = ("lower", "higher", "zero", "none")


#: Unit suffixes of metric keys, longest first: what :func:`default_label` drops.
_UNIT_SUFFIXES = ("_rad_s", "_m_s", "_n_s", "_pct", "_hz", "_db", "_n", "_s", "_m")


def default_label(name: str) -> str:
    """A readable label from a metric key when none is declared: the unit suffix dropped,
    underscores as spaces, the first letter capitalized (``"max_error_n"`` → ``"Max
    error"``)."""
    base = name
    for suffix in _UNIT_SUFFIXES:
        if base.endswith(suffix) and len(base) > len(suffix):
            base = base[: -len(suffix)]
            break
    text = base.replace("_", " ").strip()
    return text[:1].upper() + text[1:]


@dataclass(frozen=True)
class Metric:
    """One number of an experiment's ``metrics``: its key, unit (SI symbol; ``""`` for a
    dimensionless number or a flag), what it means, and which way it is better
    (:data:`SENSES`): what an ensemble's ``p95`` and ``worst`` mean for it
    (:mod:`nseca.sim.ensemble`).

    ``label`` is the short human name the report's tables show (within the experiment:
    "Settling time (2 % band)"); without one it is derived from the key
    (:func:`default_label`)."""

    name: str
    unit: str
    meaning: str
    better: str = "lower"
    label: str = ""

    def __post_init__(self) -> None:
        if self.better not in SENSES:
            raise ValueError(f"metric {self.name}: better={self.better!r}, not one of {SENSES}")
        if not self.label:
            object.__setattr__(self, "label", default_label(self.name))


def values(*metrics: Metric) -> tuple[Metric, ...]:
    """``metrics`` declared as values, not qualities (``better="none"``: identified
    constants, physical bounds), for an ``Experiment``'s ``metrics``."""
    return tuple(replace(m, better="none") for m in metrics)


@dataclass(frozen=True)
class Bound:
    """A physical bound a table row is compared with: its name in the table and its value,
    read from the ``limits`` experiment's result (a
    :class:`~nseca.sim.experiments.limits.LimitsResult`)."""

    name: str
    of: Callable[[Any], float]


@dataclass(frozen=True)
class Row:
    """One row of the comparison table (:mod:`nseca.sim.experiments.table`): the metric,
    the paper's reported value (``None`` where the paper gives none) and the bound.

    ``controllers=False`` marks a row whose value is the bound itself (the ``limits``
    rows): it shows no controller's value.
    """

    metric: str
    paper: float | None = None
    bound: Bound | None = None
    controllers: bool = True


@dataclass(frozen=True)
class Variant:
    """A further run of an experiment that the report shows beside the standard ones (for
    ``contraction``: the virtual muscle told the planned length, or with Eq. 18 alone).

    ``run(setup)`` returns the variant's result; the report keeps its metrics ``keep``
    under ``key`` and, with ``row``, adds the first of them as a table row labelled
    ``label`` in the ``controller`` column.
    """

    key: str
    label: str
    controller: str
    run: Callable[[Any], Any]
    keep: tuple[str, ...] = ("rmse_n", "max_error_n")
    row: bool = True


@dataclass(frozen=True)
class PaperRef:
    """Where an experiment belongs in the paper: ``section`` (sections and equations) and
    either the ``figure`` it reproduces or, when it has no figure, what it ``answers``;
    ``summary``: what the paper did there and what it found, in one to three sentences
    (the report's "What the paper did and found")."""

    section: str
    figure: str | None = None
    answers: str | None = None
    summary: str = ""

    def __post_init__(self) -> None:
        if (self.figure is None) == (self.answers is None):
            raise ValueError(f"PaperRef({self.section!r}): give a figure or what it answers")

    @property
    def ref(self) -> str:
        """Section and figure, as the report's stage heading and the table show them."""
        return self.section if self.figure is None else f"{self.section}, {self.figure}"

    @property
    def label(self) -> str:
        """The figure label of a figure caption: ``"Fig. 11"``, or what it answers."""
        return self.figure if self.figure is not None else f"{self.answers} (no paper figure)"

    @property
    def short(self) -> str:
        """The shortest reference, for a table cell's link: the figure, else the first
        section (``"Fig. 11"``, ``"§6"``)."""
        if self.figure is not None:
            return self.figure
        return self.section.split(" (")[0].split(",")[0].strip()


@dataclass(frozen=True, eq=False)
class Experiment:
    """One experiment as the registry holds it (module docstring).

    ``runner(setup, controller, **options)`` runs it (``runner(setup, **options)`` when
    ``controlled`` is false: one run serves both controllers); its result is a
    ``result`` with ``metrics`` (keys :attr:`metrics`) and ``to_dict()``.
    ``virtual_muscle``: it renders a muscle (the emulation experiments);
    ``activation``: its runner takes an activation profile (``activation=``).
    Entries compare by identity: each is declared once.
    """

    name: str
    title: str
    runner: Callable[..., Any]
    result: type
    paper: PaperRef
    metrics: tuple[Metric, ...]
    rows: tuple[Row, ...] = ()
    controlled: bool = True
    virtual_muscle: bool = False
    activation: bool = False
    variants: tuple[Variant, ...] = ()
    notes: Notes = field(default=no_notes)

    def __post_init__(self) -> None:
        names = [m.name for m in self.metrics]
        if len(set(names)) != len(names):
            raise ValueError(f"experiment {self.name}: a metric is declared twice")
        for r in self.rows:
            self.metric(r.metric)
        for v in self.variants:
            for k in v.keep:
                self.metric(k)

    def metric(self, name: str) -> Metric:
        """The declared metric ``name`` (:class:`KeyError` if it is not declared)."""
        for m in self.metrics:
            if m.name == name:
                return m
        raise KeyError(f"experiment {self.name} declares no metric {name!r}")

    @property
    def metric_names(self) -> tuple[str, ...]:
        return tuple(m.name for m in self.metrics)

    def run(self, setup: Any = None, controller: str = "paper", **options: Any) -> Any:
        """Run the experiment on ``setup`` (default: the default setup) for ``controller``
        (ignored when one run serves both)."""
        if self.controlled:
            return self.runner(setup, controller, **options)
        return self.runner(setup, **options)
