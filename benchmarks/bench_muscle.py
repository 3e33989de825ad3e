"""Benchmark: fiber force for 10⁶ states and equilibrium for 10⁴ states vs OpenSim 4.6.

Prints JSON: states per second of nseca and of OpenSim's Python API on the same kind of
states (OpenSim on a subset, it is too slow for all), and their ratio. The OpenSim
baselines use a one-muscle slider model with BIClong's arm26 parameters
(minimum_activation 0.01, which OpenSim 4.6 requires):

* fiber force, "state" path (the same computation: active, passive and total fiber force
  at a given fiber length, velocity and activation): set the activation and fiber-length
  states, realize Dynamics, read getActiveFiberForce/getPassiveFiberForce/getFiberForce;
* fiber force, "direct" path: ``calcActiveFiberForceAlongTendon(a, l, v)``, OpenSim's
  fastest call, which gives the active force only (less work than ours);
* equilibrium: set the musculotendon length, activation, ``equilibrateMuscles``, read the
  fiber length and tendon force.

Run: ``.venv/bin/python benchmarks/bench_muscle.py`` (about 20 s).
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

from nseca.muscle import get_muscle

#: The issue's target: at least this many times OpenSim's throughput, for both computations.
TARGET_RATIO = 100.0


def best_of(fn, repeat: int = 3) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def opensim_slider(p):
    import opensim as osim

    osim.Logger.setLevelString("error")
    model = osim.Model()
    body = osim.Body("block", 1.0, osim.Vec3(0), osim.Inertia(1e-3))
    joint = osim.SliderJoint("slider", model.getGround(), body)
    model.addBody(body)
    model.addJoint(joint)
    mus = osim.Thelen2003Muscle(p.name, p.max_isometric_force, p.optimal_fiber_length,
                                p.tendon_slack_length, p.pennation_angle_at_optimal)
    for name, value in (("max_contraction_velocity", p.max_contraction_velocity),
                        ("FmaxTendonStrain", p.fmax_tendon_strain),
                        ("FmaxMuscleStrain", p.fmax_muscle_strain),
                        ("KshapeActive", p.kshape_active), ("KshapePassive", p.kshape_passive),
                        ("Af", p.af), ("Flen", p.flen), ("minimum_activation", 0.01)):
        getattr(mus, f"set_{name}")(value)
    mus.setMinControl(0.01)
    mus.addNewPathPoint("o", model.getGround(), osim.Vec3(0))
    mus.addNewPathPoint("i", body, osim.Vec3(0))
    model.addForce(mus)
    state = model.initSystem()
    mus = osim.Thelen2003Muscle.safeDownCast(model.getMuscles().get(p.name))
    return osim, model, state, mus, joint.getCoordinate()


def main() -> int:
    m = get_muscle("BIClong").__class__(
        get_muscle("BIClong").params.replace(minimum_activation=0.01, min_control=0.01))
    p = m.params
    rng = np.random.default_rng(2026)
    lopt, vmax = p.optimal_fiber_length, p.max_contraction_velocity

    # ---- fiber force, 10^6 states ---------------------------------------------------------
    n_ff = 10**6
    lm = rng.uniform(0.5, 1.8, n_ff) * lopt
    vm = rng.uniform(-0.9, 0.9, n_ff) * lopt * vmax
    a = rng.uniform(0.01, 1.0, n_ff)
    t0 = time.perf_counter()
    m.fiber_force(lm[:100_000], vm[:100_000], a[:100_000])  # compile / load the kernel
    warmup = time.perf_counter() - t0
    t_ours_ff = best_of(lambda: m.fiber_force(lm, vm, a))

    try:
        _osim, model, state, mus, coord = opensim_slider(p)
    except ImportError:
        print(json.dumps({"error": "opensim is not installed (pip install opensim)"}))
        return 1
    coord.setValue(state, p.tendon_slack_length * 1.02 + lopt)
    n_direct = 20_000
    args = [(float(a[i]), float(lm[i]), float(vm[i])) for i in range(n_direct)]

    def direct():
        f = mus.calcActiveFiberForceAlongTendon
        for ai, li, vi in args:
            f(ai, li, vi)

    t_os_direct = best_of(direct, 2)
    n_state = 2_000

    def state_path():
        for i in range(n_state):
            mus.setActivation(state, float(a[i]))
            mus.setFiberLength(state, float(lm[i]))
            model.realizeDynamics(state)
            mus.getActiveFiberForce(state)
            mus.getPassiveFiberForce(state)
            mus.getFiberForce(state)

    t_os_state = best_of(state_path, 2)

    # ---- equilibrium, 10^4 states ---------------------------------------------------------
    n_eq = 10_000
    ln = rng.uniform(0.5, 1.8, n_eq)
    act = rng.uniform(0.01, 1.0, n_eq)
    f = act * m.active_force_length(ln) + m.passive_force_length(ln)
    lmt = ln * lopt + p.tendon_slack_length * (1 + m.tendon_strain_from_force(f))
    t_ours_eq = best_of(lambda: m.equilibrium(lmt, act))
    eq = m.equilibrium(lmt, act)
    n_os_eq = 1_000

    def os_eq():
        out = np.empty((n_os_eq, 2))
        for i in range(n_os_eq):
            coord.setValue(state, float(lmt[i]))
            coord.setSpeedValue(state, 0.0)
            mus.setActivation(state, float(act[i]))
            model.equilibrateMuscles(state)
            model.realizeDynamics(state)
            out[i] = mus.getFiberLength(state), mus.getTendonForce(state)
        return out

    t_os_eq = best_of(os_eq, 2)
    ref = os_eq()
    max_rel_fiber = float(np.max(np.abs(eq.fiber_length[:n_os_eq] - ref[:, 0]) / ref[:, 0]))

    def rate(n, t):
        return n / t

    ours_ff = rate(n_ff, t_ours_ff)
    ours_eq = rate(n_eq, t_ours_eq)
    result = {
        "muscle": p.name,
        "machine_note": "single process; OpenSim timed on a subset in the same run",
        "fiber_force": {
            "states": n_ff,
            "nseca_seconds": t_ours_ff,
            "nseca_states_per_s": ours_ff,
            "nseca_first_call_seconds_incl_jit": warmup,
            "opensim_state_path": {"states": n_state,
                                   "states_per_s": rate(n_state, t_os_state),
                                   "ratio": ours_ff / rate(n_state, t_os_state)},
            "opensim_direct_active_only": {"states": n_direct,
                                           "states_per_s": rate(n_direct, t_os_direct),
                                           "ratio": ours_ff / rate(n_direct, t_os_direct)},
        },
        "equilibrium": {
            "states": n_eq,
            "nseca_seconds": t_ours_eq,
            "nseca_states_per_s": ours_eq,
            "nseca_iterations": eq.iterations,
            "opensim": {"states": n_os_eq, "states_per_s": rate(n_os_eq, t_os_eq),
                        "ratio": ours_eq / rate(n_os_eq, t_os_eq)},
            "max_relative_fiber_length_difference_vs_opensim": max_rel_fiber,
        },
    }
    ff_ratio = result["fiber_force"]["opensim_state_path"]["ratio"]
    eq_ratio = result["equilibrium"]["opensim"]["ratio"]
    result["target"] = {
        "ratio_at_least": TARGET_RATIO,
        "fiber_force_ratio": ff_ratio,
        "equilibrium_ratio": eq_ratio,
        "met": bool(ff_ratio >= TARGET_RATIO and eq_ratio >= TARGET_RATIO),
        "note": "fiber force compared with OpenSim's state path (the same quantities: "
                "active, passive and total fiber force); the direct active-only call is "
                "reported beside it for context",
    }
    json.dump(result, sys.stdout, indent=2)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
