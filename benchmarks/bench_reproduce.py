"""End-to-end time of ``nseca reproduce`` (issue 7: ≤ 60 s on a 2-core machine).

Runs the command as ``make demo`` does — a fresh process, cold numba caches excluded only
by what is already on disk — into a temporary folder, and, as the baseline in the same
run, one experiment (``nseca experiment step``) in its own fresh process. Prints JSON:
total seconds, the per-stage seconds from ``summary.json``, the baseline's seconds, their
ratio, the target and whether it is met, and the machine's load average.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

TARGET_S = 60.0


def _nseca(*args: str) -> float:
    exe = Path(sys.executable).with_name("nseca")
    t0 = time.perf_counter()
    subprocess.run([str(exe), *args], check=True, stdout=subprocess.DEVNULL,
                   stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> None:
    load_before = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        baseline = _nseca("experiment", "step", "--json")
        total = _nseca("reproduce", "--out", str(Path(tmp) / "report"))
        summary = json.loads((Path(tmp) / "report" / "summary.json").read_text())
    stages = {k: round(v["seconds"], 3) for k, v in summary["stages"].items()}
    print(json.dumps({
        "benchmark": "reproduce",
        "seconds": round(total, 3),
        "target_s": TARGET_S,
        "met": total <= TARGET_S,
        "failed_stages": summary["failed_stages"],
        "stage_seconds": stages,
        "baseline": "nseca experiment step (one experiment, fresh process)",
        "baseline_seconds": round(baseline, 3),
        "ratio_to_baseline": round(total / baseline, 2),
        "cpu_count": os.cpu_count(),
        "load_average_before": [round(x, 2) for x in load_before],
        "load_average_after": [round(x, 2) for x in os.getloadavg()],
    }, indent=2))


if __name__ == "__main__":
    main()
