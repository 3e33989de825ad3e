"""Calibrate the default twin to the paper's targets and write its calibration record.

    .venv/bin/python scripts/calibrate_twin.py            # fit, print the profile defaults
    .venv/bin/python scripts/calibrate_twin.py --write    # also write the shipped record

Runs ``nseca calibrate``'s fit (:func:`nseca.calibrate.calibrate`) on the default setup
(group 7, the default plant draw) with the paper's targets, rounds the fitted values to
three significant digits (the defaults of ``HardwareProfile``'s ``path`` and
``paper_controller`` fields, pasted by hand), evaluates every target again at the rounded
values with ten staircase repeats, and writes ``src/nseca/data/calibration/twin.json``:
the record :meth:`HardwareProfile.default` carries. ``tests/test_twin.py`` checks that
the record's values are the profile's defaults.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
from pathlib import Path

import numpy as np

from nseca.calibrate import DEFAULT_PARAMETERS, calibrate, evaluate, load_targets
from nseca.sim.experiments.setup import ExperimentSetup

RECORD = Path(__file__).resolve().parents[1] / "src" / "nseca" / "data" / "calibration" \
    / "twin.json"


def _round(x: float, digits: int = 3) -> float:
    return 0.0 if x == 0 else float(f"{x:.{digits}g}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help=f"write {RECORD}")
    ap.add_argument("--repeats", type=int, default=3,
                    help="staircase repeats during the search (default 3; the record is "
                    "evaluated with 10)")
    args = ap.parse_args(argv)
    targets = load_targets("paper")
    setup = ExperimentSetup()

    def say(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    cal = calibrate(setup, targets, DEFAULT_PARAMETERS, repeats=args.repeats, max_nfev=30,
                    progress=say)
    rounded = {k: _round(v) for k, v in cal.values.items()}
    fitted = dataclasses.replace(setup, profile=setup.profile.replace(**rounded))
    model = evaluate(fitted, targets.names, 10)
    record = cal.to_dict()
    for key, value in rounded.items():
        record["parameters"][key]["fitted"] = record["parameters"][key]["value"]
        record["parameters"][key]["value"] = value
    record["residuals"] = [{**t.to_dict(), "target": t.value, "model": model[t.name],
                            "residual": t.residual(model[t.name])} for t in targets.targets]
    r = np.array([row["residual"] for row in record["residuals"]])
    record["chi2"] = float(r @ r)
    record["command"] = "python scripts/calibrate_twin.py --write"
    text = json.dumps(record, indent=2, allow_nan=True)
    print(text)
    for key, value in rounded.items():
        print(f"{key} = {value!r}", file=sys.stderr)
    if args.write:
        RECORD.write_text(text + "\n", encoding="utf-8")
    return 0 if all(math.isfinite(x) for x in rounded.values()) else 1


if __name__ == "__main__":
    raise SystemExit(main())
