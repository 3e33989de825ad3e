"""Simulation speed: the fixed-step engine vs scipy solve_ivp on the same closed loop.

Scenario: default plant (paper parts, L9 group 7, paper friction fit + rod Coulomb,
noisy sensors), fixed end, the compiled 1 kHz motor-position PID (the code a hardware
loop would run) following steps and a sine of the motor angle for 10 s.

* ``realtime_factor``: simulated s per wall s of the engine (numba compile excluded:
  one warm-up run first; best of 5, which filters other processes' load);
* ``baseline_realtime_factor``: the same closed loop with the plant integrated by
  solve_ivp (Radau, rtol 1e-10, the test reference), timed on its first
  ``baseline_duration`` seconds (the full 10 s would take minutes);
* ``ratio`` = realtime_factor / baseline_realtime_factor;
* ``accuracy_vs_radau``: tension/θ error of the engine against the Radau reference at the
  default step and the observed order (smooth plant: no friction, no clamps; full plant);
* ``batch_throughput``: simulated s per wall s of :func:`nseca.sim.batch.run_batch` over
  24 Monte Carlo variants (10 s each) on 2 worker processes, and on 1 for comparison
  (the parent is warmed up first, so forked workers inherit the compiled loop).

Prints JSON. Run: ``.venv/bin/python benchmarks/bench_sim.py``.
"""

from __future__ import annotations

import json
import os
import time

import numpy as np

from nseca.actuator import HardwareProfile, Plant
from nseca.actuator import kernels as kn
from nseca.control.position import MotorPositionController, gains_for_bandwidth
from nseca.sim.batch import perturbed_profiles, run_batch
from nseca.sim.engine import simulate
from nseca.sim.reference import simulate_reference

DURATION = 10.0
BASELINE_DURATION = 0.5


def controller(plant: Plant, duration: float) -> MotorPositionController:
    pr = plant.profile
    kp, ki, kd = gains_for_bandwidth(pr.motor_inertia_total, pr.motor.torque_constant, 30.0)
    th0 = plant.initial_state(0.6)[kn.Y.theta]
    n = round(duration / pr.control_period) + 1
    t = np.arange(n) * pr.control_period
    per_mm = pr.reducer.ratio / pr.wheel.radius / 1000.0
    ref = th0 - per_mm * np.where(t < 0.17, 0.0, np.where(t < 4.0, 12.0,
                                  6.0 + 5.0 * np.sin(2 * np.pi * (t - 4.0) / 2.0)))
    return MotorPositionController(kp, ki, kd, dt=pr.control_period,
                                   current_limit=pr.driver.current_limit, reference=ref)


def batch_job(profile: HardwareProfile, seed: int) -> float:
    plant = Plant(profile)
    log = simulate(plant, controller(plant, DURATION), DURATION, initial_tension=0.6,
                   seed=seed, substeps="auto")  # stiffer variants may need more steps
    return float(log["tension"][-1])


def accuracy() -> dict:
    """Engine vs solve_ivp Radau (rtol 1e-10) on replayed commands (60 ms position step):
    max tension/θ error at the default step and the observed order as h is halved."""
    import math

    from nseca.sim.reference import CurrentReplay, replay_reference

    out = {}
    smooth = HardwareProfile.default().replace(**{"pulley.coulomb_friction": 0.0})
    for label, plant, step in (("smooth", Plant(smooth, friction=None).ideal_sensors(), 2.0),
                               ("full", Plant().ideal_sensors(), 150.0)):
        pr = plant.profile
        kp, ki, kd = gains_for_bandwidth(pr.motor_inertia_total, pr.motor.torque_constant,
                                         30.0)
        y0 = plant.initial_state(0.6)
        ref = np.full(61, y0[kn.Y.theta])
        ref[10:] -= step
        ctl = MotorPositionController(kp, ki, kd, dt=1e-3, current_limit=3.0, reference=ref)
        i_ref = simulate(plant, ctl, 0.06, initial_state=y0)["i_ref"]
        states = replay_reference(plant, i_ref, 1e-3, y0)
        t_ref = np.array([kn.tension_of(y, plant.params, 0.0) for y in states])
        errs = {}
        for n in (3, 4, 8, 16):
            lg = simulate(plant, CurrentReplay(i_ref, 1e-3), 0.06, initial_state=y0, substeps=n)
            errs[n] = (float(np.max(np.abs(lg["tension"] - t_ref))),
                       float(np.max(np.abs(lg["theta"] - states[:, kn.Y.theta]))))
        out[label] = {
            "tension_error_default_step_n": errs[3][0], "theta_error_default_step_rad": errs[3][1],
            "tension_error_by_substeps": {str(n): e[0] for n, e in errs.items()},
            "observed_order_4_8_16": [math.log2(errs[4][0] / errs[8][0]),
                                      math.log2(errs[8][0] / errs[16][0])]}
    return out


def main() -> None:
    load_before = os.getloadavg()
    plant = Plant()
    ctl = controller(plant, DURATION)
    t0 = time.perf_counter()
    simulate(plant, ctl, 0.01, initial_tension=0.6)  # warm-up: numba compile (cached kernels)
    compile_s = time.perf_counter() - t0
    walls = []
    for _ in range(5):
        t0 = time.perf_counter()
        log = simulate(plant, ctl, DURATION, initial_tension=0.6)
        walls.append(time.perf_counter() - t0)
    wall = min(walls)
    eb = log.energy_balance()

    t0 = time.perf_counter()
    simulate_reference(plant, ctl, BASELINE_DURATION, initial_tension=0.6)
    base_wall = time.perf_counter() - t0

    variants = perturbed_profiles(HardwareProfile.default(), {
        "motor.resistance": 0.05, "motor.torque_constant": 0.03, "cable.stiffness": 0.2,
        "pulley.coulomb_friction": 0.3}, 24, seed=1)
    t0 = time.perf_counter()
    run_batch(batch_job, variants, workers=2, seed=0, progress=False)
    batch_wall2 = time.perf_counter() - t0
    t0 = time.perf_counter()
    run_batch(batch_job, variants, workers=1, seed=0, progress=False)
    batch_wall1 = time.perf_counter() - t0

    rtf = DURATION / wall
    base_rtf = BASELINE_DURATION / base_wall
    print(json.dumps({
        "scenario": "10 s closed loop, 1 kHz compiled motor-position PID, default plant",
        "plant_step_s": plant.profile.plant_step,
        "realtime_factor": rtf,
        "wall_time_s": wall,
        "compile_warmup_s": compile_s,
        "baseline": "solve_ivp Radau rtol=1e-10, same closed loop",
        "baseline_duration_s": BASELINE_DURATION,
        "baseline_realtime_factor": base_rtf,
        "ratio": rtf / base_rtf,
        "energy_relative_residual": eb["relative_residual"],
        "batch_variants": len(variants),
        "batch_workers": 2,
        "batch_throughput": len(variants) * DURATION / batch_wall2,
        "batch_throughput_one_worker": len(variants) * DURATION / batch_wall1,
        "cpu_count": os.cpu_count(),
        # other processes share the machine: 1-min load average before / after the run
        "load_average_before": load_before[0],
        "load_average_after": os.getloadavg()[0],
        "accuracy_vs_radau": accuracy(),
    }, indent=2))


if __name__ == "__main__":
    main()
