"""The compiled virtual-muscle controller reproduces the per-tick Python composition it
replaced (tests/vm_python_reference.py, frozen), bit for bit, on the default setup's
contraction, isometric and quick-release runs; its Python ``step()`` (the hardware path)
matches the engine's compiled loop; the engine runs it in its cached loop."""

from __future__ import annotations

import numpy as np
import pytest

import nseca.sim.experiments.contraction as contraction_module
from nseca.actuator.loads import FixedEnd
from nseca.control.pid import CompiledController
from nseca.emulation import EstimatorSettings, VirtualMuscle, VirtualMuscleController
from nseca.emulation.end_observer import EndObserverSettings
from nseca.sim import engine
from nseca.sim.engine import simulate
from nseca.sim.experiments import run_experiment
from nseca.sim.experiments.gains import IMPROVED_GAINS, PAPER_GAINS
from nseca.sim.experiments.setup import ExperimentSetup
from vm_python_reference import PythonVirtualMuscle


@pytest.fixture(scope="module")
def setup() -> ExperimentSetup:
    return ExperimentSetup()


def _assert_same_logs(compiled_logs, python_logs) -> None:
    assert len(compiled_logs) == len(python_logs) > 0
    for a, b in zip(compiled_logs, python_logs, strict=True):
        assert a.meta["compiled"] and not b.meta["compiled"]
        assert sorted(a.columns) == sorted(b.columns)
        for c in b.columns:
            x, y = np.asarray(a[c]), np.asarray(b[c])
            assert np.array_equal(x, y, equal_nan=True), (
                c, float(np.nanmax(np.abs(x - y))))


@pytest.mark.parametrize(("experiment", "controller"), [
    ("contraction", "improved"), ("contraction", "paper"), ("isometric", "improved"),
    ("quick-release", "improved")])
def test_compiled_reproduces_the_python_path(setup, monkeypatch, experiment, controller):
    """Every column of every log (commands, sensor readings, true state, diagnostics)
    identical: the same kernels in the same order, only the loop around them moved."""
    compiled = run_experiment(experiment, setup, controller)
    with monkeypatch.context() as m:
        m.setattr(contraction_module, "VirtualMuscleController", PythonVirtualMuscle)
        python = run_experiment(experiment, setup, controller)
    _assert_same_logs(compiled.logs, python.logs)
    assert compiled.to_dict()["controller"] == controller


def _controller(setup: ExperimentSetup, config: str, n: int, **kw) -> VirtualMuscleController:
    vm = VirtualMuscle(setup.muscle_model, force_scale=0.05)
    act = np.clip(np.linspace(0.05, 0.9, n), 0.0, 1.0)
    imp = config == "improved"
    return VirtualMuscleController(
        vm, act, model=setup.identified_model(config),
        gains=IMPROVED_GAINS if imp else PAPER_GAINS, dt=setup.dt, observer=imp,
        feedforward=imp, safety=setup.safety(), estimator=EstimatorSettings(), name=config,
        **kw)


@pytest.mark.parametrize("told", [False, True])
def test_python_step_matches_the_compiled_loop(setup, told):
    """The controller's own Python ``reset``/``step`` (what a hardware loop calls; the
    first sample goes through ``prepare``) gives the engine's compiled run bit for bit,
    with the end observer (end not told) and with a told end position."""
    n = 601
    kw = ({"end_position": np.zeros(n)} if told
          else {"end_observer": EndObserverSettings()})
    plant = setup.plant(FixedEnd())
    a = simulate(plant, _controller(setup, "improved", n, **kw), 0.6, initial_tension=2.0,
                 seed=3)
    b = simulate(plant, _controller(setup, "improved", n, **kw), 0.6, initial_tension=2.0,
                 seed=3, compiled=False)
    _assert_same_logs([a], [b])
    c = _controller(setup, "improved", n, **kw)
    assert isinstance(c, CompiledController)
    assert engine.compiled_loop(c.kernel, c.reset_kernel) is engine._vm_loop
    # numba keeps it in its on-disk cache (a loop holding the kernels' Python objects as
    # "dynamic globals" would be compiled again in every process)
    assert engine._vm_loop.overloads
    assert not any(cr.library.has_dynamic_globals
                   for cr in engine._vm_loop.overloads.values())


def test_table_holds_the_last_values(setup):
    """Activation and told end position of different lengths: each holds its last value
    (the clamped tick of the Python path)."""
    c = _controller(setup, "paper", 5, end_position=np.arange(8) * 1e-3)
    assert c.table.shape == (8, 2)
    assert np.all(c.table[5:, 0] == c.table[4, 0])
    assert np.array_equal(c.table[:, 1], np.arange(8) * 1e-3)
    assert c.output_names == c.diagnostic_names
    assert c.output_names[-5:] == ("length_est", "velocity_est", "activation", "hill_active",
                                   "hill_passive")
