"""Where numba keeps nseca's compiled kernels: a folder keyed by a hash of the whole
package (docs/architecture.md, "Compiled kernels").

numba's on-disk cache (``cache=True``) checks only the source of the decorated
function's own file. A kernel that reads a constant from another module, or calls a
kernel of another module, is compiled with that constant or callee frozen in; change the
other module and numba still loads the old machine code. So nseca points numba's cache at
``<root>/<version>-<hash16>``, ``hash16`` the first 16 hex digits of a sha256 over every
``*.py`` of the installed package (sorted relative paths and bytes): any change to any
module gives a new, empty folder, and every kernel is compiled afresh once.

``<root>`` is, in order: ``$NSECA_CACHE_DIR``; ``$NUMBA_CACHE_DIR/nseca`` if the user set
numba's own cache folder (nseca's key goes under it); ``$XDG_CACHE_HOME/nseca/numba``;
``~/.cache/nseca/numba``. nseca sets ``NUMBA_CACHE_DIR`` in the environment (and, if numba
is already imported, ``numba.config.CACHE_DIR``) — process-wide, so the cached functions
of other packages decorated after ``import nseca`` are kept there too — and remembers
that it did (``_NSECA_NUMBA_CACHE_DIR``, ``_NSECA_USER_NUMBA_CACHE_DIR``), so a worker
process that inherits the environment derives its folder from the user's settings, not
from its parent's folder. A folder numba cannot write is skipped by numba, which then
falls back to its usual places.

Folders of older hashes are left in place (a few MB each; nseca never deletes a cache
another checkout or a running process may be using): remove ``<root>`` to reclaim them.
numba itself is not imported here.
"""

from __future__ import annotations

import hashlib
import os
import sys

#: Environment variables nseca reads (the user's) and writes (its own markers).
ROOT_ENV = "NSECA_CACHE_DIR"
_MARK = "_NSECA_NUMBA_CACHE_DIR"
_USER = "_NSECA_USER_NUMBA_CACHE_DIR"


def source_hash(package_dir: str) -> str:
    """sha256 (hex) over the sorted relative paths and bytes of every ``*.py`` below
    ``package_dir`` (``__pycache__`` folders skipped)."""
    files: list[tuple[str, str]] = []
    stack = [package_dir]
    while stack:
        d = stack.pop()
        with os.scandir(d) as it:
            for e in it:
                if e.is_dir(follow_symlinks=False):
                    if e.name != "__pycache__":
                        stack.append(e.path)
                elif e.name.endswith(".py"):
                    rel = os.path.relpath(e.path, package_dir).replace(os.sep, "/")
                    files.append((rel, e.path))
    h = hashlib.sha256()
    for rel, path in sorted(files):
        with open(path, "rb") as f:
            data = f.read()
        h.update(rel.encode())
        h.update(b"\0")
        h.update(len(data).to_bytes(8, "little"))
        h.update(data)
    return h.hexdigest()


def cache_root(environ: dict[str, str] | None = None) -> str:
    """The folder under which the keyed cache folders live (module docstring);
    ``environ``: a mapping like :data:`os.environ` (the default)."""
    env = os.environ if environ is None else environ
    root = env.get(ROOT_ENV)
    if root:
        return os.path.abspath(os.path.expanduser(root))
    user = env.get("NUMBA_CACHE_DIR", "")
    if user and user == env.get(_MARK):  # nseca's own setting, inherited by a worker
        user = env.get(_USER, "")
    if user:
        return os.path.join(os.path.abspath(os.path.expanduser(user)), "nseca")
    xdg = env.get("XDG_CACHE_HOME", "")
    base = xdg if os.path.isabs(xdg) else os.path.join(os.path.expanduser("~"), ".cache")
    return os.path.join(base, "nseca", "numba")


def cache_dir(version: str, package_dir: str, environ: dict[str, str] | None = None
              ) -> str:
    """``<root>/<version>-<hash16>`` for the package in ``package_dir``."""
    return os.path.join(cache_root(environ), f"{version}-{source_hash(package_dir)[:16]}")


def configure(version: str, package_dir: str) -> str:
    """Point numba's cache at :func:`cache_dir` (environment, and numba's config if numba
    is already imported); returns the folder."""
    env = os.environ
    user = env.get("NUMBA_CACHE_DIR", "")
    if user and user == env.get(_MARK):
        user = env.get(_USER, "")
    path = cache_dir(version, package_dir)
    env[_USER] = user
    env[_MARK] = path
    env["NUMBA_CACHE_DIR"] = path
    numba = sys.modules.get("numba")
    if numba is not None:
        numba.config.CACHE_DIR = path
    return path
