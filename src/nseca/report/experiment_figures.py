"""The figures of the experiments: the report's registry, keyed by the experiment
registry's entries (:mod:`nseca.sim.experiments.registry`).

``sim`` declares the experiments and never imports ``report``; ``report`` says here which
plotting function draws each experiment's result (:data:`FIGURES`). A figure's paper
label comes from the experiment's declaration (``Fig. 11``, or what an experiment without
a figure answers). Use :func:`figures_for` for the figures of a result and
:func:`write_experiment_figure` to write them with the run logs and the result JSON.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import replace
from pathlib import Path
from types import MappingProxyType
from typing import Any

from nseca.io.atomic import atomic_write
from nseca.io.jsonout import dumps
from nseca.report import fig_control, fig_emulation
from nseca.report.figures import FigureFiles
from nseca.sim.experiments.registry import REGISTRY
from nseca.sim.experiments.spec import Experiment

#: ``plot(result, directory, stem=…) -> FigureFiles``.
PlotFunction = Callable[..., FigureFiles]

#: The plotting function of each experiment.
_BY_NAME: dict[str, PlotFunction] = {
    "limits": fig_control.plot_limits,
    "friction": fig_control.plot_friction,
    "step": fig_control.plot_step,
    "sine": fig_control.plot_sine,
    "bode": fig_control.plot_bode,
    "passive": fig_control.plot_passive,
    "contraction": fig_emulation.plot_contraction,
    "isometric": fig_emulation.plot_isometric,
    "quick-release": fig_emulation.plot_quick_release,
}
FIGURES: Mapping[Experiment, PlotFunction] = MappingProxyType(
    {REGISTRY[name]: plot for name, plot in _BY_NAME.items()})


def figure_function(experiment: Experiment) -> PlotFunction:
    """The plotting function registered for ``experiment``."""
    try:
        return FIGURES[experiment]
    except KeyError:
        raise KeyError(f"no figure is registered for experiment {experiment.name}") from None


def figures_for(result: Any, directory: str | Path, stem: str | None = None
                ) -> list[FigureFiles]:
    """The figures of an experiment's ``result``, saved into ``directory`` (PNG, SVG and
    CSV; ``stem``: the files' base name, default the plotting function's), each labelled
    with the paper figure its experiment declares."""
    entry = REGISTRY.for_result(result)
    plot = figure_function(entry)
    fig = plot(result, directory) if stem is None else plot(result, directory, stem)
    return [replace(fig, paper_figure=entry.paper.label)]


def write_experiment_figure(result: Any, directory: str | Path) -> list[Path]:
    """The figures, run logs (``STEM_log*.csv``) and result (``STEM.json``) of an
    experiment's ``result`` into ``directory``; ``STEM`` is ``NAME_CONTROLLER`` (``NAME``
    when one run serves both controllers)."""
    directory = Path(directory)
    name = REGISTRY.for_result(result).name
    ctl = getattr(result, "controller", None)
    stem = f"{name}_{ctl}" if ctl else name
    paths = [p for fig in figures_for(result, directory, stem) for p in fig.files.values()]
    for j, log in enumerate(getattr(result, "logs", ()) or ()):
        p = directory / f"{stem}_log{j}.csv"
        log.to_csv(p)
        paths.append(p)
    p = directory / f"{stem}.json"
    with atomic_write(p) as fh:
        fh.write(dumps(result))
    paths.append(p)
    return paths
