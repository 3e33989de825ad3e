"""Write files whole or not at all.

Every output file nseca writes goes through :func:`atomic_write` (or
:func:`atomic_directory`): the content is written to a temporary file beside the target
and moved into place with :func:`os.replace`, so an error or an interruption never
leaves a half-written file.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO


def _default_mode() -> int:
    """Permission bits a plainly created file would get (0o666 less the umask)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike[str], mode: str = "w", **kwargs) -> Iterator[IO]:
    """Open a temporary file for writing; on success it replaces ``path`` atomically.

    ``mode`` is ``"w"`` (text, UTF-8 by default) or ``"wb"``. On any exception the
    temporary file is removed and ``path`` is left untouched.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_write mode must be 'w' or 'wb', not {mode!r}")
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    if mode == "w":
        kwargs.setdefault("encoding", "utf-8")
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    try:
        with os.fdopen(fd, mode, **kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, _default_mode())
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


class StagedDirectory:
    """A directory built in a temporary place beside its target, then moved into place.

    ``path`` is the temporary directory to fill. :meth:`commit` moves it to the target
    (replacing an existing one whole, only once the new one is complete) or to another
    destination; :meth:`discard` removes it. With ``marker`` the folder carries nseca's
    output marker (:data:`nseca.io.outguard.MARKER`), so a later run may replace it.
    """

    def __init__(self, target: str | os.PathLike[str], *, marker: bool = True):
        self.target = Path(target)
        self.target.parent.mkdir(parents=True, exist_ok=True)
        self.path = Path(tempfile.mkdtemp(prefix=f".{self.target.name}.", dir=self.target.parent))
        if marker:
            from nseca.io.outguard import mark_dir

            mark_dir(self.path)

    def commit(self, dest: str | os.PathLike[str] | None = None) -> Path:
        """Move the finished directory to ``dest`` (default: the target); returns it."""
        final = self.target if dest is None else Path(dest)
        os.chmod(self.path, 0o777 & ~(0o666 ^ _default_mode()))
        if final.exists():
            old = Path(tempfile.mkdtemp(prefix=f".{final.name}.old.", dir=final.parent))
            os.replace(final, old / final.name)
            os.replace(self.path, final)
            shutil.rmtree(old, ignore_errors=True)
        else:
            os.replace(self.path, final)
        return final

    def discard(self) -> None:
        """Remove the temporary directory and everything in it."""
        shutil.rmtree(self.path, ignore_errors=True)


def beside(target: str | os.PathLike[str], tag: str) -> Path:
    """A new sibling path of ``target``: ``NAME.TAG-YYYYmmdd-HHMMSS`` (``-N`` if taken)."""
    import time

    target = Path(target)
    stem = f"{target.name}.{tag}-{time.strftime('%Y%m%d-%H%M%S')}"
    cand, n = target.parent / stem, 1
    while cand.exists():
        n += 1
        cand = target.parent / f"{stem}-{n}"
    return cand


@contextlib.contextmanager
def atomic_directory(path: str | os.PathLike[str], *, marker: bool = True) -> Iterator[Path]:
    """Build a directory in a temporary place; on success it replaces ``path`` whole.

    Yields the temporary directory to fill. An existing ``path`` is replaced only once the
    new one is complete; on an exception the temporary directory is removed. Callers check
    first that ``path`` may be replaced (:func:`nseca.io.outguard.check_output`).
    """
    staged = StagedDirectory(path, marker=marker)
    try:
        yield staged.path
        staged.commit()
    except BaseException:
        staged.discard()
        raise


@contextlib.contextmanager
def output_directory(path: str | os.PathLike[str]) -> Iterator[Path]:
    """A folder to write several output files into, whole or not at all where possible.

    A new ``path`` is built in a temporary folder and appears only when the block
    succeeds (:func:`atomic_directory`); an existing one (an nseca output folder, checked
    by the caller) is written in place, each file atomically, and keeps its marker.
    """
    target = Path(path)
    if target.is_dir():
        from nseca.io.outguard import mark_dir

        mark_dir(target)
        yield target
        return
    with atomic_directory(target) as tmp:
        yield tmp
