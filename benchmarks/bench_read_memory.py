"""Peak RSS and time of reading a 1- and a 10-minute treadmill C3D (not a test).

The 1-minute file is ``sample_data/treadmill/treadmill.c3d`` (6000 frames at 100 Hz, 22 markers,
2 type-2 plates at 1000 Hz, 5.5 MB); the 10-minute file is the same trial repeated 10 times,
written with gaittool's writer into a temporary folder (60000 frames, 55 MB). Each read runs
in a fresh subprocess that first imports numpy, ezc3d and gaittool.io.c3d; the figures are
that process's peak resident set size (``VmHWM`` of ``/proc/self/status``, the whole process;
``ru_maxrss`` would carry over the parent's peak through fork and exec) and the read's wall time. The ``imports`` row is the same process without the read.

Rows: ``ezc3d.c3d`` (the whole-file ezc3d reading gaittool used before, data as Python
objects, then NumPy arrays) and ``read_c3d`` (gaittool's reader: ezc3d for the parameters
of a one-frame copy, the data section with NumPy).
With ``--report`` it also runs ``gaittool report`` on a session of the 10-minute file (next to
the sample's session.toml and static.c3d) and prints that whole process's peak RSS, measured as
``bench_memory.py`` does (about a minute, 1.1 GB).
Run: ``python benchmarks/bench_read_memory.py [--report]``.
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
ONE_MINUTE = REPO / "sample_data" / "treadmill" / "treadmill.c3d"

_CHILD = """
import sys, time
import numpy as np, ezc3d
from gaittool.io.c3d import read_c3d
how, path = sys.argv[1], sys.argv[2]
t0 = time.perf_counter()
if how == "imports":
    n = 0
elif how == "ezc3d":
    c = ezc3d.c3d(path)
    n = np.asarray(c["data"]["points"]).shape[2]
else:
    n = read_c3d(path).n_frames
dt = time.perf_counter() - t0
hwm = next(line for line in open("/proc/self/status") if line.startswith("VmHWM:"))
print(n, dt, int(hwm.split()[1]) / 1024)
"""


def ten_minutes(folder: Path) -> Path:
    """The 1-minute treadmill trial repeated 10 times (markers, plates, belt speeds), written as C3D."""
    from dataclasses import replace

    import numpy as np

    from gaittool.io.c3d import read_c3d, write_c3d

    t = read_c3d(ONE_MINUTE)
    tile = lambda a: np.concatenate([a] * 10)  # noqa: E731
    long = replace(t, markers={k: tile(v) for k, v in t.markers.items()},
                   analogs={k: tile(v) for k, v in t.analogs.items()},
                   force_plates=tuple(replace(p, channels=tile(p.channels)) for p in t.force_plates),
                   belt_speeds={k: tile(v) for k, v in t.belt_speeds.items()}, events=())
    out = folder / "treadmill_10min.c3d"
    write_c3d(out, long)
    return out


def measure(how: str, path: Path) -> tuple[int, float, float]:
    """(frames, seconds, peak RSS in MiB) of one read in a fresh process."""
    env = dict(os.environ, PYTHONPATH=str(REPO), OMP_NUM_THREADS="1")
    run = subprocess.run([sys.executable, "-c", _CHILD, how, str(path)], env=env, capture_output=True,
                         text=True, check=True)
    n, dt, mb = run.stdout.split()
    return int(n), float(dt), float(mb)


def report_peak(ten_minute_file: Path, folder: Path) -> tuple[int, float, float]:
    """(exit code, seconds, peak RSS in MB) of ``gaittool report`` on a session of the 10-minute file."""
    import time

    from bench_memory import _WRAPPER

    session = folder / "long_treadmill"
    session.mkdir()
    for name in ("session.toml", "static.c3d"):
        shutil.copy(ONE_MINUTE.parent / name, session / name)
    shutil.copy(ten_minute_file, session / "treadmill.c3d")
    env = dict(os.environ, PYTHONPATH=str(REPO), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    t0 = time.perf_counter()
    run = subprocess.run([sys.executable, "-c", _WRAPPER, sys.executable, "-m", "gaittool", "report", str(session)],
                         env=env, capture_output=True, text=True)
    code, kib = (int(v) for v in run.stdout.split())
    return code, time.perf_counter() - t0, kib * 1024 / 1e6


def main(report: bool = False) -> None:
    sys.path.insert(0, str(REPO))
    sys.path.insert(0, str(REPO / "benchmarks"))
    with tempfile.TemporaryDirectory() as tmp:
        files = [("1 min", ONE_MINUTE), ("10 min", ten_minutes(Path(tmp)))]
        print(f"{'file':<8}{'MB':>6}{'reader':>11}{'frames':>8}{'s':>8}{'peak RSS MiB':>14}")
        for name, path in files:
            for how in ("imports", "ezc3d", "read_c3d"):
                n, dt, mb = measure(how, path)
                print(f"{name:<8}{path.stat().st_size / 1e6:>6.1f}{how:>11}{n:>8}{dt:>8.2f}{mb:>14.0f}")
        if report:
            code, dt, mb = report_peak(files[1][1], Path(tmp))
            print(f"gaittool report of the 10-minute session: exit {code}, {dt:.0f} s, peak RSS {mb:.0f} MB "
                  "(target < 500 MB)")


if __name__ == "__main__":
    main(report="--report" in sys.argv[1:])
