"""``nseca calibrate``: fit the twin's uncertain parameters to evidence (docs/twin.md) and
write the calibrated hardware profile (values, intervals, residuals, provenance)."""

from __future__ import annotations

import argparse
import sys

from nseca.cli.args import int_in
from nseca.cli.common import print_json
from nseca.errors import SEED_MAX


def register(subparsers: argparse._SubParsersAction) -> None:
    from nseca.calibrate import DEFAULT_PARAMETERS, PARAMETERS

    p = subparsers.add_parser(
        "calibrate", help="fit the twin's uncertain parameters to the paper or rig logs",
        description="Fit the twin's uncertain plant parameters (the pulley loss's "
        "dissipative share β, the spring-rate error, the KSF50 zero, the paper "
        "controller's force PI ...) to targets: the paper's reported results (--targets "
        "paper, the default: Fig. 9 error before/after compensation and Eq. 20's k1, "
        "Fig. 11 first reach, settling and overshoot, Fig. 12 sine peak error) or a target "
        "file; print the fitted values with 95 % profile-likelihood intervals and the "
        "residual on each target, and write the calibrated profile (--out).")
    p.add_argument("--targets", default="paper", metavar="paper|FILE",
                   help="target set: 'paper' (shipped) or a TOML file of [[target]] tables "
                   "(name, value, scale, kind, source)")
    p.add_argument("--logs", nargs="+", metavar="LOG.csv",
                   help="calibrate to a rig's logs instead (the identify-rig protocol's "
                   "RunLog CSV files: nseca experiment identify-rig --plot DIR): the motor "
                   "constants, cable stiffness and the loss split β / spring-rate error "
                   "they identify, with ± 1.96 standard-error intervals")
    p.add_argument("--profile", metavar="FILE", help="starting profile (TOML, or 'twin', "
                   "'dissipative'); default the paper-calibrated twin")
    p.add_argument("--design", metavar="FILE", help="design file (mechanism); default group 7")
    p.add_argument("--param", action="append", metavar="KEY", choices=sorted(PARAMETERS),
                   help="a profile value to fit (repeat; default: "
                   f"{', '.join(DEFAULT_PARAMETERS)})")
    p.add_argument("--no-intervals", action="store_true",
                   help="skip the profile-likelihood intervals (faster)")
    p.add_argument("--seed", type=int_in(0, SEED_MAX), default=0,
                   help=f"sensor-noise seed, an integer in [0, {SEED_MAX}] (default 0)")
    p.add_argument("--out", metavar="FILE", help="write the calibrated profile here (TOML)")
    p.add_argument("--force", action="store_true", help="replace --out even if nseca did "
                   "not write it")
    p.add_argument("--json", action="store_true", help="print the calibration as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from nseca.calibrate import DEFAULT_PARAMETERS, calibrate, load_targets
    from nseca.io.outguard import check_output
    from nseca.sim.experiments.setup import load_setup

    out = None if args.out is None else check_output(args.out, flag="--out", kind="file",
                                                     force=args.force)
    if args.logs:
        return _run_logs(args, out)
    targets = load_targets(args.targets)
    setup = load_setup(args.profile, args.design, seed=args.seed)
    keys = tuple(args.param) if args.param else DEFAULT_PARAMETERS

    def say(msg: str) -> None:
        sys.stderr.write(f"nseca calibrate: {msg}\n")
        sys.stderr.flush()

    say(f"fitting {', '.join(keys)} to {len(targets.targets)} targets of {targets.path}")
    cal = calibrate(setup, targets, keys, intervals=not args.no_intervals, progress=say)
    result = cal.to_dict()
    if out is not None:
        setup.profile.calibrated(cal.values, result).save(out)
        result["profile_file"] = str(out)
    if args.json:
        print_json(result)
    else:
        for p in cal.parameters:
            print(f"{p.key} = {p.value:.6g}  (95 % interval {p.low:.6g} … {p.high:.6g})"
                  + (f"  [{p.note}]" if p.note else ""))
        for r in cal.residuals():
            print(f"  {r['name']}: model {r['model']:.4g}, target {r['kind']} "
                  f"{r['target']:.4g}, residual {r['residual']:+.3g}")
        print(f"χ² = {cal.chi2:.4g} after {cal.evaluations} evaluations")
    return 0


def _run_logs(args: argparse.Namespace, out) -> int:
    """``--logs``: the rig's identification as a calibrated profile."""
    from nseca.calibrate.rig import rig_record
    from nseca.cli.identify_cmd import identify_rig_files
    from nseca.errors import ParameterError
    from nseca.sim.experiments.setup import load_setup

    if args.param:
        raise ParameterError("--param", args.param[0], "not given with --logs (the logs "
                             "identify what they identify)")
    if args.targets != "paper":
        raise ParameterError("--targets", args.targets, "not given with --logs")
    setup = load_setup(args.profile, args.design, seed=args.seed)
    ident = identify_rig_files(list(args.logs), setup.profile, setup.mechanism)
    changes, record = rig_record(ident, list(args.logs))
    if out is not None:
        setup.profile.calibrated(changes, record).save(out)
        record["profile_file"] = str(out)
    if args.json:
        print_json(record)
    else:
        for key, p in record["parameters"].items():
            print(f"{key} = {p['value']:.6g}  (95 % interval {p['low']:.6g} … {p['high']:.6g})")
        for key, why in record["not_identifiable"].items():
            print(f"{key}: not identifiable from these logs: {why}")
    return 0
