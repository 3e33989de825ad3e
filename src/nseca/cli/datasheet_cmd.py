"""``nseca datasheet``: the datasheet of one actuator (a hardware profile and a mechanism
design) as DIR/datasheet.html (with its PNG figures and CSV data) and DIR/datasheet.pdf
(:mod:`nseca.datasheet`, docs/datasheet.md).

Every input is checked before any work (the design and profile files by their readers,
the design against the profile's spring sensor), the output folder before that
(:func:`nseca.io.outguard.check_output`: a new folder or one nseca wrote, else
``--force``) and locked for the run; the folder is written whole or not at all.
"""

from __future__ import annotations

import argparse
import sys
import textwrap
from pathlib import Path

from nseca.cli.args import add_force, add_plant
from nseca.cli.common import print_json

#: Library field → the flag the user wrote.
FLAGS = {"design": "--design", "write_datasheet.design": "--design",
         "profile": "--profile", "write_datasheet.profile": "--profile",
         "osim": "--osim", "write_datasheet.osim": "--osim", "muscle": "--design",
         "out": "--out"}

DEFAULT_OUT = "nseca-datasheet"


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "datasheet", help="write the datasheet of an actuator (HTML and PDF)",
        description=textwrap.fill("Write the datasheet of one actuator - a hardware profile and a "
        "mechanism design - as DIR/datasheet.html (beside its figures as PNG, SVG and CSV) "
        "and DIR/datasheet.pdf: the passive force-extension curve against the muscle's, "
        "stiffness against force, the force-speed envelope at the cable (peak and "
        "continuous, from the driver's current, the supply voltage and the winding's "
        "thermal model), force bandwidth against amplitude, step time against step size, "
        "stroke, the friction band, the sensors' resolutions, mass and size. Takes a few "
        "seconds (a small Bode sweep of the improved controller on the simulated plant).", 79),
        epilog="examples:\n  nseca datasheet                    # L9 group 7 for BIClong on "
               "the default twin\n  nseca design BIClong --method optimize --out d.toml\n"
               "  nseca datasheet --design d.toml --out d-sheet --json",
        formatter_class=argparse.RawDescriptionHelpFormatter)
    add_plant(p)
    p.add_argument("--out", default=DEFAULT_OUT, metavar="DIR",
                   help=f"output folder (new, or one nseca wrote; default {DEFAULT_OUT})")
    p.add_argument("--json", action="store_true",
                   help="print every number of the datasheet and the files written as JSON")
    add_force(p)
    p.set_defaults(func=run, flags=FLAGS)


def _flag_of(path: object, args: argparse.Namespace) -> str:
    """The flag that named the file ``path`` (``--design``, ``--profile`` or ``--osim``)."""
    for flag, given in (("--design", args.design), ("--profile", args.profile),
                        ("--osim", args.osim)):
        if given is not None and Path(str(path)) == Path(given):
            return flag
    return "--design" if args.design is not None else "--profile"


def run(args: argparse.Namespace) -> int:
    from nseca.datasheet import build_datasheet, resolve_inputs, write_files
    from nseca.errors import FileFormatError, ParameterError
    from nseca.io.outguard import check_output, output_lock

    out = check_output(args.out, flag="--out", kind="dir", force=args.force)
    if args.osim is not None and args.design is None:
        raise ParameterError("--osim", args.osim, "given with --design (the design names the "
                             "muscle of the model)")
    try:
        inputs = resolve_inputs(args.design, args.profile, osim=args.osim)
    except FileFormatError as exc:  # name the flag the file was given with
        raise FileFormatError(f"{_flag_of(exc.path, args)} {exc.path}", exc.element,
                              exc.problem) from None
    with output_lock(out, flag="--out"):
        sheet = build_datasheet(inputs)
        written = write_files(sheet, out)
    if args.json:
        print_json({**sheet.to_dict(), "files": {"html": str(written["html"]),
                                                 "pdf": str(written["pdf"])},
                    "figures": written["figures"]})
        return 0
    h = sheet.headline
    print(f"{sheet.title}: {sheet.subject}")
    print(f"  continuous / peak cable force of the motor {h['continuous_force_n']:.4g} / "
          f"{h['peak_force_n']:.4g} N; the actuator renders up to "
          f"{h['safety_limit_n']:.4g} N (hard stop {h['peak_tension_n']:.4g} N)")
    print(f"  no-load cable speed {1e3 * h['no_load_cable_speed_m_s']:.4g} mm/s; small-signal "
          f"bandwidth {h['small_signal_bandwidth_hz']:.3g} Hz; minimum 0.6 -> 20 N step "
          f"{h['min_step_time_s']:.3g} s")
    print(f"wrote {written['html']} and {written['pdf']}", file=sys.stderr)
    return 0

