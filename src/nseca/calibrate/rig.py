"""Calibrate the twin to a rig's logs (docs/twin.md): the ``identify-rig`` protocol's
RunLog CSV files (``nseca experiment identify-rig --plot DIR`` on the twin, or a real
rig's logs of the same phases) → the profile values they identify, each with its 95 %
interval (± 1.96 standard errors of its fit) and provenance.

The values come from :func:`nseca.identify.rig.identify_rig` (one implementation for
``nseca identify rig`` and ``nseca calibrate --logs``): the motor's k_t, η, Coulomb and
viscous friction, the cable stiffness, the guide-rod friction, and the pulley loss's
split into the dissipative share β and the spring-rate error e (with the KSF50 zero δ
where the pairs separate it). What the logs cannot identify keeps the profile's value
and is listed with the reason.
"""

from __future__ import annotations

import math
from typing import Any

#: RigIdentification quantity → the profile key it calibrates.
PROFILE_KEYS = {"torque_constant": "motor.torque_constant",
                "efficiency": "reducer.efficiency",
                "coulomb_friction": "motor.coulomb_friction",
                "viscous_friction": "motor.viscous_friction",
                "cable_stiffness": "cable.stiffness",
                "rod_friction": "pulley.coulomb_friction",
                "spring_rate_error": "path.spring_rate_error",
                "dissipative_share": "path.dissipative_share",
                "sensor_offset": "path.sensor_offset"}


def rig_record(ident: Any, files: list[str]) -> tuple[dict[str, float], dict[str, Any]]:
    """(profile changes, calibration record) of a :class:`RigIdentification`."""
    changes: dict[str, float] = {}
    params: dict[str, dict[str, Any]] = {}
    missing: dict[str, str] = {}
    for name, est in ident.estimates().items():
        key = PROFILE_KEYS.get(name)
        if key is None:
            continue
        if est.value is None:
            missing[key] = str(est.reason)
            continue
        lo, hi = est.interval if est.interval is not None else (math.nan, math.nan)
        value, note = float(est.value), f"identified from {est.data}" if est.data else ""
        if est.interval is None:
            note += "; no standard error: no interval"
        allowed = _allowed(key)
        if not allowed[0] <= value <= allowed[1]:
            clipped = min(max(value, allowed[0]), allowed[1])
            note += (f"; identified {value:.6g} is outside the profile's range "
                     f"[{allowed[0]:g}, {allowed[1]:g}]: written as {clipped:g}")
            value = clipped
        changes[key] = value
        params[key] = {"value": value, "low": float(lo), "high": float(hi),
                       "note": note.lstrip("; ")}
    source = f"rig logs ({len(files)} files: {', '.join(files)})"
    record = {"source": source, "targets_file": "", "provenance": f"calibrated to {source}",
              "parameters": params, "not_identifiable": missing,
              "residuals": [{"name": k, **(v if isinstance(v, dict) else {"value": v})}
                            for k, v in ident.fits.items()],
              "phases": list(ident.phases)}
    return changes, record


def _allowed(key: str) -> tuple[float, float]:
    """The closed range a profile field accepts (an open lower end as its value)."""
    import dataclasses

    from nseca.hardware.profile import _GROUPS

    group, _, name = key.partition(".")
    (f,) = [f for f in dataclasses.fields(_GROUPS[group]) if f.name == name]
    return float(f.metadata["lo"]), float(f.metadata["hi"])
