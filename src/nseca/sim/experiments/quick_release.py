"""Experiment ``quick-release`` (paper §6, future work): force–velocity of the virtual
muscle.

The cable end carries a 0.2 kg mass pulled by an external load
(:class:`~nseca.actuator.ExternalForce`) through a 200 N·s/m damper. The damper is part of
the rig, not of the muscle: a force-controlled actuator rendering the steep force–velocity
curve (dF/dv ≈ 450 N·s/m here) against a light free mass is an impedance-rendering loop
whose lag makes it ring; the damper keeps the coupled system calm, and the comparison
uses the measured tension and velocity, so it does not enter the reference.

The muscle (at l_opt, x = 0) is activated to full activation while the load follows its
isometric force, so the end stays put; at ``t_release`` the load drops to a fraction f of
it (a 5 ms step) and the actuator, rendering s_F·(a·f_l·f_v + f_PE)·F0·cos φ (the force
along the tendon; cos φ = 1 without pennation) from its **measured** length and velocity
(sensors only: the controller is not told the motion), shortens until the muscle's force
equals the load — the isotonic velocity plateau.

Per release f, over the plateau window: mean tension sensor F, mean shortening velocity v
and extension x of the end (the rig's), and the Hill reference at that (x, v):
F_H = s_F·F0·(f_l(l_m)·f_v(v_m) + f_PE(l_m))·cos φ (a = 1), with the fiber length
l_m(x) and velocity v_m = σ·v·cos φ of the actuator map (:mod:`nseca.muscle.actuator_map`;
l_m = l_opt + x, v_m = σ·v without pennation). JSON: ``rmse_n`` of F − F_H over the
releases, ``velocity_rmse_m_s`` of v against the Hill model's velocity for the measured
force, the isometric force before each release, and the ringing in the window
(``plateau_velocity_std_m_s``, ``plateau_tension_std_n``): with the stick band and the
steep rendered f_v the loop hunts around the plateau (≈ 15 Hz), so the plateau values are
window means.

Scales (reported): ``force_scale`` so the isometric force at l_opt is ``iso_force`` (20 N),
or the design's S if that is less (:meth:`ExperimentSetup.render_scale`; the isometric
force is then below 20 N);
``time_scale`` σ so the smallest fraction's Hill velocity (as a cable velocity, the fiber's
over cos φ at rest) needs ≤ 80 % of the motor's no-load cable speed (BIClong's real
v_max = 10·l_opt/s = 1.16 m/s is 35× what the motor reels; the emulated muscle is σ
times slower, its force–velocity curve the same in normalized velocity).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nseca.actuator import ExternalForce
from nseca.control.force import fault_summary
from nseca.control.model import ControllerModel
from nseca.emulation import EstimatorSettings, VirtualMuscle
from nseca.emulation.feasibility import TIME_SCALES
from nseca.errors import DomainError, ParameterError
from nseca.hardware.limits import max_cable_speed
from nseca.sim.engine import simulate
from nseca.sim.experiments.contraction import emulation_controller
from nseca.sim.experiments.setup import ExperimentSetup, check_controller, scale_report
from nseca.sim.experiments.spec import Experiment, Metric, PaperRef, Row
from nseca.sim.runlog import RunLog

FRACTIONS = (0.9, 0.8, 0.7, 0.6)
ISO_FORCE = 20.0
A0, T_ON, T_RAMP, T_RELEASE, T_AFTER = 0.1, 0.2, 0.5, 1.5, 1.0
#: plateau window after the release [s]
WINDOW = (0.3, 0.8)
MASS, DAMPING, STEP = 0.2, 200.0, 0.005
SPEED_USE = 0.8


@dataclass(frozen=True)
class QuickReleaseResult:
    """Result of the ``quick-release`` experiment."""

    controller: str
    metrics: dict[str, float]
    muscle: dict[str, Any]
    fractions: np.ndarray
    isometric_n: np.ndarray        # tension sensor before each release
    isometric_reference_n: np.ndarray
    force_n: np.ndarray            # plateau tension sensor
    velocity_m_s: np.ndarray       # plateau end velocity (shortening < 0)
    length_m: np.ndarray           # plateau mean extension
    reference_n: np.ndarray        # Hill at the measured (l, v)
    hill_velocity_m_s: np.ndarray  # Hill velocity for the measured force
    logs: tuple[RunLog, ...] = field(repr=False)
    faults: tuple[dict[str, Any], ...] = ()
    wall_time_s: float = math.nan
    #: the virtual muscle rendered (its model curves for the figure; not in the JSON)
    virtual_muscle: Any = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        return {"experiment": "quick-release", "controller": self.controller, **self.metrics,
                "muscle": self.muscle, "fractions": self.fractions,
                "isometric_n": self.isometric_n,
                "isometric_reference_n": self.isometric_reference_n,
                "force_n": self.force_n, "velocity_m_s": self.velocity_m_s,
                "length_m": self.length_m, "reference_n": self.reference_n,
                "hill_velocity_m_s": self.hill_velocity_m_s, "faults": list(self.faults),
                "wall_time_s": self.wall_time_s,
                "reference": "s_F·F0·(f_l·f_v + f_PE)·cos φ along the tendon at the "
                             "measured plateau length and velocity, a = 1",
                "metric_source": "tension sensor (BSLS-1) and the rig's end velocity, means "
                                 f"over {WINDOW[0]}–{WINDOW[1]} s after the release"}


def _ramp(t: np.ndarray, t0: float, width: float) -> np.ndarray:
    u = np.clip((t - t0) / width, 0.0, 1.0)
    return 0.5 - 0.5 * np.cos(np.pi * u)


def run_quick_release(setup: ExperimentSetup | None = None, controller: str = "paper", *,
                      fractions: Any = FRACTIONS, iso_force: float = ISO_FORCE,
                      time_scale: float | None = None, model: ControllerModel | None = None,
                      estimator: EstimatorSettings | None = None, seed: int | None = None
                      ) -> QuickReleaseResult:
    """The ``quick-release`` experiment (module docstring)."""
    setup = ExperimentSetup() if setup is None else setup
    check_controller(controller)
    fr = np.asarray(fractions, dtype=float)
    if fr.ndim != 1 or fr.size < 1 or np.any(~np.isfinite(fr)) or np.any(fr <= 0.2) \
            or np.any(fr >= 1.0):
        raise ParameterError("fractions", fractions, "load fractions in (0.2, 1)")
    f_lim = setup.safety().max_tension
    if not (math.isfinite(iso_force) and 1.0 <= iso_force <= 0.9 * f_lim):
        raise ParameterError("iso_force", iso_force, f"in [1, {0.9 * f_lim:.4g}] N")
    base = VirtualMuscle(setup.muscle)
    s_f = setup.render_scale(iso_force / float(base.isometric_force(0.0, 1.0)))
    m = base.muscle
    v_n = float(np.max(np.abs(m.force_velocity_inverse(fr, 1.0))))
    # the cable velocity of that fiber velocity at rest (ẋ = v_m/cos φ; σ = 1)
    v_real = float(base.actuator_velocity(0.0, v_n * m.params.max_contraction_velocity
                                          * m.params.optimal_fiber_length))
    v_cable = SPEED_USE * max_cable_speed(setup.profile, iso_force)
    if time_scale is None:
        ok = [s for s in TIME_SCALES if v_real / s <= v_cable]
        if not ok:
            raise DomainError(f"quick-release: the Hill velocity {v_real:.4g} m/s needs a "
                              f"slow-down beyond {TIME_SCALES[-1]:g}")
        sigma = ok[0]
    else:
        sigma = float(time_scale)
        if v_real / sigma > v_cable:
            raise DomainError(f"quick-release: at time_scale {sigma:g} the release to "
                              f"{fr.min():g}·F_iso needs {v_real / sigma * 1e3:.4g} mm/s, "
                              f"above {SPEED_USE:g} × the motor's cable speed "
                              f"({v_cable * 1e3:.4g} mm/s)")
    vm = VirtualMuscle(setup.muscle, force_scale=s_f, time_scale=sigma)
    dt = setup.dt
    duration = T_RELEASE + T_AFTER
    t = np.arange(round(duration / dt) + 1) * dt
    act = A0 + (1.0 - A0) * _ramp(t, T_ON, T_RAMP)
    f_iso_t = np.asarray(vm.isometric_force(np.zeros_like(t), act))
    f_iso = float(f_iso_t[-1])
    tg = np.arange(round((duration + 0.5) / 1e-3) + 1) * 1e-3
    a_g = A0 + (1.0 - A0) * _ramp(tg, T_ON, T_RAMP)
    f_g = np.asarray(vm.isometric_force(np.zeros_like(tg), a_g))
    iso_m, iso_r, fm, vmeas, lm, fref, vh, logs, faults = ([] for _ in range(9))
    v_std, f_std = [], []
    wall = 0.0
    for j, f in enumerate(fr):
        load_f = f_g * (1.0 - (1.0 - f) * _ramp(tg, T_RELEASE, STEP))
        load = ExternalForce(force=(tg, load_f), mass=MASS, damping=DAMPING)
        plant = setup.plant(load)
        ctl = emulation_controller(setup, controller, vm, act, model=model, estimator=estimator)
        y0 = plant.initial_state(float(f_iso_t[0]))
        log = simulate(plant, ctl, duration, initial_state=y0,
                       seed=int(setup.seed if seed is None else seed) + j,
                       meta={"experiment": "quick-release", "config": controller,
                             "fraction": float(f)})
        wall += float(log.meta.get("wall_time", 0.0))
        y = np.asarray(log["meas_tension"])
        x = np.asarray(log["x_end"])
        v = np.asarray(log["v_end"])
        pre = (log.t > T_RELEASE - 0.3) & (log.t <= T_RELEASE)
        win = (log.t > T_RELEASE + WINDOW[0]) & (log.t <= T_RELEASE + WINDOW[1])
        iso_m.append(float(np.nanmean(y[pre])))
        iso_r.append(float(vm.isometric_force(float(np.mean(x[pre])), 1.0)))
        fm.append(float(np.nanmean(y[win])))
        vmeas.append(float(np.mean(v[win])))
        lm.append(float(np.mean(x[win])))
        v_std.append(float(np.std(v[win])))
        f_std.append(float(np.nanstd(y[win])))
        fref.append(float(vm.forces(lm[-1], vmeas[-1], 1.0).total))
        # Hill velocity for the measured force at that length:
        # f_v = (F/(s_F·F0·cos φ) − f_PE)/f_l, then the cable velocity v_m/(σ·cos φ)
        p = m.params
        lf = float(vm.fiber_length(lm[-1]))
        ln = lf / p.optimal_fiber_length
        fl = float(m.active_force_length(ln))
        fpe = float(m.passive_force_length(ln))
        cos = float(vm.cos_pennation(lf))
        fv = max((fm[-1] / (vm.max_isometric_force * cos) - fpe) / fl, 0.0)
        vh.append(float(vm.actuator_velocity(
            lm[-1], float(m.force_velocity_inverse(fv, 1.0)) * p.max_contraction_velocity
            * p.optimal_fiber_length)))
        logs.append(log)
        faults.append(fault_summary(log))
    fm_a, fref_a = np.array(fm), np.array(fref)
    e = fm_a - fref_a
    ev = np.array(vmeas) - np.array(vh)
    metrics = {"rmse_n": float(np.sqrt(np.mean(e**2))), "max_error_n": float(np.max(np.abs(e))),
               "velocity_rmse_m_s": float(np.sqrt(np.mean(ev**2))),
               "isometric_rmse_n": float(np.sqrt(np.mean((np.array(iso_m)
                                                          - np.array(iso_r)) ** 2))),
               "plateau_velocity_std_m_s": float(np.mean(v_std)),
               "plateau_tension_std_n": float(np.mean(f_std)),
               "isometric_force_n": f_iso, "force_scale": float(s_f),
               "time_scale": float(sigma)}
    return QuickReleaseResult(
        controller=controller, metrics=metrics,
        muscle={**vm.to_dict(), **scale_report(setup, s_f)}, fractions=fr,
        isometric_n=np.array(iso_m), isometric_reference_n=np.array(iso_r), force_n=fm_a,
        velocity_m_s=np.array(vmeas), length_m=np.array(lm), reference_n=fref_a,
        hill_velocity_m_s=np.array(vh), logs=tuple(logs), faults=tuple(faults),
        wall_time_s=wall, virtual_muscle=vm)


EXPERIMENT = Experiment(
    name="quick-release", title="Quick release against the force–velocity curve",
    runner=run_quick_release, result=QuickReleaseResult, virtual_muscle=True,
    paper=PaperRef(
        "§6 (future work)", answers="§6, future work",
        summary=(
            "Not done in the paper: its conclusion names the rapid-release test as "
            "follow-up work, and §5.4 says the force–velocity behaviour was not "
            "studied.")),
    metrics=(
        Metric("rmse_n", "N", "RMS of the plateau tension against the Hill force at the "
               "measured plateau length and velocity, over the releases",
               label="RMSE vs the force–velocity curve"),
        Metric("max_error_n", "N", "the largest of those errors",
               label="Max error vs the force–velocity curve"),
        Metric("velocity_rmse_m_s", "m/s", "RMS of the plateau velocity against the Hill "
               "velocity for the measured force",
               label="RMSE of the plateau velocity"),
        Metric("isometric_rmse_n", "N", "RMS of the tension before each release against the "
               "isometric force",
               label="RMSE of the isometric tension before release"),
        Metric("plateau_velocity_std_m_s", "m/s", "the velocity's ringing in the plateau "
               "window (mean standard deviation)",
               label="Velocity ringing in the plateau"),
        Metric("plateau_tension_std_n", "N", "the tension's ringing in the plateau window",
               label="Tension ringing in the plateau"),
        Metric("isometric_force_n", "N", "the isometric force before the releases",
               better="none",
               label="Isometric force before release"),
        Metric("force_scale", "", "the muscle's force scale s_F", better="none",
               label="Force scale s_F"),
        Metric("time_scale", "", "how many times slower the muscle is", better="none",
               label="Muscle slowed by"),
    ),
    rows=(Row("rmse_n"),))
