"""Output files written whole or not at all.

Every file the twin writes is first written to a temporary file in its own
folder (same suffix, so writers that choose a format by it still do), then
renamed over the target with ``os.replace``: an error, a full disk, a
``ulimit -f`` or a signal leaves the old file (or none), never half of one,
and no temporary file behind. The target itself is never opened, so a FIFO
or a device standing there cannot block the write.
"""

from __future__ import annotations

import contextlib
import os
import pathlib
import shutil
import tempfile
from collections.abc import Iterator

from . import interrupt

__all__ = ["atomic_output", "atomic_text", "moved_into"]


def _mode(path: pathlib.Path) -> int:
    """The permission bits a plain ``open(path, "w")`` would give (mkstemp's are 0600)."""
    try:
        return path.stat().st_mode & 0o7777
    except OSError:
        umask = os.umask(0)
        os.umask(umask)
        return 0o666 & ~umask


@contextlib.contextmanager
def atomic_output(path: str | os.PathLike[str]) -> Iterator[pathlib.Path]:
    """Yields a temporary path beside ``path`` (its folder created if missing); renamed
    onto ``path`` when the block ends without an exception, removed otherwise.

    The block is shielded from the signal deadline (:func:`interrupt.shielded`):
    outputs of finished work are written out. ``OSError`` propagates.
    """
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=f".part{path.suffix}",
                                dir=path.parent)
    os.close(fd)
    temporary = pathlib.Path(name)
    with interrupt.shielded():
        try:
            yield temporary
            os.chmod(temporary, _mode(path))
            os.replace(temporary, path)
        except BaseException:
            temporary.unlink(missing_ok=True)
            raise


def atomic_text(path: str | os.PathLike[str], text: str) -> None:
    """Writes ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_output(path) as temporary:
        temporary.write_text(text, encoding="utf-8")


@contextlib.contextmanager
def moved_into(folder: str | os.PathLike[str]) -> Iterator[pathlib.Path]:
    """Yields a temporary folder beside ``folder``; when the block ends without an
    exception, each file written there is renamed into ``folder`` (created if
    missing). The temporary folder is removed in every case."""
    folder = pathlib.Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    staging = pathlib.Path(tempfile.mkdtemp(prefix=f".{folder.name}.", suffix=".part",
                                            dir=folder.parent))
    with interrupt.shielded():
        try:
            yield staging
            for item in sorted(staging.iterdir()):
                os.chmod(item, _mode(folder / item.name))
                os.replace(item, folder / item.name)
        finally:
            shutil.rmtree(staging, ignore_errors=True)
