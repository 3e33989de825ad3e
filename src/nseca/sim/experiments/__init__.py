"""The paper's force experiments on the imperfect plant (issue 5), one module each:
``friction`` (Fig. 9–10), ``step`` (Fig. 11), ``sine`` (Fig. 12), ``passive`` (Fig. 13),
``bode`` and ``limits``; the shared setup (:mod:`.setup`), metrics (:mod:`.metrics`),
the comparison table (:mod:`.table`) and fault injection (:mod:`.faults`)."""

from __future__ import annotations

from typing import Any

EXPERIMENTS = ("limits", "friction", "step", "sine", "passive", "bode")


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
    raise ParameterError("experiment", name, f"one of {', '.join(EXPERIMENTS)}")
