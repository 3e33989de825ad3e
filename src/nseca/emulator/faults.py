"""Fault injection for the device emulator (docs/emulator.md, "Faults").

A :class:`FaultPlan` is parsed from ``nseca emulate --fault FAULT`` options:

- **link faults**, on the frames the emulated board sends (device → host), each with a
  probability or a hold time and an optional window ``@T0[-T1]`` in seconds since the
  run began (a run begins at a ``HELLO_REQUEST``, docs/protocol.md, "Handshake"):
  ``drop=P``, ``corrupt=P`` (one byte of the frame changed), ``duplicate=P`` (the frame
  sent twice), ``delay=MS`` (frames held MS ms, in order);
- **events** at a time ``@T`` of each run: ``disconnect`` (the port vanishes),
  ``stuck-sensor`` (the spring sensor's ADC stops converting), ``unplug-sensor`` (the
  spring reading becomes NaN), ``seize-motor`` (the rotor locks).

:class:`LinkInjector` applies the link faults to the outgoing byte stream frame by frame
(a frame is everything up to its ``0x00`` delimiter, docs/protocol.md, "Framing"), drawing
from its own seeded generator.
"""

from __future__ import annotations

import math
import random
import re
from collections import deque
from dataclasses import dataclass, field

from nseca.errors import ParameterError

#: Link fault kinds: probability faults and the hold time.
LINK_KINDS = ("drop", "corrupt", "duplicate", "delay")
#: Event kinds.
EVENT_KINDS = ("disconnect", "stuck-sensor", "unplug-sensor", "seize-motor")
#: The longest hold of ``delay=MS`` [ms].
MAX_DELAY_MS = 10_000.0
#: What ``--fault`` accepts (the error message of a bad spec).
ACCEPTED = ("one of drop=P, corrupt=P, duplicate=P (P a probability in [0, 1]), "
            f"delay=MS (MS in (0, {MAX_DELAY_MS:g}] ms), each optionally @T0 or @T0-T1 "
            "(seconds since the run began, T1 > T0); or disconnect@T, stuck-sensor@T, "
            "unplug-sensor@T, seize-motor@T (T ≥ 0 s)")

_NUM = r"[0-9]*\.?[0-9]+(?:[eE][+-]?[0-9]+)?"
_LINK = re.compile(rf"^(drop|corrupt|duplicate|delay)=({_NUM})(?:@({_NUM})(?:-({_NUM}))?)?$")
_EVENT = re.compile(rf"^(disconnect|stuck-sensor|unplug-sensor|seize-motor)@({_NUM})$")


@dataclass(frozen=True)
class LinkFault:
    """A link fault: ``kind`` (:data:`LINK_KINDS`), ``value`` (a probability, or the hold
    [ms] of ``delay``), active for run times in [``t0``, ``t1``) [s] (``t1`` None: to the
    end)."""

    kind: str
    value: float
    t0: float = 0.0
    t1: float | None = None

    def active(self, t: float) -> bool:
        """Whether the fault acts at run time ``t`` [s]."""
        return t >= self.t0 and (self.t1 is None or t < self.t1)


@dataclass(frozen=True)
class EventFault:
    """An event (:data:`EVENT_KINDS`) at run time ``t`` [s]."""

    kind: str
    t: float


def parse_spec(text: str) -> LinkFault | EventFault:
    """One ``--fault`` value; :class:`~nseca.errors.ParameterError` naming ``--fault``,
    the value and :data:`ACCEPTED` when it is not one of the accepted forms."""
    spec = text.strip().lower()
    m = _LINK.match(spec)
    if m:
        kind, value = m.group(1), float(m.group(2))
        t0 = float(m.group(3)) if m.group(3) else 0.0
        t1 = float(m.group(4)) if m.group(4) else None
        ok = (math.isfinite(value) and math.isfinite(t0)
              and (t1 is None or (math.isfinite(t1) and t1 > t0)))
        lo_ok = value > 0.0 if kind == "delay" else value >= 0.0
        ok = ok and lo_ok and value <= (MAX_DELAY_MS if kind == "delay" else 1.0)
        if ok:
            return LinkFault(kind, value, t0, t1)
    m = _EVENT.match(spec)
    if m and math.isfinite(float(m.group(2))):
        return EventFault(m.group(1), float(m.group(2)))
    raise ParameterError("--fault", text, ACCEPTED)


@dataclass(frozen=True)
class FaultPlan:
    """The faults of one emulator: link faults and events (docs/emulator.md, "Faults"),
    and the seed of the link faults' draws."""

    link: tuple[LinkFault, ...] = ()
    events: tuple[EventFault, ...] = ()
    seed: int = 0

    @classmethod
    def parse(cls, specs: list[str] | tuple[str, ...] = (), seed: int = 0) -> FaultPlan:
        """The plan of ``--fault`` values (each checked by :func:`parse_spec`)."""
        link: list[LinkFault] = []
        events: list[EventFault] = []
        for s in specs:
            f = parse_spec(s)
            (link if isinstance(f, LinkFault) else events).append(f)  # type: ignore[arg-type]
        return cls(tuple(link), tuple(sorted(events, key=lambda e: e.t)), seed)

    def to_dict(self) -> dict[str, object]:
        """The plan as plain values (``--json``)."""
        return {"link": [{"kind": f.kind, "value": f.value, "t0": f.t0, "t1": f.t1}
                         for f in self.link],
                "events": [{"kind": e.kind, "t": e.t} for e in self.events],
                "seed": self.seed}


@dataclass
class InjectionCounts:
    """What a :class:`LinkInjector` did to the outgoing frames."""

    dropped: int = 0
    corrupted: int = 0
    duplicated: int = 0
    delayed: int = 0


@dataclass
class LinkInjector:
    """The link faults of a plan on the outgoing stream.

    :meth:`send` takes the frames the board would send at device time ``now`` [s] and
    run time ``t_run`` [s] (None before the first run: nothing is injected), decides per
    frame — drop (P), else corrupt (P: one byte of the encoded frame replaced by a
    different non-zero byte, so the frame keeps its length and its delimiter), then
    duplicate (P), then delay (the frame released ``MS`` ms later) — and queues it.
    :meth:`due` hands out the queued bytes whose time has come, in order: a frame is never
    released before the one queued ahead of it (a held frame holds up the ones behind
    it, as a stalled link does).
    """

    plan: FaultPlan
    counts: InjectionCounts = field(default_factory=InjectionCounts)

    def __post_init__(self) -> None:
        self._rng = random.Random(self.plan.seed)
        self._queue: deque[tuple[float, bytes]] = deque()

    @property
    def active(self) -> bool:
        """Whether the plan has link faults at all."""
        return bool(self.plan.link)

    @property
    def held(self) -> int:
        """Frames waiting in the delay line."""
        return len(self._queue)

    def send(self, data: bytes, now: float, t_run: float | None) -> None:
        """Queue the frames of ``data`` (whole frames, each ending in 0x00)."""
        if not data:
            return
        faults = ([] if t_run is None or not self.plan.link
                  else [f for f in self.plan.link if f.active(t_run)])
        if not faults:
            self._push(now, data)
            return
        rnd = self._rng.random
        c = self.counts
        for frame in data.split(b"\x00")[:-1]:
            if not frame:
                continue
            out = frame + b"\x00"
            release = now
            copies = 1
            dropped = False
            for f in faults:
                if f.kind == "drop" and rnd() < f.value:
                    dropped = True
                elif f.kind == "corrupt" and rnd() < f.value:
                    out = self._corrupt(out)
                    c.corrupted += 1
                elif f.kind == "duplicate" and rnd() < f.value:
                    copies = 2
                elif f.kind == "delay":
                    release = max(release, now + f.value * 1e-3)
            if dropped:
                c.dropped += 1
                continue
            if copies == 2:
                c.duplicated += 1
            if release > now:
                c.delayed += 1
            self._push(release, out * copies)

    def _corrupt(self, frame: bytes) -> bytes:
        b = bytearray(frame)
        i = self._rng.randrange(len(b) - 1)  # never the delimiter
        b[i] = (b[i] - 1 + self._rng.randrange(1, 255)) % 255 + 1  # another non-zero byte
        return bytes(b)

    def _push(self, release: float, data: bytes) -> None:
        q = self._queue
        if q:
            release = max(release, q[-1][0])
        if q and q[-1][0] == release:
            q[-1] = (release, q[-1][1] + data)
        else:
            q.append((release, data))

    def due(self, now: float) -> bytes:
        """The queued bytes released by device time ``now`` [s]."""
        q = self._queue
        if not q or q[0][0] > now:
            return b""
        if len(q) == 1:
            return q.popleft()[1]
        parts = []
        while q and q[0][0] <= now:
            parts.append(q.popleft()[1])
        return b"".join(parts)
