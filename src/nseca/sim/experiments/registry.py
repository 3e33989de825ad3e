"""The registry of the paper's experiments: the one place that lists them.

Each experiment module declares itself once, at its end, as an
:class:`~nseca.sim.experiments.spec.Experiment` named ``EXPERIMENT`` (name, title,
runner, result type, metrics with units and meanings, paper reference, comparison-table
rows, report variants, notes). :data:`REGISTRY` holds them in the paper's order, the
order of ``nseca reproduce``'s report.

Everything that needs to know the experiments reads :data:`REGISTRY`:
``nseca.sim.experiments.run_experiment`` and ``EXPERIMENTS``, the comparison table
(:mod:`nseca.sim.experiments.table`), ``nseca experiment`` (its choices and help), the
report's stages and figures (:mod:`nseca.report.stages`,
:mod:`nseca.report.experiment_figures`, keyed by these entries). See
docs/architecture.md, "Experiment registry".
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from typing import Any

from nseca.errors import ParameterError
from nseca.sim.experiments import (
    bode,
    contraction,
    friction,
    identify_rig,
    isometric,
    limits,
    passive,
    quick_release,
    sine,
    step,
)
from nseca.sim.experiments.spec import Experiment


class Registry:
    """Experiments by name, in a fixed order; iterating gives the entries."""

    def __init__(self, experiments: Iterable[Experiment]) -> None:
        self._entries = tuple(experiments)
        self._by_name = {e.name: e for e in self._entries}
        if len(self._by_name) != len(self._entries):
            raise ValueError("two experiments share a name")

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(self._by_name)

    def __iter__(self) -> Iterator[Experiment]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._by_name

    def __getitem__(self, name: str) -> Experiment:
        """The experiment ``name``; a :class:`~nseca.errors.ParameterError` naming the
        choices if there is none."""
        try:
            return self._by_name[name]
        except (KeyError, TypeError):
            raise ParameterError("experiment", name, f"one of {', '.join(self.names)}") from None

    def for_result(self, result: Any) -> Experiment:
        """The experiment whose runner returns ``result``'s type."""
        for e in self._entries:
            if isinstance(result, e.result):
                return e
        raise TypeError(f"{type(result).__name__} is not the result of a registered experiment")

    def run(self, name: str, setup: Any = None, controller: str = "paper", **options: Any
            ) -> Any:
        """Run experiment ``name`` (:meth:`Experiment.run`)."""
        return self[name].run(setup, controller, **options)


#: The experiments, in the paper's order (§3–§6).
REGISTRY = Registry((limits.EXPERIMENT, friction.EXPERIMENT, step.EXPERIMENT, sine.EXPERIMENT,
                     bode.EXPERIMENT, passive.EXPERIMENT, contraction.EXPERIMENT,
                     isometric.EXPERIMENT, quick_release.EXPERIMENT))


#: Rig protocols: what a user runs on the real rig to learn its constants, not one of the
#: paper's figures. ``nseca experiment NAME`` runs them; the report, the comparison table
#: and ``nseca reproduce`` (which read :data:`REGISTRY`) do not.
PROTOCOLS = Registry((identify_rig.PROTOCOL,))


def run_experiment(name: str, setup: Any = None, controller: str = "paper", **kw: Any) -> Any:
    """Run experiment ``name`` (one of ``REGISTRY.names``) and return its result."""
    return REGISTRY.run(name, setup, controller, **kw)
