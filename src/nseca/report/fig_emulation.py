"""Figures of the virtual-muscle experiments: ``contraction`` (paper Fig. 14–15),
``isometric`` (force–length) and ``quick-release`` (force–velocity).

Each function draws with matplotlib (Agg), saves ``STEM.png``, ``STEM.svg`` and the plotted
data as ``STEM.csv`` (atomically, :func:`nseca.report.figures.save_figure`) and returns the
:class:`~nseca.report.figures.FigureFiles`. They are registered for their experiments in
:mod:`nseca.report.experiment_figures`.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from nseca.report.figures import FigureFiles, save_figure  # selects the Agg backend

import matplotlib.pyplot as plt  # isort: skip


def plot_contraction(result: Any, directory: str | Path, stem: str | None = None
                     ) -> FigureFiles:
    """Fig. 14–15: activation over time; actuator force (tension sensor) against length
    beside the Hill model's active, passive and total force."""
    from nseca.sim.experiments.contraction import PAPER

    stem = stem or f"fig15_contraction_{result.controller}"
    m = result.metrics
    lopt = result.muscle["rest_length_m"]
    length = (lopt + result.length_m if result.fiber_length_m is None
              else result.fiber_length_m)
    fig, (ax, bx, cx) = plt.subplots(1, 3, figsize=(16, 4.6))
    ax.plot(result.t, result.activation, color="C2")
    ax.set_xlabel(f"time [s] (motion played {m['time_scale']:g}× slower)")
    ax.set_ylabel("activation")
    ax.set_title(f"Fig. 14: activation of {result.muscle['muscle']}")
    step = max(1, result.t.size // 120)
    bx.plot(length, result.hill_active_n, "b--", lw=1, label="Hill active F_CE")
    bx.plot(length, result.hill_passive_n, "r--", lw=1, label="Hill passive F_PE")
    bx.plot(length, result.hill_total_n, "r-", lw=1.2, label="Hill total")
    bx.plot(length[::step], result.measured_n[::step], "D", ms=3, color="k",
            label="actuator (tension sensor)")
    bx.axvline(lopt, color="0.6", ls=":", lw=0.8)
    bx.set_xlabel("fiber length the actuator stands for [m]")
    bx.set_ylabel(f"force [N] (muscle scaled ×{m['force_scale']:.3g})")
    bx.set_title(f"Fig. 15: {result.controller}, RMSE {m['rmse_n']:.3f} N vs Hill with "
                 f"force–velocity at {m['force_scale']:.3g}·F0, motion {m['time_scale']:g}× "
                 f"slower\n(paper {PAPER['rmse_n']:g} N: no force–velocity, full speed — "
                 "not like-for-like)", fontsize=8)
    bx.legend(fontsize=8)
    cx.plot(result.t, result.hill_total_n, "r-", lw=1, label="Hill total (reference)")
    cx.plot(result.t, result.measured_n, color="k", lw=0.7, label="tension sensor")
    cx.plot(result.t, result.measured_n - result.hill_total_n, color="C3", lw=0.7,
            label="error")
    cx.set_xlabel("time [s]")
    cx.set_ylabel("force [N]")
    cx.set_title(f"max error {m['max_error_n']:.3f} N; length from {result.length_source}")
    cx.legend(fontsize=8)
    data = {"t_s": result.t, "length_m": length, "activation": result.activation,
            "measured_n": result.measured_n, "hill_active_n": result.hill_active_n,
            "hill_passive_n": result.hill_passive_n, "hill_total_n": result.hill_total_n}
    return save_figure(fig, directory, stem, data=data,
                       caption="Active contraction: tension sensor against the actuator "
                               "length beside the Hill model's active, passive and total "
                               "force at the actuator's true length and velocity.")


def plot_isometric(result: Any, directory: str | Path, stem: str | None = None
                   ) -> FigureFiles:
    """Isometric force against length per activation, with the Hill force–length curves."""
    from nseca.emulation import VirtualMuscle

    stem = stem or f"isometric_{result.controller}"
    mu = result.muscle
    vm = result.virtual_muscle or VirtualMuscle(mu["muscle"], force_scale=mu["force_scale"])
    grid = np.linspace(result.lengths_norm.min() - 0.05, result.lengths_norm.max() + 0.05, 200)
    xg = vm.extension(grid * vm.optimal_fiber_length)
    fig, ax = plt.subplots(figsize=(7.5, 4.8))
    data: dict[str, Any] = {"length_norm": result.lengths_norm}
    for q, a in enumerate(result.activations):
        c = f"C{q}"
        ax.plot(grid, vm.isometric_force(xg, a), "-", color=c, lw=1, label=f"Hill a = {a:g}")
        ax.plot(result.lengths_norm, result.measured_n[:, q], "o", color=c)
        data[f"measured_a{a:g}_n"] = result.measured_n[:, q]
        data[f"reference_a{a:g}_n"] = result.reference_n[:, q]
    ax.set_xlabel("fiber length / l_opt")
    ax.set_ylabel(f"force [N] (muscle scaled ×{result.metrics['force_scale']:.3g})")
    ax.set_title(f"isometric force–length ({result.controller}); RMSE "
                 f"{result.metrics['rmse_n']:.3f} N")
    ax.legend(fontsize=8)
    return save_figure(fig, directory, stem, data=data,
                       caption="Isometric contractions at fixed lengths: tension sensor "
                               "(dots) against the Hill force–length curves (lines).")


def plot_quick_release(result: Any, directory: str | Path, stem: str | None = None
                       ) -> FigureFiles:
    """Force against shortening velocity after the releases, with the Hill force–velocity
    curve; one release over time."""
    from nseca.emulation import VirtualMuscle

    stem = stem or f"quick_release_{result.controller}"
    mu = result.muscle
    vm = result.virtual_muscle or VirtualMuscle(mu["muscle"], force_scale=mu["force_scale"],
                                                time_scale=mu["time_scale"])
    vmin = min(float(result.velocity_m_s.min()), float(result.hill_velocity_m_s.min()))
    vg = np.linspace(1.3 * min(vmin, -1e-3), 0.0, 200)
    xm = float(np.mean(result.length_m))
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(13, 4.6))
    ax.plot(vg * 1e3, vm.forces(xm, vg, 1.0).total, "r-", label="Hill, a = 1 (mean length)")
    ax.plot(result.velocity_m_s * 1e3, result.force_n, "D", color="k",
            label="actuator plateau (tension sensor, rig velocity)")
    ax.plot(np.zeros_like(result.isometric_n), result.isometric_n, "s", color="C0",
            label="isometric before release")
    ax.set_xlabel(f"velocity [mm/s] (shortening < 0; muscle {mu['time_scale']:g}× slower)")
    ax.set_ylabel(f"force [N] (muscle scaled ×{mu['force_scale']:.3g})")
    ax.set_title(f"quick release ({result.controller}); RMSE {result.metrics['rmse_n']:.3f} N")
    ax.legend(fontsize=8)
    log = result.logs[-1]
    bx.plot(log.t, log["meas_tension"], color="k", lw=0.7, label="tension sensor")
    bx.plot(log.t, log["ctrl_force_ref"], color="C1", lw=0.7, label="Hill force rendered")
    bx2 = bx.twinx()
    bx2.plot(log.t, np.asarray(log["v_end"]) * 1e3, color="C2", lw=0.7)
    bx2.set_ylabel("end velocity [mm/s]", color="C2")
    bx.set_xlabel("time [s]")
    bx.set_ylabel("force [N]")
    bx.set_title(f"release to {result.fractions[-1]:g}·F_iso")
    bx.legend(fontsize=8, loc="lower left")
    data = {"fraction": result.fractions, "velocity_m_s": result.velocity_m_s,
            "force_n": result.force_n, "reference_n": result.reference_n,
            "hill_velocity_m_s": result.hill_velocity_m_s, "length_m": result.length_m,
            "isometric_n": result.isometric_n}
    return save_figure(fig, directory, stem, data=data,
                       caption="Quick release at full activation: plateau force against "
                               "shortening velocity beside the Hill force–velocity curve.")
