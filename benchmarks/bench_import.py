"""Cost of nseca's import-time source hash (the numba cache key), in JSON.

The hash (``nseca._numba_cache.source_hash``) runs on every ``import nseca``; its goal is
< 30 ms so that a CLI call stays quick. Baseline: what one would write by hand, a
``pathlib.rglob("*.py")`` walk hashing each file with ``hashlib``. Both run in this
process on the installed sources, best of 7 after one warm-up.

    python benchmarks/bench_import.py
"""
from __future__ import annotations

import hashlib
import json
import subprocess
import sys
import time
from pathlib import Path

import nseca
from nseca._numba_cache import source_hash

GOAL_SECONDS = 0.030


def _by_hand(root: Path) -> str:
    h = hashlib.sha256()
    for path in sorted(p for p in root.rglob("*.py") if "__pycache__" not in p.parts):
        h.update(path.relative_to(root).as_posix().encode())
        h.update(path.read_bytes())
    return h.hexdigest()


def _best(fn, *args, repeat: int = 7) -> float:
    fn(*args)
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn(*args)
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    root = Path(nseca.__path__[0])
    n_bytes = sum(p.stat().st_size for p in root.rglob("*.py") if "__pycache__" not in p.parts)
    ours = _best(source_hash, str(root))
    baseline = _best(_by_hand, root)
    code = ("import time; t = time.perf_counter(); import nseca.muscle; "
            "print(time.perf_counter() - t)")
    imports = [float(subprocess.run([sys.executable, "-c", code], capture_output=True,
                                    text=True, check=True).stdout) for _ in range(3)]
    print(json.dumps({
        "source_bytes": n_bytes,
        "source_hash_s": round(ours, 5),
        "baseline_rglob_hashlib_s": round(baseline, 5),
        "ratio_baseline_over_ours": round(baseline / ours, 2),
        "import_nseca_muscle_s": round(min(imports), 4),
        "goal_s": GOAL_SECONDS,
        "goal_met": ours < GOAL_SECONDS,
    }, indent=2))


if __name__ == "__main__":
    main()
