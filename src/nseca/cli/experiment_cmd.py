"""``nseca experiment NAME``: the paper's experiments on the imperfect plant (the names,
their titles and paper references come from the experiment registry,
:data:`nseca.sim.experiments.REGISTRY`).

Prints the metrics (``--json``: the result's fields), the paper's numbers and the physical
bound beside them; ``--plot DIR`` writes the figure (PNG + SVG + CSV data) and the run
log(s) as CSV. ``nseca experiment table`` runs everything for both controllers.
"""

from __future__ import annotations

import argparse
import sys
import textwrap
from pathlib import Path

from nseca.cli.args import add_force, add_plant, add_seed
from nseca.cli.common import print_json
from nseca.errors import ParameterError
from nseca.sim.experiments import REGISTRY
from nseca.sim.experiments.registry import PROTOCOLS
from nseca.sim.experiments.setup import CONTROLLERS

#: The names ``nseca experiment`` takes: every registered experiment, and ``table``.
NAMES = (*REGISTRY.names, "table")
#: ... and the rig protocols (``identify-rig``).
CHOICES = (*NAMES, *PROTOCOLS.names)

FLAGS = {"seed": "--seed", "controller": "--controller", "activation": "--activation",
         "osim": "--osim", "muscle": "--design"}


def _named(entries) -> str:
    return ", ".join(f"{e.name} {e.paper.figure}" if e.paper.figure else e.name
                     for e in entries)


def _description() -> str:
    force = [e for e in REGISTRY if not e.virtual_muscle]
    muscle = [e for e in REGISTRY if e.virtual_muscle]
    text = (f"Run one of the paper's experiments (the force experiments {_named(force)}; the "
            f"virtual muscle's {_named(muscle)}; 'table' runs the force experiments for both "
            "controllers) on the imperfect plant: the paper-calibrated twin (docs/twin.md; "
            "--profile dissipative: all of the paper's loss as pulley friction) drawn within "
            "its datasheet tolerances (k_t ±10 %, spring rate ±5 %, ...), unmodelled "
            "guide-rod friction, noisy quantized "
            "sensors; the controllers get the nominal values and the friction identified "
            "on the plant, never the plant's own.")
    return textwrap.fill(text, 79)


def _epilog() -> str:
    width = max(len(n) for n in CHOICES)
    lines = [f"  {e.name:{width}}  {e.title}\n  {'':{width}}  {e.paper.ref}" for e in REGISTRY]
    lines.append(f"  {'table':{width}}  the paper's numbers beside both controllers' (the "
                 "force experiments)")
    lines += [f"  {e.name:{width}}  {e.title}\n  {'':{width}}  {e.paper.ref}; --plot DIR "
              "writes its logs (RunLog CSV) for 'nseca identify rig'" for e in PROTOCOLS]
    return "experiments:\n" + "\n".join(lines)


def _with_activation() -> str:
    return " or ".join(f"'{e.name}'" for e in REGISTRY if e.activation)


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "experiment", help="run an experiment of the paper on the simulated plant",
        description=_description(), epilog=_epilog(),
        formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("name", choices=CHOICES, help="experiment (listed below)")
    p.add_argument("--controller", choices=CONTROLLERS, default="paper",
                   help="controller configuration (default: paper)")
    add_plant(p)
    add_seed(p, "sensor-noise seed")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--plot", metavar="DIR", help="write figure (PNG, SVG, CSV) and logs into "
                   "this folder (new, or one nseca wrote)")
    p.add_argument("--activation", metavar="FILE",
                   help=f"activation profile for {_with_activation()} (CSV or OpenSim .sto with "
                        "fiber lengths; default: the muscle's own elbow 0°→90°→0° in 4 s, built "
                        "in for the arm26 muscles, OpenSim Static Optimization for a muscle of "
                        "--osim)")
    add_force(p)
    p.set_defaults(func=run, flags=FLAGS)


def _print_text(name: str, result, rows) -> None:
    d = result.to_dict()
    print(f"experiment {name}" + (f" — controller {d['controller']}" if "controller" in d
                                  else ""))
    metrics = getattr(result, "metrics", {})
    for k, v in metrics.items():
        print(f"  {k:32s} {v}")
    if "command" in d:
        print(f"  command: {d['command']}")
    if d.get("fault") and d["fault"].get("fault", "ok") != "ok":
        f = d["fault"]
        print(f"  safety: {f['fault']} → {f['safe_state']} at t = {f['time']} s ({f['reason']})")
    if rows:
        from nseca.sim.experiments.table import ComparisonTable
        print()
        print(ComparisonTable(tuple(rows)).format())


def run(args: argparse.Namespace) -> int:
    from nseca.io.atomic import output_directory
    from nseca.io.outguard import check_output
    from nseca.sim.experiments.limits import run_limits
    from nseca.sim.experiments.setup import load_setup
    from nseca.sim.experiments.table import comparison_table, rows_for

    entry = (None if args.name == "table" else
             PROTOCOLS[args.name] if args.name in PROTOCOLS else REGISTRY[args.name])
    if args.plot is not None:
        if entry is None:
            raise ParameterError("--plot", args.plot, "omitted with 'table' (it has no figure)")
        check_output(args.plot, flag="--plot", kind="dir", force=args.force)
    if args.activation and not (entry is not None and entry.activation):
        raise ParameterError("--activation", args.activation,
                             f"given only with {_with_activation()}")
    if args.osim and not args.design:
        raise ParameterError("--osim", args.osim, "given with --design (the design names the "
                             "muscle of the model)")
    setup = load_setup(args.profile, args.design, seed=args.seed, osim=args.osim)
    if args.activation:
        from nseca.activation import load_profile

        load_profile(args.activation)
    if entry is None:
        table = comparison_table(setup)
        if args.json:
            print_json(table)
        else:
            print(table.format())
        return 0
    kw = {"activation": args.activation} if args.activation else {}
    result = entry.run(setup, args.controller, **kw)
    rows = []
    if any(r.controllers for r in entry.rows):  # not the limits: their rows are the bounds
        rows = rows_for(entry, {args.controller: result}, setup, run_limits(setup))
    protocol = args.name in PROTOCOLS
    if args.plot and protocol:
        from nseca.sim.experiments.identify_rig import write_rig_logs

        with output_directory(args.plot) as tmp:
            paths = write_rig_logs(result, tmp)
        print(f"wrote {Path(args.plot)}/: {', '.join(p.name for p in paths)}", file=sys.stderr)
    elif args.plot:
        from nseca.report.experiment_figures import write_experiment_figure

        with output_directory(args.plot) as tmp:
            paths = write_experiment_figure(result, tmp)
        names = ", ".join(p.name for p in paths)
        print(f"wrote {Path(args.plot)}/: {names}", file=sys.stderr)
    if args.json:
        d = result.to_dict()
        if rows:
            d["table"] = [r.to_dict() for r in rows]
        print_json(d)
    elif protocol:
        print(result.format())
    else:
        _print_text(args.name, result, rows)
    return 0
