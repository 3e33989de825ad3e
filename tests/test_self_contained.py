"""The repository stands on its own: no reference to files beside it, built-in model data.

A user's clone has nothing next to it. So (a) no text file of the repository names a path
outside it, the old out-of-tree spec or the developers' out-of-tree design notes (the
forbidden strings are assembled here so this file does not contain them), every
``docs/<name>.md`` it cites is in the repository and every section it cites as
``docs/<name>.md, "<section>"`` is a heading of that document, (b) OpenSim's arm26 model
ships as package data and reads as the built-in muscle library, (c) ``resolve_model``
tells a built-in name from a path, (d) an oversized ``.osim`` is refused before it is
read, and (e) the command line takes ``--osim arm26``.
"""

from __future__ import annotations

import importlib.resources
import json
import os
import re
import time
import warnings
from pathlib import Path

import pytest

import nseca.muscle.osim as osim_mod
from nseca.cli import main
from nseca.errors import FileFormatError
from nseca.muscle import ARM26_MUSCLES, get_muscle, load_osim
from nseca.muscle.osim import BUILTIN_MODELS, MAX_OSIM_BYTES, MAX_PARSE_SECONDS, resolve_model
from shared_data import ARM26

ROOT = Path(__file__).resolve().parents[1]
#: What the check covers: the README and every text file of these folders.
SCANNED = ("README.md", "src", "tests", "docs", "scripts", "benchmarks")
SKIP_DIRS = {"__pycache__", ".pytest_cache", ".ruff_cache", ".hypothesis"}

#: A path beside the repository, the out-of-tree data folder, the old spec file's name, the
#: out-of-tree design notes' name (docs/architecture.md is the repository's own document).
FORBIDDEN = (".." + "/shared", "shared" + "/data", "SP" + "EC.md", "DE" + "SIGN.md")
#: The spec's bare name as a word (a citation like "(SP EC erratum)", without the space).
FORBIDDEN_WORD = re.compile(r"\b" + "SP" + r"EC\b")

#: A repository-relative citation of a document (not part of a longer path or a URL).
DOC_CITATION = re.compile(r"(?<![\w/.-])docs/([\w-]+(?:/[\w-]+)*)\.md")
#: A citation of a section: ``docs/<name>.md, "<section>"`` (the quotation may wrap lines).
SECTION_CITATION = re.compile(r'(?<![\w/.-])docs/([\w-]+(?:/[\w-]+)*)\.md,\s*"([^"]{1,100})"')


def _text_files():
    for name in SCANNED:
        top = ROOT / name
        if top.is_file():
            yield top
            continue
        for dirpath, dirnames, filenames in os.walk(top):
            dirnames[:] = [d for d in dirnames
                           if d not in SKIP_DIRS and not d.endswith(".egg-info")]
            for f in filenames:
                yield Path(dirpath) / f


def _read_text(path: Path) -> str | None:
    data = path.read_bytes()
    if b"\0" in data[:8192]:
        return None  # binary
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        return None  # binary (or not UTF-8 text)


def test_no_reference_outside_the_repository():
    hits = []
    n = 0
    for path in _text_files():
        text = _read_text(path)
        if text is None:
            continue
        n += 1
        for lineno, line in enumerate(text.splitlines(), 1):
            found = [s for s in FORBIDDEN if s in line]
            if FORBIDDEN_WORD.search(line):
                found.append(FORBIDDEN_WORD.pattern)
            if found:
                hits.append(f"{path.relative_to(ROOT)}:{lineno}: {found}: {line.strip()[:100]}")
    assert n > 100  # the walk really covered the tree
    assert not hits, ("references outside the repository (cite docs/conventions.md or "
                      "docs/architecture.md instead):\n" + "\n".join(hits))


def _headings(doc: Path) -> set[str]:
    text = doc.read_text(encoding="utf-8")
    return {m.group(1).strip() for m in re.finditer(r"^#{1,6} (.+)$", text, re.M)}


def test_cited_documents_and_sections_exist():
    """Every ``docs/<name>.md`` named anywhere is in the repository, and every section cited
    as ``docs/<name>.md, "<section>"`` is one of its headings."""
    missing, bad_sections = [], []
    cited: set[str] = set()
    for path in _text_files():
        text = _read_text(path)
        if text is None:
            continue
        where = path.relative_to(ROOT)
        for m in DOC_CITATION.finditer(text):
            cited.add(m.group(1))
            if not (ROOT / "docs" / f"{m.group(1)}.md").is_file():
                lineno = text.count("\n", 0, m.start()) + 1
                missing.append(f"{where}:{lineno}: {m.group(0)}")
        for m in SECTION_CITATION.finditer(text):
            doc = ROOT / "docs" / f"{m.group(1)}.md"
            section = " ".join(m.group(2).split())
            if section.startswith("<") or not doc.is_file():
                continue  # a placeholder like "<section>"; a missing document is listed above
            if section not in _headings(doc):
                lineno = text.count("\n", 0, m.start()) + 1
                bad_sections.append(f"{where}:{lineno}: docs/{m.group(1)}.md has no "
                                    f"section {section!r}")
    assert {"conventions", "architecture"} <= cited  # the scan really saw the citations
    assert not missing, "cited documents that are not in the repository:\n" + "\n".join(missing)
    assert not bad_sections, "cited sections that do not exist:\n" + "\n".join(bad_sections)


def test_conventions_document_has_the_cited_sections():
    text = (ROOT / "docs" / "conventions.md").read_text(encoding="utf-8")
    headings = {m.group(1).strip() for m in re.finditer(r"^#{2,3} (.+)$", text, re.M)}
    for section in ("Units", "Signs", "Erratum: Eq. 8", "Erratum: Eq. 13",
                    "Erratum: Table 1 and group 7", "Erratum: rated torque",
                    "Reading: sine offset", "Physical limits", "Friction evidence",
                    "Paper numbers", "BIClong", "Tolerances"):
        assert section in headings, section


def test_architecture_document_has_the_cited_sections():
    headings = _headings(ROOT / "docs" / "architecture.md")
    packages = ("errors", "interface", "io", "muscle", "mechanism", "design", "actuator",
                "control", "identify", "activation", "emulation", "sim", "report", "cli")
    for section in ("Layers", "Packages", *(f"nseca.{p}" for p in packages), "Import rules",
                    "Known bends", "The controller–actuator seam", "Compiled kernels",
                    "Validation and errors", "Output files", "Whole or not at all",
                    "Never over a user's file", "Command line", "Report pipeline"):
        assert section in headings, section


def test_opensim_test_data_is_in_the_repository():
    data = ARM26.parent
    assert data == ROOT / "tests" / "data" / "opensim"
    for name in ("arm26.osim", "arm26_InverseKinematics.mot",
                 "arm26_Setup_StaticOptimization.xml",
                 "std_Thelen2003Muscle_arm26_StaticOptimization_activation.sto",
                 "std_Thelen2003Muscle_arm26_StaticOptimization_force.sto", "NOTICE.md",
                 "subject01_gait2392_scaled.osim"):
        assert (data / name).is_file(), name
    notice = (data / "NOTICE.md").read_text(encoding="utf-8")
    assert "0435b081dc383498e217f92ca63bb97616145c14" in notice and "Apache" in notice
    # the setup file names its model and motion relative to itself: both sit beside it
    setup = (data / "arm26_Setup_StaticOptimization.xml").read_text(encoding="utf-8")
    for tag in ("model_file", "coordinates_file"):
        ref = re.search(rf"<{tag}>\s*(\S+)\s*</{tag}>", setup).group(1)
        assert (data / ref).is_file(), ref


# (b) the packaged model

def test_packaged_model_is_package_data_and_equals_the_test_copy():
    packaged = BUILTIN_MODELS["arm26"]
    assert packaged.is_file()
    assert packaged == Path(str(importlib.resources.files("nseca") / "data" / "models"
                                / "arm26.osim"))
    assert packaged.read_bytes() == ARM26.read_bytes()  # both unmodified copies
    assert (packaged.parent / "NOTICE.md").is_file()
    assert resolve_model("arm26") == packaged


def test_load_builtin_arm26_gives_the_library_muscles():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # its OpenSim 4.6 incompatibilities, tested elsewhere
        muscles = load_osim("arm26")
    assert set(muscles) == set(ARM26_MUSCLES)
    for name in ARM26_MUSCLES:
        assert muscles[name].params == get_muscle(name).params, name
        assert muscles[name].source == str(BUILTIN_MODELS["arm26"])


# (c) names and paths

def test_resolve_model_paths_and_names(tmp_path, monkeypatch):
    real = tmp_path / "my model.osim"
    real.write_text("<OpenSimDocument/>")
    assert resolve_model(real) == real
    assert resolve_model(str(real)) == real
    # a path-like "arm26" is still the built-in name (no separator, no suffix)
    assert resolve_model(Path("arm26")) == BUILTIN_MODELS["arm26"]
    monkeypatch.chdir(tmp_path)
    # a separator or a suffix makes it a path, even when it does not exist
    assert resolve_model("./arm26") == Path("./arm26")
    assert resolve_model("arm26.osim") == Path("arm26.osim")
    # a bare name that is a file here is that file
    (tmp_path / "mymodel").write_text("<OpenSimDocument/>")
    assert resolve_model("mymodel") == Path("mymodel")
    # a bare name that is neither: an error listing the built-in names
    with pytest.raises(FileFormatError) as exc:
        resolve_model("arm62")
    msg = str(exc.value)
    assert "arm62" in msg and "no such file" in msg and "built-in" in msg and "arm26" in msg


def test_missing_arm26_file_hints_at_the_builtin_name(tmp_path):
    with pytest.raises(FileFormatError, match="no such file") as exc:
        load_osim(tmp_path / "arm26.osim")
    assert "'arm26'" in str(exc.value)


# (d) bounded parsing

@pytest.mark.parametrize("size", [MAX_OSIM_BYTES + 1, 300 * 2**20])
def test_oversized_file_is_refused_before_reading(tmp_path, size):
    big = tmp_path / "big.osim"
    with open(big, "wb") as f:
        f.truncate(size)  # sparse: nothing is written
    t0 = time.perf_counter()
    with pytest.raises(FileFormatError) as exc:
        load_osim(big)
    assert time.perf_counter() - t0 < 2.0
    msg = str(exc.value)
    assert "big.osim" in msg and str(size) in msg and str(MAX_OSIM_BYTES) in msg
    assert "32 MiB" in msg and "larger than the limit" in msg


def test_file_at_the_limit_is_read(tmp_path):
    """One huge comment just under the limit: parsed to the end well within the time limit
    (expat re-scans a token split across chunks; the doubling chunks keep that linear)."""
    path = tmp_path / "comment.osim"
    head, tail = b"<OpenSimDocument><!--", b"--></OpenSimDocument>"
    with open(path, "wb") as f:
        f.write(head)
        f.write(b"x" * (MAX_OSIM_BYTES - len(head) - len(tail)))
        f.write(tail)
    assert path.stat().st_size == MAX_OSIM_BYTES
    t0 = time.perf_counter()
    with pytest.raises(FileFormatError, match="no Model element"):
        load_osim(path)
    assert time.perf_counter() - t0 < MAX_PARSE_SECONDS


def test_parse_time_limit_stops_with_a_clear_error(monkeypatch):
    monkeypatch.setattr(osim_mod, "MAX_PARSE_SECONDS", 0.0)
    with pytest.raises(FileFormatError) as exc:
        load_osim(ARM26)  # 79 kB: more than one chunk, so the limit is checked mid-file
    msg = str(exc.value)
    assert "arm26.osim" in msg and "longer than the limit of 0 s" in msg


# (e) the command line

def test_cli_muscle_with_builtin_osim(capsys):
    assert main(["muscle", "BIClong", "--osim", "arm26", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["muscle"]["max_isometric_force"] == 624.3
    assert d["muscle"]["optimal_fiber_length"] == 0.1157
