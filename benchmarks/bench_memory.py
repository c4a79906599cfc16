"""Peak memory of ``gaittool report`` on treadmill trials of 1 and 10 minutes at 100 Hz.

Simulates each session with gaittool.simulate (treadmill_duration=60 x minutes), then runs
``python -m gaittool report`` on it in a subprocess and reads that process's peak resident set
size from resource.getrusage(RUSAGE_CHILDREN).ru_maxrss (KiB on Linux), measured in a small
wrapper process whose only child is the report: the whole process, interpreter and libraries
included. Target (issue 19): a 10-minute trial under 500 MB.
Run: ``python benchmarks/bench_memory.py [minutes ...]`` (default 1 10). Markers at 100 Hz and plates
at 1000 Hz, as the simulator writes them: a C3D holds at most 65535 marker frames (10.9 minutes at
100 Hz; ``io.c3d.MAX_FRAMES``). Simulating 10 minutes takes about 20 minutes of CPU and 6 GB.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

TARGET_MB = 500.0
_WRAPPER = ("import resource, subprocess, sys; "
            "run = subprocess.run(sys.argv[1:], capture_output=True, text=True); "
            "sys.stderr.write(run.stderr[-600:]); "
            "print(run.returncode, resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss)")


def peak_rss(minutes: float) -> dict:
    """Simulate a treadmill session of ``minutes`` and measure the report's peak RSS (MB)."""
    from gaittool.simulate.session import SessionSpec, simulate_session

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "long_treadmill"
        t0 = time.perf_counter()
        simulate_session(folder, SessionSpec(seed=3, treadmill=True, functional=False, n_walks=1,
                                             treadmill_duration=60.0 * minutes))
        made = time.perf_counter() - t0
        env = dict(os.environ, PYTHONPATH=str(REPO), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
        t0 = time.perf_counter()
        run = subprocess.run([sys.executable, "-c", _WRAPPER, sys.executable, "-m", "gaittool", "report", str(folder)],
                             env=env, capture_output=True, text=True)
        dt = time.perf_counter() - t0
    code, kib = (int(v) for v in run.stdout.split())
    frames = int(minutes * 6000)
    if code != 0:
        print(f"report of a {minutes:g}-minute trial ({frames} frames) FAILED (exit {code}): "
              f"{run.stderr.strip().splitlines()[-1] if run.stderr.strip() else ''}")
        return {"minutes": minutes, "failed": True}
    mb = kib * 1024 / 1e6
    print(f"report of a {minutes:g}-minute treadmill trial ({frames} frames, simulated in {made:.0f} s): "
          f"{dt:.1f} s, peak RSS {mb:.0f} MB (target < {TARGET_MB:.0f} MB for 10 minutes)")
    return {"minutes": minutes, "seconds": dt, "peak_rss_mb": mb}


def main(minutes=(1.0, 10.0)) -> list:
    return [peak_rss(m) for m in minutes]


if __name__ == "__main__":
    main([float(a) for a in sys.argv[1:]] or (1.0, 10.0))
