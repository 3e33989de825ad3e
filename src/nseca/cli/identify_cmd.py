"""``nseca identify friction FILE.csv``: fit the pulley friction (Eq. 19–20) to a user's
(command, measured) pairs, e.g. a hardware run of the paper's §5.2 protocol.

``nseca identify rig LOG.csv...``: the rig's constants (k_t, η, motor friction, J, cable
stiffness, the pulley-loss split β / spring-rate error) from the RunLog CSV files of the
``identify-rig`` protocol (``nseca experiment identify-rig --plot DIR``, or a real rig's
logs of the same phases), with the nominal values of ``--profile`` and ``--design``
(:func:`nseca.identify.rig.identify_rig`)."""

from __future__ import annotations

import argparse
import re
from typing import Any

from nseca.cli.common import print_json
from nseca.errors import FileFormatError, ParameterError


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "identify", help="identify model parameters from measured data",
        description="Fit model parameters from measurements. 'friction': Eq. 20, "
        "k1 = u·F_c1^v + w, by nonlinear least squares on a CSV of (command, measured) "
        "tension pairs in N (command: the spring-side tension the force loop held; "
        "measured: the tension sensor). 'rig': the motor's k_t, friction and inertia, the "
        "reducer's efficiency, the cable's stiffness and the split of the pulley loss "
        "(dissipative share β, spring-rate error) from the RunLog CSV files of the "
        "identify-rig protocol ('nseca experiment identify-rig --plot DIR'); a quantity "
        "the logs cannot determine is reported as not identifiable.")
    p.add_argument("what", choices=("friction", "rig"), help="what to identify")
    p.add_argument("file", metavar="FILE", nargs="+",
                   help="friction: one CSV with two columns: command [N], measured [N]; "
                   "optional header; tensions in [0.001, 1e5] N, at least 4 distinct levels "
                   "in each column (Eq. 20 has 3 parameters). rig: the protocol's RunLog CSV "
                   "files (one or more per phase, meta 'phase')")
    p.add_argument("--branch", choices=("loading", "unloading"), default="loading",
                   help="friction: loading (Eq. 19–21, default) or unloading branch")
    p.add_argument("--profile", metavar="FILE",
                   help="rig: the nominal hardware profile (TOML; default the built-in one)")
    p.add_argument("--design", metavar="FILE",
                   help="rig: the design file of the nominal mechanism (default L9 group 7)")
    p.add_argument("--reference", metavar="U,V,W",
                   help="rig: the Eq. 20 fit the dissipative share β scales (default the "
                   "paper's -0.4077,-0.603,0.247)")
    p.add_argument("--json", action="store_true", help="print the fit as JSON")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Fit and print. Data that cannot identify Eq. 20 (fewer than 4 distinct levels, values
    outside [0.001, 1e5] N, ...) is an error naming the file and the line or column (exit
    2). A fit that succeeds but cannot compensate (Eq. 21 has no unique inverse; for the
    unloading branch: ``not applicable``) exits 0 and says so:
    ``compensation: not possible: <reason>``."""
    if args.what == "rig":
        return _run_rig(args)
    if len(args.file) != 1:
        raise ParameterError("FILE", " ".join(args.file), "one CSV file of (command, "
                             "measured) pairs for 'friction'")
    if args.profile or args.design or args.reference:
        flag = "--profile" if args.profile else "--design" if args.design else "--reference"
        raise ParameterError(flag, args.profile or args.design or args.reference,
                             "given only with 'rig'")
    from nseca.identify.friction import (
        compensation_errors,
        fit_friction,
        fit_unloading_friction,
        read_pairs_csv,
    )

    cmd, meas = read_pairs_csv(args.file[0])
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


def _reference(text: str):
    """``--reference U,V,W`` as a PulleyFriction."""
    from nseca.mechanism import PulleyFriction

    try:
        u, v, w = (float(x) for x in text.split(","))
    except ValueError:
        raise ParameterError("--reference", text, "three numbers U,V,W (Eq. 20)") from None
    try:
        return PulleyFriction(u, v, w)
    except ParameterError as exc:
        raise ParameterError("--reference", text, exc.allowed) from None


def identify_rig_files(files: list[str], profile: Any, mech: Any, ref: Any = None) -> Any:
    """:func:`nseca.identify.rig.identify_rig` on RunLog CSV files; a problem with one log
    is a :class:`~nseca.errors.FileFormatError` naming its file."""
    from nseca.identify.rig import identify_rig
    from nseca.sim.runlog import RunLog

    logs = [RunLog.from_csv(f) for f in files]
    try:
        return identify_rig(logs, profile, mech, reference_friction=ref)
    except ParameterError as exc:
        m = re.match(r"logs\[(\d+)\](.*)", str(exc.field))
        if m is None:
            raise
        raise FileFormatError(files[int(m.group(1))], m.group(2).strip(" .") or "<log>",
                              f"{exc.value!r} is not allowed: must be {exc.allowed}") from None


def _run_rig(args: argparse.Namespace) -> int:
    """Read the logs, fit, print. A file that is not a RunLog, or a log without a known
    phase or a needed column, is an error naming the file (exit 2); a quantity the logs
    cannot determine is reported (exit 0)."""
    from nseca.hardware import HardwareProfile
    from nseca.mechanism import TriangularSpringMechanism

    profile = HardwareProfile.resolve(args.profile)
    if args.design is None:
        mech = TriangularSpringMechanism.paper_group7()
    else:
        from nseca.design import load_design

        mech = load_design(args.design).mechanism
    ref = None if args.reference is None else _reference(args.reference)
    ident = identify_rig_files(args.file, profile, mech, ref)
    if args.json:
        print_json({**ident.to_dict(), "files": list(args.file)})
    else:
        print(f"rig identification from {len(args.file)} log(s) ({', '.join(ident.phases)}):")
        print(ident.format())
    return 0
