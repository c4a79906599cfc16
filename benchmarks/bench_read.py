"""Reading speed and peak memory of the trial readers on the real recordings (not a test).

Run: ``python benchmarks/bench_read.py [repeats]``. Prints ms per file, frames/s,
ms/frame and the tracemalloc peak for the 30 s Fukuchi treadmill C3D (4500 frames,
22 markers, 2 type-4 plates), plus the other readers for comparison.
"""
from __future__ import annotations

import sys
import time
import tracemalloc
from pathlib import Path

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "data"
FILES = [
    DATA / "fukuchi-wbds" / "WBDS01walkT01.c3d",
    DATA / "qualisys-cgm2" / "ClinicalGaitExample__Gait_CGM2_1.c3d",
    DATA / "opensim" / "opensim-models" / "Pipelines" / "Gait2392_Simbody" / "subject01_walk1.trc",
    DATA / "csu-hmc-gaitanalysistoolkit" / "rawdata.txt",
]


def main(repeats: int = 5) -> None:
    from gaittool.io.read import read_trial

    print(f"{'file':<42}{'frames':>8}{'ms/file':>10}{'frames/s':>12}{'ms/frame':>10}{'peak MiB':>10}")
    for f in FILES:
        if not f.exists():
            print(f"{f.name:<42} absent")
            continue
        read_trial(f)  # warm up imports and the OS cache
        times = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            trial = read_trial(f)
            times.append(time.perf_counter() - t0)
        tracemalloc.start()
        read_trial(f)
        _, peak = tracemalloc.get_traced_memory()
        tracemalloc.stop()
        best = min(times)
        n = trial.n_frames
        print(f"{f.name:<42}{n:>8}{1e3 * best:>10.1f}{n / best:>12.0f}{1e3 * best / n:>10.4f}{peak / 2**20:>10.1f}")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
