"""Ensemble throughput (issue 13 item 5): N plant variants × {identification, step, sine,
contraction} on 2 cores, against today's per-experiment functions in a plain loop.

* **measured**: :func:`nseca.sim.ensemble.run_ensemble` (``workers`` forked local
  processes; each runs every experiment of one plant; plant seeds from
  :func:`nseca.sim.batch.variant_seeds`; the nominal plant is one more member). The
  parent loads (or compiles) every kernel first by running one plant outside the timed
  region (``warmup_s``), so the forked workers inherit the compiled functions; their
  start-up is inside ``wall_s``.
* **baseline**: in this process, for each of the first ``serial_baseline_variants``
  seeds: ``ExperimentSetup(plant_seed=s)``, the identification the controller's model is
  built from (``paper``: ``IDENTIFICATIONS.get``, the staircase and the ramps;
  ``improved``: ``IDENTIFICATIONS.sliding``, the ramps, and
  ``setup.rig_identification()``), then ``run_experiment(name, setup, controller)`` for
  step, sine and contraction — timed per experiment and scaled to ``variants``
  (``serial_baseline_s``);
  ``speedup`` = serial_baseline_s / wall_s.
* ``plant_floor_s``: what the compiled plant alone costs for this work on ``workers``
  cores — the plant ticks one plant's experiments simulate (counted during the baseline,
  ``ticks_per_plant``) times the cost of one plant tick without a controller
  (``plant_tick_us``: sensing and the RK4 steps of a control period, timed in this
  process), times the plants, over the workers. No scheduling of these experiments can
  go below it; ``wall_s / plant_floor_s`` is what everything else costs.
* ``per_experiment_s``: the baseline's mean seconds per plant for each part
  (``identification`` = the friction staircase and ramps with their fits,
  ``rig_identification`` separately), so ``per_plant_s`` is their sum;
  ``ensemble_per_plant_core_s`` = wall_s · workers / plants.

Prints JSON (a fresh process; the numba on-disk cache as found). Run:
``.venv/bin/python benchmarks/bench_ensemble.py [--variants 256] [--controller improved]
[--baseline-variants 32] [--workers 2]``.
"""

from __future__ import annotations

import argparse
import json
import os
import time

EXPERIMENTS = ("identification", "step", "sine", "contraction")
TARGET_WALL_S = 30.0
#: A plant seed outside variant_seeds' range of use, for the parent's warm-up.
WARMUP_SEED = 123456789


def _member(seed: int | None, controller: str, times: dict[str, float] | None = None
            ) -> None:
    """One plant, the baseline's way (module docstring); adds seconds per part to
    ``times``."""
    from nseca.sim.experiments import run_experiment
    from nseca.sim.experiments.identification import IDENTIFICATIONS
    from nseca.sim.experiments.setup import ExperimentSetup

    t = {} if times is None else times

    def timed(name: str, fn, *args) -> None:
        t0 = time.perf_counter()
        fn(*args)
        t[name] = t.get(name, 0.0) + time.perf_counter() - t0

    setup = ExperimentSetup(plant_seed=seed)
    if controller == "improved":  # what its model is built from
        timed("identification", IDENTIFICATIONS.sliding, setup)
        timed("rig_identification", setup.rig_identification)
    else:
        timed("identification", IDENTIFICATIONS.get, setup)
    for name in EXPERIMENTS[1:]:
        timed(name, run_experiment, name, setup, controller)
    IDENTIFICATIONS.clear()  # bounded memory; every plant identifies anew anyway


def _plant_tick_seconds(n: int = 200_000) -> float:
    """Seconds per control period of the default plant alone: the tick functions' sensing
    and RK4 steps (no controller, a constant current), compiled."""
    import numba as nb
    import numpy as np

    from nseca.actuator.stepper import PlantStepper, plant_integrate, plant_sense
    from nseca.sim.experiments.setup import ExperimentSetup

    @nb.njit
    def loop(n, y, p, sp, traj, noise, hist, delays, work, n_sub, h, dt):
        meas = np.zeros(16)
        for k in range(n):
            plant_sense(k, meas, y, p, sp, traj, noise, hist, delays, n_sub, dt)
            plant_integrate(k, 0.05, 1.0, y, p, traj, work, n_sub, h)
        return y[0]

    stepper = PlantStepper(ExperimentSetup().plant(), initial_tension=1.0,
                           duration_hint=n * 1e-3 + 1.0)
    loop(10, *stepper.tick_args())
    t0 = time.perf_counter()
    loop(n, *stepper.tick_args())
    return (time.perf_counter() - t0) / n


def _count_ticks() -> list[int]:
    """Count the plant ticks of every simulation from now on (the engine's log rows)."""
    from nseca.sim import engine

    counts = [0]
    real = engine._make_log

    def counting(plant, controller, dt, n_sub, seed, log_y, *args, **kw):
        counts[0] += log_y.shape[0] - 1
        return real(plant, controller, dt, n_sub, seed, log_y, *args, **kw)

    engine._make_log = counting
    return counts


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--variants", type=int, default=256)
    ap.add_argument("--controller", default="improved", choices=("improved", "paper"))
    ap.add_argument("--baseline-variants", type=int, default=32)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    load_before = os.getloadavg()
    t_start = time.perf_counter()
    from nseca.sim.batch import variant_seeds
    from nseca.sim.ensemble import run_ensemble

    t_import = time.perf_counter() - t_start
    t0 = time.perf_counter()
    _member(WARMUP_SEED, args.controller)
    warmup = time.perf_counter() - t0

    seeds = variant_seeds(args.seed, args.variants)
    nb = min(args.baseline_variants, args.variants)
    times: dict[str, float] = {}
    ticks = _count_ticks()
    t0 = time.perf_counter()
    for s in seeds[:nb]:
        _member(s, args.controller, times)
    baseline_measured = time.perf_counter() - t0
    serial = baseline_measured * args.variants / nb
    ticks_per_plant = ticks[0] / nb
    tick_s = _plant_tick_seconds()

    t0 = time.perf_counter()
    out = run_ensemble(EXPERIMENTS, n=args.variants, controller=args.controller,
                       seed=args.seed, workers=args.workers, progress=False)
    wall = time.perf_counter() - t0
    plants = args.variants + 1  # the nominal plant is a member too
    floor = ticks_per_plant * tick_s * plants / args.workers
    faults = {k: r.faults["count"] for k, r in out.items()}
    per = {k: round(v / nb, 4) for k, v in times.items()}
    print(json.dumps({
        "benchmark": "ensemble",
        "variants": args.variants,
        "plants": plants,
        "experiments": list(EXPERIMENTS),
        "controller": args.controller,
        "workers": args.workers,
        "wall_s": round(wall, 3),
        "serial_baseline_s": round(serial, 3),
        "serial_baseline_variants": nb,
        "serial_baseline_measured_s": round(baseline_measured, 3),
        "speedup": round(serial / wall, 3),
        "per_experiment_s": per,
        "ticks_per_plant": round(ticks_per_plant),
        "plant_tick_us": round(tick_s * 1e6, 3),
        "plant_floor_s": round(floor, 3),
        "wall_over_floor": round(wall / floor, 3),
        "per_plant_s": round(sum(per.values()), 4),
        "ensemble_per_plant_core_s": round(wall * args.workers / plants, 4),
        "import_s": round(t_import, 3),
        "warmup_s": round(warmup, 3),
        "target_wall_s": TARGET_WALL_S,
        "target_met": wall <= TARGET_WALL_S,
        "faults": faults,
        "cpu_count": os.cpu_count(),
        "load_average_before": [round(x, 2) for x in load_before],
        "load_average_after": [round(x, 2) for x in os.getloadavg()],
    }, indent=2))


if __name__ == "__main__":
    main()
