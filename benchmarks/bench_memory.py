"""Peak memory of ``gaittool report`` on a 10-minute, 100 Hz treadmill trial (60,000 frames).

Simulates the session with gaittool.simulate (treadmill_duration=600), then runs
``python -m gaittool report`` on it in a subprocess and reads that process's peak resident set
size from resource.getrusage(RUSAGE_CHILDREN).ru_maxrss (KiB on Linux): the whole process,
interpreter and libraries included (the report is this script's only child). Target (issue 19): under 500 MB.
Run: ``python benchmarks/bench_memory.py [minutes]``.
"""
from __future__ import annotations

import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

TARGET_MB = 500.0


def main(minutes: float = 10.0) -> dict:
    from gaittool.simulate.session import SessionSpec, simulate_session

    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "long_treadmill"
        t0 = time.perf_counter()
        simulate_session(folder, SessionSpec(seed=3, treadmill=True, functional=False, n_walks=1,
                                             treadmill_duration=60.0 * minutes))
        made = time.perf_counter() - t0
        env = dict(os.environ, PYTHONPATH=str(REPO), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
        t0 = time.perf_counter()
        run = subprocess.run([sys.executable, "-m", "gaittool", "report", str(folder)], env=env,
                             capture_output=True, text=True)
        dt = time.perf_counter() - t0
        peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss * 1024 / 1e6
    if run.returncode != 0:
        print(run.stderr[-2000:])
        raise SystemExit(f"gaittool report failed with exit code {run.returncode}")
    frames = int(minutes * 6000)
    print(f"report of a {minutes:g}-minute treadmill trial ({frames} frames, simulated in {made:.0f} s): "
          f"{dt:.1f} s, peak RSS {peak_mb:.0f} MB (target < {TARGET_MB:.0f} MB)")
    return {"minutes": minutes, "seconds": dt, "peak_rss_mb": peak_mb}


if __name__ == "__main__":
    main(float(sys.argv[1]) if len(sys.argv) > 1 else 10.0)
