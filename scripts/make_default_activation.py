"""Regenerate nseca's built-in activation profiles (src/nseca/data/activation/*.csv).

Paper §5.4 / Fig. 14: every muscle of OpenSim's arm26 model (TRIlong, TRIlat, TRImed,
BIClong, BICshort, BRA) while the elbow moves 0° → 90° → 0° in 4 s (minimum jerk, 50 Hz,
shoulder at 0), from ONE OpenSim 4.6 Static Optimization on the packaged arm26 model
(the built-in name ``arm26``), with fiber and musculotendon lengths from OpenSim's muscle
equilibrium at each frame. Uses exactly the code path of ``nseca activation --osim``
(:func:`nseca.activation.generate_profiles`). One CSV per muscle,
``src/nseca/data/activation/arm26_<MUSCLE>_elbow.csv`` (package data, mode 0644).

Usage (needs the ``opensim`` extra)::

    .venv/bin/python scripts/make_default_activation.py [--out-dir DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from nseca.activation import (
    BUILTIN_PROFILE_FILES,
    BUILTIN_PROFILE_MODEL,
    BUILTIN_PROFILE_MOTION,
    BUILTIN_PROFILE_MUSCLES,
)

ROOT = Path(__file__).resolve().parents[1]
#: Where the package's files live in the repository (the built-in files are relative to it).
PACKAGE_DIR = ROOT / "src" / "nseca"
DEFAULT_OUT_DIR = (PACKAGE_DIR / BUILTIN_PROFILE_FILES[BUILTIN_PROFILE_MUSCLES[0]]).parent


def make(model: str = BUILTIN_PROFILE_MODEL):
    """Run the generator on ``model`` (default: the packaged arm26) for the built-in motion
    and muscles; returns the :class:`nseca.activation.GeneratedProfiles`."""
    from nseca.activation import generate_profiles

    m = BUILTIN_PROFILE_MOTION
    return generate_profiles(model, BUILTIN_PROFILE_MUSCLES, m.coordinate, m.start_deg,
                             m.end_deg, m.duration_s, round_trip=m.round_trip, shape=m.shape,
                             rate_hz=m.rate_hz)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out-dir", type=Path, default=DEFAULT_OUT_DIR,
                    help="folder for the CSV files (default: the package data folder)")
    args = ap.parse_args(argv)
    gen = make()
    args.out_dir.mkdir(parents=True, exist_ok=True)
    written = {}
    for muscle, profile in gen.profiles.items():
        out = args.out_dir / Path(BUILTIN_PROFILE_FILES[muscle]).name
        profile.save(out)
        os.chmod(out, 0o644)  # package data: readable by everyone (atomic_write uses 0600)
        written[muscle] = out
    for fix in gen.fixes:
        print(f"fixed: {fix}", file=sys.stderr)
    keys = ("activation_peak", "activation_peak_time_s", "activation_min",
            "fiber_length_min_m", "fiber_length_max_m", "mt_length_min_m", "mt_length_max_m")
    print(json.dumps({
        "profiles": {m: {"out": str(written[m]), **{k: p.summary()[k] for k in keys}}
                     for m, p in gen.profiles.items()},
        "so_elapsed_s": gen.so_elapsed_s, "equilibrium_elapsed_s": gen.equilibrium_elapsed_s,
        "elapsed_s": gen.elapsed_s}, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
