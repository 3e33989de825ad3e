"""nseca.datasheet: the datasheet of one actuator — a hardware profile and a mechanism
design — as HTML and PDF (issue 15, item 3; docs/datasheet.md).

The datasheet habit of actuator toolboxes (the Compliant Joint Toolbox's), for a
muscle-like actuator: the passive force–extension curve against the muscle's, stiffness
against force, the force–speed envelope at the cable (peak from the driver's current and
the supply voltage, continuous from the winding's thermal model), force bandwidth against
amplitude, step time against step size, stroke, the friction band, the sensors'
resolutions, mass and size. Every number comes from the models:

- :mod:`~nseca.datasheet.inputs` — the design, the profile and the muscle, checked;
- :mod:`~nseca.datasheet.envelope` — the force–speed envelope (Eq. 17–18, 22–23);
- :mod:`nseca.hardware.thermal` — the winding's two-node thermal model;
- :mod:`~nseca.datasheet.mechanics` — stiffness (Eq. 15–16), friction band (Eq. 19–20);
- :mod:`~nseca.datasheet.dynamics` — bandwidth (the ``bode`` experiment and the
  tension-rate bound) and step time (the time-optimal bound);
- :mod:`~nseca.datasheet.sensors` — the sensors' resolutions;
- :mod:`~nseca.datasheet.sheet` — :class:`Datasheet`, its sections and tables;
- :mod:`~nseca.datasheet.figures`, :mod:`~nseca.datasheet.render` — figures, HTML, PDF.

It sits at the level of :mod:`nseca.report` (it draws with the report's figure plumbing
and runs an experiment); ``nseca reproduce`` can call :func:`write_datasheet` for the design
it used.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

from nseca.datasheet.inputs import ActuatorInputs, DesignSpec, ProfileSpec, resolve_inputs
from nseca.datasheet.sheet import Datasheet, build_datasheet

__all__ = ["ActuatorInputs", "Datasheet", "build_datasheet", "resolve_inputs",
           "write_datasheet", "write_files"]


def write_files(ds: Datasheet, out_dir: str | os.PathLike[str]) -> dict[str, Any]:
    """Write ``ds`` into ``out_dir`` (whole or nothing for a new folder:
    :func:`nseca.io.atomic.output_directory`): ``datasheet.html``, ``datasheet.pdf`` and
    the figures (PNG, SVG, CSV). Returns ``{"html", "pdf", "figures"}`` with the final
    paths and each figure's caption."""
    from nseca.datasheet.figures import draw_figures
    from nseca.datasheet.render import write_html, write_pdf
    from nseca.io.atomic import output_directory

    final = Path(out_dir)
    with output_directory(final) as tmp:
        tmp = Path(tmp)
        figs = draw_figures(ds, tmp)
        write_html(ds, tmp, figs)
        write_pdf(ds, tmp, figs)
    return {"html": final / "datasheet.html", "pdf": final / "datasheet.pdf",
            "figures": {k: {"caption": f.caption,
                            "files": {e: str(final / Path(p).name) for e, p in f.files.items()}}
                        for k, f in figs.items()}}


def write_datasheet(design: DesignSpec, profile: ProfileSpec, out_dir: Path, *,
                    osim: str | os.PathLike[str] | None = None) -> dict[str, Any]:
    """The datasheet of ``design`` on ``profile`` written into ``out_dir``.

    ``design``: a :class:`~nseca.design.DesignResult`, a design file or None (the
    experiments' default: L9 group 7 for BIClong); ``profile``: a
    :class:`~nseca.hardware.HardwareProfile`, a TOML file, a variant name or None (the
    calibrated twin); ``osim``: the model the design's muscle comes from. Returns
    ``{"html": Path, "pdf": Path, "figures": {...}, "datasheet": Datasheet.to_dict()}``.
    The caller guards the output path (:func:`nseca.io.outguard.check_output`)."""
    ds = build_datasheet(resolve_inputs(design, profile, osim=osim))
    return {**write_files(ds, out_dir), "datasheet": ds.to_dict()}
