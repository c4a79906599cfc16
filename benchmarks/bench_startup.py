"""Start-up against the bare import floor, as separate processes (what a user waits for):
``python -c "import numpy, scipy.linalg, ezc3d, piqp"`` against ``gaittool inspect`` of one trial and
``gaittool solve --force`` of a short trial (the OpenSim tutorial walk where ../shared/data has it,
else a simulated 3 s walk). Median of 5 runs each, interleaved so that load hits all alike.

Run: ``OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_startup.py [--runs N] [--against CHECKOUT]``.
``--against`` also times ``solve --force`` with another checkout's gaittool (e.g. a worktree of main,
byte-compiled: ``python -m compileall -q CHECKOUT/gaittool``) in the same rounds, the two in alternating
order, and prints the median of the per-round ratios (CPU time of the child processes too).
Targets (issue 19): inspect <= 1.5x the floor, solve of a short trial <= 2.5x. Side by side with
OpenSim 4.5 IK + ID + static optimisation at 107 ms/frame on this machine (bench_pipeline.py) for the
same frames: how much faster one short trial goes through gaittool, start-up included.
"""
from __future__ import annotations

import argparse
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
from bench_pipeline import OPENSIM_MS_PER_FRAME  # noqa: E402

OPENSIM = REPO.parent / "shared" / "data" / "opensim" / "opensim-models" / "Pipelines" / "Gait2392_Simbody"


def _session(tmp: Path) -> tuple[Path, Path, str, int]:
    """(session folder, trial for inspect, what it is, its frames)."""
    folder = tmp / "short"
    folder.mkdir()
    if (OPENSIM / "subject01_walk1.trc").is_file():
        for name in ("subject01_static.trc", "subject01_walk1.trc", "subject01_walk1_grf.mot"):
            (folder / name).symlink_to(OPENSIM / name)
        (folder / "session.toml").write_text(
            '[subject]\nmass = 72.6\nheight = 1.8034\nsex = "male"\n'
            '[trials]\nstatic = "subject01_static.trc"\nwalking = ["subject01_walk1.trc"]\n'
            '[labels]\n"R.Toe.Tip" = "RMT2"\n"L.Toe.Tip" = "LMT2"\n')
        return folder, folder / "subject01_walk1.trc", "OpenSim tutorial walk, 151 frames, TRC + .mot", 151
    from gaittool.simulate.session import SessionSpec, simulate_session
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        simulate_session(folder, SessionSpec(seed=1, functional=False, n_walks=1))
    from gaittool.io.read import read_trial
    return folder, folder / "walk01.c3d", "simulated overground walk, C3D", read_trial(folder / "walk01.c3d").n_frames


def _time(cmd: list[str], repo: Path = REPO) -> tuple[float, float]:
    """(wall, CPU) seconds of one run of ``cmd`` with ``repo``'s gaittool (run in ``repo``: ``python -m`` and
    ``-c`` put the working folder first on sys.path, before PYTHONPATH)."""
    env = dict(os.environ, PYTHONPATH=str(repo), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    c0, t0 = resource.getrusage(resource.RUSAGE_CHILDREN), time.perf_counter()
    subprocess.run(cmd, check=True, env=env, cwd=repo, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.perf_counter() - t0, c1.ru_utime + c1.ru_stime - c0.ru_utime - c0.ru_stime


#: The command line's own part of a run: import gaittool.cli, build the app and parse ``solve --help``, with
#: the libraries a solve imports anyway (and pydantic, which typer 0.29 imports for every command) loaded first.
_CLI_PART = """
import sys, time
import numpy, scipy.linalg, ezc3d, piqp, typer, typer._adapters, gaittool.pipeline, gaittool.io.read
c0 = time.process_time()
import gaittool.cli
try:
    gaittool.cli.main(["solve", "--help"])
except SystemExit:
    pass
sys.stderr.write(f"{time.process_time() - c0}\\n")
"""


def _cli_part(repo: Path) -> float:
    env = dict(os.environ, PYTHONPATH=str(repo), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    r = subprocess.run([sys.executable, "-c", _CLI_PART], env=env, cwd=repo, check=True, capture_output=True, text=True)
    return float(r.stderr.split()[-1])


def main(runs: int = 5, against: Path | None = None) -> None:
    py = sys.executable
    with tempfile.TemporaryDirectory() as tmp:
        folder, trial, what, frames = _session(Path(tmp))
        subprocess.run([py, "-m", "gaittool", "solve", str(folder)], check=True, capture_output=True,
                       env=dict(os.environ, PYTHONPATH=str(REPO)))  # calibrate once; solve --force redoes the trial
        cmds = {"import floor": [py, "-c", "import numpy, scipy.linalg, ezc3d, piqp"],
                "gaittool inspect": [py, "-m", "gaittool", "inspect", str(trial)],
                "gaittool solve --force": [py, "-m", "gaittool", "solve", "--force", str(folder)]}
        repos = {k: REPO for k in cmds}
        if against is not None:
            cmds["solve --force, --against"] = cmds["gaittool solve --force"]
            repos["solve --force, --against"] = against
        times: dict[str, list[float]] = {k: [] for k in cmds}
        cpu: dict[str, list[float]] = {k: [] for k in cmds}
        cli_part: dict[Path, list[float]] = {REPO: [], **({against: []} if against else {})}
        for i in range(runs):
            keys = list(cmds)
            if i % 2 and against is not None:   # the two checkouts in alternating order
                keys[-2:] = keys[-1:-3:-1]
            for k in keys:
                wall, used = _time(cmds[k], repos[k])
                times[k].append(wall)
                cpu[k].append(used)
            for repo in (list(cli_part) if i % 2 == 0 else list(cli_part)[::-1]):
                cli_part[repo].append(_cli_part(repo))
        floor = statistics.median(times["import floor"])
        print(f"start-up on {what} (median of {runs}):")
        for k, v in times.items():
            m = statistics.median(v)
            print(f"  {k:24s} {m:6.2f} s  {m / floor:4.2f}x the floor")
        opensim = frames * OPENSIM_MS_PER_FRAME / 1000.0
        solve = statistics.median(times["gaittool solve --force"])
        print(f"  OpenSim IK + ID + SO of the same {frames} frames at {OPENSIM_MS_PER_FRAME:g} ms/frame: "
              f"{opensim:.1f} s; gaittool solve --force {opensim / solve:.1f}x faster, start-up included")
        print(f"  the command line's own part (import gaittool.cli, build, parse `solve --help`; libraries loaded "
              f"first): {statistics.median(cli_part[REPO]):.3f} s CPU"
              + (f" against {statistics.median(cli_part[against]):.3f} s with {against}" if against else ""))
        if against is not None:
            this, other = "gaittool solve --force", "solve --force, --against"
            for what, d in (("wall", times), ("CPU", cpu)):
                ratio = statistics.median(x / y for x, y in zip(d[this], d[other]))
                print(f"  solve --force, this checkout / {against}: {ratio:.3f} ({what} time, median of {runs} "
                      f"rounds' ratios; {statistics.median(d[this]):.2f} s against {statistics.median(d[other]):.2f} s)")
            print(f"  load average {os.getloadavg()[0]:.1f}")
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=5)
    ap.add_argument("--against", type=Path, help="another checkout whose solve --force is timed in the same rounds")
    args = ap.parse_args()
    main(args.runs, args.against.resolve() if args.against else None)
