"""``nseca reproduce``: rebuild the paper's results as an HTML report (the main job)."""

from __future__ import annotations

import argparse
import sys
import textwrap

from nseca.cli.args import SEED_MAX, add_force, add_force_scale, add_seed, int_in, seed
from nseca.cli.common import fmt_number as _fmt
from nseca.cli.common import print_json

#: Library field → the flag the user wrote (for error messages).
FLAGS = {"muscle": "--muscle", "get_muscle.name": "--muscle", "seed": "--seed",
         "out": "--out", "workers": "--workers", "force_scale": "--force-scale",
         "ensemble": "--ensemble", "ensemble_seed": "--ensemble-seed"}
#: Width of the terminal table with the ensemble's columns.
WIDTH = 100


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "reproduce",
        help="rebuild the paper's results as a report (figures, data, paper-vs-nseca table)",
        description="Run every stage of the paper on built-in defaults — muscle (Fig. 2), "
        "design (Fig. 6, 13), friction (Fig. 9–10), step (Fig. 11), sine (Fig. 12), passive "
        "(Fig. 13), contraction (Fig. 14–15), isometric and quick-release, then step, sine, "
        "contraction and isometric for both controllers over --ensemble plants drawn from "
        "the profile's tolerances (nominal and p95 in the table, strip plots, "
        "DIR/ensemble.json) — and write "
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
    p.add_argument("--ensemble", type=int_in(0, 100_000, "a number of plants"), default=16,
                   metavar="N", help="plants drawn from the profile's tolerances for the "
                   "ensemble stage: step, sine, contraction and isometric for both "
                   "controllers on the nominal plant and N drawn ones, each plant with its "
                   "own identification; the table then shows nominal and p95 (default 16; "
                   "issue 13's acceptance uses 64; each plant costs a few seconds per "
                   "controller; 0 skips the stage)")
    p.add_argument("--ensemble-seed", type=seed, default=None, metavar="S",
                   help=f"seed of the ensemble's plant draws, an integer in [0, {SEED_MAX}] "
                   "(default: --seed)")
    p.add_argument("--json", action="store_true", help="print summary.json's content")
    add_force(p)
    p.set_defaults(func=run, flags=FLAGS)


def _goal(r: dict) -> str:
    """A row's goal cell: ``≤1.2 ✓``; a goal no ensemble assessed ``≤1.2 ?``."""
    goal, met = r.get("goal"), r.get("goal_met")
    if goal is None:
        from nseca.sim.goals import goal_for

        g = goal_for(str(r.get("experiment", "")), str(r.get("metric", "")))
        if g is None:
            return ""
        goal, met = g.limit, None
    return f"≤{goal:g} " + {True: "✓", False: "✗"}.get(met, "?")


def _value(v: object, *, at_least: bool = False, star: bool = False) -> str:
    text = _fmt(v)
    if isinstance(v, float) and v != v:  # NaN: not measured
        text = "—"
    if text == "—":
        return text
    return (">" if at_least else "") + text + ("*" if star else "")


def format_table(table: list[dict], *, seed: int | None = None, width: int = WIDTH) -> str:
    """The terminal table: the at-a-glance rows of the report
    (:func:`nseca.report.stages.headline_rows`) with their human labels; with the
    ensemble's columns (per controller the nominal plant's value and the p95; a row
    without an ensemble shows this run's value, marked ``*``) when the rows carry them.
    Within ``width`` columns (a long label wraps onto lines of its own), a legend below."""
    from nseca.report.stages import headline_rows

    rows_in = headline_rows(table) or list(table)
    ens = any(r.get("ensemble_n") is not None for r in rows_in)
    n = next((r["ensemble_n"] for r in rows_in if r.get("ensemble_n")), None)
    heads = (("quantity", "paper", "P nom", "P p95", "I nom", "I p95", "goal", "bound", "unit")
             if ens else ("quantity", "paper", "P", "I", "goal", "bound", "unit"))
    rows, marks = [], set()
    for r in rows_in:
        label = str(r.get("label") or r.get("quantity", ""))
        if r.get("abs"):
            label += " |x|"
            marks.add("abs")
        paper = r.get("paper_text") or _fmt(r.get("paper"))
        if r.get("paper_caveat") and paper != "—":
            paper += "†"
            marks.add("caveat")
        vals = []
        if r.get("controller_independent"):
            v = r.get("nseca_paper") if r.get("nseca_paper") is not None else r.get(
                "nseca_improved")
            vals = [_value(v), "—", _value(v), "—"] if ens else [_value(v), _value(v)]
            marks.add("independent")
        else:
            for c in ("paper", "improved"):
                at_least = bool(r.get(f"nseca_{c}_at_least"))
                marks.update({"at_least"} if at_least else set())
                if not ens:
                    vals.append(_value(r.get(f"nseca_{c}"), at_least=at_least))
                elif r.get("ensemble_n") is not None:
                    p95 = r.get(f"{c}_p95")
                    lost = p95 is None and r.get(f"{c}_unmeasured")
                    marks.update({"n/m"} if lost else set())
                    vals += [_value(r.get(f"{c}_nominal")), "n/m" if lost else _value(p95)]
                else:
                    vals += [_value(r.get(f"nseca_{c}"), at_least=at_least, star=True), "—"]
                    marks.add("star")
        unit = "" if r.get("unit") == "1" else str(r.get("unit", ""))
        rows.append([label, paper, *vals, _goal(r), _fmt(r.get("bound")), unit])
    widths = [max(len(h), *(len(x[i]) for x in rows)) if rows else len(h)
              for i, h in enumerate(heads)]
    # two spaces after the label, one between the right-aligned numbers; a label wider
    # than the room left wraps onto lines of its own below its numbers
    widths[0] = min(widths[0], max(width - (sum(widths[1:]) + len(heads)), len(heads[0])))
    right = set(range(1, len(heads) - 2)) | {len(heads) - 2}

    def line(x: list[str]) -> str:
        cells = [c.rjust(w) if i in right else c.ljust(w)
                 for i, (c, w) in enumerate(zip(x, widths, strict=True))]
        return (cells[0] + "  " + " ".join(cells[1:])).rstrip()

    lines = [line(list(heads))]
    for x in rows:
        parts = textwrap.wrap(x[0], widths[0], subsequent_indent="  ",
                              break_on_hyphens=False) or [""]
        lines.append(line([parts[0], *x[1:]]))
        lines += parts[1:]
    legend = ["P, I: the paper's and nseca's improved controllers."]
    if ens:
        where = f"{n} drawn plants" + (f" (seed {seed})" if seed is not None else "")
        legend.append(f"nom: on the nominal plant (the profile itself); p95: nearest-rank "
                      f"95th percentile over {where}, in the metric's bad direction.")
    else:
        legend.append("Values on this run's plant (no ensemble ran: --ensemble 0).")
    notes = {
        "star": "*: no ensemble for this row, this run's value (the report's one plant).",
        "abs": "|x|: of the magnitude.",
        "n/m": "n/m: the p95 falls on a plant where the metric could not be measured (a "
               "step that never settles).",
        "independent": "Design and passive rows need no controller: one value under both.",
        "at_least": ">x: a lower bound (the gain never fell below −3 dB up to x).",
        "caveat": "†: not like-for-like with the paper (see the report's section).",
    }
    legend += [text for key, text in notes.items() if key in marks]
    legend.append("paper ≤x: the paper gives an upper bound. goal: issue 13's bound on "
                  "the improved p95, ✓ met, ✗ not, ? not assessed (no ensemble). bound: "
                  "the plant's minimum 0.6 → 20 N step time. ÷ min step time: a ratio to "
                  "that bound. —: no value (not applicable, not measured or its stage "
                  f"failed). The headline rows; all {len(table)} rows and every column in "
                  "index.html and summary.json.")
    return "\n".join(lines + textwrap.wrap(" ".join(legend), width))


#: The table with the ensemble's columns (the name of earlier versions).
format_ensemble_table = format_table


def _print_table(table: list[dict], *, seed: int | None = None) -> None:
    print(format_table(table, seed=seed))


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
                           force_scale=args.force_scale, ensemble=args.ensemble,
                           ensemble_seed=args.ensemble_seed)
    finally:
        for bar in bars:
            bar.close()
    if args.json:
        print_json(result.summary)
    else:
        _print_table(result.table, seed=result.settings.get("ensemble_seed"))
        print(f"\nreport: {result.out}/index.html  ({result.seconds:.1f} s)")
        for s in result.stages:
            if s.status == "failed":
                print(f"stage {s.name} FAILED: {s.error}")
    if result.kept_beside is not None:
        print(f"nseca reproduce: {len(result.failed)} stage(s) failed; the report at "
              f"{result.kept_beside} was kept and the new one written to {result.out}",
              file=sys.stderr)
    return 1 if result.failed else 0
