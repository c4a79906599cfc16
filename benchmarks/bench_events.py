"""Speed of event detection, cycles and spatio-temporal parameters on a 60 s, 100 Hz synthetic trial.

Run: python benchmarks/bench_events.py   (prints ms per call, frames/s and peak memory per stage)
"""
from __future__ import annotations

import sys
import time
import tracemalloc
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "gait"))

from gait_synthetic import walking_trial  # noqa: E402

from gaittool.gait.cycles import gait_cycles  # noqa: E402
from gaittool.gait.events import fuse_events, plate_events, velocity_events, zeni_events  # noqa: E402
from gaittool.gait.parameters import analyse_gait, spatiotemporal  # noqa: E402


def _bench(name, fn, n_frames, repeat=5):
    fn()                                   # warm-up
    t0 = time.perf_counter()
    for _ in range(repeat):
        out = fn()
    ms = 1000 * (time.perf_counter() - t0) / repeat
    tracemalloc.start()
    fn()
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    print(f"{name:<28} {ms:9.2f} ms  {n_frames / (ms / 1000):12.0f} frames/s  {ms / n_frames * 1000:8.3f} us/frame"
          f"  peak {peak / 2**20:7.2f} MiB")
    return out


def main():
    for treadmill in (False, True):
        trial, grf, _ = walking_trial(duration=60.0, rate=100.0, treadmill=treadmill, noise_mm=0.5, seed=1,
                                      plates=tuple((s, k) for k in (5, 20, 35) for s in ("R", "L")))
        n, rate = trial.n_frames, trial.rate
        print(f"{'treadmill' if treadmill else 'overground'}: {n} frames at {rate:.0f} Hz, {grf.force.shape[1]} plates")
        plate = _bench("plate_events", lambda: plate_events(grf, rate_hz=rate), n)
        zeni = _bench("zeni_events", lambda: zeni_events(trial.markers, rate_hz=rate), n)
        vel = _bench("velocity_events (calib.)",
                     lambda: velocity_events(trial.markers, rate_hz=rate, calibrate_from=plate,
                                             belt_speeds=trial.belt_speeds or None), n)
        events, _ = _bench("fuse_events", lambda: fuse_events(plate, vel, rate_hz=rate), n)
        cycles = _bench("gait_cycles", lambda: gait_cycles(events, rate_hz=rate, n_frames=n), n)
        _bench("spatiotemporal", lambda: spatiotemporal(trial.markers, events, cycles, rate_hz=rate,
                                                        belt_speeds=trial.belt_speeds or None), n)
        _bench("analyse_gait (all)", lambda: analyse_gait(trial, grf=grf), n, repeat=3)
        print(f"  {len(zeni)} Zeni events, {len(events)} fused events, {len(cycles)} cycles")


if __name__ == "__main__":
    main()
