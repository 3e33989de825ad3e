"""``nseca emulate``: a device emulator of the NSECA's board on a pseudo-terminal
(docs/emulator.md, docs/protocol.md).

The simulated rig (:mod:`nseca.emulator.rig`) runs in real time behind a pty
(:mod:`nseca.emulator.server`) and speaks the board's side of the link through the
board's own C state machine (``nseca/link/firmware/nseca_link.c`` via
:class:`nseca.link.native.Device`: its codec, watchdog and fault latch); faults are
injected on request (:mod:`nseca.emulator.faults`).
"""

from __future__ import annotations

from nseca.emulator.faults import EventFault, FaultPlan, LinkFault, LinkInjector, parse_spec
from nseca.emulator.rig import INITIAL_TENSION, Rig
from nseca.emulator.server import Emulator, EmulatorStats

__all__ = ["INITIAL_TENSION", "Emulator", "EmulatorStats", "EventFault", "FaultPlan",
           "LinkFault", "LinkInjector", "Rig", "parse_spec"]
