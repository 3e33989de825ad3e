"""``nseca ensemble EXPERIMENT``: an experiment's metrics over plants drawn from the
hardware profile's tolerances (:mod:`nseca.sim.ensemble`).

Prints, per metric, the value on the nominal plant and the median, p95 and worst over
``--n`` drawn plants (``--json``: ``{"experiment", "controller", "n", "seed", "metrics":
{NAME: {"nominal", "median", "p95", "worst", ...}}, "bound": {...}, "faults": {...}}``;
several experiments: ``{"ensembles": [...]}``). ``--scheduler ADDRESS`` runs the plants on
a Dask cluster, otherwise ``--workers`` local processes; the numbers are the same.
"""

from __future__ import annotations

import argparse
import textwrap

from nseca.cli.args import add_plant, add_seed, int_in
from nseca.cli.common import fmt_number, print_json
from nseca.sim.experiments.setup import CONTROLLERS

FLAGS = {"seed": "--seed", "controller": "--controller", "n": "--n", "workers": "--workers",
         "experiment": "EXPERIMENT", "experiments": "EXPERIMENT",
         "run_batch.scheduler": "--scheduler", "osim": "--osim"}


def _choices() -> tuple[str, ...]:
    from nseca.sim.ensemble import ENSEMBLE_EXPERIMENTS

    return ENSEMBLE_EXPERIMENTS


def register(subparsers: argparse._SubParsersAction) -> None:
    text = ("Run an experiment on the nominal plant and on N plants drawn uniformly within "
            "the hardware profile's datasheet tolerances (k_t, R, J ±10 %, motor friction "
            "±30 %, η ±5 %, spring rate ±5 %, cable ±20 %, KSF50 gain and zero), each plant "
            "with its own identification run, and print every metric's nominal value, median, "
            "p95 (nearest rank, in the metric's bad direction) and worst (docs/ensembles.md).")
    p = subparsers.add_parser("ensemble", help="an experiment's metrics over plants drawn "
                              "from the profile's tolerances",
                              description=textwrap.fill(text, 79))
    p.add_argument("experiment", nargs="+", choices=_choices(), metavar="EXPERIMENT",
                   help=f"one or more of: {', '.join(_choices())}")
    p.add_argument("--n", type=int_in(1, 100_000, "a number of plants"), default=64,
                   metavar="N", help="drawn plants (default 64)")
    p.add_argument("--controller", choices=CONTROLLERS, default="improved",
                   help="controller configuration (default: improved)")
    add_plant(p)
    add_seed(p, "seed of the plant draws")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="a Dask scheduler's address (tcp://HOST:PORT): run the plants there")
    p.add_argument("--workers", type=int_in(1, 1024, "a number of processes"), default=2,
                   metavar="K", help="local processes without --scheduler (default 2)")
    p.add_argument("--members", action="store_true",
                   help="with --json: also every plant's seed and metrics")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=run, flags=FLAGS)


def format_ensemble(d: dict) -> str:
    """The text table of one ensemble's ``to_dict()`` (fits 100 columns)."""
    lines = [f"ensemble {d['experiment']} — controller {d['controller']}, {d['n']} drawn "
             f"plants (seed {d['seed']}); p95 and worst in each metric's bad direction",
             f"  {'metric':32s} {'unit':4s} {'nominal':>10s} {'median':>10s} {'p95':>10s} "
             f"{'worst':>10s}"]
    for name, s in {**d["metrics"], **d["bound"]}.items():
        label = f"|{name}|" if s.get("abs") else name
        worst = (fmt_number(s["worst"]) if "max" not in s  # a value (better none): its range
                 else f"{fmt_number(s['min'])}–{fmt_number(s['max'])}")
        lines.append(f"  {label:32s} {s.get('unit', ''):4s} {fmt_number(s['nominal']):>10s} "
                     f"{fmt_number(s['median']):>10s} {fmt_number(s['p95']):>10s} {worst:>10s}"
                     + (f"  ({s['unmeasured']} unmeasured)" if s.get("unmeasured") else ""))
    f = d["faults"]
    lines.append(f"  safety faults: {f['count']} of {d['n']} plants"
                 + (f" (plant seeds {f['plant_seeds'][:5]})" if f["count"] else ""))
    lines.append("  — : not finite (a metric some plant could not produce); a value that "
                 "is not a quality (a bound, a scale) shows its range min–max as its worst")
    return "\n".join(lines)


def run(args: argparse.Namespace) -> int:
    from nseca.errors import ParameterError
    from nseca.sim.ensemble import run_ensemble
    from nseca.sim.experiments.setup import load_setup

    if args.osim and not args.design:
        raise ParameterError("--osim", args.osim, "given with --design (the design names the "
                             "muscle of the model)")
    setup = load_setup(args.profile, args.design, osim=args.osim)
    names = list(dict.fromkeys(args.experiment))
    if "contraction" in names:
        # the muscle's activation once, here: a worker needs neither OpenSim nor the model
        from dataclasses import replace

        from nseca.sim.experiments.contraction import resolve_profile

        setup = replace(setup, activation=resolve_profile(setup.activation,
                                                          setup.muscle_name, setup.osim))
    results = run_ensemble(names, n=args.n, controller=args.controller, seed=args.seed,
                           setup=setup, scheduler=args.scheduler, workers=args.workers,
                           progress=True)  # on stderr, a terminal only
    dicts = [results[name].to_dict(members=args.members) for name in names]
    if args.json:
        print_json(dicts[0] if len(dicts) == 1 else {"ensembles": dicts})
    else:
        print("\n\n".join(format_ensemble(d) for d in dicts))
    return 0
