"""Speed and memory of the synthetic-session generator: ``python benchmarks/bench_simulate.py``.

Prints the stride solve time (no cache) and the session writing time per trial length,
frames/s (marker frames written per second), ms/frame and peak traced memory.
"""
from __future__ import annotations

import tempfile
import time
import tracemalloc

from gaittool.simulate import motion
from gaittool.simulate.gait import make_pattern
from gaittool.simulate.session import SessionSpec, simulate_session
from gaittool.simulate.subject import make_subject


def main() -> None:
    subject = make_subject()
    tracemalloc.start()
    t0 = time.perf_counter()
    stride = motion.build_stride(subject, make_pattern("normal"))
    dt = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1] / 1e6
    print(f"build_stride (normal, {stride.N} grid samples): {dt:.2f} s, peak {peak:.0f} MB")
    for treadmill, duration in ((False, 4.0), (False, 20.0), (True, 60.0)):
        tracemalloc.reset_peak()
        with tempfile.TemporaryDirectory() as d:
            spec = SessionSpec(seed=1, treadmill=treadmill, functional=False, n_walks=1,
                               **({"treadmill_duration": duration} if treadmill else {"walk_duration": duration}))
            t0 = time.perf_counter()
            simulate_session(d, spec)          # the stride comes from the process cache
            dt = time.perf_counter() - t0
        frames = int(duration * 100) + 200      # walking trial + 2 s static
        peak = tracemalloc.get_traced_memory()[1] / 1e6
        print(f"{'treadmill' if treadmill else 'overground'} {duration:>4.0f} s: {dt:.2f} s, "
              f"{frames / dt:,.0f} frames/s, {1000 * dt / frames:.2f} ms/frame, peak {peak:.0f} MB")


if __name__ == "__main__":
    main()
