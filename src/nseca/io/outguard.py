"""Never lose a user's file: which output paths nseca may write, and one writer at a time.

Rules (checked by :func:`check_output` before any work starts):

* a path that does not exist may be written;
* an existing **folder** may be replaced or written into only when nseca made it — it
  holds the marker file :data:`MARKER` — or when the user says ``--force``;
* an existing **file** may be replaced only when nseca wrote it — its first bytes carry
  one of nseca's signatures (:func:`is_nseca_file`) — or with ``--force``;
* a folder is never replaced by a file nor a file by a folder, even with ``--force``;
* the current directory, its parents, the home directory, its parents and ``/`` are
  never an output, whatever ``--force`` says.

:func:`output_lock` holds an exclusive lock on an output path for a run, so that a second
run on the same path is refused instead of silently replacing the first one's result.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import os
from collections.abc import Iterator
from pathlib import Path
from typing import Literal

from nseca.errors import NsecaError, ParameterError

#: The file nseca puts in every output folder it creates.
MARKER = ".nseca-output"

#: What a file nseca wrote starts with (text outputs: design, profile, run log, activation
#: CSV/.sto, JSON written through :func:`nseca_json_header`), or holds near its start (PNG
#: ``Software`` text chunk written by :func:`png_metadata`).
SIGNATURES: tuple[bytes, ...] = (b"# nseca", b"nseca ", b'{\n  "nseca_version"',
                                 b"Software\x00nseca")

#: How many leading bytes :func:`is_nseca_file` reads.
_HEAD = 4096

Kind = Literal["dir", "file"]


class OutputLockedError(NsecaError):
    """Another nseca run is writing the same output path."""


def png_metadata() -> dict[str, str]:
    """Matplotlib ``savefig`` metadata that marks a PNG as nseca's."""
    from nseca import __version__

    return {"Software": f"nseca {__version__}"}


def protected_dirs() -> set[Path]:
    """The folders that are never an output: cwd and its parents, home and its parents."""
    out: set[Path] = set()
    for base in (Path.cwd(), Path.home()):
        base = base.resolve()
        out.add(base)
        out.update(base.parents)
    out.add(Path("/"))
    return out


def is_nseca_dir(path: str | os.PathLike[str]) -> bool:
    """``path`` is a folder holding nseca's :data:`MARKER` file (or, for reports written
    before the marker existed, an nseca ``summary.json``)."""
    p = Path(path)
    return (p / MARKER).is_file() or is_nseca_file(p / "summary.json")


def is_nseca_file(path: str | os.PathLike[str]) -> bool:
    """``path`` is a regular file whose first bytes carry one of nseca's :data:`SIGNATURES`."""
    p = Path(path)
    if not p.is_file():
        return False
    try:
        with open(p, "rb") as fh:
            head = fh.read(_HEAD)
    except OSError:
        return False
    if head.startswith(b"\x89PNG"):
        return SIGNATURES[-1] in head
    return any(head.startswith(sig) for sig in SIGNATURES[:-1])


def mark_dir(path: str | os.PathLike[str]) -> None:
    """Put nseca's :data:`MARKER` into folder ``path`` (idempotent)."""
    marker = Path(path) / MARKER
    if not marker.exists():
        marker.write_text("This folder was written by nseca; nseca may replace it.\n",
                          encoding="utf-8")


def check_output(path: str | os.PathLike[str], *, flag: str, kind: Kind,
                 force: bool = False) -> Path:
    """Refuse ``path`` as an output unless the rules of this module allow it; return it.

    ``flag`` names the option as the user wrote it (``--out``, ``--plot``); ``kind`` is
    ``"dir"`` for an output folder, ``"file"`` for an output file. Raises
    :class:`~nseca.errors.ParameterError` naming the flag, the path and what is allowed.
    """
    p = Path(path).expanduser()
    what = "folder" if kind == "dir" else "file"
    if str(path).strip() == "":
        raise ParameterError(flag, str(path), f"a {what} path")
    resolved = p.resolve()
    if resolved in protected_dirs():
        raise ParameterError(
            flag, str(path), f"a new {what} or one nseca wrote; the current directory, its "
            "parents, the home directory and / are never an output (not even with --force)")
    parent = resolved.parent
    if parent.exists() and not parent.is_dir():
        raise ParameterError(flag, str(path), f"a {what} path whose parent {parent} is a "
                             "folder (it is a file)")
    if not p.exists() and not p.is_symlink():
        return p
    if kind == "dir":
        if not p.is_dir():
            raise ParameterError(flag, str(path), "a folder (it is an existing file, which "
                                 "nseca never replaces with a folder)")
        if force or is_nseca_dir(p):
            return p
        raise ParameterError(flag, str(path), f"a new folder or one nseca wrote (it exists "
                             f"and has no {MARKER}); choose another path or pass --force "
                             "to replace it")
    if p.is_dir():
        raise ParameterError(flag, str(path), "a file path (it is an existing folder)")
    if force or is_nseca_file(p):
        return p
    raise ParameterError(flag, str(path), "a new file or one nseca wrote (it exists and "
                         "nseca did not write it); choose another path or pass --force to "
                         "replace it")


def _lock_path(target: Path) -> Path:
    target = target.expanduser().resolve()
    return target.parent / f".{target.name}.nseca-lock"


@contextlib.contextmanager
def output_lock(path: str | os.PathLike[str], *, flag: str = "--out") -> Iterator[None]:
    """Hold an exclusive lock on output ``path`` for the duration of the block.

    The lock is an ``flock`` on a hidden file beside ``path``; a second holder is refused
    at once with :class:`OutputLockedError` naming the path and the first holder's pid. The
    lock file is removed on release (and re-checked after locking, so a holder that raced
    with a release never locks a removed file).
    """
    target = Path(path)
    lock = _lock_path(target)
    lock.parent.mkdir(parents=True, exist_ok=True)
    while True:
        fd = os.open(lock, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            holder = ""
            with contextlib.suppress(OSError, ValueError):
                holder = os.pread(fd, 32, 0).decode().strip()
            os.close(fd)
            if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                raise
            who = f" (pid {holder})" if holder else ""
            raise OutputLockedError(f"{flag} {path}: another nseca run is writing it{who}; "
                                    "wait for it to finish or choose another path") from None
        try:  # the file we locked must still be the one at the lock path
            same = os.path.samestat(os.fstat(fd), os.stat(lock))
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)
    try:
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        yield
    finally:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(lock)
        os.close(fd)
