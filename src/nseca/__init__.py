"""nseca — design, simulate and control nonlinear series elastic cable actuators (NSECA)
that emulate Hill-type muscles.

Layers (see docs/architecture.md, "Layers"): ``muscle`` and ``mechanism`` → ``design``;
``actuator`` (plant) and ``control`` (controllers) meet only through :mod:`nseca.interface`;
``sim`` runs them together; ``identify``, ``io`` and ``report`` sit beside.
"""

__version__ = "0.1.0"
