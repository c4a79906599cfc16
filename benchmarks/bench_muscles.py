"""Speed of the muscle stage: moment arms D(q) and PIQP static optimisation, both legs.

Run: ``python benchmarks/bench_muscles.py`` (a 60 s trial at 100 Hz = 6,000 frames, plus 600 and 2,000).
Prints frames/s (a frame = both legs), ms/frame and peak traced memory, the fraction of leg-frames the
certified active-set path and PIQP solved, and PIQP alone in the same run. Never collected by pytest.
"""
from __future__ import annotations

import os
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests" / "muscles"))
sys.path.insert(0, str(REPO))

from gaittool.muscles.optimize import solve_muscles  # noqa: E402
from gaittool.muscles.polynomial import lengths, load_muscle_model, moment_arms  # noqa: E402
from muscle_walk import simulated_walk  # noqa: E402


def _trial(n_frames: int, rng: np.random.Generator):
    """A walk at 1 Hz stride frequency sampled at 100 Hz, with 2 % noise on the moments."""
    q, tau, _ = simulated_walk(n_frames=n_frames, cycles=n_frames / 100.0)
    tau = tau * (1.0 + 0.02 * rng.standard_normal(tau.shape))
    return q, tau


def main() -> dict:
    rng = np.random.default_rng(0)
    model = load_muscle_model(scale={"pelvis": 1.02, "thigh": 1.1, "shank": 0.99, "foot": 1.0})
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores (other jobs slow this down)")
    print(f"{'frames':>7} {'stage':<22} {'frames/s':>9} {'ms/frame':>9} {'peak MB':>8}")
    for n in (600, 2000, 6000):
        q, tau = _trial(n, rng)
        for stage, fn in (("lengths", lambda: lengths(model, q)),
                          ("moment arms D(q)", lambda: moment_arms(model, q)),
                          ("solve_muscles (total)", lambda: solve_muscles(model, q, tau))):
            tracemalloc.start()
            t0 = time.perf_counter()
            fn()
            dt = time.perf_counter() - t0
            peak = tracemalloc.get_traced_memory()[1]
            tracemalloc.stop()
            print(f"{n:7d} {stage:<22} {n / dt:9.0f} {1e3 * dt / n:9.3f} {peak / 1e6:8.1f}")
    # without tracemalloc overhead, the 60 s trial: fast path + PIQP against PIQP alone, CPU time of one core
    q, tau = _trial(6000, rng)
    t0 = time.process_time()
    res = solve_muscles(model, q, tau)
    dt = time.process_time() - t0
    t0 = time.process_time()
    ref = solve_muscles(model, q, tau, fast_path=False)
    dt_piqp = time.process_time() - t0
    worst = max(np.abs(res.reserve[s]).max() for s in ("R", "L"))
    diff = max(np.abs(res.activation[s] - ref.activation[s]).max() for s in ("R", "L"))
    paths = ", ".join(f"{k} {100 * v:.1f} %" for k, v in res.solver_paths.items())
    print(f"60 s trial at 100 Hz, untraced: {6000 / dt:.0f} frames/s (both legs), {1e3 * dt / 6000:.3f} ms/frame "
          f"(CPU time); paths: {paths}; largest reserve {worst:.3g} N·m")
    print(f"  PIQP alone: {6000 / dt_piqp:.0f} frames/s; speed-up {dt_piqp / dt:.1f}x in this run; "
          f"largest activation difference {diff:.1e}; OpenSim static optimisation: 76-107 ms/frame")
    return {"frames_per_s": 6000 / dt, "piqp_frames_per_s": 6000 / dt_piqp, "paths": res.solver_paths}

if __name__ == "__main__":
    main()
