"""User-facing errors and warnings.

One exception type, :class:`GaitError`, carries every failure a user can fix:
the file (or other thing) concerned, the problem, and the fix. The CLI alone
catches it, prints ``str(error)`` as one sentence and exits non-zero.
Subclasses exist only where a caller must tell cases apart (batch runs keep
going past :class:`InputError` and report :class:`SolveError`; :class:`OutputError`,
exit 3, is an output that cannot be written).
"""
from __future__ import annotations

from contextlib import contextmanager
from os import PathLike


class GaitError(Exception):
    """A failure the user can act on: ``GaitError(path, problem, fix)``.

    Parameters
    ----------
    path : str or PathLike or None
        The file, session or field the problem is in (None when there is none).
    problem : str
        What is wrong, as a clause ("has no POINT group").
    fix : str
        What to do about it, as a clause ("re-export it from the capture software").
    """

    exit_code = 1

    def __init__(self, path: str | PathLike | None, problem: str, fix: str = ""):
        self.path = None if path is None else str(path)
        self.problem = problem.strip().rstrip(".")
        self.fix = fix.strip().rstrip(".")
        super().__init__(str(self))

    def __str__(self) -> str:
        head = f"{self.path}: {self.problem}" if self.path else self.problem[:1].upper() + self.problem[1:]
        return f"{head}; {self.fix}." if self.fix else f"{head}."

    def __reduce__(self):  # keep picklable for batch worker processes
        return (type(self), (self.path, self.problem, self.fix))


@contextmanager
def naming(path: str | PathLike):
    """Give a :class:`GaitError` raised inside without a file the one it was raised for.

    Kernels see arrays, not files ("has none of the pelvis markers ..."); the caller that read the
    arrays knows which file they came from."""
    try:
        yield
    except GaitError as exc:
        if exc.path is not None:
            raise
        raise type(exc)(path, exc.problem, exc.fix) from exc


class InputError(GaitError):
    """The input data (file, session, config) is unreadable or inconsistent."""

    exit_code = 2


class SolveError(GaitError):
    """The input was read but a stage could not produce a result from it."""

    exit_code = 3


class OutputError(GaitError):
    """An output file or folder cannot be written (permissions, full disk, read-only file system)."""

    exit_code = 3


class GaitWarning(UserWarning):
    """A recoverable numerical or data-quality condition (recorded in provenance)."""
