"""Atomic file writes: write a temp file in the target folder, fsync, rename.

A failed run never leaves a half-written output and never clobbers a good one.
An OSError of the disk (full, read-only, no permission, name too long) becomes
:class:`~gaittool.errors.OutputError` (exit 3) naming the file.
"""
from __future__ import annotations

import contextlib
import errno
import functools
import os
import shutil
import tempfile
from pathlib import Path
from typing import IO, Iterator

from gaittool.errors import OutputError

@functools.cache
def file_mode() -> int:
    """0666 & ~umask: the usual mode of a new file (mkstemp's files are the owner's only). The umask is
    read once, when the first output is written (os.umask can only be read by setting it)."""
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask

_FIXES = {errno.ENOSPC: "free some disk space and run again", errno.EDQUOT: "free some disk space and run again",
          errno.EACCES: "make the folder writable or choose another output folder",
          errno.EPERM: "make the folder writable or choose another output folder",
          errno.EROFS: "choose an output folder on a writable disk",
          errno.ENAMETOOLONG: "use a shorter file or folder name"}


def output_error(path: str | os.PathLike, exc: OSError) -> OutputError:
    """The OutputError (exit 3) for an OSError raised while writing ``path``."""
    reason = exc.strerror or type(exc).__name__
    return OutputError(path, f"cannot be written ({reason})",
                       _FIXES.get(exc.errno, "check the output folder, its permissions and the free disk space"))


@contextlib.contextmanager
def output_errors(path: str | os.PathLike) -> Iterator[None]:
    """Turn a disk OSError (full, read-only, denied, name too long) inside the block into an OutputError for ``path``."""
    try:
        yield
    except OutputError:
        raise
    except OSError as exc:
        if exc.errno in _FIXES or isinstance(exc, PermissionError):
            raise output_error(path, exc) from None
        raise


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike, mode: str = "w", encoding: str | None = "utf-8") -> Iterator[IO]:
    """Open a temporary sibling of ``path`` for writing; rename it over ``path`` on success.

    On any exception the temporary file is removed and ``path`` is untouched.
    ``mode`` is ``"w"`` (text) or ``"wb"`` (binary).
    """
    path = Path(path)
    with output_errors(path):
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        os.chmod(tmp, file_mode())
        try:
            with os.fdopen(fd, mode, encoding=None if "b" in mode else encoding) as fh:
                yield fh
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, path)
        except BaseException:
            with contextlib.suppress(FileNotFoundError):
                os.unlink(tmp)
            raise


def atomic_write_text(path: str | os.PathLike, text: str) -> None:
    """Write ``text`` to ``path`` atomically (UTF-8)."""
    with atomic_write(path, "w") as fh:
        fh.write(text)


def atomic_write_bytes(path: str | os.PathLike, data: bytes) -> None:
    """Write ``data`` to ``path`` atomically."""
    with atomic_write(path, "wb") as fh:
        fh.write(data)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path next to ``path`` for libraries that write by file name
    (ezc3d, matplotlib, reportlab); it is renamed over ``path`` on success.
    """
    path = Path(path)
    with output_errors(path):
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=suffix or path.suffix, dir=path.parent)
        os.close(fd)
        os.chmod(tmp, file_mode())
        tmp_path = Path(tmp)
        try:
            yield tmp_path
            with open(tmp_path, "rb+") as fh:
                os.fsync(fh.fileno())
            os.replace(tmp_path, path)
        except BaseException:
            with contextlib.suppress(FileNotFoundError):
                tmp_path.unlink()
            raise


def atomic_write_files(files: list[tuple]) -> None:
    """Write several files as one: each to a temporary sibling (fsync), then all renamed into place.

    Each entry is ``(target, data)`` or ``(target, data, digest)``: ``data`` is bytes, an iterable of
    str (UTF-8) or bytes parts written as they come (a large file never sits whole in memory), or a
    callable returning either, called once the files before it are written (so that a sidecar can
    carry the hash of the file before it); ``digest`` (a ``hashlib`` object) is fed every byte written.
    If any write or rename fails, every previous file is put back and the new ones removed, so a
    failure never leaves some files new and some old (the .mox and its sidecar belong together).
    """
    temps: list[tuple[Path, Path]] = []
    try:
        for target, data, *digest in files:
            temps.append((_temp_copy(Path(target), data() if callable(data) else data, *digest), Path(target)))
    except BaseException:
        for tmp, _ in temps:
            tmp.unlink(missing_ok=True)
        raise
    _replace_all(temps)
    for folder in dict.fromkeys(target.parent for _, target in temps):
        with contextlib.suppress(OSError):   # make the renames durable where the platform allows it
            fd = os.open(folder, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)


def _temp_copy(target: Path, data, digest=None) -> Path:
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    os.chmod(tmp, file_mode())
    try:
        with os.fdopen(fd, "wb") as fh:
            for part in [data] if isinstance(data, (bytes, bytearray)) else data:
                chunk = part.encode("utf-8") if isinstance(part, str) else part
                fh.write(chunk)
                if digest is not None:
                    digest.update(chunk)
            fh.flush()
            os.fsync(fh.fileno())
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    return Path(tmp)


def _backup(target: Path) -> Path | None:
    """A second name for the target's present contents, or None when it has none.

    A hard link: the target itself stays in place, so a reader or a concurrent run never finds it
    missing (moving it aside raced with a second solve of the same session: the other run's rename
    found no file). Where the file system has no hard links, a copy."""
    fd, name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".old", dir=target.parent)
    os.close(fd)
    bak = Path(name)
    bak.unlink()
    try:
        os.link(target, bak)
    except FileNotFoundError:
        return None
    except OSError:
        try:
            shutil.copy2(target, bak)
        except FileNotFoundError:
            return None
    return bak


def _replace_all(pairs: list[tuple[Path, Path]]) -> None:
    """Rename each (temp, target) into place; on any failure restore every previous target."""
    backups: list[tuple[Path, Path]] = []
    placed: list[Path] = []
    try:
        for _, target in pairs:
            bak = _backup(target)
            if bak is not None:
                backups.append((bak, target))
        for tmp, target in pairs:
            os.replace(tmp, target)
            placed.append(target)
    except BaseException:
        restored = {target for _, target in backups}
        for target in placed:
            if target not in restored:
                with contextlib.suppress(FileNotFoundError):
                    target.unlink()
        for bak, target in backups:
            if target in placed:
                os.replace(bak, target)
            else:               # still the old file: its link is the same file (a rename onto it is a no-op)
                bak.unlink(missing_ok=True)
        for tmp, _ in pairs:
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
        raise
    for bak, _ in backups:
        with contextlib.suppress(FileNotFoundError):
            bak.unlink()
