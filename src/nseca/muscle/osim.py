"""Read the Thelen2003Muscle actuators of an OpenSim ``.osim`` model (plain XML, no OpenSim).

Every ``Thelen2003Muscle`` element of the model is read; a property absent from the file
takes the value of a ``Thelen2003Muscle`` in the model's ``<defaults>`` section if there is
one, else OpenSim 4.6's default. Values OpenSim 4.6 rejects (minimum_activation < 0.01,
min_control below 0.01 or below minimum_activation — common in older files such as
arm26.osim) are kept as they are in the file, listed in each muscle's ``notes`` and
reported with :func:`warnings.warn` (:class:`OsimCompatibilityWarning`).

A model is named by a path or by the name of a model that ships with nseca
(:data:`BUILTIN_MODELS`, resolved by :func:`resolve_model`): ``load_osim("arm26")`` reads
the packaged copy of OpenSim's arm26 model.

Parsing is bounded: a file larger than :data:`MAX_OSIM_BYTES` is refused before it is
read, and parsing that takes longer than :data:`MAX_PARSE_SECONDS` is stopped; both give
a :class:`~nseca.errors.FileFormatError` naming the file and the limit.
"""

from __future__ import annotations

import importlib.resources
import os
import stat
import time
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


#: Models that ship with nseca (package data, ``nseca/data/models``), by name. A bare
#: name (no directory, no suffix) that is a key here means the packaged file; see
#: :func:`resolve_model`. arm26 is an unmodified copy of OpenSim's arm26.osim (Apache-2.0;
#: see ``nseca/data/models/NOTICE.md``).
BUILTIN_MODELS: dict[str, Path] = {
    "arm26": Path(str(importlib.resources.files("nseca") / "data" / "models" / "arm26.osim")),
}

#: Largest ``.osim`` file :func:`load_osim` reads [bytes]: 32 MiB. An arm-scale model is
#: under 1 MB (arm26.osim: 79 kB) and the biggest published full-body models are a few MB
#: (meshes live in separate files), so this leaves a margin of about ten. It also bounds
#: the cost of a hostile file: the element tree of 32 MiB of XML needs at most about
#: 0.75 GB, and a 32 MiB comment parses in well under a second.
MAX_OSIM_BYTES = 32 * 1024 * 1024

#: Longest time :func:`load_osim` spends parsing one file [s]: 10 s. arm26.osim parses in
#: milliseconds and a few-MB model in well under a second; a file that needs longer is not
#: a model this reader is for. Checked after every chunk fed to the parser.
MAX_PARSE_SECONDS = 10.0

#: First and largest chunk fed to the XML parser [bytes]. Chunks double in size: expat
#: re-scans a token that spans chunks (one huge comment or text) on every feed, so a fixed
#: small chunk would make that quadratic; doubling keeps it linear while the time limit
#: is still checked at least every 4 MiB.
_FIRST_CHUNK = 64 * 1024
_MAX_CHUNK = 4 * 1024 * 1024


def _separators() -> tuple[str, ...]:
    return tuple(s for s in ("/", os.sep, os.altsep) if s)


def _is_bare_name(text: str) -> bool:
    return bool(text) and not any(s in text for s in _separators()) and not Path(text).suffix


def resolve_model(spec: str | os.PathLike[str]) -> Path:
    """The file an OpenSim model ``spec`` names: a built-in model's name or a path.

    A ``spec`` with no path separator and no suffix that is a key of
    :data:`BUILTIN_MODELS` (``"arm26"``) resolves to the packaged file, even if a file of
    that name exists in the working directory (write ``./arm26`` for that one). Anything
    else is a path and is returned as given (``Path(spec)``, not checked here; the loader
    reports a missing file) — except a bare name (no separator, no suffix) that is neither
    a built-in model nor an existing file, which raises
    :class:`~nseca.errors.FileFormatError` ("no such file, and not a built-in model")
    listing the built-in names, so a misspelt built-in name does not read as a missing
    file only.
    """
    if not isinstance(spec, (str, os.PathLike)):
        raise ParameterError("model", spec, "a path to an .osim file or the name of a "
                             f"built-in model ({', '.join(BUILTIN_MODELS)})",
                             owner="resolve_model")
    text = os.fspath(spec)
    if isinstance(text, bytes):
        text = os.fsdecode(text)
    if _is_bare_name(text):
        builtin = BUILTIN_MODELS.get(text)
        if builtin is not None:
            return builtin
        if not Path(text).exists():
            raise FileFormatError(text, "<file>", "no such file, and not a built-in model "
                                  f"name (built-in models: {', '.join(BUILTIN_MODELS)})")
    return Path(text)


def missing_model_hint(path: str | os.PathLike[str]) -> str:
    """A hint to add to "no such file" when ``path`` looks like a built-in model's file.

    For a missing ``arm26.osim`` it is " (the built-in model is named 'arm26', without a
    suffix)"; empty unless ``path``'s file name is a built-in model's name plus a suffix.
    """
    p = Path(path)
    if p.stem in BUILTIN_MODELS and p.suffix:
        return f" (the built-in model is named {p.stem!r}, without a suffix)"
    return ""


def _parse_bounded(p: Path, spath: str) -> ET.Element:
    """Parse ``p`` as XML within :data:`MAX_OSIM_BYTES` and :data:`MAX_PARSE_SECONDS`."""
    limit = MAX_OSIM_BYTES
    try:
        st = os.stat(p)
    except FileNotFoundError:
        raise FileFormatError(spath, "<file>", "no such file" + missing_model_hint(p)) from None
    except OSError as exc:
        raise FileFormatError(spath, "<file>", f"cannot be read ({exc.strerror or exc})") from None
    if stat.S_ISDIR(st.st_mode):
        raise FileFormatError(spath, "<file>", "is a directory, not an .osim file")

    def too_big(size: str) -> FileFormatError:
        return FileFormatError(spath, "<file>", f"is {size}, larger than the limit of "
                               f"{limit} bytes ({limit / 2**20:g} MiB) for an .osim model; "
                               "refused without reading it")

    if st.st_size > limit:
        raise too_big(f"{st.st_size} bytes ({st.st_size / 2**20:.1f} MiB)")
    seconds = MAX_PARSE_SECONDS
    parser = ET.XMLParser(target=ET.TreeBuilder())
    t0 = time.perf_counter()
    done = 0
    chunk = _FIRST_CHUNK
    try:
        with open(p, "rb") as f:
            while True:
                data = f.read(min(chunk, limit + 1 - done))
                if not data:
                    break
                done += len(data)
                if done > limit:  # grew after stat, or not a regular file
                    raise too_big(f"more than {limit} bytes")
                parser.feed(data)
                chunk = min(2 * chunk, _MAX_CHUNK)
                if time.perf_counter() - t0 > seconds:
                    raise FileFormatError(
                        spath, "<file>", f"parsing took longer than the limit of {seconds:g} s "
                        f"(stopped after {done} of {st.st_size} bytes); not an .osim model "
                        "this reader accepts")
            return parser.close()
    except ET.ParseError as exc:
        line, col = exc.position
        raise FileFormatError(spath, f"XML at line {line}, column {col}",
                              f"malformed or truncated XML ({exc})") from None
    except IsADirectoryError:
        raise FileFormatError(spath, "<file>", "is a directory, not an .osim file") from None
    except OSError as exc:
        raise FileFormatError(spath, "<file>", f"cannot be read ({exc.strerror or exc})") from None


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


def load_osim(path: str | os.PathLike[str],
              skipped: list[tuple[str, str]] | None = None) -> dict[str, Muscle]:
    """Every Thelen2003Muscle of the ``.osim`` model ``path``, by name, in file order.

    The muscles of other types (:data:`OTHER_MUSCLES`) are not read: they are reported with
    a :class:`OsimCompatibilityWarning`, or, when ``skipped`` is a list, appended to it as
    (name, type) pairs instead.

    ``path`` is a file or the name of a built-in model (``"arm26"``; :func:`resolve_model`).
    Raises :class:`~nseca.errors.FileFormatError` (naming the file and the element) for a
    missing, malformed or truncated file, a file larger than :data:`MAX_OSIM_BYTES` or
    slower to parse than :data:`MAX_PARSE_SECONDS`, a file that is not an OpenSim model,
    one with no Thelen2003Muscle, a non-numeric property, or a property value outside its
    allowed range. Values OpenSim 4.6 rejects are reported, not changed (see the module
    doc).
    """
    p = resolve_model(path)
    spath = str(p)
    root = _parse_bounded(p, spath)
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
            if skipped is not None:
                skipped.append((el.get("name", "?"), el.tag))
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
    if others and skipped is None:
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


def find_muscle(name: str, osim: str | os.PathLike[str] | None = None) -> Muscle:
    """Muscle ``name`` of the model ``osim`` (a path or a built-in model name), or of the
    built-in arm26 library when ``osim`` is None.

    An unknown name raises :class:`~nseca.errors.ParameterError` (field ``muscle``) listing
    the names there are; the model file's own errors are those of :func:`load_osim`.
    """
    from nseca.muscle.library import ARM26_MUSCLES, get_muscle

    if osim is None:
        if name not in ARM26_MUSCLES:
            raise ParameterError("muscle", name, f"one of the built-in muscles "
                                 f"{', '.join(ARM26_MUSCLES)} (or a muscle of a model given "
                                 "with --osim)")
        return get_muscle(name)
    muscles = load_osim(osim)
    if name not in muscles:
        raise ParameterError("muscle", name, f"one of the muscles in {osim}: "
                             f"{', '.join(muscles)}")
    return muscles[name]
