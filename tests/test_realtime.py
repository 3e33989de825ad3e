"""The host's real-time loop (nseca.sim.realtime) against ``nseca emulate`` over a real
pseudo-terminal: experiments match the pure simulation of the same plant, every fault
ends in the safe state with its reason, the sample log loses nothing.

The emulator runs the same true plant as the simulation (same profile, seed and sensor
noise); the differences are the link's: a command applies from the first plant step
after it arrives (≈ 0.3–0.7 ms later than in the simulation), float32 values, a busy
machine's stalls. Tolerances from the issue: settling within 10 %, RMSE within 0.2 N.
Safety bounds are checked on the device's clock (emulator timestamps) and on the host's
monotonic clock from the last sample's arrival, not on wall-clock races.
"""

from __future__ import annotations

import csv
import itertools
import json
import math
import signal
import subprocess
import sys
import time
from dataclasses import replace

import numpy as np
import pytest

from nseca.control.model import ControllerModel
from nseca.device import DeviceLink, HardwareActuator
from nseca.device.link import open_port
from nseca.errors import ParameterError
from nseca.interface import SensorSample
from nseca.sim.experiments import identify_rig as ir
from nseca.sim.experiments.contraction import run_contraction
from nseca.sim.experiments.setup import load_setup
from nseca.sim.experiments.sine import run_sine
from nseca.sim.experiments.step import run_step
from nseca.sim.realtime import DeviceRunner, RealtimeSafety, SafeStateError, run_realtime

CLI = [sys.executable, "-c", "import sys; from nseca.cli import main; sys.exit(main())"]


class Emulator:
    """``nseca emulate`` in a subprocess: its pty path, then its JSON statistics."""

    def __init__(self, *args: str, duration: float = 20.0, tension: float | None = 0.6
                 ) -> None:
        preload = [] if tension is None else ["--initial-tension", str(tension)]
        self.proc = subprocess.Popen(
            [*CLI, "emulate", "--duration", str(duration), "--json", *preload, *args],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        line = self.proc.stdout.readline()
        assert line.startswith("pty: /dev/"), (line, self.proc.stderr.read())
        self.path = line.split(None, 1)[1].strip()

    def stats(self) -> dict:
        try:  # one that ends by itself (a disconnect) is let finish: a SIGTERM during
            self.proc.wait(timeout=2.0)  # interpreter shutdown would kill it
        except subprocess.TimeoutExpired:
            self.proc.send_signal(signal.SIGTERM)
        out, err = self.proc.communicate(timeout=60)
        assert self.proc.returncode == 0, err
        return json.loads(out)

    def kill(self) -> None:
        if self.proc.poll() is None:
            self.proc.kill()
            self.proc.wait()


@pytest.fixture
def emulator():
    made: list[Emulator] = []

    def make(*args: str, **kw) -> Emulator:
        e = Emulator(*args, **kw)
        made.append(e)
        return e

    yield make
    for e in made:
        e.kill()


@pytest.fixture(scope="module")
def setup():
    s = load_setup(seed=0)
    for c in ("paper", "improved"):  # identified on the twin once, before any pty
        s.identified_model(c)
    return s


def _warm(setup, controller: str) -> None:
    """Load the controller's kernels in this process before a run's clock starts."""
    ctl = setup.controller(controller, np.full(10, 1.0))
    s = SensorSample(0.0, 0.004, 0.0, 0.0, 1.0)
    ctl.reset(s)
    ctl.step(s)


def _device(emu: Emulator, setup) -> HardwareActuator:
    import gc

    gc.collect()  # a full collection of the test process takes long: before the HELLO,
    # so the run starts right after it (the emulator's fault times count from the HELLO)
    act = HardwareActuator(DeviceLink(open_port(emu.path)), setup.profile)
    act.connect()
    act.arm()
    return act


#: The host loop's limits where a test compares a render with the simulation: a stall of
#: this machine (a VM's CPU steal: up to tens of ms, a few a minute) must not end the run —
#: what those tests compare is the render, not the safety limits (tested below with the
#: defaults). The board's own 20 ms watchdog still applies.
RENDER_SAFETY = RealtimeSafety(max_lag_s=0.05, max_missed_per_s=500, link_timeout_s=0.05)


def _trace_rmse(a, b) -> float:
    n = min(len(a), len(b))
    d = np.asarray(a[:n]) - np.asarray(b[:n])
    return float(np.sqrt(np.nanmean(d**2)))


@pytest.mark.parametrize("controller", ["paper", "improved"])
def test_step_on_the_emulator_matches_the_simulation(emulator, setup, controller, tmp_path):
    _warm(setup, controller)
    emu = emulator()
    act = _device(emu, setup)
    runner = DeviceRunner(act, log_dir=tmp_path, safety=RENDER_SAFETY)
    try:
        dev = run_step(replace(setup, runner=runner), controller)
    finally:
        act.close()
    sim = run_step(setup, controller)
    if controller == "improved":
        s_dev, s_sim = dev.metrics["settling_time_s"], sim.metrics["settling_time_s"]
        assert math.isfinite(s_sim)
        assert abs(s_dev - s_sim) <= 0.10 * s_sim, (s_dev, s_sim)
        assert _trace_rmse(dev.log["meas_tension"], sim.log["meas_tension"]) <= 0.2
    else:
        # the paper controller stops wherever the pulley sticks: its final value wanders
        # by ±0.5 N with sub-ms timing (the 2 % band is ±0.4 N), so its settling time is
        # not a like-for-like measure of the link; its rise and first reach are
        r_dev, r_sim = dev.metrics["time_to_target_s"], sim.metrics["time_to_target_s"]
        assert abs(r_dev - r_sim) <= 0.10 * r_sim, (r_dev, r_sim)
        rise = slice(0, round(0.6 / setup.dt))
        assert _trace_rmse(dev.log["meas_tension"][rise], sim.log["meas_tension"][rise]) <= 0.2
    res = runner.results[0]
    assert res.link["lost"] == 0 and res.stop_reason is None
    # lossless: every sample the link decoded is in the sample log, in order
    _assert_lossless(tmp_path / "run0" / "samples.csv", res)
    emu.stats()


def _assert_lossless(path, res) -> None:
    """Every sample the link decoded is in the log, in order: from the run's first sample
    on, the logged sequence numbers are contiguous except for what the link lost, and the
    run's samples and duplicates are all there."""
    text = path.read_text().splitlines()
    rows = list(csv.reader(line for line in text if not line.startswith("#")))[1:]
    seqs = [int(r[1]) for r in rows]
    assert seqs == sorted(seqs)
    # the run's rows: from its first sample on (the log also holds the warm-up's)
    run_seqs = [int(r[1]) for r in rows if int(r[2]) >= res.t0_device_us]
    unique = sorted(set(run_seqs))
    gaps = sum(b - a - 1 for a, b in itertools.pairwise(unique))
    assert gaps == res.link["lost"]
    assert len(run_seqs) - len(unique) >= res.link["duplicated"]
    assert len(unique) >= res.link["samples"]


def test_sine_on_the_emulator_matches_the_simulation(emulator, setup):
    _warm(setup, "improved")
    emu = emulator(tension=2.5, duration=30.0)
    act = _device(emu, setup)
    try:
        dev = run_sine(replace(setup, runner=DeviceRunner(act, safety=RENDER_SAFETY)),
                       "improved")
    finally:
        act.close()
    sim = run_sine(setup, "improved")
    assert abs(dev.metrics["rms_error_n"] - sim.metrics["rms_error_n"]) <= 0.2
    assert _trace_rmse(dev.log["meas_tension"], sim.log["meas_tension"]) <= 0.2
    emu.stats()


#: The contraction's command latency [s]: the emulated board applies each command 5 plant
#: steps (1.67 ms) after the SAMPLE it answers (MOTOR_COMMAND.sample_seq). The pty's round
#: trip is 3–5 steps (median 4: 1.33 ms), so ≥ 99 % of commands are on time and the
#: latency is the same in every tick; the simulation it is compared to has the same
#: ``mcu.command_latency``. (With commands applied as they come the latency varies by
#: ±1 step, and the render — chaotic in its stick–slip events — by ±0.3 N.)
CONTRACTION_LATENCY = 5e-3 / 3


@pytest.mark.parametrize("controller", ["paper", "improved"])
def test_contraction_on_the_emulator_matches_the_simulation(emulator, setup, tmp_path,
                                                            controller):
    """The virtual muscle on a rig that moves the cable end along the muscle's length
    (``nseca emulate --motion contraction``) against the simulation of the same plant with
    the same command latency: the motion starts at the sample the run's first command
    answers (the end's trajectory equal to the float32 of the SAMPLE), the Hill reference
    at the measured end equal, every sample logged, and the RMSE against it within 0.2 N
    of the range the simulation gives over sensor-noise seeds 0–5: the link's timing and
    float32 values perturb the run as another noise draw does, and the paper loop's
    stick-slip then falls into one of two limit cycles (1.27 or 1.48 N over seeds 0–7;
    a device run read 1.27 against the seed-0 simulation's 1.48 N); improved 1.42–1.56 N
    — at this latency; both render worse than at none, 1.26 and 0.40 N: docs/hardware.md,
    "Latency")."""
    emu = emulator("--motion", "contraction", "--command-latency", str(CONTRACTION_LATENCY),
                   tension=None, duration=60.0)
    act = _device(emu, setup)
    runner = DeviceRunner(act, log_dir=tmp_path, safety=RENDER_SAFETY)
    try:
        dev = run_contraction(replace(setup, runner=runner), controller)
    finally:
        act.close()
    stats = emu.stats()
    latent = replace(setup, profile=setup.profile.replace(
        **{"mcu.command_latency": CONTRACTION_LATENCY}))
    model = setup.identified_model(controller)
    sim = run_contraction(latent, controller, model=model)
    spread = [sim.metrics["rmse_n"], *(run_contraction(latent, controller, model=model,
                                                       seed=k).metrics["rmse_n"]
                                       for k in range(1, 6))]
    res = runner.results[0]
    assert res.link["lost"] == 0 and res.stop_reason is None
    steps = stats["command_steps"]  # by plant step of effect after their sample
    assert sum(steps[6:]) <= 0.05 * sum(steps), steps  # ≥ 95 % on time (measured ≥ 99 %)
    assert stats["command_latency_s"] == pytest.approx(5 * setup.dt / 3)
    # the same motion, from the same t = 0 (float32 on the link: ≤ 1e-8 m)
    assert _trace_rmse(dev.length_m, sim.length_m) <= 1e-6
    assert _trace_rmse(dev.hill_total_n, sim.hill_total_n) <= 0.05
    assert min(spread) - 0.2 <= dev.metrics["rmse_n"] <= max(spread) + 0.2, (
        dev.metrics["rmse_n"], spread, steps)
    _assert_lossless(tmp_path / "run0" / "samples.csv", res)
    # the log has the rig's end reading of every sample: the run's x_end is made of them
    text = (tmp_path / "run0" / "samples.csv").read_text().splitlines()
    rows = list(csv.DictReader(line for line in text if not line.startswith("#")))
    logged = {int(r["seq"]): float(r["end_m"]) for r in rows
              if int(r["device_time_us"]) >= res.t0_device_us}
    seqs = np.asarray(res.log["dev_seq"])
    x_end = np.asarray(res.log["x_end"])
    ok = np.isfinite(seqs)
    assert np.array_equal([logged[int(q)] for q in seqs[ok]], x_end[ok])


def test_a_moving_end_experiment_needs_a_rig_that_moves_it(emulator, setup):
    """A contraction on a rig at a fixed end (no SAMPLE.end_m) is refused before the
    motor is commanded, naming the emulator's --motion."""
    emu = emulator(tension=None)
    act = _device(emu, setup)
    try:
        with pytest.raises(ParameterError, match=r"--motion contraction"):
            run_contraction(replace(setup, runner=DeviceRunner(act)), "improved")
    finally:
        act.close()
    emu.stats()


def _run_with_fault(emulator, setup, fault: str, tmp_path, **safety):
    """A 2.5 s step with ``fault`` injected by the emulator; the host's result."""
    _warm(setup, "paper")
    emu = emulator("--fault", fault)
    act = _device(emu, setup)
    # the loop's lag limits relaxed (a VM's stall is not the fault under test); the link
    # timeout and the board's watchdog, which these faults trip, at their defaults
    limits = {"max_lag_s": 0.05, "max_missed_per_s": 500, **safety}
    runner = DeviceRunner(act, log_dir=tmp_path, safety=RealtimeSafety(**limits))
    try:
        with pytest.raises(SafeStateError) as exc:
            run_step(replace(setup, runner=runner), "paper")
    finally:
        act.close()
    res = exc.value.result
    stats = emu.stats()
    text = (tmp_path / "run0" / "samples.csv").read_text()
    assert f"# event: safe state: {res.stop_reason}" in text  # the reason is in the log
    _assert_lossless(tmp_path / "run0" / "samples.csv", res)  # nothing logged is lost
    return res, stats


def _injected_us(stats: dict) -> int:
    [ev] = stats["events"]
    return ev["time_us"]


@pytest.mark.parametrize(("fault", "reason"), [
    ("stuck-sensor@1.0", "spring sensor stuck"),
    ("seize-motor@0.45", "motor seized"),  # during the rise: the rotor at ≈ 1000 rad/s
])
def test_a_device_fault_ends_the_run_within_20_ms(emulator, setup, tmp_path, fault, reason):
    res, stats = _run_with_fault(emulator, setup, fault, tmp_path)
    assert res.stop_reason.startswith(f"device fault: {reason}")
    [f] = [f for f in res.link["faults"]]
    assert 0 <= f["time_us"] - _injected_us(stats) <= 20_000
    assert res.stop_after_last_sample_s <= 0.020


def test_unplugged_sensor_ends_the_run(emulator, setup, tmp_path):
    res, stats = _run_with_fault(emulator, setup, "unplug-sensor@1.0", tmp_path)
    assert "spring sensor unplugged" in res.stop_reason
    assert 0 <= res.link["faults"][0]["time_us"] - _injected_us(stats) <= 20_000


def test_a_disconnect_ends_the_run(emulator, setup, tmp_path):
    res, _ = _run_with_fault(emulator, setup, "disconnect@1.0", tmp_path)
    assert res.stop_reason.startswith("link lost")
    assert res.stop_after_last_sample_s <= 0.020


@pytest.mark.parametrize("fault", ["drop=1@1.0", "delay=200@1.0"])
def test_a_silent_link_ends_the_run_within_20_ms(emulator, setup, tmp_path, fault):
    res, _ = _run_with_fault(emulator, setup, fault, tmp_path)
    assert res.stop_reason.startswith("link lost: no sample for")
    assert res.stop_after_last_sample_s <= 0.020


def test_a_burst_of_corrupted_frames_ends_the_run(emulator, setup, tmp_path):
    res, _ = _run_with_fault(emulator, setup, "corrupt=0.5@1.0", tmp_path)
    assert res.stop_reason.startswith("bad frames: ")
    assert res.link["crc_errors"] + res.link["cobs_errors"] >= 10


def test_duplicates_are_counted_not_fatal(emulator, setup, tmp_path):
    _warm(setup, "paper")
    emu = emulator("--fault", "duplicate=0.2@0.5")
    act = _device(emu, setup)
    runner = DeviceRunner(act, safety=RENDER_SAFETY)  # duplicates, not stalls, under test
    try:
        run_step(replace(setup, runner=runner), "paper")
    finally:
        act.close()
    res = runner.results[0]
    assert res.stop_reason is None and res.link["duplicated"] > 100 and res.link["lost"] == 0
    emu.stats()


class _Stalling:
    """The paper controller, stalled 12 ms once at tick 300 (a host hiccup longer than
    the loop's 10 ms lag limit, shorter than the board's 20 ms watchdog)."""

    def __init__(self, ctl, stall_s: float = 0.012):
        self.ctl, self.k, self.dt, self.stall_s = ctl, 0, ctl.dt, stall_s

    def reset(self, s):
        self.ctl.reset(s)

    def step(self, s):
        self.k += 1
        if self.k == 300:
            time.sleep(self.stall_s)
        return self.ctl.step(s)


def test_a_stalled_loop_ends_in_the_safe_state(emulator, setup):
    _warm(setup, "paper")
    emu = emulator()
    act = _device(emu, setup)
    try:
        ctl = _Stalling(setup.controller("paper", np.full(2001, 0.6)))
        res = run_realtime(act, ctl, 2.0, period=setup.dt)
    finally:
        act.close()
    assert res.stop_reason.startswith("missed deadlines: sample")
    assert 299 <= res.loop.ticks <= 302
    emu.stats()


def test_a_host_silent_past_the_watchdog_ends_in_the_boards_safe_state(emulator, setup):
    # the host stalls 25 ms: the board's 20 ms watchdog releases the motor and says so
    _warm(setup, "paper")
    emu = emulator()
    act = _device(emu, setup)
    try:
        ctl = _Stalling(setup.controller("paper", np.full(2001, 0.6)), stall_s=0.025)
        res = run_realtime(act, ctl, 2.0, period=setup.dt)
    finally:
        act.close()
    assert res.stop_reason.startswith(("device fault: watchdog", "device fault: latched"))
    emu.stats()


#: Identified on the device vs the same identification in simulation (same plant, other
#: sensor-noise draws, the host's latency): the motor's constants are fitted to tens of
#: thousands of samples (their standard errors 0.2–1 %, docs: nseca.identify.rig), the
#: cable stiffness to a few stuck segments (1–2 %), the pulley damping to the difference
#: of two ramp rates (≈ 10 %).
DEVICE_IDENT_REL = {"torque_constant": 0.02, "inertia": 0.03, "motor_coulomb": 0.02,
                    "motor_viscous": 0.03, "gear_efficiency": 0.02, "cable_stiffness": 0.05,
                    "pulley_damping": 0.15}


def test_identification_on_the_device_gives_the_simulated_constants(emulator, setup):
    """``nseca run --model device``'s path: the improved controller's model identified on
    the emulated rig (sliding ramps, then identify-rig's motor and cable phases; the rig
    preloaded between runs where a run starts elsewhere), then a step with it."""
    emu = emulator(duration=300.0)
    _warm(setup, "improved")
    act = _device(emu, setup)
    runner = DeviceRunner(act, safety=RENDER_SAFETY,
                          preload=ir.RigPreload(ir.Nominal(setup.profile, setup.mechanism)))
    dev = replace(setup, runner=runner)
    try:
        model = dev.identify_model("improved")
        res = run_step(dev, "improved", model=model)
    finally:
        act.close()
        emu.stats()
    sim = setup.identified_model("improved")
    for name, rel in DEVICE_IDENT_REL.items():
        assert getattr(model, name) == pytest.approx(getattr(sim, name), rel=rel), name
    f = np.array([4.0, 10.0, 20.0])
    for branch in ("friction", "unloading_friction"):  # k1 of Eq. 20: tension error k1·T
        a, b = getattr(model, branch), getattr(sim, branch)
        np.testing.assert_allclose(a.k1(f), b.k1(f), atol=0.01, err_msg=branch)
    phases = [r.log.meta.get("phase") for r in runner.results]
    assert phases.count("sliding-ramp") == 6 and phases[-1] is None  # the step's own
    # the stick phase starts at 8 N: the rig, slack after the taut ramps paid out, was
    # preloaded; so was the step (0.6 N) after the stick phase's 20 N
    assert phases[phases.index("stick") - 1] == "preload"
    assert phases[-2] == "preload"
    free = runner.results[phases.index("free-run")]
    script = ir._script(ir.Nominal(setup.profile, setup.mechanism),
                        ir.free_run_script(ir.Nominal(setup.profile, setup.mechanism)))
    assert free.log.t[-1] < script.max_duration - 1.0  # ended on the script's end
    m = res.metrics  # the improved controller's goals (issue 13) with the device's model
    assert m["settling_time_s"] <= 1.2 * res.min_step_time_s
    assert abs(m["steady_state_error_pct"]) <= 0.5


def test_paper_identification_on_the_device_gives_the_simulated_friction(emulator, setup):
    """The paper controller's path of ``--model device``: the friction staircase (one
    repeat here; the protocol's ten take ≈ 6 min) and the sliding ramps on the emulated
    rig, each staircase starting from its 0.6 N preload: the loading branch's Eq. 20 fit
    agrees with the same identification in simulation."""
    from nseca.sim.experiments import identification as idm

    emu = emulator(duration=200.0)
    _warm(setup, "paper")
    act = _device(emu, setup)
    runner = DeviceRunner(act, safety=RENDER_SAFETY,
                          preload=ir.RigPreload(ir.Nominal(setup.profile, setup.mechanism)))
    try:
        model = replace(setup, runner=runner).identify_model("paper", repeats=1)
    finally:
        act.close()
        emu.stats()
    sim = setup.model_for("paper", idm.identify(setup, 1))
    f = np.array([4.0, 10.0, 20.0])
    # k1 of Eq. 20 (tension error k1·T): one staircase on each side, other noise draws
    np.testing.assert_allclose(model.friction.k1(f), sim.friction.k1(f), atol=0.015)
    phases = [r.log.meta.get("phase") for r in runner.results]
    assert phases.count("friction-staircase") == 1 and phases.count("sliding-ramp") == 6
    assert all(r.stop_reason is None for r in runner.results)


def test_run_cli_refuses_a_device_model_for_a_moving_end():
    proc = subprocess.run([*CLI, "run", "contraction", "--port", "/dev/null", "--model",
                           "device"], capture_output=True, text=True, timeout=60)
    assert proc.returncode != 0
    assert "--model" in proc.stderr and "fixed cable end" in proc.stderr


def test_run_cli_with_a_model_file_logs_the_result_and_the_model(emulator, setup, tmp_path):
    """``--model FILE`` (what ``--model-out`` writes: e.g. identified on the device, for a
    later run) drives the run; ``--log`` gets ``result.json`` with that model in it and
    ``--model-out`` writes it back unchanged."""
    model = setup.identified_model("improved")
    src, out, log = tmp_path / "m.json", tmp_path / "out.json", tmp_path / "log"
    src.write_text(json.dumps(model.to_dict()))
    for _ in range(2):
        # a stall of this VM past the board's 20 ms watchdog ends a run in the safe state
        # (the CLI keeps the default limits; the safe state is tested above): what this
        # test checks is the files, so such a run is run once more
        emu = emulator(duration=60.0)
        proc = subprocess.run([*CLI, "run", "step", "--port", emu.path, "--arm",
                               "--controller", "improved", "--model", str(src),
                               "--model-out", str(out), "--log", str(log), "--json",
                               "--force"], capture_output=True, text=True, timeout=180)
        emu.stats()
        if "watchdog" not in proc.stderr:
            break
    assert proc.returncode == 0, proc.stderr
    d = json.loads(proc.stdout)
    assert d["model"]["source"] == f"file {src}"
    assert json.loads((log / "result.json").read_text())["model"] == d["model"]
    assert ControllerModel.from_dict(json.loads(out.read_text())) == model
    assert abs(d["steady_state_error_pct"]) <= 0.5


def test_run_cli_not_armed_moves_nothing(emulator):
    emu = emulator(duration=20.0)
    proc = subprocess.run([*CLI, "run", "step", "--port", emu.path, "--json"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert "not armed" in proc.stderr
    d = json.loads(proc.stdout)
    assert d["armed"] is False and d["link"]["samples"] > 500
    stats = emu.stats()
    assert stats["rx"]["frames"] >= 2  # HELLO_REQUEST, CONFIG (and heartbeats)


def test_run_cli_ctrl_c_releases_and_closes_the_log(emulator, tmp_path):
    emu = emulator(tension=2.5, duration=60.0)
    log = tmp_path / "log"
    proc = subprocess.Popen([*CLI, "run", "sine", "--port", emu.path, "--arm", "--log",
                             str(log)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    end = time.monotonic() + 120
    samples = log / "run0" / "samples.csv"
    while not (samples.exists() and samples.stat().st_size > 20_000):
        assert proc.poll() is None and time.monotonic() < end, proc.stderr.read()
        time.sleep(0.1)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted" in err
    text = samples.read_text()
    assert text.endswith("\n") and "# event: safe state: interrupted (Ctrl-C)" in text
    emu.stats()
