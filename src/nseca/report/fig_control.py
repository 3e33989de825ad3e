"""Figures of the force experiments: Fig. 9–10 (friction), Fig. 11 (step), Fig. 12 (sine),
Fig. 13 (passive), the closed-loop Bode plot and the physical limits.

Each function draws with matplotlib (Agg), saves ``STEM.png``, ``STEM.svg`` and the
plotted data as ``STEM.csv`` (atomically, :func:`nseca.report.figures.save_figure`) and
returns the :class:`~nseca.report.figures.FigureFiles`. They are registered for their
experiments in :mod:`nseca.report.experiment_figures` (which also gives each figure its
paper label from the experiment registry, and writes run logs and result JSON beside it).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from nseca.report.figures import FigureFiles, save_figure  # selects the Agg backend

import matplotlib.pyplot as plt  # isort: skip


def plot_friction(result: Any, directory: str | Path, stem: str = "fig9_friction"
                  ) -> FigureFiles:
    """Fig. 9–10: measured vs commanded tension before/after compensation, and k1(F)."""
    from nseca.sim.experiments.friction import PAPER
    from nseca.sim.experiments.identification import measurable

    ident = result.identification
    lv = np.array(ident.before.levels)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 4.5))
    ax.plot(lv, lv, "k-", lw=1, label="command")
    ax.plot(lv, ident.before.loading, "rs--", label="before compensation (loading)")
    ax.plot(lv, result.after.loading, "o:", color="purple",
            label=f"after compensation, {result.controller} (loading)")
    ax.plot(lv[:-1], result.after.unloading, "^:", color="teal",
            label=f"after compensation, {result.controller} (unloading)")
    ax.set_xlabel("tension command [N]")
    ax.set_ylabel("tension sensor, trimmed mean of repeats [N]")
    ax.legend(fontsize=8)
    ax.set_title("Fig. 9: friction compensation")
    fgrid = np.linspace(1.0, lv.max() * 1.05, 200)
    lf = ident.loading
    if lf.compensation_problem() is None:
        k1_fit, unused = np.asarray(lf.friction.k1(fgrid)), ""
    else:  # Eq. 20 as fitted: Eq. 21 cannot invert it, the controller does not use it
        k1_fit, unused = lf.u * fgrid**lf.v + lf.w, " (cannot compensate: not used)"
    before = np.asarray(ident.before.loading, dtype=float)
    # per level (NaN where the identification dropped it: not a measurable tension)
    with np.errstate(divide="ignore", invalid="ignore"):
        k1_levels = np.where(measurable(before), (before - lv) / before, np.nan)
    bx.plot(before, k1_levels, "rs", label="measured k1 (Eq. 19)")
    bx.plot(fgrid, k1_fit, "r-",
            label=f"fit u={lf.u:.4g}, v={lf.v:.4g}, w={lf.w:.4g}{unused}")
    bx.plot(fgrid, PAPER["u"] * fgrid**PAPER["v"] + PAPER["w"], "k:", label="paper's fit")
    bx.set_xlabel("end tension F_c1 [N]")
    bx.set_ylabel("k1")
    bx.legend(fontsize=8)
    bx.set_title("Fig. 10: friction coefficient")
    data = {"level_n": lv, "before_loading_n": ident.before.loading,
            "after_loading_n": result.after.loading,
            "before_unloading_n": ident.before.unloading,
            "after_unloading_n": result.after.unloading, "k1_measured": k1_levels,
            "fit_f_n": fgrid, "fit_k1": k1_fit}
    return save_figure(fig, directory, stem, data=data,
                       caption="Tension command vs tension sensor before and after the "
                               "Eq. 21 compensation; fitted friction coefficient.")


def plot_step(result: Any, directory: str | Path, stem: str = "fig11_step") -> FigureFiles:
    """Fig. 11: force step response (tension sensor) with the command and the bound."""
    log = result.log
    t = log.t
    d = result.to_dict()
    fig, ax = plt.subplots(figsize=(7.5, 4.5))
    cmd = np.where(t >= d["t_command_s"] - 1e-12, d["f1_n"], d["f0_n"])
    ax.plot(t, cmd, "k--", lw=1, label="command")
    ax.plot(t, log["ctrl_force_ref"], ":", color="0.4", lw=1, label="controller reference")
    ax.plot(t, log["meas_tension"], color="C0", lw=1, label="tension sensor")
    ax.plot(t, log["ctrl_force_est"], color="C1", lw=0.8, alpha=0.7, label="estimate")
    tb = d["t_command_s"] + result.min_step_time_s
    ax.axvline(tb, color="red", lw=0.8, ls="-.", label="physical bound (min step time)")
    ax.axhspan(0.98 * d["f1_n"], 1.02 * d["f1_n"], color="0.9", zorder=0)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("tension [N]")
    ax.set_title(f"Fig. 11: step 0.6 → 20 N ({result.controller}); settling "
                 f"{d['settling_time_s']:.3f} s, overshoot {d['overshoot_n']:.3f} N")
    ax.legend(fontsize=8, loc="lower right")
    data = {"t_s": t, "command_n": cmd, "reference_n": log["ctrl_force_ref"],
            "tension_sensor_n": log["meas_tension"], "estimate_n": log["ctrl_force_est"]}
    return save_figure(fig, directory, stem, data=data,
                       caption="Step response at a fixed end; shaded: 2 % band; dash-dot: "
                               "the hardware profile's minimum step time.")


def plot_sine(result: Any, directory: str | Path, stem: str = "fig12_sine") -> FigureFiles:
    """Fig. 12: sinusoidal tracking and its error."""
    from nseca.sim.experiments.sine import READING, sine_command

    log = result.log
    t = log.t
    cmd = sine_command(t)
    y = np.asarray(log["meas_tension"])
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(7.5, 6), sharex=True)
    ax.plot(t, cmd, "k--", lw=1, label="command")
    ax.plot(t, y, color="C0", lw=1, label="tension sensor")
    ax.set_ylabel("tension [N]")
    ax.legend(fontsize=8)
    m = result.metrics
    ax.set_title(f"Fig. 12: sine tracking ({result.controller}); peak error "
                 f"{m['peak_error_n']:.3f} N raw ({m['peak_error_smoothed_n']:.3f} N "
                 f"smoothed); lag {1e3 * m['phase_lag_s']:.0f} ms (fundamental), "
                 f"{1e3 * m['rising_half_lag_s']:.0f}/{1e3 * m['falling_half_lag_s']:.0f} ms "
                 "(rising/falling half)", fontsize=9)
    bx.plot(t, y - cmd, color="C3", lw=1)
    bx.set_xlabel("time [s]")
    bx.set_ylabel("error [N]")
    bx.set_title(READING, fontsize=8)
    data = {"t_s": t, "command_n": cmd, "tension_sensor_n": y, "error_n": y - cmd}
    return save_figure(fig, directory, stem, data=data,
                       caption=f"Sinusoidal force tracking; command {READING}. Errors "
                               "on the raw tension-sensor record.")


def plot_passive(result: Any, directory: str | Path, stem: str = "fig13_passive"
                 ) -> FigureFiles:
    """Fig. 13: passive force–extension, measured vs mechanism vs Eq. 21 vs muscle; hollow
    markers where the friction law is used beyond the range it was identified on."""
    from nseca.sim.experiments.passive import IDENTIFIED_RANGE_N

    x = result.extension_m * 1e3
    order = np.argsort(result.extension_m)
    inside = result.within_identified
    m = result.metrics
    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(x[order], result.muscle_n[order], "r-", label="muscle passive (Hill)")
    ax.plot(x[order], result.mechanism_n[order], "k-", label="designed mechanism")
    ax.plot(x[order], result.eq21_n[order], "k--", lw=1,
            label="mechanism through Eq. 21 (paper's friction fit)")
    ax.plot(x[inside], result.measured_n[inside], "o", color="C0",
            label=f"measured, friction law identified (≤ {IDENTIFIED_RANGE_N[1]:g} N spring "
                  "side)")
    ax.plot(x[~inside], result.measured_n[~inside], "o", mfc="none", color="C0",
            label="measured, friction law extrapolated")
    ax.set_xlabel("passive displacement Δl [mm]")
    ax.set_ylabel("tension [N]")
    ax.set_title(f"Fig. 13: passive elasticity; RMSE vs mechanism "
                 f"{m['rmse_vs_mechanism_within_n']:.2f} N within / "
                 f"{m['rmse_vs_mechanism_beyond_n']:.2f} N beyond the identified range, vs "
                 f"Eq. 21 {m['rmse_vs_eq21_within_n']:.2f} / {m['rmse_vs_eq21_beyond_n']:.2f}"
                 f" N, vs muscle {result.rmse_vs_muscle_n:.2f} N", fontsize=8)
    ax.legend(fontsize=7)
    data = {"extension_m": result.extension_m, "measured_n": result.measured_n,
            "mechanism_n": result.mechanism_n, "eq21_n": result.eq21_n,
            "muscle_n": result.muscle_n, "applied_n": result.applied_n,
            "within_identified": result.within_identified.astype(float)}
    return save_figure(fig, directory, stem, data=data,
                       caption="Passive elasticity with the motor held: measured tension "
                               "against the designed mechanism, the mechanism through the "
                               "paper's Eq. 21 and the muscle's passive curve; hollow: "
                               "beyond the friction identification's range.")


def plot_bode(result: Any, directory: str | Path, stem: str = "bode") -> FigureFiles:
    """Closed-loop force frequency response: the small- and the large-signal sweep (gain,
    phase, the spring's peak to peak); hollow markers where the response is not a linear
    gain."""
    fig, (ax, bx, cx) = plt.subplots(3, 1, figsize=(7, 8.5), sharex=True)
    data: dict[str, Any] = {}
    for sw, color in ((result.small, "C0"), (result.large, "C1")):
        f = sw.frequencies_hz
        db = 20 * np.log10(np.maximum(sw.gain, 1e-12))
        lin = sw.linear
        label = (f"{sw.name} signal (bias {sw.bias_n:g} N, ≤ ±{float(np.max(sw.amplitude_n)):g}"
                 f" N): bandwidth {sw.bandwidth.note.split(' (')[0]}")
        ax.semilogx(f, db, "-", color=color, label=label)
        ax.semilogx(f[lin], db[lin], "o", color=color)
        ax.semilogx(f[~lin], db[~lin], "o", mfc="none", color=color)
        bx.semilogx(f, sw.phase_deg, "o-", color=color)
        cx.loglog(f, np.maximum(sw.spring_deflection_pp_m * 1e6, 1e-3), "o-", color=color)
        data.update({f"{sw.name}_frequency_hz": f, f"{sw.name}_amplitude_n": sw.amplitude_n,
                     f"{sw.name}_gain": sw.gain, f"{sw.name}_phase_deg": sw.phase_deg,
                     f"{sw.name}_fundamental_fraction": sw.fundamental_fraction,
                     f"{sw.name}_spring_deflection_pp_m": sw.spring_deflection_pp_m})
    ax.axhline(-3, color="0.5", ls=":")
    ax.set_ylabel("gain [dB]")
    ax.legend(fontsize=7)
    ax.set_title(f"closed-loop force response ({result.controller}); hollow: not a linear "
                 "gain", fontsize=9)
    bx.set_ylabel("phase [deg]")
    from nseca.sim.experiments.bode import STILL_SPRING

    cx.axhline(STILL_SPRING * 1e6, color="0.5", ls=":")
    cx.set_ylabel("spring deflection p-p [µm]")
    cx.set_xlabel("frequency [Hz]")
    return save_figure(fig, directory, stem, data=data,
                       caption="Closed-loop tension-sensor / command frequency response, "
                               "small and large signal; the spring's peak to peak shows "
                               "where the pulley sticks and the cable carries the motion.")


def plot_limits(result: Any, directory: str | Path, stem: str = "limits") -> FigureFiles:
    """The minimum step time beside the paper's reported step."""
    fig, ax = plt.subplots(figsize=(5.5, 3.5))
    names = ["min step (friction)", "min step (no friction)", "paper's step"]
    vals = [result.min_step_time_s, result.min_step_time_frictionless_s,
            result.paper_step_time_s]
    ax.barh(names, vals, color=["C0", "C0", "C3"])
    ax.set_xlabel("0.6 → 20 N step time [s]")
    ax.set_title("physical limits of the hardware profile")
    data = {"min_step_time_s": [vals[0]], "min_step_time_frictionless_s": [vals[1]],
            "paper_step_time_s": [vals[2]],
            "max_cable_speed_m_s": [result.max_cable_speed_m_s],
            "max_tension_rate_n_s": [result.max_tension_rate_n_s]}
    return save_figure(fig, directory, stem, data=data,
                       caption="Minimum step time from the hardware profile vs the paper's.")
