"""Report speed: the PDF from solved results (synthetic trials shaped like results/store.py output, or the
results files of a session given on the command line), and optionally the full pipeline on a session.

    python benchmarks/bench_report.py                       # synthetic: 1 and 4 trials of 60 s, both templates
    python benchmarks/bench_report.py SESSION               # SESSION/gaittool/*.mox results -> report
    python benchmarks/bench_report.py SESSION --pipeline    # plus gaittool.pipeline.report_session(force=True)
    python benchmarks/bench_report.py SESSION --cold 6 [--against CHECKOUT]
        # the report stage as the pipeline runs it: a fresh process imports the report's libraries and
        # writes the PDF from the solved results (CPU time of the imports, the first and a second report),
        # median of 6 rounds; --against: another checkout (byte-compiled) in the same rounds, alternating

Prints wall time (best of 2), ms per trial frame, frames/s and peak Python memory (tracemalloc, separate run).
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from gaittool.gait.normative import build_normative  # noqa: E402


def _measure(label: str, fn, frames: int, *, memory: bool = True) -> None:
    """Wall time of one run (best of 2, without tracemalloc, which slows matplotlib several-fold),
    then the peak traced memory of a third run."""
    times = []
    for _ in range(2):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    dt = min(times)
    peak = float("nan")
    if memory:
        tracemalloc.start()
        fn()
        peak = tracemalloc.get_traced_memory()[1] / 2**20
        tracemalloc.stop()
    print(f"{label:<48s} {dt:7.2f} s  {1000 * dt / frames:7.3f} ms/frame  {frames / dt:9.0f} frames/s  "
          f"peak {peak:6.1f} MiB")


def synthetic(out: Path) -> None:
    from gaittool.report.pdf import write_report
    from tests.report.synthetic import make_trial

    # 60 s at 100 Hz: ~54 cycles per side
    trials = [make_trial(f"Walk{i:02d}", n_cycles=54, seed=i, n_invalid_kinetics=5) for i in range(4)]
    norm = build_normative([make_trial(f"N{i}", n_cycles=10, seed=100 + i) for i in range(5)], name="synthetic normals")
    frames = 6000
    for template in ("clinical", "summary"):
        _measure(f"{template}, 1 trial of 60 s, normative + GDI",
                 lambda: write_report(trials[:1], template=template, normative=norm, out_pdf=out / f"{template}1.pdf"),
                 frames)
    _measure("clinical, 4 trials of 60 s, normative + GDI",
             lambda: write_report(trials, normative=norm, out_pdf=out / "clinical4.pdf"), 4 * frames)
    _measure("clinical, 1 trial, shipped default normative",
             lambda: write_report(trials[:1], out_pdf=out / "default.pdf"), frames)
    _measure("clinical, 1 trial, no normative",
             lambda: write_report(trials[:1], normative="none", out_pdf=out / "plain.pdf"), frames)


def session(path: Path, out: Path, pipeline: bool) -> None:
    from gaittool.report.collect import collect_results
    from gaittool.report.pdf import write_report

    results = collect_results(path)
    frames = sum(int(r.header.get("nr_of_samples") or 0) for r in results) or 1
    _measure(f"report from results ({len(results)} trials, default normative)",
             lambda: write_report(results, out_pdf=out / "session.pdf"), frames)
    if pipeline:
        from gaittool.pipeline import report_session

        _measure("full pipeline (force) + report",
                 lambda: report_session(path, out_pdf=out / "pipeline.pdf", force=True), frames, memory=False)


_COLD = """
import sys, time
from pathlib import Path
from gaittool.report.collect import collect_results
results = collect_results(Path(sys.argv[1]))
c0 = time.process_time()
from gaittool.report.pdf import write_report
c1 = time.process_time()
write_report(results, out_pdf=Path(sys.argv[2]) / "first.pdf")
c2 = time.process_time()
write_report(results, out_pdf=Path(sys.argv[2]) / "second.pdf")
print(c1 - c0, c2 - c1, time.process_time() - c2)
"""


def cold(path: Path, out: Path, rounds: int, against: Path | None) -> None:
    """CPU time of the report's imports, first and second report in fresh processes, median of ``rounds``."""
    repos = {"this checkout": REPO} | ({str(against): against} if against else {})
    runs: dict[str, list] = {k: [] for k in repos}
    for i in range(rounds):
        for k in (list(repos) if i % 2 == 0 else list(repos)[::-1]):
            env = dict(os.environ, PYTHONPATH=str(repos[k]), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
            r = subprocess.run([sys.executable, "-c", _COLD, str(path), str(out)], env=env, cwd=repos[k], check=True,
                               capture_output=True, text=True)
            runs[k].append([float(v) for v in r.stdout.split()])
    print(f"report stage in a fresh process, CPU s, median of {rounds} (load average {os.getloadavg()[0]:.1f}):")
    for k, rows in runs.items():
        imp, first, second = (statistics.median(c) for c in zip(*rows))
        print(f"  {k:<28s} imports {imp:5.2f}  first report {first:5.2f}  stage {imp + first:5.2f}  "
              f"second report {second:5.2f}")
    if against:
        a, b = runs["this checkout"], runs[str(against)]
        ratio = [statistics.median((x[0] + x[1]) / (y[0] + y[1]) for x, y in zip(a, b)),
                 statistics.median(x[2] / y[2] for x, y in zip(a, b))]
        print(f"  this checkout / {against}: stage {ratio[0]:.3f}, second report {ratio[1]:.3f} (median of the rounds' ratios)")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("session", nargs="?", type=Path)
    ap.add_argument("--pipeline", action="store_true")
    ap.add_argument("--cold", type=int, metavar="ROUNDS", help="the report stage in fresh processes (needs SESSION)")
    ap.add_argument("--against", type=Path, help="with --cold: another checkout timed in the same rounds")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        if args.cold:
            if args.session is None:
                ap.error("--cold needs a SESSION with solved results")
            cold(args.session.resolve(), Path(tmp), args.cold, args.against.resolve() if args.against else None)
        elif args.session is None:
            synthetic(Path(tmp))
        else:
            session(args.session, Path(tmp), args.pipeline)


if __name__ == "__main__":
    main()
