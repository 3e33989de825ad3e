"""Soft real-time pacing on a general-purpose OS: wait for an absolute deadline on the
monotonic clock by sleeping, then spinning the last stretch.

``time.sleep`` wakes late by the kernel's timer slack (50 µs by default on Linux) plus the
scheduler's latency; :func:`reduce_timer_slack` sets this thread's slack to 1 ns
(``prctl(PR_SET_TIMERSLACK)``, Linux), and :func:`sleep_until` sleeps until ``spin_ns``
before the deadline and busy-waits the rest, so the wake-up is late by about the clock's
read time when the core is free; :func:`request_realtime` keeps it so on a busy machine
(``SCHED_FIFO``). Deadlines are absolute (``t0 + k·period``): lateness
never accumulates.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import sys
import time

PR_SET_TIMERSLACK = 29
#: Default busy-wait before a deadline [ns].
SPIN_NS = 150_000


def reduce_timer_slack() -> bool:
    """Set this thread's timer slack to 1 ns (Linux); False where it cannot."""
    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        return libc.prctl(PR_SET_TIMERSLACK, 1, 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


def request_realtime(priority: int = 50) -> bool:
    """Run this thread under ``SCHED_FIFO`` at ``priority`` where the OS allows it (Linux,
    root or CAP_SYS_NICE); False otherwise (the loop then runs at normal priority, and
    its jitter depends on the machine's other load). A FIFO thread that sleeps most of
    each period (:func:`sleep_until` spins only its last ``spin_ns``) leaves the core to
    others; the kernel's real-time throttling (95 % by default) bounds a runaway one."""
    import os

    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(priority))
    except (AttributeError, OSError, PermissionError):
        return False
    return True


def normal_priority() -> None:
    """Back to ``SCHED_OTHER`` (after a loop that :func:`request_realtime` raised)."""
    import contextlib
    import os

    with contextlib.suppress(AttributeError, OSError, PermissionError):
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))


def sleep_until(deadline_ns: int, spin_ns: int = SPIN_NS) -> int:
    """Return at (just after) ``deadline_ns`` of :func:`time.monotonic_ns`; returns the
    time read on return (already past the deadline if called late)."""
    while True:
        now = time.monotonic_ns()
        remaining = deadline_ns - now
        if remaining <= 0:
            return now
        if remaining > spin_ns:
            time.sleep((remaining - spin_ns) * 1e-9)


def percentile(values: list[float] | list[int], q: float) -> float:
    """Nearest-rank ``q``-th percentile (0 < q ≤ 100) of ``values`` (NaN when empty)."""
    if not values:
        return float("nan")
    s = sorted(values)
    rank = max(1, -(-len(s) * q // 100))  # ceil(n·q/100)
    return float(s[int(rank) - 1])
