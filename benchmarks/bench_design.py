"""Benchmark of the design layer; prints JSON.

- ``optimize_one``: one optimized design (BIClong, default range, realistic envelope);
  target ≤ 1 s.
- ``optimize_all_arm26``: all six arm26 muscles in one call (``design_all``); target ≤ 10 s.
- baselines in the same run: the paper's L9 test (nine exact evaluations), and a naive
  ``scipy.optimize.minimize`` (SLSQP, same starts and constraints) whose objective goes
  through the exact API (``tension_from_extension`` at every evaluation) instead of the
  parametric curve; its RMSE shows what the parametric shortcut costs in accuracy.

Run: ``.venv/bin/python benchmarks/bench_design.py``
"""

from __future__ import annotations

import json
import statistics
import time

import numpy as np
from scipy.optimize import minimize

from nseca.design import (
    DesignBounds,
    default_fit_range,
    design_all,
    evaluate_fit,
    l9_test,
    optimize_design,
    passive_force,
)
from nseca.mechanism import TriangularSpringMechanism
from nseca.muscle import ARM26_MUSCLES, get_muscle


def timed(fn, repeat: int) -> tuple[float, object]:
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def naive_exact_slsqp(muscle, bounds: DesignBounds, n_starts: int = 4, seed: int = 0):
    """SLSQP on the exact API: every objective evaluation inverts Eq. 14 point by point."""
    fr = default_fit_range(muscle)
    dl = fr.grid()
    tf = passive_force(muscle, dl)
    lo = np.array([bounds.k_min, bounds.a_min, bounds.b_min])
    span = np.array([bounds.k_max, bounds.a_max, bounds.b_max]) - lo
    c = bounds.c_min

    def mech(x):
        k, a, b = lo + np.clip(x, 0, 1) * span
        return TriangularSpringMechanism(k, a, b, c)

    def objective(x):
        m = mech(x)
        f = m.tension_from_extension(np.minimum(dl, m.stroke))
        return float(np.mean((f - tf) ** 2)) / float(np.mean(tf**2))

    cons = [{"type": "ineq", "fun": lambda x: (mech(x).stroke - fr.hi) / fr.hi},
            {"type": "ineq", "fun": lambda x: (bounds.capacity - float(
                mech(x).tension_from_extension(min(fr.hi, mech(x).stroke)))) / bounds.capacity}]
    rng = np.random.default_rng(seed)
    starts = [np.full(3, 0.5), *rng.random((n_starts - 1, 3))]
    best = None
    for x0 in starts:
        r = minimize(objective, x0, method="SLSQP", bounds=[(0, 1)] * 3, constraints=cons,
                     options={"maxiter": 300, "ftol": 1e-14})
        if best is None or r.fun < best.fun:
            best = r
    m = mech(best.x)
    return evaluate_fit(m, dl, tf).rmse


def main() -> None:
    bic = get_muscle("BIClong")
    muscles = {n: get_muscle(n) for n in ARM26_MUSCLES}
    bounds = DesignBounds.realistic()
    t0 = time.perf_counter()
    optimize_design(bic)  # warm-up (imports, caches)
    t_first = time.perf_counter() - t0
    t_one, one = timed(lambda: optimize_design(bic, bounds=bounds), 5)
    t_all, all_ = timed(lambda: design_all(muscles, bounds=bounds), 2)
    t_l9, l9 = timed(lambda: l9_test(bic), 5)
    t_naive, naive_rmse = timed(lambda: naive_exact_slsqp(bic, bounds), 1)
    print(json.dumps({
        "optimize_one": {"muscle": "BIClong", "seconds": t_one, "target_seconds": 1.0,
                         "first_call_seconds": t_first, "met": t_one <= 1.0,
                         "rmse_N": one.rmse, "k": one.k, "a": one.a, "b": one.b, "c": one.c},
        "optimize_all_arm26": {"muscles": len(all_), "seconds": t_all, "target_seconds": 10.0,
                               "met": t_all <= 10.0,
                               "rmse_N": {d.muscle: d.rmse for d in all_}},
        "baseline_l9": {"seconds": t_l9, "best_group": l9.best,
                        "best_rmse_N": l9.best_group.metrics.rmse,
                        "rmse_ratio_l9_over_optimized": l9.best_group.metrics.rmse / one.rmse},
        "baseline_naive_exact_slsqp": {"seconds": t_naive, "rmse_N": naive_rmse,
                                       "speedup_of_optimize_one": t_naive / t_one},
    }, indent=2))


if __name__ == "__main__":
    main()
