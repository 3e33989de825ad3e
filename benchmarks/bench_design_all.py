"""Benchmark of ``nseca design --all`` on a model of 100 Thelen muscles (issue 17: ≤ 10 s
on 2 cores). Prints JSON.

The model is OpenSim's 92-muscle gait2392 (tests/data/opensim) with its first 8 muscles
copied under new names: 100 muscles. Measured:

- ``command_s``: ``nseca design --all --osim MODEL --json`` as a user runs it (a fresh
  process: Python, nseca and OpenSim start-up included; every muscle's fit range from the
  model's motion, its design with the default 4 starts, the rows printed);
- ``baseline_s``: what a user would write by hand with OpenSim and the library: for each
  muscle, its fiber lengths over its default coordinate from OpenSim's own
  ``equilibrateMuscles`` at every 1° pose (all muscles at activation 0.01, other
  coordinates at their defaults, as nseca's fit range is defined), then
  ``optimize_design`` on that range, one muscle after the other in one process.

Needs the ``opensim`` package.
"""

from __future__ import annotations

import contextlib
import copy
import json
import math
import os
import subprocess
import sys
import tempfile
import time
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
GAIT = ROOT / "tests" / "data" / "opensim" / "subject01_gait2392_scaled.osim"
N_MUSCLES = 100


def model_of(n: int, path: Path) -> Path:
    """gait2392 with its first muscles copied (``<name>_copy``) up to ``n`` muscles."""
    tree = ET.parse(GAIT)
    objs = tree.getroot().find("Model/ForceSet/objects")
    muscles = [e for e in objs if e.tag == "Thelen2003Muscle"]
    for e in muscles[: n - len(muscles)]:
        dup = copy.deepcopy(e)
        dup.set("name", e.get("name") + "_copy")
        objs.append(dup)
    tree.write(path)
    return path


def run_command(model: Path) -> tuple[float, dict]:
    env = dict(os.environ, PYTHONWARNINGS="ignore")
    t = time.perf_counter()
    cmd = [sys.executable, "-c", "import sys; from nseca.cli import main; sys.exit(main())",
           "design", "--all", "--osim", str(model), "--json"]
    proc = subprocess.run(cmd, capture_output=True, text=True, env=env,
                          check=False)
    seconds = time.perf_counter() - t
    if proc.returncode not in (0, 2):
        raise SystemExit(f"nseca design --all failed ({proc.returncode}): {proc.stderr}")
    return seconds, json.loads(proc.stdout)


def baseline(model: Path) -> float:
    """The hand-written loop (module docstring)."""
    import opensim

    from nseca.activation.opensim_so import _quiet_opensim, load_model
    from nseca.design import FitRange, optimize_design
    from nseca.design.motion import SWEEP_ACTIVATION, sweep_muscle
    from nseca.errors import NsecaError
    from nseca.muscle import actuator_map, load_osim

    t = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ours = load_osim(model)
    osm, _ = load_model(model, quiet=True)
    with _quiet_opensim(opensim, True):
        state = osm.initSystem()
    coords = osm.getCoordinateSet()
    muscles = osm.getMuscles()
    for i in range(muscles.getSize()):
        m = muscles.get(i)
        name = m.getName()
        # the coordinate and motion of nseca's definition (its geometry only, cheap)
        sw = sweep_muscle(name, model)
        c = coords.get(sw.coordinate)
        fiber = []
        with _quiet_opensim(opensim, True):
            for deg in sw.angle_deg:
                for j in range(coords.getSize()):
                    cj = coords.get(j)
                    cj.setValue(state, cj.getDefaultValue(), False)
                c.setValue(state, math.radians(float(deg)))
                for j in range(muscles.getSize()):
                    muscles.get(j).setActivation(state, SWEEP_ACTIVATION)
                osm.equilibrateMuscles(state)
                fiber.append(m.getFiberLength(state))
        mu = ours[name]
        x = actuator_map.extension_from_fiber(mu.params, np.asarray(fiber),
                                              mu.params.optimal_fiber_length)
        hi = float(np.max(x))
        if hi <= 0:
            continue
        with contextlib.suppress(NsecaError):  # an infeasible muscle: the loop goes on
            optimize_design(mu, FitRange(0.0, hi, "baseline"))
    return time.perf_counter() - t


def main() -> None:
    with tempfile.TemporaryDirectory() as tmp:
        model = model_of(N_MUSCLES, Path(tmp) / "gait100.osim")
        seconds, doc = run_command(model)
        base = baseline(model)
    out = {"muscles": len(doc["muscles"]), "summary": doc["summary"],
           "cpu_count": os.cpu_count(), "command_s": seconds, "target_s": 10.0,
           "meets_target": seconds <= 10.0, "baseline_s": base,
           "speedup_vs_baseline": base / seconds}
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
