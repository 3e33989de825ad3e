"""``nseca simulate``: the hardware profile, its physical limits, and a plant run.

* ``--write-profile FILE.toml`` writes the profile (default or ``--profile``) with every
  value's unit and reason as comments;
* otherwise runs the simulated actuator with the motor position loop (Fig. 7b) at a
  fixed cable end: preload, then the motor reels in ``--step-mm`` of cable at 0.17 s,
  and prints the outcome next to the profile's physical limits (``--csv`` keeps the
  RunLog).
"""

from __future__ import annotations

import argparse

from nseca.cli.args import add_force, add_seed, float_in
from nseca.cli.common import print_json
from nseca.io.outguard import check_output

#: Plausible ranges of the run's options (docs/plausibility.md): at most ten minutes of
#: simulated time (600 000 control periods; memory is checked too), a preload within the
#: BSLS-1's range, and a reel-in shorter than the 50 mm spring sensor's stroke.
DURATION_S = (0.2, 600.0)
PRELOAD_N = (0.0, 196.0)
STEP_MM = (-40.0, 40.0)

FLAGS = {"duration": "--duration", "seed": "--seed", "initial_tension": "--preload"}


def register(subparsers) -> None:
    """Add the ``simulate`` subcommand."""
    p = subparsers.add_parser(
        "simulate", help="simulate the actuator plant (motor position step at a fixed end)",
        description="Run the simulated NSECA (motor, driver, cable, pulley-spring mechanism "
        "with friction, sensors) under its 1 kHz motor position loop, or write the "
        "hardware profile as commented TOML. Prints the physical limits the profile implies.")
    p.add_argument("--profile", metavar="FILE.toml", help="hardware profile (default: the "
                   "paper's parts)")
    p.add_argument("--write-profile", metavar="FILE.toml",
                   help="write the profile with units and reasons, then exit")
    p.add_argument("--duration", type=float_in(*DURATION_S, "s"), default=2.0,
                   help=f"simulated time in s, {DURATION_S[0]:g} to {DURATION_S[1]:g} (default 2)")
    p.add_argument("--preload", type=float_in(*PRELOAD_N, "N"), default=0.6,
                   help=f"initial tension in N, {PRELOAD_N[0]:g} to {PRELOAD_N[1]:g} "
                   "(default 0.6, the paper's)")
    p.add_argument("--step-mm", type=float_in(*STEP_MM, "mm"), default=16.0,
                   help=f"cable the motor reels in at 0.17 s, in mm, {STEP_MM[0]:g} to "
                   f"{STEP_MM[1]:g} (default 16)")
    add_seed(p, "sensor-noise seed")
    p.add_argument("--csv", metavar="FILE.csv", help="write the run log (lossless CSV)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    add_force(p)
    p.set_defaults(func=run, flags=FLAGS)


def _check_output_path(option: str, path: str | None, force: bool) -> None:
    """An output file: new or written by nseca (or ``--force``), in an existing folder."""
    if path is None:
        return
    check_output(path, flag=option, kind="file", force=force)
    from pathlib import Path

    if not Path(path).expanduser().resolve().parent.is_dir():
        from nseca.errors import ParameterError

        raise ParameterError(option, path, "a file path in an existing folder")


def run(args: argparse.Namespace) -> int:
    """Write the profile, or run the step and print the summary."""
    import numpy as np

    from nseca.actuator import Plant
    from nseca.actuator import kernels as kn
    from nseca.actuator.limits import physical_limits
    from nseca.control.position import MotorPositionController, gains_for_bandwidth
    from nseca.hardware import HardwareProfile
    from nseca.sim.engine import simulate

    for opt, path in (("--write-profile", args.write_profile), ("--csv", args.csv)):
        _check_output_path(opt, path, args.force)  # before any work: a bad path fails fast
    prof = HardwareProfile.resolve(args.profile)
    if args.write_profile:
        prof.save(args.write_profile)
        if args.json:
            print_json({"written": args.write_profile})
        else:
            print(f"wrote {args.write_profile}")
        return 0
    plant = Plant(prof)
    kp, ki, kd = gains_for_bandwidth(prof.motor_inertia_total, prof.motor.torque_constant, 30.0)
    n = round(args.duration / prof.control_period) + 1
    th0 = plant.initial_state(args.preload)[kn.Y.theta]
    ref = np.full(n, th0)
    ref[round(0.17 / prof.control_period):] -= (args.step_mm * 1e-3 * prof.reducer.ratio
                                                / prof.wheel.radius)
    ctl = MotorPositionController(kp, ki, kd, dt=prof.control_period,
                                  current_limit=prof.driver.current_limit, reference=ref)
    log = simulate(plant, ctl, args.duration, initial_tension=args.preload, seed=args.seed)
    if args.csv:
        log.to_csv(args.csv)
    eb = log.energy_balance()
    lim = physical_limits(prof, plant.mechanism, plant.friction,
                          prof.pulley.coulomb_friction, f0=max(args.preload, 0.0),
                          f1=max(20.0, args.preload + 1.0))
    out = {
        "final_tension": float(log["tension"][-1]),
        "peak_tension": float(np.max(log["tension"])),
        "final_spring_estimate": float(log["spring_tension"][-1]),
        "peak_cable_speed": float(np.max(np.abs(log["omega"])) * prof.wheel.radius
                                  / prof.reducer.ratio),
        "energy": eb,
        "wall_time_s": log.meta["wall_time"],  # includes the one-off numba compile
        "limits": lim.to_dict(),
        "fastest_modes": [m.to_dict() for m in plant.fastest_modes()],
        "plant_step": prof.plant_step,
    }
    if args.json:
        print_json(out)
        return 0
    print(f"tension: final {out['final_tension']:.4g} N, peak {out['peak_tension']:.4g} N "
          f"(spring estimate F_c(ξ) {out['final_spring_estimate']:.4g} N)")
    print(f"peak cable speed {out['peak_cable_speed'] * 1e3:.3g} mm/s "
          f"(limit {lim.max_cable_speed * 1e3:.3g} mm/s)")
    print(f"limits: {lim.f0:g} → {lim.f1:g} N in ≥ {lim.min_step_time:.3g} s "
          f"({lim.travel * 1e3:.3g} mm of cable), dF/dt ≤ {lim.max_tension_rate_f1:.3g} N/s "
          f"at {lim.f1:g} N")
    print(f"energy: in {eb['input']:.4g} J, out {eb['output']:.4g} J, lost "
          f"{eb['dissipated']:.4g} J, stored Δ {eb['stored_change']:.4g} J, residual "
          f"{eb['relative_residual']:.2e}")
    print(f"RK4 plant step {prof.plant_step * 1e3:g} ms; fastest mode "
          f"{out['fastest_modes'][0]['name']} ({out['fastest_modes'][0]['rate']:.3g} /s)")
    return 0
