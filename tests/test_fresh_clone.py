"""The repository stands alone: a clone in an empty folder passes a fast subset of the suite.

The committed tree is cloned into an empty temporary folder (nothing beside it: no
``shared`` folder, no data outside the repository) and a subset that reads the OpenSim
data, the packaged model and the CLI is run there with the clone's own sources first on
``sys.path``. The venv's installed packages (NumPy, OpenSim, …) are reused: installing
them is ``make test``'s job and is what CI does on a clean machine.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

#: Fast tests that read files: the OpenSim data, the packaged model, the CLI's guards.
SUBSET = ("tests/test_self_contained.py", "tests/test_muscle_opensim.py",
          "tests/test_foundation.py", "tests/test_cli_safety.py")


def test_clone_in_an_empty_folder_passes_a_subset(tmp_path):
    git = shutil.which("git")
    assert git is not None, "git is needed to clone the repository"
    assert (ROOT / ".git").exists(), f"{ROOT} is not a git checkout"
    empty = tmp_path / "empty"
    empty.mkdir()
    clone = empty / "nseca"
    subprocess.run([git, "clone", "--quiet", str(ROOT), str(clone)], check=True, timeout=120)
    assert sorted(p.name for p in empty.iterdir()) == ["nseca"]  # nothing beside the clone
    env = {k: v for k, v in os.environ.items() if not k.startswith("PYTEST")}
    env["PYTHONPATH"] = str(clone / "src")
    probe = subprocess.run([sys.executable, "-c", "import nseca; print(nseca.__file__)"],
                           cwd=clone, env=env, capture_output=True, text=True, check=True)
    assert Path(probe.stdout.strip()).is_relative_to(clone), probe.stdout
    tests = [t for t in SUBSET if (clone / t).exists()]
    assert tests == list(SUBSET), f"missing from the clone: {set(SUBSET) - set(tests)}"
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider",
                           *tests], cwd=clone, env=env, capture_output=True, text=True,
                          timeout=1200)
    assert proc.returncode == 0, proc.stdout[-4000:] + proc.stderr[-2000:]
    assert " passed" in proc.stdout
