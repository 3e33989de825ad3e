"""The paper's experiments on the imperfect plant, one module each: ``limits``,
``friction`` (Fig. 9–10), ``step`` (Fig. 11), ``sine`` (Fig. 12), ``bode``, ``passive``
(Fig. 13); the virtual-muscle experiments ``contraction`` (Fig. 14–15), ``isometric`` and
``quick-release`` (§6's future work). Each declares itself once (:mod:`.spec`) and
:mod:`.registry` lists them: :data:`REGISTRY`, :data:`EXPERIMENTS` (the names) and
:func:`run_experiment` come from there. Beside them: the shared setup (:mod:`.setup`),
the friction identification and its cache (:mod:`.identification`), metrics
(:mod:`.metrics`), the comparison table (:mod:`.table`) and fault injection
(:mod:`.faults`)."""

from __future__ import annotations

from nseca.sim.experiments.registry import REGISTRY, run_experiment

#: The experiments' names, in the paper's order (:data:`REGISTRY`).
EXPERIMENTS: tuple[str, ...] = REGISTRY.names

__all__ = ["EXPERIMENTS", "REGISTRY", "run_experiment"]
