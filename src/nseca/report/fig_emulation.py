"""Figures of the virtual-muscle experiments: ``contraction`` (paper Fig. 14–15),
``isometric`` (force–length) and ``quick-release`` (force–velocity).

Each function draws with matplotlib (Agg) in the report's one style
(:mod:`nseca.report.figures`: the Hill model in the reference colour, solid total, dashed
active, dotted passive; the actuator in its controller's colour; the paper's number in
purple), saves ``STEM.png``, ``STEM.svg`` and the plotted data as ``STEM.csv``
(atomically, :func:`nseca.report.figures.save_figure`) and returns the
:class:`~nseca.report.figures.FigureFiles`. They are registered for their experiments in
:mod:`nseca.report.experiment_figures`. The paper reports a number for the contraction
only (Fig. 15's RMSE, ``PAPER`` of :mod:`nseca.sim.experiments.contraction`); the
isometric and quick-release tests are its §6 future work, with no number to draw.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from nseca.report.figures import (
    COLORS,
    HILL,
    FigureFiles,
    controller_color,
    legend_below,
    legend_right,
    new_figure,
    new_mosaic,
    paper_hline,
    save_figure,
    styled,
)

#: Colours of the activation levels of the isometric figure (light to dark blue-green).
LEVEL_COLORS = ("#41b6c4", "#1d91c0", "#225ea8", "#0c2c84", "#081d58")


@styled
def plot_contraction(result: Any, directory: str | Path, stem: str | None = None
                     ) -> FigureFiles:
    """Fig. 14–15: activation over time; the actuator's force (tension sensor) and the
    Hill reference over time with their difference and the paper's RMSE; force against
    length beside the Hill model's active, passive and total force."""
    from nseca.sim.experiments.contraction import PAPER

    stem = stem or f"fig15_contraction_{result.controller}"
    m = result.metrics
    colour = controller_color(result.controller)
    lopt = result.muscle["rest_length_m"]
    length = (lopt + result.length_m if result.fiber_length_m is None
              else result.fiber_length_m)
    fig, axd = _contraction_axes()
    ax, tx, ex, bx = axd["act"], axd["force"], axd["err"], axd["fl"]
    ax.plot(result.t, result.activation, color=COLORS["secondary"])
    ax.set_ylabel("activation [-]")
    ax.set_title(f"Fig. 14: activation of {result.muscle['muscle']}")
    tx.plot(result.t, result.hill_total_n, label="Hill total (reference)", **HILL["total"])
    tx.plot(result.t, result.measured_n, color=colour, lw=0.9,
            label=f"tension sensor ({result.controller})")
    tx.set_ylabel("force [N]")
    tx.set_title(f"max error {m['max_error_n']:.3f} N; length from {result.length_source}")
    err = result.measured_n - result.hill_total_n
    ex.plot(result.t, err, color=colour, lw=0.8)
    ex.axhline(m["rmse_n"], color=colour, ls=(0, (1, 1.5)), lw=1.3,
               label=f"± this run's RMSE {m['rmse_n']:.3f} N")
    ex.axhline(-m["rmse_n"], color=colour, ls=(0, (1, 1.5)), lw=1.3)
    paper_hline(ex, PAPER["rmse_n"], f"± RMSE {PAPER['rmse_n']:g} N (Fig. 15; not "
                "like-for-like)")
    paper_hline(ex, -PAPER["rmse_n"], None)
    ex.set_ylabel("error [N]")
    ex.set_title("error: tension sensor − Hill total")
    ex.set_xlabel(f"time [s] (motion played {m['time_scale']:g}× slower)")
    step = max(1, result.t.size // 120)
    bx.plot(length, result.hill_active_n, label="Hill active F_CE", **HILL["active"])
    bx.plot(length, result.hill_passive_n, label="Hill passive F_PE", **HILL["passive"])
    bx.plot(length, result.hill_total_n, **HILL["total"])
    bx.plot(length[::step], result.measured_n[::step], "D", ms=3, color=colour)
    bx.axvline(lopt, color="0.6", ls=":", lw=0.8, label=f"l_opt = {lopt:.4g} m")
    bx.set_xlabel("fiber length the actuator stands for [m]")
    bx.set_ylabel(f"force [N] (muscle scaled ×{m['force_scale']:.3g})")
    bx.set_title(f"Fig. 15: {result.controller}, RMSE {m['rmse_n']:.3f} N vs Hill\nwith "
                 f"force–velocity at {m['force_scale']:.3g}·F0, motion {m['time_scale']:g}× "
                 "slower")
    legend_below(fig, ncol=2)
    data = {"t_s": result.t, "length_m": length, "activation": result.activation,
            "measured_n": result.measured_n, "hill_active_n": result.hill_active_n,
            "hill_passive_n": result.hill_passive_n, "hill_total_n": result.hill_total_n}
    return save_figure(
        fig, directory, stem, data=data,
        caption="Active contraction. Left, over time: the muscle's activation (Fig. 14); "
                "the tension sensor against the Hill model's total force at the actuator's "
                "true length and velocity (red); their difference with ± this run's RMSE "
                f"(dotted) and ± the paper's RMSE of {PAPER['rmse_n']:g} N (purple dashed; "
                "not like-for-like: the paper's reference had no force–velocity and its "
                "motion ran at full speed). Right (Fig. 15): the tension sensor (diamonds, "
                "every few samples) against the fiber length the actuator stands for, "
                "beside the Hill active (dashed), passive (dotted) and total (solid) "
                "force; grey dotted: l_opt.")


def _contraction_axes() -> tuple[Any, dict[str, Any]]:
    """The contraction figure's axes: activation, force and error over time on the left
    (one time axis), force against length on the right."""
    fig, axd = new_mosaic([["act", "fl"], ["force", "fl"], ["err", "fl"]], height=6.6,
                          width_ratios=(1.0, 1.1), height_ratios=(0.75, 1.0, 0.85))
    axd["act"].sharex(axd["err"])
    axd["force"].sharex(axd["err"])
    axd["act"].tick_params(labelbottom=False)
    axd["force"].tick_params(labelbottom=False)
    return fig, axd


@styled
def plot_isometric(result: Any, directory: str | Path, stem: str | None = None
                   ) -> FigureFiles:
    """Isometric force against length per activation, with the Hill force–length curves."""
    from nseca.emulation import VirtualMuscle

    stem = stem or f"isometric_{result.controller}"
    mu = result.muscle
    vm = result.virtual_muscle or VirtualMuscle(mu["muscle"], force_scale=mu["force_scale"])
    grid = np.linspace(result.lengths_norm.min() - 0.05, result.lengths_norm.max() + 0.05, 200)
    xg = vm.extension(grid * vm.optimal_fiber_length)
    fig, ax = new_figure(height=4.0)
    data: dict[str, Any] = {"length_norm": result.lengths_norm}
    n = len(result.activations)
    for q, a in enumerate(result.activations):
        c = LEVEL_COLORS[min(q * len(LEVEL_COLORS) // max(n, 1), len(LEVEL_COLORS) - 1)]
        ax.plot(grid, vm.isometric_force(xg, a), "-", color=c, lw=1.2,
                label=f"a = {a:g}: Hill (line), tension sensor (dots)")
        ax.plot(result.lengths_norm, result.measured_n[:, q], "o", color=c, mec="white",
                mew=0.6, ms=6)
        data[f"measured_a{a:g}_n"] = result.measured_n[:, q]
        data[f"reference_a{a:g}_n"] = result.reference_n[:, q]
    ax.set_xlabel("fiber length / l_opt [-]")
    ax.set_ylabel(f"force [N] (muscle scaled ×{result.metrics['force_scale']:.3g})")
    ax.set_title(f"isometric force–length ({result.controller}); RMSE "
                 f"{result.metrics['rmse_n']:.3f} N")
    legend_right(ax)
    return save_figure(
        fig, directory, stem, data=data,
        caption="Isometric contractions at fixed lengths, one colour per activation: the "
                "tension sensor (dots) against the Hill force–length curves (lines). The "
                "paper has no such test (§6, future work), so no paper value is drawn.")


@styled
def plot_quick_release(result: Any, directory: str | Path, stem: str | None = None
                       ) -> FigureFiles:
    """Force against shortening velocity after the releases, with the Hill force–velocity
    curve; one release over time."""
    from nseca.emulation import VirtualMuscle

    stem = stem or f"quick_release_{result.controller}"
    mu = result.muscle
    colour = controller_color(result.controller)
    vm = result.virtual_muscle or VirtualMuscle(mu["muscle"], force_scale=mu["force_scale"],
                                                time_scale=mu["time_scale"])
    vmin = min(float(result.velocity_m_s.min()), float(result.hill_velocity_m_s.min()))
    vg = np.linspace(1.3 * min(vmin, -1e-3), 0.0, 200)
    xm = float(np.mean(result.length_m))
    fig, (ax, bx) = new_figure(1, 2, height=3.9)
    ax.plot(vg * 1e3, vm.forces(xm, vg, 1.0).total, label="Hill, a = 1 (mean length)",
            **HILL["total"])
    ax.plot(result.velocity_m_s * 1e3, result.force_n, "D", color=colour, ms=5,
            label=f"actuator plateau (tension sensor, rig velocity; {result.controller})")
    ax.plot(np.zeros_like(result.isometric_n), result.isometric_n, "s", color="black",
            mfc="white", label="isometric before release")
    ax.set_xlabel("velocity [mm/s] (shortening < 0)")
    ax.set_ylabel(f"force [N] (muscle scaled ×{mu['force_scale']:.3g})")
    ax.set_title(f"quick release ({result.controller}); RMSE {result.metrics['rmse_n']:.3f} N;"
                 f" muscle {mu['time_scale']:g}× slower", fontsize=8.5)
    log = result.logs[-1]
    bx.plot(log.t, log["ctrl_force_ref"], color=COLORS["reference"], lw=0.9,
            label="Hill force rendered")
    bx.plot(log.t, log["meas_tension"], color=colour, lw=0.8, label="tension sensor")
    bx2 = bx.twinx()
    bx2.plot(log.t, np.asarray(log["v_end"]) * 1e3, color=COLORS["secondary"], lw=0.7,
             ls="--", label="end velocity (right axis)")
    bx2.set_ylabel("end velocity [mm/s]", color=COLORS["secondary"])
    bx2.grid(False)
    bx2.spines["right"].set_visible(True)
    bx.set_xlabel("time [s]")
    bx.set_ylabel("force [N]")
    bx.set_title(f"release to {result.fractions[-1]:g}·F_iso")
    legend_below(fig, ncol=3)
    data = {"fraction": result.fractions, "velocity_m_s": result.velocity_m_s,
            "force_n": result.force_n, "reference_n": result.reference_n,
            "hill_velocity_m_s": result.hill_velocity_m_s, "length_m": result.length_m,
            "isometric_n": result.isometric_n}
    return save_figure(
        fig, directory, stem, data=data,
        caption="Quick release at full activation. Left: the plateau force after each "
                "release (diamonds) against the rig's velocity, beside the Hill "
                "force–velocity curve at the mean length (red) and the isometric force "
                "before each release (squares, at zero velocity). Right: the last release "
                f"(to {result.fractions[-1]:g}·F_iso) over time: the Hill force rendered "
                "(red), the tension sensor, and the cable end's velocity (grey dashed, "
                "right axis). The paper has no such test (§6, future work), so no paper "
                "value is drawn.")
