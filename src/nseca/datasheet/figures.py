"""The datasheet's figures, each saved as PNG + SVG + the data as CSV through the report's
:func:`nseca.report.figures.save_figure` (the passive curve is the report's own
:func:`nseca.report.fig_design.plot_design`). Legends sit outside the axes, so they never
cover the data; every axis names its quantity and unit; each caption says what is drawn.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from nseca.datasheet.sheet import Datasheet
from nseca.report.fig_design import plot_design
from nseca.report.figures import FigureFiles, save_figure, subject

import matplotlib.pyplot as plt  # isort: skip  (after save_figure's Agg backend)

__all__ = ["draw_figures"]

DPI = 130
SIZE = (7.2, 4.2)


def _legend_outside(ax: plt.Axes) -> None:
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, frameon=False,
              borderaxespad=0.0)


def _stiffness(ds: Datasheet, out: Path) -> FigureFiles:
    s = ds.parts["stiffness"]
    fig, ax = plt.subplots(figsize=SIZE)
    ax.plot(s.forces_n, s.mechanism_n_m, color="black", lw=1.8, label="mechanism dF/dx")
    ax.plot(s.forces_n, s.series_n_m, color="tab:blue", lw=1.5, ls="--",
            label="with the cable in series")
    ax.axhline(s.cable_n_m, color="0.5", lw=1.0, ls=":", label="cable alone")
    ax.plot(s.muscle_forces_n, s.muscle_n_m, color="red", lw=2.0,
            label=f"{ds.inputs.design.muscle} passive (fit range)")
    ax.set_yscale("log")
    ax.set_xlabel("cable tension F [N]")
    ax.set_ylabel("stiffness dF/dx [N/m]")
    ax.set_xlim(0.0, float(np.max(s.forces_n)))
    ax.grid(True, which="both", alpha=0.3)
    _legend_outside(ax)
    return save_figure(fig, out, "stiffness", dpi=DPI, data={
        "force_n": s.forces_n, "mechanism_n_per_m": s.mechanism_n_m,
        "series_n_per_m": s.series_n_m, "muscle_force_n": s.muscle_forces_n,
        "muscle_n_per_m": s.muscle_n_m},
        caption=f"Tangent stiffness dF/dx of the mechanism (Eq. 15–16) against its tension "
                f"over the whole spring travel up to the hard stop at "
                f"{float(np.max(s.forces_n)):.4g} N, the same in series with the cable "
                f"({s.cable_n_m:.0f} N/m, dotted), and the muscle's passive stiffness over "
                "the design's fit range (red); logarithmic stiffness axis.")


def _envelope(ds: Datasheet, out: Path) -> FigureFiles:
    pk, ct = ds.parts["peak"], ds.parts["continuous"]
    safety = ds.headline["safety_limit_n"]
    fig, ax = plt.subplots(figsize=SIZE)
    ax.plot(1e3 * pk.speeds_m_s, pk.forces_n, color="tab:red", lw=1.8,
            label=f"peak ({pk.current_a:g} A driver limit)")
    ax.plot(1e3 * ct.speeds_m_s, ct.forces_n, color="tab:blue", lw=1.8,
            label=f"continuous ({ct.current_a:.3g} A, hot winding)")
    for e, c in ((pk, "tab:red"), (ct, "tab:blue")):
        ax.plot(1e3 * e.corner_speed_m_s, e.corner_force_n, "o", color=c, ms=4)
    stop = ds.headline["peak_tension_n"]
    ax.axhline(stop, color="0.2", lw=1.0, ls="-.",
               label=f"mechanism hard stop {stop:.4g} N")
    ax.axhline(safety, color="0.4", lw=1.0, ls="--",
               label=f"safety limit {safety:.4g} N (⅓ of the hard stop)")
    ax.set_xlabel("cable speed, winding in [mm/s]")
    ax.set_ylabel("cable force [N]")
    ax.set_yscale("log")
    lo = max(1e-1, 0.2 * min(safety, float(ct.stall_force_n) or safety))
    ax.set_ylim(lo, 2.0 * max(pk.stall_force_n, safety))
    ax.set_xlim(0.0, 1.05e3 * pk.no_load_speed_m_s)
    ax.grid(True, which="both", alpha=0.3)
    _legend_outside(ax)
    return save_figure(fig, out, "force_speed_envelope", dpi=DPI, data={
        "peak_speed_m_s": pk.speeds_m_s, "peak_force_n": pk.forces_n,
        "continuous_speed_m_s": ct.speeds_m_s, "continuous_force_n": ct.forces_n},
        caption=f"Largest cable force while winding in against the cable speed: peak at the "
                f"driver's {pk.current_a:g} A (stall {pk.stall_force_n:.4g} N, no load "
                f"{1e3 * pk.no_load_speed_m_s:.4g} mm/s) and continuous at the winding's "
                f"{ct.current_a:.3g} A (stall {ct.stall_force_n:.4g} N, no load "
                f"{1e3 * ct.no_load_speed_m_s:.4g} mm/s); dots: the corners where the "
                "supply voltage starts to bind; dash-dotted: the mechanism's hard stop, the "
                "largest tension its spring holds; dashed: the safety limit the controller "
                "keeps (the motor is far stronger than the mechanism); logarithmic force "
                "axis.")


def _thermal(ds: Datasheet, out: Path) -> FigureFiles:
    c = ds.section("thermal").curves["thermal"]
    d, i = np.array(c["durations_s"]), np.array(c["currents_a"])
    fig, ax = plt.subplots(figsize=SIZE)
    ax.plot(d, i, "-", color="black", lw=1.5, label="current the winding allows")
    ax.axhline(c["continuous_current_a"], color="tab:blue", ls="--", lw=1.2,
               label=f"continuous {c['continuous_current_a']:.3g} A")
    ax.axhline(c["current_limit_a"], color="tab:red", ls=":", lw=1.2,
               label=f"driver limit {c['current_limit_a']:g} A")
    ax.set_xscale("log")
    ax.set_xlabel("time held from ambient [s]")
    ax.set_ylabel("motor current [A]")
    ax.set_ylim(0.0, 1.15 * max(float(np.max(i)), c["current_limit_a"]))
    ax.grid(True, which="both", alpha=0.3)
    k, f0 = c["force_per_amp_n"], c["friction_force_n"]
    sec = ax.secondary_yaxis("right", functions=(lambda a: a * k - f0,
                                                  lambda f: (f + f0) / k))
    sec.set_ylabel("cable stall force [N]")
    ax.legend(loc="upper left", bbox_to_anchor=(1.16, 1.0), fontsize=8, frameon=False,
              borderaxespad=0.0)
    return save_figure(fig, out, "thermal_current", dpi=DPI, data={
        "duration_s": d, "current_a": i},
        caption="The current that brings the winding from ambient to its temperature "
                "limit in the time on the horizontal axis (two-node thermal model), the "
                "continuous current it tends to, and the driver's current limit (above it "
                "the driver, below it the winding limits); right axis: the cable stall "
                "force at that current.")


def _bandwidth(ds: Datasheet, out: Path) -> FigureFiles:
    bw = ds.parts["bandwidth"]
    fig, ax = plt.subplots(figsize=SIZE)
    a = bw.amplitudes_n
    ax.plot(a, bw.rate_limit_small_hz, color="tab:red", lw=1.5,
            label=f"rate limit at {bw.small.bias_n:g} N bias")
    ax.plot(a, bw.rate_limit_large_hz, color="tab:orange", lw=1.5, ls="--",
            label=f"rate limit at {bw.large.bias_n:g} N bias")
    for s, mk in ((bw.small, "o"), (bw.large, "s")):
        ax.plot([s.amplitude_n], [s.bandwidth_hz], mk, color="black", ms=6,
                label=f"{s.name} −3 dB, {bw.controller} ({s.bandwidth_hz:.3g} Hz)"
                      + ("" if s.reached else ", lower bound"))
        ax.plot(s.amplitudes_n, s.frequencies_hz, ":", color="0.5", lw=1.0)
    ax.plot([], [], ":", color="0.5", label="amplitudes the sweeps used")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("force amplitude A [N]")
    ax.set_ylabel("frequency [Hz]")
    ax.set_ylim(0.1, 1e3)
    ax.grid(True, which="both", alpha=0.3)
    _legend_outside(ax)
    return save_figure(fig, out, "bandwidth_amplitude", dpi=DPI, data={
        "amplitude_n": a, "rate_limit_small_bias_hz": bw.rate_limit_small_hz,
        "rate_limit_large_bias_hz": bw.rate_limit_large_hz,
        "small_frequency_hz": bw.small.frequencies_hz,
        "small_amplitude_n": bw.small.amplitudes_n,
        "large_frequency_hz": bw.large.frequencies_hz,
        "large_amplitude_n": bw.large.amplitudes_n},
        caption=f"Force bandwidth against amplitude: the tension-rate limit f_max(A) = "
                f"Ṫ_max/(2πA) (Ṫ_max {bw.rate_small_n_s:.4g} N/s at {bw.small.bias_n:g} N, "
                f"{bw.rate_large_n_s:.4g} N/s at {bw.large.bias_n:g} N; no controller "
                "follows a sine above it), and the closed loop's −3 dB bandwidth measured by "
                f"the bode experiment ({bw.controller} controller, simulated plant) at the "
                "amplitude its sweep had there (markers; dotted: the amplitudes each sweep "
                "used at each frequency).")


def _steps(ds: Datasheet, out: Path) -> FigureFiles:
    st = ds.parts["steps"]
    fig, ax = plt.subplots(figsize=SIZE)
    ax.plot(st.sizes_n, st.times_s, "o-", color="black", lw=1.5, ms=4,
            label=f"minimum step time from {st.f0_n:g} N")
    if math.isfinite(st.paper_step_time_s):
        ax.plot([20.0 - st.f0_n], [st.paper_step_time_s], "s", color="tab:red", ms=7,
                label=f"the paper's {st.f0_n:g} → 20 N step ({st.paper_step_time_s:.3g} s)")
    ax.set_xscale("log")
    ax.set_xlabel("step size ΔF [N]")
    ax.set_ylabel("minimum step time [s]")
    ax.set_ylim(bottom=0.0)
    ax.grid(True, which="both", alpha=0.3)
    _legend_outside(ax)
    return save_figure(fig, out, "step_time", dpi=DPI, data={
        "step_size_n": st.sizes_n, "min_step_time_s": st.times_s, "travel_m": st.travel_m},
        caption=f"The physical minimum time of a force step from {st.f0_n:g} N at a fixed "
                "end against the step size (time-optimal motor motion under its current and "
                f"voltage limits, rest to rest), up to {st.largest_force_n:.4g} N; "
                "logarithmic step-size axis.")


def _friction(ds: Datasheet, out: Path) -> FigureFiles:
    b = ds.parts["band"]
    fig, ax = plt.subplots(figsize=SIZE)
    ax.fill_between(b.ideal_n, -b.below_n, b.above_n, color="tab:blue", alpha=0.25,
                    label="band the pulley holds still in")
    ax.plot(b.ideal_n, b.above_n, color="tab:blue", lw=1.2, label="loading (above)")
    ax.plot(b.ideal_n, -b.below_n, color="tab:blue", lw=1.2, ls="--",
            label="unloading (below)")
    ax.axhline(0.0, color="black", lw=0.8)
    ax.set_xlabel("ideal (frictionless) mechanism force [N]")
    ax.set_ylabel("end tension − ideal force [N]")
    ax.set_xlim(0.0, float(np.max(b.ideal_n)))
    ax.grid(True, alpha=0.3)
    _legend_outside(ax)
    return save_figure(fig, out, "friction_band", dpi=DPI, data={
        "ideal_force_n": b.ideal_n, "loading_n": b.loading_n, "unloading_n": b.unloading_n},
        caption=f"Friction band: how far the end tension departs from the mechanism's ideal "
                f"force before the pulley slides, above it while loading and below it while "
                f"unloading ({b.dissipative_share:g} × the paper's Eq. 20 pulley friction and "
                f"the guide rod's {b.rod_friction_n:g} N), up to {float(np.max(b.ideal_n)):.4g}"
                " N.")


def draw_figures(ds: Datasheet, out: Path) -> dict[str, FigureFiles]:
    """Every figure of ``ds`` into ``out``, keyed by the section it belongs to."""
    inp = ds.inputs
    with subject(ds.subject):
        passive = plot_design(inp.design, inp.scaled_muscle, out, stem="passive_curve")
        figs = {"passive": passive, "stiffness": _stiffness(ds, out),
                "envelope": _envelope(ds, out), "thermal": _thermal(ds, out),
                "bandwidth": _bandwidth(ds, out), "step": _steps(ds, out),
                "stroke": _friction(ds, out)}
    return figs
