"""Run one bad-input case in a forked child under a memory and time limit, and classify how it ended.

Outcomes: ``error`` (a GaitError whose sentence names the file), ``valid`` (the
reader returned a Trial that passes :func:`trial_is_sane`), ``crash`` (any other
exception, or a GaitError that does not name the file), ``runaway`` (the child
passed the memory or time limit or died by a signal).
"""
from __future__ import annotations

import os
import pickle
import resource
import signal
from pathlib import Path

import numpy as np

MEMORY_HEADROOM = 300 * 1024 * 1024
"""Address space a case may add to the forked child's (bytes): issue 16's 300 MB."""
BIG_MEMORY = 1200 * 1024 * 1024
"""Second, larger limit that tells an impossible allocation (fails at any limit) from a growing one."""
TIME_LIMIT_S = 10
"""CPU seconds a case may use (the shared CI machine is slow; a runaway takes minutes)."""


def _address_space() -> int:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmSize:"):
                return int(line.split()[1]) * 1024
    return 0


def trial_is_sane(trial) -> str:
    """'' when a Trial read from a file is physically plausible, else what is wrong with it."""
    if trial.n_frames < 1:
        return "no frames"
    for name, xyz in trial.markers.items():
        finite = xyz[np.isfinite(xyz)]
        if finite.size and np.abs(finite).max() > 100.0:  # metres: no lab is 100 m across
            return f"marker {name} at {np.abs(finite).max():.3g} m"
    return ""


def run_case(fn, path: Path, *, memory: int = MEMORY_HEADROOM, seconds: int = TIME_LIMIT_S,
             names: tuple[str, ...] = ()) -> tuple[str, str]:
    """Run ``fn(path)`` in a forked child; return ``(outcome, detail)``.

    A GaitError is a clear error when its sentence names ``path`` or one of ``names`` (files read with it).
    """
    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # child
        os.close(r)
        try:
            limit = _address_space() + memory
            resource.setrlimit(resource.RLIMIT_AS, (limit, limit))
            resource.setrlimit(resource.RLIMIT_CPU, (seconds, seconds + 1))
            outcome = _classify(fn, path, (path.name,) + tuple(names))
        except BaseException as exc:  # noqa: BLE001 - the child reports everything to the parent
            outcome = ("crash", f"{type(exc).__name__}: {exc}"[:300])
        with os.fdopen(w, "wb") as fh:
            fh.write(pickle.dumps(outcome))
        os._exit(0)
    os.close(w)
    with os.fdopen(r, "rb") as fh:
        data = fh.read()
    _, status = os.waitpid(pid, 0)
    if os.WIFSIGNALED(status):
        sig = signal.Signals(os.WTERMSIG(status))
        return ("runaway" if sig in (signal.SIGXCPU, signal.SIGKILL) else "crash"), f"killed by {sig.name}"
    if not data:
        return "crash", "the child exited without a result"
    outcome = pickle.loads(data)
    if outcome[0] == "runaway" and memory < BIG_MEMORY:
        # one allocation past the limit: an impossible size (fails at any limit) is a refusal, not a runaway
        again = run_case(fn, path, memory=BIG_MEMORY, seconds=seconds, names=names)
        if again[0] == "error":
            return again
    return outcome


def _classify(fn, path: Path, names: tuple[str, ...]) -> tuple[str, str]:
    from gaittool.errors import GaitError

    try:
        result = fn(path)
    except MemoryError:
        return "runaway", "MemoryError"
    except GaitError as exc:
        text = str(exc)
        if "more memory than" in text or "bad_alloc" in text:  # an allocation hit the memory limit
            return "runaway", text
        if not any(name in text for name in names):
            return "crash", f"error without the file name: {text}"
        return "error", text
    problem = trial_is_sane(result) if hasattr(result, "markers") else ""
    return ("silent", problem) if problem else ("valid", "")
