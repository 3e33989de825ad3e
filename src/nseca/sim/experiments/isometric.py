"""Experiment ``isometric`` (paper §6, future work): force at fixed lengths across
activations, against the Hill model's force–length curve.

For each fiber length l_j (default 0.8–1.3·l_opt, shortened to what the mechanism's
stroke holds: :func:`default_lengths`) the cable end is fixed at the actuator
extension that stands for it, x_j = :meth:`VirtualMuscle.extension
<nseca.emulation.VirtualMuscle.extension>` (l_j) (:class:`~nseca.actuator.FixedEnd`; the
fiber projected on a rigid tendon, x_j = l_j − l_opt without pennation,
:mod:`nseca.muscle.actuator_map`) and the virtual muscle is driven through an activation
staircase (each level reached by a ``ramp`` s cosine ramp and held ``hold`` s). Per level
the tension sensor is averaged over the last ``window`` s of the hold and compared with
the force–length curve along the tendon,
s_F·F0·(a·f_l(l_j/l_opt) + f_PE(l_j/l_opt))·cos φ(l_j) (v = 0; cos φ = 1 without
pennation). ``force_scale`` defaults to the design's S (:attr:`ExperimentSetup.force_scale`),
lowered to 50 N (the design maximum, paper §3.3) over the largest isometric force of the
grid when that is less (:meth:`ExperimentSetup.render_scale`). The controller is told the
end position (fixed, as in the paper's fixed-end tests); the length the Hill model sees is
that position.
JSON: ``rmse_n`` over all (length, activation) points, ``max_error_n``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from nseca.actuator import FixedEnd
from nseca.control.force import fault_summary
from nseca.control.model import ControllerModel
from nseca.emulation import VirtualMuscle
from nseca.emulation.feasibility import check_trajectory
from nseca.errors import ParameterError
from nseca.sim.engine import simulate
from nseca.sim.experiments.contraction import RATED_FORCE, emulation_controller
from nseca.sim.experiments.setup import ExperimentSetup, check_controller, scale_report
from nseca.sim.experiments.spec import Experiment, Metric, PaperRef, Row
from nseca.sim.runlog import RunLog

LENGTHS = (0.8, 0.9, 1.0, 1.1, 1.2, 1.3)
ACTIVATIONS = (0.25, 0.5, 0.75, 1.0)
RAMP, HOLD, WINDOW, START = 0.4, 0.6, 0.2, 0.5


#: The share of the mechanism's stroke the longest default length may take: the rest is
#: the spring deflection that renders the force there.
STROKE_SHARE = 0.9


def default_lengths(setup: ExperimentSetup) -> tuple[float, ...]:
    """:data:`LENGTHS` (0.8–1.3·l_opt), or, when the longest lies beyond what the
    mechanism's stroke can hold (a short-stroke design: the brachialis' 19 mm), six evenly
    spaced lengths from 0.8·l_opt up to the fiber at :data:`STROKE_SHARE` of the stroke."""
    vm = VirtualMuscle(setup.muscle)
    l_hi = float(vm.fiber_length(STROKE_SHARE * setup.mechanism.stroke)) / vm.optimal_fiber_length
    if l_hi >= LENGTHS[-1]:
        return LENGTHS
    if l_hi <= LENGTHS[0]:
        raise ParameterError("lengths", None, f"given: the mechanism's stroke "
                             f"{setup.mechanism.stroke:.4g} m does not reach {LENGTHS[0]}·l_opt "
                             f"of {vm.name}", owner="run_isometric")
    return tuple(float(v) for v in np.linspace(LENGTHS[0], l_hi, len(LENGTHS)))


def activation_staircase(levels: np.ndarray, dt: float, *, start: float = START,
                         ramp: float = RAMP, hold: float = HOLD,
                         a0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(t, a) per tick: ``a0`` for ``start`` s, then each level reached by a cosine ramp
    of ``ramp`` s and held ``hold`` s."""
    n_lv = len(levels)
    duration = start + n_lv * (ramp + hold)
    t = np.arange(round(duration / dt) + 1) * dt
    a = np.full(t.size, float(a0))
    prev = float(a0)
    for j, lv in enumerate(levels):
        t0 = start + j * (ramp + hold)
        u = np.clip((t - t0) / ramp, 0.0, 1.0)
        s = 0.5 - 0.5 * np.cos(np.pi * u)
        m = t >= t0
        a[m] = prev + (lv - prev) * s[m]
        prev = float(lv)
    return t, a


@dataclass(frozen=True)
class IsometricResult:
    """Result of the ``isometric`` experiment."""

    controller: str
    metrics: dict[str, float]
    muscle: dict[str, Any]
    lengths_norm: np.ndarray
    activations: np.ndarray
    measured_n: np.ndarray       # (lengths, activations)
    reference_n: np.ndarray      # (lengths, activations)
    logs: tuple[RunLog, ...] = field(repr=False)
    faults: tuple[dict[str, Any], ...] = ()
    wall_time_s: float = math.nan
    #: the virtual muscle rendered (its model curves for the figure; not in the JSON)
    virtual_muscle: Any = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict[str, Any]:
        return {"experiment": "isometric", "controller": self.controller, **self.metrics,
                "muscle": self.muscle, "lengths_norm": self.lengths_norm,
                "activations": self.activations, "measured_n": self.measured_n,
                "reference_n": self.reference_n, "faults": list(self.faults),
                "wall_time_s": self.wall_time_s,
                "reference": "s_F·F0·(a·f_l + f_PE)·cos φ along the tendon at the fixed "
                             "length (v = 0)",
                "metric_source": "tension sensor (BSLS-1), mean of the last "
                                 f"{WINDOW} s of each hold"}


def run_isometric(setup: ExperimentSetup | None = None, controller: str = "paper", *,
                  lengths: Any = None, activations: Any = ACTIVATIONS,
                  force_scale: float | None = None, ramp: float = RAMP, hold: float = HOLD,
                  model: ControllerModel | None = None, seed: int | None = None
                  ) -> IsometricResult:
    """The ``isometric`` experiment (module docstring). ``lengths``: fiber lengths in units
    of l_opt (mapped to actuator extensions by :meth:`VirtualMuscle.extension`)."""
    setup = ExperimentSetup() if setup is None else setup
    check_controller(controller)
    if lengths is None:
        lengths = default_lengths(setup)
    ln = np.asarray(lengths, dtype=float)
    av = np.asarray(activations, dtype=float)
    if ln.ndim != 1 or ln.size < 1 or np.any(~np.isfinite(ln)) or np.any(ln <= 0):
        raise ParameterError("lengths", lengths, "fiber lengths > 0 in units of l_opt")
    if av.ndim != 1 or av.size < 1 or np.any(~np.isfinite(av)) or np.any(av < 0) \
            or np.any(av > 1):
        raise ParameterError("activations", activations, "activations in [0, 1]")
    if not (math.isfinite(ramp) and ramp > 0 and math.isfinite(hold) and hold > WINDOW):
        raise ParameterError("ramp/hold", (ramp, hold), f"ramp > 0 s, hold > {WINDOW} s")
    base = VirtualMuscle(setup.muscle)
    l_min = base.muscle.constants.lmin  # a pennated fiber's shortest length (0 without)
    if np.any(ln * base.optimal_fiber_length < l_min):
        raise ParameterError("lengths", lengths, f"fiber lengths ≥ {base.name}'s shortest, "
                             f"{l_min / base.optimal_fiber_length:.4g}·l_opt")
    x = base.extension(ln * base.optimal_fiber_length)
    grid = np.asarray(base.isometric_force(x[:, None], av[None, :]))
    s_f = (setup.render_scale(RATED_FORCE / float(grid.max())) if force_scale is None
           else force_scale)
    vm = VirtualMuscle(setup.muscle, force_scale=s_f)
    ref = grid * s_f
    f_lim = setup.safety().max_tension
    check_trajectory(setup.profile, setup.mechanism, np.arange(x.size, dtype=float), x,
                     ref.max(axis=1), force_limit=f_lim, what="isometric lengths",
                     check_speed=False)
    # start each length at its passive force or a small activation (a taut cable)
    a0 = float(min(0.05, av.min()))
    t, act = activation_staircase(av, setup.dt, ramp=ramp, hold=hold, a0=a0)
    duration = float(t[-1])
    meas = np.zeros((x.size, av.size))
    logs, faults = [], []
    wall = 0.0
    for j, xj in enumerate(x):
        plant = setup.plant(FixedEnd(float(xj)))
        ctl = emulation_controller(setup, controller, vm, act, model=model,
                                   end_position=np.full(t.size, float(xj)))
        f0 = max(float(vm.isometric_force(xj, act[0])), 0.3)
        y0 = plant.initial_state(f0)
        log = simulate(plant, ctl, duration, initial_state=y0,
                       seed=int(setup.seed if seed is None else seed) + j,
                       meta={"experiment": "isometric", "config": controller,
                             "length_norm": float(ln[j])})
        wall += float(log.meta.get("wall_time", 0.0))
        y = np.asarray(log["meas_tension"])
        for q in range(av.size):
            t_end = START + (q + 1) * (ramp + hold)
            sel = (log.t > t_end - WINDOW - 1e-9) & (log.t <= t_end + 1e-9)
            meas[j, q] = float(np.nanmean(y[sel]))
        logs.append(log)
        faults.append(fault_summary(log))
    e = meas - ref
    metrics = {"rmse_n": float(np.sqrt(np.mean(e**2))), "max_error_n": float(np.max(np.abs(e))),
               "force_scale": float(s_f), "peak_reference_n": float(ref.max())}
    return IsometricResult(controller=controller, metrics=metrics,
                           muscle={**vm.to_dict(), **scale_report(setup, s_f)},
                           lengths_norm=ln, activations=av, measured_n=meas, reference_n=ref,
                           logs=tuple(logs), faults=tuple(faults), wall_time_s=wall,
                           virtual_muscle=vm)


EXPERIMENT = Experiment(
    name="isometric", title="Isometric contractions against the force–length curve",
    runner=run_isometric, result=IsometricResult, virtual_muscle=True,
    paper=PaperRef(
        "§6 (future work)", answers="§6, future work",
        summary=(
            "Not done in the paper: its conclusion names isometric contractions as "
            "follow-up work.")),
    metrics=(
        Metric("rmse_n", "N", "RMS of the held tension against s_F·F0·(a·f_l + f_PE)·cos φ "
               "over all (length, activation) points",
               label="RMSE vs the force–length curve"),
        Metric("max_error_n", "N", "the largest of those errors",
               label="Max error vs the force–length curve"),
        Metric("force_scale", "", "the muscle's force scale s_F", better="none",
               label="Force scale s_F"),
        Metric("peak_reference_n", "N", "the largest isometric force of the grid",
               better="none",
               label="Peak isometric force of the grid"),
    ),
    rows=(Row("rmse_n"),))
