"""Figures of the force experiments: Fig. 9–10 (friction), Fig. 11 (step), Fig. 12 (sine),
Fig. 13 (passive), the closed-loop Bode plot and the physical limits.

Each function draws with matplotlib (Agg) in the report's one style
(:mod:`nseca.report.figures`: the run in its controller's colour, the paper's reported
numbers in purple labelled "paper: …", physical bounds in green, legends outside the
axes), saves ``STEM.png``, ``STEM.svg`` and the plotted data as ``STEM.csv``
(atomically, :func:`nseca.report.figures.save_figure`) and returns the
:class:`~nseca.report.figures.FigureFiles`. They are registered for their experiments in
:mod:`nseca.report.experiment_figures` (which also gives each figure its paper label from
the experiment registry, and writes run logs and result JSON beside it).

The paper's numbers come from where the experiments keep them (``PAPER`` of
:mod:`~nseca.sim.experiments.friction`, :mod:`~nseca.sim.experiments.step` and
:mod:`~nseca.sim.experiments.sine`, ``PAPER_STEP_TIME`` of
:mod:`~nseca.sim.experiments.limits`); the paper gives none for the Bode sweep (§5.2
only remarks on the bandwidth) nor for Fig. 13 (no error is stated), so none is drawn
there.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from nseca.report.figures import (
    COLORS,
    FigureFiles,
    bound_vline,
    controller_color,
    legend_below,
    legend_right,
    new_figure,
    paper_hline,
    paper_point,
    paper_vline,
    save_figure,
    styled,
)


@styled
def plot_friction(result: Any, directory: str | Path, stem: str = "fig9_friction"
                  ) -> FigureFiles:
    """Fig. 9–10: measured vs commanded tension before/after compensation, the error with
    the paper's largest errors before and after, and k1(F) with the paper's fit."""
    from nseca.sim.experiments.friction import PAPER
    from nseca.sim.experiments.identification import measurable

    ident = result.identification
    lv = np.array(ident.before.levels)
    colour = controller_color(result.controller)
    before_c, grey = COLORS["secondary"], COLORS["secondary"]
    fig, (ax, ex, bx) = new_figure(1, 3, height=3.9)
    after_lo = np.asarray(result.after.loading, dtype=float)
    after_un = np.asarray(result.after.unloading, dtype=float)
    before = np.asarray(ident.before.loading, dtype=float)
    ax.plot(lv, lv, "-", color=COLORS["command"], lw=1, label="command")
    ax.plot(lv, before, "s--", color=before_c, ms=4, label="before compensation (loading)")
    ax.plot(lv, after_lo, "o-", color=colour, ms=4,
            label=f"after compensation, {result.controller} (loading)")
    ax.plot(lv[:-1], after_un, "^:", color=colour, ms=4, mfc="white",
            label=f"after compensation, {result.controller} (unloading)")
    ax.set_xlabel("tension command [N]")
    ax.set_ylabel("tension sensor, trimmed mean [N]")
    ax.set_title("Fig. 9: friction compensation")
    ex.plot(lv, np.abs(before - lv), "s--", color=before_c, ms=4)
    ex.plot(lv, np.abs(after_lo - lv), "o-", color=colour, ms=4)
    ex.plot(lv[:-1], np.abs(after_un - lv[:-1]), "^:", color=colour, ms=4, mfc="white")
    paper_hline(ex, PAPER["max_error_before_n"],
                f"largest error before, {PAPER['max_error_before_n']:g} N "
                f"({PAPER['max_error_before_pct']:g} %)")
    paper_hline(ex, PAPER["max_error_after_n"],
                f"error after, within {PAPER['max_error_after_n']:g} N", ls=":", lw=1.8)
    ex.set_xlabel("tension command [N]")
    ex.set_ylabel("|tension sensor − command| [N]")
    ex.set_ylim(bottom=0.0)
    ex.set_title("error against the command")
    fgrid = np.linspace(1.0, lv.max() * 1.05, 200)
    lf = ident.loading
    if lf.compensation_problem() is None:
        k1_fit, unused = np.asarray(lf.friction.k1(fgrid)), ""
    else:  # Eq. 20 as fitted: Eq. 21 cannot invert it, the controller does not use it
        k1_fit, unused = lf.u * fgrid**lf.v + lf.w, " (cannot compensate: not used)"
    # per level (NaN where the identification dropped it: not a measurable tension)
    with np.errstate(divide="ignore", invalid="ignore"):
        k1_levels = np.where(measurable(before), (before - lv) / before, np.nan)
    bx.plot(before, k1_levels, "s", color=grey, ms=4, label="measured k1 (Eq. 19)")
    bx.plot(fgrid, k1_fit, "-", color="black",
            label=f"fit u={lf.u:.4g}, v={lf.v:.4g}, w={lf.w:.4g}{unused}")
    bx.plot(fgrid, PAPER["u"] * fgrid**PAPER["v"] + PAPER["w"], ls=(0, (5, 2)),
            color=COLORS["paper_value"], lw=1.4,
            label=f"paper: fit u={PAPER['u']:g}, v={PAPER['v']:g}, w={PAPER['w']:g}")
    bx.set_xlabel("end tension F_c1 [N]")
    bx.set_ylabel("friction coefficient k1 [-]")
    bx.set_title("Fig. 10: friction coefficient")
    legend_below(fig, ncol=2)
    data = {"level_n": lv, "before_loading_n": ident.before.loading,
            "after_loading_n": result.after.loading,
            "before_unloading_n": ident.before.unloading,
            "after_unloading_n": result.after.unloading, "k1_measured": k1_levels,
            "fit_f_n": fgrid, "fit_k1": k1_fit}
    return save_figure(
        fig, directory, stem, data=data,
        caption="Left: tension command against the tension sensor (trimmed mean of the "
                "repeats per level) before the Eq. 21 compensation (grey squares, loading) "
                "and after it (loading: filled circles, unloading: hollow triangles). "
                "Middle: the same as |sensor − command|, with the paper's largest error "
                f"before compensation ({PAPER['max_error_before_n']:g} N, purple dashed) and "
                f"its bound after ({PAPER['max_error_after_n']:g} N, purple dotted). Right: "
                "the friction coefficient k1 per level (Eq. 19), this run's Eq. 20 fit "
                "(black) and the paper's fit (purple dashed).")


@styled
def plot_step(result: Any, directory: str | Path, stem: str = "fig11_step") -> FigureFiles:
    """Fig. 11: force step response (tension sensor) with the command, the physical bound
    and the paper's reported step; a zoom on the arrival at 20 N."""
    from nseca.sim.experiments.step import PAPER

    log = result.log
    t = log.t
    d = result.to_dict()
    t0, f1 = d["t_command_s"], d["f1_n"]
    colour = controller_color(result.controller)
    fig, (ax, zx) = new_figure(1, 2, height=3.9, width_ratios=(1.35, 1.0))
    cmd = np.where(t >= t0 - 1e-12, f1, d["f0_n"])
    tb = t0 + result.min_step_time_s
    for a in (ax, zx):
        a.axhspan(0.98 * f1, 1.02 * f1, color="0.9", zorder=0, label="±2 % band")
        a.plot(t, cmd, "--", color=COLORS["command"], lw=1, label="command")
        a.plot(t, log["ctrl_force_ref"], ":", color=COLORS["secondary"], lw=1,
               label="controller reference")
        a.plot(t, log["ctrl_force_est"], color=COLORS["secondary"], lw=0.7, alpha=0.7,
               label="controller estimate")
        a.plot(t, log["meas_tension"], color=colour, lw=1.2,
               label=f"tension sensor ({result.controller})")
        bound_vline(a, tb, f"physical bound: min step time {result.min_step_time_s:.3g} s")
        paper_point(a, t0 + PAPER["time_to_target_s"], f1,
                    f"{f1:g} N reached {PAPER['time_to_target_s']:.2g} s after the command")
        paper_vline(a, t0 + PAPER["settling_time_s"],
                    f"settling ≈ {PAPER['settling_time_s']:g} s after the command", ls=":",
                    lw=1.6)
        paper_hline(a, f1 + PAPER["overshoot_n"], f"overshoot {PAPER['overshoot_n']:g} N")
        a.set_xlabel("time [s]")
        a.set_ylabel("tension [N]")
    ax.set_title(f"Fig. 11: step {d['f0_n']:g} → {f1:g} N ({result.controller}); settling "
                 f"{d['settling_time_s']:.3f} s, overshoot {d['overshoot_n']:.3f} N")
    zx.set_xlim(t0 + 0.25, float(t[-1]))
    zx.set_ylim(f1 - 1.2, f1 + 0.6)
    zx.set_title(f"zoom: arrival at {f1:g} N")
    legend_below(fig, ncol=3)
    data = {"t_s": t, "command_n": cmd, "reference_n": log["ctrl_force_ref"],
            "tension_sensor_n": log["meas_tension"], "estimate_n": log["ctrl_force_est"]}
    return save_figure(
        fig, directory, stem, data=data,
        caption=f"Step response at a fixed end, full (left) and zoomed on the arrival at "
                f"{f1:g} N (right): the command (black dashed), the controller's reference "
                "(grey dotted) and estimate (grey), the tension sensor; shaded: the ±2 % "
                "band; green dash-dot: the hardware profile's minimum step time after the "
                f"command. Purple, the paper's Fig. 11: the star where it reached {f1:g} N "
                f"({PAPER['time_to_target_s']:.2g} s after the command), the dotted line its "
                f"settling time (≈ {PAPER['settling_time_s']:g} s after the command), the "
                f"dashed line its overshoot ({PAPER['overshoot_n']:g} N above {f1:g} N).")


@styled
def plot_sine(result: Any, directory: str | Path, stem: str = "fig12_sine") -> FigureFiles:
    """Fig. 12: sinusoidal tracking and its error, with the paper's error band."""
    from nseca.sim.experiments.sine import PAPER, READING, sine_command

    log = result.log
    t = log.t
    cmd = sine_command(t)
    y = np.asarray(log["meas_tension"])
    colour = controller_color(result.controller)
    fig, (ax, bx) = new_figure(2, 1, height=5.4, sharex=True)
    ax.plot(t, cmd, "--", color=COLORS["command"], lw=1, label="command")
    ax.plot(t, y, color=colour, lw=1.1, label=f"tension sensor ({result.controller})")
    ax.set_ylabel("tension [N]")
    m = result.metrics
    ax.set_title(f"Fig. 12: sine tracking ({result.controller}); peak error "
                 f"{m['peak_error_n']:.3f} N raw ({m['peak_error_smoothed_n']:.3f} N "
                 f"smoothed);\nlag {1e3 * m['phase_lag_s']:.0f} ms (fundamental), "
                 f"{1e3 * m['rising_half_lag_s']:.0f}/{1e3 * m['falling_half_lag_s']:.0f} ms "
                 "(rising/falling half)")
    bx.plot(t, y - cmd, color=colour, lw=0.9)
    band = PAPER["peak_error_n"]
    paper_hline(bx, band, f"peak error within ±{band:g} N")
    paper_hline(bx, -band, None)
    bx.set_xlabel("time [s]")
    bx.set_ylabel("error [N]")
    bx.set_title("error: tension sensor − command")
    legend_below(fig, ncol=4)
    data = {"t_s": t, "command_n": cmd, "tension_sensor_n": y, "error_n": y - cmd}
    return save_figure(
        fig, directory, stem, data=data,
        caption=f"Sinusoidal force tracking. Top: the command (black dashed), {READING}, and "
                "the tension sensor. Bottom: the error on the raw tension-sensor record, "
                f"between the paper's band (purple dashed: its error peaks within ±{band:g} "
                "N, Fig. 12b).")


@styled
def plot_passive(result: Any, directory: str | Path, stem: str = "fig13_passive"
                 ) -> FigureFiles:
    """Fig. 13: passive force–extension, measured vs mechanism vs Eq. 21 vs muscle; hollow
    markers where the friction law is used beyond the range it was identified on."""
    from nseca.sim.experiments.passive import IDENTIFIED_RANGE_N

    x = result.extension_m * 1e3
    order = np.argsort(result.extension_m)
    inside = result.within_identified
    m = result.metrics
    fig, ax = new_figure(height=4.0)
    ax.plot(x[order], result.muscle_n[order], "-", color=COLORS["reference"], lw=1.8,
            label="muscle passive (Hill)")
    ax.plot(x[order], result.mechanism_n[order], "-", color="black",
            label="designed mechanism")
    ax.plot(x[order], result.eq21_n[order], "--", color="black", lw=1,
            label="mechanism through Eq. 21\n(paper's friction fit)")
    ax.plot(x[inside], result.measured_n[inside], "o", color=COLORS["measured"],
            label=f"measured, friction law identified\n(≤ {IDENTIFIED_RANGE_N[1]:g} N spring "
                  "side)")
    ax.plot(x[~inside], result.measured_n[~inside], "o", mfc="none", color=COLORS["measured"],
            label="measured, friction law\nextrapolated")
    ax.set_xlabel("passive displacement Δl [mm]")
    ax.set_ylabel("tension [N]")
    ax.set_title(f"Fig. 13: passive elasticity; RMSE vs mechanism "
                 f"{m['rmse_vs_mechanism_within_n']:.2f} N within / "
                 f"{m['rmse_vs_mechanism_beyond_n']:.2f} N beyond the identified range,\nvs "
                 f"Eq. 21 {m['rmse_vs_eq21_within_n']:.2f} / {m['rmse_vs_eq21_beyond_n']:.2f}"
                 f" N, vs muscle {result.rmse_vs_muscle_n:.2f} N", fontsize=8.5)
    legend_right(ax)
    data = {"extension_m": result.extension_m, "measured_n": result.measured_n,
            "mechanism_n": result.mechanism_n, "eq21_n": result.eq21_n,
            "muscle_n": result.muscle_n, "applied_n": result.applied_n,
            "within_identified": result.within_identified.astype(float)}
    return save_figure(
        fig, directory, stem, data=data,
        caption="Passive elasticity with the motor held: measured tension (circles; hollow "
                "beyond the friction identification's range) against the designed "
                "mechanism (black), the mechanism through the paper's Eq. 21 (black "
                "dashed) and the muscle's passive curve (red). The paper states no error "
                "for its Fig. 13, so no paper value is drawn.")


@styled
def plot_bode(result: Any, directory: str | Path, stem: str = "bode") -> FigureFiles:
    """Closed-loop force frequency response: the small- and the large-signal sweep (gain,
    phase, the spring's peak to peak); hollow markers where the response is not a linear
    gain."""
    from nseca.sim.experiments.bode import LEVEL, STILL_SPRING

    colour = controller_color(result.controller)
    fig, (ax, bx, cx) = new_figure(3, 1, height=7.2, sharex=True)
    data: dict[str, Any] = {}
    for sw, ls in ((result.small, "-"), (result.large, "--")):
        f = sw.frequencies_hz
        db = 20 * np.log10(np.maximum(sw.gain, 1e-12))
        lin = np.asarray(sw.linear, dtype=bool)
        label = (f"{sw.name} signal (bias {sw.bias_n:g} N, ≤ ±{float(np.max(sw.amplitude_n)):g}"
                 f" N): bandwidth {sw.bandwidth.note.split(' (')[0]}")
        mk = "o" if ls == "-" else "s"
        ax.semilogx(f, db, ls, color=colour, label=label)
        ax.semilogx(f[lin], db[lin], mk, color=colour, ms=4)
        ax.semilogx(f[~lin], db[~lin], mk, mfc="white", color=colour, ms=4)
        bx.semilogx(f, sw.phase_deg, ls, marker=mk, ms=4, color=colour)
        cx.loglog(f, np.maximum(sw.spring_deflection_pp_m * 1e6, 1e-3), ls, marker=mk, ms=4,
                  color=colour)
        data.update({f"{sw.name}_frequency_hz": f, f"{sw.name}_amplitude_n": sw.amplitude_n,
                     f"{sw.name}_gain": sw.gain, f"{sw.name}_phase_deg": sw.phase_deg,
                     f"{sw.name}_fundamental_fraction": sw.fundamental_fraction,
                     f"{sw.name}_spring_deflection_pp_m": sw.spring_deflection_pp_m})
    ax.axhline(20 * np.log10(LEVEL), color="0.45", ls=":", label="−3 dB")
    ax.set_ylabel("gain [dB]")
    ax.set_title(f"closed-loop force response ({result.controller}); hollow: not a linear "
                 "gain")
    bx.set_ylabel("phase [°]")
    cx.axhline(STILL_SPRING * 1e6, color="0.45", ls="-.", lw=1,
               label=f"spring still (< {STILL_SPRING * 1e6:g} µm p-p)")
    cx.set_ylabel("spring deflection p-p [µm]")
    cx.set_xlabel("frequency [Hz]")
    legend_below(fig, ncol=2)
    return save_figure(
        fig, directory, stem, data=data,
        caption="Closed-loop tension-sensor / command frequency response, small signal "
                "(solid, circles) and large signal (dashed, squares): gain with the −3 dB "
                "line (dotted), phase, and the spring's deflection peak to peak with the "
                "level below which the spring stays still (dash-dot: the pulley sticks and "
                "the cable carries the motion). Hollow markers: the response is not a "
                "linear gain. The paper gives no bandwidth number (§5.2 only remarks on "
                "it), so none is drawn.")


@styled
def plot_limits(result: Any, directory: str | Path, stem: str = "limits") -> FigureFiles:
    """The minimum step time beside the paper's reported step."""
    fig, ax = new_figure(height=2.3)
    names = ["min step (friction)", "min step (no friction)"]
    vals = [result.min_step_time_s, result.min_step_time_frictionless_s,
            result.paper_step_time_s]
    bars = ax.barh(names, vals[:2], color=COLORS["bound"], height=0.55,
                   label="physical bound of the hardware profile")
    ax.bar_label(bars, labels=[f"{v:.3g} s" for v in vals[:2]], padding=3, fontsize=8)
    paper_vline(ax, vals[2], f"20 N reached {vals[2]:.2g} s after the command (Fig. 11)")
    ax.invert_yaxis()
    ax.set_xlim(0.0, 1.25 * max(vals))
    ax.set_xlabel("time from the command to 20 N, 0.6 → 20 N step [s]")
    ax.set_title("physical limits of the hardware profile")
    ax.grid(False, axis="y")
    legend_right(ax)
    data = {"min_step_time_s": [vals[0]], "min_step_time_frictionless_s": [vals[1]],
            "paper_step_time_s": [vals[2]],
            "max_cable_speed_m_s": [result.max_cable_speed_m_s],
            "max_tension_rate_n_s": [result.max_tension_rate_n_s]}
    return save_figure(
        fig, directory, stem, data=data,
        caption="The minimum time of the 0.6 → 20 N step the hardware profile allows, with "
                "the pulley friction and without it (green bars), against the paper's "
                f"reported step (purple dashed: 20 N reached {result.paper_step_time_s:.2g} s "
                "after the command, Fig. 11).")
