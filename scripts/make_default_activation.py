"""Regenerate nseca's built-in activation profile (src/nseca/data/biclong_elbow_activation.csv).

Paper §5.4 / Fig. 14: the biceps long head (OpenSim arm26 ``BIClong``) while the elbow
moves 0° → 90° → 0° in 4 s (minimum jerk, shoulder at 0), from OpenSim 4.6 Static
Optimization, with fiber and musculotendon lengths from OpenSim's muscle equilibrium at
each frame. Uses exactly the code path of ``nseca activation --osim``
(:func:`nseca.activation.generate_profile`).

Usage (needs the ``opensim`` extra)::

    .venv/bin/python scripts/make_default_activation.py [--model PATH] [--out PATH]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DEFAULT_MODEL = ROOT.parent / "shared" / "data" / "opensim" / "arm26.osim"
DEFAULT_OUT = ROOT / "src" / "nseca" / "data" / "biclong_elbow_activation.csv"

#: The motion of the built-in profile (paper §5.4).
SETTINGS = {"muscle": "BIClong", "coordinate": "r_elbow_flex", "start_deg": 0.0,
            "end_deg": 90.0, "duration_s": 4.0, "round_trip": True,
            "shape": "minimum_jerk", "rate_hz": 50.0}


def make(model: Path = DEFAULT_MODEL, **overrides):
    """Run the generator; returns the :class:`nseca.activation.GeneratedProfile`."""
    from nseca.activation import generate_profile

    s = {**SETTINGS, **overrides}
    return generate_profile(model, s["muscle"], s["coordinate"], s["start_deg"], s["end_deg"],
                            s["duration_s"], round_trip=s["round_trip"], shape=s["shape"],
                            rate_hz=s["rate_hz"])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", type=Path, default=DEFAULT_MODEL, help="arm26.osim")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help="CSV to write")
    args = ap.parse_args(argv)
    gen = make(args.model)
    gen.profile.save(args.out)
    os.chmod(args.out, 0o644)  # package data: readable by everyone (atomic_write uses 0600)
    for fix in gen.fixes:
        print(f"fixed: {fix}", file=sys.stderr)
    print(json.dumps({"out": str(args.out), **gen.profile.summary(),
                      "elapsed_s": gen.elapsed_s, "so_elapsed_s": gen.so_elapsed_s},
                     indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
