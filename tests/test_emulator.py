"""``nseca emulate`` (docs/emulator.md): the rig's substeps, the fault plan, and the
emulator over a real pseudo-terminal, read with pyserial and the host's Python codec.

The pty tests start ``nseca emulate --duration S --json`` as a subprocess, open the path
it prints and play the host (docs/protocol.md, "Handshake"). Their assertions are on the
device's clock (``SAMPLE.time_us``, ``FAULT.time_us``) and the emulator's own counters,
not on wall-clock races, so a busy machine slows them down without failing them: the
20 ms bounds are protocol facts on device time.
"""

from __future__ import annotations

import json
import math
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from nseca.emulator.faults import (
    ACCEPTED,
    EventFault,
    FaultPlan,
    LinkFault,
    LinkInjector,
    parse_spec,
)
from nseca.errors import ParameterError
from nseca.link import (
    ClearFault,
    Config,
    ConfigAck,
    Fault,
    FaultCode,
    Hello,
    HelloRequest,
    MotorCommandMsg,
    Sample,
    StreamDecoder,
    decode_message,
    encode_message,
)
from nseca.link.messages import STATUS_FAULT_LATCHED, STATUS_MOTOR_ENABLED, STATUS_SPRING_VALID

serial = pytest.importorskip("serial")

LIMIT = 3.0  # the profile's driver limit
HASH = bytes(range(8))


# ---- the fault plan ------------------------------------------------------------------------

def test_fault_specs_parse():
    assert parse_spec("drop=0.1") == LinkFault("drop", 0.1, 0.0, None)
    assert parse_spec("corrupt=1@2.5") == LinkFault("corrupt", 1.0, 2.5, None)
    assert parse_spec("duplicate=0.5@1-2") == LinkFault("duplicate", 0.5, 1.0, 2.0)
    assert parse_spec("DELAY=30@0.2-0.4") == LinkFault("delay", 30.0, 0.2, 0.4)
    assert parse_spec("disconnect@3") == EventFault("disconnect", 3.0)
    for kind in ("stuck-sensor", "unplug-sensor", "seize-motor"):
        assert parse_spec(f"{kind}@0.25") == EventFault(kind, 0.25)
    plan = FaultPlan.parse(["seize-motor@2", "drop=0.1", "stuck-sensor@1"], seed=7)
    assert [e.t for e in plan.events] == [1.0, 2.0] and plan.link[0].kind == "drop"
    assert plan.seed == 7 and plan.to_dict()["events"][0] == {"kind": "stuck-sensor", "t": 1.0}
    f = LinkFault("drop", 1.0, 1.0, 2.0)
    assert not f.active(0.999) and f.active(1.0) and not f.active(2.0)


@pytest.mark.parametrize("spec", ["", "drop", "drop=1.5", "drop=-0.1", "delay=0",
                                  "delay=20000", "drop=0.1@2-1", "corrupt=0.1@", "stuck@1",
                                  "disconnect", "disconnect@-1", "seize-motor=1",
                                  "drop=0.1@1-2-3", "drop=nan"])
def test_bad_fault_specs_name_the_flag_and_the_forms(spec):
    with pytest.raises(ParameterError) as exc:
        parse_spec(spec)
    assert str(exc.value).startswith(f"--fault = {spec!r} is not allowed: must be ")
    assert ACCEPTED in str(exc.value)


def test_bad_fault_spec_on_the_command_line(capsys):
    from nseca.cli import main

    assert main(["emulate", "--fault", "drop=2", "--duration", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--fault" in err[0] and "'drop=2'" in err[0]
    assert "disconnect@T" in err[0]


def _frames(n: int) -> bytes:
    return b"".join(encode_message(Sample(i, 1000 * i, 0.001, 5, 0.0, 1.0, 0, 0))
                    for i in range(n))


def _seqs(data: bytes) -> tuple[list[int], StreamDecoder]:
    dec = StreamDecoder()
    return [decode_message(t, p).seq for t, p in dec.feed(data)], dec


def test_link_injector_drops_corrupts_duplicates_and_delays():
    data = _frames(200)
    inj = LinkInjector(FaultPlan.parse(["drop=0.3"], seed=1))
    inj.send(data, 0.0, None)  # before the first run: nothing injected
    assert inj.due(0.0) == data
    inj.send(data, 0.0, 0.5)
    seqs, _ = _seqs(inj.due(0.0))
    assert len(seqs) == 200 - inj.counts.dropped and 30 < inj.counts.dropped < 90
    inj = LinkInjector(FaultPlan.parse(["corrupt=0.3"], seed=2))
    inj.send(data, 0.0, 0.0)
    out = inj.due(0.0)
    seqs, dec = _seqs(out)
    assert len(out) == len(data) and dec.stats.errors == inj.counts.corrupted > 30
    assert len(seqs) == 200 - inj.counts.corrupted
    inj = LinkInjector(FaultPlan.parse(["duplicate=0.3"], seed=3))
    inj.send(data, 0.0, 0.0)
    seqs, _ = _seqs(inj.due(0.0))
    assert len(seqs) - 200 == inj.counts.duplicated > 30
    assert sorted(set(seqs)) == list(range(200))
    # a delay holds frames, in order, and the ones behind them
    inj = LinkInjector(FaultPlan.parse(["delay=10@1-2"], seed=4))
    one = _frames(3)
    n = len(one) // 3  # one SAMPLE frame
    inj.send(one[:n], 0.999, 0.999)
    inj.send(one[n:2 * n], 1.0, 1.0)
    inj.send(one[2 * n:], 1.001, 2.0)
    assert inj.due(1.0005) == one[:n] and inj.due(1.0099) == b""
    assert inj.due(1.010) == one[n:]  # the third waited behind the second


# ---- the rig -------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def plant():
    from nseca.sim.experiments.setup import load_setup

    return load_setup(None, None, 0).plant()


def test_rig_substeps_equal_one_period_bit_for_bit(plant):
    from nseca.actuator.stepper import PlantStepper
    from nseca.emulator.rig import Rig

    rig = Rig(plant, seed=3, duration_hint=0.1)
    rig.start_motion()
    ref = PlantStepper(plant, initial_tension=0.6, seed=3, duration_hint=0.1)
    rng = np.random.default_rng(1)
    for k in range(300):  # past the arrays' first length: they grow on the way
        current, enabled = float(rng.uniform(-0.3, 0.5)), k % 7 != 0
        spring, enc, cur, tension = rig.sense()
        m = ref.measure()
        assert (spring, cur) == (m[1], m[3])
        assert tension == m[4] or (math.isnan(m[4]) and math.isnan(tension))
        assert enc == round(m[2] * 4000 / (2 * math.pi))
        iref = rig.actuate(current, enabled)
        for j in range(rig.n_sub):
            rig.integrate_substep(j, iref, enabled)
        rig.end_period()
        ref.advance(current, enabled)
        assert np.array_equal(rig.state, ref.y), k
    assert rig.k == ref.k == 300 and rig.n_sub == 3


def test_a_seized_rig_holds_its_rotor(plant):
    from nseca.emulator.rig import Rig

    rig = Rig(plant, duration_hint=0.1)
    rig.start_motion()
    rig.sense()
    theta = rig.state[0]
    rig.seize()
    for _ in range(20):
        rig.sense()
        for j in range(rig.n_sub):
            rig.integrate_substep(j, rig.actuate(2.0, True), True)
        rig.end_period()
    assert rig.seized and rig.state[0] == theta and rig.state[1] == 0.0


# ---- over a real pty -----------------------------------------------------------------------

class Host:
    """A minimal host: ``nseca emulate`` started, its pty opened with pyserial, frames
    decoded as they arrive (each with its arrival time)."""

    def __init__(self, *args: str, duration: float = 3.0) -> None:
        cmd = [sys.executable, "-c", "import sys; from nseca.cli import main; "
               "sys.exit(main())", "emulate", "--duration", str(duration), "--json", *args]
        self.proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True)
        line = self.proc.stdout.readline()
        assert line.startswith("pty: /dev/"), (line, self.proc.stderr.read())
        self.path = line.split(None, 1)[1].strip()
        self.port = serial.Serial(self.path, timeout=0.005)
        self.dec = StreamDecoder()
        self.got: list[tuple[float, object]] = []
        self.seq = 0
        self.start = 0

    def send(self, msg) -> None:
        self.port.write(encode_message(msg))

    def poll(self) -> list:
        data = self.port.read(4096)
        now = time.monotonic()
        out = [decode_message(t, p) for t, p in self.dec.feed(data)]
        self.got.extend((now, m) for m in out)
        return out

    def wait_for(self, kind: type, timeout: float = 5.0):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            for m in self.poll():
                if isinstance(m, kind):
                    return m
        raise AssertionError(f"no {kind.__name__} within {timeout} s")

    def handshake(self) -> tuple[Hello, ConfigAck]:
        self.send(HelloRequest())
        hello = self.wait_for(Hello)
        self.start = len(self.got)  # what came before the run is not looked at
        self.send(Config(HASH, LIMIT))
        return hello, self.wait_for(ConfigAck)

    def command(self, current: float) -> None:
        self.seq += 1
        self.send(MotorCommandMsg(self.seq, 1, current))

    def samples(self) -> list[Sample]:
        return [m for _, m in self.got[self.start:] if isinstance(m, Sample)]

    def faults(self) -> list[Fault]:
        return [m for _, m in self.got[self.start:] if isinstance(m, Fault)]

    def finish(self, wait: float = 0.5) -> dict:
        """Close the port, stop the emulator (SIGTERM: a clean stop, exit 0) and read its
        statistics."""
        if self.port.is_open:
            self.port.close()
        try:  # one that ends by itself (a disconnect) is let finish: a SIGTERM during
            self.proc.wait(timeout=wait)  # interpreter shutdown would kill it
        except subprocess.TimeoutExpired:
            self.proc.send_signal(signal.SIGTERM)
        out, err = self.proc.communicate(timeout=30)
        assert self.proc.returncode == 0, err
        stats = json.loads(out)
        assert stats["stopped"] in ("signal", "disconnect", "duration")
        return stats

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


@pytest.fixture
def host_factory():
    made: list[Host] = []

    def make(*args: str, duration: float = 3.0) -> Host:
        h = Host(*args, duration=duration)
        made.append(h)
        return h

    yield make
    for h in made:
        h.kill()


def _run_time(h: Host, m, stats: dict) -> float:
    """Run time [s] of a device timestamp (the last run's start from the statistics)."""
    return (m.time_us - stats["run_starts_us"][-1]) * 1e-6


def _drive(h: Host, current_of_t, until: float, stop_on=None) -> None:
    """Send one MOTOR_COMMAND per SAMPLE (current from the run's device time) until
    ``until`` s after the first sample; a watchdog fault (the test process stalled more
    than 20 ms) is cleared and driving goes on; stops at a FAULT with code ``stop_on``."""
    t0 = None
    while True:
        for m in h.poll():
            if isinstance(m, Fault):
                if m.code == stop_on:
                    return
                if m.code == FaultCode.WATCHDOG:
                    h.send(ClearFault(FaultCode.WATCHDOG))
            if isinstance(m, Sample):
                t0 = m.time_us if t0 is None else t0
                t = (m.time_us - t0) * 1e-6
                if t >= until:
                    return
                h.command(current_of_t(t))


def test_handshake_samples_motor_watchdog_and_disconnect(host_factory, tmp_path):
    log = tmp_path / "emu.csv"
    h = host_factory("--fault", "disconnect@1.5", "--log", str(log), duration=6.0)
    hello, ack = h.handshake()
    assert hello == Hello(1, 1, 0x31554D45, 4000, 1000, 20, "nseca-emulator")
    assert ack == ConfigAck(HASH, 0)
    end = time.monotonic() + 0.3
    while time.monotonic() < end:
        h.poll()
    rest = h.samples()
    _drive(h, lambda t: 0.1, until=0.4)  # 0.1 A: winds the cable in (docs/conventions.md)
    last_seq = h.seq
    driven = h.samples()[len(rest):]
    h.wait_for(Fault, timeout=5.0)  # the commands stopped: the watchdog
    end = time.monotonic() + 0.1
    while time.monotonic() < end:
        h.poll()
    # the port vanishes at 1.5 s of the run
    with pytest.raises(serial.SerialException):
        end = time.monotonic() + 10.0
        while time.monotonic() < end:
            h.poll()
    stats = h.finish(wait=20.0)  # it ends by itself (the disconnect)
    assert stats["stopped"] == "disconnect" and stats["events"][0]["kind"] == "disconnect"
    samples = h.samples()
    seqs = np.array([s.seq for s in samples])
    times = np.array([s.time_us for s in samples], dtype=np.int64)
    assert len(samples) > 500
    assert np.all(np.diff(seqs) == 1)  # nothing lost, nothing repeated
    assert np.all(np.diff(times) == 1000)  # 1 kHz on the device clock
    # a held positive current raises the tension
    at_rest = [s.tension_n for s in rest[-50:]]
    assert abs(np.mean(at_rest) - 0.6) < 0.5
    assert max(s.tension_n for s in driven) > np.mean(at_rest) + 2.0
    assert any(s.status & STATUS_MOTOR_ENABLED for s in driven)
    # the watchdog: released 20 ms after the last command (device time)
    wd = [f for f in h.faults() if f.code == FaultCode.WATCHDOG][-1]
    applied = next(s for s in samples if s.command_seq == last_seq)
    assert 20_000 <= wd.detail < 21_000
    assert 19_000 <= wd.time_us - applied.time_us <= 21_000
    before = [s for s in samples if applied.time_us <= s.time_us < wd.time_us]
    after = [s for s in samples if s.time_us >= wd.time_us]
    assert before and all(s.status & STATUS_MOTOR_ENABLED for s in before)
    assert after and all(s.status & STATUS_FAULT_LATCHED and not s.status & STATUS_MOTOR_ENABLED
                         for s in after)
    assert stats["faults"][-1]["name"] == "WATCHDOG"
    assert stats["rx"]["frames"] >= last_seq + 2 and stats["rx"]["crc_errors"] == 0
    t = stats["timing"]
    assert t["periods"] == stats["periods"] > 1000 and t["p50_late_s"] >= 0.0
    # the rig's true state per period, written whole at the end
    lines = log.read_text().splitlines()
    assert lines[0].startswith("# nseca emulate log") and lines[2].startswith("time_us,run,")
    rows = np.loadtxt(log, delimiter=",", skiprows=3, ndmin=2)
    assert len(rows) == stats["periods"] and np.all(np.diff(rows[:, 0]) == 1000)
    assert set(rows[:, 1]) == {0.0, 1.0}  # before the HELLO_REQUEST, then run 1


def test_link_faults_seen_from_the_host(host_factory):
    h = host_factory("--fault", "drop=0.2@0.3-0.6", "--fault", "corrupt=0.2@0.6-0.9",
                     "--fault", "duplicate=0.2@0.9-1.2", "--fault", "delay=40@1.2-1.5",
                     "--seed", "5", duration=4.0)
    h.handshake()
    errors0 = h.dec.stats.errors
    first = h.wait_for(Sample)
    while not h.samples() or h.samples()[-1].time_us - first.time_us < 1_900_000:
        h.poll()
    errors = h.dec.stats.errors - errors0
    stats = h.finish()
    inj = stats["injected"]
    samples = h.samples()
    seqs = [s.seq for s in samples]
    missing = (seqs[-1] - seqs[0] + 1) - len(set(seqs))
    repeated = len(seqs) - len(set(seqs))
    assert inj["dropped"] > 20 and inj["corrupted"] > 20 and inj["duplicated"] > 20
    assert missing == inj["dropped"] + inj["corrupted"]  # a corrupted SAMPLE is lost too
    assert errors == inj["corrupted"]  # the host's CRC / COBS checks caught every one
    assert repeated == inj["duplicated"]
    # each fault inside its window
    run_t = {s.seq: _run_time(h, s, stats) for s in samples}
    gone = sorted(set(range(seqs[0], seqs[-1] + 1)) - set(seqs))
    t0 = stats["run_starts_us"][-1]
    first_seq, first_t = samples[0].seq, samples[0].time_us
    for g in gone:  # a lost sample's device time follows from its seq (1 kHz)
        t = (first_t + 1000 * (g - first_seq) - t0) * 1e-6
        assert 0.3 - 1e-6 <= t < 0.9 + 1e-6
    dup = {s for s in seqs if seqs.count(s) > 1}
    assert all(0.9 - 1e-6 <= run_t[s] < 1.2 + 1e-6 for s in dup)
    # delay: samples of the window arrive ≥ 30 ms later than their device time says
    arrival = {}
    for at, m in h.got[h.start:]:
        if isinstance(m, Sample):
            arrival.setdefault(m.seq, at - m.time_us * 1e-6)
    base = np.median([arrival[s] for s in arrival if 0.1 < run_t[s] < 0.3])
    held = [arrival[s] - base for s in arrival if 1.25 < run_t[s] < 1.45]
    free = [arrival[s] - base for s in arrival if 1.65 < run_t[s] < 1.85]
    assert held and min(held) > 0.030 and inj["delayed"] > 200
    assert free and np.median(free) < 0.030


def _event_run(host_factory, event: str, drive=None, stop_on=None) -> tuple[Host, dict]:
    h = host_factory("--fault", f"{event}@0.3", duration=3.0)
    h.handshake()
    if drive is not None:
        _drive(h, drive, until=1.0, stop_on=stop_on)
    else:
        end = time.monotonic() + 10.0
        while not h.faults() and time.monotonic() < end:
            h.poll()
    end = time.monotonic() + 0.05
    while time.monotonic() < end:
        h.poll()
    return h, h.finish()


def _check_fault(h: Host, stats: dict, code: FaultCode) -> Fault:
    [ev] = stats["events"]
    t_ev = ev["time_us"]
    fault = next(f for f in h.faults() if f.code == code)
    # A watchdog just before (the test process, or the emulator on a busy machine, stalled
    # more than 20 ms) released the motor: the fault then comes once _drive has cleared
    # it and the motor runs again. Otherwise: within 20 ms of the injection.
    stalled = any(f.code == FaultCode.WATCHDOG and t_ev - 100_000 <= f.time_us <= fault.time_us
                  for f in h.faults())
    assert t_ev <= fault.time_us <= t_ev + (500_000 if stalled else 20_000)
    assert stats["faults"][-1]["code"] == code
    assert abs((ev["time_us"] - stats["run_starts_us"][-1]) * 1e-6 - 0.3) < 1.5e-3
    after = [s for s in h.samples() if s.time_us >= fault.time_us]
    assert after and all(not s.status & STATUS_MOTOR_ENABLED and s.status & STATUS_FAULT_LATCHED
                         for s in after)
    return fault


def test_stuck_spring_sensor(host_factory):
    h, stats = _event_run(host_factory, "stuck-sensor")
    fault = _check_fault(h, stats, FaultCode.SPRING_SENSOR_STUCK)
    t_ev = stats["events"][0]["time_us"]
    assert fault.time_us == t_ev + 2000 and fault.detail == 3  # the third missed conversion
    frozen = {s.spring_m for s in h.samples() if s.time_us >= t_ev - 1000}
    assert len(frozen) == 1


def test_unplugged_spring_sensor(host_factory):
    h, stats = _event_run(host_factory, "unplug-sensor", drive=lambda t: 0.05,
                          stop_on=FaultCode.SPRING_SENSOR_UNPLUGGED)
    _check_fault(h, stats, FaultCode.SPRING_SENSOR_UNPLUGGED)
    t_ev = stats["events"][0]["time_us"]
    late = [s for s in h.samples() if s.time_us >= t_ev]
    assert late and all(math.isnan(s.spring_m) and not s.status & STATUS_SPRING_VALID
                        for s in late)


def test_seized_motor(host_factory):
    # 0.05 A, then 1 A (a third of the limit) from 0.25 s: the locked rotor shows
    h, stats = _event_run(host_factory, "seize-motor",
                          drive=lambda t: 0.05 if t < 0.25 else 1.0,
                          stop_on=FaultCode.MOTOR_SEIZED)
    fault = _check_fault(h, stats, FaultCode.MOTOR_SEIZED)
    # the rotor ran at 1 A when it locked: the encoder's plausibility check (a change of
    # speed no inertia allows) caught it, detail the change in counts per period
    assert fault.detail > 0
    t_ev = stats["events"][0]["time_us"]
    enc = {s.encoder for s in h.samples() if s.time_us >= t_ev + 1000}
    assert len(enc) == 1


def test_emulate_help_names_the_c_state_machine(capsys):
    from nseca.cli import main

    assert main(["emulate", "--help"]) == 0
    text = " ".join(capsys.readouterr().out.split())
    assert "C state machine" in text and "nseca_link.c" in text and "seize-motor@T" in text
