"""The soft real-time host loop against the device emulator (issue 14 item 6): 60 s of
closed loop at 1 kHz over a real pseudo-terminal.

* **measured**: ``nseca emulate`` (its own process: the plant in real time behind a pty,
  the board's C state machine) and, here, :func:`nseca.sim.realtime.run_realtime` with the
  ``paper`` force controller (nominal model) tracking the sine experiment's command
  (2.5 N + 22 N·(1 − cos 2πt/4 s)/2) for ``--seconds`` s: the tick's lateness after its
  deadline (jitter), missed deadlines (a command sent after the next tick's deadline),
  samples lost on the link, the loop's compute time (wake to command sent).
* **baseline**: what one writes by hand — ``time.sleep(period)`` after each tick's work
  (the same controller step on a fixed sample) for ``--baseline-seconds`` s, its
  lateness against the ideal grid ``t0 + k·period`` (sleep-based loops drift: the
  lateness grows) and against the previous tick (``period jitter``).

Goal on this 2-core machine: p99 jitter ≤ 100 µs, no sample lost, missed deadlines
≤ 0.1 %. Prints JSON. Run: ``.venv/bin/python benchmarks/bench_realtime.py
[--seconds 60] [--no-realtime]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time
from pathlib import Path

TARGET_P99_JITTER_S = 100e-6
TARGET_MISSED_FRACTION = 1e-3


def _start_emulator(seconds: float) -> tuple[subprocess.Popen, str]:
    exe = Path(sys.executable).with_name("nseca")
    proc = subprocess.Popen([str(exe), "emulate", "--duration", f"{seconds + 15:g}",
                             "--initial-tension", "2.5"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    line = proc.stdout.readline()
    if not line.startswith("pty: "):
        proc.kill()
        raise SystemExit(f"nseca emulate did not print its pty: {line!r} "
                         f"{proc.stderr.read()[-2000:]}")
    return proc, line.split(":", 1)[1].strip()


def _controller(setup, seconds: float):
    import numpy as np

    from nseca.sim.experiments.sine import sine_command

    t = np.arange(round(seconds / setup.dt) + 1) * setup.dt
    return setup.controller("paper", sine_command(t), model=setup.nominal_model())


def _baseline(ctl, period: float, seconds: float) -> dict[str, float]:
    from nseca.interface import SensorSample
    from nseca.pacing import percentile

    s = SensorSample(0.0, 0.004, 0.0, 0.0, 2.5)
    ctl.reset(s)
    n = round(seconds / period)
    lateness, gaps = [], []
    t0 = time.monotonic()
    last = t0
    for k in range(n):
        ctl.step(SensorSample(k * period, 0.004, 0.0, 0.0, 2.5))
        time.sleep(period)
        now = time.monotonic()
        lateness.append(now - (t0 + (k + 1) * period))
        gaps.append(abs(now - last - period))
        last = now
    return {"baseline_ticks": n,
            "baseline_p99_jitter_s": percentile(gaps, 99),
            "baseline_final_drift_s": lateness[-1],
            "baseline_missed_deadlines": sum(1 for x in lateness if x > period)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--baseline-seconds", type=float, default=5.0)
    ap.add_argument("--no-realtime", action="store_true")
    args = ap.parse_args()

    from nseca.device import DeviceLink, HardwareActuator
    from nseca.device.link import open_port
    from nseca.sim.experiments.setup import ExperimentSetup
    from nseca.sim.realtime import run_realtime

    setup = ExperimentSetup()
    period = setup.dt
    base = _baseline(_controller(setup, args.baseline_seconds), period,
                     args.baseline_seconds)
    proc, path = _start_emulator(args.seconds)
    try:
        act = HardwareActuator(DeviceLink(open_port(path)), setup.profile)
        act.connect()
        act.arm()
        res = run_realtime(act, _controller(setup, args.seconds), args.seconds,
                           period=period, realtime=not args.no_realtime)
        act.close()
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    loop, link = res.loop, res.link
    missed_fraction = loop.missed_deadlines / max(loop.ticks, 1)
    out = {
        "period_s": period, "ticks": loop.ticks,
        "p50_jitter_s": loop.p50_jitter_s, "p99_jitter_s": loop.p99_jitter_s,
        "max_jitter_s": loop.max_jitter_s, "missed_deadlines": loop.missed_deadlines,
        "missed_fraction": missed_fraction, "samples_lost": link["lost"],
        "samples": link["samples"], "duplicated": link["duplicated"],
        "bad_frames": link["bad_frames"], "stale_ticks": loop.stale_ticks,
        "loop_compute_p99_s": loop.loop_compute_p99_s,
        "p99_sample_latency_s": loop.p99_sample_latency_s,
        "max_sample_latency_s": loop.max_sample_latency_s,
        "realtime_priority": loop.realtime_priority, "stop_reason": res.stop_reason,
        **base,
        "goal": {"p99_jitter_s": TARGET_P99_JITTER_S, "samples_lost": 0,
                 "missed_fraction": TARGET_MISSED_FRACTION},
        "goal_met": bool(loop.p99_jitter_s <= TARGET_P99_JITTER_S and link["lost"] == 0
                         and missed_fraction <= TARGET_MISSED_FRACTION
                         and res.stop_reason is None),
        "load_average": os.getloadavg()[0],
        "cpus": os.cpu_count(),
    }
    print(json.dumps({k: (None if isinstance(v, float) and math.isnan(v) else v)
                      for k, v in out.items()}, indent=1))


if __name__ == "__main__":
    main()
