"""Speed and peak memory of the state-variable Butterworth filter (gaittool.signal.butterworth).

Plain script (never collected by pytest):  python benchmarks/bench_filter.py
Cases: 60 s of 21 DOF at 100 Hz (kinematics) and 60 s of 6 channels at 1000 Hz (one force plate),
both modes, uniform time and jittered time stamps (every step different: the per-step loop).
"""
from __future__ import annotations

import time
import tracemalloc

import numpy as np

from gaittool.signal.butterworth import butter_lowpass


def _case(label, x, *, rate_hz=None, time_s=None, mode, repeats=5):
    butter_lowpass(x, cutoff_hz=6.0, rate_hz=rate_hz, time=time_s, mode=mode)   # warm-up
    best = np.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        butter_lowpass(x, cutoff_hz=6.0, rate_hz=rate_hz, time=time_s, mode=mode)
        best = min(best, time.perf_counter() - t0)
    tracemalloc.start()
    butter_lowpass(x, cutoff_hz=6.0, rate_hz=rate_hz, time=time_s, mode=mode)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    T, n = x.shape
    print(f"{label:<34} {mode:<9} {T:>6} x {n:<3} {best * 1e3:8.1f} ms  {T / best:>12,.0f} frames/s  "
          f"{best / T * 1e3:7.4f} ms/frame  peak {peak / 2**20:6.1f} MiB  (input {x.nbytes / 2**20:.1f} MiB)")


def main():
    rng = np.random.default_rng(0)
    kin = np.cumsum(rng.standard_normal((6000, 21)), axis=0) * 1e-3
    fp = np.cumsum(rng.standard_normal((60000, 6)), axis=0)
    jitter = np.cumsum(rng.uniform(0.009, 0.011, 6000))
    for mode in ("zero-lag", "causal"):
        _case("60 s, 21 DOF, 100 Hz", kin, rate_hz=100.0, mode=mode)
        _case("60 s, 6 channels, 1000 Hz", fp, rate_hz=1000.0, mode=mode)
        _case("60 s, 21 DOF, jittered time", kin, time_s=jitter, mode=mode)


if __name__ == "__main__":
    main()
