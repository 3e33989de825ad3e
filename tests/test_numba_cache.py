"""numba's on-disk cache cannot go stale (nseca._numba_cache; docs/architecture.md,
"Compiled kernels").

numba checks only the decorated function's own file. ``control.force.force_kernel`` calls
``control.safety.supervise``, which returns the fault code ``ENCODER_INVALID`` — a
constant of another module, frozen into force_kernel's machine code. The test copies the
package, runs the force controller on a sample without a motor angle in a fresh process
(fault output = ENCODER_INVALID), runs it again (the cache is reused: a cache hit, no
file rewritten), changes the constant in the copy and runs it once more: the kernel must
return the new value (numba alone would load the old code from force.py's unchanged
cache entry and return the old one).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from nseca import _numba_cache

PACKAGE = Path(__file__).resolve().parents[1] / "src" / "nseca"

PROBE = r"""
import json, math
import numpy as np
import nseca
from nseca.control import force, safety
from nseca.control.force import ForceController, ForceGains
from nseca.control.model import ControllerModel
from nseca.hardware import HardwareProfile
from nseca.interface import SensorSample
from nseca.mechanism import TriangularSpringMechanism

model = ControllerModel.from_profile(HardwareProfile.default(),
                                     TriangularSpringMechanism.paper_group7(), None)
ctl = ForceController(model, np.zeros((1, 4)), ForceGains(), dt=1e-3)
ctl.step(SensorSample(t=0.0, spring_deflection=0.001, motor_angle=math.nan,
                      motor_current=0.0))
st = force.force_kernel.stats
print(json.dumps({
    "fault": ctl.last_diagnostics()[ctl.output_names.index("fault")],
    "code": safety.ENCODER_INVALID, "file": nseca.__file__,
    "cache_dir": nseca.numba_cache_dir, "cache_path": st.cache_path,
    "hits": sum(st.cache_hits.values()), "misses": sum(st.cache_misses.values())}))
"""


def _env(copy_root: Path, cache: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if not (k.startswith("NUMBA_") or k.startswith("_NSECA_") or k == "PYTHONPATH")}
    env["PYTHONPATH"] = str(copy_root)
    env["NSECA_CACHE_DIR"] = str(cache)
    return env


def _run(copy_root: Path, cache: Path) -> dict:
    out = subprocess.run([sys.executable, "-c", PROBE], env=_env(copy_root, cache),
                         cwd=copy_root, capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr
    res = json.loads(out.stdout.strip().splitlines()[-1])
    assert Path(res["file"]).resolve() == (copy_root / "nseca" / "__init__.py").resolve()
    return res


def _files(folder: Path) -> dict[str, int]:
    return {str(p.relative_to(folder)): p.stat().st_mtime_ns
            for p in folder.rglob("*") if p.is_file()}


def test_a_constant_changed_in_another_module_reaches_the_cached_kernel(tmp_path):
    root = tmp_path / "copy"
    shutil.copytree(PACKAGE, root / "nseca", ignore=shutil.ignore_patterns("__pycache__"))
    cache = tmp_path / "cache"

    first = _run(root, cache)
    code = first["code"]
    assert first["fault"] == code and first["misses"] >= 1
    keyed = Path(first["cache_dir"])
    assert keyed.parent == cache and re.fullmatch(r"\d[\w.+-]*-[0-9a-f]{16}", keyed.name)
    assert Path(first["cache_path"]).is_relative_to(keyed)
    written = _files(keyed)
    assert any(n.endswith(".nbi") for n in written) and any(n.endswith(".nbc")
                                                            for n in written)

    # nothing changed: the same folder, the kernel loaded from it, no file rewritten
    second = _run(root, cache)
    assert second["cache_dir"] == first["cache_dir"]
    assert second["fault"] == code and second["hits"] >= 1 and second["misses"] == 0
    assert _files(keyed) == written

    # change the constant in the other module (control/safety.py), not in force.py
    safety = root / "nseca" / "control" / "safety.py"
    text, n = re.subn(rf"^ENCODER_INVALID = {code}$", f"ENCODER_INVALID = {code + 40}",
                      safety.read_text(encoding="utf-8"), flags=re.M)
    assert n == 1, "control/safety.py no longer defines ENCODER_INVALID = <int>: update the test"
    safety.write_text(text, encoding="utf-8")
    third = _run(root, cache)
    assert third["code"] == code + 40
    assert third["fault"] == code + 40, "the cached force_kernel kept the old constant"
    assert third["cache_dir"] != first["cache_dir"]
    assert Path(third["cache_dir"]).parent == cache
    assert keyed.is_dir()  # older folders are left in place (documented)


def test_source_hash_covers_every_module_and_only_python_files(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub" / "__pycache__").mkdir(parents=True)
    (pkg / "a.py").write_text("A = 1\n")
    (pkg / "sub" / "b.py").write_text("B = 2\n")
    h0 = _numba_cache.source_hash(str(pkg))
    (pkg / "sub" / "__pycache__" / "b.cpython-311.pyc").write_bytes(b"x")
    (pkg / "data.csv").write_text("1,2\n")
    assert _numba_cache.source_hash(str(pkg)) == h0
    (pkg / "sub" / "b.py").write_text("B = 3\n")
    assert _numba_cache.source_hash(str(pkg)) != h0
    (pkg / "sub" / "b.py").write_text("B = 2\n")
    assert _numba_cache.source_hash(str(pkg)) == h0
    (pkg / "sub" / "b.py").rename(pkg / "sub" / "c.py")  # same bytes, another module
    assert _numba_cache.source_hash(str(pkg)) != h0


@pytest.mark.parametrize("environ, expect", [
    ({"NSECA_CACHE_DIR": "/c/ns", "NUMBA_CACHE_DIR": "/c/nb", "XDG_CACHE_HOME": "/x"},
     "/c/ns"),
    ({"NUMBA_CACHE_DIR": "/c/nb", "XDG_CACHE_HOME": "/x"}, "/c/nb/nseca"),
    ({"XDG_CACHE_HOME": "/x"}, "/x/nseca/numba"),
    ({"XDG_CACHE_HOME": "relative"}, os.path.expanduser("~/.cache/nseca/numba")),
    ({}, os.path.expanduser("~/.cache/nseca/numba")),
    # inherited from an nseca parent process: the user's own setting counts, not ours
    ({"NUMBA_CACHE_DIR": "/c/nb/nseca/0.1.0-0123456789abcdef",
      "_NSECA_NUMBA_CACHE_DIR": "/c/nb/nseca/0.1.0-0123456789abcdef",
      "_NSECA_USER_NUMBA_CACHE_DIR": "/c/nb"}, "/c/nb/nseca"),
    ({"NUMBA_CACHE_DIR": "/x/nseca/numba/0.1.0-0123456789abcdef",
      "_NSECA_NUMBA_CACHE_DIR": "/x/nseca/numba/0.1.0-0123456789abcdef",
      "_NSECA_USER_NUMBA_CACHE_DIR": "", "XDG_CACHE_HOME": "/x"}, "/x/nseca/numba"),
])
def test_cache_root(environ, expect):
    assert _numba_cache.cache_root(environ) == expect


def test_import_does_not_load_numba_and_sets_the_cache_dir():
    """Importing the models does not pull in numba (its import costs ≈ 0.5 s), and the
    cache folder is keyed by the source hash. The hash's speed is measured by
    ``benchmarks/bench_import.py``, not asserted here (timings are noisy on a busy CI)."""
    code = ("import sys; import nseca.muscle; "
            "assert 'numba' not in sys.modules, 'numba imported'; "
            "import nseca, os; assert os.environ['NUMBA_CACHE_DIR'] == nseca.numba_cache_dir; "
            "from nseca._numba_cache import source_hash; "
            "print(source_hash(nseca.__path__[0]), nseca.numba_cache_dir)")
    env = {k: v for k, v in os.environ.items() if not k.startswith("_NSECA_")}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=env, timeout=120)
    assert out.returncode == 0, out.stderr
    digest, cache_dir = out.stdout.split()
    assert len(digest) == 64 and int(digest, 16) >= 0
    assert os.path.basename(cache_dir).endswith("-" + digest[:16])
