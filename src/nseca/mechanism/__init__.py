"""nseca.mechanism layer (docs/architecture.md, "nseca.mechanism"): the triangular
pulley–spring mechanism (paper §3.2, Eq. 9–16) and the load-dependent pulley friction
(Eq. 19–21) with its fitted unloading branch."""

from nseca.mechanism.friction import PulleyFriction
from nseca.mechanism.triangular import DEFAULT_MECHANISM, TriangularSpringMechanism
from nseca.mechanism.unloading import UnloadingFriction

__all__ = ["DEFAULT_MECHANISM", "PulleyFriction", "TriangularSpringMechanism",
           "UnloadingFriction"]
