"""Ensembles over plants drawn from the profile's tolerances (nseca.sim.ensemble, issue 13):
the statistics' definitions on constructed values, determinism across workers, each plant
identified on its own, the command line."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from nseca.cli import main
from nseca.errors import ParameterError
from nseca.io.jsonout import to_jsonable
from nseca.sim.ensemble import (
    ENSEMBLE_EXPERIMENTS,
    member_setup,
    run_ensemble,
    summarize,
)
from nseca.sim.experiments.setup import ExperimentSetup


def test_p95_is_the_nearest_rank_value_in_the_bad_direction():
    x = np.arange(1.0, 101.0)  # 1 … 100
    s = summarize(x, nominal=3.0, better="lower")
    assert s["p95"] == 95.0 and s["worst"] == 100.0 and s["median"] == 50.5
    assert s["nominal"] == 3.0 and s["unmeasured"] == 0
    h = summarize(x, nominal=3.0, better="higher")
    assert h["p95"] == 6.0 and h["worst"] == 1.0
    # 64 plants: the 61st smallest (3 plants worse than the p95)
    y = np.random.default_rng(1).permutation(64).astype(float)
    assert summarize(y, 0.0)["p95"] == 60.0
    assert np.sum(y > summarize(y, 0.0)["p95"]) == 3


def test_signed_errors_rank_by_magnitude():
    s = summarize([-5.0, 1.0, 2.0, -0.5], nominal=-0.2, better="zero")
    assert s["abs"] is True and s["worst"] == 5.0 and s["nominal"] == 0.2
    assert s["p95"] == 5.0 and s["median"] == 1.5


def test_an_unmeasured_plant_counts_as_the_worst():
    s = summarize([1.0, math.nan, 2.0], nominal=1.0)
    assert s["unmeasured"] == 1 and s["worst"] is None and s["p95"] is None
    assert s["median"] == 2.0  # the upper middle, never the mean with an infinity
    h = summarize([10.0, math.nan, 20.0], nominal=15.0, better="higher")
    assert h["worst"] is None and h["median"] == 10.0


def test_a_value_that_is_no_quality_has_a_range_not_a_worst():
    s = summarize([3.0, 1.0, 2.0], nominal=2.5, better="none")
    assert s["worst"] is None and s["min"] == 1.0 and s["max"] == 3.0 and s["p95"] == 3.0


def _json(d):
    from nseca.io.jsonout import to_jsonable

    return json.dumps(to_jsonable(d), sort_keys=True)


def test_summarize_rejects_no_values():
    with pytest.raises(ParameterError, match="values"):
        summarize([], 0.0)


def test_members_are_drawn_plants_with_their_own_noise():
    base = ExperimentSetup()
    a, b = member_setup(base, 11), member_setup(base, 12)
    assert a.plant_seed == 11 and b.plant_seed == 12 and a.seed != b.seed
    assert a.true_profile.motor.torque_constant != b.true_profile.motor.torque_constant
    nominal = member_setup(base, None)
    assert nominal.plant_seed is None and nominal.seed == base.seed
    assert nominal.true_profile == base.profile


@pytest.fixture(scope="module")
def small():
    """Two drawn plants of the step and the identification, in one and in two processes."""
    one = run_ensemble(("identification", "step"), n=2, controller="paper", seed=3,
                       workers=1, progress=False)
    two = run_ensemble(("identification", "step"), n=2, controller="paper", seed=3,
                       workers=2, progress=False)
    return one, two


def test_the_same_seed_gives_the_same_numbers_on_one_worker_or_two(small):
    one, two = small
    for name in ("identification", "step"):
        # as JSON: NaN (a step that never settles) is unequal to itself
        assert _json(one[name].to_dict(members=True)) == _json(two[name].to_dict(members=True))


def test_result_shape_and_per_plant_values(small):
    one, _ = small
    step = one["step"]
    d = step.to_dict()
    assert set(d) >= {"experiment", "controller", "n", "seed", "metrics", "bound"}
    assert d["n"] == 2 and d["seed"] == 3 and d["controller"] == "paper"
    for name in ("settling_over_bound", "overshoot_pct_of_step", "steady_state_error_pct"):
        s = d["metrics"][name]
        assert set(s) >= {"nominal", "median", "p95", "worst"}
    # the statistics are those of the per-plant values
    v = step.values("overshoot_n")
    assert d["metrics"]["overshoot_n"]["worst"] == pytest.approx(float(np.max(v)))
    # each plant's bound is its own: the drawn plants differ from the nominal
    bounds = [m["bound"]["min_step_time_s"] for m in step.members]
    assert bounds[0] != bounds[1]
    # settling over bound is each plant's settling time over that plant's bound
    for m in step.members:
        ratio = m["metrics"]["settling_time_s"] / m["bound"]["min_step_time_s"]
        assert m["metrics"]["settling_over_bound"] == pytest.approx(ratio, rel=1e-12,
                                                                   nan_ok=True)
    assert len(step.plant_seeds) == 2 and step.plant_seeds[0] != step.plant_seeds[1]
    ident = one["identification"].to_dict()["metrics"]
    assert ident["loading_rmse_n"]["median"] >= 0


def test_each_plant_gets_its_own_identification_not_its_drawn_values():
    s = member_setup(ExperimentSetup(), 5)
    model = s.identified_model("improved")
    true_kt = s.true_profile.motor.torque_constant
    nominal_kt = s.profile.motor.torque_constant
    # identified on the rig: near the true value, but neither it nor the nominal exactly
    assert model.torque_constant != true_kt and model.torque_constant != nominal_kt
    assert abs(model.torque_constant - true_kt) < abs(nominal_kt - true_kt) + 0.02 * true_kt


def test_bad_input_names_the_field():
    with pytest.raises(ParameterError, match="experiment"):
        run_ensemble("nonsense", n=2)
    with pytest.raises(ParameterError, match=r"\bn\b"):
        run_ensemble("step", n=0)
    with pytest.raises(ParameterError, match="controller"):
        run_ensemble("step", n=1, controller="pid")
    assert "limits" not in ENSEMBLE_EXPERIMENTS  # not a controlled experiment


def test_cli_json(capsys):
    assert main(["ensemble", "step", "--n", "1", "--controller", "paper", "--json",
                 "--workers", "1"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["experiment"] == "step" and d["n"] == 1
    assert d["metrics"]["settling_time_s"]["unit"] == "s"
    assert d["bound"]["min_step_time_s"]["unit"] == "s"


def test_cli_rejects_bad_n(capsys):
    assert main(["ensemble", "step", "--n", "0"]) == 2
    assert "--n" in capsys.readouterr().err


def test_the_improved_plan_runs_at_the_identified_motors_no_load_speed():
    # ω₀ = (V − R·τ_c/k_t)/(k_t + R·b/k_t) with the rig-identified k_t and motor friction:
    # a plan at the nominal motor's speed would ask a strong-k_t motor for more than its
    # voltage allows
    s = member_setup(ExperimentSetup(), 5)
    model = s.identified_model("improved")
    prof = s.profile.replace(**{"motor.torque_constant": model.torque_constant,
                                "motor.coulomb_friction": model.motor_coulomb,
                                "motor.viscous_friction": model.motor_viscous})
    assert model.max_motor_speed == pytest.approx(prof.no_load_speed, rel=1e-12)
    true_speed = s.true_profile.no_load_speed
    assert abs(model.max_motor_speed - true_speed) < 0.25 * abs(
        s.profile.no_load_speed - true_speed) + 0.01 * true_speed
    # the paper controller plans nothing: its model keeps the nominal values
    assert s.identified_model("paper").max_motor_speed == s.profile.no_load_speed


def test_a_member_forgets_its_plants_identifications():
    from nseca.sim.ensemble import Plan, run_member
    from nseca.sim.experiments.identification import IDENTIFICATIONS

    plan = Plan(("identification",), "paper", ExperimentSetup())
    before = len(IDENTIFICATIONS)
    run_member(plan, 21)
    assert len(IDENTIFICATIONS) == before
    assert member_setup(ExperimentSetup(), 21).key not in {k for k, _ in IDENTIFICATIONS}


def test_a_goal_is_missed_when_its_p95_plant_was_unmeasured():
    from nseca.sim.goals import GOALS

    g = next(iter(GOALS.values()))
    assert g.met(None, unmeasured=4) is False and g.met(None) is None
    assert g.met(g.limit) is True and g.met(2 * g.limit + 1) is False


def test_faults_of_every_run_count():
    from nseca.sim.ensemble import _fault

    assert _fault({"fault": {"fault": "ok"}}) == "ok"
    assert _fault({"faults": [{"fault": "ok"}, {"fault": "slack_cable"}]}) == "slack_cable"
    assert _fault({}) == "ok"


def test_both_controllers_on_one_task_per_plant_identify_each_plant_once(monkeypatch):
    # run_ensembles runs every controller on a plant in one task: the same numbers as one
    # run_ensemble per controller, with one friction identification per plant (not two)
    import nseca.sim.experiments.identification as idm
    from nseca.sim.ensemble import run_ensembles

    calls: list[str] = []
    real = idm.identify

    def counting(setup, repeats=idm.REPEATS, sliding=None):
        calls.append(setup.key)
        return real(setup, repeats, sliding)

    monkeypatch.setattr(idm, "identify", counting)
    idm.IDENTIFICATIONS.clear()  # the nominal plant may be cached by an earlier test
    both = run_ensembles("step", n=2, controllers=("paper", "improved"), seed=3, workers=1,
                         progress=False)
    assert len(calls) == 3 and len(set(calls)) == 3  # the nominal plant and two drawn
    for c in ("paper", "improved"):
        alone = run_ensemble("step", n=2, controller=c, seed=3, workers=1, progress=False)
        assert json.dumps(both[c]["step"].to_dict(members=True), sort_keys=True) == \
            json.dumps(alone.to_dict(members=True), sort_keys=True)
    with pytest.raises(ParameterError, match="controllers"):
        run_ensembles("step", n=1, controllers=("paper", "paper"), workers=1)


def test_an_improved_plant_runs_only_the_sliding_ramps_and_gets_the_same_part(monkeypatch):
    # the improved controller's model needs the sliding ramps, not the paper's ten
    # staircases: an improved member never runs one, and the part it identifies alone is
    # the one a full identification (staircase first or not) holds, to the bit
    import nseca.sim.experiments.identification as idm
    from nseca.sim.ensemble import Plan, run_member

    stairs: list[int] = []
    real = idm.run_staircase

    def counting(setup, make_controller, repeats=idm.REPEATS, keep_logs=1):
        stairs.append(repeats)
        return real(setup, make_controller, repeats, keep_logs)

    monkeypatch.setattr(idm, "run_staircase", counting)
    out = run_member(Plan(("identification",), "improved", ExperimentSetup()), 31)
    assert stairs == []
    m = out["identification"]["metrics"]
    assert set(m) == {"sliding_loading_rmse_n", "sliding_unloading_rmse_n",
                      "pulley_damping_n_s_m"}
    setup = member_setup(ExperimentSetup(), 31)
    cache = idm.IdentificationCache()
    alone = cache.sliding(setup)
    assert alone.pulley_damping == m["pulley_damping_n_s_m"] > 0
    full = cache.get(setup, 3)  # reuses the part: one staircase run, no ramps again
    assert stairs == [3] and len(cache) == 1
    fresh = idm.identify(setup, 3)

    def same(a, b) -> bool:
        return json.dumps(to_jsonable(a.to_dict()), sort_keys=True) == \
            json.dumps(to_jsonable(b.to_dict()), sort_keys=True)

    assert same(full.sliding, alone) and same(fresh, full)
    assert same(cache.sliding(setup), alone)
    cache.discard(setup.key)
    assert len(cache) == 0
    with pytest.raises(ParameterError, match="staircase"):
        alone.model_friction("paper")
