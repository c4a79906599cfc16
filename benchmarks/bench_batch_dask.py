"""Batch throughput: N simulated overground sessions reported on a Dask LocalCluster with 1 and with
2 single-threaded worker processes (the ratio is the scaling), then the per-cycle feature table of
them all (up to date by then, so this times reading and summarising).

Run: ``OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_batch_dask.py [N=20]``
(needs ``gaittool[distributed]``). On a 2-core machine the ideal ratio is 2.0.
"""
from __future__ import annotations

import shutil
import sys
import tempfile
import time
import warnings
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def main(n: int = 20) -> None:
    from distributed import LocalCluster

    from gaittool.api import features
    from gaittool.batch import run_batch
    from gaittool.simulate.session import SessionSpec, simulate_session

    with tempfile.TemporaryDirectory() as tmp, warnings.catch_warnings():
        warnings.simplefilter("ignore")
        template = Path(tmp) / "template"
        simulate_session(template, SessionSpec(seed=1, functional=False, n_walks=1))
        times = {}
        for workers in (1, 2):
            root = Path(tmp) / f"w{workers}"
            for k in range(n):
                shutil.copytree(template, root / f"s{k:02d}", ignore=shutil.ignore_patterns("gaittool"))
            with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                              env={"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}) as cluster:
                t0 = time.perf_counter()
                summary = run_batch(root, scheduler=cluster.scheduler_address)
                times[workers] = time.perf_counter() - t0
            print(f"{n} sessions on {workers} Dask worker(s): {times[workers]:.1f} s "
                  f"({summary.count('done')} done, {summary.count('failed')} failed), "
                  f"{times[workers] / n:.2f} s per session")
        print(f"scaling 1 -> 2 workers: {times[1] / times[2]:.2f}x (ideal 2.00x on 2 free cores)")
        t0 = time.perf_counter()
        rows, failed = features([Path(tmp) / "w2"])
        print(f"feature table of {n} sessions: {len(rows)} cycles x {len(rows[0])} columns in "
              f"{time.perf_counter() - t0:.1f} s ({len(failed)} failed)")


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 20)
