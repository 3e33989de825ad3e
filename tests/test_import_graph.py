"""The import graph of ``src/nseca`` follows docs/architecture.md, "Import rules".

Every module is parsed with :mod:`ast`; every import counts — at module level, inside a
function or method, under ``if TYPE_CHECKING:`` (a type-only import still ties the
modules together). Relative imports are resolved, and ``from nseca.x import y`` is an
import of ``nseca.x.y`` when ``y`` is a submodule (otherwise of ``nseca.x``).

Importing a module also runs its packages' ``__init__``; the graph does not add those
edges (they would make every ``from nseca.pkg.sub import …`` inside ``pkg`` a circle
through ``pkg/__init__``), only the imports written in the code.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
PACKAGE = SRC / "nseca"


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _modules() -> dict[str, Path]:
    return {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _imports(name: str, path: Path, known: set[str], source: str | None = None) -> set[str]:
    """The nseca modules ``name`` (file ``path``) imports anywhere in its code."""
    text = path.read_text(encoding="utf-8") if source is None else source
    tree = ast.parse(text, filename=str(path))
    is_pkg = path.name == "__init__.py"
    package = name if is_pkg else name.rpartition(".")[0]
    out: set[str] = set()

    def add(target: str) -> None:
        # the longest known module that is ``target`` or one of its parents
        while target and target not in known:
            target = target.rpartition(".")[0]
        if target and target != name:
            out.add(target)

    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for alias in node.names:
                if alias.name == "nseca" or alias.name.startswith("nseca."):
                    add(alias.name)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")
                if node.level > 1:
                    base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if not (mod == "nseca" or mod.startswith("nseca.")):
                continue
            for alias in node.names:
                sub = f"{mod}.{alias.name}"
                add(sub if sub in known else mod)
    return out


def _graph() -> dict[str, set[str]]:
    mods = _modules()
    known = set(mods)
    return {name: _imports(name, path, known) for name, path in mods.items()}


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """One cycle path per strongly connected component with more than one module (or a
    self-loop), each as ``[a, b, ..., a]``; components found with Tarjan's algorithm."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    comps: list[list[str]] = []
    counter = [0]

    def strong(v: str) -> None:  # iterative would be longer; the graph is small
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1 or v in graph[v]:
                comps.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            strong(v)

    paths = []
    for comp in comps:
        members = set(comp)
        start = comp[0]
        # shortest path start → ... → start inside the component (breadth first)
        prev: dict[str, str] = {}
        frontier = [start]
        found = None
        while frontier and found is None:
            nxt = []
            for v in frontier:
                for w in sorted(graph[v] & members):
                    if w == start:
                        found = v
                        break
                    if w not in prev:
                        prev[w] = v
                        nxt.append(w)
                if found is not None:
                    break
            frontier = nxt
        back = []
        v = found
        while v is not None and v != start:
            back.append(v)
            v = prev.get(v)
        path = [start, *reversed(back), start]
        extra = "" if len(comp) <= len(path) - 1 else f" (component: {', '.join(comp)})"
        paths.append((" → ".join(path)) + extra)
    return paths


def _in(module: str, package: str) -> bool:
    return module == package or module.startswith(package + ".")


#: (importer package, imported package, the rule in docs/architecture.md)
FORBIDDEN = [
    ("nseca.sim", "nseca.report", "sim sits below report"),
    ("nseca.sim", "nseca.cli", "sim sits below cli"),
    ("nseca.control", "nseca.actuator", "a controller never imports the plant"),
    ("nseca.emulation", "nseca.actuator", "the virtual muscle never imports the plant"),
]


def _violations(graph: dict[str, set[str]]) -> list[str]:
    out = []
    for src, targets in sorted(graph.items()):
        for dst in sorted(targets):
            for a, b, why in FORBIDDEN:
                if _in(src, a) and _in(dst, b):
                    out.append(f"{src} imports {dst} ({why})")
            if _in(dst, "nseca.cli") and not _in(src, "nseca.cli"):
                out.append(f"{src} imports {dst} (nothing below cli imports cli)")
    return out


GRAPH = _graph()


def test_graph_sees_every_kind_of_import():
    known = {"nseca", "nseca.a", "nseca.a.m", "nseca.a.n", "nseca.b", "nseca.b.p",
             "nseca.c", "nseca.d", "nseca.e", "nseca.e.q", "nseca.f", "nseca.g"}
    src = """
from __future__ import annotations
from typing import TYPE_CHECKING
import numpy as np
from nseca.b import p
from nseca.c import SomeClass
from . import n
from ..e.q import thing
import nseca.d
if TYPE_CHECKING:
    from nseca.f import Type
def later():
    from nseca.g import helper
    return helper
"""
    got = _imports("nseca.a.m", Path("nseca/a/m.py"), known, src)
    assert got == {"nseca.b.p", "nseca.c", "nseca.a.n", "nseca.e.q", "nseca.d", "nseca.f",
                   "nseca.g"}
    # a package's own relative import resolves inside the package
    assert _imports("nseca.a", Path("nseca/a/__init__.py"), known,
                    "from .m import x\nfrom . import n\n") == {"nseca.a.m", "nseca.a.n"}
    # the real tree: a type-only import is seen (control.model reads the profile's type)
    assert "nseca.hardware.profile" in GRAPH["nseca.control.model"]
    assert len(GRAPH) > 50 and all(m.startswith("nseca") for d in GRAPH.values() for m in d)


def test_cycle_finder_reports_paths():
    g = {"x": {"y"}, "y": {"z"}, "z": {"x"}, "u": {"u"}, "v": set()}
    assert sorted(_cycles(g)) == ["u → u", "x → y → z → x"]


def test_no_cycles():
    cycles = _cycles(GRAPH)
    if cycles:
        pytest.fail(f"{len(cycles)} import cycle(s):\n  " + "\n  ".join(cycles))


def test_layer_rules():
    bad = _violations(GRAPH)
    if bad:
        pytest.fail(f"{len(bad)} forbidden import(s):\n  " + "\n  ".join(bad))
