"""Benchmark of the force experiments: the whole paper reproduction (limits, friction,
step, sine, passive, bode; both controllers) with compiled controllers, and as baseline
the same ``step`` run with the controller driven from Python through the Controller seam
(SimulatedActuator, the hardware path). Prints JSON."""

from __future__ import annotations

import json
import time

from nseca.sim.engine import simulate
from nseca.sim.experiments import run_experiment
from nseca.sim.experiments.setup import ExperimentSetup, command_series


def main() -> None:
    setup = ExperimentSetup()
    t0 = time.perf_counter()
    run_experiment("step", setup, "improved")  # compile + identification (cached)
    warm = time.perf_counter() - t0
    out = {"warmup_s": warm, "experiments": {}}
    t_all = time.perf_counter()
    for name in ("limits", "friction", "step", "sine", "passive", "bode"):
        for c in (("paper", "improved") if name not in ("limits", "passive") else ("-",)):
            t = time.perf_counter()
            run_experiment(name, setup, "paper" if c == "-" else c)
            out["experiments"][f"{name}:{c}"] = time.perf_counter() - t
    out["reproduction_s"] = time.perf_counter() - t_all
    _, f = command_series(2.5, setup.dt, 0.17, 0.6, 20.0)
    t = time.perf_counter()
    simulate(setup.plant(), setup.controller("improved", f), 2.5, initial_tension=0.6)
    out["step_compiled_s"] = time.perf_counter() - t
    t = time.perf_counter()
    simulate(setup.plant(), setup.controller("improved", f), 2.5, initial_tension=0.6,
             compiled=False)
    out["step_python_baseline_s"] = time.perf_counter() - t
    out["speedup_compiled_vs_python"] = out["step_python_baseline_s"] / out["step_compiled_s"]
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
