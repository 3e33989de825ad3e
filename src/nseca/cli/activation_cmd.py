"""``nseca activation``: a muscle's activation profile (paper §5.4, Fig. 14).

Three sources: OpenSim Static Optimization on a joint motion (``--osim``), an existing
``.sto``/``.csv`` file (``--input``), or, when neither is given, a built-in profile (any
arm26 muscle, elbow 0° → 90° → 0° in 4 s; BIClong unless ``--muscle`` names another).
Prints a summary (or ``--json``) and writes the profile with ``--out``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from nseca.cli.args import add_force
from nseca.cli.common import print_json, progress
from nseca.errors import ParameterError
from nseca.io.outguard import check_output

#: Library field → the flag the user wrote.
FLAGS = {"start_deg": "--from", "end_deg": "--to", "duration_s": "--duration",
         "rate_hz": "--rate", "shape": "--shape", "coordinate": "--coordinate",
         "muscle": "--muscle", "path": "--out"}

#: argparse dest → flag, for the options that only make sense with --osim.
_MOTION_ARGS = {"coordinate": "--coordinate", "start": "--from", "end": "--to",
                "duration": "--duration", "round_trip": "--return", "shape": "--shape",
                "rate": "--rate"}


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "activation",
        help="muscle activation profile: OpenSim Static Optimization, a .sto/.csv file, "
        "or the built-in default",
        description="Build a muscle's activation profile with its fiber and musculotendon "
        "lengths. With --osim: move one coordinate smoothly (e.g. elbow 0 -> 90 -> 0 deg in "
        "4 s with --return), run OpenSim's Static Optimization on it, and read the lengths "
        "from OpenSim's muscle equilibrium (needs: pip install 'nseca[opensim]'). With "
        "--input: read an existing OpenSim .sto activation file or an nseca CSV. With "
        "neither: the built-in profile of an arm26 muscle (default BIClong; no OpenSim "
        "needed).")
    src = p.add_mutually_exclusive_group()
    src.add_argument("--osim", metavar="MODEL", help="OpenSim model to analyse: an .osim "
                     "file, or arm26 (the built-in copy of OpenSim's arm26 model)")
    src.add_argument("--input", metavar="FILE", help="existing activation file (.sto/.mot/.csv)")
    p.add_argument("--muscle", metavar="NAME",
                   help="muscle name (default BIClong; without --osim and --input one of "
                   "the built-in profiles' arm26 muscles; needed for a .sto with several "
                   "muscles)")
    p.add_argument("--coordinate", metavar="NAME", help="coordinate to move "
                   "(default r_elbow_flex)")
    p.add_argument("--from", dest="start", type=float, metavar="DEG",
                   help="start angle [deg] (default 0)")
    p.add_argument("--to", dest="end", type=float, metavar="DEG",
                   help="end angle [deg] (default 90)")
    p.add_argument("--duration", type=float, metavar="S",
                   help="duration of the whole motion [s] (default 4)")
    p.add_argument("--return", dest="round_trip", action="store_true", default=None,
                   help="go to --to and back to --from within --duration")
    p.add_argument("--shape", choices=("minimum_jerk", "raised_cosine"),
                   help="shape of the move (default minimum_jerk)")
    p.add_argument("--rate", type=float, metavar="HZ",
                   help="sampling rate of the motion [Hz] (default 50)")
    p.add_argument("--out", metavar="FILE", help="write the profile (.csv or .sto)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    add_force(p)
    p.set_defaults(func=run, flags=FLAGS)


def _check_out(out: str | None, force: bool) -> Path | None:
    if out is None:
        return None
    path = Path(out)
    if path.suffix.lower() not in (".csv", ".sto", ".mot"):
        raise ParameterError("--out", out, "a file name ending in .csv, .sto or .mot")
    return check_output(path, flag="--out", kind="file", force=force)


def run(args: argparse.Namespace) -> int:
    out = _check_out(args.out, args.force)
    fixes: list = []
    result: dict = {}
    if args.osim is None:
        given = [flag for dest, flag in _MOTION_ARGS.items() if getattr(args, dest) is not None]
        if given:
            raise ParameterError(given[0], getattr(args, next(
                d for d, f in _MOTION_ARGS.items() if f == given[0])), "used only with --osim")
    if args.osim is not None:
        from nseca.activation import generate_profile

        gen = generate_profile(
            args.osim, args.muscle or "BIClong", args.coordinate or "r_elbow_flex",
            0.0 if args.start is None else args.start, 90.0 if args.end is None else args.end,
            4.0 if args.duration is None else args.duration,
            round_trip=bool(args.round_trip), shape=args.shape or "minimum_jerk",
            rate_hz=50.0 if args.rate is None else args.rate,
            progress=lambda it, total, desc: progress(it, total=total, desc=desc,
                                                      quiet=args.json))
        profile = gen.profile
        fixes = list(gen.fixes)
        result["motion"] = gen.motion
        result["timing"] = {"static_optimization_s": gen.so_elapsed_s,
                            "equilibrium_s": gen.equilibrium_elapsed_s,
                            "total_s": gen.elapsed_s}
        for f in fixes:
            print(f"nseca activation: fixed model {Path(args.osim).name}: {f}", file=sys.stderr)
    elif args.input is not None:
        from nseca.activation import load_profile

        profile = load_profile(args.input, muscle=args.muscle)
    else:
        from nseca.activation import (
            BUILTIN_PROFILE_MUSCLES,
            DEFAULT_PROFILE_MUSCLE,
            default_profile,
        )

        muscle = DEFAULT_PROFILE_MUSCLE if args.muscle is None else args.muscle
        if muscle not in BUILTIN_PROFILE_MUSCLES:
            raise ParameterError("--muscle", muscle, "one of the built-in profiles' muscles "
                                 f"({', '.join(BUILTIN_PROFILE_MUSCLES)}); use --osim or "
                                 "--input for another muscle")
        profile = default_profile(muscle)
    if out is not None:
        profile.save(out)
    result = {"summary": profile.summary(), "fixes": fixes,
              "out": None if out is None else str(out), **result}
    if args.json:
        print_json(result)
        return 0
    s = result["summary"]
    print(f"muscle {s['muscle']}: {s['n_samples']} samples over {s['duration_s']:.4g} s")
    print(f"  source: {s['source']}")
    print(f"  activation: peak {s['activation_peak']:.4f} at {s['activation_peak_time_s']:.3f} s,"
          f" min {s['activation_min']:.4f}, mean {s['activation_mean']:.4f}")
    if s["fiber_length_min_m"] is not None:
        print(f"  fiber length: {s['fiber_length_min_m']:.4f} to {s['fiber_length_max_m']:.4f} m")
    if s["mt_length_min_m"] is not None:
        print(f"  musculotendon length: {s['mt_length_min_m']:.4f} to "
              f"{s['mt_length_max_m']:.4f} m")
    if fixes:
        print(f"  model fixes: {len(fixes)} (listed on stderr)")
    if "timing" in result:
        print(f"  OpenSim time: {result['timing']['total_s']:.2f} s")
    if out is not None:
        print(f"  written: {out}")
    return 0
