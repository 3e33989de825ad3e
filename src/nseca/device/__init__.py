"""The host's side of a real NSECA (docs/protocol.md): the serial link to the board and the
hardware :class:`~nseca.interface.Actuator` behind the controller–actuator seam.

- :mod:`nseca.device.link` — :class:`DeviceLink`: the port (pyserial), the handshake, the
  stream of SAMPLEs with its counters (lost, duplicated, bad frames), motor commands;
- :mod:`nseca.device.actuator` — :class:`HardwareActuator`: the seam's ``read`` /
  ``command`` / ``time`` over a :class:`DeviceLink`, released unless armed.
"""

from __future__ import annotations

from nseca.device.actuator import HardwareActuator
from nseca.device.link import DeviceLink, LinkError, LinkStats

__all__ = ["DeviceLink", "HardwareActuator", "LinkError", "LinkStats"]
