"""``nseca muscle NAME``: a muscle's parameters and its Fig. 2 force composition."""

from __future__ import annotations

import argparse
from pathlib import Path

from nseca.cli.args import add_force, int_in
from nseca.cli.common import print_json
from nseca.errors import ParameterError
from nseca.io.outguard import check_output

#: Allowed number of table rows (``--points``).
MIN_POINTS, MAX_POINTS = 2, 10_001


def register(subparsers) -> None:
    """Add the ``muscle`` subcommand."""
    p = subparsers.add_parser(
        "muscle", help="show a muscle's parameters and its force composition (Fig. 2)",
        description="Print a Hill-type muscle's parameters and the force composition of "
        "paper Fig. 2 (activation 1, v_n = -0.01, fiber length 0.5-1.8 l_opt): "
        "l/l_opt, f_l, f_v, F_CE, F_PE and total force in N.")
    p.add_argument("name", metavar="NAME",
                   help="muscle name: built-in arm26 (BIClong, BICshort, BRA, TRIlong, TRIlat, "
                   "TRImed) or one in --osim")
    p.add_argument("--osim", metavar="FILE", help="read the muscle from this OpenSim model "
                   "(an .osim file, or arm26 for the built-in one)")
    p.add_argument("--points", type=int_in(MIN_POINTS, MAX_POINTS), default=27,
                   help=f"number of fiber lengths in the table, {MIN_POINTS} to {MAX_POINTS} "
                   "(default 27: step 0.05 l_opt)")
    p.add_argument("--json", action="store_true", help="print the same fields as JSON")
    p.add_argument("--plot", metavar="FILE.png", help="write the Fig. 2 plot to this PNG file "
                   "(new, or one nseca wrote)")
    add_force(p)
    p.set_defaults(func=run, flags={"muscle": "NAME"})


def _muscle(args: argparse.Namespace):
    from nseca.muscle import find_muscle

    return find_muscle(args.name, args.osim)


def run(args: argparse.Namespace) -> int:
    """Print the table (or JSON) and optionally write the plot."""
    from nseca.muscle.composition import force_composition

    if args.plot is not None:
        target = Path(args.plot)
        if target.suffix.lower() != ".png":
            raise ParameterError("--plot", args.plot, "a file path ending in .png")
        check_output(target, flag="--plot", kind="file", force=args.force)
    m = _muscle(args)
    comp = force_composition(m, points=args.points)
    plot = None
    if args.plot:
        from nseca.report.fig_muscle import plot_force_composition

        plot = str(plot_force_composition(m, args.plot))
    if args.json:
        print_json({"muscle": m.params.to_dict(), "notes": list(m.notes), "source": m.source,
                    "force_composition": {
                        "activation": comp.activation,
                        "normalized_velocity": comp.normalized_velocity,
                        "columns": ["l/l_opt", "f_l", "f_v", "F_CE_N", "F_PE_N", "total_N"],
                        "l_norm": comp.normalized_length, "f_l": comp.force_length,
                        "f_v": comp.force_velocity, "F_CE_N": comp.active_force,
                        "F_PE_N": comp.passive_force, "total_N": comp.total_force},
                    "plot": plot})
        return 0
    p = m.params
    print(f"muscle {p.name}  ({m.source})")
    units = {"max_isometric_force": "N", "optimal_fiber_length": "m",
             "tendon_slack_length": "m", "pennation_angle_at_optimal": "rad",
             "max_contraction_velocity": "l_opt/s", "activation_time_constant": "s",
             "deactivation_time_constant": "s", "maximum_pennation_angle": "rad"}
    for k, v in p.to_dict().items():
        if k != "name":
            print(f"  {k:28s} {v:<12.6g} {units.get(k, '')}")
    for n in m.notes:
        print(f"  note: {n}")
    print(f"\nforce composition (Fig. 2): activation {comp.activation:g}, "
          f"v_n = {comp.normalized_velocity:g}")
    print(f"{'l/l_opt':>8} {'f_l':>8} {'f_v':>8} {'F_CE [N]':>10} {'F_PE [N]':>10} "
          f"{'total [N]':>10}")
    for row in comp.rows():
        print("{:8.3f} {:8.4f} {:8.4f} {:10.2f} {:10.2f} {:10.2f}".format(*row))
    if plot:
        print(f"\nwrote {plot}")
    return 0
