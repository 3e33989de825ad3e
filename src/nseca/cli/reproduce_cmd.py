"""``nseca reproduce``: rebuild the paper's results as an HTML report (the main job)."""

from __future__ import annotations

import argparse
import sys

from nseca.cli.args import add_force, add_force_scale, add_seed
from nseca.cli.common import print_json

#: Library field → the flag the user wrote (for error messages).
FLAGS = {"muscle": "--muscle", "get_muscle.name": "--muscle", "seed": "--seed",
         "out": "--out", "workers": "--workers", "force_scale": "--force-scale"}


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reproduce",
        help="rebuild the paper's results as a report (figures, data, paper-vs-nseca table)",
        description="Run every stage of the paper on built-in defaults — muscle (Fig. 2), "
        "design (Fig. 6, 13), friction (Fig. 9–10), step (Fig. 11), sine (Fig. 12), passive "
        "(Fig. 13), contraction (Fig. 14–15), isometric and quick-release — and write "
        "DIR/index.html, DIR/summary.json and every figure as PNG, SVG and CSV. The report "
        "is built in a temporary folder and moved into place at the end. --out must be a new "
        "folder or a report nseca wrote; if a stage fails, an existing report is kept and "
        "the new one is written beside it.",
    )
    p.add_argument("--out", default="nseca-report", metavar="DIR",
                   help="report folder (new, or an nseca report: replaced whole at the end; "
                   "default nseca-report)")
    p.add_argument("--muscle", default="BIClong", help="muscle name (default BIClong)")
    p.add_argument("--osim", metavar="FILE", help="read the muscle from this OpenSim model "
                   "(an .osim file, or arm26 for the built-in one)")
    p.add_argument("--profile", metavar="FILE", help="hardware profile: a TOML file, 'twin' "
                   "(the default: the paper-calibrated twin, docs/twin.md) or 'dissipative'")
    add_seed(p)
    add_force_scale(p)
    p.add_argument("--workers", type=int, default=2, choices=(1, 2),
                   help="processes to run the stages in (default 2; the numbers are the same)")
    p.add_argument("--json", action="store_true", help="print summary.json's content")
    add_force(p)
    p.set_defaults(func=run, flags=FLAGS)


def _print_table(table: list[dict]) -> None:
    def fmt(v: object) -> str:
        if v is None:
            return "—"
        return f"{v:.4g}" if isinstance(v, float) else str(v)

    cols = ("quantity", "paper", "nseca_paper", "nseca_improved", "bound", "unit")
    heads = ("quantity", "paper", "nseca (paper ctl)", "nseca (improved)", "bound", "unit")
    rows = [[fmt(r.get(c)) for c in cols] for r in table]
    widths = [max(len(h), *(len(r[i]) for r in rows)) if rows else len(h)
              for i, h in enumerate(heads)]
    print("  ".join(h.ljust(w) for h, w in zip(heads, widths, strict=True)))
    for r in rows:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)))


def run(args: argparse.Namespace) -> int:
    from nseca.report.reproduce import reproduce
    from nseca.report.stages import STAGES

    # reproduce() checks every input and --out first; the bar appears with the first stage
    bars: list = []

    def on_stage(res) -> None:
        if not args.json and sys.stderr.isatty():
            if not bars:
                from tqdm import tqdm

                bars.append(tqdm(total=len(STAGES), desc="reproduce", file=sys.stderr,
                                 leave=False))
            bars[0].set_postfix_str(f"{res.name}: {res.status}")
            bars[0].update(1)
        elif not args.json:
            print(f"[{res.status:>6}] {res.title} ({res.seconds:.1f} s)", file=sys.stderr)

    try:
        result = reproduce(args.out, muscle=args.muscle, osim=args.osim,
                           profile=args.profile, seed=args.seed, on_stage=on_stage,
                           workers=args.workers, force=args.force,
                           force_scale=args.force_scale)
    finally:
        for bar in bars:
            bar.close()
    if args.json:
        print_json(result.summary)
    else:
        _print_table(result.table)
        print(f"\nreport: {result.out}/index.html  ({result.seconds:.1f} s)")
        for s in result.stages:
            if s.status != "ok":
                print(f"stage {s.name} FAILED: {s.error}")
    if result.kept_beside is not None:
        print(f"nseca reproduce: {len(result.failed)} stage(s) failed; the report at "
              f"{result.kept_beside} was kept and the new one written to {result.out}",
              file=sys.stderr)
    return 1 if result.failed else 0
