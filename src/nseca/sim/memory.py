"""Check that a run's buffers fit in memory before they are allocated."""

from __future__ import annotations

import os

from nseca.errors import ParameterError

#: Share of the available memory one run may take (the rest: Python, plots, other work).
MEMORY_SHARE = 0.5
#: Runs whose buffers are smaller than this are not checked (no /proc read per run).
UNCHECKED_BYTES = 64 * 2**20


def available_memory() -> int:
    """Bytes of memory available to a new allocation (``MemAvailable``, else free pages)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, AttributeError):  # pragma: no cover - non-POSIX
        return 1 << 62


def check_run_memory(n_rows: int, row_bytes: int, *, field: str, value: object,
                     per_unit: float, unit: str) -> None:
    """Refuse a run of ``n_rows`` rows of ``row_bytes`` each if it would take more than
    :data:`MEMORY_SHARE` of the available memory.

    ``field``/``value`` name the input that sets the size (``duration``, 1e9);
    ``per_unit`` rows per ``unit`` of it give the largest value that would fit.
    """
    need = n_rows * row_bytes
    if need <= UNCHECKED_BYTES:
        return
    budget = int(available_memory() * MEMORY_SHARE)
    if need > budget:
        largest = budget / row_bytes / per_unit
        raise ParameterError(field, value,
                             f"≤ {largest:.4g} {unit} on this machine: the run needs "
                             f"≈ {need / 2**30:.3g} GiB of buffers and {budget / 2**30:.3g} "
                             f"GiB ({MEMORY_SHARE:.0%} of the available memory) may be used")
