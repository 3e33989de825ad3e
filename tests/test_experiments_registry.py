"""The experiment registry (nseca.sim.experiments.registry): one declaration per experiment,
read by run_experiment, the comparison table, the command line and the report."""

from __future__ import annotations

import importlib
import pkgutil

import pytest

import nseca.sim.experiments as experiments
from nseca.errors import ParameterError
from nseca.sim.experiments import EXPERIMENTS, REGISTRY, run_experiment
from nseca.sim.experiments.identification import IdentificationCache
from nseca.sim.experiments.setup import ExperimentSetup
from nseca.sim.experiments.spec import Experiment, Metric, PaperRef, Row


def _declaring_modules():
    for info in pkgutil.iter_modules(experiments.__path__):
        mod = importlib.import_module(f"nseca.sim.experiments.{info.name}")
        if isinstance(getattr(mod, "EXPERIMENT", None), Experiment):
            yield mod


def test_every_declared_experiment_is_registered_once_in_the_papers_order():
    declared = {m.EXPERIMENT for m in _declaring_modules()}
    assert declared == set(REGISTRY) and len(REGISTRY) == len(declared) == 9
    assert EXPERIMENTS == REGISTRY.names == (
        "limits", "friction", "step", "sine", "bode", "passive", "contraction", "isometric",
        "quick-release")


def test_declarations_are_complete():
    for e in REGISTRY:
        assert e.title and e.paper.ref.startswith("§") and e.metrics, e.name
        assert all(m.meaning for m in e.metrics), e.name
        for r in e.rows:
            # "" and "%": the step's ratio to its bound and its relative errors
            assert e.metric(r.metric).unit in ("N", "s", "Hz", "dB", "m/s", "N/s", "", "%"), r
        assert REGISTRY[e.name] is e


def test_a_declaration_is_checked():
    with pytest.raises(KeyError, match="declares no metric"):
        Experiment("x", "X", lambda s: None, object, PaperRef("§1", figure="Fig. 1"),
                   (Metric("a", "N", "a"),), rows=(Row("b"),))
    with pytest.raises(ValueError, match="figure or what it answers"):
        PaperRef("§1")


def test_unknown_experiment():
    with pytest.raises(ParameterError, match="one of limits, friction"):
        run_experiment("nope")
    with pytest.raises(TypeError, match="not the result"):
        REGISTRY.for_result(object())


def test_run_experiment_reads_the_registry():
    r = run_experiment("limits", ExperimentSetup(), "improved")  # one run: no controller
    assert REGISTRY.for_result(r) is REGISTRY["limits"]
    assert list(r.metrics) == list(REGISTRY["limits"].metric_names)


def test_the_report_has_a_figure_and_a_stage_for_every_experiment():
    from nseca.report.experiment_figures import FIGURES
    from nseca.report.stages import STAGES

    assert set(FIGURES) == set(REGISTRY)
    stages = {s.name: s for s in STAGES}
    assert [s.name for s in STAGES] == ["muscle", "design", "calibration", "datasheet",
                                        *REGISTRY.names,
                                        "ensemble"]
    for e in REGISTRY:
        assert (stages[e.name].title, stages[e.name].paper_ref) == (e.title, e.paper.ref)


def test_the_command_line_takes_the_registered_names(capsys):
    from nseca.cli import build_parser
    from nseca.cli.experiment_cmd import NAMES

    assert (*REGISTRY.names, "table") == NAMES
    with pytest.raises(SystemExit):
        build_parser().parse_args(["experiment", "--help"])
    out = capsys.readouterr().out
    for e in REGISTRY:
        assert e.title in out and e.paper.ref in out


class _Setup:
    """A stand-in setup: the identification is replaced below, only the key matters."""

    def __init__(self, key: str) -> None:
        self.key = key


def test_identification_cache_computes_once_per_setup_key_and_repeats(monkeypatch):
    from types import SimpleNamespace

    from nseca.sim.experiments import identification

    calls = []

    def fake(setup, repeats, sliding=None):
        calls.append((setup.key, repeats, sliding))
        return SimpleNamespace(sliding=f"ramps of {setup.key}")

    monkeypatch.setattr(identification, "identify", fake)
    cache = IdentificationCache()
    a = cache.get(_Setup("k1"))
    assert cache.get(_Setup("k1")) is a  # another object with the same key: the same one
    b = cache.get(_Setup("k1"), 3)
    assert b is not a and cache.get(_Setup("k2")) is not a
    # a second staircase of a plant reuses its sliding ramps
    assert calls == [("k1", 10, None), ("k1", 3, "ramps of k1"), ("k2", 10, None)]
    assert cache.sliding(_Setup("k2")) == "ramps of k2"  # from the full one: no new run
    assert tuple(cache) == (("k1", 10), ("k1", 3), ("k2", 10)) and ("k1", 3) in cache
    cache.clear()
    assert len(cache) == 0
