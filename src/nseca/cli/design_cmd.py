"""``nseca design``: match the triangular spring mechanism to a muscle's passive curve.

Methods: ``optimize`` (default; continuous constrained optimization), ``l9`` (the paper's
L9(3⁴) orthogonal test of Table 1) and ``tradeoff`` (best RMSE against the envelope size).
Every input is validated before any work starts, and no file is written unless the whole
command succeeds.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from nseca.cli.args import add_force, add_force_scale, add_seed, int_in
from nseca.cli.common import print_json
from nseca.errors import DomainError, ParameterError
from nseca.io.atomic import output_directory
from nseca.io.outguard import check_output

#: Multi-start counts worth running: each start is one SLSQP solve (≈ 10 ms).
STARTS = (1, 64)

#: Library field → the flag the user wrote.
FLAGS = {"n_starts": "--starts", "seed": "--seed", "sizes": "--sizes",
         "get_muscle.name": "NAME", "muscle": "NAME", "range": "--range", "envelope": "--envelope",
         "DesignBounds.*": "--envelope", "coordinate": "--coordinate", "from_deg": "--from",
         "to_deg": "--to", "profile": "--profile", "profile_out": "--profile-out",
         "force_scale": "--force-scale", "design.force_scale": "--force-scale",
         "scheduler": "--scheduler", "run_batch.scheduler": "--scheduler"}

#: The options that choose the motion of the default fit range (DesignOptions field → flag).
MOTION_FLAGS = {"coordinate": "--coordinate", "from_deg": "--from", "to_deg": "--to"}

METHODS = ("optimize", "l9", "tradeoff")

_EPILOG = """\
examples:
  nseca design BIClong                          # optimize, default range and envelope
  nseca design BIClong --method l9 --json       # the paper's L9 test
  nseca design BIClong --envelope table1 --out design.toml --plot figs/
  nseca design BIClong --range 0:0.03 --envelope k_max=10000,a_max=0.03,height_max=0.05
  nseca design BIClong --coordinate r_elbow_flex --from 0 --to 90   # range from this motion
  nseca design BIClong --tradeoff --plot figs/
  nseca design --all --osim arm26 --out designs/
  nseca design soleus_r --osim gait.osim --force-scale auto --out soleus.toml
  nseca design --all --osim gait.osim --force-scale auto --json
  nseca design --all --osim gait.osim --scheduler tcp://10.0.0.5:8786 --json

--all designs every Thelen2003Muscle of the model and prints one row per muscle: its
design, RMSE, fit range and the range's source, or the reason it has none; muscles of
other types are listed as skipped. The exit status is 0 when at least one muscle was
designed, 2 when none was. With --scheduler ADDRESS the designs run on that Dask cluster
(pip install 'nseca[dask]'; start it with `dask scheduler` and `dask worker ADDRESS`,
docs/scale-out.md), otherwise in local processes: the rows are the same either way.

--force-scale S fits the mechanism to S times the muscle's passive curve and is stored in
the design file; every later stage (nseca experiment --design, nseca reproduce) emulates
the muscle S times as strong. auto finds the largest S that the envelope, the spring
sensor and the motor match to RMSE <= 3 % of the scaled peak (a strong muscle such as a
soleus gets S < 1).

--envelope is [realistic|table1][,KEY=VALUE...] in SI units, KEY one of k_min k_max a_min
a_max b_min b_max c_min c_max c height_max max_deflection capacity. The size envelope is
a <= a_max (width) and b + c <= height_max (height); a >= a_min is the minimum pulley
spacing; max_deflection bounds the spring compression over the fit range and capacity the
peak tension (default 196.1 N, the BSLS-1 sensor's 20 kgf).

The default fit range is the extension the muscle covers as its model moves: one
coordinate (--coordinate; default: the one that changes the muscle's length most) over
--from..--to degrees (default: its whole range), the other coordinates at their defaults,
the muscles in OpenSim's equilibrium at activation 0.01. It needs OpenSim
(pip install 'nseca[opensim]') except for the built-in arm26 model, whose sweeps ship
with nseca. A muscle the motion never stretches beyond its rest length gets the range
where its passive force reaches 0.1*F0. The output names the range's source.
"""


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "design", help="design the spring mechanism for a muscle's passive curve",
        description="Design the triangular pulley-spring mechanism (k, a, b, c) so that its "
                    "passive force-extension curve matches a muscle's passive curve (paper "
                    "§3.3): L9 orthogonal test, continuous optimization, size trade-off.",
        epilog=_EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("name", nargs="?", metavar="NAME",
                   help="muscle name (built-in arm26 muscle, or one in --osim)")
    p.add_argument("--all", action="store_true", help="design every muscle of the model")
    p.add_argument("--osim", metavar="FILE", help="read the muscle(s) from this OpenSim model "
                   "(an .osim file, or arm26 for the built-in one)")
    p.add_argument("--range", dest="fit_range", metavar="LO:HI",
                   help="fit range of actuator extension in m (default: from the model's "
                        "motion, see below)")
    p.add_argument("--coordinate", metavar="NAME",
                   help="coordinate whose motion sets the default fit range (default: the "
                        "one that changes the muscle's length most)")
    p.add_argument("--from", dest="from_deg", type=float, metavar="DEG",
                   help="start of that motion [deg] (default: the coordinate's range)")
    p.add_argument("--to", dest="to_deg", type=float, metavar="DEG",
                   help="end of that motion [deg] (default: the coordinate's range)")
    p.add_argument("--target", choices=("fiber", "musculotendon"), default="fiber",
                   help="fiber-only passive force (paper, default) or the passive "
                        "compliant musculotendon")
    p.add_argument("--method", choices=METHODS, default="optimize",
                   help="optimize (default), l9 or tradeoff")
    p.add_argument("--tradeoff", action="store_true", help="same as --method tradeoff")
    p.add_argument("--envelope", metavar="ENVELOPE",
                   help="design bounds for optimize/tradeoff, see below (l9 uses Table 1)")
    p.add_argument("--free-c", action="store_true",
                   help="also optimize c within [c_min, c_max] (default 0.005-0.02 m)")
    p.add_argument("--sizes", metavar="S1,S2,...",
                   help="envelope sizes in m for the trade-off (default 0.030-0.080 m)")
    add_seed(p, "seed of the multi-start")
    add_force_scale(p)
    p.add_argument("--starts", type=int_in(*STARTS), default=4,
                   help=f"SLSQP starts, {STARTS[0]} to {STARTS[1]} (default 4)")
    p.add_argument("--out", metavar="PATH",
                   help="write the design TOML here (with --all: a directory of NAME.toml)")
    p.add_argument("--plot", metavar="DIR", help="write the figures (PNG, SVG, CSV) here")
    p.add_argument("--profile", metavar="FILE",
                   help="hardware profile the design must run on (TOML; default: the default "
                        "profile): b within its spring sensor's travel, a peak tension that "
                        "renders the rated 50 N within the safety limit, the motor's holding "
                        "tension as capacity")
    p.add_argument("--profile-out", metavar="FILE",
                   help="write a hardware profile sized for the design (a longer spring sensor "
                        "when b needs one); lifts the sensor-travel limit of the design")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="with --all: run the designs on the Dask cluster of this scheduler "
                        "(tcp://HOST:8786; needs pip install 'nseca[dask]'); default: local "
                        "processes")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    add_force(p)
    p.set_defaults(func=run, flags=FLAGS)


# -- options -----------------------------------------------------------------------------

@dataclass(frozen=True)
class DesignOptions:
    """The options of ``nseca design``, typed, with ``--tradeoff`` folded into ``method``
    (:meth:`from_args` refuses flags that the method would ignore)."""

    name: str | None
    all: bool
    osim: str | None
    fit_range: str | None
    coordinate: str | None
    from_deg: float | None
    to_deg: float | None
    target: str
    method: str
    envelope: str | None
    free_c: bool
    sizes: str | None
    seed: int
    starts: int
    out: str | None
    plot: str | None
    json: bool
    force: bool
    profile: str | None = None
    profile_out: str | None = None
    force_scale: float | str = 1.0
    #: Dask scheduler address for --all (None: local processes)
    scheduler: str | None = None

    @classmethod
    def from_args(cls, ns: argparse.Namespace) -> DesignOptions:
        method = ns.method
        if ns.tradeoff:
            if method not in ("optimize", "tradeoff"):
                raise ParameterError("--tradeoff", True, f"not combined with --method {method}")
            method = "tradeoff"
        if method == "l9":  # Table 1 fixes the levels: a bound given here would be ignored
            for flag, given in (("--envelope", ns.envelope), ("--free-c", ns.free_c or None)):
                if given is not None:
                    raise ParameterError(flag, given, "omitted with --method l9 (the L9 test "
                                                      "evaluates Table 1's levels)")
        if ns.sizes is not None and method != "tradeoff":
            raise ParameterError("--sizes", ns.sizes, "omitted unless --method tradeoff")
        for flag, given in (("--profile", ns.profile), ("--profile-out", ns.profile_out)):
            if given is not None and method != "optimize":
                raise ParameterError(flag, given, "given only with --method optimize (the "
                                                  "hardware bounds the optimized design)")
        if ns.force_scale != 1.0 and method != "optimize":
            raise ParameterError("--force-scale", ns.force_scale, "given only with --method "
                                 "optimize (the L9 test and the trade-off are at full scale)")
        if ns.profile_out is not None and ns.all:
            raise ParameterError("--profile-out", ns.profile_out,
                                 "omitted with --all (one hardware profile per design)")
        scheduler = getattr(ns, "scheduler", None)
        if scheduler is not None:
            if not ns.all:
                raise ParameterError("--scheduler", scheduler, "given only with --all (one "
                                     "muscle's design runs in this process)")
            if not scheduler.strip():
                raise ParameterError("--scheduler", scheduler, "a Dask scheduler address "
                                     "such as tcp://HOST:8786")
        _check_motion_flags(ns)
        return cls(name=ns.name, all=bool(ns.all), osim=ns.osim, fit_range=ns.fit_range,
                   coordinate=ns.coordinate, from_deg=ns.from_deg, to_deg=ns.to_deg,
                   target=ns.target, method=method, envelope=ns.envelope,
                   free_c=bool(ns.free_c), sizes=ns.sizes, seed=ns.seed, starts=ns.starts,
                   out=ns.out, plot=ns.plot, json=bool(ns.json), force=bool(ns.force),
                   profile=ns.profile, profile_out=ns.profile_out,
                   force_scale=ns.force_scale, scheduler=scheduler)


def _check_motion_flags(ns: argparse.Namespace) -> None:
    """--coordinate/--from/--to choose the default range's motion: not with --range, and
    --from/--to with --all only for an explicit --coordinate (each muscle's default
    coordinate may differ)."""
    given = {flag: getattr(ns, dest) for dest, flag in MOTION_FLAGS.items()
             if getattr(ns, dest) is not None}
    if not given:
        return
    flag, value = next(iter(given.items()))
    if ns.fit_range is not None:
        raise ParameterError(flag, value, f"omitted with --range {ns.fit_range} (the motion "
                             "sets only the default fit range)")
    if ns.all and ns.coordinate is None:
        flag = "--from" if ns.from_deg is not None else "--to"
        raise ParameterError(flag, given[flag], "given with --coordinate when used with --all "
                             "(each muscle's default coordinate may differ)")


@dataclass(frozen=True)
class DesignInputs:
    """What the designs are computed from, every part checked: the muscles by name, the
    rule giving a muscle its fit range and (one muscle) that range (with ``--all`` the rule
    runs per muscle in :func:`_model_rows`), the design bounds, and the muscles of other
    types the model has."""

    muscles: dict[str, Any]
    fit_range: Callable[[Any], Any]
    ranges: dict[str, Any]
    bounds: Any
    skipped: tuple[tuple[str, str], ...] = ()


# -- input -------------------------------------------------------------------------------

def _muscles(args: DesignOptions) -> tuple[dict, list[tuple[str, str]]]:
    """The muscles to design by name, and (with --all --osim) the model's muscles of other
    types as (name, type)."""
    from nseca import muscle as mus

    skipped: list[tuple[str, str]] = []
    if args.all:
        if args.name:
            raise ParameterError("NAME", args.name, "omitted with --all")
        if args.osim:
            return dict(mus.load_osim(args.osim, skipped=skipped)), skipped
        return {n: mus.get_muscle(n) for n in mus.ARM26_MUSCLES}, skipped
    if not args.name:
        raise ParameterError("NAME", None, "a muscle name (or --all)")
    return {args.name: mus.find_muscle(args.name, args.osim)}, skipped


def _bounds(args: DesignOptions):
    from nseca.design import parse_envelope

    bounds = parse_envelope(args.envelope)
    if args.method == "optimize":  # the design must run on the hardware
        bounds = bounds.for_hardware(_hardware(args))
        if args.profile_out is not None:  # the sensor is sized for the design afterwards
            bounds = bounds.replace(sensor_travel=math.inf)
    if args.free_c and bounds.c_fixed:
        keys = {item.partition("=")[0].strip() for item in (args.envelope or "").split(",")}
        if keys & {"c", "c_min", "c_max"}:
            raise ParameterError("--free-c", True,
                                 f"used with an interval of c in --envelope (c_min < c_max), "
                                 f"not with a fixed c = {bounds.c_min!r} m")
        bounds = bounds.replace(c_min=0.005, c_max=0.02)
    return bounds


def _hardware(args: DesignOptions):
    from nseca.hardware import HardwareProfile

    return HardwareProfile.resolve(args.profile)


def _write_profile(result, args: DesignOptions) -> dict:
    """The hardware profile sized for the design (``--profile-out``), written whole."""
    from nseca.design.hardware_fit import size_profile

    sized, changes = size_profile(_hardware(args), result.mechanism)
    sized.save(args.profile_out)
    return {"profile_file": str(args.profile_out), "profile_changes": changes}


def _sizes(text: str | None):
    from nseca.design import DEFAULT_SIZES

    if text is None:
        return DEFAULT_SIZES
    try:
        sizes = [float(s) for s in text.split(",") if s.strip()]
    except ValueError:
        raise ParameterError("sizes", text, "comma-separated lengths in m") from None
    if not sizes or any(not math.isfinite(s) or s <= 0 for s in sizes):
        raise ParameterError("sizes", text, "comma-separated positive lengths in m")
    return tuple(sorted(sizes))


# -- output ------------------------------------------------------------------------------

def _mm(x: float) -> str:
    return f"{x * 1e3:.2f} mm"


def _range_text(fr) -> str:
    return f"fit range {_mm(fr.lo)} to {_mm(fr.hi)} ({fr.source})"


def _print_design(d) -> None:
    m = d.mechanism
    scale = "" if d.force_scale == 1.0 else f", force scale S = {d.force_scale:.6g}"
    print(f"{d.muscle}: {d.method} (target: {d.target}{scale})")
    print(f"  {_range_text(d.fit_range)}")
    print(f"  k = {m.k:.2f} N/m   a = {_mm(m.a)}   b = {_mm(m.b)}   c = {_mm(m.c)}")
    print(f"  RMSE {d.rmse:.4g} N   max error {d.max_error:.4g} N   R² {d.r_squared:.6f}")
    print(f"  stroke {_mm(d.stroke)}   peak tension over the range {d.peak_force:.2f} N")
    print(f"  active constraints: {', '.join(d.active_constraints) or 'none'}")
    for note in d.notes:
        print(f"  note: {note}")


def _print_l9(r) -> None:
    print(f"{r.muscle}: L9(3^4) orthogonal test of Table 1 (target: {r.target})")
    print(f"  {_range_text(r.fit_range)}")
    print(f"  {'group':>5} {'k/(N/m)':>8} {'a/mm':>6} {'b/mm':>6} {'c/mm':>6} {'stroke/mm':>9}"
          f" {'covers':>6} {'rmse/N':>8} {'max/N':>8} {'rmse_covered/N':>14}")
    for g in (*r.groups, r.paper_stated):
        m, x = g.mechanism, g.metrics
        label = str(g.group) if g.group else "paper"
        print(f"  {label:>5} {m.k:8.0f} {m.a * 1e3:6.1f} {m.b * 1e3:6.1f} {m.c * 1e3:6.1f} "
              f"{x.stroke * 1e3:9.2f} {'yes' if x.covers_range else 'NO':>6} {x.rmse:8.3f} "
              f"{x.max_error:8.3f} {x.rmse_covered:14.3f}")
    print(f"  best: group {r.best}" + ("" if r.best_covers_range else
                                      " (no group covers the range: best over covered part)"))
    ra = r.range_analysis()
    print("  range analysis (mean rmse_covered per level 1/2/3, range R, best level):")
    for f in ra["order"]:
        means = "/".join(f"{v:.3f}" for v in ra[f]["level_means"])
        print(f"    {f}: {means} N   R {ra[f]['range']:.3f} N   best level {ra[f]['best_level']}")
    print("  'paper' = the paper's stated set (4250 N/m, 0.025, 0.025, 0.01 m); rmse inf = the "
          "stroke ends before the range does")


def _result_for(muscle, args: DesignOptions, fr, bounds):
    from nseca.design import l9_test, optimize_design, size_tradeoff
    from nseca.design.scale import auto_force_scale

    if args.method == "l9":
        return l9_test(muscle, fr, args.target)
    if args.method == "tradeoff":
        return size_tradeoff(muscle, _sizes(args.sizes), fr, args.target, base=bounds,
                             seed=args.seed, n_starts=args.starts)
    if args.force_scale == "auto":
        return auto_force_scale(muscle, fr, args.target, bounds=bounds, seed=args.seed,
                                n_starts=args.starts)
    return optimize_design(muscle, fr, args.target, bounds=bounds, seed=args.seed,
                           n_starts=args.starts, force_scale=args.force_scale)


@dataclass(frozen=True)
class _Job:
    """A muscle's design with the command's options (picklable: it runs in a worker)."""

    args: DesignOptions
    bounds: Any

    def __call__(self, muscle, fr):
        return _result_for(muscle, self.args, fr, self.bounds)  # optimize checks the range


def _write_outputs(name: str, muscle, result, args: DesignOptions, out_path: Path | None,
                   plot_dir: Path | None) -> dict:
    from nseca.design import DesignResult, L9Result, TradeoffResult
    from nseca.report import fig_design

    written: dict[str, object] = {}
    design = result.to_design() if isinstance(result, L9Result) else result
    if plot_dir is not None:  # figures first: the design file is the last thing written
        figs = []
        if isinstance(result, L9Result):
            figs.append(fig_design.plot_l9(result, plot_dir, f"fig6_l9_curves_{name}", muscle))
        if isinstance(design, DesignResult):
            figs.append(fig_design.plot_design(design, muscle, plot_dir,
                                               f"fig13_passive_design_{name}"))
        if isinstance(result, TradeoffResult):
            figs.append(fig_design.plot_tradeoff(result, plot_dir, f"design_tradeoff_{name}"))
        written["figures"] = [f.to_dict() for f in figs]
    if out_path is not None and isinstance(design, DesignResult):
        written["design_file"] = str(design.save(out_path))
    return written


def _new_directory(stack: contextlib.ExitStack, final: Path) -> Path:
    """Where to write the files of directory ``final`` (:func:`output_directory`)."""
    return stack.enter_context(output_directory(final))


def _write_all(results: dict, muscles: dict, args: DesignOptions) -> dict[str, dict]:
    """Write every design file and figure; a failure leaves no new directory behind."""
    outputs: dict[str, dict] = {}
    moves: list[tuple[str, str]] = []
    with contextlib.ExitStack() as stack:
        out_dir = plot_dir = None
        if args.out is not None and args.all:
            out_dir = _new_directory(stack, Path(args.out))
            moves.append((str(out_dir), str(Path(args.out))))
        if args.plot is not None:
            plot_dir = _new_directory(stack, Path(args.plot))
            moves.append((str(plot_dir), str(Path(args.plot))))
        for n, r in results.items():
            out = None
            if args.out is not None:
                out = out_dir / f"{n}.toml" if out_dir is not None else Path(args.out)
            outputs[n] = _write_outputs(n, muscles[n], r, args, out, plot_dir)
    # report the final paths, not the temporary ones
    for written in outputs.values():
        if "design_file" in written:
            written["design_file"] = _moved(written["design_file"], moves)
        for fig in written.get("figures", []):
            fig["files"] = {k: _moved(v, moves) for k, v in fig["files"].items()}
    return outputs


def _moved(path: str, moves: list[tuple[str, str]]) -> str:
    for tmp, final in moves:
        if tmp != final and path.startswith(tmp + os.sep):
            return final + path[len(tmp):]
    return path


# -- the command -------------------------------------------------------------------------

def _check_outputs(opts: DesignOptions) -> None:
    """Output paths allowed for the method and safe to write, before any work."""
    if opts.method == "tradeoff" and opts.out is not None:
        raise ParameterError("--out", opts.out, "not used with --method tradeoff "
                                                "(use --plot for the table's CSV)")
    if opts.out is not None:
        check_output(opts.out, flag="--out", kind="dir" if opts.all else "file",
                     force=opts.force)
    if opts.plot is not None:
        check_output(opts.plot, flag="--plot", kind="dir", force=opts.force)
    if opts.profile_out is not None:
        check_output(opts.profile_out, flag="--profile-out", kind="file", force=opts.force)


def _range_for(opts: DesignOptions, user_range):
    """The fit range of a muscle: the user's, or from the model's motion."""
    from nseca.design import default_fit_range

    def fit_range(m):
        return user_range or default_fit_range(m, opts.target, osim=opts.osim,
                                               coordinate=opts.coordinate,
                                               from_deg=opts.from_deg, to_deg=opts.to_deg)
    return fit_range


def _inputs(opts: DesignOptions) -> DesignInputs:
    """Every input checked before any work: range, envelope, sizes, outputs, muscles, and
    (for ``optimize`` of one muscle) that its range is reachable within the envelope.
    With ``--all`` the ranges are left to :func:`_model_rows` (one muscle's failure is
    its row's reason)."""
    from nseca.design import check_reachable, parse_range

    user_range = parse_range(opts.fit_range) if opts.fit_range is not None else None
    bounds = _bounds(opts)
    if opts.method == "tradeoff":
        _sizes(opts.sizes)
    _check_outputs(opts)
    muscles, skipped = _muscles(opts)
    fit_range = _range_for(opts, user_range)
    if opts.all:
        return DesignInputs(muscles, fit_range, {}, bounds, tuple(skipped))
    ranges = {n: fit_range(m) for n, m in muscles.items()}
    if opts.method == "optimize":  # detect an unreachable range before any work
        for n, fr in ranges.items():
            try:
                check_reachable(fr, bounds)
            except DomainError as exc:
                raise DomainError(f"{n}: {exc}") from None
    return DesignInputs(muscles, fit_range, ranges, bounds)


def _model_rows(opts: DesignOptions, inputs: DesignInputs) -> list:
    """One :class:`~nseca.design.batch.DesignRow` per muscle of the model, in local
    processes or on the Dask cluster of ``--scheduler`` (a progress bar on a terminal, not
    with ``--json``)."""
    from nseca.design.batch import default_workers, design_rows

    return design_rows(inputs.muscles, _Job(opts, inputs.bounds), inputs.fit_range,
                       skipped=inputs.skipped, workers=default_workers(),
                       progress=not opts.json, scheduler=opts.scheduler)


def _design_one(opts: DesignOptions, inputs: DesignInputs) -> dict:
    """The design of the one muscle."""
    (n, m), = inputs.muscles.items()
    return {n: _result_for(m, opts, inputs.ranges[n], inputs.bounds)}


def _print_results_json(opts: DesignOptions, results: dict, outputs: dict) -> None:
    docs = [{**r.to_dict(), **outputs[n]} for n, r in results.items()]
    print_json(docs[0])


def _print_rows_json(rows: list, outputs: dict) -> None:
    from nseca.design.batch import DESIGNED, INFEASIBLE, SKIPPED

    docs = [{**r.to_dict(), **outputs.get(r.muscle, {})} for r in rows]
    count = {k: sum(r.status == k for r in rows) for k in (DESIGNED, INFEASIBLE, SKIPPED)}
    print_json({"muscles": docs, "summary": count})


def _source_kind(source: str) -> str:
    """The short form of a fit range's source for the table (the JSON has it whole)."""
    head = source.split(":", 1)[0]
    return head if len(head) <= 40 else head[:39] + "…"


def _print_rows_text(rows: list, outputs: dict) -> None:
    """The --all table: one line per muscle, then each designed muscle's written files."""
    from nseca.design.batch import DESIGNED, INFEASIBLE, SKIPPED

    count = {k: sum(r.status == k for r in rows) for k in (DESIGNED, INFEASIBLE, SKIPPED)}
    print(f"{len(rows)} muscles: {count[DESIGNED]} designed, {count[INFEASIBLE]} infeasible, "
          f"{count[SKIPPED]} skipped")
    head = (f"{'muscle':<16} {'status':<10} {'S':>7} {'k N/m':>8} {'a mm':>6} {'b mm':>6} "
            f"{'c mm':>5} {'range mm':>12} {'RMSE N':>9} {'RMSE %':>7}  range source / reason")
    print(head)
    for r in rows:
        d = r.design
        if d is not None:
            m = d.mechanism
            pct = 100.0 * d.rmse / r.target_peak if r.target_peak else float("nan")
            rng = f"{d.fit_range.lo * 1e3:.1f}-{d.fit_range.hi * 1e3:.1f}"
            print(f"{r.muscle:<16} {r.status:<10} {d.force_scale:7.4g} {m.k:8.0f} "
                  f"{m.a * 1e3:6.1f} {m.b * 1e3:6.1f} {m.c * 1e3:5.1f} {rng:>12} "
                  f"{d.rmse:9.4g} {pct:7.3g}  {_source_kind(d.fit_range.source)}")
        else:
            print(f"{r.muscle:<16} {r.status:<10} {'':>7} {'':>8} {'':>6} {'':>6} {'':>5} "
                  f"{'':>12} {'':>9} {'':>7}  {r.reason}")
    for r in rows:
        if outputs.get(r.muscle):
            print(f"{r.muscle}:")
            _print_written(outputs[r.muscle])


def _print_tradeoff(name: str, r) -> None:
    print(f"{name}: size-accuracy trade-off (target: {r.target}), envelope a <= s, "
          f"b + c <= s")
    print(f"  {_range_text(r.fit_range)}")
    print("\n".join("  " + line for line in r.table().splitlines()))


def _print_written(written: dict) -> None:
    for key, value in written.items():
        if key in ("design_file", "profile_file"):
            print(f"  wrote {value}")
        elif key == "profile_changes":
            print("  hardware: " + ("; ".join(value) if value else
                                    "the profile fits the design as it is"))
        else:
            for f in value:
                print("  wrote " + ", ".join(f["files"].values()))


def _print_results_text(results: dict, outputs: dict) -> None:
    from nseca.design import DesignResult, L9Result, TradeoffResult

    for n, r in results.items():
        if isinstance(r, L9Result):
            _print_l9(r)
        elif isinstance(r, TradeoffResult):
            _print_tradeoff(n, r)
        elif isinstance(r, DesignResult):
            _print_design(r)
        _print_written(outputs[n])


def _run_all(opts: DesignOptions, inputs: DesignInputs) -> int:
    """--all: a row per muscle; exit 0 when at least one was designed, 2 when none."""
    rows = _model_rows(opts, inputs)
    results = {r.muscle: r.result for r in rows if r.result is not None}
    outputs = _write_all(results, inputs.muscles, opts)  # every result computed: now write
    if opts.json:
        _print_rows_json(rows, outputs)
    else:
        _print_rows_text(rows, outputs)
    return 0 if results else 2


def run(args: argparse.Namespace) -> int:
    opts = DesignOptions.from_args(args)
    inputs = _inputs(opts)
    if opts.all:
        return _run_all(opts, inputs)
    results = _design_one(opts, inputs)
    outputs = _write_all(results, inputs.muscles, opts)  # every result computed: now write
    if opts.profile_out is not None:
        (name, result), = results.items()
        outputs[name].update(_write_profile(result, opts))
    if opts.json:
        _print_results_json(opts, results, outputs)
    else:
        _print_results_text(results, outputs)
    return 0
