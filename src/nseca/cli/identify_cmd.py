"""``nseca identify friction FILE.csv``: fit the pulley friction (Eq. 19–20) to a user's
(command, measured) pairs, e.g. a hardware run of the paper's §5.2 protocol."""

from __future__ import annotations

import argparse

from nseca.cli.common import print_json


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "identify", help="identify model parameters from measured data",
        description="Fit model parameters from measurements. 'friction': Eq. 20, "
        "k1 = u·F_c1^v + w, by nonlinear least squares on a CSV of (command, measured) "
        "tension pairs in N (command: the spring-side tension the force loop held; "
        "measured: the tension sensor).")
    p.add_argument("what", choices=("friction",), help="what to identify")
    p.add_argument("file", metavar="FILE.csv",
                   help="CSV with two columns: command [N], measured [N]; optional header; "
                   "tensions in [0.001, 1e5] N, at least 4 distinct levels in each column "
                   "(Eq. 20 has 3 parameters)")
    p.add_argument("--branch", choices=("loading", "unloading"), default="loading",
                   help="loading (Eq. 19–21, default) or unloading branch")
    p.add_argument("--json", action="store_true", help="print the fit as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Fit and print. Data that cannot identify Eq. 20 (fewer than 4 distinct levels, values
    outside [0.001, 1e5] N, ...) is an error naming the file and the line or column (exit
    2). A fit that succeeds but cannot compensate (Eq. 21 has no unique inverse; for the
    unloading branch: ``not applicable``) exits 0 and says so:
    ``compensation: not possible: <reason>``."""
    from nseca.identify.friction import (
        compensation_errors,
        fit_friction,
        fit_unloading_friction,
        read_pairs_csv,
    )

    cmd, meas = read_pairs_csv(args.file)
    fit = (fit_friction if args.branch == "loading" else fit_unloading_friction)(cmd, meas)
    out = {"u": fit.u, "v": fit.v, "w": fit.w, "branch": fit.branch,
           "rmse_n": fit.rmse_n, "max_residual_n": fit.max_residual_n,
           "n_points": fit.n_points}
    problem = fit.compensation_problem()
    if problem is None:
        out.update(compensation_errors(fit, cmd, meas))
    elif fit.branch != "loading":
        out["compensation"] = f"not applicable: {problem}"
    else:  # the fit succeeded; only Eq. 21 is unavailable: say so
        out["compensation"] = f"not possible: {problem}"
    if args.json:
        print_json(out)
    else:
        print(f"friction fit ({fit.branch}, {fit.n_points} points): "
              f"u = {fit.u:.6g}, v = {fit.v:.6g}, w = {fit.w:.6g}")
        for k in ("rmse_n", "max_residual_n", "max_error_before_n", "max_error_after_n"):
            if k in out:
                print(f"  {k:20s} {out[k]:.6g} N")
        if "compensation" in out:
            print(f"compensation: {out['compensation']}")
    return 0
