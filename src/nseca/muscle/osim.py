"""Read the Thelen2003Muscle actuators of an OpenSim ``.osim`` model (plain XML, no OpenSim).

Every ``Thelen2003Muscle`` element of the model is read; a property absent from the file
takes the value of a ``Thelen2003Muscle`` in the model's ``<defaults>`` section if there is
one, else OpenSim 4.6's default. Values OpenSim 4.6 rejects (minimum_activation < 0.01,
min_control below 0.01 or below minimum_activation — common in older files such as
arm26.osim) are kept as they are in the file, listed in each muscle's ``notes`` and
reported with :func:`warnings.warn` (:class:`OsimCompatibilityWarning`).
"""

from __future__ import annotations

import os
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

from nseca.errors import FileFormatError, ParameterError
from nseca.muscle.model import Muscle
from nseca.muscle.parameters import OPENSIM_MIN_ACTIVATION, MuscleParameters

#: OpenSim property name → MuscleParameters field.
PROPERTY_FIELDS: dict[str, str] = {
    "max_isometric_force": "max_isometric_force",
    "optimal_fiber_length": "optimal_fiber_length",
    "tendon_slack_length": "tendon_slack_length",
    "pennation_angle_at_optimal": "pennation_angle_at_optimal",
    "max_contraction_velocity": "max_contraction_velocity",
    "activation_time_constant": "activation_time_constant",
    "deactivation_time_constant": "deactivation_time_constant",
    "FmaxTendonStrain": "fmax_tendon_strain",
    "FmaxMuscleStrain": "fmax_muscle_strain",
    "KshapeActive": "kshape_active",
    "KshapePassive": "kshape_passive",
    "Af": "af",
    "Flen": "flen",
    "fv_linear_extrap_threshold": "fv_linear_extrap_threshold",
    "maximum_pennation_angle": "maximum_pennation_angle",
    "minimum_activation": "minimum_activation",
    "min_control": "min_control",
    "max_control": "max_control",
}

#: Muscle types that this reader recognizes but does not model (reported, not read).
OTHER_MUSCLES = ("Millard2012EquilibriumMuscle", "Millard2012AccelerationMuscle",
                 "DeGrooteFregly2016Muscle", "Thelen2003Muscle_Deprecated", "Schutte1993Muscle",
                 "Schutte1993Muscle_Deprecated", "Delp1990Muscle", "Delp1990Muscle_Deprecated",
                 "RigidTendonMuscle", "McKibbenActuator", "ContDerivMuscle_Deprecated")


class OsimCompatibilityWarning(UserWarning):
    """A model file holds values OpenSim 4.6 would reject; they were kept, not changed."""


def _number(path: str, where: str, text: str | None) -> float:
    try:
        return float((text or "").strip())
    except ValueError:
        raise FileFormatError(path, where, f"{text!r} is not a number") from None


def _read_properties(path: str, el: ET.Element, where: str) -> dict[str, float]:
    out: dict[str, float] = {}
    for child in el:
        field = PROPERTY_FIELDS.get(child.tag)
        if field is not None:
            out[field] = _number(path, f"{where}/{child.tag}", child.text)
    return out


def load_osim(path: str | os.PathLike[str]) -> dict[str, Muscle]:
    """Every Thelen2003Muscle of the ``.osim`` model at ``path``, by name, in file order.

    Raises :class:`~nseca.errors.FileFormatError` (naming the file and the element) for a
    missing, malformed or truncated file, a file that is not an OpenSim model, one with no
    Thelen2003Muscle, a non-numeric property, or a property value outside its allowed
    range. Values OpenSim 4.6 rejects are reported, not changed (see the module doc).
    """
    p = Path(path)
    spath = str(p)
    try:
        tree = ET.parse(p)
    except FileNotFoundError:
        raise FileFormatError(spath, "<file>", "no such file") from None
    except IsADirectoryError:
        raise FileFormatError(spath, "<file>", "is a directory, not an .osim file") from None
    except OSError as exc:
        raise FileFormatError(spath, "<file>", f"cannot be read ({exc.strerror or exc})") from None
    except ET.ParseError as exc:
        line, col = exc.position
        raise FileFormatError(spath, f"XML at line {line}, column {col}",
                              f"malformed or truncated XML ({exc})") from None
    root = tree.getroot()
    if root.tag != "OpenSimDocument":
        raise FileFormatError(spath, f"<{root.tag}>",
                              "not an OpenSim model: the root element must be OpenSimDocument")
    model = root.find("Model")
    if model is None:
        raise FileFormatError(spath, "OpenSimDocument/Model", "missing: no Model element")

    defaults: dict[str, float] = {}
    dsec = model.find("defaults")
    if dsec is not None:
        proto = dsec.find("Thelen2003Muscle")
        if proto is not None:
            defaults = _read_properties(spath, proto, "defaults/Thelen2003Muscle")

    in_defaults = {id(e) for e in dsec.iter()} if dsec is not None else set()

    muscles: dict[str, Muscle] = {}
    others: list[str] = []
    for el in model.iter():
        if id(el) in in_defaults:
            continue
        if el.tag in OTHER_MUSCLES:
            others.append(f"{el.get('name', '?')} ({el.tag})")
            continue
        if el.tag != "Thelen2003Muscle":
            continue
        name = el.get("name")
        where = f"Thelen2003Muscle[@name={name!r}]"
        if not name:
            raise FileFormatError(spath, "Thelen2003Muscle", "has no name attribute")
        if name in muscles:
            raise FileFormatError(spath, where, "duplicate muscle name")
        values = dict(defaults)
        values.update(_read_properties(spath, el, where))
        try:
            params = MuscleParameters(name=name, **values)
        except ParameterError as exc:
            raise FileFormatError(spath, f"{where}/{_opensim_name(exc.field)}",
                                  str(exc)) from None
        notes = params.opensim_issues()
        muscles[name] = Muscle(params, notes=tuple(f"{n} (kept as in {p.name})" for n in notes),
                               source=spath)
    if not muscles:
        found = f" (found other muscle types: {', '.join(others)})" if others else ""
        raise FileFormatError(spath, "Model/ForceSet",
                              f"no Thelen2003Muscle in the model{found}; only "
                              "Thelen2003Muscle is supported")
    if others:
        warnings.warn(f"{spath}: skipped muscles of unsupported types: {', '.join(others)}",
                      OsimCompatibilityWarning, stacklevel=2)
    summary = compatibility_summary(list(muscles.values()))
    if summary:
        warnings.warn(f"{spath}: {summary}", OsimCompatibilityWarning, stacklevel=2)
    return muscles


def compatibility_summary(muscles: list[Muscle]) -> str:
    """One sentence listing the values of ``muscles`` that OpenSim 4.6 rejects ("" if none)."""
    low_act = [f"{m.name}={m.params.minimum_activation:g}" for m in muscles
               if m.params.minimum_activation < OPENSIM_MIN_ACTIVATION]
    low_ctl = [f"{m.name}={m.params.min_control:g}" for m in muscles
               if m.params.min_control < max(OPENSIM_MIN_ACTIVATION,
                                             m.params.minimum_activation)]
    parts = []
    if low_act:
        parts.append(f"minimum_activation < 0.01 ({', '.join(low_act)})")
    if low_ctl:
        parts.append(f"min_control < max(0.01, minimum_activation) ({', '.join(low_ctl)})")
    if not parts:
        return ""
    return ("OpenSim 4.6 rejects " + " and ".join(parts) + "; these values are kept "
            "unchanged (see each Muscle.notes); raise them to at least 0.01 to run this model "
            "in OpenSim 4.6")


def _opensim_name(field: str) -> str:
    for k, v in PROPERTY_FIELDS.items():
        if v == field:
            return k
    return field
