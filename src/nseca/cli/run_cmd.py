"""``nseca run EXPERIMENT --port PORT``: an experiment on a real (or emulated) actuator over
the device link (docs/protocol.md), with the controller kernels the simulation runs.

The same experiment definitions as ``nseca experiment`` (command, duration, metrics), the
runs going to :class:`nseca.sim.realtime.DeviceRunner` instead of the simulation: a soft
real-time loop at the control rate, every device sample logged as it arrives, the safe
state on every failure. Nothing moves without ``--arm``: without it the command connects,
listens for a second and reports the link.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import replace
from pathlib import Path

from nseca.cli.args import add_force, add_plant, add_seed
from nseca.cli.common import print_json
from nseca.errors import ParameterError
from nseca.sim.experiments.setup import CONTROLLERS

#: Experiments a device can run: those at a fixed cable end, and the contraction on a rig
#: that moves the end (``nseca emulate --motion contraction``).
DEVICE_EXPERIMENTS = ("step", "sine", "contraction")
#: The device experiments at a fixed cable end (a rig that holds it).
FIXED_END_EXPERIMENTS = ("step", "sine")
MODELS = ("nominal", "twin", "device")

FLAGS = {"seed": "--seed", "controller": "--controller", "osim": "--osim",
         "muscle": "--design"}


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "run", help="run an experiment on a real or emulated actuator (--port, --arm)",
        description="Run one of the paper's experiments on the actuator's board over the "
        "device link (docs/protocol.md): the controller kernels of the simulation in a "
        "1 kHz soft real-time loop, every device sample logged, the motor released on any "
        "failure. Nothing moves without --arm. Try it on the emulator: "
        "nseca emulate (prints its port), then nseca run step --port THAT --arm.")
    p.add_argument("name", choices=DEVICE_EXPERIMENTS, help="experiment (step and sine at a "
                   "fixed cable end; contraction on a rig that moves the end and reports "
                   "its position: on the emulator, nseca emulate --motion contraction)")
    p.add_argument("--port", required=True, metavar="PORT",
                   help="the board's serial port (/dev/ttyACM0, a pty from nseca emulate, "
                        "or a pyserial URL)")
    p.add_argument("--arm", action="store_true",
                   help="let the motor move (without it: connect, listen 1 s, report)")
    p.add_argument("--controller", choices=CONTROLLERS, default="paper",
                   help="controller configuration (default: paper)")
    p.add_argument("--model", type=_model_arg, default="nominal",
                   metavar="nominal|twin|device|FILE.json",
                   help="what the controller knows of the plant: 'nominal' (the profile's "
                        "datasheet values, no friction compensation; default), 'twin' "
                        "(identified on the simulated twin of the profile: friction and, "
                        "for improved, the rig's constants) or 'device' (identified on "
                        "this device before the run, at its fixed end: the sliding ramps "
                        "and, for improved, identify-rig's motor and cable phases, about "
                        "80 s; for paper the friction staircase too, about 6 min; the rig "
                        "is preloaded between runs; not for contraction, whose rig moves "
                        "the end from the first armed command), or a model file that "
                        "--model-out wrote (e.g. identified on the device for a later "
                        "contraction)")
    p.add_argument("--model-out", metavar="FILE.json",
                   help="write the controller's model (after an identification: before "
                        "the experiment runs) to this JSON file, for a later --model FILE")
    add_plant(p)
    add_seed(p, "seed of the twin's identification (with --model twin)")
    p.add_argument("--log", metavar="DIR", help="write every device sample (samples.csv per "
                   "run, as it arrives) and the result into this folder (new, or one nseca "
                   "wrote)")
    p.add_argument("--baud", type=int, default=2_000_000,
                   help="baud rate (a USB CDC port ignores it; default 2000000)")
    p.add_argument("--no-realtime", action="store_true",
                   help="do not ask for SCHED_FIFO priority for the loop")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    add_force(p)
    p.set_defaults(func=run, flags=FLAGS)


def _listen(actuator, seconds: float = 1.0) -> None:
    """Read the link for ``seconds`` with heartbeats (docs/protocol.md, "Rates"): the
    motor is never commanded."""
    import time

    from nseca.link import Heartbeat

    end = time.monotonic() + seconds
    while time.monotonic() < end:
        actuator.link.poll()
        actuator.link.send(Heartbeat(time.monotonic_ns() // 1000 & 0xFFFFFFFF))
        time.sleep(0.02)


def run(args: argparse.Namespace) -> int:
    from nseca.device import DeviceLink, HardwareActuator
    from nseca.device.link import open_port
    from nseca.io.outguard import check_output, mark_dir
    from nseca.sim.experiments import REGISTRY
    from nseca.sim.experiments.identify_rig import Nominal, RigPreload
    from nseca.sim.experiments.setup import load_setup
    from nseca.sim.realtime import DeviceRunner, SafeStateError

    if args.log is not None:
        check_output(args.log, flag="--log", kind="dir", force=args.force)
    if args.model_out is not None:
        check_output(args.model_out, flag="--model-out", kind="file", force=args.force)
    if args.osim and not args.design:
        raise ParameterError("--osim", args.osim, "given with --design (the design names the "
                             "muscle of the model)")
    if not 9600 <= args.baud <= 100_000_000:
        raise ParameterError("--baud", args.baud, "in [9600, 100000000]")
    if args.model == "device" and args.name not in FIXED_END_EXPERIMENTS:
        raise ParameterError("--model", "device", f"'nominal', 'twin' or a FILE.json for "
                             f"{args.name}: "
                             "the identification runs at a fixed cable end, and this "
                             "experiment's rig moves the end from the first armed command")
    setup = load_setup(args.profile, args.design, seed=args.seed, osim=args.osim)
    model = setup.nominal_model() if args.model == "nominal" else None
    if args.model == "twin":  # identified on the twin, before the port is touched
        model = setup.identified_model(args.controller)
    elif args.model not in MODELS:
        model = _load_model(args.model, setup, args.controller)
    if model is not None and args.model_out is not None:
        _write_model(model, args.model_out, args.controller)
    log_dir = None
    if args.log is not None:
        log_dir = Path(args.log)
        log_dir.mkdir(parents=True, exist_ok=True)
        mark_dir(log_dir)
    link = DeviceLink(open_port(args.port, baudrate=args.baud))
    actuator = HardwareActuator(link, setup.profile)
    try:
        actuator.connect()
        hello = link.hello
        print(f"connected: {hello.name} firmware 0x{hello.firmware_id:08X}, protocol "
              f"{hello.major}.{hello.minor}, {hello.sample_rate_hz} Hz", file=sys.stderr)
        if not args.arm:
            if args.model == "device":
                print("--model device identifies only when armed: nothing identified",
                      file=sys.stderr)
            _listen(actuator)
            print(f"not armed: nothing was commanded (add --arm to run {args.name}); link: "
                  f"{link.stats.samples} samples in 1 s, {link.stats.lost} lost, "
                  f"{link.stats.bad_frames} bad frames", file=sys.stderr)
            if args.json:
                print_json({"experiment": args.name, "armed": False,
                            "link": link.stats.to_dict()})
            return 0
        actuator.arm()
        stage = [args.name]
        runner = DeviceRunner(actuator, log_dir=log_dir, realtime=not args.no_realtime,
                              progress=lambda t: print(f"\r{stage[0]}: t = {t:4.1f} s ",
                                                       end="", file=sys.stderr),
                              preload=RigPreload(Nominal(setup.profile, setup.mechanism)))
        entry = REGISTRY[args.name]
        device = replace(setup, runner=runner)
        try:
            if args.model == "device":
                stage[0] = "identifying on the device"
                model = device.identify_model(args.controller)
                print(f"\nidentified on the device in {len(runner.results)} runs",
                      file=sys.stderr)
                if args.model_out is not None:
                    _write_model(model, args.model_out, args.controller)
                stage[0] = args.name
            result = entry.run(device, args.controller, model=model)
        except SafeStateError as exc:
            interrupted = exc.result.stop_reason.startswith("interrupted")
            print("\ninterrupted: motor released, log closed" if interrupted
                  else f"\n{exc}", file=sys.stderr)
            if args.json:
                print_json({"experiment": args.name, "armed": True,
                            "stop_reason": exc.result.stop_reason,
                            **_link_loop(runner)})
            return 130 if interrupted else 1
        finally:
            print(file=sys.stderr)
        d = {**result.to_dict(), "armed": True, "stop_reason": None, **_link_loop(runner)}
        d["model"] = {"source": _SOURCES.get(args.model, f"file {args.model}"),
                      **model.to_dict()}
        if log_dir is not None:
            from nseca.io.atomic import atomic_write
            from nseca.io.jsonout import dumps

            with atomic_write(log_dir / "result.json") as f:
                f.write(dumps(d) + "\n")
        if args.json:
            print_json(d)
        else:
            _print(args.name, d)
        return 0
    except KeyboardInterrupt:
        print("interrupted: motor released, log closed", file=sys.stderr)
        return 130
    finally:
        actuator.close()


_SOURCES = {"nominal": "the profile's datasheet values", "twin": "identified on the "
            "simulated twin", "device": "identified on the device"}


def _model_arg(text: str) -> str:
    """``--model``: one of MODELS, or the path of a model file (FILE.json)."""
    if text in MODELS or text.endswith(".json"):
        return text
    raise argparse.ArgumentTypeError(f"{text!r}: one of {', '.join(MODELS)} or a FILE.json "
                                     "that --model-out wrote")


def _load_model(path: str, setup, controller: str):
    """The controller's model in ``path`` (a :meth:`ControllerModel.to_dict` JSON), for
    this run's design, profile and controller (a paper model has no identified motor and
    cable constants for the improved controller)."""
    import json

    from nseca.control.model import ControllerModel

    try:
        d = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as exc:
        raise ParameterError("--model", path, f"a readable model file ({exc.strerror})"
                             ) from None
    except ValueError as exc:
        raise ParameterError("--model", path, f"a JSON model file ({exc})") from None
    if isinstance(d, dict) and isinstance(d.get("model"), dict):
        d = {"controller": d.get("controller"),  # a run's result.json
             **{k: v for k, v in d["model"].items() if k != "source"}}
    whose = d.get("controller") if isinstance(d, dict) else None
    if whose is not None and whose != controller:
        raise ParameterError("--model", path, f"a model for --controller {controller}: this "
                             f"one was identified for {whose!r}")
    try:
        model = ControllerModel.from_dict(d)
    except ParameterError as exc:
        raise ParameterError("--model", path, f"a model file ({exc})") from None
    nominal = setup.nominal_model()
    # what no identification changes: the design's mechanism, the profile's reducer,
    # wheel and driver limit
    for mine, theirs, names, whose, flag, of in (
            (nominal.mechanism, model.mechanism, ("k", "a", "b", "c"), "design", "--design",
             "mechanism's "),
            (nominal, model, ("gear_ratio", "wheel_radius", "current_limit"), "profile",
             "--profile", "")):
        for name in names:
            a, b = getattr(mine, name), getattr(theirs, name)
            if abs(a - b) > 1e-9 * max(abs(a), abs(b)):
                raise ParameterError("--model", path, f"a model of this run's {whose}: its "
                                     f"{of}{name} = {b:.6g} ≠ the {whose}'s {a:.6g} "
                                     f"(identify with the same {flag})")
    return model


def _write_model(model, path: str, controller: str) -> None:
    """``model`` as JSON in ``path``, atomically; its first key ``nseca_version`` marks it
    as nseca's (:mod:`nseca.io.outguard`: the next run may replace it), ``controller``
    says whose model it is."""
    from nseca import __version__
    from nseca.io.atomic import atomic_write
    from nseca.io.jsonout import dumps

    with atomic_write(path) as f:
        f.write(dumps({"nseca_version": __version__, "controller": controller,
                       **model.to_dict()}) + "\n")
    print(f"model written to {path}", file=sys.stderr)


def _link_loop(runner) -> dict:
    """``link`` and ``loop`` of the last run, and each run's in ``runs``."""
    if not runner.results:
        return {"link": {}, "loop": {}}
    last = runner.results[-1]
    return {"link": last.link, "loop": last.loop.to_dict(),
            "runs": [{"phase": r.log.meta.get("phase", r.log.meta.get("experiment")),
                      "stop_reason": r.stop_reason, "link": r.link,
                      "loop": r.loop.to_dict()} for r in runner.results]}


def _print(name: str, d: dict) -> None:
    print(f"experiment {name} on the device — controller {d.get('controller')}")
    for k, v in d.items():
        if isinstance(v, float):
            print(f"  {k:32s} {v:.6g}")
    link, loop = d["link"], d["loop"]
    print(f"  link: {link['samples']} samples, {link['lost']} lost, {link['duplicated']} "
          f"duplicated, {link['crc_errors']} CRC errors")
    print(f"  loop: p99 jitter {1e6 * loop['p99_jitter_s']:.0f} µs, "
          f"{loop['missed_deadlines']} missed deadlines, "
          f"{'SCHED_FIFO' if loop['realtime_priority'] else 'normal priority'}")
