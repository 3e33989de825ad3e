"""Provenance of ``src/nseca/data/models/arm26_sweeps.json``: arm26's motion, from OpenSim.

The default fit range of a design is the extension a muscle covers in its model's motion
(:mod:`nseca.design.ranges`, :func:`nseca.design.motion.sweep_muscle`). With OpenSim
installed nseca sweeps the model itself; without it, for the built-in arm26 model, it
reads this table: every muscle × every rotational coordinate of the PACKAGED model
``src/nseca/data/models/arm26.osim`` over the coordinate's full range in 1° steps
(r_shoulder_elev −90–180°, r_elbow_flex 0–130°), every other coordinate at its default
value (0), every muscle equilibrated by OpenSim (``equilibrateMuscles``) at activation 0.01,
fiber and musculotendon lengths recorded and rounded to 1e-9 m. The computation is the
library's own (:func:`nseca.design.motion.tabulate`, which keeps OpenSim's
``equilibrateMuscles`` so the table stays OpenSim's numbers; a live ``sweep_muscle`` takes
OpenSim's path lengths with nseca's equilibrium, equal to 2e-9 m); OpenSim 4.6 rejects the
file until ``minimum_activation`` and ``min_control`` are at least 0.01, and
:func:`nseca.activation.opensim_so.load_model` raises both in memory (the file is never
rewritten). The table records the model file's
SHA-256: nseca refuses a table made from another file.

Usage::

    .venv/bin/python scripts/design_arm26_ranges.py            # print the table
    .venv/bin/python scripts/design_arm26_ranges.py --write    # regenerate the JSON

Needs the ``opensim`` package (``pip install 'nseca[opensim]'``, OpenSim 4.6); nseca does
not need it at run time. ``tests/test_design_motion.py`` checks that the shipped table
equals a fresh sweep.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "src" / "nseca" / "data" / "models"
OSIM = MODELS / "arm26.osim"
TABLE = MODELS / "arm26_sweeps.json"


def build() -> dict:
    """The table of the packaged arm26 model, with its provenance fields."""
    from nseca.design.motion import tabulate

    doc = tabulate(OSIM)
    doc["model"] = "arm26"
    doc["generated_by"] = "scripts/design_arm26_ranges.py"
    doc["units"] = {"angle": "deg", "length": "m", "default": "rad (rotational), m"}
    return doc


def render(doc: dict) -> str:
    """Compact JSON, one line per array (stable diffs), keys in insertion order."""
    def dump(value) -> str:
        return json.dumps(value, ensure_ascii=False, separators=(",", ":"))

    lines = ["{"]
    items = list(doc.items())
    for i, (key, value) in enumerate(items):
        end = "," if i < len(items) - 1 else ""
        if key != "coordinates":
            lines.append(f"  {dump(key)}:{dump(value)}{end}")
            continue
        lines.append(f"  {dump(key)}:[")
        for j, c in enumerate(value):
            lines.append("    {")
            fields = list(c.items())
            for k, (ck, cv) in enumerate(fields):
                cend = "," if k < len(fields) - 1 else ""
                if ck in ("fiber_length", "mt_length"):
                    lines.append(f"      {dump(ck)}:{{")
                    rows = list(cv.items())
                    for m, (name, arr) in enumerate(rows):
                        mend = "," if m < len(rows) - 1 else ""
                        lines.append(f"        {dump(name)}:{dump(arr)}{mend}")
                    lines.append(f"      }}{cend}")
                else:
                    lines.append(f"      {dump(ck)}:{dump(cv)}{cend}")
            lines.append("    }" + ("," if j < len(value) - 1 else ""))
        lines.append(f"  ]{end}")
    lines.append("}")
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", action="store_true",
                        help=f"regenerate {TABLE.relative_to(ROOT)} (atomically)")
    args = parser.parse_args()
    text = render(build())
    assert json.loads(text)  # the renderer writes valid JSON
    if args.write:
        from nseca.io.atomic import atomic_write

        with atomic_write(TABLE) as fh:
            fh.write(text)
        print(f"wrote {TABLE} ({len(text.encode())} bytes)")
    else:
        print(text, end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
