"""Start-up against the bare import floor, as separate processes (what a user waits for):
``python -c "import numpy, scipy.linalg, ezc3d, piqp"`` against ``gaittool inspect`` of one trial and
``gaittool solve --force`` of a short trial (the OpenSim tutorial walk where ../shared/data has it,
else a simulated 3 s walk). Median of 5 runs each, interleaved so that load hits all alike.

Run: ``OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 python benchmarks/bench_startup.py``.
Targets (issue 19): inspect <= 1.5x the floor, solve of a short trial <= 2.5x. Side by side with
OpenSim 4.5 IK + ID + static optimisation at 107 ms/frame on this machine (bench_pipeline.py) for the
same frames: how much faster one short trial goes through gaittool, start-up included.
"""
from __future__ import annotations

import os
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


def _time(cmd: list[str]) -> float:
    env = dict(os.environ, PYTHONPATH=str(REPO), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main(runs: int = 5) -> None:
    py = sys.executable
    with tempfile.TemporaryDirectory() as tmp:
        folder, trial, what, frames = _session(Path(tmp))
        subprocess.run([py, "-m", "gaittool", "solve", str(folder)], check=True, capture_output=True,
                       env=dict(os.environ, PYTHONPATH=str(REPO)))  # calibrate once; solve --force redoes the trial
        cmds = {"import floor": [py, "-c", "import numpy, scipy.linalg, ezc3d, piqp"],
                "gaittool inspect": [py, "-m", "gaittool", "inspect", str(trial)],
                "gaittool solve --force": [py, "-m", "gaittool", "solve", "--force", str(folder)]}
        times: dict[str, list[float]] = {k: [] for k in cmds}
        for _ in range(runs):
            for k, c in cmds.items():
                times[k].append(_time(c))
        floor = statistics.median(times["import floor"])
        print(f"start-up on {what} (median of {runs}):")
        for k, v in times.items():
            m = statistics.median(v)
            print(f"  {k:24s} {m:6.2f} s  {m / floor:4.2f}x the floor")
        opensim = frames * OPENSIM_MS_PER_FRAME / 1000.0
        solve = statistics.median(times["gaittool solve --force"])
        print(f"  OpenSim IK + ID + SO of the same {frames} frames at {OPENSIM_MS_PER_FRAME:g} ms/frame: "
              f"{opensim:.1f} s; gaittool solve --force {opensim / solve:.1f}x faster, start-up included")
        shutil.rmtree(folder, ignore_errors=True)


if __name__ == "__main__":
    main()
