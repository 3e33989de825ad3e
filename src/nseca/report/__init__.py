"""nseca.report layer (see docs/architecture.md, "nseca.report").

``nseca.report.figures_for(result, directory)`` draws an experiment's result (the report's
figure registry, :mod:`nseca.report.experiment_figures`); it is loaded on first use, so
importing a part of the report does not load every experiment.
"""

from __future__ import annotations

from typing import Any

_LAZY = ("figures_for", "write_experiment_figure")


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        from nseca.report import experiment_figures

        return getattr(experiment_figures, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
