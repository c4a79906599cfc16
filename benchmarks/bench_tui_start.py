"""Start-up time of ``gaittool browse``: App creation to the first screen, and to the first trial drawn.

    python benchmarks/bench_tui_start.py [SESSION_OR_FOLDER]

Without an argument it uses the first session in ``sample_data/`` that has results
(``gaittool report sample_data/<session>`` writes them), else a synthetic two-trial session
written with the results store to a temporary folder. The app runs headless (textual's
``run_test``) at 80x24. Figures (median and min of 5 runs):

* import: a fresh interpreter importing ``gaittool.tui.app`` (textual, plotext, numpy);
* discover: finding the sessions and trials on disk;
* first screen: ``GaitBrowser(tree)`` until textual's ``Ready`` event (first screen composed and painted);
* first trial: until the selected trial's results are read (thread worker) and its curve plotted;
* peak memory of one run (tracemalloc);
* quit while reading: ``app.exit()`` right after the first screen, while the load worker is still
  reading the results, until the app has closed (the abandoned read goes on in a daemon thread).

The targets are first screen < 1 s and quit < 0.5 s. Never collected by pytest; prints, never asserts.
"""
from __future__ import annotations

import asyncio
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def _sample_path() -> tuple[Path, str]:
    if len(sys.argv) > 1:
        return Path(sys.argv[1]), "given"
    sample = REPO / "sample_data"
    if sample.is_dir():
        for session in sorted(p for p in sample.iterdir() if p.is_dir()):
            if any((session / "gaittool").glob("*.mox")):
                return session, "sample"
    from gaittool.results.store import write_results
    from tests.tui.synthetic import make_trial

    folder = Path(tempfile.mkdtemp(prefix="bench_tui_")) / "S01"
    for i in range(2):
        tr = make_trial(f"walk0{i + 1}", seed=i, n_cycles=8)
        write_results(folder / "gaittool", tr)
    return folder, "synthetic (no sample session with results found)"


async def _one_run(tree) -> tuple[float, float]:
    from gaittool.tui.app import GaitBrowser
    from gaittool.tui.widgets import CurvePlot

    t0 = time.perf_counter()
    app = GaitBrowser(tree)
    async with app.run_test(size=(80, 24)) as pilot:
        while app.ready_at is None:  # textual's Ready event: the first screen is composed and painted
            await pilot.pause(0.002)
        t_screen = app.ready_at - t0
        plot = app.query_one(CurvePlot)
        while plot.curve is None and not app.errors and time.perf_counter() - t0 < 30:
            await pilot.pause(0.005)
        t_trial = time.perf_counter() - t0
    return t_screen, t_trial


async def _quit_run(tree) -> float:
    from gaittool.tui.app import GaitBrowser

    app = GaitBrowser(tree)
    async with app.run_test(size=(80, 24)) as pilot:
        while app.ready_at is None or not any(w.is_running for w in app.workers):
            await pilot.pause(0.002)
        t0 = time.perf_counter()
        app.exit()
    return time.perf_counter() - t0


def main() -> None:
    path, origin = _sample_path()
    cold = []
    for _ in range(3):
        t = time.perf_counter()
        subprocess.run([sys.executable, "-c", "import gaittool.tui.app"], check=True, cwd=REPO)
        cold.append(time.perf_counter() - t)
    from gaittool.tui.sessions import discover

    t = time.perf_counter()
    tree = discover(path)
    t_discover = time.perf_counter() - t
    n_trials = len(tree.trials)
    screens, trials = [], []
    for i in range(5):
        if i == 0:
            tracemalloc.start()
        s, f = asyncio.run(_one_run(tree))
        if i == 0:
            _, peak = tracemalloc.get_traced_memory()
            tracemalloc.stop()
        screens.append(s)
        trials.append(f)
    print(f"bench_tui_start: {path} ({origin}), {len(tree.sessions)} session(s), {n_trials} trial(s), 80x24 headless")
    print(f"  import gaittool.tui.app (fresh interpreter): median {statistics.median(cold) * 1e3:7.1f} ms")
    print(f"  discover                                   : {t_discover * 1e3:7.1f} ms")
    print(f"  App() -> first screen   : median {statistics.median(screens) * 1e3:7.1f} ms, "
          f"min {min(screens) * 1e3:7.1f} ms (target < 1000 ms)")
    print(f"  App() -> first trial drawn: median {statistics.median(trials) * 1e3:7.1f} ms, "
          f"min {min(trials) * 1e3:7.1f} ms")
    print(f"  peak memory (tracemalloc, first run): {peak / 2**20:.1f} MiB")
    quits = [asyncio.run(_quit_run(tree)) for _ in range(5)]
    print(f"  quit while reading      : median {statistics.median(quits) * 1e3:7.1f} ms, "
          f"max {max(quits) * 1e3:7.1f} ms (target < 500 ms)")


if __name__ == "__main__":
    main()
