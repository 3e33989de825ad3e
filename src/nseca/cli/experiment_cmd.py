"""``nseca experiment NAME``: the paper's force experiments on the imperfect plant.

Prints the metrics (``--json``: the result's fields), the paper's numbers and the physical
bound beside them; ``--plot DIR`` writes the figure (PNG + SVG + CSV data) and the run
log(s) as CSV. ``nseca experiment table`` runs everything for both controllers.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from nseca.cli.args import add_force, add_seed
from nseca.cli.common import print_json
from nseca.errors import FileFormatError, ParameterError
from nseca.sim.experiments import EXPERIMENTS

NAMES = (*EXPERIMENTS, "table")
#: The experiments that render a muscle (the virtual muscle).
EMULATION = ("contraction", "isometric", "quick-release")

FLAGS = {"seed": "--seed", "controller": "--controller", "activation": "--activation"}


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "experiment", help="run a force experiment of the paper on the simulated plant",
        description="Run one of the paper's force experiments (friction Fig. 9–10, step "
        "Fig. 11, sine Fig. 12, passive Fig. 13, bode, limits; the virtual muscle's "
        "contraction Fig. 14–15, isometric and quick-release; 'table' runs the force "
        "experiments for both controllers) on the imperfect plant: paper friction plus "
        "unmodelled Coulomb friction, noisy quantized sensors, the controller's spring "
        "rate 5 % off and its friction identified on the plant.")
    p.add_argument("name", choices=NAMES, help="experiment")
    p.add_argument("--controller", choices=("paper", "improved"), default="paper",
                   help="controller configuration (default: paper)")
    p.add_argument("--profile", metavar="FILE", help="hardware profile (TOML)")
    p.add_argument("--design", metavar="FILE", help="design file (mechanism, muscle)")
    add_seed(p, "sensor-noise seed")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.add_argument("--plot", metavar="DIR", help="write figure (PNG, SVG, CSV) and logs into "
                   "this folder (new, or one nseca wrote)")
    p.add_argument("--activation", metavar="FILE",
                   help="activation profile for 'contraction' (CSV or OpenSim .sto with fiber "
                        "lengths; default: the built-in BIClong elbow 0°→90°→0° in 4 s)")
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


def _check_muscle(muscle: str, design: str | None) -> None:
    """The virtual muscle must be able to render ``muscle`` (the design file's)."""
    from nseca.emulation.hill import VirtualMuscle

    try:
        VirtualMuscle(muscle)
    except ParameterError as exc:
        if design is None:
            raise
        raise FileFormatError(design, "design.muscle",
                              f"{muscle!r} cannot be emulated: must be {exc.allowed}") from None


def run(args: argparse.Namespace) -> int:
    from nseca.io.atomic import output_directory
    from nseca.io.outguard import check_output
    from nseca.sim.experiments import run_experiment
    from nseca.sim.experiments.limits import run_limits
    from nseca.sim.experiments.setup import load_setup
    from nseca.sim.experiments.table import comparison_table, rows_for

    if args.plot is not None:
        if args.name == "table":
            raise ParameterError("--plot", args.plot, "omitted with 'table' (it has no figure)")
        check_output(args.plot, flag="--plot", kind="dir", force=args.force)
    if args.activation and args.name != "contraction":
        raise ParameterError("--activation", args.activation, "given only with 'contraction'")
    setup = load_setup(args.profile, args.design, seed=args.seed)
    if args.name in EMULATION:
        _check_muscle(setup.muscle, args.design)
    if args.activation:
        from nseca.activation import load_profile

        load_profile(args.activation)
    if args.name == "table":
        table = comparison_table(setup)
        if args.json:
            print_json(table)
        else:
            print(table.format())
        return 0
    kw = {"activation": args.activation} if args.activation else {}
    result = run_experiment(args.name, setup, args.controller, **kw)
    rows = []
    if args.name != "limits":
        rows = rows_for(args.name, {args.controller: result}, setup, run_limits(setup))
    if args.plot:
        from nseca.report.fig_control import write_experiment_figure

        with output_directory(args.plot) as tmp:
            paths = write_experiment_figure(args.name, result, tmp)
        names = ", ".join(p.name for p in paths)
        print(f"wrote {Path(args.plot)}/: {names}", file=sys.stderr)
    if args.json:
        d = result.to_dict()
        if rows:
            d["table"] = [r.to_dict() for r in rows]
        print_json(d)
    else:
        _print_text(args.name, result, rows)
    return 0
