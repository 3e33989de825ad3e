"""The paper's force experiments on the imperfect plant (issue 5), one module each:
``friction`` (Fig. 9–10), ``step`` (Fig. 11), ``sine`` (Fig. 12), ``passive`` (Fig. 13),
``bode`` and ``limits``; the virtual-muscle experiments ``contraction`` (Fig. 14–15),
``isometric`` and ``quick-release`` (§6's future work); the shared setup (:mod:`.setup`),
metrics (:mod:`.metrics`), the comparison table (:mod:`.table`) and fault injection
(:mod:`.faults`)."""

from __future__ import annotations

from typing import Any

EXPERIMENTS = ("limits", "friction", "step", "sine", "passive", "bode", "contraction", "isometric",
               "quick-release")


def run_experiment(name: str, setup: Any = None, controller: str = "paper", **kw: Any) -> Any:
    """Run experiment ``name`` (one of :data:`EXPERIMENTS`) and return its result."""
    from nseca.errors import ParameterError

    if name == "limits":
        from nseca.sim.experiments.limits import run_limits
        return run_limits(setup)
    if name == "friction":
        from nseca.sim.experiments.friction import run_friction
        return run_friction(setup, controller, **kw)
    if name == "step":
        from nseca.sim.experiments.step import run_step
        return run_step(setup, controller, **kw)
    if name == "sine":
        from nseca.sim.experiments.sine import run_sine
        return run_sine(setup, controller, **kw)
    if name == "passive":
        from nseca.sim.experiments.passive import run_passive
        return run_passive(setup, **kw)
    if name == "bode":
        from nseca.sim.experiments.bode import run_bode
        return run_bode(setup, controller, **kw)
    if name == "contraction":
        from nseca.sim.experiments.contraction import run_contraction
        return run_contraction(setup, controller, **kw)
    if name == "isometric":
        from nseca.sim.experiments.isometric import run_isometric
        return run_isometric(setup, controller, **kw)
    if name == "quick-release":
        from nseca.sim.experiments.quick_release import run_quick_release
        return run_quick_release(setup, controller, **kw)
    raise ParameterError("experiment", name, f"one of {', '.join(EXPERIMENTS)}")
