"""nseca — design, simulate and control nonlinear series elastic cable actuators (NSECA)
that emulate Hill-type muscles.

Layers (see docs/architecture.md, "Layers"): ``muscle`` and ``mechanism`` → ``design``;
``actuator`` (plant) and ``control`` (controllers) meet only through :mod:`nseca.interface`;
``sim`` runs them together; ``identify``, ``io`` and ``report`` sit beside.

Importing nseca points numba's on-disk cache at a folder keyed by a hash of the whole
package, before any submodule imports numba (:mod:`nseca._numba_cache`;
docs/architecture.md, "Compiled kernels"); numba itself is not imported here.
"""

__version__ = "0.1.0"

from nseca import _numba_cache  # imports no numba

try:
    #: The folder numba caches nseca's compiled kernels in (None: numba's default).
    numba_cache_dir: str | None = _numba_cache.configure(__version__, __path__[0])
except OSError:  # the package's files cannot be read (an unusual install): numba's default
    numba_cache_dir = None
