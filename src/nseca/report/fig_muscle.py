"""Paper Fig. 2: the force composition of a Hill-type muscle (F_CE, F_PE, total vs l_m/l_opt)."""

from __future__ import annotations

import os
from pathlib import Path

from nseca.io.atomic import atomic_write
from nseca.io.outguard import png_metadata
from nseca.muscle.composition import ForceComposition, force_composition
from nseca.muscle.model import Muscle
from nseca.report.figures import HILL, FigureFiles, legend_right, new_figure, save_figure, styled


def _composition(muscle: Muscle | ForceComposition, points: int) -> ForceComposition:
    if isinstance(muscle, ForceComposition):
        return muscle
    return force_composition(muscle, points=points)


@styled
def save_force_composition(muscle: Muscle | ForceComposition, directory: str | os.PathLike[str],
                           stem: str = "fig2_force_composition", *,
                           points: int = 261) -> FigureFiles:
    """Fig. 2 as PNG + SVG with its data as CSV in ``directory`` (for the report)."""
    comp = _composition(muscle, points)
    data = {"normalized_length": comp.normalized_length, "f_l": comp.force_length,
            "f_v": comp.force_velocity, "active_force_N": comp.active_force,
            "passive_force_N": comp.passive_force, "total_force_N": comp.total_force}
    return save_figure(_draw(comp), directory, stem, paper_figure="Fig. 2", data=data,
                       caption=f"{comp.muscle}'s force composition at activation "
                               f"{comp.activation:g} and v_n = {comp.normalized_velocity:g} "
                               "against the normalized fiber length: active F_CE (Eq. 3, "
                               "dashed), passive F_PE (Eq. 7 with Thelen's corrected Eq. 8, "
                               "dotted) and their sum (solid); grey vertical line: the "
                               "optimal fiber length (l_m/l_opt = 1).")


@styled
def plot_force_composition(muscle: Muscle | ForceComposition, path: str | os.PathLike[str], *,
                           points: int = 261, dpi: int = 150) -> Path:
    """Write the Fig. 2 plot of ``muscle`` (activation 1, v_n = −0.01) as a PNG at ``path``.

    Curves of the active force F_CE (Eq. 3), the passive force F_PE (Eq. 7, Thelen's
    corrected Eq. 8) and their sum, in N, over l_m/l_opt ∈ [0.5, 1.8]. A
    :class:`ForceComposition` can be passed instead of a muscle. Matplotlib's Agg canvas is
    used directly (no pyplot state); the file is written atomically. Returns the path.
    """
    fig = _draw(_composition(muscle, points))
    target = Path(path)
    with atomic_write(target, "wb") as fh:
        fig.savefig(fh, format="png", dpi=dpi, metadata=png_metadata())
    return target


def _draw(comp: ForceComposition):
    """The Fig. 2 figure (a Matplotlib Figure on an Agg canvas, no pyplot state), in the
    report's style (call it inside :func:`nseca.report.figures.style`)."""
    fig, ax = new_figure(height=3.8)
    x = comp.normalized_length
    ax.plot(x, comp.active_force, label="active $F_{CE}$ (Eq. 3)", **HILL["active"])
    ax.plot(x, comp.passive_force, label="passive $F_{PE}$ (Eq. 7–8)", **HILL["passive"])
    ax.plot(x, comp.total_force, label="total $F_{CE}+F_{PE}$", **HILL["total"])
    ax.axvline(1.0, color="0.6", lw=0.8, ls="--", label="$l_{opt}$")
    ax.set_xlabel("normalized fiber length $l_m/l_{opt}$ [-]")
    ax.set_ylabel("force [N]")
    ax.set_title(f"{comp.muscle}: force composition (a = {comp.activation:g}, "
                 f"$v_n$ = {comp.normalized_velocity:g})")
    ax.set_xlim(float(x.min()), float(x.max()))
    ax.set_ylim(bottom=0.0)
    legend_right(ax)
    return fig
