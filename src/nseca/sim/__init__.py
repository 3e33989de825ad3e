"""nseca.sim layer (docs/architecture.md, "nseca.sim"): running a controller against a
plant — the fixed-step engine (:func:`simulate`), run logs (:class:`RunLog`), the solve_ivp
reference and batch (Monte Carlo) runs."""

from nseca.sim.engine import simulate
from nseca.sim.runlog import RunLog

__all__ = ["RunLog", "simulate"]
