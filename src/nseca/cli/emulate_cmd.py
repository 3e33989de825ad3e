"""``nseca emulate``: the NSECA's board emulated on a pseudo-terminal (docs/emulator.md).

Prints ``pty: /dev/pts/N`` as its first line, then serves the device side of the link
(docs/protocol.md) through the board's own C state machine, with the simulated rig in
real time behind it, until ``--duration``, SIGTERM or Ctrl-C; then its statistics
(``--json``: one JSON object) and, with ``--log``, the rig's true state per period.
"""

from __future__ import annotations

import argparse
import signal
import sys
import textwrap

from nseca.cli.args import add_force, add_plant, add_seed, float_in
from nseca.emulator.faults import ACCEPTED, parse_spec
from nseca.errors import ParameterError

#: ``--duration`` [s].
DURATION_S = (1e-3, 1e6)
#: ``--initial-tension`` [N] (the plant refuses one above its mechanism's peak).
TENSION_N = (0.0, 1e4)
#: ``--motion``: experiments whose rig moves the cable end.
MOTIONS = ("contraction",)

FLAGS = {"seed": "--seed", "osim": "--osim", "muscle": "--design",
         "command_latency": "--command-latency",
         "Plant.initial_state.tension": "--initial-tension", "tension": "--initial-tension"}


def _fault(text: str) -> str:
    """``--fault FAULT``: checked here, parsed again into the plan by the command."""
    try:
        parse_spec(text)
    except ParameterError:
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: must be {ACCEPTED}"
                                         ) from None
    return text


_fault.__name__ = "fault"


def _description() -> str:
    text = ("Emulate the actuator's board on a pseudo-terminal: print its path ('pty: "
            "/dev/pts/N', the first line), run the simulated rig (the true, imperfect "
            "plant of the experiments, cable end fixed, or moved as the contraction "
            "moves it with --motion) in real time behind it and speak "
            "the device side of the link (docs/protocol.md) through the board's own C "
            "state machine (nseca/link/firmware/nseca_link.c via ctypes: its codec, the "
            "20 ms watchdog and the fault latch). A host opens the path like the board's "
            "USB CDC port. Each HELLO_REQUEST starts a new run with a fresh rig at rest. "
            "Faults are injected on request (--fault, repeated). Ends after --duration, "
            "on SIGTERM or on Ctrl-C (exit 130). See docs/emulator.md.")
    return textwrap.fill(text, 79)


_EPILOG = """faults (--fault FAULT; times in seconds since the run began, i.e. the HELLO_REQUEST):
  drop=P[@T0[-T1]]       drop each outgoing frame with probability P
  corrupt=P[@T0[-T1]]    change one byte of a frame (the host's CRC/COBS check fails)
  duplicate=P[@T0[-T1]]  send a frame twice
  delay=MS[@T0[-T1]]     hold outgoing frames MS ms (in order)
  disconnect@T           close the pty: the host's port vanishes; the emulator ends
  stuck-sensor@T         the spring ADC stops converting (reading frozen); the board
                         latches SPRING_SENSOR_STUCK after 3 periods
  unplug-sensor@T        spring reading NaN; the board latches SPRING_SENSOR_UNPLUGGED
                         while the motor is enabled
  seize-motor@T          the rotor locks; the driver latches MOTOR_SEIZED after 10 ms
                         without encoder motion at |current| > 25 % of its limit"""


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "emulate", help="emulate the actuator's board on a pseudo-terminal (real time)",
        description=_description(), epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter)
    add_plant(p)
    add_seed(p, "sensor-noise and fault seed")
    p.add_argument("--initial-tension", type=float_in(*TENSION_N, "N"), default=None,
                   metavar="F", help="cable tension of the rig at rest at each run's start "
                   "[N] (default 0.6, the step's preload; with --motion, the motion's "
                   "starting force)")
    p.add_argument("--motion", choices=MOTIONS, help="the rig moves the cable end as this "
                   "experiment does (contraction: the muscle's length trajectory of the "
                   "setup's muscle and design, the same plan as nseca run contraction), "
                   "from each run's first armed command, and reports the end's position "
                   "(default: the end fixed)")
    p.add_argument("--command-latency", type=float_in(0.0, 1.0, "s"), default=None,
                   metavar="S", help="a motor command takes effect no earlier than S after "
                   "the SAMPLE it answers (at most 5 control periods; default: the profile's "
                   "mcu.command_latency, 0: as it comes, at the next plant step). A fixed "
                   "latency lets a simulation with the profile's mcu.command_latency = S "
                   "see the same plant; --json's "
                   "command_latency_s and command_steps report what the link gave")
    p.add_argument("--duration", type=float_in(*DURATION_S, "s"), metavar="S",
                   help="stop after S real seconds (default: run until SIGTERM or Ctrl-C)")
    p.add_argument("--fault", type=_fault, action="append", default=[], metavar="FAULT",
                   help="inject a fault (repeatable; forms below)")
    p.add_argument("--no-realtime", action="store_true",
                   help="run the loop at normal priority (default: SCHED_FIFO where the OS "
                   "allows it)")
    p.add_argument("--json", action="store_true",
                   help="print the emulator's statistics as one JSON object at the end")
    p.add_argument("--log", metavar="FILE.csv",
                   help="write the rig's true state per period (CSV, written at the end)")
    add_force(p)
    p.set_defaults(func=run, flags=FLAGS)


def _print_text(d: dict) -> None:
    t = d["timing"] or {}

    def us(v: float | None) -> str:
        return "—" if v is None or v != v else f"{v * 1e6:.0f} µs"

    print(f"stopped: {d['stopped']} after {d['periods']} periods, {d['runs']} run(s)")
    print(f"  frames sent {d['frames_sent']} ({d['bytes_sent']} B), dropped "
          f"{d['frames_dropped']} ({d['bytes_dropped']} B)")
    print(f"  lateness p50 {us(t.get('p50_late_s'))}, p99 {us(t.get('p99_late_s'))}, max "
          f"{us(t.get('max_late_s'))}, late by > 1 period: {t.get('late_periods')}")
    for f in d["faults"]:
        print(f"  fault {f['name']} at {f['time_us']} µs")
    if any(d["injected"].values()):
        print("  injected: " + ", ".join(f"{k} {v}" for k, v in d["injected"].items()))
    rx = d["rx"]
    print(f"  received {rx.get('frames', 0)} frames, errors: " + ", ".join(
        f"{k} {v}" for k, v in rx.items() if k != "frames"))


def _write_log(path: str, emu) -> None:
    import numpy as np

    from nseca.emulator.server import LOG_COLUMNS
    from nseca.io.atomic import atomic_write

    data = emu.log_array()
    with atomic_write(path, newline="") as fh:
        fh.write("# nseca emulate log 1: the emulated rig's true state per control period\n")
        fh.write(f"# pty: {emu.path}\n")
        fh.write(",".join(LOG_COLUMNS) + "\n")
        np.savetxt(fh, data, delimiter=",", fmt="%.17g")


def run(args: argparse.Namespace) -> int:
    from nseca.cli.common import print_json
    from nseca.emulator import Emulator, FaultPlan
    from nseca.emulator.rig import INITIAL_TENSION
    from nseca.io.outguard import check_output
    from nseca.sim.experiments.setup import load_setup

    if args.osim and not args.design:
        raise ParameterError("--osim", args.osim, "given with --design (the design names the "
                             "muscle of the model)")
    if args.log is not None:
        check_output(args.log, flag="--log", kind="file", force=args.force)
    plan = FaultPlan.parse(args.fault, seed=args.seed)
    setup = load_setup(args.profile, args.design, seed=args.seed, osim=args.osim)
    hint = 60.0 if args.duration is None else min(args.duration, 120.0) + 1.0
    tension = INITIAL_TENSION if args.initial_tension is None else args.initial_tension
    if args.motion == "contraction":
        from nseca.sim.experiments.contraction import plan_contraction

        motion = plan_contraction(setup)
        plant = setup.plant(motion.load)
        if args.initial_tension is None:
            tension = motion.initial_tension
        # the rig's load rows cover the motion (copied once when it starts: keep it short)
        hint = motion.duration + 5.0
        print(f"motion: contraction of {motion.profile.muscle}, {motion.duration:.3g} s from "
              f"the first armed command, starting at {tension:.3g} N", file=sys.stderr)
    else:
        plant = setup.plant()
    emu = Emulator(plant, faults=plan, initial_tension=tension, seed=args.seed,
                   current_limit_a=plant.profile.driver.current_limit,
                   duration_hint=hint, log=args.log is not None,
                   command_latency=(plant.profile.mcu.command_latency
                                    if args.command_latency is None
                                    else args.command_latency))
    path = emu.open()
    # a SIGTERM from here on is a clean stop, also after the loop ended on its own (a
    # disconnect) while the statistics are written
    signal.signal(signal.SIGTERM, lambda *_a: emu.stop("signal"))
    try:
        print(f"pty: {path}", flush=True)
        stats = emu.run(args.duration, realtime=not args.no_realtime)
    finally:
        emu.close()
    if args.log is not None:
        _write_log(args.log, emu)
        print(f"wrote {args.log}", file=sys.stderr)
    d = stats.to_dict()
    if args.json:
        print_json(d)
    else:
        _print_text(d)
    sys.stdout.flush()
    if stats.stopped == "interrupt":
        raise KeyboardInterrupt
    return 0
